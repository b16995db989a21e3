"""Retry, backoff, server retry delay, timeout and deadline, on a fake transport and clock."""

from __future__ import annotations

import numpy as np
import pytest

from joinjax.vlm import AnnotationError, GeminiAnnotator, GeminiConfig, VLMRequestError, VLMTimeoutError
from joinjax.vlm.gemini import GeminiConfigError, retry_delay_s

from .fakes import GOOD_REPLY, TASK, FakeClock, ScriptedTransport, api_error

httpx2 = pytest.importorskip("httpx2")
IMAGE = np.zeros((48, 64, 3), np.uint8)


def run(script, *, duration_s=0.0, **config):
    clock = FakeClock()
    transport = ScriptedTransport(script, clock=clock, duration_s=duration_s)
    annotator = GeminiAnnotator(GeminiConfig(**config), transport=transport, sleep=clock.sleep, clock=clock)
    return annotator, transport, clock


def test_429_honours_the_server_retry_delay_then_503_backs_off_then_succeeds():
    annotator, transport, clock = run([api_error(429, "7s", "RESOURCE_EXHAUSTED"), api_error(503), GOOD_REPLY])
    a = annotator.annotate(IMAGE, TASK)
    assert a.target_description.startswith("the right side wall")
    assert len(transport.calls) == 3
    assert clock.sleeps == [7.0, 2.0]  # max(7 s from the server, 1 s backoff); then 1 * 2**1


def test_short_server_delay_never_shortens_the_backoff():
    annotator, transport, clock = run([api_error(503), api_error(429, "0.5s"), GOOD_REPLY])
    annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [1.0, 2.0]


@pytest.mark.parametrize("code", [500, 502, 503, 504, 429])
def test_retries_run_out_with_exponential_capped_backoff(code):
    annotator, transport, clock = run(
        [api_error(code)], max_retries=5, backoff_initial_s=1.0, backoff_multiplier=2.0, backoff_max_s=5.0
    )
    with pytest.raises(VLMRequestError) as info:
        annotator.annotate(IMAGE, TASK)
    assert info.value.code == code and info.value.attempts == 6
    assert len(transport.calls) == 6
    assert clock.sleeps == [1.0, 2.0, 4.0, 5.0, 5.0]
    assert "retries exhausted" in str(info.value)


@pytest.mark.parametrize("code", [400, 401, 403, 404])
def test_client_errors_are_not_retried(code):
    annotator, transport, clock = run([api_error(code, status="INVALID_ARGUMENT"), GOOD_REPLY])
    with pytest.raises(VLMRequestError) as info:
        annotator.annotate(IMAGE, TASK)
    assert len(transport.calls) == 1 and clock.sleeps == []
    assert info.value.code == code and info.value.attempts == 1
    assert "not retried" in str(info.value) and "INVALID_ARGUMENT" in str(info.value)
    assert info.value.__cause__ is not None  # the SDK error is chained


def test_timeouts_are_retried_and_a_later_success_is_returned():
    annotator, transport, clock = run([httpx2.ReadTimeout("slow"), TimeoutError("slow"), GOOD_REPLY])
    annotator.annotate(IMAGE, TASK)
    assert len(transport.calls) == 3 and clock.sleeps == [1.0, 2.0]


def test_every_attempt_timing_out_raises_a_typed_timeout():
    annotator, transport, clock = run([httpx2.ConnectTimeout("slow")], max_retries=2)
    with pytest.raises(VLMTimeoutError) as info:
        annotator.annotate(IMAGE, TASK)
    assert isinstance(info.value, TimeoutError)
    assert info.value.attempts == 3 and len(transport.calls) == 3


def test_connection_errors_are_retried():
    annotator, transport, clock = run([httpx2.ConnectError("refused"), GOOD_REPLY])
    annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [1.0]


def test_slow_timeouts_stop_at_the_deadline():
    # Each attempt takes 25 s and times out; waits 1, 2; the third wait (4 s at t = 78 s)
    # would pass the 60 s deadline.
    annotator, transport, clock = run(
        [httpx2.ReadTimeout("slow")], duration_s=25.0, timeout_s=25.0, deadline_s=60.0, max_retries=10
    )
    with pytest.raises(VLMTimeoutError) as info:
        annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [1.0, 2.0] and len(transport.calls) == 3
    assert "deadline" in str(info.value) and info.value.elapsed_s == pytest.approx(78.0)


def test_server_delay_beyond_the_deadline_fails_without_waiting():
    annotator, transport, clock = run([api_error(429, "100s", "RESOURCE_EXHAUSTED"), GOOD_REPLY], deadline_s=60.0)
    with pytest.raises(VLMRequestError) as info:
        annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [] and len(transport.calls) == 1
    assert info.value.code == 429 and "deadline" in str(info.value)


def test_a_malformed_reply_is_not_retried():
    annotator, transport, clock = run(["I'm sorry, I can't help with that.", GOOD_REPLY])
    with pytest.raises(AnnotationError) as info:
        annotator.annotate(IMAGE, TASK)
    assert info.value.field == "reply" and len(transport.calls) == 1


def test_no_retries_configured_means_one_attempt():
    annotator, transport, clock = run([api_error(503), GOOD_REPLY], max_retries=0)
    with pytest.raises(VLMRequestError):
        annotator.annotate(IMAGE, TASK)
    assert len(transport.calls) == 1 and clock.sleeps == []


@pytest.mark.parametrize(
    "delay, seconds",
    [("7s", 7.0), ("0.250s", 0.25), ("12", 12.0), ({"seconds": 2, "nanos": 500_000_000}, 2.5), ("soon", None)],
)
def test_retry_delay_is_read_from_retry_info(delay, seconds):
    err = api_error(429)
    err.details["error"]["details"] = [
        {"@type": "type.googleapis.com/google.rpc.QuotaFailure", "violations": []},
        {"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": delay},
    ]
    assert retry_delay_s(err) == seconds


def test_retry_after_header_is_used_without_retry_info():
    class Response:
        headers = {"retry-after": "3"}

    err = api_error(503)
    err.response = Response()
    assert retry_delay_s(err) == 3.0
    assert retry_delay_s(api_error(503)) is None


def test_a_server_delay_above_the_cap_gives_up_at_once_even_without_a_deadline():
    # regression (review s18 A13): with deadline_s=None a retryDelay of 999999 s was slept (11.6 days)
    annotator, transport, clock = run([api_error(429, "999999s", "RESOURCE_EXHAUSTED"), GOOD_REPLY], deadline_s=None)
    with pytest.raises(VLMRequestError) as info:
        annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [] and len(transport.calls) == 1
    assert info.value.code == 429 and "max_server_delay_s" in str(info.value) and "999999" in str(info.value)
    # a wait within the (configurable) cap is still waited out, without a deadline too
    annotator, transport, clock = run([api_error(429, "250s"), api_error(429, "45s"), GOOD_REPLY],
                                      deadline_s=None, max_server_delay_s=250.0)  # fmt: skip
    annotator.annotate(IMAGE, TASK)
    assert clock.sleeps == [250.0, 45.0]
    for bad in (float("nan"), -1.0, True):
        with pytest.raises(GeminiConfigError, match="max_server_delay_s"):
            GeminiConfig(max_server_delay_s=bad)
