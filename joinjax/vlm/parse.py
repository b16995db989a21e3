"""Tolerant reading of a Phase 1 reply into a validated `Annotation`.

Tolerant of the *shape* of a reply: JSON alone, JSON in a ``` fence, JSON with prose before
or after, a one-element list around the object, an earlier object that is not the answer
(a reasoning step, an example: the first object holding ``mode``, ``motion_type`` and
``point`` is read), key aliases, and case / space / hyphen variants of the keys
("Motion Type", "motion-type") and of the enum names ("Mixed Linear"). Strict about its
*content*: a key given twice in one object (on every path, prose included), a point outside
0-1000, a zero or NaN vector where the motion type needs it, an unknown motion type, a
missing field or a refusal raise `AnnotationError` naming the field.

Two leniencies are deliberate and logged: a vector the motion type does not use that comes
back as all zeros is read as absent (models write [0, 0, 0] for "none"), and an invalid
trajectory (pictures only, never consumed by the planner) is dropped rather than failing
the annotation.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from typing import Any

from joinjax import untrusted
from joinjax.camera import MAX_IMAGE_SIDE
from joinjax.errors import ShapeError
from joinjax.vlm.errors import AnnotationError
from joinjax.vlm.image import check_size, normalized_to_pixel
from joinjax.vlm.redact import get_logger, redact_secrets
from joinjax.vlm.schema import Annotation, Mode, MotionType, requires_angular, requires_linear

__all__ = ["parse_reply", "extract_json", "normalize_enum_name"]

log = get_logger(__name__)

#: longest reply parsed (characters); a Phase 1 answer is a few hundred
MAX_REPLY_CHARS = 100_000
#: how many ``{`` / ``[`` positions are tried as the start of the JSON value in prose
MAX_JSON_STARTS = 64

_FENCE = re.compile(r"```[ \t]*([A-Za-z0-9_-]*)[ \t]*\n?(.*?)```", re.DOTALL)

_ALIASES: dict[str, tuple[str, ...]] = {
    "mode": ("mode",),
    "point": ("point", "target_point", "target_pixel"),
    "label": ("label", "target_description", "description"),
    "motion_type": ("motion_type", "motiontype", "motion"),
    "d_cam_linear": ("d_cam_linear", "linear_direction", "d_linear"),
    "d_cam_angular": ("d_cam_angular", "rotation_axis", "angular_axis", "d_angular"),
    "trajectory": ("trajectory", "trajectory_points", "polyline"),
}

_POINT_EXPECTED = "reply key 'point' as [y, x] with numbers in 0..1000 (normalised to the image)"


def _excerpt(text: str, limit: int = 160) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def extract_json(text: str | None) -> dict[str, Any]:
    """The reply's JSON object, wherever it sits in the text.

    Candidates, in order: the whole text; each ``` fenced block; each decodable ``{`` or ``[``
    value in the text (prose before or after is ignored; positions inside an object already
    read are not tried again; at most `MAX_JSON_STARTS` positions are tried). A list whose
    first element is an object stands for its objects (Gemini's pointing answers are lists).
    The first candidate object holding the Phase 1 required keys (``mode``, ``motion_type``
    and ``point``, any spelling or alias) is returned, with a warning when an earlier object
    was passed over; when none holds them all, the first object is (and the parser then
    names the missing field).

    Raises:
        AnnotationError: field ``"reply"``, when no JSON object is found (empty reply,
            refusal, truncated output), or a candidate gives a key twice (on every path:
            JSON would silently keep the last) or is nested too deep.
    """
    if text is not None and not isinstance(text, str):
        raise AnnotationError("reply", "the reply text (a string)", type(text).__name__)
    if text is None or not text.strip():
        raise AnnotationError("reply", "a JSON object with the Phase 1 fields", None,
                              detail="the reply is empty")
    if len(text) > MAX_REPLY_CHARS:
        raise AnnotationError("reply", f"a reply of at most {MAX_REPLY_CHARS} characters", None,
                              detail=f"the reply has {len(text)}; refusing to parse it")
    first: dict[str, Any] | None = None
    for obj in _candidate_objects(text):
        if _holds_annotation(obj):
            if first is not None:
                log.warning("reply holds an earlier JSON object without all of %s (a reasoning step, an example?); "
                            "using the first object that has them", "/".join(_REQUIRED))  # fmt: skip
            return obj
        if first is None:
            first = obj
    if first is not None:
        return first
    raise AnnotationError(
        "reply",
        "a JSON object with the Phase 1 fields",
        None,
        detail=f"no JSON object found; the model replied: {_excerpt(text)!r}",
    )


def _refused(err: untrusted.InputError) -> AnnotationError | None:
    """The `AnnotationError` for a candidate that must fail the reply (not just be skipped)."""
    if "nested deeper" in str(err) or "more than" in str(err) or "duplicate key" in str(err):
        return AnnotationError("reply", "a flat JSON object with the Phase 1 fields", None, detail=str(err))
    return None


def _candidate_objects(text: str) -> Iterator[dict[str, Any]]:
    """The candidate objects of `extract_json`, in its order (lazily: the first answer ends it)."""
    for k, candidate in enumerate([text.strip()] + [m.group(2).strip() for m in _FENCE.finditer(text)]):
        try:
            value = untrusted.load_json(candidate, source="reply", allow_nan=True)
        except untrusted.InputError as err:
            refused = _refused(err)
            if refused is not None:
                raise refused from None
            continue
        objects = _as_objects(value)
        yield from objects
        if k == 0 and objects:
            return  # the whole text is that JSON value: nothing lies outside it
    # the same duplicate-key hook as untrusted.load_json, so prose gets the same verdict
    decoder = json.JSONDecoder(object_pairs_hook=untrusted._no_duplicates("reply"))
    tried, end = 0, 0
    for match in re.finditer(r"[\[{]", text):
        if match.start() < end:
            continue  # inside a value already read
        if tried >= MAX_JSON_STARTS:
            break
        tried += 1
        try:
            value, stop = decoder.raw_decode(text, match.start())
            untrusted.check_tree(value, source="reply")
        except untrusted.InputError as err:
            if "duplicate key" in str(err):
                raise _refused(err) from None
            continue  # too deep / too large here: not the answer (as before); the fenced path refuses it
        except (json.JSONDecodeError, RecursionError, ValueError):
            continue
        objects = _as_objects(value)
        if objects:
            end = stop
            yield from objects


def _as_objects(value: Any) -> list[dict[str, Any]]:
    """The candidate objects a JSON value stands for: an object, or a list's objects when its
    first element is one (a list of several logs a warning)."""
    if isinstance(value, dict):
        return [value]
    if isinstance(value, list) and value and isinstance(value[0], dict):
        objects = [v for v in value if isinstance(v, dict)]
        if len(value) > 1:
            log.warning("reply holds a list of %d values; reading its objects in order", len(value))
        return objects
    return []


#: reply keys an answer must hold (`extract_json` prefers the first object holding them all)
_REQUIRED = ("mode", "motion_type", "point")


def _spelling(key: Any) -> str:
    """A reply key in the spelling of `_ALIASES`: ``" Motion Type"`` / ``"motion-type"`` ->
    ``"motion_type"``."""
    return re.sub(r"[\s\-]+", "_", str(key).strip().lower())


def _holds_annotation(obj: dict[str, Any]) -> bool:
    spellings = {_spelling(k) for k in obj}
    return all(not spellings.isdisjoint(_ALIASES[key]) for key in _REQUIRED)


def normalize_enum_name(value: Any) -> Any:
    """``"Mixed Linear"`` / ``"mixed-linear"`` / ``" MIXED_LINEAR "`` -> ``"mixed_linear"``."""
    if not isinstance(value, str):
        return value
    return re.sub(r"[\s\-]+", "_", value.strip().lower())


#: the `Annotation` field each reply key fills (named by an ambiguity error)
_FIELDS = {"point": "target_pixel", "label": "target_description", "trajectory": "trajectory_px"}


def _get(obj: dict[str, Any], key: str) -> tuple[bool, Any]:
    """The value of reply key ``key`` under any of its spellings: case, spaces and hyphens
    (``"Motion Type"``, ``"motion-type"``, ``" MOTION_TYPE "``), and aliases (`_ALIASES`).

    Two spellings with different values (``point`` and ``Point``; ``point`` and ``target_pixel``)
    are ambiguous and refused, except for the label, where the first alias is the description
    asked for and another one (``description``) is commonly prose added beside it."""
    found = [(k, v) for k, v in obj.items() if _spelling(k) in _ALIASES[key]]
    if not found:
        return False, None
    found.sort(key=lambda kv: _ALIASES[key].index(_spelling(kv[0])))  # stable: the reply's order within an alias
    first = found[0]
    clash = [k for k, v in found[1:] if v != first[1]
             and (key != "label" or _spelling(k) == _spelling(first[0]))]  # fmt: skip
    if clash:
        raise AnnotationError(_FIELDS.get(key, key), f"one value for reply key '{key}'", None,
                              detail=f"the reply gives it as {first[0]!r} and as {clash[0]!r} with different values; "
                                     "ambiguous")  # fmt: skip
    return True, first[1]


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _is_finite(x: int | float) -> bool:
    """A finite float; a JSON integer too large for a float (``1e400`` as digits) is not."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def _size(value: Any, field: str) -> tuple[int, int]:
    try:
        return check_size(value, field)
    except ShapeError:
        raise AnnotationError(field, f"(width, height) of whole pixels in [1, {MAX_IMAGE_SIDE}]", value) from None


def _read_point(raw: Any, sent_size: tuple[int, int], image_size: tuple[int, int], field: str) -> tuple[float, float]:
    """Gemini's ``[y, x]`` on 0..1000 -> pixel (u, v).

    Detected and refused: a point normalised to 0..1 (both coordinates in [0, 1] and not both
    integers: on 0..1000 that is the top-left pixel, almost surely a different convention);
    a mapping is read by its keys (``{"y": .., "x": ..}`` whatever their order). Not detectable
    and so trusted: an ``[x, y]`` pair inside 0..1000 (the prompt asks for [y, x]).
    """
    if isinstance(raw, dict):
        keys = {str(k).strip().lower(): v for k, v in raw.items()}
        if "x" in keys and "y" in keys:
            raw = [keys["y"], keys["x"]]
    if not (isinstance(raw, (list, tuple)) and len(raw) == 2 and all(_is_number(c) for c in raw)):
        raise AnnotationError(field, _POINT_EXPECTED, raw)
    if not all(_is_finite(c) and 0.0 <= c <= 1000.0 for c in raw):
        raise AnnotationError(field, _POINT_EXPECTED, raw, detail="value out of range")
    if all(0.0 <= c <= 1.0 for c in raw) and not all(float(c).is_integer() for c in raw):
        raise AnnotationError(field, _POINT_EXPECTED, raw,
                              detail="it looks normalised to 0..1; multiply by 1000")  # fmt: skip
    return normalized_to_pixel(raw, sent_size, image_size)


def _read_vector(raw: Any, field: str, required: bool) -> tuple[float, float, float] | None:
    if raw is None:
        return None
    if not (isinstance(raw, (list, tuple)) and len(raw) == 3 and all(_is_number(c) for c in raw)):
        raise AnnotationError(field, "reply key '%s' as [x, y, z] numbers or null" % field, raw)
    if not all(_is_finite(c) for c in raw):
        raise AnnotationError(field, "a finite camera-frame 3-vector (no NaN / inf)", raw)
    if not required and all(c == 0 for c in raw):
        log.info("%s is [0, 0, 0] for a motion type that does not use it: read as absent", field)
        return None
    return (float(raw[0]), float(raw[1]), float(raw[2]))


def _read_trajectory(raw: Any, sent_size: tuple[int, int], image_size: tuple[int, int]) -> tuple[tuple[float, float], ...]:
    if raw is None:
        return ()
    try:
        if not isinstance(raw, (list, tuple)):
            raise AnnotationError("trajectory_px", "a list of [y, x] points", raw)
        return tuple(_read_point(p, sent_size, image_size, "trajectory_px") for p in raw)
    except AnnotationError as err:
        log.warning("dropping the trajectory (pictures only): %s", err)
        return ()


def parse_reply(
    text: str | None,
    *,
    image_size: tuple[int, int],
    sent_size: tuple[int, int] | None = None,
) -> Annotation:
    """Reply text -> `Annotation` with pixels of the original image.

    Args:
        text: the raw reply (``response.text``).
        image_size: ``(width, height)`` of the original image (the annotation's pixels).
        sent_size: ``(width, height)`` of the image that was sent, if it was resized.

    Raises:
        AnnotationError: naming the field (``"reply"`` when there is no JSON object at all).
    """
    image_size = _size(image_size, "image_size")
    sent_size = _size(sent_size, "sent_size") if sent_size is not None else image_size
    obj = extract_json(text)

    found, mode = _get(obj, "mode")
    if not found:
        raise AnnotationError("mode", f"reply key 'mode', one of {[m.value for m in Mode]}",
                              detail="missing from the reply")
    found, motion_type = _get(obj, "motion_type")
    if not found:
        raise AnnotationError(
            "motion_type", f"reply key 'motion_type', one of {[m.value for m in MotionType]}",
            detail="missing from the reply",
        )
    mode, motion_type = normalize_enum_name(mode), normalize_enum_name(motion_type)
    try:
        motion = MotionType(motion_type)
    except ValueError:
        raise AnnotationError(
            "motion_type", f"one of {[m.value for m in MotionType]}", motion_type
        ) from None

    found, point = _get(obj, "point")
    if not found:
        raise AnnotationError("target_pixel", _POINT_EXPECTED, detail="missing from the reply")
    target_pixel = _read_point(point, sent_size, image_size, "target_pixel")

    found, label = _get(obj, "label")
    if not found or not isinstance(label, str):
        raise AnnotationError(
            "target_description", "reply key 'label' with a description of the target",
            label if found else None, detail=None if found else "missing from the reply",
        )

    _, linear = _get(obj, "d_cam_linear")
    _, angular = _get(obj, "d_cam_angular")
    d_cam_linear = _read_vector(linear, "d_cam_linear", requires_linear(motion))
    d_cam_angular = _read_vector(angular, "d_cam_angular", requires_angular(motion))
    _, trajectory = _get(obj, "trajectory")

    return Annotation(
        image_size=tuple(image_size),
        mode=mode,
        target_pixel=target_pixel,
        # the reply is parsed raw; a key value in the label must still not leave in the plan
        target_description=redact_secrets(label),
        motion_type=motion,
        d_cam_linear=d_cam_linear,
        d_cam_angular=d_cam_angular,
        trajectory_px=_read_trajectory(trajectory, sent_size, image_size),
    )
