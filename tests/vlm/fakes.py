"""Fake transport, clock and replies shared by the Gemini adapter tests (no network)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from google.genai import errors as genai_errors

GOOD_REPLY = json.dumps(
    {
        "mode": "same_object",
        "point": [468, 371],
        "label": "the right side wall of the cardboard box, near its top edge",
        "motion_type": "linear",
        "d_cam_linear": [0.57, -0.66, -0.49],
        "d_cam_angular": None,
    }
)
TASK = "Help lift the box onto the cutting board"


@dataclass
class FakeResponse:
    text: str | None
    candidates: Any = None


class FakeClock:
    """Monotonic clock that only moves when slept on (or told to)."""

    def __init__(self) -> None:
        self.now = 0.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


@dataclass
class ScriptedTransport:
    """Plays a script: each item is a reply text, or an exception to raise.

    ``duration_s`` advances the fake clock on every call (a slow server).
    """

    script: list[Any]
    clock: FakeClock | None = None
    duration_s: float = 0.0
    calls: list[tuple[str, Any, Any]] = field(default_factory=list)

    def __call__(self, model: str, contents: Any, config: Any) -> FakeResponse:
        self.calls.append((model, contents, config))
        if self.clock is not None:
            self.clock.now += self.duration_s
        item = self.script[min(len(self.calls), len(self.script)) - 1]
        if isinstance(item, BaseException):
            raise item
        return FakeResponse(text=item)


def api_error(code: int, retry_delay: str | None = None, status: str = "UNAVAILABLE") -> genai_errors.APIError:
    """An SDK error as the SDK raises it for an HTTP error answer."""
    details = []
    if retry_delay is not None:
        details.append({"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": retry_delay})
    body = {"error": {"code": code, "message": f"fake {code}", "status": status, "details": details}}
    cls = genai_errors.ClientError if code < 500 else genai_errors.ServerError
    return cls(code, body)
