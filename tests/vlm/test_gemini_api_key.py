"""The API key comes from the environment only and never shows in reprs, logs, records, errors."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from google.genai import types

from joinjax.vlm import GeminiAnnotator, GeminiConfig, MissingAPIKeyError, ReplayAnnotator, VLMRequestError
from joinjax.vlm.gemini import client_from_env, sdk_transport

from .fakes import GOOD_REPLY, TASK, FakeClock, FakeResponse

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


@pytest.mark.parametrize("label", ['the lid marked key="A"', "turn the key=clockwise", 'its api_key: "x" sticker'])
def test_the_reply_is_parsed_as_the_model_wrote_it_not_redacted_first(tmp_path, label):
    # regression (review s18 A3): the reply text was redacted before parsing, so an escaped quote
    # after key= was eaten (no JSON found) or the label lost its words
    reply = json.dumps({**json.loads(GOOD_REPLY), "label": label})
    config = GeminiConfig(record_dir=str(tmp_path))
    a = GeminiAnnotator(config, transport=lambda m, c, g: FakeResponse(reply)).annotate(IMAGE, TASK)
    assert a.target_description == label
    assert a.target_pixel == pytest.approx((371 / 1000 * 64 - 0.5, 468 / 1000 * 48 - 0.5))
    assert len(list(tmp_path.glob("*.json"))) == 1
    assert ReplayAnnotator.from_dir(tmp_path).annotate(IMAGE, TASK).target_pixel == a.target_pixel  # still replays


@pytest.mark.parametrize("template", ['key="{}"', 'api_key: "{}"', '{{"apiKey": "{}"}}', "key='{}'"])
def test_redaction_inside_json_text_removes_the_value_and_keeps_valid_json(template):
    # the _KEY_FIELD pattern used to take in the backslash of an escaped quote, leaving the key
    # itself in place and an unescaped quote behind
    from joinjax.vlm.redact import redact

    value = "s3cr3t-" + "v" * 20
    text = json.dumps({"message": template.format(value), "n": 1})
    clean = redact(text)
    assert value not in clean and "[REDACTED]" in clean
    assert json.loads(clean)["n"] == 1 and "[REDACTED]" in json.loads(clean)["message"]


def test_a_reply_parsed_raw_still_carries_no_key_in_its_label_or_errors(secret_env):
    # the reply is no longer redacted before parsing (review s18 A3): the label and the error's
    # `got` are redacted where they leave the parser, and only for real keys
    from joinjax.vlm import AnnotationError, parse_reply

    good = json.loads(GOOD_REPLY)
    a = parse_reply(json.dumps({**good, "label": f"the rim (key {SECRET}), key=clockwise"}), image_size=(64, 48))
    assert a.target_description == "the rim (key [REDACTED]), key=clockwise"
    with pytest.raises(AnnotationError) as info:
        parse_reply(json.dumps({**good, "point": SECRET}), image_size=(64, 48))
    assert info.value.field == "target_pixel" and info.value.got == "[REDACTED]"
    assert SECRET not in str(info.value) and SECRET not in repr(info.value.got)
