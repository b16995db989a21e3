"""Scene primitives as MuJoCo geoms: `Atom` (one geom), the atoms of a primitive, exact axis-aligned
extents, part frames, and the signed distance between two sets of placed geoms (host side, float64)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from joinjax.scene import _se3
from joinjax.scene.schema import Box, Capsule, Cylinder, SceneObject, Sphere, Tube

__all__ = ["Atom", "atoms", "aabb_half", "object_atoms", "part_frame", "min_distance", "PENETRATION_TOL"]

#: m: a placed geom (or the anchor arm) may not sink deeper into anything
PENETRATION_TOL = 1e-3


@dataclasses.dataclass(frozen=True)
class Atom:
    """One MuJoCo geom: type, MuJoCo size (half extents), pose in its parent frame."""

    kind: int
    size: tuple[float, float, float]
    T: np.ndarray
    rgba: tuple[float, float, float, float] | None
    name: str | None


def atoms(prim) -> list[Atom]:
    T = _se3.pose_T(prim.pos, prim.rpy_deg)
    if isinstance(prim, Box):
        return [Atom(mujoco.mjtGeom.mjGEOM_BOX, tuple(0.5 * s for s in prim.size), T, prim.rgba, prim.name)]
    if isinstance(prim, Cylinder):
        return [Atom(mujoco.mjtGeom.mjGEOM_CYLINDER, (prim.radius, 0.5 * prim.height, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Capsule):
        return [Atom(mujoco.mjtGeom.mjGEOM_CAPSULE, (prim.radius, 0.5 * prim.length, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Sphere):
        return [Atom(mujoco.mjtGeom.mjGEOM_SPHERE, (prim.radius, 0.0, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Tube):
        n = prim.segments
        r_mid = prim.radius - 0.5 * prim.thickness
        width = 2.0 * prim.radius * np.tan(np.pi / n)
        out = []
        for k in range(n):
            a = 2.0 * np.pi * k / n
            T_k = T @ _se3.make_T(_se3.rot_z(a), np.array([r_mid * np.cos(a), r_mid * np.sin(a), 0.0]))
            size = (0.5 * prim.thickness, 0.5 * width, 0.5 * prim.height)
            out.append(Atom(mujoco.mjtGeom.mjGEOM_BOX, size, T_k, prim.rgba, None))
        return out
    raise TypeError(f"not a primitive: {prim!r}")  # pragma: no cover


def aabb_half(kind: int, size, R: np.ndarray) -> np.ndarray:
    """Half extents along the parent's axes of a geom with rotation R (exact for each type)."""
    size = np.asarray(size, dtype=np.float64)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.abs(R) @ size
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.full(3, size[0])
    axis = np.abs(R[:, 2])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return axis * size[1] + size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return axis * size[1] + size[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
    raise ValueError(f"unsupported geom type {kind}")  # pragma: no cover


def object_atoms(obj: SceneObject) -> list[tuple[str, Atom]]:
    return [(part.name, atom) for part in obj.parts for prim in part.geoms for atom in atoms(prim)]


def part_frame(part) -> np.ndarray:
    """T_object_part: the part's frame, else its first geom's centre with the object's axes."""
    if part.frame is not None:
        return _se3.pose_T(part.frame.pos, part.frame.rpy_deg)
    return _se3.make_T(None, np.asarray(part.geoms[0].pos, dtype=np.float64))


#: m: `min_distance` reports distances up to this (farther pairs read as exactly this)
DISTANCE_CAP = 0.01


def _bounds(T: np.ndarray, atom: Atom) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned box of a placed geom (unbounded for a kind `aabb_half` does not know)."""
    try:
        h = aabb_half(atom.kind, atom.size, T[:3, :3])
    except ValueError:
        return np.full(3, -np.inf), np.full(3, np.inf)
    return T[:3, 3] - h, T[:3, 3] + h


def min_distance(a: Sequence[tuple[np.ndarray, Atom]], b: Sequence[tuple[np.ndarray, Atom]]) -> float:
    """Smallest signed distance between two sets of placed geoms (MuJoCo's collision functions),
    capped at `DISTANCE_CAP` (inf when a set is empty). Only the pairs whose bounding boxes come
    within the cap are handed to MuJoCo (the others are farther than the cap), so the cost grows
    with the near pairs, not with len(a) x len(b) (400 obstacles took 7 s a build before)."""
    a, b = list(a), list(b)
    if not a or not b:
        return float("inf")
    box_a = [_bounds(T, atom) for T, atom in a]
    box_b = [_bounds(T, atom) for T, atom in b]
    pairs = [(i, j) for i, (lo_i, hi_i) in enumerate(box_a) for j, (lo_j, hi_j) in enumerate(box_b)
             if np.all(lo_i <= hi_j + DISTANCE_CAP) and np.all(lo_j <= hi_i + DISTANCE_CAP)]  # fmt: skip
    if not pairs:
        return DISTANCE_CAP
    used_a = sorted({i for i, _ in pairs})
    used_b = sorted({j for _, j in pairs})
    spec = mujoco.MjSpec()
    index = {}
    for k, (side, i) in enumerate([("a", i) for i in used_a] + [("b", j) for j in used_b]):
        T, atom = (a if side == "a" else b)[i]
        spec.worldbody.add_geom(name=f"g{k}", type=atom.kind, size=list(atom.size), pos=T[:3, 3], quat=_se3.R_to_quat(T[:3, :3]))
        index[(side, i)] = k
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    best = DISTANCE_CAP
    for i, j in pairs:
        best = min(best, mujoco.mj_geomDistance(m, d, index[("a", i)], index[("b", j)], DISTANCE_CAP, None))
    return float(best)
