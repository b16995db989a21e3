"""The paper's task-agnostic baseline, in spirit: a STAND-IN for AnyGrasp + SAM3 (neither runs
here) with OK-Robot's base placement. What it is, and what it is not:

* It IS task-agnostic in the way the paper's baseline is: the base pose is chosen by the
  target's position alone (no opposition, no task direction), the grasp by a geometric
  quality on the whole segmented target OBJECT (SAM3 is prompted with the object; it does not
  know which part, or which way, the task will move it), and its own collisions are checked
  as AnyGrasp's are (on the observed cloud, before choosing).
* It is NOT AnyGrasp: no learned network, no multi-view fusion, no grasp-width regression; the
  quality below is the classical antipodal / normal-alignment measure (GPD-style). Nor is it
  SAM3: the segmentation is the renderer's ground truth, so it never misses the object (the
  paper's two pouring failures where SAM3 missed the bottle do not happen here).
* It shares JOIN's Phase 1 (the target point), the Phase-2 grid and its feasibility mask
  (footprint, reach, arm, visibility, and whatever filters the grid gains: it picks only poses
  the grid calls feasible), the close-range view, the Stretch IK and the executor, so that it
  fails, where it fails, for the grasp it picks, not for parking.

Base pose (OK-Robot: drive to the nearest navigable pose from which the arm reaches the object
comfortably, facing it; `comfortable_base_order`). In the base frame the Stretch's grasp
centre at wrist yaw 0 moves along the arm axis u (the base's -y) from o (arm retracted), read
off the model by the complement's `RobotSpec.arm_axis` hook (`joinjax.robots.stretch3.arm_axis`;
a complement without one cannot run this baseline: `methods.UnsupportedRobotError`). For
candidate i with the target at
t_i (base frame, XY):

    s_i = (t_i - o) . u,   l_i = (t_i - o) . u_perp,   phi_i = atan2(|l_i|, s_i)
    cost_i = |s_i - r_c| + w_face |phi_i| + w_drive ||xy_i - xy_start||

r_c = ``reach_extension`` (half the arm's 0.52 m: the comfortable reach), w_face in m/rad,
w_drive (small) makes it the NEAREST such pose from the start. Only feasible candidates
(``removed_by == 0``) are ranked; none of JOIN's scores enter.

SAM3 stand-in: the scene's segmentation of the close-range view restricted to the target
OBJECT (every part of it). AnyGrasp stand-in: a GPD-style sampler on that segmented,
single-view cloud (`sample_grasps`):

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
5. approach (its own collisions while closing in): the ``approach_top_k`` best valid ones by
   Q are swept back along the approach, the gripper model at p - s a for
   s = ``approach_step``, 2 ``approach_step``, .. ``approach_distance`` against the full cloud
   (object included: the fingers may not touch it before they straddle it); any contact
   removes the candidate (``approach_free``);
6. reachability: the ``ik_top_k`` best by Q of the rest get a Stretch IK at the base pose
   (base_x within +-0.3 m, as Phase 3) and must leave room for a pre-grasp
   ``pregrasp_standoff`` back along the approach (`pregrasp_room`: the base-forward / lift /
   arm motion that backs the gripper off along -a, as a motion planner would ask of a
   grasp's pre-grasp pose); the best-Q reachable one is the proposal, the reachable ones are
   the candidate set (for the grasp-adjustment metric).

Everything is numpy / scipy / C MuJoCo, except the gripper test (one jitted kernel per bucket).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree

from joinjax.base_pose import FILTERS, NoFeasibleBasePose
from joinjax.geometry import wrap_angle
from joinjax.grasp import COLLIDE_CHUNK, GripperModel, gripper_collision_counts

__all__ = [
    "SamplerConfig",
    "BaseRuleConfig",
    "GraspSet",
    "estimate_normals",
    "sample_grasps",
    "proximity_index",
    "comfortable_base_cost",
    "comfortable_base_order",
    "diverse_order",
    "pregrasp_room",
]


@dataclasses.dataclass(frozen=True)
class SamplerConfig:
    n_samples: int = 160  # surface points of the segmented object grasps are sampled at
    n_rolls: int = 4  # finger axes per point (over a half turn)
    depths: tuple[float, ...] = (0.0, 0.015)  # m the grasp centre is pushed in along the approach
    k_normals: int = 12  # neighbours of each point's PCA normal
    max_object_points: int = 2048  # the segmented object's cloud subsampled to at most this many points
    max_scene_points: int = 8192  # the scene cloud (collisions) likewise
    min_points: int = 15  # object points needed between the fingers
    open_width: float = 0.10  # m between the open fingers
    collision_margin: float = 0.005  # m the fingers and palm keep from the scene cloud
    ik_top_k: int = 48  # best-quality candidates checked for reachability (IK)
    approach_distance: float = 0.10  # m swept back along the approach (the executor's first standoff)
    approach_step: float = 0.02  # m between swept poses (thinner than any object part it must catch)
    approach_top_k: int = 64  # best-quality valid candidates whose approach is swept
    pregrasp_standoff: float = 0.05  # m of pre-grasp room the IK solution must leave (0: no check)
    seed: int = 0  # of the sampler's random draws


@dataclasses.dataclass
class GraspSet:
    """Sampled grasps in the base frame: every candidate, its filters and quality."""

    R: np.ndarray  # [K, 3, 3] R_base_grasp (x approach, y finger axis)
    p: np.ndarray  # [K, 3]
    quality: np.ndarray  # [K]
    n_between: np.ndarray  # [K]
    collision: np.ndarray  # [K] bool
    fits: np.ndarray  # [K] bool (enough points between, narrower than the opening)
    approach_free: np.ndarray | None = None  # [K] bool: swept approach collision-free (False: not swept)

    @property
    def valid(self) -> np.ndarray:
        """Collision-free at the grasp pose and the object fits between the fingers."""
        return ~self.collision & self.fits

    @property
    def usable(self) -> np.ndarray:
        """`valid` and its approach swept collision-free: what the baseline may choose."""
        free = np.ones_like(self.fits) if self.approach_free is None else self.approach_free
        return self.valid & free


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


def _collision_kernel(gripper: GripperModel):
    """jit(margin, R[B, 3, 3], p[B, 3], points[P, 3], valid[P]) -> counts[B]: Phase 3's
    `joinjax.grasp.gripper_collision_counts` (candidates a chunk at a time)."""
    return jax.jit(lambda m, R, p, pts, ok: gripper_collision_counts(gripper, m, R, p, pts, ok))


def _collision_counts(gripper: GripperModel, margin: float, R, p, points, valid, bucket: int) -> np.ndarray:
    """`gripper_collision` for every candidate (padded to ``bucket`` rows, rounded up to a
    multiple of `joinjax.grasp.COLLIDE_CHUNK`: one compilation)."""
    bucket = -(-int(bucket) // COLLIDE_CHUNK) * COLLIDE_CHUNK
    key = (id(gripper), bucket, points.shape)
    if key not in _COLLIDE:
        if len(_COLLIDE) >= 4:
            _COLLIDE.pop(next(iter(_COLLIDE)))
        _COLLIDE[key] = _collision_kernel(gripper)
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
    local = (obj[None] - p[:, None]) @ R  # [K, P, 3]: R^T (q - p) per point (batched BLAS, not einsum)
    half = cfg.open_width / 2
    between = (
        (local[..., 0] >= gripper.region_x[0]) & (local[..., 0] <= gripper.region_x[1])
        & (np.abs(local[..., 2]) <= gripper.region_half_z) & (np.abs(local[..., 1]) <= half)
    )  # fmt: skip
    n_between = between.sum(axis=1)
    y_axis = R[:, :, 1]
    align = np.abs(y_axis @ normals.T)  # [K, P] |n_p . y_k|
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
    gs = GraspSet(R, p, quality, n_between, collision, fits)
    gs.approach_free = approach_free(gs, gripper, pts, ok, cfg)
    return gs


def approach_free(gs: GraspSet, gripper: GripperModel, points, valid, cfg: SamplerConfig) -> np.ndarray:
    """[K] bool: the ``approach_top_k`` best `GraspSet.valid` candidates by quality whose gripper,
    swept back along its approach a = R[:, 0] to p - s a, s = step .. ``approach_distance``,
    touches no valid point (`gripper_collision` at every s); False for the others."""
    K = len(gs.quality)
    out = np.zeros(K, bool)
    offsets = np.arange(1, int(round(cfg.approach_distance / cfg.approach_step)) + 1) * cfg.approach_step
    cand = np.flatnonzero(gs.valid)
    cand = cand[np.argsort(-gs.quality[cand], kind="stable")][: cfg.approach_top_k]
    if len(offsets) == 0 or len(cand) == 0:
        out[cand] = True
        return out
    R = np.repeat(gs.R[cand], len(offsets), axis=0)
    p = (gs.p[cand][:, None, :] - offsets[None, :, None] * gs.R[cand][:, None, :, 0]).reshape(-1, 3)
    bucket = cfg.approach_top_k * len(offsets)
    counts = _collision_counts(gripper, cfg.collision_margin, R, p, points, valid, bucket)
    out[cand] = counts.reshape(len(cand), len(offsets)).sum(axis=1) == 0
    return out


def pregrasp_room(J_pos: np.ndarray, q_prismatic: np.ndarray, lower: np.ndarray, upper: np.ndarray, a: np.ndarray) -> float:
    """How far (m) the gripper can back off along -``a`` from q by the columns of ``J_pos``
    [3, n] (base forward, lift, arm: the first column has no limit):

        dq = lstsq(J_pos, -a)   (per metre),   room = min_i (limit_i - q_i) / dq_i  over i >= 1
    """
    dq = np.linalg.lstsq(np.asarray(J_pos, np.float64), -np.asarray(a, np.float64) / np.linalg.norm(a), rcond=None)[0]
    room = np.inf
    for i in range(1, len(dq)):
        if dq[i] > 1e-12:
            room = min(room, (upper[i] - q_prismatic[i]) / dq[i])
        elif dq[i] < -1e-12:
            room = min(room, (lower[i] - q_prismatic[i]) / dq[i])
    return float(max(room, 0.0))


@dataclasses.dataclass(frozen=True)
class BaseRuleConfig:
    """OK-Robot's base placement (module docstring): m, rad; weights in m/rad and m/m."""

    reach_extension: float = 0.26  # r_c: arm extension of the comfortable reach (half of 0.52 m)
    facing_weight: float = 0.2  # w_face (m/rad)
    drive_weight: float = 0.05  # w_drive (m/m): nearest among the comfortable poses
    min_separation: float = 0.15  # m: successive poses of the ranking (base adjustment) differ by this ...
    min_separation_deg: float = 30.0  # ... or by this heading


