"""Phase 1 of JOIN: the annotation schema and the annotators that produce it.

* `Annotation`, `Mode`, `MotionType`, `beta_for_motion_type`, the `Annotator` protocol;
* `GeminiAnnotator` / `GeminiConfig`: Gemini Robotics-ER over google-genai (the only code in
  joinjax that talks to the network; imported lazily, it needs the ``vlm`` extra);
* `ReplayAnnotator` / `Exchange`: recorded request / reply files, for tests and offline runs;
* `parse_reply`: the tolerant reply parser both share.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from joinjax.vlm.errors import (
    AnnotationError,
    MissingAPIKeyError,
    ReplayError,
    VLMError,
    VLMRequestError,
    VLMTimeoutError,
)
from joinjax.vlm.image import normalized_to_pixel, pixel_to_normalized
from joinjax.vlm.parse import parse_reply
from joinjax.vlm.prompts import PROMPT_VERSION, build_prompt
from joinjax.vlm.replay import Exchange, ReplayAnnotator, RequestSummary, load_exchange
from joinjax.vlm.schema import Annotation, Annotator, Mode, MotionType, beta_for_motion_type

if TYPE_CHECKING:
    from joinjax.vlm.gemini import GeminiAnnotator, GeminiConfig, GeminiRequest

_LAZY = {"GeminiAnnotator", "GeminiConfig", "GeminiRequest"}

__all__ = [
    "PROMPT_VERSION",
    "Annotation",
    "AnnotationError",
    "Annotator",
    "Exchange",
    "GeminiAnnotator",
    "GeminiConfig",
    "GeminiRequest",
    "MissingAPIKeyError",
    "Mode",
    "MotionType",
    "ReplayAnnotator",
    "ReplayError",
    "RequestSummary",
    "VLMError",
    "VLMRequestError",
    "VLMTimeoutError",
    "beta_for_motion_type",
    "build_prompt",
    "load_exchange",
    "normalized_to_pixel",
    "parse_reply",
    "pixel_to_normalized",
]


def __getattr__(name: str) -> Any:  # google-genai is imported only when Gemini is used
    if name in _LAZY:
        from joinjax.vlm import gemini

        return getattr(gemini, name)
    raise AttributeError(f"module 'joinjax.vlm' has no attribute {name!r}")
