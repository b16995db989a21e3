"""Phase 2 (drive): choose the complement's base pose q = (x, y, theta) on an SE(2) grid.

Paper Section 4.2. Candidates lie on a grid around the target p* (``extent`` and ``spacing`` in
x / y, ``n_headings`` headings), oriented by the anchor's forward axis. Two kernels, each written
for ONE candidate and vmapped, check in order (`_reach_stage` on every candidate: filters 1, 2, 5
and the scores; `_view_stage`, filters 3 and 4, only on the candidates that pass 1 and 2, in
steps of ``view_chunk``: on the default grid about 3 % of them, see `view_stage_survivors`)

Every robot fact (joints, frames, collision geoms) comes from the complement's `RobotSpec`.

1. footprint collision: the complement's footprint spheres (the Stretch's base, mast and head)
   against the body obstacles (``BODY_GROUPS``: room and table, wheelchair, user, anchor arm;
   objects on the table cannot meet the base, mast or head without the mast meeting the table
   first). Exact, but culled: each candidate's footprint is measured against the
   ``footprint_cull`` boxes and capsules nearest by a bound over clusters of its spheres
   (`collision.robot_world_distance_culled`), and against the whole world only where that bound
   cannot certify the result (`footprint_uncertified`; ~1 % of the default grid);
2. reach: position IK of the tool frame onto p* over the spec's ``reach_joints`` (the Stretch:
   lift, arm and wrist yaw, wrist pitch / roll at 0; base fixed), within joint limits. With the
   robot's optional closed-form seed (`RobotSpec.reach_seed`; the Stretch's
   `joinjax.robots.stretch3.reach_seed`) one seed polished by a few damped least-squares
   steps; without one (or with ``analytic_seed`` off) generic DLS from ``fallback_seeds``
   seeds for ``fallback_ik_iterations`` steps, the best kept; this gives the reach configuration;
3. arm collision: the arm spheres at the reach configuration against the body obstacles (not
   the objects: the arm reaches among them; Phase 3 checks the gripper itself);
4. visibility: the head is aimed at p* (pan / tilt solved, within limits); p* must project
   inside the image (with a margin) and the line of sight must be clear of every obstacle and
   object but the target itself;
5. drive: the base can get there from the complement's start pose: the candidate's position
   lies in the start's connected component of the floor's rotation-safe free space
   (`joinjax.free_space`, baked once per scene on the host, a traced [size, size] map here).
   It runs last in the attribution, so its count is the number of poses that pass every
   other filter but cannot be driven to (the cause of most of the simulated failures before it
   existed: base poses between table legs or behind the wheelchair);

and scores every candidate with S = w_d S_d + w_oee S_oee + w_obase S_obase (`joinjax.scores`).
Infeasible candidates are masked (score -inf), never dropped; ``removed_by`` says which filter
removed each. Weights and geometry are traced: a new scene or weight vector of the same shapes
does not recompile. `plan_base_pose` is the host wrapper (numpy in, result out, typed error).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from joinjax import scores
from joinjax.base_pose_model import ComplementModel, complement_model, footprint_sweep, stretch_model  # noqa: F401 (re-exported)
from joinjax.base_pose_refine import refine
from joinjax.batching import map_where
from joinjax.collision import CollisionWorld, robot_world_distance, robot_world_distance_culled, segment_world_hit
from joinjax.config_checks import check_base_pose_config
from joinjax.errors import JoinError
from joinjax.free_space import FreeSpace, drivable_at, unrestricted
from joinjax.robots.ik import IKConfig, ik_one, spd_solve, spread_seeds

#: codes of ``removed_by`` (0 = feasible), in the order the filters run
FILTERS = ("feasible", "collision", "reach", "arm_collision", "visibility", "drive")

#: obstacle groups the robot's body is checked against (the line of sight sees all groups)
BODY_GROUPS = ("environment", "wheelchair", "user", "anchor")


class NoFeasibleBasePose(JoinError):
    """No candidate base pose passed every filter; the message gives per-filter counts."""

    def __init__(self, message: str, counts: dict[str, int]):
        super().__init__(message)
        self.counts = counts


@dataclass(frozen=True)
class BasePoseConfig:
    """Static settings of Phase 2 (a shape-setting field recompiles when changed; weights do not).
    Each field's ``#:`` comment is its one documentation (`joinjax.planner.PlannerConfig`)."""

    extent: float = 1.0  #: m: half-width of the square grid of candidate base positions around p*
    spacing: float = 0.1  #: m: the grid step
    n_headings: int = 12  #: base headings in [-pi, pi) at every grid position
    #: (w_d, w_oee, w_obase) of S = w_d S_d + w_oee S_oee + w_obase S_obase, >= 0, not all 0,
    #: normalised to sum 1 when the config is built; the weights `JoinPlanner.drive` traces when a
    #: call gives none (`make_problem` takes its own; changing them never recompiles)
    weights: tuple[float, float, float] = scores.DEFAULT_WEIGHTS
    #: m: the base-to-target distance S_d prefers, S_d = exp(-(delta - delta*)^2 / sigma_d^2)
    delta_star: float = scores.DELTA_STAR
    sigma_d: float = scores.SIGMA_D  #: m: sigma_d of S_d (its width)
    reach_tol: float = 0.01  #: m: position tolerance of the reach IK
    #: start the reach IK and the head from the robot's closed forms (`RobotSpec.reach_seed`; the
    #: Stretch's `stretch3.reach_seed`, `look_at_seed`); off, or without one: the fallback below
    analytic_seed: bool = True
    fallback_seeds: int = 4  #: the fallback's DLS seeds (``q_nominal`` first, then spread over the joint ranges) ...
    fallback_ik_iterations: int = 24  #: ... its DLS steps from each seed ...
    fallback_head_iterations: int = 6  #: ... and the steps that aim the head
    ik_iterations: int = 3  #: DLS iterations of the reach (from the closed-form seed)
    #: the constant of the DLS damping (1e-5 keeps the reach configuration insensitive to
    #: rounding at the wrist-yaw singularity; see tests/reference)
    ik_damping_floor: float = 1e-5
    head_iterations: int = 2  #: look-at Gauss-Newton iterations of the head
    margin: float = 0.02  #: m: collision clearance of the footprint and the arm
    image_margin: float = 10.0  #: pixels p* must keep from the image border
    #: (fx, fy, cx, cy, width, height) of the head camera without intrinsics (the planner passes the observation's)
    camera: tuple[float, float, float, float, int, int] = (462.0, 462.0, 319.5, 179.5, 640, 360)
    min_depth: float = 0.25  #: m: the nearest range at which the head camera sees p* usefully ...
    max_depth: float = 3.0  #: m: ... and the farthest
    view_chunk: int = 256  #: candidates per step of the arm / visibility stage (`view_stage_survivors`; any value: the same result)
    #: boxes and capsules (each) whose footprint distance is computed exactly per candidate, the
    #: nearest by a cluster bound (`collision.robot_world_distance_culled`); the whole world only
    #: where the bound cannot certify it (any value: the same result; 0: the whole world for every candidate)
    footprint_cull: int = 3
    footprint_chunk: int = 64  #: candidates per step of that whole-world fallback (`footprint_uncertified`; any value: the same result)
    refine: bool = False  #: continuous optax refinement of the ``refine_top_k`` best candidates (`joinjax.base_pose_refine.refine`)
    refine_top_k: int = 8  #: candidates the refinement starts from
    refine_steps: int = 25  #: Adam steps of the refinement ...
    refine_lr: float = 0.01  #: ... at this learning rate

    def __post_init__(self):
        # every range, naming the field as the Hydra tree does (planner.base_pose.sigma_d)
        weights = check_base_pose_config(self)
        if weights != self.weights:  # a list, or not summing to 1
            object.__setattr__(self, "weights", weights)
        if min(self.fallback_seeds, self.fallback_ik_iterations, self.fallback_head_iterations) < 1:
            raise ValueError("BasePoseConfig: fallback_seeds, fallback_ik_iterations and fallback_head_iterations must be >= 1")
        if self.view_chunk < 1:
            raise ValueError(f"BasePoseConfig.view_chunk must be >= 1 (candidates per step of the arm / visibility stage), got {self.view_chunk}")
        if self.footprint_cull < 0 or self.footprint_chunk < 1:
            raise ValueError(f"BasePoseConfig: footprint_cull must be >= 0 (0: no cull) and footprint_chunk >= 1, got "
                             f"{self.footprint_cull} and {self.footprint_chunk}")  # fmt: skip
        if self.spacing <= 0 or self.extent <= 0 or self.n_headings < 1:
            raise ValueError("BasePoseConfig: extent and spacing must be > 0 and n_headings >= 1")

    @property
    def n_xy(self) -> int:
        return int(round(2 * self.extent / self.spacing)) + 1

    @property
    def n_candidates(self) -> int:
        return self.n_xy**2 * self.n_headings


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class BasePoseProblem:
    """The traced inputs of Phase 2 (world frame)."""

    p_world_target: jax.Array  # [3]
    p_world_anchor_ee: jax.Array  # [3] the anchor's tool point
    T_world_anchor: jax.Array  # [4, 4] the anchor arm's base frame (+x forward)
    world: CollisionWorld  # everything, for the line of sight ("target" is see-through)
    obstacles: CollisionWorld  # the BODY_GROUPS part of ``world``, for footprint and arm
    weights: jax.Array  # [3]
    q_nominal: jax.Array  # [nq] complement joint values for the joints Phase 2 does not solve
    camera: jax.Array  # [6] (fx, fy, cx, cy, width, height) of the head camera
    free_space: FreeSpace  # the drivable map (`joinjax.free_space`); `unrestricted()` turns the filter off


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class BasePoseResult:
    """Every candidate's pose, scores and fate, plus the argmax."""

    candidates: jax.Array  # [n, 3] (x, y, theta)
    score: jax.Array  # [n] S, -inf where infeasible
    s_d: jax.Array  # [n]
    s_oee: jax.Array  # [n]
    s_obase: jax.Array  # [n]
    removed_by: jax.Array  # [n] int index into FILTERS (0 = feasible)
    q_reach: jax.Array  # [n, nq] reach configuration, head aimed at p* (not aimed where filter 1 or 2 removed it)
    reach_err: jax.Array  # [n] m
    d_footprint: jax.Array  # [n] m, signed clearance of the footprint spheres at the seed (filter 1)
    d_arm: jax.Array  # [n] m, signed clearance of the arm spheres at the reach configuration (filter 3); NaN where filter 1 or 2 removed it
    best: jax.Array  # [] index of the best candidate
    feasible_count: jax.Array  # []

    @property
    def best_pose(self):
        return self.candidates[self.best]

    @property
    def best_q(self):
        return self.q_reach[self.best]

    def counts(self) -> dict[str, int]:
        """How many candidates each filter removed (and how many survived)."""
        removed = np.asarray(self.removed_by)
        return {name: int(np.sum(removed == i)) for i, name in enumerate(FILTERS)}


