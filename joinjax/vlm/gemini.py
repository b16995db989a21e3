"""Gemini Robotics-ER adapter: one ``generate_content`` request per Phase 1 call.

The request is built from the SDK's own types (``types.Content`` / ``types.Part`` /
``types.GenerateContentConfig``) by `GeminiAnnotator.build_request`, so tests can check it
without sending it. Sending goes through a *transport*: any callable
``(model, contents, config) -> response`` whose response has ``.text``. The default
transport wraps ``genai.Client(...).models.generate_content`` with the API key read from the
environment (``GOOGLE_API_KEY``, else ``GEMINI_API_KEY``, the SDK's own precedence). The
key lives only inside that client: it is not stored on the annotator, never logged, and
never part of a repr, an exchange record or an error message.

Retries: 429 and 5xx answers, timeouts and connection failures are retried with exponential
backoff (``backoff_initial_s * backoff_multiplier**k``, capped at ``backoff_max_s``), waiting
at least the ``RetryInfo.retryDelay`` (or ``Retry-After``) the server gives; at most
``max_retries`` retries, all within ``deadline_s``. A server that asks for a wait longer than
``max_server_delay_s`` (default 300 s) is not waited on: the call gives up at once with
`VLMRequestError` saying how long the server asked for (so the wait is bounded even with
``deadline_s=None``). Other answers (400, 403, 404 ...) fail at once. A malformed reply is
not retried (one request per call): it raises `AnnotationError`. The per-request timeout is
``timeout_s``, passed to the SDK as ``HttpOptions.timeout`` in whole milliseconds; the SDK's
own retries are switched off so that this loop is the only one.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import os
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from google.genai import errors as genai_errors
from google.genai import types

from joinjax import untrusted
from joinjax.errors import JoinError
from joinjax.untrusted import cut
from joinjax.vlm.errors import MissingAPIKeyError, ReplayError, VLMRequestError, VLMTimeoutError
from joinjax.vlm.image import check_image_rgb, check_size, encode_image, resize_image, resized_size, sha256_hex
from joinjax.vlm.prompts import PROMPT_VERSION, build_prompt, response_schema
from joinjax.vlm.redact import get_logger, redact, redact_tree
from joinjax.vlm.replay import Exchange, RequestSummary
from joinjax.vlm.schema import Annotation

__all__ = [
    "DEFAULT_MODEL",
    "API_KEY_ENV_VARS",
    "GeminiConfig",
    "GeminiConfigError",
    "GeminiRequest",
    "GeminiAnnotator",
    "Transport",
    "client_from_env",
    "sdk_transport",
    "retry_delay_s",
]

log = get_logger(__name__)

DEFAULT_MODEL = "gemini-robotics-er-1.6-preview"
API_KEY_ENV_VARS = ("GOOGLE_API_KEY", "GEMINI_API_KEY")  # the SDK's precedence
#: shortest and longest ``GeminiConfig.timeout_s`` (s): 1 ms is the SDK's resolution
MIN_TIMEOUT_S, MAX_TIMEOUT_S = 0.001, 86_400.0

class GeminiConfigError(JoinError, ValueError):
    """A `GeminiConfig` setting out of range (the message lists every problem)."""


Transport = Callable[[str, list[types.Content], types.GenerateContentConfig], Any]


def _transient_exceptions() -> tuple[type[BaseException], ...]:
    """Timeouts and connection failures of whichever httpx flavour the SDK uses."""
    timeouts: list[type[BaseException]] = [TimeoutError]
    connects: list[type[BaseException]] = [ConnectionError]
    for name in ("httpx2", "httpx"):
        try:
            module = __import__(name)
        except ImportError:
            continue
        timeouts.append(module.TimeoutException)
        connects.append(module.ConnectError)
    return tuple(timeouts), tuple(connects)  # type: ignore[return-value]


_TIMEOUT_EXC, _CONNECT_EXC = _transient_exceptions()


@dataclasses.dataclass(frozen=True)
class GeminiConfig:
    """Settings of the Gemini adapter (plain types only: usable as a Hydra structured config).

    Attributes:
        model: model id; newer Robotics-ER ids (e.g. ``gemini-robotics-er-2-preview``) by config.
        temperature: sampling temperature.
        thinking_budget: thinking tokens (``0`` off); ``None`` leaves the model's default.
        max_output_tokens: reply cap; ``None`` leaves the model's default.
        structured_output: ask for ``application/json`` with the reply schema.
        max_side: shrink images whose longer side exceeds this (pixels); ``None`` never.
        image_format: ``"png"`` (lossless) or ``"jpeg"``.
        jpeg_quality: JPEG quality when ``image_format == "jpeg"``.
        timeout_s: timeout of one request, in [0.001, 86400] s (the SDK takes whole
            milliseconds: a shorter timeout would be sent as 0).
        deadline_s: overall budget of one call, retries and waits included; ``None`` none.
        max_retries: retries after the first request (429, 5xx, timeouts, connection errors).
        backoff_initial_s, backoff_multiplier, backoff_max_s: exponential backoff.
        max_server_delay_s: the longest server-requested wait (``retryDelay`` / ``Retry-After``)
            that is waited out; a longer one ends the call with `VLMRequestError`.
        api_version: Gemini API version for the default client; ``None`` the SDK default.
        record_dir: if set, every exchange is written there as a replay file.

    Numbers may be numpy scalars (``np.float32(0.5)``, ``np.int64(3)``): they are stored as
    the Python numbers they hold. Booleans are never numbers.
    """

    model: str = DEFAULT_MODEL
    temperature: float = 0.5
    thinking_budget: int | None = None
    max_output_tokens: int | None = None
    structured_output: bool = True
    max_side: int | None = 1280
    image_format: str = "png"
    jpeg_quality: int = 95
    timeout_s: float = 60.0
    deadline_s: float | None = 300.0
    max_retries: int = 4
    backoff_initial_s: float = 1.0
    backoff_multiplier: float = 2.0
    backoff_max_s: float = 32.0
    max_server_delay_s: float = 300.0
    api_version: str | None = None
    record_dir: str | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # numpy scalars -> the Python numbers they hold
            value = getattr(self, f.name)
            if isinstance(value, np.generic):
                object.__setattr__(self, f.name, value.item())

        def real(x) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

        def whole(x) -> bool:
            return isinstance(x, int) and not isinstance(x, bool)

        problems = []
        if not isinstance(self.model, str) or not self.model.strip():
            problems.append("model must be a non-empty model id")
        if not (real(self.temperature) and 0.0 <= self.temperature <= 2.0):
            problems.append(f"temperature must be in [0, 2], got {self.temperature}")
        if self.thinking_budget is not None and not (whole(self.thinking_budget) and self.thinking_budget >= -1):
            problems.append(f"thinking_budget must be an integer >= -1 or None, got {self.thinking_budget}")
        if self.max_output_tokens is not None and not (whole(self.max_output_tokens) and self.max_output_tokens >= 1):
            problems.append(f"max_output_tokens must be an integer >= 1 or None, got {self.max_output_tokens}")
        if self.max_side is not None and not (whole(self.max_side) and self.max_side >= 16):
            problems.append(f"max_side must be an integer >= 16 or None, got {self.max_side}")
        if not isinstance(self.image_format, str) or self.image_format.lower() not in ("png", "jpeg", "jpg"):
            problems.append(f"image_format must be 'png' or 'jpeg', got {self.image_format!r}")
        if not (whole(self.jpeg_quality) and 1 <= self.jpeg_quality <= 100):
            problems.append(f"jpeg_quality must be an integer in [1, 100], got {self.jpeg_quality}")
        if not (real(self.timeout_s) and MIN_TIMEOUT_S <= self.timeout_s <= MAX_TIMEOUT_S):
            problems.append(f"timeout_s must be a number in [{MIN_TIMEOUT_S}, {MAX_TIMEOUT_S}] s "
                            f"(the SDK takes whole milliseconds), got {self.timeout_s}")
        if self.deadline_s is not None and not (real(self.deadline_s) and self.deadline_s > 0):
            problems.append(f"deadline_s must be a finite number > 0 or None, got {self.deadline_s}")
        if not (whole(self.max_retries) and self.max_retries >= 0):
            problems.append(f"max_retries must be an integer >= 0, got {self.max_retries}")
        if not (real(self.backoff_initial_s) and real(self.backoff_max_s) and real(self.backoff_multiplier)
                and self.backoff_initial_s >= 0 and self.backoff_max_s >= 0 and self.backoff_multiplier >= 1):  # fmt: skip
            problems.append("backoff needs finite initial_s >= 0, max_s >= 0 and multiplier >= 1")
        if not (real(self.max_server_delay_s) and self.max_server_delay_s >= 0):
            problems.append(f"max_server_delay_s must be a finite number >= 0, got {self.max_server_delay_s}")
        if problems:
            raise GeminiConfigError("GeminiConfig: " + "; ".join(problems))

    def backoff_s(self, retry_index: int) -> float:
        """Wait before retry ``retry_index`` (0-based): min(max, initial * multiplier**k)."""
        return min(self.backoff_max_s, self.backoff_initial_s * self.backoff_multiplier**retry_index)


@dataclasses.dataclass(frozen=True)
class GeminiRequest:
    """A request ready to send: what the transport receives, plus its summary."""

    model: str
    contents: list[types.Content]
    config: types.GenerateContentConfig
    summary: RequestSummary

    def __repr__(self) -> str:  # the image bytes would flood a repr
        return f"GeminiRequest(model={self.model!r}, summary={self.summary!r})"


# ---------------------------------------------------------------------------------- transport
def _api_key_from_env() -> tuple[str, str]:
    for name in API_KEY_ENV_VARS:
        value = os.environ.get(name, "").strip()
        if value:
            return name, value
    raise MissingAPIKeyError(
        "no Gemini API key: set GEMINI_API_KEY (or GOOGLE_API_KEY) in the environment, or "
        "pass GeminiAnnotator(transport=...) (e.g. a replay) to run without the network"
    )


def client_from_env(
    *, api_version: str | None = None, http_options: types.HttpOptions | None = None
) -> Any:
    """A ``genai.Client`` with the API key from the environment (nothing is sent yet).

    ``http_options`` (e.g. an injected ``httpx_client``) are passed through; ``api_version``
    overrides theirs when given.
    """
    from google import genai

    name, key = _api_key_from_env()
    options = http_options.model_copy() if http_options is not None else types.HttpOptions()
    if api_version is not None:
        options.api_version = api_version
    log.debug("creating a Gemini client with the key from $%s", name)
    return genai.Client(api_key=key, http_options=options)


def sdk_transport(client: Any) -> Transport:
    """A transport that sends with ``client.models.generate_content``."""

    def send(model: str, contents: list[types.Content], config: types.GenerateContentConfig) -> Any:
        return client.models.generate_content(model=model, contents=contents, config=config)

    send.__qualname__ = "sdk_transport.send"
    return send


def _parse_duration_s(value: Any) -> float | None:
    """``"7s"`` / ``"1.5s"`` / ``{"seconds": 7, "nanos": 5e8}`` / ``7`` -> seconds."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str):
        match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*s?\s*", value)
        return float(match.group(1)) if match else None
    if isinstance(value, dict):
        try:
            seconds = float(value.get("seconds", 0) or 0)
            nanos = float(value.get("nanos", 0) or 0)
        except (TypeError, ValueError, OverflowError):  # a hint we cannot read: no hint
            return None
        total = seconds + nanos * 1e-9
        return total if math.isfinite(total) else None
    return None


