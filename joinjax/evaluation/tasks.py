"""The task executed after the grasp: the scene's declared program and how it is carried out.

Every scene declares its task in its ``task_motion`` block (``configs/scene/README.md``): a
list of segments (translate, rotate, circle, transport; one ``main``), what is carried (the
whole target object or only the target part), whether the anchor co-moves and whether the
main rotation may regrasp. `build_task` resolves it in the world frame
(`joinjax.scene.resolve_task_motion`: segments of `joinjax.task_motion`, the same type the
planner's Phase-3 rollout uses) and adds the geoms carried. The complement tracks the program
by resolved-rate control (`joinjax.evaluation.execution`). Only the MAIN segment counts toward
``completion``; the segments before it (a clearance lift, a transport) must finish first, else
the completion is 0.

The shipped scenes (``configs/scene/*.yaml``):

================  =====================================================================  =========================
name (scenes)     program (world frame; d_v, d_w the scene's ground-truth directions)    main segment, success
================  =====================================================================  =========================
lift              translate 0.15 m up (the anchor co-lifts: the carried object is not    the lift; all of it
(box_lift,        checked against it)
tray_lift)
pour (pour)       translate 0.05 m up (off the table); rotate 120 deg about d_w          the tip; 120 degrees
                  through the grasp centre
stir (stir_pot)   translate 0.20 m up (the whisk clears the pot rim); transport the      the circles; 3 full turns
                  whisk's head over the pot's origin; 3 circles of 3 cm about d_w, the
                  orientation held (the whisk lies flat, so it stirs over the opening)
unscrew           rotate 720 deg about d_w through the target part's frame origin (the   the rotation; 720 deg, with
(open_bottle,     lid's axis); only the target part (the lid) is carried. When a joint   regrasps counted
open_jar)         runs out (the wrist roll, usually), the gripper opens, turns back
                  about the axis as far as the joints allow (at most a full turn),
                  closes and goes on: a REGRASP.
================  =====================================================================  =========================

Every motion must also be collision-free (the complement and what it carries against
everything else: table, room, wheelchair, user, anchor, other objects), within joint limits,
and tracked within ``track_pos_tol`` / ``track_rot_tol`` (a joint at its limit shows up as a
tracking error).
"""

from __future__ import annotations

import dataclasses

from joinjax.task_motion import Circle, Rotate, Segment, TaskMotion, Translate

__all__ = ["Segment", "Translate", "Rotate", "Circle", "TaskMotion", "TaskSpec", "task_kind", "build_task"]


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """A scene's task: its name, program, what is carried and how it may touch the anchor."""

    kind: str  # the scene's task_motion.name (lift, pour, stir, unscrew, ...)
    motion: TaskMotion
    carried_geoms: tuple[int, ...]
    anchor_follows: bool  # same-object lift: the anchor co-moves, carried-vs-anchor not checked
    regrasp: bool  # a main rotation that may regrasp when a joint runs out
    success_fraction: float = 1.0  # of the main segment that must complete

    @property
    def segments(self) -> tuple[Segment, ...]:
        return self.motion.segments

    @property
    def main_extent(self) -> float:
        """m or rad of the main segment (`main_unit`)."""
        return self.motion.main_extent[0]

    @property
    def main_unit(self) -> str:
        return self.motion.main_extent[1]


def task_kind(world) -> str:
    """The task's name, as the scene declares it (``task_motion.name``)."""
    return world.scene.task_motion.name


def build_task(world, sim=None) -> TaskSpec:
    """The world's declared task; ``sim`` (at the grasp) gives the grasp centre where the program
    needs it (a transport after a rotation through the grasp centre)."""
    from joinjax.scene import resolve_task_motion

    cfg = world.scene.task_motion
    target = world.objects[world.truth.target_object]
    carried = tuple(target.geom_ids[world.truth.target_part]) if cfg.carried == "part" else tuple(target.all_geom_ids)
    return TaskSpec(
        kind=cfg.name,
        motion=resolve_task_motion(world, None if sim is None else sim.T_world_grasp()[:3, 3]),
        carried_geoms=carried,
        anchor_follows=cfg.anchor_follows,
        regrasp=cfg.regrasp,
        success_fraction=cfg.success_fraction,
    )
