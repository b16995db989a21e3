"""The scene file: a plain YAML a user can write by hand, validated field by field.

A scene describes one simulated bimanual-joining task: the room, the table, the powered
wheelchair with its user and the Kinova Gen3 anchor, the objects on the table, which part the
anchor holds, where the Stretch 3 complement is summoned to, the ground-truth Phase 1 answer,
and how a seed varies it. `joinjax.scene.loading.load_scene` turns a file, a scene name, a dict or a Hydra
``DictConfig`` into a `SceneConfig`; every problem is a `SceneError` naming the field
(``objects[1].parts[0].geoms[0].sizee: unknown field ...``). ``configs/scene/README.md`` is
the user-facing version of this page, with an example.

Frames and units
----------------
Metres and degrees. World frame: z up, the floor at z = 0. Orientations are ``rpy_deg`` =
(roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll) (URDF fixed axes). Planar poses are
``{xy: [x, y], yaw_deg: a}``.

* table frame: origin at the centre of the table-top surface, x along ``top_size[0]``.
* wheelchair frame W: origin on the floor under the seat centre, +x forward, +y to the user's
  left, +z up. ``right`` is -y.
* object frame: an object stands at ``xy`` (table frame) turned by ``yaw_deg``; its height is
  solved so that its lowest point rests on the table top (author objects upright, origin
  anywhere, e.g. at the centre of the base).
* part frame: a part's ``frame`` if given, else at the centre of its first geom with the
  OBJECT's axes (so offsets and directions of a part read in object axes).
* anchor base frame (the paper's frame A): +x along the wheelchair's forward direction, +z up
  (``wheelchair.anchor_mount`` places it in W; the default mount is on the right-hand side).
* anchor tool frame: the Gen3 ``tcp`` site, +z the approach direction (out of the gripper),
  +y the direction the fingers close along (our convention; the model has no fingers).

Fields (``*`` = required)
-------------------------
``name*`` scene name; ``task*`` the task text tau given to Phase 1.

``room``: ``floor_size`` [x, y] of the floor plane (default [8, 8]); ``obstacles``: a list of
``{name*, kind* (wall | furniture), geoms*: [primitive, ...], variation}`` with primitives in
the world frame (``variation`` {xy, yaw_deg}, furniture only, overrides ``variation.furniture``).

Primitives (``shape*`` selects the kind; every one also takes ``pos`` [3] and ``rpy_deg`` [3]
in its parent frame, default 0, optional ``rgba`` [4] and ``name``):

* ``box``: ``size*`` [lx, ly, lz] full extents;
* ``cylinder``: ``radius*``, ``height*`` (full), axis = local z;
* ``capsule``: ``radius*``, ``length*`` (between the cap centres), axis = local z;
* ``sphere``: ``radius*``;
* ``tube``: an open cylinder (mug, pot wall): ``radius*`` (outer), ``thickness*``, ``height*``,
  ``segments`` (default 16); built as ``segments`` boxes around local z.

``table*``: ``center`` [x, y] (default 0), ``yaw_deg``, ``top_size*`` [lx, ly], ``height``
(floor to top surface, default 0.75), ``thickness`` (0.03), ``legs`` ``{size (0.05), inset
(0.04)}`` or ``null`` for a solid block, ``rgba``.

``wheelchair*``: ``pose*`` (planar pose of W), ``body`` and ``user`` (primitives in W; defaults:
a powered wheelchair 1.05 x 0.64 m, seat at 0.50 m, and a seated adult as capsules and a
sphere), ``anchor_mount`` ``{pos, rpy_deg}`` of the anchor base in W (default
pos [0.22, -0.38, 0.60], rpy 0: beside the right armrest, facing forward), ``rgba`` /
``user_rgba``.

``objects*``: a list of ``{name*, description, xy* [table frame], yaw_deg, rgba, parts*,
variation}``; ``parts``: ``{name*, geoms: [primitive, ...], frame: {pos, rpy_deg}}`` with
geoms in the object frame (a part with no geoms is a named point + frame on the object; it
needs ``frame``); ``variation``: ``{xy, yaw_deg}`` overriding ``variation.objects`` for this
object (e.g. the whisk of stir_pot turns through 360 degrees).

``anchor_grasp*``: ``object*``, ``part*``, ``point`` (tcp position in the part frame,
default 0), ``approach`` (tcp +z in the part frame, default [0, 0, -1]: from above),
``closing`` (tcp +y in the part frame, made orthogonal to ``approach``; ``null``: any roll, the
IK picks one), ``axes`` (``part``, default, or ``world``: the axes ``approach`` and ``closing``
are given in; ``world`` suits side grasps that face the anchor whatever the object's yaw),
``q_init`` (one value per anchor joint, within its limits, seeding the IK; default the anchor's home).

``summon*``: ``base*`` (planar pose of the Stretch base), ``joints`` (Stretch joint values by
name, defaults lift 0.3, arm 0, wrist yaw 3.4 (stowed), pitch 0, roll 0, head pan 0,
tilt -0.6), ``look_at``: ``table`` (default: the table-top centre), ``objects`` (centroid of
the objects), a world point [x, y, z], or ``null`` (use the head joints as given).

``ground_truth*``: ``mode*`` (same_object | different_object, must agree with the anchor's
object), ``target*`` ``{object*, part*, point}`` (point in the part frame), ``motion_type*``
(linear | mixed_linear | balanced | mixed_rotational | rotational), ``linear`` (required unless
rotational) and ``angular`` (required unless linear), each one of ``{vector: [3], frame:
world | table | wheelchair | anchor_base | <object>}``, ``{toward: <object>}`` (horizontal,
from the target object to that object) or ``{tip_toward: <object>}`` (horizontal axis z x
toward: the target tips over toward that object, e.g. pouring); ``description*``.

``task_motion*``: the task the complement performs after grasping (`joinjax.scene.task`
resolves it in the world frame): ``name*`` (a label: lift, pour, stir, unscrew, ...),
``segments*`` (in order, at most 64; exactly one ``main: true``, the one whose completion counts), each
``{kind: translate, along, distance}`` (m), ``{kind: rotate, about, through (default grasp),
angle_deg}``, ``{kind: circle, about, radius, turns}`` (orientation held) or ``{kind:
transport, point, over}`` (horizontal, until ``point`` is over ``over``); directions ``along``
/ ``about`` are ``linear`` / ``angular`` (the ground truth's), ``up`` or a world vector; points
are ``grasp`` (the grasp centre at the segment's start), ``target_part`` (its frame origin), an
object (its origin) or ``<object>/<part>`` (the part frame origin); ``carried`` (``object``,
default, or ``part``: only the target part moves, e.g. a lid), ``anchor_follows`` (false; the
anchor co-moves: same-object lifts), ``regrasp`` (false; a main rotation may regrasp when a
joint runs out), ``success_fraction`` (1.0: of the main segment that must complete).

``variation``: uniform ranges a seed draws from (seed ``None`` builds the nominal scene):
``objects {xy: m (each of x, y in [-a, a], table frame), yaw_deg}``, ``anchor_grasp {point: m
(each axis of the part frame), tilt_deg (approach tilted by up to this about a random
perpendicular axis), roll_deg (about the approach)}``, ``summon {xy: m, yaw_deg}``, ``table``,
``wheelchair`` and ``furniture`` ``{xy: m (world axes), yaw_deg}`` (furniture: each piece about
its own centre, overridable per obstacle, redrawn until it penetrates neither a wall, the
table, the wheelchair nor another piece), ``max_tries`` (placements redrawn until objects
neither overlap nor leave the table).
"""