def retry_delay_s(err: BaseException) -> float | None:
    """Server-requested wait before retrying, from ``google.rpc.RetryInfo`` or ``Retry-After``."""
    details = getattr(err, "details", None)
    body = details.get("error", details) if isinstance(details, dict) else None
    items = body.get("details", []) if isinstance(body, dict) else []
    for item in items if isinstance(items, list) else []:
        if isinstance(item, dict) and str(item.get("@type", "")).endswith("google.rpc.RetryInfo"):
            delay = _parse_duration_s(item.get("retryDelay"))
            if delay is not None:
                return delay
    headers = getattr(getattr(err, "response", None), "headers", None)
    if headers is not None:
        try:
            return _parse_duration_s(headers.get("retry-after"))
        except Exception:  # headers of an unknown shape: no server hint
            return None
    return None


def _is_retryable_code(code: int | None) -> bool:
    return code is not None and (code == 429 or 500 <= code <= 599)


# ---------------------------------------------------------------------------------- annotator
class GeminiAnnotator:
    """`Annotator` backed by Gemini Robotics-ER.

    Args:
        config: adapter settings.
        transport: ``(model, contents, config) -> response with .text``; default: the SDK
            client built from the environment's API key (`MissingAPIKeyError` if none).
        sleep, clock: injectable for tests (default ``time.sleep``, ``time.monotonic``).
    """

    def __init__(
        self,
        config: GeminiConfig | None = None,
        *,
        transport: Transport | None = None,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.config = config if config is not None else GeminiConfig()
        self._custom_transport = transport is not None
        self._transport = (
            transport
            if transport is not None
            else sdk_transport(client_from_env(api_version=self.config.api_version))
        )
        self._sleep = sleep
        self._clock = clock

    def __repr__(self) -> str:
        kind = "custom" if self._custom_transport else "sdk"
        return f"GeminiAnnotator(config={self.config!r}, transport={kind})"

    # ------------------------------------------------------------------ request
    def build_request(
        self, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None
    ) -> GeminiRequest:
        """The request for one call, built from SDK types; nothing is sent.

        Raises:
            ShapeError: an image that is not ``[H, W, 3]`` uint8, or with a side above
                ``MAX_IMAGE_SIDE`` (no annotation could describe it: refused before sending).
            AnnotationError: ``task`` or ``refine_description`` is not text.
        """
        cfg = self.config
        image_size = check_size(check_image_rgb(image_rgb), "image_rgb size")
        sent_size = resized_size(image_size, cfg.max_side)
        sent = resize_image(image_rgb, sent_size)
        data, mime_type = encode_image(sent, cfg.image_format, cfg.jpeg_quality)
        prompt = build_prompt(task, refine_description)
        contents = [
            types.Content(
                role="user",
                parts=[types.Part.from_bytes(data=data, mime_type=mime_type), types.Part.from_text(text=prompt)],
            )
        ]
        generation = types.GenerateContentConfig(
            temperature=cfg.temperature,
            max_output_tokens=cfg.max_output_tokens,
            thinking_config=(
                types.ThinkingConfig(thinking_budget=cfg.thinking_budget)
                if cfg.thinking_budget is not None
                else None
            ),
            response_mime_type="application/json" if cfg.structured_output else None,
            response_schema=response_schema() if cfg.structured_output else None,
            http_options=types.HttpOptions(
                timeout=int(round(cfg.timeout_s * 1000)),  # milliseconds
                retry_options=types.HttpRetryOptions(attempts=1),  # retries are ours
            ),
        )
        summary = RequestSummary(
            model=cfg.model,
            prompt_version=PROMPT_VERSION,
            task=task,
            refine_description=refine_description,
            image_size=image_size,
            sent_size=sent_size,
            mime_type=mime_type,
            image_sha256=sha256_hex(data),
        )
        return GeminiRequest(model=cfg.model, contents=contents, config=generation, summary=summary)

    # ------------------------------------------------------------------ sending
    def send(self, request: GeminiRequest, *, name: str | None = None) -> Exchange:
        """Send with retries; returns the raw exchange (reply text unparsed).

        Raises:
            VLMRequestError: a non-retryable answer, or retries / deadline spent on errors.
            VLMTimeoutError: the last failure was a timeout.
        """
        cfg = self.config
        start = self._clock()
        attempt = 0
        while True:
            attempt += 1
            try:
                response = self._transport(request.model, request.contents, request.config)
            except genai_errors.APIError as err:
                _scrub(err)
                code = err.code
                if not _is_retryable_code(code):
                    raise VLMRequestError(
                        f"Gemini request failed with {code} {err.status}: {cut(str(err.message), 300)} "
                        f"(not retried; model={request.model!r})",
                        code=code, status=err.status, attempts=attempt,
                    ) from _clean_cause(err)
                failure, server_delay = err, retry_delay_s(err)
                reason = f"{code} {err.status}"
            except _TIMEOUT_EXC as err:
                _scrub(err)
                failure, server_delay, reason = err, None, f"timeout after {cfg.timeout_s} s"
            except _CONNECT_EXC as err:
                _scrub(err)
                failure, server_delay, reason = err, None, f"connection failed ({type(err).__name__})"
            except Exception as err:  # noqa: BLE001 - e.g. a 200 whose body is not JSON: typed, not retried
                _scrub(err)
                raise VLMRequestError(
                    f"Gemini request failed: the answer could not be read ({type(err).__name__}: "
                    f"{cut(str(err), 200)}); not retried; model={request.model!r}",
                    code=getattr(err, "code", None) if isinstance(getattr(err, "code", None), int) else None,
                    status=None, attempts=attempt,
                ) from _clean_cause(err)
            else:
                elapsed = self._clock() - start
                log.info("Gemini %s answered in %.2f s (%d attempt(s))", request.model, elapsed, attempt)
                try:
                    return _exchange(request, response, attempt, elapsed, name)
                except Exception as err:  # noqa: BLE001 - a response object whose fields cannot be read
                    _scrub(err)
                    raise VLMRequestError(
                        f"Gemini answered, but the response could not be read ({type(err).__name__}: "
                        f"{cut(str(err), 200)}); model={request.model!r}",
                        code=None, status=None, attempts=attempt,
                    ) from _clean_cause(err)

            elapsed = self._clock() - start
            if attempt > cfg.max_retries:
                self._give_up(failure, reason, attempt, elapsed, "retries exhausted")
            delay = cfg.backoff_s(attempt - 1)
            if server_delay is not None and math.isfinite(server_delay) and server_delay > cfg.max_server_delay_s:
                self._give_up(
                    failure, reason, attempt, elapsed,
                    f"the server asks to wait {server_delay:.1f} s before retrying, more than "
                    f"max_server_delay_s={cfg.max_server_delay_s} s (raise it to wait that long)",
                )
            if server_delay is not None:
                delay = max(delay, server_delay)
            if not math.isfinite(delay) or delay < 0:
                delay = cfg.backoff_s(attempt - 1)  # a server hint that is not a usable number
            if cfg.deadline_s is not None and elapsed + delay > cfg.deadline_s:
                self._give_up(
                    failure, reason, attempt, elapsed,
                    f"waiting {delay:.1f} s more would pass the {cfg.deadline_s} s deadline",
                )
            log.warning(
                "Gemini request attempt %d/%d failed (%s); retrying in %.1f s%s",
                attempt, cfg.max_retries + 1, reason, delay,
                " (server-requested)" if server_delay is not None and delay == server_delay else "",
            )
            self._sleep(delay)

    def _give_up(self, failure: BaseException, reason: str, attempts: int, elapsed: float, why: str) -> None:
        message = f"Gemini request failed after {attempts} attempt(s) in {elapsed:.1f} s: {reason}; {why}"
        if isinstance(failure, _TIMEOUT_EXC):
            raise VLMTimeoutError(message, attempts=attempts, elapsed_s=elapsed) from _clean_cause(failure)
        code = getattr(failure, "code", None)
        raise VLMRequestError(
            message, code=code, status=getattr(failure, "status", None), attempts=attempts
        ) from _clean_cause(failure)

    # ------------------------------------------------------------------ Annotator
    def annotate(
        self, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None
    ) -> Annotation:
        """One request; the reply parsed into an `Annotation` with original-image pixels.

        Raises:
            AnnotationError: the reply does not hold a valid annotation (names the field).
            VLMRequestError, VLMTimeoutError: see `send`.
        """
        request = self.build_request(image_rgb, task, refine_description=refine_description)
        exchange = self.send(request)
        if self.config.record_dir is not None:
            self._record(exchange)
        return exchange.parse()

    def _record(self, exchange: Exchange) -> Path:
        directory = Path(self.config.record_dir)  # type: ignore[arg-type]
        try:  # the name may come from a caller: it stays inside record_dir
            untrusted.check_name(exchange.name, what="exchange name")
        except untrusted.InputError as err:
            raise ReplayError(f"{err}; record_dir={str(directory)!r}") from None
        path = exchange.save(directory / f"{exchange.name}.json")
        log.info("recorded the exchange to %s", path)
        return path


def _scrub(err: BaseException) -> None:
    """Redact secrets from an exception in place (its args, message and details), so that a
    chained traceback cannot show a key the server echoed back."""
    try:
        err.args = tuple(redact_tree(a) for a in err.args)
        for attr in ("message", "status", "details"):
            if hasattr(err, attr) and not callable(getattr(err, attr)):
                setattr(err, attr, redact_tree(getattr(err, attr)))
    except Exception:  # noqa: BLE001 - an exception type with read-only fields
        pass


def _clean_cause(err: BaseException) -> BaseException | None:
    """``err`` to chain from, or None when its rendering still holds a secret."""
    try:
        text = str(err)
    except Exception:  # noqa: BLE001
        return None
    return err if redact(text) == text else None


def _exchange(request: GeminiRequest, response: Any, attempts: int, elapsed: float, name: str | None) -> Exchange:
    """The exchange with the reply text as it came: it is parsed raw (redacting first could
    change the answer, ``key=\\"A\\"`` in a label), and redacted where it leaves the process
    (`Exchange.save`, its repr, error messages, logs)."""
    text = getattr(response, "text", None)
    finish_reason = None
    candidates = getattr(response, "candidates", None)
    if candidates:
        reason = getattr(candidates[0], "finish_reason", None)
        finish_reason = getattr(reason, "value", None) or (str(reason) if reason is not None else None)
    if name is None:
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
        name = f"{stamp}-{(request.summary.image_sha256 or '')[:8]}"
    return Exchange(
        name=name,
        request=request.summary,
        reply_text=text if isinstance(text, str) else None,
        attempts=attempts,
        elapsed_s=elapsed,
        finish_reason=finish_reason,
    )
