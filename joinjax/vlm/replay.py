"""Recorded VLM exchanges and the annotator that replays them.

An exchange file is one JSON object (the shape `GeminiAnnotator` writes with ``record_dir``)::

    {"name": "lift_box_wide_good",
     "request": {"model": "...", "prompt_version": "join-phase1/1",
                 "task": "Help lift the box onto the cutting board", "refine_description": null,
                 "image_size": [1280, 720], "sent_size": [1280, 720], "mime_type": "image/png",
                 "image_sha256": "..."},
     "reply_text": "<the raw text the model returned>",
     "attempts": 1, "elapsed_s": 3.2,
     "expected": {...}}          # optional: what a test expects the reply to parse into

The reply is parsed at replay time with the same parser as a live reply, so a recorded file
exercises exactly the code path of the robot. Nothing in a record is secret: the API key is
never part of a request summary, and `Exchange.save` redacts every string it writes (the
reply included), value by value, so the file stays valid JSON. In memory an `Exchange` holds
the reply as it came (it is parsed raw); its repr is redacted.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from joinjax import untrusted
from joinjax.vlm.errors import AnnotationError, ReplayError
from joinjax.vlm.image import check_image_rgb
from joinjax.vlm.parse import parse_reply
from joinjax.vlm.prompts import PROMPT_VERSION
from joinjax.vlm.redact import redact, redact_tree
from joinjax.vlm.schema import Annotation

__all__ = ["RequestSummary", "Exchange", "ReplayAnnotator", "load_exchange"]


class RequestSummary(BaseModel):
    """What was asked: enough to check a replay matches its call, never the image or key."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: str
    prompt_version: str = PROMPT_VERSION
    task: str
    refine_description: str | None = None
    image_size: tuple[int, int]  # (width, height) of the original image
    sent_size: tuple[int, int]  # (width, height) of the image sent (after any resize)
    mime_type: str = "image/png"
    image_sha256: str | None = None  # of the bytes sent


