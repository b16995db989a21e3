"""The task motion: a short program of rigid world-frame motions of the grasp frame.

After grasping, the complement moves its grasp frame (``link_grasp_center``) through a program
of segments. Each segment is a rigid motion of the world parametrised by s in [0, 1], applied
to the grasp pose at the segment's start T0:

.. math::

    T_{world,grasp}(s) = M(s; c_0) \\, T_0, \\qquad c_0 = \\text{the grasp centre of } T_0

* `Translate` (``vector`` v, m): M(s) = [I, s v];
* `Rotate` (unit ``axis`` k through ``point`` p, ``angle`` a in [rad], right-hand rule;
  ``point`` None: through the grasp centre c_0): M(s) = [R, p - R p], R = exp(s a [k]x);
* `Circle` (``turns`` circles of ``radius`` r in [m] in the plane normal to ``axis``, starting
  on the circle, the orientation held): M(s) = [I, r ((cos 2 pi n s - 1) e1 + sin 2 pi n s e2)],
  (e1, e2, k) right-handed (`perpendicular_basis`).

`TaskMotion` holds the segments (exactly one ``main``: the one whose completion counts) and
samples the whole program for a rollout (`TaskMotion.world_motions`). Scenes declare their
program (``task_motion`` in ``configs/scene/*.yaml``, resolved by
`joinjax.scene.resolve_task_motion`); on the real robot, where no scene declares one,
`TaskMotion.from_annotation` makes a default from the Phase 1 answer.

This module knows nothing of scenes or configs: phases may import it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Union

import numpy as np

__all__ = [
    "Translate",
    "Rotate",
    "Circle",
    "Segment",
    "TaskMotion",
    "ROTATION_RADIUS",
    "axis_angle_matrix",
    "perpendicular_basis",
]

#: metres per radian when a rotation's extent is weighed against a path length (sampling):
#: the ratio of the executor's default steps, 5 mm : 1.5 deg (about 0.19 m)
ROTATION_RADIUS = 0.005 / math.radians(1.5)


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.all(np.isfinite(v)) or n < 1e-12:
        raise ValueError(f"{what} must be a nonzero finite 3-vector, got {v.tolist()}")
    return v / n


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """R = I + sin(a) [k]x + (1 - cos(a)) [k]x^2 (Rodrigues), k = axis / |axis|."""
    k = _unit(axis, "axis")
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def perpendicular_basis(axis) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2) with (e1, e2, n) right-handed: e1 = n x h / |n x h|, h = x (else y when n ~ x)."""
    n = _unit(axis, "axis")
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = t
    return M


def _apply(M: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The point p [3] moved by the rigid motion M [4, 4]."""
    return M[:3, :3] @ p + M[:3, 3]


class _Segment:
    """Shared behaviour: ``pose(s, T0) = motion(s, T0's centre) @ T0``."""

    kind: ClassVar[str]
    main: bool

    def motion(self, s: float, p_world_start) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def pose(self, s: float, T0: np.ndarray) -> np.ndarray:
        """The reference grasp pose at s from the segment's start pose T0 [4, 4]."""
        T0 = np.asarray(T0, dtype=np.float64)
        return self.motion(s, T0[:3, 3]) @ T0

    @property
    def length(self) -> float:
        """Path length of the grasp centre [m] (a rotation's is 0: its centre may lie on the axis)."""
        return 0.0

    @property
    def rotation(self) -> float:
        """|angle| turned [rad] (0 for translations and circles)."""
        return 0.0

    @property
    def extent(self) -> float:
        """max(length, ROTATION_RADIUS * rotation) [m]: the weight of the segment in sampling."""
        return max(self.length, ROTATION_RADIUS * self.rotation)

    def path_length(self, p_world_start) -> float:
        """Path length [m] of the grasp centre that starts at ``p_world_start`` (a rotation's: its
        arc, |angle| times the centre's distance from the axis; 0 through the grasp centre)."""
        return self.length

    def extent_from(self, p_world_start) -> float:
        """max(`extent`, `path_length`): a rotation about a distant pivot (a door's hinge) weighs
        by its arc, not by ROTATION_RADIUS alone."""
        return max(self.extent, self.path_length(p_world_start))


@dataclasses.dataclass(frozen=True, eq=False)
class Translate(_Segment):
    """M(s) = [I, s v]: the grasp frame moves by ``vector`` v [m, world]."""

    vector: np.ndarray
    main: bool = False
    kind: ClassVar[str] = "translate"

    def __post_init__(self):
        v = np.asarray(self.vector, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(v)):
            raise ValueError(f"Translate.vector must be finite, got {v.tolist()}")
        object.__setattr__(self, "vector", v)

    def motion(self, s, p_world_start=None):
        return _rigid(np.eye(3), s * self.vector)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.vector))

    def scaled(self, f: float) -> Translate:
        """The same motion with its extent scaled by f."""
        return dataclasses.replace(self, vector=self.vector * f)