from __future__ import annotations

import difflib
import re
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from joinjax import untrusted
from joinjax.robots import stretch3
from joinjax.vlm.schema import Mode, MotionType, requires_angular, requires_linear

__all__ = [
    "Box",
    "Cylinder",
    "Capsule",
    "Sphere",
    "Tube",
    "Primitive",
    "Frame",
    "Pose2D",
    "Obstacle",
    "Room",
    "Legs",
    "Table",
    "Wheelchair",
    "Part",
    "SceneObject",
    "AnchorGrasp",
    "Summon",
    "Direction",
    "TargetRef",
    "GroundTruth",
    "TaskMotionConfig",
    "TranslateSegment",
    "RotateSegment",
    "CircleSegment",
    "TransportSegment",
    "Variation",
    "PlacementVariation",
    "SceneConfig",
]

#: names of objects, parts and obstacles: letters, digits, '_' and '-' (no '/': labels use it)
Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$")]
_SCENE_NAME = r"[A-Za-z0-9_-][A-Za-z0-9_.-]*"  # the scene's own name: a file-name stem
#: labels the world uses for things other than objects
RESERVED_NAMES = ("floor", "table", "room", "wheelchair", "user", "anchor", "complement", "truth", "object")

#: frame names a `Direction` may use besides object names
DIRECTION_FRAMES = ("world", "table", "wheelchair", "anchor_base")


class _Model(BaseModel):
    # allow_inf_nan=False: a NaN / inf number anywhere in a scene is refused, naming the field
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _custom(field: str, message: str) -> PydanticCustomError:
    # The context carries the field path: errors raised in model validators have no loc.
    return PydanticCustomError("scene", "{field}: {message}", {"field": field, "message": message})


