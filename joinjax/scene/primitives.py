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


def min_distance(a: Sequence[tuple[np.ndarray, Atom]], b: Sequence[tuple[np.ndarray, Atom]]) -> float:
    """Smallest signed distance between two sets of placed geoms (MuJoCo's collision functions)."""
    spec = mujoco.MjSpec()
    for k, (T, atom) in enumerate(list(a) + list(b)):
        spec.worldbody.add_geom(name=f"g{k}", type=atom.kind, size=list(atom.size), pos=T[:3, 3], quat=_se3.R_to_quat(T[:3, :3]))
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    best = np.inf
    for i in range(len(a)):
        for j in range(len(a), len(a) + len(b)):
            best = min(best, mujoco.mj_geomDistance(m, d, i, j, 0.01, None))
    return float(best)
