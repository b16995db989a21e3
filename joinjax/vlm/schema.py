"""The Phase 1 annotation: what the VLM (or an oracle, or a replay) tells the planner.

Paper Section 4.1: a discrete mode m, a target pixel u* with a richer description l+, a motion
type mu, a camera-frame unit linear direction d_v (if mu != rotational) and a unit rotation axis
d_w (if mu != linear), plus a trajectory polyline kept for pictures only.

Conventions
-----------
* Pixels are OpenCV pixel coordinates of the image the annotation refers to (the original
  image, not a resized copy sent to a service): ``(u, v)`` = (column, row), integer values at
  pixel centres, so the image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.
* Directions are in the OpenCV optical frame of the camera that took the image
  (x right, y down, z forward), re-normalised to unit length.

Validation failures raise `AnnotationError` (a ``ValueError``) naming the field, never a raw
pydantic ``ValidationError``: ``Annotation(...)``, ``Annotation.model_validate(...)`` and
``Annotation.model_validate_json(...)`` all convert.
"""

from __future__ import annotations

import enum
import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from joinjax.camera import MAX_IMAGE_SIDE, PIXEL_SLACK
from joinjax.scores import MOTION_BETAS
from joinjax.vlm.errors import AnnotationError

__all__ = [
    "Mode",
    "MotionType",
    "Annotation",
    "Annotator",
    "beta_for_motion_type",
    "requires_linear",
    "requires_angular",
]

_ZERO_NORM = 1e-9  # a direction shorter than this carries no direction
_PIXEL_SLACK = PIXEL_SLACK  # float round-off allowed at the image border


class Mode(enum.StrEnum):
    """Whether both arms hold the same object or each holds its own."""

    SAME_OBJECT = "same_object"
    DIFFERENT_OBJECT = "different_object"


class MotionType(enum.StrEnum):
    """Which of translation / rotation dominates the task motion (paper Section 4.1)."""

    LINEAR = "linear"
    MIXED_LINEAR = "mixed_linear"
    BALANCED = "balanced"
    MIXED_ROTATIONAL = "mixed_rotational"
    ROTATIONAL = "rotational"


#: `joinjax.scores.MOTION_BETAS` (the one table), keyed by the enum (a key that is no motion type fails here)
_BETAS: dict[MotionType, tuple[float, float]] = {MotionType(k): v for k, v in MOTION_BETAS.items()}


def beta_for_motion_type(motion_type: MotionType | str) -> tuple[float, float]:
    """Weights ``(beta_v, beta_w)`` of w_cmb = beta_v w_dir(J_p, d_v) + beta_w w_dir(J_r, d_w).

    Paper Section 4.3: linear (1, 0), mixed_linear (0.7, 0.3), balanced (0.5, 0.5),
    mixed_rotational (0.3, 0.7), rotational (0, 1).
    """
    try:
        return _BETAS[MotionType(motion_type)]
    except ValueError:
        raise AnnotationError(
            "motion_type", f"one of {[m.value for m in MotionType]}", motion_type
        ) from None


def requires_linear(motion_type: MotionType | str) -> bool:
    """True when the motion type needs ``d_cam_linear`` (every type but rotational)."""
    return MotionType(motion_type) is not MotionType.ROTATIONAL


def requires_angular(motion_type: MotionType | str) -> bool:
    """True when the motion type needs ``d_cam_angular`` (every type but linear)."""
    return MotionType(motion_type) is not MotionType.LINEAR


def _custom(field: str, expected: str, got: Any) -> PydanticCustomError:
    # The context carries the field name: errors raised in a model validator have no loc.
    return PydanticCustomError(
        "annotation",
        "{field}: expected {expected}",
        {"field": field, "expected": expected, "got": got},
    )


