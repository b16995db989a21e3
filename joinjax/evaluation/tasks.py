"""The task motions executed after the grasp, and their extents (the simulated Table 1).

A task is a short program of rigid motions of the grasp frame (``link_grasp_center``) in the
world, built from the scene's ground truth at the moment of grasping. The complement tracks it
by resolved-rate control (`joinjax.evaluation.execution`). Only the task's MAIN motion counts
toward ``completion``; the preparatory motions (a clearance lift, a transport) must finish
first, else the completion is 0.

================  =====================================================================  =========================
kind (scenes)     program (world frame; d_v, d_w the scene's ground-truth directions)    main motion, success rule
================  =====================================================================  =========================
lift              translate +``lift_height`` (0.15 m) along +z                           the lift; all of it
(box_lift,        (the anchor co-lifts: the carried object is not checked against it)
tray_lift)
pour (pour)       translate +``pour_clearance`` (0.05 m, off the table) along +z; tip    the tip; 120 degrees
                  ``pour_angle`` (120 deg) about d_w through the grasp centre. With
                  ``pour_transport``, between the two: translate horizontally along d_v
                  until the grasp point is ``pour_standoff`` (0.15 m) from the
                  receiver's (the anchor object's) axis (off by default: the paper's
                  pour is the tip, and the anchor can bring the mug)
stir (stir_pot)   translate +``stir_clearance`` (0.20 m) along +z (the whisk clears     the circles; 3 full turns
                  the pot rim); translate horizontally until the rest of the carried
                  object (the whisk's head) is over the receiver's (the pot's) centre;
                  ``stir_turns`` (3) circles of ``stir_radius`` (3 cm) about d_w, the
                  orientation held. The whisk lies flat on the table, so it is stirred
                  over the pot's opening, not inserted (that would need a reorienting
                  regrasp, which no method plans).
unscrew           rotate ``unscrew_angle`` (two full turns, 720 deg) about d_w through   the rotation; 720 deg, with
(open_bottle,     the target part's frame origin (the lid's axis); only the target       regrasps counted
open_jar)         part (the lid) is carried. When a joint runs out (the wrist roll,
                  usually), the gripper opens, turns back about the axis as far as the
                  joints allow (at most a full turn), closes and goes on: a REGRASP.
================  =====================================================================  =========================

Every motion must also be collision-free (the complement and what it carries against
everything else: table, room, wheelchair, user, anchor, other objects), within joint limits,
and tracked within ``track_pos_tol`` / ``track_rot_tol`` (a joint at its limit shows up as a
tracking error). Scenes not named above are mapped by their motion type (linear: lift,
rotational: unscrew).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["TaskConfig", "Segment", "TaskSpec", "task_kind", "TASK_OF_SCENE", "build_task"]

TASK_OF_SCENE = {
    "box_lift": "lift",
    "tray_lift": "lift",
    "pour": "pour",
    "stir_pot": "stir",
    "open_bottle": "unscrew",
    "open_jar": "unscrew",
}


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Extents of the task motions (see the module docstring)."""

    lift_height: float = 0.15
    pour_clearance: float = 0.05
    pour_transport: bool = False
    pour_standoff: float = 0.15
    pour_angle_deg: float = 120.0
    stir_clearance: float = 0.20
    stir_radius: float = 0.03
    stir_turns: float = 3.0
    unscrew_angle_deg: float = 720.0


@dataclasses.dataclass(frozen=True)
class Segment:
    """One rigid motion of the grasp frame, parametrised by s in [0, 1] from its start pose T0.

    kind: "translate" (``vector``: the whole displacement), "rotate" (``axis`` through
    ``point`` by ``angle``; ``point`` None: through the grasp centre at the start), "circle" (``turns`` circles of ``radius`` in the plane normal to
    ``axis``, starting on the circle, orientation held). ``main``: counts toward completion.
    """

    kind: str
    vector: np.ndarray | None = None
    axis: np.ndarray | None = None
    point: np.ndarray | None = None
    angle: float = 0.0
    radius: float = 0.0
    turns: float = 0.0
    main: bool = False

    @property
    def length(self) -> float:
        """Path length of the grasp centre's motion (m; rotations: 0)."""
        if self.kind == "translate":
            return float(np.linalg.norm(self.vector))
        if self.kind == "circle":
            return 2 * math.pi * self.radius * self.turns
        return 0.0

    @property
    def rotation(self) -> float:
        return abs(self.angle) if self.kind == "rotate" else 0.0

    def pose(self, s: float, T0: np.ndarray) -> np.ndarray:
        """The reference grasp pose at s."""
        T = T0.copy()
        if self.kind == "translate":
            T[:3, 3] = T0[:3, 3] + s * self.vector
        elif self.kind == "rotate":
            R = _axis_angle(self.axis, s * self.angle)
            c = T0[:3, 3] if self.point is None else self.point
            T[:3, :3] = R @ T0[:3, :3]
            T[:3, 3] = c + R @ (T0[:3, 3] - c)
        elif self.kind == "circle":
            e1, e2 = _perpendicular_basis(self.axis)
            a = 2 * math.pi * self.turns * s
            T[:3, 3] = T0[:3, 3] + self.radius * ((math.cos(a) - 1.0) * e1 + math.sin(a) * e2)
        else:  # pragma: no cover
            raise ValueError(f"unknown segment kind {self.kind!r}")
        return T

    def scaled(self, f: float) -> "Segment":
        """The same motion with its extent scaled by ``f`` (what is left after a regrasp)."""
        return dataclasses.replace(
            self,
            vector=None if self.vector is None else self.vector * f,
            angle=self.angle * f,
            turns=self.turns * f,
        )


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """A scene's task: its kind, program, what is carried and how it may touch the anchor."""

    kind: str
    segments: tuple[Segment, ...]
    carried_geoms: tuple[int, ...]
    anchor_follows: bool  # same-object lift: the anchor co-moves, carried-vs-anchor not checked
    regrasp: bool  # rotations that may regrasp when a joint runs out
    main_extent: float  # m or rad of the main motion
    main_unit: str