def comfortable_base_cost(candidates, p_world_target, p_world_start, o_base, u_base, cfg: BaseRuleConfig = BaseRuleConfig()) -> np.ndarray:
    """cost[n] of each candidate (x, y, theta) (module docstring): |s - r_c| + w_face |phi| +
    w_drive ||xy - xy_start||, with s, l the target's coordinates along / across the arm axis
    ``u_base`` from ``o_base`` (both base-frame XY)."""
    c = np.asarray(candidates, np.float64)
    th = c[:, 2]
    d = np.asarray(p_world_target, np.float64)[:2] - c[:, :2]
    # target in each base frame: R(theta)^T d
    t = np.stack([np.cos(th) * d[:, 0] + np.sin(th) * d[:, 1], -np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]], -1)
    u = np.asarray(u_base, np.float64)[:2]
    u = u / np.linalg.norm(u)
    u_perp = np.array([-u[1], u[0]])
    rel = t - np.asarray(o_base, np.float64)[:2]
    s, lat = rel @ u, rel @ u_perp
    phi = np.arctan2(np.abs(lat), s)
    drive = np.linalg.norm(c[:, :2] - np.asarray(p_world_start, np.float64)[:2], axis=1)
    return np.abs(s - cfg.reach_extension) + cfg.facing_weight * np.abs(phi) + cfg.drive_weight * drive


