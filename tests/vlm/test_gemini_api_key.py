"""The API key comes from the environment only and never shows in reprs, logs, records, errors."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from google.genai import types

from joinjax.vlm import GeminiAnnotator, GeminiConfig, MissingAPIKeyError, ReplayAnnotator, VLMRequestError
from joinjax.vlm.gemini import client_from_env, sdk_transport

from .fakes import GOOD_REPLY, TASK, FakeClock

httpx2 = pytest.importorskip("httpx2")
SECRET = "AIzaSy-FAKE-SECRET-0123456789abcdef"
IMAGE = np.zeros((48, 64, 3), np.uint8)


def reply_body(text: str) -> dict:
    return {"candidates": [{"content": {"role": "model", "parts": [{"text": text}]}, "finishReason": "STOP"}]}


def mock_http(script):
    """An httpx2 client whose transport answers from ``script`` (status, body) in turn."""
    seen = []

    def handler(request):
        seen.append(request)
        status, body = script[min(len(seen), len(script)) - 1]
        return httpx2.Response(status, json=body)

    return httpx2.Client(transport=httpx2.MockTransport(handler)), seen


@pytest.fixture
def secret_env(monkeypatch):
    monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
    monkeypatch.setenv("GEMINI_API_KEY", SECRET)


def test_missing_key_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
    monkeypatch.delenv("GEMINI_API_KEY", raising=False)
    with pytest.raises(MissingAPIKeyError) as info:
        GeminiAnnotator()
    assert "GEMINI_API_KEY" in str(info.value) and "GOOGLE_API_KEY" in str(info.value)
    GeminiAnnotator(transport=lambda *a: None)  # an injected transport needs no key


def test_google_api_key_takes_precedence_like_the_sdk(monkeypatch):
    monkeypatch.setenv("GOOGLE_API_KEY", "google-key")
    monkeypatch.setenv("GEMINI_API_KEY", "gemini-key")
    client, seen = mock_http([(200, reply_body(GOOD_REPLY))])
    transport = sdk_transport(client_from_env(http_options=types.HttpOptions(httpx_client=client)))
    GeminiAnnotator(transport=transport).annotate(IMAGE, TASK)
    assert seen[0].headers["x-goog-api-key"] == "google-key"


def test_key_never_in_repr_logs_records_or_errors(secret_env, caplog, tmp_path):
    caplog.set_level(logging.DEBUG)  # every logger, SDK included
    client, seen = mock_http(
        [
            (429, {"error": {"code": 429, "message": "Resource exhausted", "status": "RESOURCE_EXHAUSTED",
                             "details": [{"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": "2s"}]}}),
            (200, reply_body(GOOD_REPLY)),
            (400, {"error": {"code": 400, "message": "Request contains an invalid argument.",
                             "status": "INVALID_ARGUMENT"}}),
        ]
    )
    clock = FakeClock()
    config = GeminiConfig(record_dir=str(tmp_path / "records"))
    transport = sdk_transport(client_from_env(http_options=types.HttpOptions(httpx_client=client)))
    annotator = GeminiAnnotator(config, transport=transport, sleep=clock.sleep, clock=clock)

    annotation = annotator.annotate(IMAGE, TASK)  # a 429, a retry after 2 s, then a reply
    with pytest.raises(VLMRequestError) as info:
        annotator.annotate(IMAGE, TASK)  # a 400

    assert clock.sleeps == [2.0]
    assert all(r.headers["x-goog-api-key"] == SECRET for r in seen)  # the key was used ...
    assert "retrying" in caplog.text  # ... the retry was logged ...
    for text in (caplog.text, repr(annotator), repr(config), str(info.value), repr(info.value),
                 annotation.model_dump_json(), str(vars(annotator))):
        assert SECRET not in text  # ... and it shows nowhere
    for record in caplog.records:
        assert SECRET not in record.getMessage()
    files = list((tmp_path / "records").glob("*.json"))
    assert len(files) == 1  # only the successful exchange is recorded
    assert SECRET not in files[0].read_text()
    # the record replays to the same annotation
    assert ReplayAnnotator.from_dir(tmp_path / "records").annotate(IMAGE, TASK) == annotation


def test_default_client_holds_the_key_out_of_sight(secret_env, caplog):
    caplog.set_level(logging.DEBUG)
    annotator = GeminiAnnotator()  # builds a genai.Client; nothing is sent
    assert SECRET not in repr(annotator) and SECRET not in caplog.text
    assert "transport=sdk" in repr(annotator)
