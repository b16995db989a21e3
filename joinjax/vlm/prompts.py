"""Prompt text and the structured-output schema of the Phase 1 request.

One prompt serves both calls of Phase 1 (paper Section 4.1): the wide-view call, and the
close-range call that re-finds the target named by the first call's description. The reply
format is the same for both, so one parser reads every reply.

Reply format (one JSON object)::

    {"mode": "same_object" | "different_object",
     "point": [y, x],                 # integers, normalised to 0-1000 over the image
     "label": "...",                  # the target description l+
     "motion_type": "linear" | "mixed_linear" | "balanced" | "mixed_rotational" | "rotational",
     "d_cam_linear": [x, y, z] | null,   # camera optical frame
     "d_cam_angular": [x, y, z] | null,  # camera optical frame, right-hand rule
     "trajectory": [[y, x], ...]}        # optional, pictures only

Changing any text here changes `PROMPT_VERSION`'s meaning: bump it, so that recorded replies
made with an older prompt are recognisable.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from joinjax.vlm.errors import AnnotationError
from joinjax.vlm.schema import Mode, MotionType

if TYPE_CHECKING:  # google-genai is the optional `vlm` extra; imported where used
    from google.genai import types

__all__ = [
    "PROMPT_VERSION",
    "FRAME_CONVENTION",
    "build_prompt",
    "response_schema",
    "REPLY_KEYS",
]

PROMPT_VERSION = "join-phase1/1"

FRAME_CONVENTION = (
    "Camera frame: give every 3-D direction in the OpenCV optical frame of the camera that "
    "took this image. Its origin is at the camera; +x points to the right of the image, "
    "+y points down in the image, +z points forward, out of the camera into the scene. "
    "So a direction toward the right edge of the image is [1, 0, 0], toward the bottom edge "
    "is [0, 1, 0], and straight away from the camera is [0, 0, 1]; world 'up' is roughly "
    "[0, -1, 0] when the camera looks horizontally and tilts toward -z when it looks down."
)

_ROLE = (
    "You are the scene-understanding module of an assistive bimanual robot team. A wheelchair "
    "user controls the ANCHOR arm (a Kinova Gen3 on the wheelchair), which holds or will hold "
    "the main object. You plan for the COMPLEMENT robot (a Hello Robot Stretch 3 mobile "
    "manipulator); this image comes from its head camera. The complement grasps where the "
    "anchor cannot, so that the two arms together do the task."
)

_FIELDS = f"""Decide, for the task:
1. "mode": "{Mode.SAME_OBJECT.value}" if both arms hold the same object (for example both lift one box), or "{Mode.DIFFERENT_OBJECT.value}" if each arm holds a different object (for example one holds a pot and the other a whisk).
2. "point": the single point where the complement gripper should make contact, as [y, x] with integers normalised to 0-1000 over this image (y down from the top edge, x right from the left edge).
3. "label": a specific description of that contact region, precise enough to find it again from a different, closer viewpoint (for example "the far rim of the wooden box").
4. "motion_type": one of {", ".join(f'"{m.value}"' for m in MotionType)}: how the manipulated object must move during the task, from pure translation ("linear") to pure rotation ("rotational").
5. "d_cam_linear": the unit vector [x, y, z] of the main translation direction of the manipulated object, in the camera frame; null only if motion_type is "rotational".
6. "d_cam_angular": the unit vector [x, y, z] of the main rotation axis of the manipulated object, in the camera frame (right-hand rule); null only if motion_type is "linear".
7. "trajectory": up to 10 points [y, x] (0-1000) tracing the manipulated object's path through the image."""

_FORMAT = """Answer with one JSON object and nothing else, in exactly this shape:
{"mode": "...", "point": [y, x], "label": "...", "motion_type": "...", "d_cam_linear": [x, y, z] or null, "d_cam_angular": [x, y, z] or null, "trajectory": [[y, x], ...]}"""


def build_prompt(task: str, refine_description: str | None = None) -> str:
    """The text part of the Phase 1 request (the image goes in its own part).

    Raises:
        AnnotationError: ``task`` is not a non-empty string, or ``refine_description`` is
            neither a string nor ``None`` (names the argument).
    """
    if not isinstance(task, str):
        raise AnnotationError("task", "the task text (a string)", type(task).__name__)
    if refine_description is not None and not isinstance(refine_description, str):
        raise AnnotationError("refine_description", "the first call's target description (a string) or None",
                              type(refine_description).__name__)  # fmt: skip
    task = task.strip()
    if not task:
        raise AnnotationError("task", "a non-empty instruction (the task text)", task)
    parts = [_ROLE, f'Task: "{task}"']
    if refine_description is not None:
        parts.append(
            "This is a close-range view taken after the complement drove to the task. In a "
            f'wider view, the complement contact region was described as: "{refine_description.strip()}". '
            "Point to that same region in this image, keep the label unless this view shows "
            "it more precisely, and give the directions in THIS camera's frame."
        )
    parts += [_FIELDS, FRAME_CONVENTION, _FORMAT]
    return "\n\n".join(parts)


REPLY_KEYS = ("mode", "point", "label", "motion_type", "d_cam_linear", "d_cam_angular", "trajectory")


def _vector_schema(description: str) -> types.Schema:
    from google.genai import types

    return types.Schema(
        type=types.Type.ARRAY,
        items=types.Schema(type=types.Type.NUMBER),
        min_items=3,
        max_items=3,
        nullable=True,
        description=description,
    )


def _point_schema(description: str) -> types.Schema:
    from google.genai import types

    return types.Schema(
        type=types.Type.ARRAY,
        items=types.Schema(type=types.Type.INTEGER, minimum=0, maximum=1000),
        min_items=2,
        max_items=2,
        description=description,
    )


def response_schema() -> types.Schema:
    """Structured-output schema of the reply (an OpenAPI subset the Gemini API accepts)."""
    from google.genai import types

    return types.Schema(
        type=types.Type.OBJECT,
        properties={
            "mode": types.Schema(type=types.Type.STRING, enum=[m.value for m in Mode]),
            "point": _point_schema("complement contact point [y, x], normalised 0-1000"),
            "label": types.Schema(type=types.Type.STRING, description="target description"),
            "motion_type": types.Schema(type=types.Type.STRING, enum=[m.value for m in MotionType]),
            "d_cam_linear": _vector_schema("unit translation direction, camera optical frame"),
            "d_cam_angular": _vector_schema("unit rotation axis, camera optical frame"),
            "trajectory": types.Schema(
                type=types.Type.ARRAY,
                items=_point_schema("[y, x], normalised 0-1000"),
                max_items=20,
            ),
        },
        required=["mode", "point", "label", "motion_type", "d_cam_linear", "d_cam_angular"],
        property_ordering=list(REPLY_KEYS),
    )