def _not_bool(value: Any) -> Any:
    """Refuse true / false where a number goes (pydantic would read them as 1 / 0: YAML's
    ``height: yes`` is a 1 m table)."""
    if isinstance(value, (bool, np.bool_)):
        raise _custom("", f"expected a number, got {str(value).lower()} (true / false are not numbers)")
    return value


#: a float / int field that refuses booleans
Real = Annotated[float, BeforeValidator(_not_bool)]
Count = Annotated[int, BeforeValidator(_not_bool)]
Vec2 = tuple[Real, Real]
Vec3 = tuple[Real, Real, Real]
_Unit = Annotated[Real, Field(ge=0, le=1)]
RGBA = tuple[_Unit, _Unit, _Unit, _Unit]  # each in [0, 1]
Positive = Annotated[Real, Field(gt=0)]
NonNegative = Annotated[Real, Field(ge=0)]


def _check_unique(names, path: str, what: str) -> None:
    seen = set()
    for i, n in enumerate(names):
        if n in seen:
            raise _custom(f"{path}[{i}].name", f"duplicate {what} name {n!r}")
        seen.add(n)


def _did_you_mean(name: str, options) -> str:
    close = difflib.get_close_matches(str(name), list(options), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _short(value: Any, limit: int = 80) -> str:
    # bounded: a plain repr of an expanded alias structure would never finish
    return untrusted.short_repr(value, limit)


# ---------------------------------------------------------------------------- primitives
class _Placed(_Model):
    name: str | None = None
    pos: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)
    rgba: RGBA | None = None


class Box(_Placed):
    """A box of full extents ``size``."""

    shape: Literal["box"]
    size: tuple[Positive, Positive, Positive]


class Cylinder(_Placed):
    """A solid cylinder along local z."""

    shape: Literal["cylinder"]
    radius: Positive
    height: Positive


class Capsule(_Placed):
    """A capsule along local z; ``length`` is the distance between its cap centres."""

    shape: Literal["capsule"]
    radius: Positive
    length: NonNegative


class Sphere(_Placed):
    shape: Literal["sphere"]
    radius: Positive


class Tube(_Placed):
    """An open cylinder (wall only) along local z, built from ``segments`` boxes."""

    shape: Literal["tube"]
    radius: Positive
    thickness: Positive
    height: Positive
    segments: Annotated[Count, Field(ge=6, le=64)] = 16

    @model_validator(mode="after")
    def _check_thickness(self) -> Tube:
        if self.thickness >= self.radius:
            raise _custom("thickness", f"must be smaller than radius ({self.radius}), got {self.thickness}")
        return self


Primitive = Annotated[Union[Box, Cylinder, Capsule, Sphere, Tube], Field(discriminator="shape")]


class Frame(_Model):
    """A pose in a parent frame."""

    pos: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)


class Pose2D(_Model):
    """A planar pose: position ``xy`` and heading ``yaw_deg`` about world z."""

    xy: Vec2
    yaw_deg: Real = 0.0


# ---------------------------------------------------------------------------- layout
class ObjectVariation(_Model):
    xy: NonNegative | None = None
    yaw_deg: NonNegative | None = None


class Obstacle(_Model):
    """A wall or a piece of furniture: named primitives in the world frame.

    ``variation`` ({xy, yaw_deg}, furniture only) overrides ``variation.furniture`` for it
    (e.g. a sofa against a wall slides along it: ``{yaw_deg: 0}``).
    """

    name: Name
    kind: Literal["wall", "furniture"]
    geoms: Annotated[tuple[Primitive, ...], Field(min_length=1)]
    variation: ObjectVariation | None = None

    @model_validator(mode="after")
    def _walls_stay(self) -> Obstacle:
        if self.kind == "wall" and self.variation is not None:
            raise _custom("variation", f"walls do not move; {self.name!r} is a wall (kind: furniture moves)")
        return self


class Room(_Model):
    floor_size: tuple[Positive, Positive] = (8.0, 8.0)
    obstacles: tuple[Obstacle, ...] = ()

    @model_validator(mode="after")
    def _unique(self) -> Room:
        _check_unique([o.name for o in self.obstacles], "room.obstacles", "obstacle")
        return self


class Legs(_Model):
    size: Positive = 0.05  # side of the square leg section
    inset: NonNegative = 0.04  # from the top's edge to the leg's outer face


