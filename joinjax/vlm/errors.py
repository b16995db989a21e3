"""Typed exceptions of the Phase 1 annotation stack.

Every message says what was expected and what was received, so a failing run names the
problem without a debugger. None of them ever carries the API key.
"""

from __future__ import annotations

from typing import Any

from joinjax.errors import JoinError
from joinjax.vlm.redact import redact

__all__ = [
    "AnnotationError",
    "VLMError",
    "MissingAPIKeyError",
    "VLMRequestError",
    "VLMTimeoutError",
    "ReplayError",
]


class AnnotationError(JoinError, ValueError):
    """A reply or an annotation that does not satisfy the Phase 1 schema.

    Attributes:
        field: the `Annotation` field at fault (``"target_pixel"``, ``"d_cam_linear"``, ...),
            or ``"reply"`` when the reply holds no usable JSON object at all.
        expected: what the field should have held, in words.
        got: what it held (or ``None``); a string is kept redacted, as the message is (a reply
            is parsed unredacted).
    """

    def __init__(self, field: str, expected: str, got: Any = None, *, detail: str | None = None):
        if isinstance(got, str):
            got = redact(got)
        self.field = field
        self.expected = expected
        self.got = got
        msg = f"{field}: expected {expected}"
        if got is not None:
            msg += f", got {_short(got)}"
        if detail:
            msg += f" ({detail})"
        super().__init__(redact(msg))

    def __reduce__(self) -> Any:  # picklable despite the keyword-only constructor
        return (_rebuild_annotation_error, (self.field, self.expected, self.got, str(self)))


def _rebuild_annotation_error(field: str, expected: str, got: Any, message: str) -> AnnotationError:
    err = AnnotationError.__new__(AnnotationError)
    err.field, err.expected, err.got = field, expected, got
    ValueError.__init__(err, message)
    return err


class VLMError(JoinError, RuntimeError):
    """Base class of the errors raised while talking to a VLM service (messages redacted:
    an API key a server echoes back never reaches the message or a traceback)."""

    def __init__(self, message: object = "", *args: object):
        super().__init__(redact(message), *args)

    def __str__(self) -> str:
        return redact(super().__str__())


class MissingAPIKeyError(VLMError):
    """Neither ``GOOGLE_API_KEY`` nor ``GEMINI_API_KEY`` is set in the environment."""


class VLMRequestError(VLMError):
    """The service answered with an error that was not retried, or retries ran out.

    Attributes:
        code: the HTTP status code (``None`` for transport failures).
        status: the API status string (``"RESOURCE_EXHAUSTED"``, ...), if any.
        attempts: how many requests were sent in total.
    """

    def __init__(self, message: str, *, code: int | None, status: str | None, attempts: int):
        self.code = code
        self.status = status
        self.attempts = attempts
        super().__init__(message)


class VLMTimeoutError(VLMError, TimeoutError):
    """The request timed out on every attempt, or the overall deadline was spent."""

    def __init__(self, message: str, *, attempts: int, elapsed_s: float):
        self.attempts = attempts
        self.elapsed_s = elapsed_s
        super().__init__(message)


class ReplayError(JoinError, LookupError):
    """A replay directory or record is missing, malformed, exhausted, or does not match the call."""

    def __init__(self, message: object = "", *args: object):
        super().__init__(redact(message), *args)


def _short(value: Any, limit: int = 120) -> str:
    from joinjax.untrusted import short_repr  # bounded: a reply may be huge or deeply nested

    return short_repr(value, limit)