def _to_annotation_error(err: ValidationError) -> AnnotationError:
    errors = err.errors(include_url=False)
    first = errors[0]
    ctx = first.get("ctx") or {}
    if isinstance(ctx.get("error"), AnnotationError):
        # model_validate runs the overridden __init__, which already converted.
        return ctx["error"]
    field = _error_field(first)
    if first["type"] == "annotation":
        expected, got = ctx["expected"], ctx.get("got")
    elif first["type"] == "missing":
        expected, got = "a value (the field is required)", None
    elif first["msg"].startswith("Input should be "):
        expected, got = first["msg"].removeprefix("Input should be "), first.get("input")
    else:
        expected, got = f"a valid value ({first['msg']})", first.get("input")
    others = sorted({_error_field(e) for e in errors[1:]} - {field})
    detail = f"also invalid: {', '.join(others)}" if others else None
    return AnnotationError(field, expected, got, detail=detail)


def _error_field(error: Any) -> str:
    if error["type"] == "annotation":
        return str(error["ctx"]["field"])
    loc = error.get("loc") or ("annotation",)
    return str(loc[0])


class Annotation(BaseModel):
    """Phase 1 output for one image (immutable; JSON round-trips via ``model_dump_json``).

    Fields:
        mode: same_object / different_object.
        target_pixel: ``(u, v)`` of the complement contact region, pixels of the image.
        target_description: l+, kept for the close-range refinement and the Phase 3 prompt.
        motion_type: linear ... rotational; sets ``(beta_v, beta_w)``.
        d_cam_linear: unit main translation direction, camera optical frame; required unless
            rotational.
        d_cam_angular: unit main rotation axis (right-hand rule), camera optical frame;
            required unless linear.
        trajectory_px: ``((u, v), ...)`` polyline of the manipulated object, pictures only.
        image_size: ``(width, height)`` of the image the pixels refer to.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    image_size: tuple[int, int]
    mode: Mode
    target_pixel: tuple[float, float]
    target_description: str
    motion_type: MotionType
    d_cam_linear: tuple[float, float, float] | None = None
    d_cam_angular: tuple[float, float, float] | None = None
    trajectory_px: tuple[tuple[float, float], ...] = ()

    # ------------------------------------------------------------------ conversion to AnnotationError
    def __init__(self, /, *args: Any, **data: Any) -> None:
        if args:  # pydantic's own message names neither the fields nor their order
            raise TypeError(f"Annotation takes keyword arguments only ({', '.join(f'{k}=...' for k in type(self).model_fields)}), "
                            f"got {len(args)} positional")  # fmt: skip
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise _to_annotation_error(err) from None

    @classmethod
    def model_validate(cls, obj: Any, **kwargs: Any) -> Annotation:  # type: ignore[override]
        try:
            return super().model_validate(obj, **kwargs)
        except ValidationError as err:
            raise _to_annotation_error(err) from None

    @classmethod
    def model_validate_json(cls, json_data: str | bytes, **kwargs: Any) -> Annotation:  # type: ignore[override]
        try:
            return super().model_validate_json(json_data, **kwargs)
        except ValidationError as err:
            raise _to_annotation_error(err) from None

    # ------------------------------------------------------------------ field checks
    @field_validator("image_size")
    @classmethod
    def _check_image_size(cls, value: tuple[int, int]) -> tuple[int, int]:
        if not all(0 < side <= MAX_IMAGE_SIDE for side in value):
            raise _custom("image_size", f"(width, height) with both > 0 and at most {MAX_IMAGE_SIDE} pixels", value)
        return value

    @field_validator("target_description")
    @classmethod
    def _check_description(cls, value: str) -> str:
        value = value.strip()
        if not value:
            raise _custom("target_description", "a non-empty description of the target", value)
        return value

    @field_validator("target_pixel")
    @classmethod
    def _check_pixel_finite(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not all(math.isfinite(c) for c in value):
            raise _custom("target_pixel", "finite (u, v) pixel coordinates", value)
        return value

    @field_validator("d_cam_linear", "d_cam_angular")
    @classmethod
    def _normalise(cls, value: tuple[float, float, float] | None, info: Any) -> Any:
        if value is None:
            return None
        try:
            v = np.asarray(value, dtype=np.float64)
        except OverflowError:  # integers beyond float64
            raise _custom(info.field_name, "a finite camera-frame 3-vector (numbers within float range)", value) from None
        if not np.all(np.isfinite(v)):
            raise _custom(info.field_name, "a finite camera-frame 3-vector (no NaN / inf)", value)
        # scale by the largest component first: |v| of (1e200, 1e200, 0) overflows to inf,
        # and v / inf would silently become the zero vector
        with np.errstate(over="ignore"):  # an overflowing norm is handled just below
            norm = float(np.linalg.norm(v))
        if not math.isfinite(norm):
            v = v / float(np.max(np.abs(v)))
            norm = float(np.linalg.norm(v))
        if norm < _ZERO_NORM:
            raise _custom(info.field_name, "a nonzero camera-frame 3-vector", value)
        return tuple(float(c) for c in v / norm)

    @field_validator("trajectory_px")
    @classmethod
    def _check_trajectory_finite(cls, value: tuple[tuple[float, float], ...]) -> Any:
        if not all(math.isfinite(c) for point in value for c in point):
            raise _custom("trajectory_px", "finite (u, v) pixel coordinates", value)
        return value

    @model_validator(mode="after")
    def _check_cross_fields(self) -> Annotation:
        width, height = self.image_size
        if not _inside(self.target_pixel, width, height):
            raise _custom(
                "target_pixel",
                f"a pixel inside the {width}x{height} image "
                f"(u in [-0.5, {width - 0.5}], v in [-0.5, {height - 0.5}])",
                self.target_pixel,
            )
        for point in self.trajectory_px:
            if not _inside(point, width, height):
                raise _custom(
                    "trajectory_px", f"pixels inside the {width}x{height} image", point
                )
        if requires_linear(self.motion_type) and self.d_cam_linear is None:
            raise _custom(
                "d_cam_linear",
                f"a camera-frame linear direction, required for motion type "
                f"'{self.motion_type.value}' (it may be omitted only when rotational)",
                None,
            )
        if requires_angular(self.motion_type) and self.d_cam_angular is None:
            raise _custom(
                "d_cam_angular",
                f"a camera-frame rotation axis, required for motion type "
                f"'{self.motion_type.value}' (it may be omitted only when linear)",
                None,
            )
        return self

    # ------------------------------------------------------------------ views
    @property
    def uv(self) -> np.ndarray:
        """Target pixel as a float64 array ``[u, v]``."""
        return np.asarray(self.target_pixel, dtype=np.float64)

    @property
    def beta(self) -> tuple[float, float]:
        """``(beta_v, beta_w)`` for this annotation's motion type."""
        return beta_for_motion_type(self.motion_type)

    def d_cam_linear_array(self) -> np.ndarray:
        """``d_cam_linear`` as a float64 array, zeros when absent (beta_v is then 0)."""
        return np.zeros(3) if self.d_cam_linear is None else np.asarray(self.d_cam_linear)

    def d_cam_angular_array(self) -> np.ndarray:
        """``d_cam_angular`` as a float64 array, zeros when absent (beta_w is then 0)."""
        return np.zeros(3) if self.d_cam_angular is None else np.asarray(self.d_cam_angular)


def _inside(point: tuple[float, float], width: int, height: int) -> bool:
    u, v = point
    lo = -0.5 - _PIXEL_SLACK
    return lo <= u <= width - 0.5 + _PIXEL_SLACK and lo <= v <= height - 0.5 + _PIXEL_SLACK


@runtime_checkable
class Annotator(Protocol):
    """Anything that turns one RGB image and a task into an `Annotation`.

    ``refine_description`` is the ``target_description`` of the first (wide-view) call; the
    close-range call passes it so the annotator re-finds the same region.
    """

    def annotate(
        self, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None
    ) -> Annotation: ...