class Table(_Model):
    center: Vec2 = (0.0, 0.0)
    yaw_deg: Real = 0.0
    top_size: tuple[Positive, Positive]
    height: Positive = 0.75
    thickness: Positive = 0.03
    legs: Legs | None = Legs()
    rgba: RGBA = (0.62, 0.45, 0.30, 1.0)

    @model_validator(mode="after")
    def _check(self) -> Table:
        if self.thickness >= self.height:
            raise _custom("table.thickness", f"must be below table.height ({self.height})")
        if self.legs is not None and 2 * (self.legs.inset + self.legs.size) >= min(self.top_size):
            raise _custom("table.legs", "legs (2 x (inset + size)) do not fit under the top")
        return self


# default geometry of the powered wheelchair and its seated user, in the wheelchair frame W
def _box(name, size, pos, rpy=(0.0, 0.0, 0.0)) -> Box:
    return Box(shape="box", name=name, size=size, pos=pos, rpy_deg=rpy)


def _cap(name, radius, length, pos, rpy=(0.0, 0.0, 0.0)) -> Capsule:
    return Capsule(shape="capsule", name=name, radius=radius, length=length, pos=pos, rpy_deg=rpy)


DEFAULT_WHEELCHAIR_BODY: tuple[Primitive, ...] = (
    _box("footprint", (1.05, 0.64, 0.40), (0.0, 0.0, 0.20)),  # drive base and wheels, to the floor
    _box("seat", (0.48, 0.48, 0.10), (0.0, 0.0, 0.45)),  # seat top at 0.50 m
    _box("backrest", (0.08, 0.48, 0.60), (-0.26, 0.0, 0.80)),
    _box("armrest_left", (0.40, 0.07, 0.05), (0.0, 0.28, 0.72)),
    _box("armrest_right", (0.40, 0.07, 0.05), (0.0, -0.28, 0.72)),
    _box("footrest", (0.20, 0.40, 0.04), (0.50, 0.0, 0.10)),
    _box("joystick", (0.06, 0.06, 0.10), (0.17, 0.28, 0.795)),
)
DEFAULT_USER: tuple[Primitive, ...] = (
    _cap("torso", 0.15, 0.36, (-0.10, 0.0, 0.83)),
    Sphere(shape="sphere", name="head", radius=0.11, pos=(-0.09, 0.0, 1.30)),
    _cap("thigh_left", 0.08, 0.40, (0.15, 0.11, 0.58), (0.0, 90.0, 0.0)),
    _cap("thigh_right", 0.08, 0.40, (0.15, -0.11, 0.58), (0.0, 90.0, 0.0)),
    _cap("shin_left", 0.06, 0.38, (0.42, 0.11, 0.37)),
    _cap("shin_right", 0.06, 0.38, (0.42, -0.11, 0.37)),
    _cap("upper_arm_left", 0.045, 0.22, (-0.05, 0.225, 0.93), (0.0, -22.0, 0.0)),
    _cap("upper_arm_right", 0.045, 0.22, (-0.05, -0.225, 0.93), (0.0, -22.0, 0.0)),
    _cap("forearm_left", 0.04, 0.26, (0.13, 0.27, 0.79), (0.0, 90.0, 0.0)),
    _cap("forearm_right", 0.04, 0.26, (0.13, -0.27, 0.79), (0.0, 90.0, 0.0)),
)
#: the Gen3 mount in W: beside the front of the right armrest, base +x forward, +z up
DEFAULT_ANCHOR_MOUNT = Frame(pos=(0.22, -0.38, 0.60))


class Wheelchair(_Model):
    pose: Pose2D
    body: tuple[Primitive, ...] = DEFAULT_WHEELCHAIR_BODY
    user: tuple[Primitive, ...] = DEFAULT_USER
    anchor_mount: Frame = DEFAULT_ANCHOR_MOUNT
    rgba: RGBA = (0.18, 0.18, 0.20, 1.0)
    user_rgba: RGBA = (0.85, 0.68, 0.55, 1.0)

    @model_validator(mode="after")
    def _unique(self) -> Wheelchair:
        _check_unique([g.name for g in self.body if g.name], "wheelchair.body", "geom")
        _check_unique([g.name for g in self.user if g.name], "wheelchair.user", "geom")
        return self


# ---------------------------------------------------------------------------- objects
class Part(_Model):
    """A named part of an object: geoms (object frame), or a point + frame on the object."""

    name: Name
    geoms: tuple[Primitive, ...] = ()
    frame: Frame | None = None

    @model_validator(mode="after")
    def _geoms_or_frame(self) -> Part:
        if not self.geoms and self.frame is None:
            raise _custom(
                "frame", f"part {self.name!r} has no geoms, so it needs a frame (a point on the object)"
            )
        return self


