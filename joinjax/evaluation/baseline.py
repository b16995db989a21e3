"""The paper's task-agnostic baseline, in spirit: a geometric grasp sampler (a stand-in for
AnyGrasp + SAM3, neither of which runs here) and a proximity-only base pose.

SAM3 stand-in: the scene's segmentation of the close-range view restricted to the target
OBJECT (every part of it: SAM3 is prompted with the object, it does not know which part the
task needs). AnyGrasp stand-in: a GPD-style sampler on that segmented, single-view cloud:

1. normals: PCA of the ``k`` nearest points of each (subsampled) point, oriented toward the
   camera;
2. candidates: at ``n_samples`` surface points p (a fixed-seed draw), the approach is a = -n
   (into the surface), the grasp centre p + depth a for each of ``depths``, and ``n_rolls``
   finger axes y about a over a half turn (the SG3's fingers are symmetric), frame
   R = [a, y, a x y] as `joinjax.geometry.rotation_from_approach_roll`;
3. filters: the Phase-3 gripper model (`joinjax.grasp.gripper_collision`, fingers opened to
   ``open_width``) against the FULL close-range cloud; at least ``min_points`` object points
   between the fingers; the object's extent between them along y below ``open_width``;
4. grasp quality (the "AnyGrasp confidence"): antipodal alignment of the contact normals with
   the closing axis, times support,  Q = mean_between |n . y| * (1 - exp(-n_between / min_points));
5. reachability: the ``ik_top_k`` best by Q get a Stretch IK at the base pose (base_x within
   +-0.3 m, as Phase 3); the best-Q reachable one is the proposal, the reachable ones are the
   candidate set (for the grasp-adjustment metric).

Everything is numpy / scipy / C MuJoCo: no compilation.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree

from joinjax.base_pose import FILTERS, NoFeasibleBasePose
from joinjax.grasp import GripperModel, gripper_collision

__all__ = ["SamplerConfig", "GraspSet", "estimate_normals", "sample_grasps", "proximity_index"]


@dataclasses.dataclass(frozen=True)
class SamplerConfig:
    n_samples: int = 160
    n_rolls: int = 4
    depths: tuple[float, ...] = (0.0, 0.015)
    k_normals: int = 12
    max_object_points: int = 2048
    max_scene_points: int = 8192
    min_points: int = 15
    open_width: float = 0.10
    collision_margin: float = 0.005
    ik_top_k: int = 48
    seed: int = 0

    @staticmethod
    def from_dict(d: dict | None) -> "SamplerConfig":
        d = dict(d or {})
        if "depths" in d:
            d["depths"] = tuple(float(x) for x in d["depths"])
        return SamplerConfig(**d)


@dataclasses.dataclass
class GraspSet:
    """Sampled grasps in the base frame: every candidate, its filters and quality."""

    R: np.ndarray  # [K, 3, 3] R_base_grasp (x approach, y finger axis)
    p: np.ndarray  # [K, 3]
    quality: np.ndarray  # [K]
    n_between: np.ndarray  # [K]
    collision: np.ndarray  # [K] bool
    fits: np.ndarray  # [K] bool (enough points between, narrower than the opening)

    @property
    def valid(self) -> np.ndarray:
        return ~self.collision & self.fits


def estimate_normals(points: np.ndarray, viewpoint: np.ndarray, k: int = 12) -> np.ndarray:
    """Unit normals [P, 3]: the least-variance axis of each point's k nearest neighbours, turned
    toward ``viewpoint`` (n . (viewpoint - p) >= 0)."""
    points = np.asarray(points, np.float64)
    k = int(min(k, len(points)))
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx] - points[idx].mean(axis=1, keepdims=True)  # [P, k, 3]
    cov = np.einsum("pki,pkj->pij", nb, nb)
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, :, 0]
    flip = np.sum(n * (np.asarray(viewpoint) - points), axis=1) < 0
    n[flip] *= -1.0
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _frames(a: np.ndarray, rolls: np.ndarray) -> np.ndarray:
    """R [.., 3, 3] with x = a and the finger axis y turned by ``rolls`` from horizontal."""
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    up = np.array([0.0, 0.0, 1.0])
    ref = np.where(np.abs(x @ up)[..., None] > 1 - 1e-6, np.array([1.0, 0.0, 0.0]), up)
    z0 = ref - np.sum(ref * x, -1, keepdims=True) * x
    z0 /= np.linalg.norm(z0, axis=-1, keepdims=True)
    y0 = np.cross(z0, x)
    c, s = np.cos(rolls)[..., None], np.sin(rolls)[..., None]
    y = c * y0 + s * z0
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


_COLLIDE: dict = {}


def _collision_counts(gripper: GripperModel, margin: float, R, p, points, valid, bucket: int) -> np.ndarray:
    """`gripper_collision` for every candidate (padded to ``bucket`` rows: one compilation)."""
    key = (id(gripper), bucket, points.shape)
    if key not in _COLLIDE:
        _COLLIDE.clear()
        _COLLIDE[key] = jax.jit(jax.vmap(lambda m, g_R, g_p, pts, ok: gripper_collision(gripper, m, g_R, g_p, pts, ok),
                                         in_axes=(None, 0, 0, None, None)))  # fmt: skip
    k = len(R)
    Rb = np.broadcast_to(np.eye(3), (bucket, 3, 3)).copy()
    pb = np.full((bucket, 3), 1e3)
    Rb[:k], pb[:k] = R, p
    f = jnp.result_type(float)
    out = _COLLIDE[key](jnp.asarray(margin, f), jnp.asarray(Rb, f), jnp.asarray(pb, f), jnp.asarray(points, f), jnp.asarray(valid))
    return np.asarray(out)[:k]


def sample_grasps(object_points, scene_points, viewpoint, gripper: GripperModel, cfg: SamplerConfig = SamplerConfig()) -> GraspSet:
    """Sample and filter grasps on ``object_points`` [P, 3] (base frame; see the module docstring).

    ``scene_points`` is the whole close-range cloud (the collision test); ``viewpoint`` the
    camera position (normal orientation).
    """
    rng = np.random.default_rng(cfg.seed)
    obj = np.asarray(object_points, np.float64)
    if len(obj) > cfg.max_object_points:
        obj = obj[rng.choice(len(obj), cfg.max_object_points, replace=False)]
    if len(obj) < max(cfg.k_normals, 3):
        empty = np.zeros((0,))
        return GraspSet(np.zeros((0, 3, 3)), np.zeros((0, 3)), empty, empty.astype(int), empty.astype(bool), empty.astype(bool))
    normals = estimate_normals(obj, viewpoint, cfg.k_normals)
    picks = rng.choice(len(obj), min(cfg.n_samples, len(obj)), replace=False)
    rolls = np.arange(cfg.n_rolls) * (math.pi / cfg.n_rolls)
    a = -normals[picks]  # approach into the surface
    R = _frames(np.repeat(a, cfg.n_rolls, 0), np.tile(rolls, len(picks)))  # [S*M, 3, 3]
    p0 = np.repeat(obj[picks], cfg.n_rolls, 0)
    p = np.concatenate([p0 + d * R[:, :, 0] for d in cfg.depths])
    R = np.concatenate([R] * len(cfg.depths))

    # object points in each grasp frame: between the fingers?
    local = np.einsum("kji,kpj->kpi", R, obj[None] - p[:, None])  # [K, P, 3] = R^T (q - p)
    half = cfg.open_width / 2
    between = (
        (local[..., 0] >= gripper.region_x[0]) & (local[..., 0] <= gripper.region_x[1])
        & (np.abs(local[..., 2]) <= gripper.region_half_z) & (np.abs(local[..., 1]) <= half)
    )  # fmt: skip
    n_between = between.sum(axis=1)
    y_axis = R[:, :, 1]
    align = np.abs(np.einsum("pi,ki->kp", normals, y_axis))  # [K, P]
    mean_align = np.where(n_between > 0, (align * between).sum(1) / np.maximum(n_between, 1), 0.0)
    quality = mean_align * (1.0 - np.exp(-n_between / cfg.min_points))
    ys = np.where(between, local[..., 1], np.nan)
    with np.errstate(all="ignore"):
        width = np.nanmax(ys, axis=1) - np.nanmin(ys, axis=1)
    fits = (n_between >= cfg.min_points) & (np.nan_to_num(width, nan=np.inf) < cfg.open_width - 0.01)

    scene = np.asarray(scene_points, np.float64)
    if len(scene) > cfg.max_scene_points:
        scene = scene[rng.choice(len(scene), cfg.max_scene_points, replace=False)]
    pts = np.zeros((cfg.max_scene_points, 3))
    ok = np.zeros(cfg.max_scene_points, bool)
    pts[: len(scene)], ok[: len(scene)] = scene, True
    bucket = cfg.n_samples * cfg.n_rolls * len(cfg.depths)
    collision = _collision_counts(gripper, cfg.collision_margin, R, p, pts, ok, bucket) > 0
    return GraspSet(R, p, quality, n_between, collision, fits)


class NoFeasibleProximityPose(NoFeasibleBasePose, ValueError):
    """`NoFeasibleBasePose` of the proximity baseline (still a ``ValueError``, as it was)."""


def proximity_index(candidates: np.ndarray, removed_by: np.ndarray, p_world_target: np.ndarray) -> int:
    """The feasible Phase-2 candidate nearest the target (XY): the baseline's base pose."""
    d = np.linalg.norm(np.asarray(candidates)[:, :2] - np.asarray(p_world_target)[:2], axis=1)
    d = np.where(np.asarray(removed_by) == 0, d, np.inf)
    if not np.isfinite(d).any():  # also for an empty grid: numpy's argmin would fail untyped
        removed = np.asarray(removed_by).reshape(-1)
        counts = {name: int(np.sum(removed == i)) for i, name in enumerate(FILTERS)}
        detail = ", ".join(f"{k}: {v}" for k, v in counts.items() if k != "feasible")
        raise NoFeasibleProximityPose(f"no feasible base pose among {removed.size} candidates for the proximity "
                                 f"baseline; removed by {detail}", counts)  # fmt: skip
    return int(np.argmin(d))