@dataclasses.dataclass(frozen=True, eq=False)
class Rotate(_Segment):
    """M(s) = [R, p - R p], R = exp(s a [k]x): ``angle`` a [rad] about unit ``axis`` k through
    ``point`` p [m, world]; ``point`` None: through the grasp centre at the segment's start."""

    axis: np.ndarray
    angle: float
    point: np.ndarray | None = None
    main: bool = False
    kind: ClassVar[str] = "rotate"

    def __post_init__(self):
        object.__setattr__(self, "axis", _unit(self.axis, "Rotate.axis"))
        if not math.isfinite(self.angle):
            raise ValueError(f"Rotate.angle must be finite, got {self.angle}")
        object.__setattr__(self, "angle", float(self.angle))
        if self.point is not None:
            object.__setattr__(self, "point", np.asarray(self.point, dtype=np.float64).reshape(3))

    def motion(self, s, p_world_start=None):
        if self.point is None and p_world_start is None:
            raise ValueError("a rotation through the grasp centre needs the grasp centre (p_world_start)")
        c = self.point if self.point is not None else np.asarray(p_world_start, dtype=np.float64)
        R = axis_angle_matrix(self.axis, s * self.angle)
        return _rigid(R, c - R @ c)

    @property
    def rotation(self) -> float:
        return abs(self.angle)

    def path_length(self, p_world_start) -> float:
        if self.point is None:
            return 0.0
        r = np.asarray(p_world_start, dtype=np.float64).reshape(3) - self.point
        return self.rotation * float(np.linalg.norm(r - (r @ self.axis) * self.axis))

    def scaled(self, f: float) -> Rotate:
        return dataclasses.replace(self, angle=self.angle * f)


@dataclasses.dataclass(frozen=True, eq=False)
class Circle(_Segment):
    """M(s) = [I, r ((cos 2 pi n s - 1) e1 + sin 2 pi n s e2)]: ``turns`` n circles of
    ``radius`` r [m] about ``axis`` (right-hand rule), from the start point, orientation held."""

    axis: np.ndarray
    radius: float
    turns: float
    main: bool = False
    kind: ClassVar[str] = "circle"

    def __post_init__(self):
        object.__setattr__(self, "axis", _unit(self.axis, "Circle.axis"))
        if not (math.isfinite(self.radius) and self.radius > 0 and math.isfinite(self.turns)):
            raise ValueError(f"Circle needs radius > 0 and finite turns, got {self.radius}, {self.turns}")

    def motion(self, s, p_world_start=None):
        e1, e2 = perpendicular_basis(self.axis)
        a = 2.0 * math.pi * self.turns * s
        return _rigid(np.eye(3), self.radius * ((math.cos(a) - 1.0) * e1 + math.sin(a) * e2))

    @property
    def length(self) -> float:
        return 2.0 * math.pi * self.radius * abs(self.turns)

    def scaled(self, f: float) -> Circle:
        return dataclasses.replace(self, turns=self.turns * f)


Segment = Union[Translate, Rotate, Circle]