class SceneObject(_Model):
    name: Name
    description: str = ""
    xy: Vec2
    yaw_deg: Real = 0.0
    rgba: RGBA = (0.7, 0.7, 0.7, 1.0)
    parts: Annotated[tuple[Part, ...], Field(min_length=1)]
    variation: ObjectVariation | None = None

    @model_validator(mode="after")
    def _check_parts(self) -> SceneObject:
        if self.name in RESERVED_NAMES:
            raise _custom("name", f"{self.name!r} is reserved; choose another object name (reserved: {', '.join(RESERVED_NAMES)})")
        if self.name in DIRECTION_FRAMES + TASK_POINTS:  # `frame: world`, `through: grasp` name the frame / point
            raise _custom("name", f"{self.name!r} is reserved: it names a direction frame or a task-motion point "
                                  f"({', '.join(DIRECTION_FRAMES + TASK_POINTS)}); choose another object name")  # fmt: skip
        _check_unique([p.name for p in self.parts], "parts", "part")
        if not any(p.geoms for p in self.parts):
            raise _custom("parts", f"object {self.name!r} has no geoms in any part")
        return self

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)


# ---------------------------------------------------------------------------- robots
class AnchorGrasp(_Model):
    object: str
    part: str
    point: Vec3 = (0.0, 0.0, 0.0)
    approach: Vec3 = (0.0, 0.0, -1.0)
    closing: Vec3 | None = None
    axes: Literal["part", "world"] = "part"
    #: one value per anchor joint (checked against the anchor's count and limits at build)
    q_init: Annotated[tuple[Real, ...], Field(min_length=1, max_length=32)] | None = None

    @model_validator(mode="after")
    def _check_axes(self) -> AnchorGrasp:
        a = np.asarray(self.approach, float)
        if not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
            raise _custom("anchor_grasp.approach", "must be a nonzero finite 3-vector")
        if self.closing is not None:
            c = np.asarray(self.closing, float)
            if not np.all(np.isfinite(c)) or np.linalg.norm(np.cross(a / np.linalg.norm(a), c)) < 1e-6:
                raise _custom("anchor_grasp.closing", "must be a finite 3-vector not parallel to approach")
        return self


#: Stretch joints a summon pose may set (the base comes from ``summon.base``)
SUMMON_JOINTS = tuple(stretch3.JOINTS[i] for i in stretch3.ARM + stretch3.HEAD)
DEFAULT_SUMMON_JOINTS = {
    "joint_lift": 0.3,
    "joint_arm": 0.0,
    "joint_wrist_yaw": 3.4,
    "joint_wrist_pitch": 0.0,
    "joint_wrist_roll": 0.0,
    "joint_head_pan": 0.0,
    "joint_head_tilt": -0.6,
}


class Summon(_Model):
    base: Pose2D
    joints: dict[str, Real] = {}
    look_at: Literal["table", "objects"] | Vec3 | None = "table"

    @field_validator("joints")
    @classmethod
    def _known_joints(cls, value: dict[str, float]) -> dict[str, float]:
        for name in value:
            if name not in SUMMON_JOINTS:
                hint = _did_you_mean(name, SUMMON_JOINTS)
                raise _custom(
                    f"summon.joints.{name}",
                    f"unknown Stretch joint{hint}; valid: {', '.join(SUMMON_JOINTS)} "
                    "(the base pose is summon.base)",
                )
        return value

    @model_validator(mode="after")
    def _head_or_look_at(self) -> Summon:
        head = {"joint_head_pan", "joint_head_tilt"} & set(self.joints)
        if head and self.look_at is not None:
            raise _custom(
                "summon.look_at",
                f"give either look_at or the head joints ({', '.join(sorted(head))}), not both; "
                "set look_at: null to use the joints",
            )
        return self

    def joint_values(self) -> dict[str, float]:
        return {**DEFAULT_SUMMON_JOINTS, **self.joints}


# ---------------------------------------------------------------------------- ground truth
class Direction(_Model):
    """One of: ``vector`` (+ ``frame``), ``toward`` an object, or ``tip_toward`` an object."""

    vector: Vec3 | None = None
    frame: str = "world"
    toward: str | None = None
    tip_toward: str | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Direction:
        given = [k for k in ("vector", "toward", "tip_toward") if getattr(self, k) is not None]
        if len(given) != 1:
            raise _custom("", f"give exactly one of vector, toward, tip_toward (got {given or 'none'})")
        if self.vector is not None:
            v = np.asarray(self.vector, float)
            if not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
                raise _custom("vector", "must be a nonzero finite 3-vector")
        elif self.frame != "world":
            raise _custom("frame", "applies to vector only")
        return self


