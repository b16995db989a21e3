"""A scene's declared task motion (``task_motion`` of the scene file) resolved in the world frame.

    motion = resolve_task_motion(world)          # a joinjax.task_motion.TaskMotion
    M, main = motion.world_motions(64, p_world_grasp)

Names resolve against the built world (its seed-drawn poses and ground truth):

* directions: ``up`` = +z; ``linear`` / ``angular`` = ``world.truth.d_world_linear`` /
  ``d_world_angular``; a vector [x, y, z] = that world direction (normalised);
* points: ``grasp`` = the grasp centre at the start of the segment (left to the motion:
  ``Rotate.point`` None); ``target_part`` = the target part's frame origin; ``<object>`` = the
  object's origin; ``<object>/<part>`` = the part's frame origin;
* a rotation's ``through`` point on what is carried (`carries_point`: the target object's origin
  or any of its parts, ``carried: object``; the target part only, ``carried: part``) is where the
  segments before it have carried it, p' = M_before p (a pivot about a can's spout after a lift
  turns about the lifted spout); a point of anything else stays where the world has it;
* ``transport`` (point P, over O): the horizontal translation v = (p_O - p_P') with v_z = 0,
  where p_P' is P carried rigidly by the segments before it (the clearance lift leaves its
  x, y unchanged). A transport, or a rotation through a carried point, after a rotation
  through the grasp centre depends on the grasp: pass ``p_world_grasp``.
"""

from __future__ import annotations

import numpy as np

from joinjax.scene.errors import SceneError
from joinjax.task_motion import Circle, Rotate, Segment, TaskMotion, Translate

__all__ = ["resolve_task_motion", "resolve_point", "resolve_direction", "carries_point"]


def resolve_direction(world, value, path: str = "task_motion") -> np.ndarray:
    """The unit world vector a segment's ``along`` / ``about`` names."""
    truth = world.truth
    if isinstance(value, str):
        if value == "up":
            return np.array([0.0, 0.0, 1.0])
        d = {"linear": truth.d_world_linear, "angular": truth.d_world_angular}.get(value)
        if d is None:
            raise SceneError(f"direction {value!r} is not given by this scene's ground truth", field=path, scene=world.name)
        v = np.asarray(d, dtype=np.float64)
    else:
        v = np.asarray(value, dtype=np.float64)
    return v / np.linalg.norm(v)


#: m: the shortest main transport (a shorter one is complete before it starts)
MIN_MAIN_TRANSPORT = 1e-3


def resolve_point(world, value: str, path: str = "task_motion") -> np.ndarray | None:
    """The world point a segment names (``grasp``: None, the grasp centre is the motion's to know)."""
    if value == "grasp":
        return None
    if value == "target_part":
        return world.objects[world.truth.target_object].T_world_part[world.truth.target_part][:3, 3].copy()
    obj, _, part = value.partition("/")
    if obj not in world.objects:
        raise SceneError(f"unknown object {obj!r}", field=path, scene=world.name)
    state = world.objects[obj]
    return (state.T_world_part[part] if part else state.T_world_object)[:3, 3].copy()


def carries_point(world, value: str) -> bool:
    """Whether the task carries the point ``value`` names: ``target_part`` always; an object's
    origin or ``<object>/<part>`` when the object is the target and ``task_motion.carried`` is
    ``object``, or when it names the target part itself (``carried: part``). ``grasp`` is the
    motion's own point, not this question's."""
    truth = world.truth
    if value == "target_part":
        return True
    obj, _, part = value.partition("/")
    if obj != truth.target_object:
        return False
    return world.scene.task_motion.carried == "object" or part == truth.target_part


def _grasp_dependent(path: str, what: str, world) -> SceneError:
    return SceneError(f"{what} after a rotation through the grasp centre depends on the grasp; pass p_world_grasp",
                      field=path, scene=world.name)  # fmt: skip


def resolve_task_motion(world, p_world_grasp=None) -> TaskMotion:
    """The world-frame `TaskMotion` of ``world.scene.task_motion`` (see the module docstring).

    Raises:
        SceneError: a transport, or a rotation through a carried point, follows a rotation
            through the grasp centre and ``p_world_grasp`` is not given.
    """
    cfg = world.scene.task_motion
    segs: list[Segment] = []
    M_before = np.eye(4)  # the rigid motion of the segments resolved so far
    for i, s in enumerate(cfg.segments):
        path = f"task_motion.segments[{i}]"
        if s.kind == "translate":
            seg = Translate(s.distance * resolve_direction(world, s.along, f"{path}.along"), main=s.main)
        elif s.kind == "rotate":
            p = resolve_point(world, s.through, f"{path}.through")
            if p is not None and carries_point(world, s.through):  # carried there by the segments before
                if not np.all(np.isfinite(M_before)):
                    raise _grasp_dependent(path, "a rotation through a carried point", world)
                p = M_before[:3, :3] @ p + M_before[:3, 3]
            seg = Rotate(resolve_direction(world, s.about, f"{path}.about"), np.radians(s.angle_deg), p, main=s.main)
        elif s.kind == "circle":
            seg = Circle(resolve_direction(world, s.about, f"{path}.about"), s.radius, s.turns, main=s.main)
        else:  # transport
            if not np.all(np.isfinite(M_before)):
                raise _grasp_dependent(path, "a transport", world)
            p = resolve_point(world, s.point, f"{path}.point")
            p_now = M_before[:3, :3] @ p + M_before[:3, 3]
            v = resolve_point(world, s.over, f"{path}.over") - p_now
            v[2] = 0.0
            if s.main and np.linalg.norm(v) < MIN_MAIN_TRANSPORT:  # its completion would count without motion
                raise SceneError(f"the main transport moves {np.linalg.norm(v) * 1e3:.1f} mm: {s.point!r} is already over "
                                 f"{s.over!r}; name another 'over' or make another segment main",
                                 field=f"{path}.over", scene=world.name)  # fmt: skip
            seg = Translate(v, main=s.main)
        if isinstance(seg, Rotate) and seg.point is None:
            if p_world_grasp is None:
                M_before = np.full((4, 4), np.nan)  # grasp-dependent from here on
            else:
                c = M_before[:3, :3] @ np.asarray(p_world_grasp, np.float64) + M_before[:3, 3]
                M_before = seg.motion(1.0, c) @ M_before
        else:
            M_before = seg.motion(1.0, None) @ M_before
        segs.append(seg)
    return TaskMotion(tuple(segs), regrasp=bool(cfg.regrasp))