@dataclasses.dataclass(frozen=True, eq=False)
class TaskMotion:
    """A program of segments, exactly one of which is ``main`` (its completion is the task's).

    ``regrasp``: the main rotation may be done in several turns, the gripper letting go and
    turning back in between (unscrewing a lid); a rollout then asks for one turn only
    (`for_rollout`).
    """

    segments: tuple[Segment, ...]
    regrasp: bool = False

    def __post_init__(self):
        segs = tuple(self.segments)
        if not segs:
            raise ValueError("a TaskMotion needs at least one segment")
        if not all(isinstance(s, (Translate, Rotate, Circle)) for s in segs):
            raise TypeError("TaskMotion segments must be Translate, Rotate or Circle")
        n_main = sum(bool(s.main) for s in segs)
        if n_main != 1:
            raise ValueError(f"exactly one segment must be main, got {n_main}")
        object.__setattr__(self, "segments", segs)

    @property
    def main(self) -> int:
        """Index of the main segment."""
        return next(i for i, s in enumerate(self.segments) if s.main)

    @property
    def main_segment(self) -> Segment:
        return self.segments[self.main]

    @property
    def main_extent(self) -> tuple[float, str]:
        """(extent, unit) of the main segment: rotations in rad, else the path length in m."""
        s = self.main_segment
        return (s.rotation, "rad") if isinstance(s, Rotate) else (s.length, "m")

    def for_rollout(self, regrasp_span: float) -> TaskMotion:
        """The program a grasp must be able to follow without letting go: with ``regrasp``, the
        main rotation cut to at most ``regrasp_span`` [rad] (its first turn); else itself."""
        if not self.regrasp:
            return self
        segs = list(self.segments)
        s = segs[self.main]
        if isinstance(s, Rotate) and abs(s.angle) > regrasp_span:
            segs[self.main] = dataclasses.replace(s, angle=math.copysign(regrasp_span, s.angle))
        return TaskMotion(tuple(segs), regrasp=False)

    def steps_per_segment(self, n_steps: int, p_world_grasp=None) -> np.ndarray:
        """Samples per segment: one each, the other n - n_seg by largest remainder of extent
        (`_Segment.extent_from` the grasp centre's start of each segment when ``p_world_grasp``,
        the program's start, is given; else `_Segment.extent`)."""
        n_seg = len(self.segments)
        if int(n_steps) != n_steps or n_steps < n_seg:
            raise ValueError(f"n_steps must be an integer >= the number of segments ({n_seg}), got {n_steps}")
        if p_world_grasp is None:
            extent = np.array([s.extent for s in self.segments])
        else:
            c0, extent = np.asarray(p_world_grasp, dtype=np.float64).reshape(3), []
            for seg in self.segments:
                extent.append(seg.extent_from(c0))
                c0 = _apply(seg.motion(1.0, c0), c0)
            extent = np.array(extent)
        counts = np.ones(n_seg, dtype=int)
        spare = int(n_steps) - n_seg
        if spare == 0:
            return counts
        share = extent / extent.sum() * spare if extent.sum() > 0 else np.full(n_seg, spare / n_seg)
        base = np.floor(share).astype(int)
        left = spare - int(base.sum())
        order = np.argsort(-(share - base), kind="stable")
        base[order[:left]] += 1
        return counts + base

    def world_motions(self, n_steps: int, p_world_grasp) -> tuple[np.ndarray, np.ndarray]:
        """(M [n_steps, 4, 4] float64, main_mask [n_steps] bool): T_world_grasp(k) = M[k] @ T_world_grasp(0).

        The program is sampled at the END of n_steps sub-steps, ``steps_per_segment`` of them
        in each segment at s = j / n_i (j = 1..n_i), so M[-1] is the whole program and a
        segment's last sample is its end. ``p_world_grasp`` [3], the grasp centre at the start
        of the program, resolves rotations "through the grasp centre" (their c_0 is where the
        earlier segments have moved it).
        """
        p0 = np.asarray(p_world_grasp, dtype=np.float64).reshape(3)
        counts = self.steps_per_segment(n_steps, p0)
        M = np.empty((int(n_steps), 4, 4))
        mask = np.zeros(int(n_steps), dtype=bool)
        M_start = np.eye(4)
        k = 0
        for seg, n in zip(self.segments, counts):
            c0 = M_start[:3, :3] @ p0 + M_start[:3, 3]
            for j in range(1, n + 1):
                M[k] = seg.motion(j / n, c0) @ M_start
                mask[k] = seg.main
                k += 1
            M_start = M[k - 1].copy()
        return M, mask

    @classmethod
    def from_annotation(
        cls, motion_type, d_world_linear=None, d_world_angular=None, distance: float = 0.15, angle: float = math.pi / 2
    ) -> TaskMotion:
        """A default program from a Phase 1 answer, for a robot where no scene declares one.

        linear: translate ``distance`` [m] along d_linear; rotational: rotate ``angle`` [rad]
        about d_angular through the grasp centre; mixed_linear, balanced, mixed_rotational: the
        translation, then the rotation; main: the translation for mixed_linear, else the rotation.
        """
        m = str(getattr(motion_type, "value", motion_type))
        known = ("linear", "mixed_linear", "balanced", "mixed_rotational", "rotational")
        if m not in known:
            raise ValueError(f"unknown motion type {m!r}; one of {', '.join(known)}")
        segs: list[Segment] = []
        if m != "rotational":
            if d_world_linear is None:
                raise ValueError(f"motion type {m!r} needs d_world_linear")
            segs.append(Translate(distance * _unit(d_world_linear, "d_world_linear"), main=m in ("linear", "mixed_linear")))
        if m != "linear":
            if d_world_angular is None:
                raise ValueError(f"motion type {m!r} needs d_world_angular")
            segs.append(Rotate(_unit(d_world_angular, "d_world_angular"), angle, None, main=m != "mixed_linear"))
        return cls(tuple(segs))