def grid_heading(T_world_anchor):
    """Yaw of the anchor's forward (x) axis in the world XY plane: the grid's orientation."""
    return jnp.arctan2(T_world_anchor[1, 0], T_world_anchor[0, 0])


def candidate_grid(p_world_target, T_world_anchor, cfg: BasePoseConfig):
    """(x, y, theta) candidates [n_xy^2 * n_headings, 3] on a grid centred on the target's XY.

    The grid's axes and heading origin follow the anchor's forward axis, so the grid moves
    with the scene: a rigid SE(2) motion of the world moves every candidate by that motion.
    """
    psi = grid_heading(T_world_anchor)
    offsets = jnp.linspace(-cfg.extent, cfg.extent, cfg.n_xy)
    headings = -jnp.pi + 2 * jnp.pi * jnp.arange(cfg.n_headings) / cfg.n_headings
    gx, gy, gt = jnp.meshgrid(offsets, offsets, headings, indexing="ij")
    c, s = jnp.cos(psi), jnp.sin(psi)
    x = p_world_target[0] + c * gx.ravel() - s * gy.ravel()
    y = p_world_target[1] + s * gx.ravel() + c * gy.ravel()
    theta = jnp.mod(gt.ravel() + psi + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.stack([x, y, theta], axis=-1)


def _look_at(robot, q, p_world_target, active, iterations, camera_frame):
    """Aim the head camera's optical (+z) axis at p*: a few damped Gauss-Newton steps on
    e = z_cam x u (u the unit line of sight), over head pan / tilt, clipped to limits."""
    lower, upper = jnp.asarray(robot.lower, q.dtype), jnp.asarray(robot.upper, q.dtype)
    kernel = robot.chain(camera_frame).fk_jacobian

    def step(_, q):
        p, R, J = kernel(q)
        u = p_world_target - p
        u = u / (jnp.linalg.norm(u) + 1e-9)
        e = jnp.cross(R[:, 2], u)  # rotation that turns z_cam toward u (small-angle)
        e = e + jnp.where(jnp.dot(R[:, 2], u) < 0.0, R[:, 0], 0.0)  # kick when looking away
        Ja = J[3:, active]
        dq = Ja.T @ spd_solve(Ja @ Ja.T + 1e-4 * jnp.eye(3, dtype=q.dtype), e)
        return jnp.clip(q.at[active].add(dq), lower, upper)

    return jax.lax.fori_loop(0, iterations, step, q)


def _reach_stage(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem, pose, cull: bool = False) -> ReachStage:
    """Filters 1 (footprint), 2 (reach), 5 (drive) and the scores of ONE candidate (all candidates);
    ``cull``: the footprint against the ``cfg.footprint_cull`` nearest primitives of each kind,
    ``foot_sure`` False where that is not certified the whole world's (`footprint_uncertified`)."""
    robot = model.robot
    dtype = problem.p_world_target.dtype
    p_target = problem.p_world_target
    p_base = jnp.concatenate([pose[:2], jnp.zeros(1, dtype)])
    q0 = problem.q_nominal.astype(dtype).at[jnp.asarray(model.base_idx)].set(pose)
    closed_form = cfg.analytic_seed and model.seed is not None
    if closed_form:  # closed-form reach and look-at, polished by the iterations below
        c, s_ = jnp.cos(pose[2]), jnp.sin(pose[2])
        d = p_target - p_base
        p_base_target = jnp.stack([c * d[0] + s_ * d[1], -s_ * d[0] + c * d[1], d[2]])
        q0 = q0.at[jnp.asarray(model.reach_active)].set(model.seed.reach(
            p_base_target, robot.lower[model.reach_active], robot.upper[model.reach_active]))
        pan, tilt = model.seed.look_at(p_base_target)
        q0 = q0.at[jnp.asarray(model.head_active)].set(jnp.clip(
            jnp.stack([pan, tilt]), robot.lower[model.head_active], robot.upper[model.head_active]))  # fmt: skip

    # 2. reach: position IK of the tool frame (closed-form seed, or the best of the fallback seeds)
    ik_cfg = IKConfig(iterations=cfg.ik_iterations if closed_form else cfg.fallback_ik_iterations, damping=1e-2,
                      damping_floor=cfg.ik_damping_floor, rot_weight=0.0, pos_tol=cfg.reach_tol, rot_tol=np.inf)  # fmt: skip
    if closed_form:
        ik = ik_one(robot, model.grasp_frame, model.reach_active, q0, p_target, None, ik_cfg)
        q_reach, reach_ok, reach_err = ik.q, ik.converged, ik.pos_err
    else:
        iks = jax.vmap(lambda q: ik_one(robot, model.grasp_frame, model.reach_active, q, p_target, None, ik_cfg))(
            spread_seeds(q0, model.reach_active, robot.lower, robot.upper, cfg.fallback_seeds))
        k = jnp.argmin(iks.pos_err + jnp.where(iks.converged, 0.0, 1e3))
        q_reach, reach_ok, reach_err = iks.q[k], iks.converged[k], iks.pos_err[k]

    # 1. footprint against the body obstacles: at the seed (the closed form's footprint does not
    # move with the arm), else at the reach configuration with the head aimed (a torso lift may carry it)
    q_view = q_reach
    if not closed_form:
        q_view = _look_at(robot, q_reach, p_target, model.head_active, cfg.fallback_head_iterations, model.camera_frame)
    q_foot = q0 if closed_form else q_view
    p_bodies, R_bodies = robot.tree.poses(q_foot)
    spheres, radii = model.footprint.world_spheres(p_bodies, R_bodies), jnp.asarray(model.footprint.radius, dtype)
    if cull and cfg.footprint_cull:
        d_foot, _, foot_sure = robot_world_distance_culled(spheres, radii, problem.obstacles, model.footprint_clusters,
                                                           cfg.footprint_cull, cfg.footprint_cull)  # fmt: skip
    else:
        (d_foot, _), foot_sure = robot_world_distance(spheres, radii, problem.obstacles), jnp.array(True)

    # scores (computed for every candidate; masked by feasibility in `solve_base_pose`)
    p_wrist, _ = robot.chain(model.wrist_frame).fk(q_reach)
    s_d = scores.distance_score(p_base, p_target, cfg.delta_star, cfg.sigma_d)
    s_oee = scores.ee_opposition_score(p_target, problem.p_world_anchor_ee, p_wrist)
    s_obase = scores.base_opposition_score(p_target, p_base, problem.T_world_anchor)
    s = scores.base_pose_score(s_d, s_oee, s_obase, problem.weights)
    drive_ok = drivable_at(problem.free_space, pose[:2])
    return ReachStage(s, s_d, s_oee, s_obase, d_foot > cfg.margin, reach_ok, drive_ok, q_reach, q_view, reach_err, d_foot,
                      foot_sure, spheres)  # fmt: skip


def _view_stage(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem, q_reach, q_view):
    """Filters 3 (arm) and 4 (visibility) of ONE candidate at its reach configuration:
    (arm_ok, visible, q_view with the head aimed at p*, d_arm)."""
    robot = model.robot
    dtype = problem.p_world_target.dtype
    p_target = problem.p_world_target
    if cfg.analytic_seed and model.seed is not None:  # 4. aim the head (the fallback aimed it in `_reach_stage`)
        q_view = _look_at(robot, q_reach, p_target, model.head_active, cfg.head_iterations, model.camera_frame)

    # 3. arm at the reach configuration, objects left out
    p_bodies, R_bodies = robot.tree.poses(q_reach)
    d_arm, _ = robot_world_distance(
        model.arm.world_spheres(p_bodies, R_bodies),
        jnp.asarray(model.arm.radius, dtype),
        problem.obstacles,
    )

    # 4. (cont.) project, line of sight
    p_cam, R_cam = robot.chain(model.camera_frame).fk(q_view)
    p_cam_target = R_cam.T @ (p_target - p_cam)
    fx, fy, cx, cy, width, height = problem.camera
    z = p_cam_target[2]
    u = fx * p_cam_target[0] / jnp.maximum(z, 1e-6) + cx
    v = fy * p_cam_target[1] / jnp.maximum(z, 1e-6) + cy
    m = cfg.image_margin
    in_view = (z > cfg.min_depth) & (z < cfg.max_depth) & (u > m) & (u < width - m) & (v > m) & (v < height - m)
    sight_end = p_target - 0.03 * (p_target - p_cam) / (jnp.linalg.norm(p_target - p_cam) + 1e-9)
    clear = ~segment_world_hit(p_cam, sight_end, problem.world.without_groups("target"))
    return d_arm > cfg.margin, in_view & clear, q_view, d_arm


def _removed_by(foot_ok, reach_ok, arm_ok, visible, drive_ok):
    """The first filter (1-5, `FILTERS`) that removes a candidate, 0 when none does."""
    return jnp.where(~foot_ok, 1, jnp.where(~reach_ok, 2, jnp.where(~arm_ok, 3, jnp.where(~visible, 4,
                     jnp.where(~drive_ok, 5, 0)))))  # fmt: skip


def _evaluate_candidate(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem, pose):
    """Every filter and score of ONE candidate, both stages (the kernel of the refinement and of the
    benchmark's chunked grids; `solve_base_pose` runs `_view_stage` where filters 1, 2 pass)."""
    a = _reach_stage(model, cfg, problem, pose)
    arm_ok, visible, q_view, d_arm = _view_stage(model, cfg, problem, a.q_reach, a.q_view)
    removed_by = _removed_by(a.foot_ok, a.reach_ok, arm_ok, visible, a.drive_ok)
    return CandidateEval(a.score, a.s_d, a.s_oee, a.s_obase, removed_by, q_view, a.reach_err, a.d_footprint, d_arm)


class ReachStage(NamedTuple):
    """What `_reach_stage` knows about one candidate."""

    score: jax.Array
    s_d: jax.Array
    s_oee: jax.Array
    s_obase: jax.Array
    foot_ok: jax.Array
    reach_ok: jax.Array
    drive_ok: jax.Array
    q_reach: jax.Array  # the reach configuration
    q_view: jax.Array  # the fallback's, head aimed; the closed form's: q_reach (aimed in `_view_stage`)
    reach_err: jax.Array
    d_footprint: jax.Array
    foot_sure: jax.Array  # d_footprint is the whole world's (False: the cull's, to be recomputed)
    foot_spheres: jax.Array  # [ns, 3] the footprint's sphere centres (world), where it was checked


class CandidateEval(NamedTuple):
    """Everything the kernel knows about one candidate."""

    score: jax.Array
    s_d: jax.Array
    s_oee: jax.Array
    s_obase: jax.Array
    removed_by: jax.Array
    q_view: jax.Array
    reach_err: jax.Array
    d_footprint: jax.Array  # signed clearance of the footprint (m)
    d_arm: jax.Array  # signed clearance of the arm at the reach configuration (m)


def view_stage_survivors(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem, a: ReachStage):
    """`_view_stage` where filters 1 and 2 pass (~3 % of the default grid), ``cfg.view_chunk`` at a
    time (`joinjax.batching.map_where`): (arm_ok, visible, q_view, d_arm), with (True, True, the
    first stage's q_view, NaN) where it did not run (filter 1 or 2 removed those anyway)."""
    n = a.q_reach.shape[0]
    fill = (jnp.ones(n, bool), jnp.ones(n, bool), a.q_view, jnp.full(n, jnp.nan, a.q_reach.dtype))
    return map_where(lambda row: _view_stage(model, cfg, problem, *row), a.foot_ok & a.reach_ok, (a.q_reach, a.q_view),
                     fill, cfg.view_chunk)  # fmt: skip


def footprint_uncertified(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem, a: ReachStage) -> ReachStage:
    """``a`` with the footprint's whole-world distance (and filter 1) where the cull could not
    certify it (~1 % of the default grid), ``cfg.footprint_chunk`` at a time (`map_where`)."""

    radii = jnp.asarray(model.footprint.radius, a.foot_spheres.dtype)
    whole_world = lambda spheres: robot_world_distance(spheres, radii, problem.obstacles)[0]  # noqa: E731
    d = map_where(whole_world, ~a.foot_sure, a.foot_spheres, a.d_footprint, cfg.footprint_chunk)
    return a._replace(d_footprint=d, foot_ok=d > cfg.margin, foot_sure=jnp.ones_like(a.foot_sure))


def solve_base_pose(model: ComplementModel, cfg: BasePoseConfig, problem: BasePoseProblem) -> BasePoseResult:
    """Filter and score the whole grid (pure JAX; jit this, with ``cfg`` static; ``model`` is a pytree):
    `_reach_stage` vmapped over every candidate, then `_view_stage` over those that pass filters 1
    and 2 (`view_stage_survivors`); ``d_arm`` is NaN where filter 1 or 2 removed the candidate."""
    candidates = candidate_grid(problem.p_world_target, problem.T_world_anchor, cfg)
    a = jax.vmap(lambda pose: _reach_stage(model, cfg, problem, pose, cull=True))(candidates)
    if cfg.footprint_cull:
        a = footprint_uncertified(model, cfg, problem, a)
    arm_ok, visible, q_view, d_arm = view_stage_survivors(model, cfg, problem, a)
    removed_by = _removed_by(a.foot_ok, a.reach_ok, arm_ok, visible, a.drive_ok)
    feasible = removed_by == 0
    score = jnp.where(feasible, a.score, -jnp.inf)
    result = BasePoseResult(
        candidates=candidates, score=score, s_d=a.s_d, s_oee=a.s_oee, s_obase=a.s_obase, removed_by=removed_by,
        q_reach=q_view, reach_err=a.reach_err, d_footprint=a.d_footprint, d_arm=d_arm,
        best=jnp.argmax(score), feasible_count=jnp.sum(feasible),
    )  # fmt: skip
    if cfg.refine:  # `joinjax.base_pose_refine` (optax)
        result = refine(lambda pose: _evaluate_candidate(model, cfg, problem, pose), cfg, result)
    return result


class BasePosePlanner:
    """Phase 2 behind one compiled function: ``planner(problem) -> BasePoseResult``.

    Compiled once per (config, world bucket) shape; weights and geometry are traced.
    """

    def __init__(self, robot, cfg: BasePoseConfig = BasePoseConfig()):
        self.robot = robot
        self.cfg = cfg
        self.model = complement_model(robot)
        # a function object of its own: jit's cache (and `_cache_size`, the planner's compile count)
        # is per function object, shared by every jit of the same function
        self._solve = jax.jit(functools.partial(solve_base_pose), static_argnums=1)

    def solve(self, problem: BasePoseProblem) -> BasePoseResult:
        return self._solve(self.model, self.cfg, problem)

    def plan(self, problem: BasePoseProblem) -> BasePoseResult:
        """`solve`, then raise `NoFeasibleBasePose` (with per-filter counts) if nothing survived."""
        result = self.solve(problem)
        if int(result.feasible_count) == 0:
            counts = result.counts()
            detail = ", ".join(f"{k}: {v}" for k, v in counts.items() if k != "feasible")
            raise NoFeasibleBasePose(
                f"no feasible base pose among {self.cfg.n_candidates} candidates "
                f"({self.cfg.n_xy}x{self.cfg.n_xy} grid, {self.cfg.spacing} m spacing, {self.cfg.n_headings} headings, "
                f"extent {self.cfg.extent} m); removed by {detail}. Try a larger extent, a finer grid or "
                f"check that the target is within the {self.robot.name}'s reach from free floor",
                counts,
            )
        return result


def make_problem(p_world_target, p_world_anchor_ee, T_world_anchor, world: CollisionWorld, q_nominal,
                 weights=scores.DEFAULT_WEIGHTS, *, buckets=None, camera=None,
                 free_space: FreeSpace | None = None) -> BasePoseProblem:  # fmt: skip
    """Build a `BasePoseProblem` from host arrays, checking shapes (float dtype of JAX's default).

    ``world`` holds every obstacle and object; its `BODY_GROUPS` part becomes ``obstacles``.
    ``buckets = ((n_boxes, n_capsules), (n_body_boxes, n_body_capsules))`` pads both to fixed
    sizes (the planner's shape buckets); without it they keep their own sizes. ``camera`` is
    (fx, fy, cx, cy, width, height) or a `joinjax.camera.Intrinsics` (default: `BasePoseConfig`'s).
    ``free_space``: the drivable map of the ``drive`` filter (`joinjax.free_space.build_free_space`);
    None: `joinjax.free_space.unrestricted` (every pose drivable, the filter off).
    """
    if camera is None:
        camera = BasePoseConfig.camera
    elif hasattr(camera, "fx"):
        camera = (camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
    # host (numpy) arrays of JAX's float dtype: jit moves them in its one dispatch, where an
    # eager jnp.asarray per leaf cost more than the rest of the host side of Phase 2
    f = jnp.result_type(float)
    arr = lambda x, shape, name: _checked(_cast_quietly(x, f), shape, name)  # noqa: E731
    obstacles = world.select(*BODY_GROUPS)
    if buckets is not None:
        world, obstacles = world.padded(*buckets[0]), obstacles.padded(*buckets[1])
    cast = lambda w: jax.tree.map(lambda a: np.array(a, f) if np.issubdtype(np.asarray(a).dtype, np.floating) else np.array(a), w)  # noqa: E731
    return BasePoseProblem(
        p_world_target=arr(p_world_target, (3,), "p_world_target"),
        p_world_anchor_ee=arr(p_world_anchor_ee, (3,), "p_world_anchor_ee"),
        T_world_anchor=arr(T_world_anchor, (4, 4), "T_world_anchor"),
        world=cast(world),
        obstacles=cast(obstacles),
        weights=arr(weights, (3,), "weights"),
        q_nominal=np.array(q_nominal, f),
        camera=arr(camera, (6,), "camera"),
        free_space=_free_space(free_space if free_space is not None else unrestricted(), f),
    )


def _free_space(free: FreeSpace, f) -> FreeSpace:
    drivable = np.asarray(free.drivable)
    if drivable.ndim != 2 or drivable.shape[0] != drivable.shape[1]:
        from joinjax.errors import ShapeError

        raise ShapeError(f"free_space.drivable must be a square [size, size] map, got {drivable.shape}")
    return FreeSpace(np.array(drivable, bool), np.array(free.origin, f), np.array(free.resolution, f))


def _cast_quietly(x, dtype) -> np.ndarray:
    """``np.array(x, dtype)`` without numpy's overflow warning: a value beyond the dtype's range
    becomes inf, which `_checked` refuses with a typed error naming the field."""
    with np.errstate(over="ignore"):
        return np.array(x, dtype)


def _checked(a, shape, name):
    from joinjax.errors import ShapeError
    from joinjax.untrusted import InputError

    if a.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} has non-finite values in {a.dtype} (NaN / inf, or beyond float32's range, "
                         f"|x| > 3.4e38): {np.asarray(a).tolist()}", field=name)  # fmt: skip
    return a