def task_kind(world) -> str:
    """The task kind of a world (`TASK_OF_SCENE`, else by its motion type)."""
    name = world.scene.name
    if name in TASK_OF_SCENE:
        return TASK_OF_SCENE[name]
    motion = str(getattr(world.truth.motion_type, "value", world.truth.motion_type))
    if motion == "linear":
        return "lift"
    if motion == "rotational":
        return "unscrew"
    raise ValueError(
        f"scene {name!r}: no task program for motion type {motion!r}; add it to "
        "joinjax.evaluation.tasks.TASK_OF_SCENE (lift, pour, stir or unscrew)"
    )


def build_task(world, sim, cfg: TaskConfig = TaskConfig()) -> TaskSpec:
    """The task program from the grasp pose ``sim`` is at (call it right after grasping)."""
    kind = task_kind(world)
    truth = world.truth
    target = world.objects[truth.target_object]
    T_wg = sim.T_world_grasp()
    p_g = T_wg[:3, 3]
    z = np.array([0.0, 0.0, 1.0])
    if kind == "unscrew":
        carried = tuple(target.geom_ids[truth.target_part])
    else:
        carried = tuple(target.all_geom_ids)

    if kind == "lift":
        segs = (Segment("translate", vector=cfg.lift_height * z, main=True),)
        return TaskSpec(kind, segs, carried, truth.mode.value == "same_object", False, cfg.lift_height, "m")
    if kind == "unscrew":
        axis = _unit(truth.d_world_angular)
        c = target.T_world_part[truth.target_part][:3, 3]
        angle = math.radians(cfg.unscrew_angle_deg)
        segs = (Segment("rotate", axis=axis, point=c.copy(), angle=angle, main=True),)
        return TaskSpec(kind, segs, carried, False, True, angle, "rad")
    receiver = world.objects[truth.anchor_object].T_world_object[:3, 3]
    if kind == "pour":
        d = _horizontal(truth.d_world_linear)
        p_lift = p_g + cfg.pour_clearance * z
        # along d until the horizontal distance to the receiver's axis is pour_standoff
        w = (receiver - p_lift)[:2]
        t_closest = float(w @ d[:2])
        perp2 = float(w @ w) - t_closest**2
        t = t_closest - math.sqrt(max(cfg.pour_standoff**2 - perp2, 0.0)) if perp2 < cfg.pour_standoff**2 else t_closest
        angle = math.radians(cfg.pour_angle_deg)
        segs = (Segment("translate", vector=cfg.pour_clearance * z),)
        if cfg.pour_transport:
            segs += (Segment("translate", vector=max(t, 0.0) * d),)
        segs += (Segment("rotate", axis=_unit(truth.d_world_angular), point=None, angle=angle, main=True),)
        return TaskSpec(kind, segs, carried, False, False, angle, "rad")
    if kind == "stir":
        rest = [g for g in target.all_geom_ids if g not in set(target.geom_ids[truth.target_part])]
        p_head = np.mean([sim.data.geom_xpos[g] for g in (rest or list(target.all_geom_ids))], axis=0)
        shift = np.zeros(3)
        shift[:2] = (receiver - p_head)[:2]
        segs = (
            Segment("translate", vector=cfg.stir_clearance * z),
            Segment("translate", vector=shift),
            Segment("circle", axis=_unit(truth.d_world_angular), radius=cfg.stir_radius, turns=cfg.stir_turns, main=True),
        )
        return TaskSpec(kind, segs, carried, False, False, cfg.stir_turns * 2 * math.pi * cfg.stir_radius, "m")
    raise ValueError(f"unknown task kind {kind!r}")  # pragma: no cover


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def _horizontal(v) -> np.ndarray:
    v = np.asarray(v, np.float64).copy()
    v[2] = 0.0
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def _axis_angle(axis, angle: float) -> np.ndarray:
    k = _unit(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _perpendicular_basis(axis):
    n = _unit(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)