class TargetRef(_Model):
    object: str
    part: str
    point: Vec3 = (0.0, 0.0, 0.0)


class GroundTruth(_Model):
    mode: Mode
    target: TargetRef
    motion_type: MotionType
    linear: Direction | None = None
    angular: Direction | None = None
    description: str

    @model_validator(mode="after")
    def _directions_for_motion(self) -> GroundTruth:
        if requires_linear(self.motion_type) and self.linear is None:
            raise _custom(
                "ground_truth.linear", f"required for motion_type {self.motion_type.value!r} (omit only when rotational)"
            )
        if requires_angular(self.motion_type) and self.angular is None:
            raise _custom(
                "ground_truth.angular", f"required for motion_type {self.motion_type.value!r} (omit only when linear)"
            )
        if not self.description.strip():
            raise _custom("ground_truth.description", "must not be empty")
        return self


# ---------------------------------------------------------------------------- variation
class ObjectsVariation(_Model):
    xy: NonNegative = 0.0
    yaw_deg: NonNegative = 0.0


class GraspVariation(_Model):
    point: NonNegative = 0.0
    tilt_deg: Annotated[Real, Field(ge=0, le=45)] = 0.0
    roll_deg: Annotated[Real, Field(ge=0, le=180)] = 0.0


class SummonVariation(_Model):
    xy: NonNegative = 0.0
    yaw_deg: NonNegative = 0.0


class PlacementVariation(_Model):
    """A planar offset: each of x, y in [-xy, xy] (world axes), yaw in [-yaw_deg, yaw_deg]."""

    xy: NonNegative = 0.0
    yaw_deg: NonNegative = 0.0


class Variation(_Model):
    objects: ObjectsVariation = ObjectsVariation()
    anchor_grasp: GraspVariation = GraspVariation()
    summon: SummonVariation = SummonVariation()
    table: PlacementVariation = PlacementVariation()
    wheelchair: PlacementVariation = PlacementVariation()
    furniture: PlacementVariation = PlacementVariation()
    max_tries: Annotated[Count, Field(ge=1)] = 50


# ---------------------------------------------------------------------------- task motion
#: named directions of a task-motion segment (or an explicit world vector [x, y, z])
TASK_DIRECTIONS = ("linear", "angular", "up")
#: named points of a task-motion segment besides ``<object>`` and ``<object>/<part>``
TASK_POINTS = ("grasp", "target_part")


def _task_direction(value: Any) -> str | Vec3:
    """A named direction (`TASK_DIRECTIONS`) or a nonzero finite world vector, as a tuple."""
    if isinstance(value, str):
        if value not in TASK_DIRECTIONS:
            raise _custom("", f"unknown direction {value!r}{_did_you_mean(value, TASK_DIRECTIONS)}; give "
                          f"{', '.join(TASK_DIRECTIONS)} or a world vector [x, y, z]")
        return value
    try:
        items = [] if isinstance(value, (bytes, dict)) else list(value)
        numeric = all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_)) for x in items)
        v = np.asarray(items, dtype=float) if numeric else np.zeros(0)  # true / "1" are not coordinates
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
        raise _custom("", f"must be {', '.join(TASK_DIRECTIONS)} or a nonzero finite world vector [x, y, z] (got {_short(value)})")
    return tuple(float(x) for x in v)


TaskDirection = Annotated[Any, BeforeValidator(_task_direction)]


class _TaskSegment(_Model):
    main: Annotated[bool, Field(strict=True)] = False  # true / false only ("yes", 1 are refused)


class TranslateSegment(_TaskSegment):
    """Translate the grasp frame ``distance`` [m] along ``along``."""

    kind: Literal["translate"]
    along: TaskDirection
    distance: Positive



class RotateSegment(_TaskSegment):
    """Rotate the grasp frame ``angle_deg`` about ``about`` through the point ``through``."""

    kind: Literal["rotate"]
    about: TaskDirection
    through: str = "grasp"
    angle_deg: Real

    @model_validator(mode="after")
    def _check(self) -> RotateSegment:
        if not np.isfinite(self.angle_deg) or self.angle_deg == 0:
            raise _custom("angle_deg", "must be a nonzero finite angle in degrees (its sign: right-hand rule about 'about')")
        return self


class CircleSegment(_TaskSegment):
    """``turns`` circles of ``radius`` [m] about ``about``, from the start point, orientation held."""

    kind: Literal["circle"]
    about: TaskDirection
    radius: Positive
    turns: Positive