class Exchange(BaseModel):
    """One request summary and the raw reply text (``None`` when the reply held no text).

    ``reply_text`` is the reply as the model gave it (a live exchange is not redacted before it
    is parsed); ``repr`` / ``str`` and `save` redact it.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    request: RequestSummary
    reply_text: str | None
    attempts: int | None = None
    elapsed_s: float | None = None
    finish_reason: str | None = None
    expected: dict[str, Any] | None = None

    def parse(self, image_size: tuple[int, int] | None = None) -> Annotation:
        """The reply as an `Annotation` with pixels of ``image_size`` (default: recorded)."""
        size = tuple(image_size) if image_size is not None else self.request.image_size
        if not (self.reply_text or "").strip() and self.finish_reason:
            raise AnnotationError(
                "reply", "a JSON object with the Phase 1 fields", None,
                detail=f"the reply holds no text (finish_reason={self.finish_reason})",
            )
        return parse_reply(self.reply_text, image_size=size, sent_size=self.request.sent_size)

    def __repr__(self) -> str:
        return redact(super().__repr__())

    def __str__(self) -> str:
        return redact(super().__str__())

    def save(self, path: str | Path) -> Path:
        """Write the exchange as indented JSON, atomically and with secrets redacted; returns the path.

        Each string value (and mapping key) is redacted before the data is serialised, never the
        serialised text, so a replacement cannot break the JSON (an escaped quote after
        ``key=``); non-finite numbers are written as ``null``.

        Raises:
            ReplayError: the folder cannot be created or the file cannot be written (names the path).
        """
        data = redact_tree(json.loads(self.model_dump_json(exclude_none=False)))
        text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        try:
            return untrusted.atomic_write_text(path, text, what="exchange file")
        except untrusted.InputError as err:
            raise ReplayError(str(err)) from None


def load_exchange(path: str | Path) -> Exchange:
    """Read one exchange file (raises `ReplayError` naming the file when malformed)."""
    path = Path(path)
    try:
        data = untrusted.load_json(untrusted.read_text(path, what="exchange file"), source=str(path))
        return Exchange.model_validate(data)
    except untrusted.InputError as err:
        raise ReplayError(f"cannot read exchange file {err}") from None
    except (ValidationError, ValueError, TypeError) as err:
        raise ReplayError(f"cannot read exchange file {path}: {untrusted.cut(str(err), 300)}") from None


class ReplayAnnotator:
    """An `Annotator` that answers from recorded exchanges instead of the network.

    ``annotate`` returns the next record in order (file-name order, or the order of
    ``names``); ``annotate_named`` picks a record by name. With ``check_request`` (default)
    the call's task, refine description and image size must match the recorded request, so
    a replay cannot silently answer a different question.
    """

    def __init__(self, exchanges: Iterable[Exchange], *, check_request: bool = True):
        self._exchanges = list(exchanges)
        names = [e.name for e in self._exchanges]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ReplayError(f"duplicate exchange names: {duplicates}")
        self._by_name = {e.name: e for e in self._exchanges}
        self._next = 0
        self.check_request = check_request

    @classmethod
    def from_dir(
        cls, directory: str | Path, names: Sequence[str] | None = None, *, check_request: bool = True
    ) -> ReplayAnnotator:
        """Load every ``*.json`` exchange in ``directory`` (or only ``names``, in that order)."""
        directory = Path(directory)
        if not directory.is_dir():
            raise ReplayError(f"replay directory {directory} does not exist")
        loaded = {e.name: e for e in (load_exchange(p) for p in sorted(directory.glob("*.json")))}
        if names is None:
            return cls(loaded.values(), check_request=check_request)
        missing = [n for n in names if n not in loaded]
        if missing:
            raise ReplayError(
                f"no exchange named {missing} in {directory}; available: {sorted(loaded)}"
            )
        return cls((loaded[n] for n in names), check_request=check_request)

    @property
    def names(self) -> list[str]:
        return [e.name for e in self._exchanges]

    @property
    def remaining(self) -> int:
        return len(self._exchanges) - self._next

    def exchange(self, name: str) -> Exchange:
        try:
            return self._by_name[name]
        except KeyError:
            raise ReplayError(f"no exchange named {name!r}; available: {self.names}") from None

    def reset(self) -> None:
        """Start the ordered replay from the first record again."""
        self._next = 0

    def annotate(
        self, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None
    ) -> Annotation:
        if self._next >= len(self._exchanges):
            raise ReplayError(f"replay exhausted: all {len(self._exchanges)} exchanges were used")
        exchange = self._exchanges[self._next]
        self._next += 1
        return self._answer(exchange, image_rgb, task, refine_description)

    def annotate_named(
        self, name: str, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None
    ) -> Annotation:
        return self._answer(self.exchange(name), image_rgb, task, refine_description)

    def _answer(
        self, exchange: Exchange, image_rgb: np.ndarray, task: str, refine_description: str | None
    ) -> Annotation:
        image_size = check_image_rgb(image_rgb)
        if self.check_request:
            _check_matches(exchange, image_size, task, refine_description)
        return exchange.parse(image_size)

    def __repr__(self) -> str:
        return f"ReplayAnnotator({len(self._exchanges)} exchanges, next={self._next})"


def _check_matches(
    exchange: Exchange, image_size: tuple[int, int], task: str, refine_description: str | None
) -> None:
    request = exchange.request
    problems = []
    if task.strip() != request.task.strip():
        problems.append(f"task {task!r} != recorded {request.task!r}")
    if (refine_description or None) != (request.refine_description or None):
        problems.append(
            f"refine_description {refine_description!r} != recorded {request.refine_description!r}"
        )
    if tuple(image_size) != tuple(request.image_size):
        problems.append(f"image size {image_size} != recorded {tuple(request.image_size)}")
    if problems:
        raise ReplayError(f"exchange {exchange.name!r} does not match the call: " + "; ".join(problems))
