"""Numpy versions of `joinjax.collision`'s queries, vectorised over the primitives of ONE query.

The same formulas (and the same 1e-12 guards) as the JAX kernels:

    sphere / box:      d = ||max(|c_b| - h, 0) + 1e-12|| + min(max_i(|c_b|_i - h_i), 0) - r,  c_b = R^T (c - center)
    sphere / capsule:  d = ||c - closest(c, [a, b]) + 1e-12|| - r - r_cap
    segment / box:     slab test on the box grown by ``margin``
    segment / capsule: Ericson's segment-segment distance < r_cap + margin

A world is a `NumpyWorld`: only the valid primitives of a `joinjax.collision.CollisionWorld`
(the JAX side masks its padding to +1e3, which never wins a minimum over a real primitive).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from joinjax.collision import GROUP

_FAR = 1e3


@dataclass(frozen=True)
class NumpyWorld:
    box_center: np.ndarray  # [nb, 3]
    box_rot: np.ndarray  # [nb, 3, 3]
    box_half: np.ndarray  # [nb, 3]
    box_group: np.ndarray  # [nb]
    cap_a: np.ndarray  # [nc, 3]
    cap_b: np.ndarray
    cap_radius: np.ndarray  # [nc]
    cap_group: np.ndarray

    @staticmethod
    def from_world(world) -> "NumpyWorld":
        """The valid primitives of a (padded) `CollisionWorld`, float64."""
        bv, cv = np.asarray(world.box_valid, bool), np.asarray(world.cap_valid, bool)
        f = lambda a, m: np.asarray(a, np.float64)[m]  # noqa: E731
        return NumpyWorld(
            f(world.box_center, bv), f(world.box_rot, bv), f(world.box_half, bv), np.asarray(world.box_group)[bv],
            f(world.cap_a, cv), f(world.cap_b, cv), f(world.cap_radius, cv), np.asarray(world.cap_group)[cv],
        )  # fmt: skip

    def without_groups(self, *groups: str) -> "NumpyWorld":
        codes = [GROUP[g] for g in groups]
        kb, kc = ~np.isin(self.box_group, codes), ~np.isin(self.cap_group, codes)
        return NumpyWorld(self.box_center[kb], self.box_rot[kb], self.box_half[kb], self.box_group[kb],
                          self.cap_a[kc], self.cap_b[kc], self.cap_radius[kc], self.cap_group[kc])  # fmt: skip


def spheres_world_distance(c, r, world: NumpyWorld) -> float:
    """min over spheres (c[s, 3], r[s]) and primitives of the signed distance; +1e3 if none."""
    best = _FAR
    if len(world.box_half):
        rel = c[:, None, :] - world.box_center[None]  # [s, b, 3]
        c_box = np.einsum("bji,sbj->sbi", world.box_rot, rel)  # R^T (c - center)
        q = np.abs(c_box) - world.box_half[None]
        outside = np.sqrt(np.sum((np.maximum(q, 0.0) + 1e-12) ** 2, axis=-1))
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        best = min(best, float(np.min(outside + inside - r[:, None])))
    if len(world.cap_radius):
        a, ab = world.cap_a[None], (world.cap_b - world.cap_a)[None]  # [1, k, 3]
        t = np.sum((c[:, None, :] - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-12)
        closest = a + np.clip(t, 0.0, 1.0)[..., None] * ab
        d = np.sqrt(np.sum((c[:, None, :] - closest + 1e-12) ** 2, axis=-1)) - r[:, None] - world.cap_radius[None]
        best = min(best, float(np.min(d)))
    return best


def segment_boxes_hit(p0, p1, center, R, half, margin=0.0) -> np.ndarray:
    """[nb] bool: the segment [p0, p1] passes through each box grown by ``margin`` (slab test)."""
    a = np.einsum("bji,bj->bi", R, p0[None] - center)
    d = np.einsum("bji,j->bi", R, p1 - p0)
    h = half + margin
    small = np.abs(d) < 1e-12
    safe = np.where(small, 1e-12, d)
    t1, t2 = (-h - a) / safe, (h - a) / safe
    inside = np.abs(a) <= h
    t_lo = np.where(small, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_hi = np.where(small, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    enter, leave = np.max(t_lo, axis=-1), np.min(t_hi, axis=-1)
    return (enter <= leave) & (leave >= 0.0) & (enter <= 1.0)


def segment_segments_distance(p0, p1, q0, q1) -> np.ndarray:
    """[k] distances between the segment [p0, p1] and segments [q0[k], q1[k]] (Ericson 5.1.9)."""
    d1, d2, r = p1 - p0, q1 - q0, p0[None] - q0
    a, e, f = float(d1 @ d1), np.sum(d2 * d2, -1), np.sum(d2 * r, -1)
    c, b = r @ d1, d2 @ d1
    eps = 1e-12
    denom = a * e - b * b
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.maximum(denom, eps), 0.0, 1.0), 0.0)
    s = np.where(a > eps, s, 0.0)
    t = np.where(e > eps, (b * s + f) / np.maximum(e, eps), 0.0)
    s = np.where(t < 0.0, np.where(a > eps, np.clip(-c / max(a, eps), 0.0, 1.0), 0.0), s)
    s = np.where(t > 1.0, np.where(a > eps, np.clip((b - c) / max(a, eps), 0.0, 1.0), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    diff = p0[None] + d1[None] * s[:, None] - (q0 + d2 * t[:, None]) + 1e-12
    return np.sqrt(np.sum(diff * diff, -1))


def segment_world_hit(p0, p1, world: NumpyWorld, margin=0.0) -> bool:
    """True if the segment [p0, p1] passes through any primitive of ``world``."""
    if len(world.box_half) and np.any(segment_boxes_hit(p0, p1, world.box_center, world.box_rot, world.box_half, margin)):
        return True
    if len(world.cap_radius):
        return bool(np.any(segment_segments_distance(p0, p1, world.cap_a, world.cap_b) < world.cap_radius + margin))
    return False