class TransportSegment(_TaskSegment):
    """A horizontal translation that brings the carried ``point`` over the origin of ``over``."""

    kind: Literal["transport"]
    point: str
    over: str


TaskSegment = Annotated[
    Union[TranslateSegment, RotateSegment, CircleSegment, TransportSegment], Field(discriminator="kind")
]


class TaskMotionConfig(_Model):
    """The scene's task: its program of segments (one ``main``) and how it is carried out."""

    name: Name
    #: one or more (one main: checked below), at most 64 (the planner's rollout gives each at
    #: least one of its ``grasp.rollout_steps`` waypoints)
    segments: Annotated[tuple[TaskSegment, ...], Field(max_length=64)]
    carried: Literal["object", "part"] = "object"
    anchor_follows: Annotated[bool, Field(strict=True)] = False  # true / false only, as ``main``
    regrasp: Annotated[bool, Field(strict=True)] = False
    success_fraction: Annotated[Real, Field(gt=0, le=1)] = 1.0

    @model_validator(mode="after")
    def _check(self) -> TaskMotionConfig:
        mains = [i for i, s in enumerate(self.segments) if s.main]
        if len(mains) != 1:
            raise _custom(
                "task_motion.segments",
                f"mark exactly one segment main: true (the one whose completion counts); got {len(mains)}",
            )
        i, main = mains[0], self.segments[mains[0]]
        # a main segment that barely moves would count as completed without motion
        small = {"translate": ("distance", main.distance if main.kind == "translate" else None, 1e-3, "1 mm"),
                 "rotate": ("angle_deg", abs(main.angle_deg) if main.kind == "rotate" else None, 1.0, "1 degree"),
                 "circle": ("radius", 2 * np.pi * main.radius * main.turns if main.kind == "circle" else None, 1e-3,
                            "1 mm of arc (2 pi radius turns)")}.get(main.kind)  # fmt: skip
        if small is not None and small[1] < small[2]:
            raise _custom(f"task_motion.segments[{i}].{small[0]}", f"the main segment must move at least {small[3]}; got {small[1]:g}")
        if self.regrasp and self.segments[mains[0]].kind != "rotate":
            raise _custom(
                "task_motion.regrasp",
                f"regrasps apply to a main rotation; the main segment is a {self.segments[mains[0]].kind}",
            )
        return self

    @property
    def main(self) -> int:
        return next(i for i, s in enumerate(self.segments) if s.main)