def diverse_order(candidates, key, removed_by, k: int, min_separation: float, min_separation_deg: float) -> np.ndarray:
    """Up to ``k`` feasible candidate indices by ascending ``key``, each at least ``min_separation``
    (XY, m) or ``min_separation_deg`` (heading) from every one before it (the next poses an
    operator would try are not the neighbouring grid cells)."""
    c = np.asarray(candidates, np.float64)
    key = np.where(np.asarray(removed_by) == 0, np.asarray(key, np.float64), np.inf)
    chosen: list[int] = []
    for i in np.argsort(key, kind="stable"):
        if not np.isfinite(key[i]) or len(chosen) >= k:
            break
        far = True
        for j in chosen:
            dth = abs(wrap_angle(c[i, 2] - c[j, 2]))
            if np.linalg.norm(c[i, :2] - c[j, :2]) < min_separation and math.degrees(dth) < min_separation_deg:
                far = False
                break
        if far:
            chosen.append(int(i))
    return np.array(chosen, int)


def comfortable_base_order(candidates, removed_by, p_world_target, p_world_start, o_base, u_base,
                           cfg: BaseRuleConfig = BaseRuleConfig(), k: int = 8) -> np.ndarray:  # fmt: skip
    """The baseline's ranking of the feasible Phase-2 candidates (`comfortable_base_cost`, then
    `diverse_order`); element 0 is its base pose. Raises ValueError when none is feasible."""
    cost = comfortable_base_cost(candidates, p_world_target, p_world_start, o_base, u_base, cfg)
    order = diverse_order(candidates, cost, removed_by, k, cfg.min_separation, cfg.min_separation_deg)
    if len(order) == 0:
        raise ValueError("no feasible base pose to choose from")
    return order


class NoFeasibleProximityPose(NoFeasibleBasePose, ValueError):
    """`NoFeasibleBasePose` of the proximity baseline (still a ``ValueError``, as it was)."""


def proximity_index(candidates: np.ndarray, removed_by: np.ndarray, p_world_target: np.ndarray) -> int:
    """The feasible Phase-2 candidate nearest the target (XY): the old baseline's base pose (it
    parks under the table top; `comfortable_base_order` replaced it)."""
    d = np.linalg.norm(np.asarray(candidates)[:, :2] - np.asarray(p_world_target)[:2], axis=1)
    d = np.where(np.asarray(removed_by) == 0, d, np.inf)
    if not np.isfinite(d).any():  # also for an empty grid: numpy's argmin would fail untyped
        removed = np.asarray(removed_by).reshape(-1)
        counts = {name: int(np.sum(removed == i)) for i, name in enumerate(FILTERS)}
        detail = ", ".join(f"{k}: {v}" for k, v in counts.items() if k != "feasible")
        raise NoFeasibleProximityPose(f"no feasible base pose among {removed.size} candidates for the proximity "
                                 f"baseline; removed by {detail}", counts)  # fmt: skip
    return int(np.argmin(d))
