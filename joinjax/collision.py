"""Collision geometry for planning: the world as oriented boxes and capsules, robots as spheres.

The convention of cuRobo: the robot is a set of spheres attached to its bodies (here fitted to
the primitive collision boxes / capsules of our MJCF models), the world is a set of primitives.
Every query is a pure function of ONE sphere, segment or robot configuration; callers vmap.

Signed distances are positive when apart and negative when penetrating:

    sphere / box:      d = ||max(|c_b| - h, 0)|| + min(max_i(|c_b|_i - h_i), 0) - r,
                       c_b = R^T (c - center)                      (c in box coordinates)
    sphere / capsule:  d = ||c - closest(c, [a, b])|| - r - r_cap

`CollisionWorld` holds only arrays (a pytree), padded to fixed counts with a ``valid`` mask so
that scenes of the same padded size share one compiled planner. Each primitive carries an
integer ``group`` (see ``GROUPS``) so a filter can report what a candidate hit.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from jaxtyping import Array, Bool, Float, Int

#: obstacle groups (index = code stored in ``box_group`` / ``cap_group``)
GROUPS = ("environment", "wheelchair", "user", "anchor", "object", "target")
GROUP = {name: i for i, name in enumerate(GROUPS)}
_FAR = 1e3  # distance reported for padding entries


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class CollisionWorld:
    """Oriented boxes and capsules in the world frame, padded, each with a group code."""

    box_center: Float[Array, "nb 3"]
    box_rot: Float[Array, "nb 3 3"]  # R_world_box
    box_half: Float[Array, "nb 3"]
    box_group: Int[Array, " nb"]
    box_valid: Bool[Array, " nb"]
    cap_a: Float[Array, "nc 3"]
    cap_b: Float[Array, "nc 3"]
    cap_radius: Float[Array, " nc"]
    cap_group: Int[Array, " nc"]
    cap_valid: Bool[Array, " nc"]

    @property
    def n_boxes(self) -> int:
        return int(self.box_center.shape[0])

    @property
    def n_capsules(self) -> int:
        return int(self.cap_a.shape[0])

    @staticmethod
    def empty() -> "CollisionWorld":
        return CollisionWorld.build(boxes=[], capsules=[])

    @staticmethod
    def build(boxes=(), capsules=()) -> "CollisionWorld":
        """From lists of ``(center[3], R[3,3], half[3], group)`` and ``(a[3], b[3], r, group)``.

        ``group`` is a name of ``GROUPS`` or its code.
        """
        code = lambda g: GROUP[g] if isinstance(g, str) else int(g)  # noqa: E731
        nb, nc = len(boxes), len(capsules)
        bc = np.array([b[0] for b in boxes], float).reshape(nb, 3)
        br = np.array([b[1] for b in boxes], float).reshape(nb, 3, 3)
        bh = np.array([b[2] for b in boxes], float).reshape(nb, 3)
        bg = np.array([code(b[3]) for b in boxes], np.int32).reshape(nb)
        ca = np.array([c[0] for c in capsules], float).reshape(nc, 3)
        cb = np.array([c[1] for c in capsules], float).reshape(nc, 3)
        cr = np.array([c[2] for c in capsules], float).reshape(nc)
        cg = np.array([code(c[3]) for c in capsules], np.int32).reshape(nc)
        if np.any(bh < 0) or np.any(cr < 0):
            raise ValueError("box half extents and capsule radii must be >= 0")
        return CollisionWorld(bc, br, bh, bg, np.ones(nb, bool), ca, cb, cr, cg, np.ones(nc, bool))

    @staticmethod
    def from_mujoco(model: mujoco.MjModel, data: mujoco.MjData, geom_ids, groups) -> "CollisionWorld":
        """Convert MuJoCo geoms (at ``data``'s poses) into a world; ``groups`` one per geom.

        Boxes and capsules are exact; a sphere is a capsule of zero length; a cylinder is its
        bounding box (conservative). Planes, meshes and other types raise ValueError.
        """
        geom_ids = list(geom_ids)
        groups = [groups] * len(geom_ids) if isinstance(groups, (str, int)) else list(groups)
        if len(groups) != len(geom_ids):
            raise ValueError(f"{len(geom_ids)} geoms but {len(groups)} groups")
        boxes, caps = [], []
        for gid, group in zip(geom_ids, groups):
            kind = int(model.geom_type[gid])
            size = model.geom_size[gid]
            center = data.geom_xpos[gid].copy()
            R = data.geom_xmat[gid].reshape(3, 3).copy()
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                boxes.append((center, R, size.copy(), group))
            elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                boxes.append((center, R, np.array([size[0], size[0], size[1]]), group))
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                axis = R[:, 2] * size[1]
                caps.append((center - axis, center + axis, size[0], group))
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                caps.append((center, center, size[0], group))
            else:
                name = model.geom(gid).name or f"#{gid}"
                raise ValueError(
                    f"geom {name!r} has type {mujoco.mjtGeom(kind).name}; CollisionWorld takes "
                    "box, cylinder, capsule and sphere geoms (leave planes and meshes out)"
                )
        return CollisionWorld.build(boxes, caps)

    def concat(self, other: "CollisionWorld") -> "CollisionWorld":
        """Both worlds' primitives in one (padding entries kept, still masked)."""
        return CollisionWorld(*(np.concatenate([np.asarray(getattr(self, f.name)), np.asarray(getattr(other, f.name))])
                                for f in fields(self)))  # fmt: skip

    def padded(self, n_boxes: int, n_capsules: int) -> "CollisionWorld":
        """Pad with invalid entries to exactly ``n_boxes`` / ``n_capsules`` (fixed shapes for jit)."""
        if self.n_boxes > n_boxes or self.n_capsules > n_capsules:
            from joinjax.errors import ShapeError  # typed (a ValueError): JoinPlanner.plan raises JoinErrors only

            raise ShapeError(
                f"world has {self.n_boxes} boxes and {self.n_capsules} capsules; it does not fit the "
                f"bucket ({n_boxes}, {n_capsules}): raise the planner's collision bucket sizes"
            )
        pb, pc = n_boxes - self.n_boxes, n_capsules - self.n_capsules

        def pad(a, n, fill):
            a = np.asarray(a)
            return np.concatenate([a, np.broadcast_to(np.asarray(fill, a.dtype), (n,) + a.shape[1:])])

        return CollisionWorld(
            pad(self.box_center, pb, _FAR), pad(self.box_rot, pb, np.eye(3)), pad(self.box_half, pb, 0.0),
            pad(self.box_group, pb, 0), pad(self.box_valid, pb, False),
            pad(self.cap_a, pc, _FAR), pad(self.cap_b, pc, _FAR), pad(self.cap_radius, pc, 0.0),
            pad(self.cap_group, pc, 0), pad(self.cap_valid, pc, False),
        )

    def select(self, *groups: str) -> "CollisionWorld":
        """A smaller world holding only the valid primitives of ``groups`` (host side: rows are
        dropped, so the result's shapes depend on the content; pad it before jit)."""
        codes = [GROUP[g] for g in groups]
        keep_b = np.asarray(self.box_valid) & np.isin(np.asarray(self.box_group), codes)
        keep_c = np.asarray(self.cap_valid) & np.isin(np.asarray(self.cap_group), codes)
        return CollisionWorld(*(np.asarray(getattr(self, f.name))[keep_b if f.name.startswith("box") else keep_c]
                                for f in fields(self)))  # fmt: skip

    def without_groups(self, *groups: str) -> "CollisionWorld":
        """The same world with the primitives of ``groups`` masked out (shapes unchanged; works on
        traced worlds inside jit too)."""
        codes = [GROUP[g] for g in groups]
        keep_b = jnp.all(jnp.stack([jnp.asarray(self.box_group) != c for c in codes]), axis=0)
        keep_c = jnp.all(jnp.stack([jnp.asarray(self.cap_group) != c for c in codes]), axis=0)
        return replace(self, box_valid=jnp.asarray(self.box_valid) & keep_b, cap_valid=jnp.asarray(self.cap_valid) & keep_c)


# ---------------------------------------------------------------------- distance kernels
def sphere_box_distance(c: Float[Array, "3"], r: Float[Array, ""], center: Float[Array, "3"], R: Float[Array, "3 3"],
                        half: Float[Array, "3"]) -> Float[Array, ""]:  # fmt: skip
    """Signed distance between a sphere (c, r) and an oriented box (center, R_world_box, half)."""
    c_box = R.T @ (c - center)
    q = jnp.abs(c_box) - half
    outside = jnp.linalg.norm(jnp.maximum(q, 0.0) + 1e-12)
    inside = jnp.minimum(jnp.max(q), 0.0)
    return outside + inside - r


def closest_point_on_segment(p: Float[Array, "3"], a: Float[Array, "3"], b: Float[Array, "3"]) -> Float[Array, "3"]:
    """Closest point to ``p`` on the segment [a, b] (a == b allowed)."""
    ab = b - a
    t = jnp.clip(jnp.dot(p - a, ab) / jnp.maximum(jnp.dot(ab, ab), 1e-12), 0.0, 1.0)
    return a + t * ab


def sphere_capsule_distance(c: Float[Array, "3"], r: Float[Array, ""], a: Float[Array, "3"], b: Float[Array, "3"],
                            radius: Float[Array, ""]) -> Float[Array, ""]:  # fmt: skip
    """Signed distance between a sphere (c, r) and a capsule ([a, b], radius)."""
    return jnp.linalg.norm(c - closest_point_on_segment(c, a, b) + 1e-12) - r - radius


def sphere_world_distance(c: Float[Array, "3"], r: Float[Array, ""], world: CollisionWorld
                          ) -> tuple[Float[Array, ""], Int[Array, ""]]:  # fmt: skip
    """(distance, group) of the nearest valid primitive to one sphere; +1e3 if none."""
    d_box = jax.vmap(sphere_box_distance, in_axes=(None, None, 0, 0, 0))(c, r, world.box_center, world.box_rot, world.box_half)
    d_cap = jax.vmap(sphere_capsule_distance, in_axes=(None, None, 0, 0, 0))(c, r, world.cap_a, world.cap_b, world.cap_radius)
    d = jnp.concatenate([jnp.where(world.box_valid, d_box, _FAR), jnp.where(world.cap_valid, d_cap, _FAR)])
    groups = jnp.concatenate([world.box_group, world.cap_group])
    i = jnp.argmin(d)
    return d[i], groups[i]


def segment_box_hit(p0: Float[Array, "3"], p1: Float[Array, "3"], center: Float[Array, "3"], R: Float[Array, "3 3"],
                    half: Float[Array, "3"], margin=0.0) -> Bool[Array, ""]:  # fmt: skip
    """True if the segment [p0, p1] passes through the box grown by ``margin`` (slab test)."""
    a = R.T @ (p0 - center)
    d = R.T @ (p1 - p0)
    h = half + margin
    safe = jnp.where(jnp.abs(d) < 1e-12, 1e-12, d)
    t1, t2 = (-h - a) / safe, (h - a) / safe
    parallel_inside = jnp.abs(a) <= h
    t_lo = jnp.where(jnp.abs(d) < 1e-12, jnp.where(parallel_inside, -jnp.inf, jnp.inf), jnp.minimum(t1, t2))
    t_hi = jnp.where(jnp.abs(d) < 1e-12, jnp.where(parallel_inside, jnp.inf, -jnp.inf), jnp.maximum(t1, t2))
    enter, leave = jnp.max(t_lo), jnp.min(t_hi)
    return (enter <= leave) & (leave >= 0.0) & (enter <= 1.0)


def segment_segment_distance(p0: Float[Array, "3"], p1: Float[Array, "3"], q0: Float[Array, "3"], q1: Float[Array, "3"]
                             ) -> Float[Array, ""]:  # fmt: skip
    """Shortest distance between segments [p0, p1] and [q0, q1] (Ericson, Real-Time Collision
    Detection, 5.1.9), robust to degenerate segments."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = jnp.dot(d1, d1), jnp.dot(d2, d2), jnp.dot(d2, r)
    c, b = jnp.dot(d1, r), jnp.dot(d1, d2)
    eps = 1e-12
    denom = a * e - b * b
    s = jnp.where(denom > eps, jnp.clip((b * f - c * e) / jnp.maximum(denom, eps), 0.0, 1.0), 0.0)
    s = jnp.where(a > eps, s, 0.0)
    t = jnp.where(e > eps, (b * s + f) / jnp.maximum(e, eps), 0.0)
    # clamp t and recompute s
    s = jnp.where(t < 0.0, jnp.where(a > eps, jnp.clip(-c / jnp.maximum(a, eps), 0.0, 1.0), 0.0), s)
    s = jnp.where(t > 1.0, jnp.where(a > eps, jnp.clip((b - c) / jnp.maximum(a, eps), 0.0, 1.0), 0.0), s)
    t = jnp.clip(t, 0.0, 1.0)
    return jnp.linalg.norm(p0 + d1 * s - (q0 + d2 * t) + 1e-12)


def segment_world_hit(p0: Float[Array, "3"], p1: Float[Array, "3"], world: CollisionWorld, margin=0.0) -> Bool[Array, ""]:
    """True if the segment [p0, p1] passes through any valid primitive (e.g. a line of sight)."""
    hit_box = jax.vmap(segment_box_hit, in_axes=(None, None, 0, 0, 0, None))(p0, p1, world.box_center, world.box_rot, world.box_half, margin)
    d_cap = jax.vmap(segment_segment_distance, in_axes=(None, None, 0, 0))(p0, p1, world.cap_a, world.cap_b)
    hit_cap = d_cap < world.cap_radius + margin
    return jnp.any(hit_box & world.box_valid) | jnp.any(hit_cap & world.cap_valid)


# ---------------------------------------------------------------------- robot spheres
def spheres_for_box(half: np.ndarray, max_per_axis: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Spheres (centres in box coordinates, radii) that cover a box with half extents ``half``.

    The box is cut into near-cubic cells (``n_i = ceil(h_i / min(h))`` per axis) and each cell
    gets its circumscribed sphere: the union contains the box (conservative by at most one
    cell half-diagonal minus the smallest half extent).
    """
    half = np.asarray(half, float)
    n = np.clip(np.ceil(half / max(half.min(), 1e-6) - 1e-9).astype(int), 1, max_per_axis)
    cell = half / n  # cell half extents
    axes = [(-half[i] + cell[i] * (2 * np.arange(n[i]) + 1)) for i in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return centres, np.full(len(centres), np.linalg.norm(cell))


@dataclass(frozen=True)
class RobotSpheres:
    """Collision spheres fixed to a robot's bodies: ``body[k]``, ``centre_body[k]``, ``radius[k]``."""

    body: Int[np.ndarray, " ns"]  # body id in the robot's MjModel
    centre_body: Float[np.ndarray, "ns 3"]  # in body coordinates
    radius: Float[np.ndarray, " ns"]
    geom: Int[np.ndarray, " ns"]  # geom id the sphere came from

    @staticmethod
    def from_model(model: mujoco.MjModel, geom_names=None, *, group: int = 3) -> "RobotSpheres":
        """Spheres for the box / capsule / sphere geoms of collision ``group`` (or the named ones)."""
        body, centres, radii, geoms = [], [], [], []
        names = None if geom_names is None else set(geom_names)
        for g in range(model.ngeom):
            name = model.geom(g).name
            if names is not None and name not in names:
                continue
            if names is None and int(model.geom_group[g]) != group:
                continue
            kind, size = int(model.geom_type[g]), model.geom_size[g]
            R_body_geom = np.zeros(9)
            mujoco.mju_quat2Mat(R_body_geom, model.geom_quat[g])
            R_body_geom = R_body_geom.reshape(3, 3)
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                c, r = spheres_for_box(size)
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                n = max(1, int(np.ceil(size[1] / size[0])) + 1)
                c = np.stack([np.zeros(n), np.zeros(n), np.linspace(-size[1], size[1], n)], -1)
                r = np.full(n, size[0])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                c, r = np.zeros((1, 3)), np.array([size[0]])
            else:
                raise ValueError(f"geom {name!r}: robot spheres are fitted to boxes, capsules and spheres only")
            centres.append(c @ R_body_geom.T + model.geom_pos[g])
            radii.append(r)
            body += [int(model.geom_bodyid[g])] * len(r)
            geoms += [g] * len(r)
        if names is not None:
            missing = names - {model.geom(g).name for g in set(geoms)}
            if missing:
                raise KeyError(f"no collision geoms named {sorted(missing)}")
        return RobotSpheres(np.array(body, int), np.concatenate(centres), np.concatenate(radii), np.array(geoms, int))

    def world_spheres(self, p_world_body: Float[Array, "nbody 3"], R_world_body: Float[Array, "nbody 3 3"]) -> Float[Array, "ns 3"]:
        """Sphere centres in the world from body poses ``p[nbody, 3]``, ``R[nbody, 3, 3]``."""
        return p_world_body[self.body] + jnp.einsum("kij,kj->ki", R_world_body[self.body], self.centre_body)


def distance_matrix(centres: Float[Array, "ns 3"], radii: Float[Array, " ns"], world: CollisionWorld
                    ) -> Float[Array, "ns np"]:  # fmt: skip
    """Signed distances [ns, n_boxes + n_capsules] of every sphere to every primitive (boxes first;
    1e3 for padding entries).

    The formulas of `sphere_box_distance` / `sphere_capsule_distance` for all spheres x
    primitives at once, with every 3-vector written out by component: on XLA:CPU this runs
    4-8x faster than vmapping the 3-vector kernels (which lower to tiny batched dots);
    tests/test_collision.py checks both agree.
    """
    c = [centres[:, None, i] for i in range(3)]  # [ns, 1] each
    R = world.box_rot
    rel = [c[i] - world.box_center[None, :, i] for i in range(3)]
    q = [jnp.abs(rel[0] * R[None, :, 0, i] + rel[1] * R[None, :, 1, i] + rel[2] * R[None, :, 2, i]) - world.box_half[None, :, i]
         for i in range(3)]  # fmt: skip   (|R^T (c - center)| - half)
    outside = jnp.sqrt(sum((jnp.maximum(x, 0.0) + 1e-12) ** 2 for x in q))
    d_box = outside + jnp.minimum(jnp.maximum(jnp.maximum(q[0], q[1]), q[2]), 0.0) - radii[:, None]
    ab = [world.cap_b[None, :, i] - world.cap_a[None, :, i] for i in range(3)]
    rc = [c[i] - world.cap_a[None, :, i] for i in range(3)]
    t = jnp.clip(sum(rc[i] * ab[i] for i in range(3)) / jnp.maximum(sum(x * x for x in ab), 1e-12), 0.0, 1.0)
    d_cap = jnp.sqrt(sum((rc[i] - t * ab[i] + 1e-12) ** 2 for i in range(3))) - radii[:, None] - world.cap_radius[None]
    return jnp.concatenate([jnp.where(world.box_valid[None], d_box, _FAR), jnp.where(world.cap_valid[None], d_cap, _FAR)], axis=1)


def robot_world_distance(centres: Float[Array, "ns 3"], radii: Float[Array, " ns"], world: CollisionWorld
                         ) -> tuple[Float[Array, ""], Int[Array, ""]]:  # fmt: skip
    """(min signed distance, group of the nearest primitive) over a robot's spheres (`distance_matrix`)."""
    d = distance_matrix(centres, radii, world)
    groups = jnp.concatenate([world.box_group, world.cap_group])
    k = jnp.argmin(d.reshape(-1))
    return d.reshape(-1)[k], groups[k % d.shape[1]]


def sphere_clusters(centres: np.ndarray, radii: np.ndarray, geom: np.ndarray, excess: float = 0.2) -> tuple[np.ndarray, ...]:
    """A static partition of a robot's spheres (indices, host numpy) for the bounds of
    `robot_world_distance_culled`: the spheres of one geom together, halved at the median of
    their longest extent until each cluster's bounding sphere (centroid C, R = max_s |c_s - C| +
    r_s, at the given centres) is at most ``excess`` m larger than its largest sphere."""

    def split(idx):
        c = centres[idx]
        bound = np.max(np.linalg.norm(c - c.mean(0), axis=1) + radii[idx])
        if len(idx) == 1 or bound - radii[idx].max() <= excess:
            return [idx]
        order = np.argsort(c[:, np.argmax(np.ptp(c, axis=0))], kind="stable")
        return split(idx[order[: len(idx) // 2]]) + split(idx[order[len(idx) // 2 :]])

    return tuple(part for g in np.unique(geom) for part in split(np.flatnonzero(geom == g)))


def robot_world_distance_culled(centres: Float[Array, "ns 3"], radii: Float[Array, " ns"], world: CollisionWorld,
                                clusters: tuple[np.ndarray, ...], k_boxes: int, k_capsules: int, slack: float = 1e-4
                                ) -> tuple[Float[Array, ""], Int[Array, ""], Bool[Array, ""]]:  # fmt: skip
    """(d, group, certified): `robot_world_distance` over the ``k_boxes`` boxes and ``k_capsules``
    capsules nearest by a lower bound, and whether that is the distance to the whole world.

    The signed distance to a convex primitive p is 1-Lipschitz, so for each sphere s of a
    cluster j (``clusters``, `sphere_clusters`) enclosed by the sphere (C_j, R_j), C_j the mean
    of its centres and R_j = max_s |c_s - C_j| + r_s (both from ``centres``),

        sdf_p(c_s) - r_s >= sdf_p(C_j) - R_j,      lb_p = min_j (sdf_p(C_j) - R_j).

    The exact distances (`distance_matrix`) to the selected primitives give d; every other
    primitive is at least lb_rest = min of its lb away, so ``certified = d < lb_rest - slack``
    (``slack`` m covers rounding) means d and its group are the whole world's. Where it is False
    the caller computes `robot_world_distance` (Phase 2 does, on those candidates only).
    """
    kb, kc = min(int(k_boxes), world.n_boxes), min(int(k_capsules), world.n_capsules)
    if (kb, kc) == (world.n_boxes, world.n_capsules) or kb + kc == 0 or not clusters:  # nothing to leave out, or to bound
        return (*robot_world_distance(centres, radii, world), jnp.array(True))
    world = jax.tree.map(jnp.asarray, world)  # host arrays too: the selection below is traced
    C = jnp.stack([centres[ix].mean(axis=0) for ix in clusters])
    R = jnp.stack([jnp.max(jnp.linalg.norm(centres[ix] - C[j], axis=-1) + radii[ix]) for j, ix in enumerate(clusters)])
    lb = jnp.min(distance_matrix(C, R, world), axis=0)  # [n_boxes + n_capsules]
    lb_box, lb_cap = lb[: world.n_boxes], lb[world.n_boxes :]
    nearest = lambda x, k: jax.lax.top_k(-x, k)[1] if k else jnp.zeros((0,), jnp.int32)  # noqa: E731
    ib, ic = nearest(lb_box, kb), nearest(lb_cap, kc)
    near = CollisionWorld(world.box_center[ib], world.box_rot[ib], world.box_half[ib], world.box_group[ib], world.box_valid[ib],
                          world.cap_a[ic], world.cap_b[ic], world.cap_radius[ic], world.cap_group[ic], world.cap_valid[ic])  # fmt: skip
    d, group = robot_world_distance(centres, radii, near)
    rest = jnp.minimum(jnp.min(jnp.where(world.box_valid, lb_box, jnp.inf).at[ib].set(jnp.inf), initial=jnp.inf),
                       jnp.min(jnp.where(world.cap_valid, lb_cap, jnp.inf).at[ic].set(jnp.inf), initial=jnp.inf))  # fmt: skip
    return d, group, d < rest - slack