# ---------------------------------------------------------------------------- the scene
class SceneConfig(_Model):
    """A validated scene (see the module docstring for every field)."""

    name: str
    task: str
    room: Room = Room()
    table: Table
    wheelchair: Wheelchair
    objects: Annotated[tuple[SceneObject, ...], Field(min_length=1)]
    anchor_grasp: AnchorGrasp
    summon: Summon
    ground_truth: GroundTruth
    task_motion: TaskMotionConfig
    variation: Variation = Variation()

    @field_validator("name", "task")
    @classmethod
    def _not_empty(cls, value: str, info: Any) -> str:
        if not value.strip():
            what = "the scene's name" if info.field_name == "name" else "the task text tau given to Phase 1"
            raise _custom(info.field_name, f"must not be empty (it is {what})")
        if info.field_name == "name" and not re.fullmatch(_SCENE_NAME, value):
            raise _custom("name", f"{value!r:.60} is not a scene name: letters, digits, '_', '-' and '.', not first "
                                  "(it names run folders and result rows, so no '/', spaces or '..')")  # fmt: skip
        return value

    @model_validator(mode="after")
    def _references(self) -> SceneConfig:
        names = [o.name for o in self.objects]
        _check_unique(names, "objects", "object")
        objects = {o.name: o for o in self.objects}

        def obj(path: str, name: str) -> SceneObject:
            if name not in objects:
                raise _custom(path, f"unknown object {name!r}{_did_you_mean(name, names)}; objects: {', '.join(names)}")
            return objects[name]

        def part(path: str, o: SceneObject, name: str) -> None:
            if name not in o.part_names:
                raise _custom(
                    path,
                    f"object {o.name!r} has no part {name!r}{_did_you_mean(name, o.part_names)}; "
                    f"its parts: {', '.join(o.part_names)}",
                )

        a = obj("anchor_grasp.object", self.anchor_grasp.object)
        part("anchor_grasp.part", a, self.anchor_grasp.part)
        gt = self.ground_truth
        t = obj("ground_truth.target.object", gt.target.object)
        part("ground_truth.target.part", t, gt.target.part)
        if not next(p for p in t.parts if p.name == gt.target.part).geoms:
            raise _custom(
                "ground_truth.target.part",
                f"part {gt.target.part!r} of {t.name!r} has no geoms (a named point): a trial judges the grasp by the "
                "geom the fingers close on, so the target must be a part with geoms",
            )
        same = t.name == a.name
        if gt.mode is Mode.SAME_OBJECT and not same:
            raise _custom(
                "ground_truth.mode",
                f"same_object, but the target object {t.name!r} is not the one the anchor holds ({a.name!r})",
            )
        if gt.mode is Mode.DIFFERENT_OBJECT and same:
            raise _custom(
                "ground_truth.mode", f"different_object, but the target object {t.name!r} is the one the anchor holds"
            )
        if same and gt.target.part == self.anchor_grasp.part:
            raise _custom(
                "ground_truth.target.part",
                f"{gt.target.part!r} is the part the anchor holds; the complement grasps another part of {t.name!r}",
            )
        for key in ("linear", "angular"):
            d = getattr(gt, key)
            if d is None:
                continue
            path = f"ground_truth.{key}"
            if d.vector is not None and d.frame not in DIRECTION_FRAMES and d.frame not in objects:
                raise _custom(
                    f"{path}.frame",
                    f"unknown frame {d.frame!r}{_did_you_mean(d.frame, [*DIRECTION_FRAMES, *names])}; give "
                    f"{', '.join(DIRECTION_FRAMES)} or an object (its axes turn with its yaw); objects: {', '.join(names)}",
                )
            for ref in ("toward", "tip_toward"):
                other = getattr(d, ref)
                if other is not None:
                    obj(f"{path}.{ref}", other)
                    if other == t.name:
                        raise _custom(f"{path}.{ref}", "must name an object other than the target")
        self._check_task_motion(objects, names)
        return self

    def _check_task_motion(self, objects: dict, names: list[str]) -> None:
        """Named directions, points and objects of ``task_motion`` exist in this scene."""
        gt = self.ground_truth
        tm = self.task_motion
        if tm.anchor_follows and gt.mode is not Mode.SAME_OBJECT:
            raise _custom("task_motion.anchor_follows", "the anchor co-moves only when it holds the target object (same_object)")
        if gt.mode is Mode.SAME_OBJECT and tm.carried == "object" and not tm.anchor_follows:
            raise _custom(
                "task_motion.anchor_follows",
                "the task carries the object the anchor holds (same_object, carried: object), so the anchor must co-move: "
                "set anchor_follows: true, or carried: part if only the target part moves",
            )

        def point(path: str, value: str, allowed: tuple[str, ...]) -> None:
            if value in allowed:
                return
            obj, _, part = value.partition("/")
            if obj not in objects:
                options = list(allowed) + names
                raise _custom(
                    path,
                    f"unknown point {value!r}{_did_you_mean(value, options)}; give {''.join(a + ', ' for a in allowed)}an object "
                    f"(its origin) or <object>/<part> (the part frame origin); objects: {', '.join(names)}",
                )
            if part and part not in objects[obj].part_names:
                raise _custom(
                    path,
                    f"object {obj!r} has no part {part!r}{_did_you_mean(part, objects[obj].part_names)}; "
                    f"its parts: {', '.join(objects[obj].part_names)}",
                )

        for i, seg in enumerate(tm.segments):
            path = f"task_motion.segments[{i}]"
            for key in ("along", "about"):
                d = getattr(seg, key, None)
                if d in ("linear", "angular") and getattr(gt, d) is None:
                    raise _custom(
                        f"{path}.{key}",
                        f"{d!r} names ground_truth.{d}, which this scene (motion_type {gt.motion_type.value!r}) does not "
                        "give; use up, a world vector [x, y, z], or add the direction",
                    )
            if seg.kind == "rotate":
                point(f"{path}.through", seg.through, TASK_POINTS)
            elif seg.kind == "transport":
                point(f"{path}.point", seg.point, ("target_part",))
                point(f"{path}.over", seg.over, ())
                obj, _, part = seg.point.partition("/")
                carried = seg.point == "target_part" or (
                    obj == gt.target.object and (tm.carried == "object" or part == gt.target.part))
                if not carried:  # it would be moved as if held, while the world leaves it where it is
                    held = (f"object {gt.target.object!r} or any of its parts" if tm.carried == "object"
                            else f"part {gt.target.object}/{gt.target.part}")  # fmt: skip
                    raise _custom(f"{path}.point", f"{seg.point!r} is not carried by the task (task_motion.carried: "
                                  f"{tm.carried!r} carries the {held}); name a point of what the complement holds, "
                                  "e.g. target_part")  # fmt: skip

    def object(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)
