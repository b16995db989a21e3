"""The compared methods: JOIN, its ablations, the task-agnostic baseline and the teleop ceiling.

Every method runs Phase 1 (the annotator) and the Phase-2 grid of `joinjax.planner.JoinPlanner`
(the same filters: footprint, reach, arm, visibility, and any the grid gains) and then differs
in what it picks:

===================  ============================  =============================================
method (configs/     Phase 2: base pose            Phase 3: grasp
method/<name>.yaml)
===================  ============================  =============================================
join                 argmax S, weights as given    argmax w_task = w_cmb * sigma (the planner's)
join_plus            as join; when Phase 3 finds   as join, with the planner's task rollout
                     no grasp, the next ranked     (``planner.grasp.rollout``: the scene's task
                     poses (``base_fallbacks``)    motion rolled forward from every q*)
no_sd                S with w_d = 0                as join
no_soee              S with w_oee = 0              as join
no_sobase            S with w_obase = 0            as join
isotropic            as join                       argmax w_yosh * sigma, w_yosh = sqrt(det J J^T)
                                                   (Yoshikawa) at each candidate's q*
no_runway            as join                       argmax w_cmb (sigma left out)
random_grasp         as join                       uniform among the feasible candidates
anygrasp_standin     OK-Robot's rule: nearest      `joinjax.evaluation.baseline` (geometric
                     feasible pose at comfortable  sampler on the segmented object, antipodal
                     reach, facing the target      quality, approach swept collision-free)
teleop_oracle        the ``max_bases`` best        Phase-3 candidates by w_task, ``max_grasps``
                     feasible by S (diverse)       a base: the first whose EXECUTION succeeds
===================  ============================  =============================================

The ablations re-rank the planner's `joinjax.grasp.GraspResult` arrays (same candidates, same
feasibility), with the planner's tie rule (within ``TIE_TOL`` of the best, the wrist roll nearest
mid-range wins). Weight ablations zero one weight; the others keep their values (the argmax
does not depend on their scale).

Each method also RANKS the feasible base poses (`BaseSearch.order`: by S for JOIN and its
ablations, by the OK-Robot cost for the baseline; at most ``max_bases``, each ``min_separation``
/ ``min_separation_deg`` from the ones before, `joinjax.evaluation.baseline.diverse_order`):
element 0 is its proposal; the others are where an operator would move the base after a failed
drive (`joinjax.evaluation.trial`), and where the teleop oracle searches. `propose_at` makes the
method's proposal at any of them (a new close-range view, a new Phase 3).

The teleop oracle (the paper's "Teleop (upper bound)") is a search, not a ranking: it is the
ceiling of the table, what an operator who could try every one of these grasps would reach;
`joinjax.evaluation.trial.oracle_search` executes them. Its cost is bounded by
``max_bases`` x ``max_grasps`` executions (8 x 16 by default) and recorded per trial.

The close-range view (Phase 3's input) is taken where the planner takes it: at the base pose
with the arm stowed and the head aimed at p* (``DriveResult.q_look``).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from joinjax import camera, geometry
from joinjax.errors import JoinError
from joinjax.evaluation.baseline import (
    BaseRuleConfig,
    SamplerConfig,
    comfortable_base_order,
    diverse_order,
    pregrasp_room,
    sample_grasps,
)
from joinjax.evaluation.kinematics import RobotKinematics
from joinjax.grasp import TIE_TOL, GripperModel, NoFeasibleGrasp
from joinjax.planner import cloud_world, planar_base_transform
from joinjax.scores import DEFAULT_WEIGHTS
from joinjax.settings import from_mapping

__all__ = ["MethodConfig", "Proposal", "BaseSearch", "start", "propose", "propose_first", "propose_at", "rerank", "METHODS",
           "UnsupportedRobotError", "check_method_robot"]  # fmt: skip


class UnsupportedRobotError(JoinError, ValueError):
    """A method that cannot run with the chosen complement (the stand-in's base rule needs the
    arm axis of `RobotSpec.arm_axis`); the message names the field and the fix. Not a trial
    outcome: `joinjax.evaluation.trial.run_trial` re-raises it, the eval CLI refuses the job."""


def check_method_robot(method: "MethodConfig", spec) -> None:
    """`UnsupportedRobotError` unless ``method`` can run with the complement of `RobotSpec` ``spec``.

    The stand-in's two halves are the Stretch's geometry: OK-Robot's base rule
    (``method.base='comfortable'``) places the base along the arm's extension axis, and the
    geometric grasp (``method.grasp='geometric'``) asks for pre-grasp room along the prismatic
    back-off (base forward, lift, telescope, `baseline.pregrasp_room`). Both need a telescoping
    arm, which a spec declares by its ``arm_axis`` hook."""
    uses = [f"method.{k}={v!r}" for k, v in (("base", method.base), ("grasp", method.grasp)) if (k, v) in
            (("base", "comfortable"), ("grasp", "geometric"))]  # fmt: skip
    if uses and spec.arm_axis is None:
        raise UnsupportedRobotError(
            f"method {method.name!r} ({', '.join(uses)}: the stand-in's OK-Robot base rule along the arm's extension "
            f"axis / pre-grasp room along its prismatic back-off) needs RobotSpec.arm_axis, which complement "
            f"{spec.name!r} has no hook for (it is the Stretch's telescope); use robots.complement=stretch3, or add an "
            f"arm_axis hook to joinjax/robots/{spec.name}.py"
        )


BASES = ("join", "comfortable", "oracle")
GRASPS = ("join", "isotropic", "no_runway", "random", "geometric", "oracle")


@dataclasses.dataclass(frozen=True)
class MethodConfig:
    """What a method does in Phase 2 (``base``) and Phase 3 (``grasp``); see the module table."""

    name: str = "join"
    base: str = "join"
    grasp: str = "join"
    weights: tuple[float, float, float] = DEFAULT_WEIGHTS
    sampler: SamplerConfig = dataclasses.field(default_factory=SamplerConfig)
    base_rule: BaseRuleConfig = dataclasses.field(default_factory=BaseRuleConfig)
    max_bases: int = 8  # base poses ranked (the teleop search; the base adjustment tries the next ones)
    max_grasps: int = 16  # grasps executed per base pose by the teleop oracle
    adjust_bases: int = 3  # after a failed drive, the next base poses the adjustment tries
    base_fallbacks: int = 0  # when Phase 3 finds no grasp, the next ranked base poses tried (0: the paper's JOIN)
    #: planner settings the method needs (join_plus: {"grasp": {"rollout": True}}); the eval CLI
    #: merges them into the job's planner config (`joinjax.evaluation.cli.trial_settings`)
    planner: dict | None = dataclasses.field(default=None, hash=False)

    def __post_init__(self):
        if self.base not in BASES:
            raise ValueError(f"method.base must be one of {BASES}, got {self.base!r}")
        if self.grasp not in GRASPS:
            raise ValueError(f"method.grasp must be one of {GRASPS}, got {self.grasp!r}")
        if (self.base == "oracle") != (self.grasp == "oracle"):
            raise ValueError(f"method.base and method.grasp: 'oracle' goes with 'oracle' (the teleop search), got {self.base!r} / {self.grasp!r}")
        if len(self.weights) != 3 or min(self.weights) < 0:
            raise ValueError(f"method.weights must be three non-negative numbers, got {self.weights}")
        for name in ("max_bases", "max_grasps"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"method.{name} must be >= 1, got {getattr(self, name)}")
        if self.base_fallbacks < 0:
            raise ValueError(f"method.base_fallbacks must be >= 0, got {self.base_fallbacks}")
        if self.adjust_bases < 0 or self.adjust_bases >= self.max_bases:
            raise ValueError(f"method.adjust_bases must be in 0 .. max_bases - 1 = {self.max_bases - 1}, got {self.adjust_bases}")

    @property
    def is_oracle(self) -> bool:
        return self.base == "oracle"

    @staticmethod
    def from_dict(d: dict | None) -> "MethodConfig":
        """From plain data (configs/method/*.yaml; `joinjax.settings.from_mapping`): its
        ``sampler`` and ``base_rule`` blocks as dictionaries, unknown keys a `ConfigError`."""
        return from_mapping(MethodConfig, d, "method")


METHODS = {
    "join": MethodConfig(),
    "join_plus": MethodConfig("join_plus", base_fallbacks=7, planner={"grasp": {"rollout": True}}),
    "no_sd": MethodConfig("no_sd", weights=(0.0, DEFAULT_WEIGHTS[1], DEFAULT_WEIGHTS[2])),
    "no_soee": MethodConfig("no_soee", weights=(DEFAULT_WEIGHTS[0], 0.0, DEFAULT_WEIGHTS[2])),
    "no_sobase": MethodConfig("no_sobase", weights=(DEFAULT_WEIGHTS[0], DEFAULT_WEIGHTS[1], 0.0)),
    "isotropic": MethodConfig("isotropic", grasp="isotropic"),
    "no_runway": MethodConfig("no_runway", grasp="no_runway"),
    "random_grasp": MethodConfig("random_grasp", grasp="random"),
    "anygrasp_standin": MethodConfig("anygrasp_standin", base="comfortable", grasp="geometric", weights=(1.0, 0.0, 0.0)),
    "teleop_oracle": MethodConfig("teleop_oracle", base="oracle", grasp="oracle", adjust_bases=0),
}


@dataclasses.dataclass
class Proposal:
    """A method's answer: where to drive, the grasp, and the candidate set it chose from.

    ``candidates``: (T_world_grasp[K, 4, 4], q_grasp[K, nq], approach_world[K, 3]) of every
    feasible candidate of the method's set; ``chosen`` indexes the proposal among them.
    """

    base_pose_world: np.ndarray
    q_view: np.ndarray
    q_grasp: np.ndarray
    T_world_grasp: np.ndarray
    approach_world: np.ndarray
    p_world_target: np.ndarray
    candidates: tuple[np.ndarray, np.ndarray, np.ndarray]
    chosen: int
    scores: dict[str, float]
    counts: dict[str, int]
    timings: dict[str, float]
    order: np.ndarray | None = None  # [K] candidate indices by the method's own preference (order[0] = chosen)
    base_index: int = -1  # the Phase-2 candidate it stands at


@dataclasses.dataclass
class BaseSearch:
    """A method's Phase 1 + 2 on one world: what `propose_at` needs to propose at any ranked
    base pose. ``order``: the method's ranking of feasible Phase-2 candidates (element 0 its
    own choice)."""

    method: MethodConfig
    world: object
    planner: object
    annotator: object
    observe: object
    kin: RobotKinematics
    drive: object  # joinjax.planner.DriveResult of Phase 2
    order: np.ndarray
    timings: dict[str, float]


def _tie_break(score: np.ndarray, roll: np.ndarray, roll_mid: float) -> int:
    top = np.max(score)
    near = score >= top - TIE_TOL * max(1.0, abs(top))
    return int(np.argmin(np.where(near, np.abs(roll - roll_mid), np.inf)))


def rerank(kind: str, g, kin: RobotKinematics, rng: np.random.Generator | None = None) -> tuple[int, np.ndarray]:
    """(index, score[K]) of the grasp ``kind`` picks from a `GraspResult` ``g`` (numpy arrays);
    ties within ``TIE_TOL`` go to the roll joint (``kin.roll_idx``) nearest 0, or to the first
    tied candidate where the robot has none."""
    feasible = np.asarray(g.removed_by) == 0
    if not feasible.any():
        raise NoFeasibleGrasp("no feasible grasp candidate to re-rank", g.counts())
    q_b = np.asarray(g.q_star_base)
    roll_i = kin.roll_idx
    roll_mid = 0.0
    if kind == "join":
        score = np.asarray(g.w_task, np.float64)
    elif kind == "no_runway":
        score = np.asarray(g.w_cmb, np.float64)
    elif kind == "isotropic":
        score = np.array([kin.yoshikawa(q) if f else 0.0 for q, f in zip(q_b, feasible)]) * np.asarray(g.sigma)
    elif kind == "random":
        idx = np.flatnonzero(feasible)
        k = int(rng.choice(idx))
        score = np.where(np.arange(len(feasible)) == k, 1.0, 0.0)
        return k, np.where(feasible, score, -np.inf)
    else:
        raise ValueError(f"no re-ranking {kind!r}")
    score = np.where(feasible, score, -np.inf)
    if roll_i is None:
        top = np.max(score)
        return int(np.argmax(score >= top - TIE_TOL * max(1.0, abs(top)))), score
    return _tie_break(score, q_b[:, roll_i], roll_mid), score


def _planar(pose) -> np.ndarray:
    return planar_base_transform(pose)


def start(method: MethodConfig, world, planner, annotator, observe, kin: RobotKinematics | None = None) -> BaseSearch:
    """Phases 1 and 2 of ``method`` on ``world`` and its ranking of the feasible base poses
    (raises NoFeasibleBasePose / AnnotationError / DepthError as the planner does;
    `UnsupportedRobotError` for a method the complement cannot run, `check_method_robot`)."""
    check_method_robot(method, planner.complement.spec)
    kin = kin or RobotKinematics(planner.complement)
    obs = observe(None)
    drive = planner.drive(obs, obstacles=world.collision_world(include_target=True), annotator=annotator,
                          weights=np.asarray(method.weights, np.float64))  # fmt: skip
    timings = dict(drive.timings)
    t0 = time.perf_counter()
    b = drive.base
    cands, removed = np.asarray(b.candidates, np.float64), np.asarray(b.removed_by)
    rule = method.base_rule
    if method.base == "comfortable":
        o_base, u_base = _arm_axis(planner.complement)  # the tool with the arm retracted, the extension axis
        xy_start = np.asarray(obs.q_complement)[list(planner.complement.base_idx[:2])]
        order = comfortable_base_order(cands, removed, drive.p_world_target, xy_start,
                                       o_base, u_base, rule, method.max_bases)  # fmt: skip
    else:  # join, its ablations, the oracle: by S; element 0 is the planner's argmax
        score = np.asarray(b.score, np.float64)
        order = diverse_order(cands, -score, removed, method.max_bases, rule.min_separation, rule.min_separation_deg)
        best = int(b.best)
        order = np.concatenate([[best], order[order != best]])[: method.max_bases].astype(int)
    timings["phase2"] += time.perf_counter() - t0
    return BaseSearch(method, world, planner, annotator, observe, kin, drive, order, timings)


def propose(method: MethodConfig, world, planner, annotator, observe, rng: np.random.Generator,
            kin: RobotKinematics | None = None) -> Proposal:  # fmt: skip
    """Run ``method`` on ``world``: Phases 1-3 with the planner at the method's own base pose
    (raises NoFeasibleBasePose / NoFeasibleGrasp / AnnotationError / DepthError as the planner
    does). ``observe(q)`` renders the head view at q (with the trial's depth noise)."""
    return propose_first(start(method, world, planner, annotator, observe, kin), rng)


def propose_first(search: BaseSearch, rng: np.random.Generator) -> Proposal:
    """The proposal at the method's first-ranked base pose or, when Phase 3 finds no grasp there,
    at the next of the ``base_fallbacks`` ranked after it (``counts["base_rank"]`` says which)."""
    last = min(search.method.base_fallbacks, len(search.order) - 1)
    for rank in range(last + 1):
        try:
            prop = propose_at(search, int(search.order[rank]), rng)
        except NoFeasibleGrasp:
            if rank == last:
                raise
            continue
        prop.counts["base_rank"] = rank
        return prop


def propose_at(search: BaseSearch, i: int, rng: np.random.Generator) -> Proposal:
    """The method's proposal standing at Phase-2 candidate ``i``: the close-range view there,
    then its Phase 3 (raises NoFeasibleGrasp when it has none)."""
    from dataclasses import replace

    method, world, planner, annotator, kin = search.method, search.world, search.planner, search.annotator, search.kin
    drive = search.drive
    timings = dict(search.timings)
    b = drive.base
    if i != int(b.best):
        b = replace(b, best=np.asarray(i))
        drive = replace(drive, base=b, base_pose_world=np.asarray(b.candidates[i], np.float64),
                        q_view=np.asarray(b.q_reach[i], np.float64))  # fmt: skip
    scores = {"S": float(b.score[i]), "S_d": float(b.s_d[i]), "S_oee": float(b.s_oee[i]), "S_obase": float(b.s_obase[i])}
    counts = {"base_feasible": int(b.feasible_count), "base_ranked": int(len(search.order))}
    t0 = time.perf_counter()
    close = search.observe(drive.q_look)
    timings["close_view"] = time.perf_counter() - t0
    T_wb = _planar(drive.base_pose_world)
    R_wb = T_wb[:3, :3]

    if method.grasp == "geometric":
        prop = _propose_geometric(method, world, planner, annotator, drive, close, kin, T_wb, scores, counts, timings)
        prop.base_index = int(i)
        return prop

    drive = replace(drive, timings=timings)
    task_motion = None
    if planner.config.grasp.rollout:  # the rollout follows the task the scene declares
        from joinjax.scene import resolve_task_motion

        task_motion = resolve_task_motion(world, drive.p_world_target)
    plan = planner.grasp(close, drive, annotator=annotator, task_motion=task_motion)
    g = plan.extras["grasp"]
    timings = dict(plan.timings)
    t0 = time.perf_counter()
    k, score = rerank("join" if method.grasp == "oracle" else method.grasp, g, kin, rng)
    timings["phase3"] += time.perf_counter() - t0
    feas = np.flatnonzero(np.asarray(g.removed_by) == 0)
    T_all = np.einsum("ij,kjl->kil", T_wb, np.asarray(g.T_base_grasp, np.float64)[feas])
    q_all = np.asarray(g.q_star, np.float64)[feas]
    a_all = np.asarray(g.approach, np.float64)[feas] @ R_wb.T
    chosen = int(np.flatnonzero(feas == k)[0])
    # the method's preference over its feasible set: the chosen one, then by its score
    pref = np.argsort(-np.asarray(score, np.float64)[feas], kind="stable")
    order = np.concatenate([[chosen], pref[pref != chosen]]).astype(int)
    scores.update({key: float(np.asarray(getattr(g, key))[k]) for key in ("w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task")})
    if method.grasp == "isotropic":
        scores["w_yosh"] = kin.yoshikawa(np.asarray(g.q_star_base)[k])
    counts["grasp_candidates"] = int(len(np.asarray(g.removed_by)))
    counts["grasp_feasible"] = int(len(feas))
    return Proposal(
        base_pose_world=np.asarray(drive.base_pose_world, np.float64), q_view=np.asarray(drive.q_view, np.float64),
        q_grasp=q_all[chosen], T_world_grasp=T_all[chosen], approach_world=a_all[chosen],
        p_world_target=np.asarray(drive.p_world_target, np.float64), candidates=(T_all, q_all, a_all), chosen=chosen,
        scores=scores, counts=counts, timings={k_: float(v) for k_, v in timings.items() if k_ != "total"},
        order=order, base_index=int(i),
    )  # fmt: skip


_ARM_AXIS: dict = {}


def _arm_axis(robot):
    """(o_base, u_base) of the robot's `RobotSpec.arm_axis` hook (cached per robot)."""
    if id(robot) not in _ARM_AXIS:
        _ARM_AXIS[id(robot)] = robot.spec.arm_axis(robot)
    return _ARM_AXIS[id(robot)]


_GRIPPERS: dict = {}


def _gripper(robot, width: float) -> GripperModel:
    key = (id(robot), width)
    if key not in _GRIPPERS:
        _GRIPPERS[key] = GripperModel.from_model(robot.mj_model, width, frame=robot.spec.tool_frame, gripper=robot.spec.gripper)
    return _GRIPPERS[key]


def _propose_geometric(method, world, planner, annotator, drive, close, kin, T_wb, scores, counts, timings) -> Proposal:
    """The baseline's Phase 3: segment the target object, sample, filter, rank, IK."""
    cfg = method.sampler
    t0 = time.perf_counter()
    annotator.annotate(close.rgb, close.task, refine_description=drive.annotation.target_description)  # as JOIN does
    t1 = time.perf_counter()
    R_wb, t_wb = T_wb[:3, :3], T_wb[:3, 3]
    # SAM3 stand-in: the scene's segmentation of the close view, target object only
    seg = world.render(close.q_complement).segmentation
    target_ids = np.array(world.target_object.all_geom_ids)
    depth = np.asarray(close.depth)
    valid = np.isfinite(depth) & (depth > 0)
    H, W = depth.shape
    v, u = np.mgrid[0:H, 0:W]
    mask = valid & np.isin(seg, target_ids)
    uv = np.stack([u[mask], v[mask]], -1).astype(np.float64)
    p_cam = np.asarray(camera.deproject(uv, depth[mask].astype(np.float64), close.intrinsics), np.float64)
    obj_world = p_cam @ close.T_world_cam[:3, :3].T + close.T_world_cam[:3, 3]
    obj_base = (obj_world - t_wb) @ R_wb
    scene_base = (cloud_world(close) - t_wb) @ R_wb
    view_base = R_wb.T @ (close.T_world_cam[:3, 3] - t_wb)
    # the scene cloud near the object is all the collision test needs
    if len(obj_base):
        lo, hi = obj_base.min(0) - 0.25, obj_base.max(0) + 0.25
        scene_base = scene_base[np.all((scene_base >= lo) & (scene_base <= hi), axis=1)]
    gripper = _gripper(planner.complement, cfg.open_width)
    gs = sample_grasps(obj_base, scene_base, view_base, gripper, cfg)
    counts.update({"grasp_candidates": int(len(gs.quality)), "grasp_collision_free": int((~gs.collision).sum()),
                   "grasp_fit": int(gs.valid.sum()), "grasp_approach_free": int(gs.usable.sum()),
                   "object_points": int(len(obj_base))})  # fmt: skip
    order = np.flatnonzero(gs.usable)
    order = order[np.argsort(-gs.quality[order], kind="stable")][: cfg.ik_top_k]
    base = list(kin.robot.base_idx)
    q_nominal = np.asarray(drive.q_view, np.float64).copy()
    q_nominal[base] = 0.0
    reach = []
    # the motions that back the tool off without turning it (Stretch: base_x, lift, arm)
    cols = [kin.robot.joint_index(n) for n in kin.prismatic_columns]
    jcols = [kin.columns.index(n) for n in kin.prismatic_columns]
    lo, hi = np.asarray(kin.lower)[cols], np.asarray(kin.upper)[cols]
    for k in order:
        q, ok, _, _ = kin.solve(gs.p[k], gs.R[k], q_nominal)
        if ok and cfg.pregrasp_standoff > 0:
            _, _, J = kin.fk_jacobian(q)
            ok = pregrasp_room(J[:3, jcols], q[cols], lo, hi, gs.R[k][:, 0]) >= cfg.pregrasp_standoff
        if ok:
            reach.append((k, q))
    counts["grasp_feasible"] = len(reach)
    timings["phase3_annotate"] = t1 - t0
    timings["phase3"] = time.perf_counter() - t1
    if not reach:
        raise NoFeasibleGrasp(
            f"baseline: no reachable grasp among {len(gs.quality)} sampled on {len(obj_base)} object points "
            f"({int((~gs.collision).sum())} collision-free, {int(gs.valid.sum())} fit, {int(gs.usable.sum())} with a "
            f"collision-free approach, {len(order)} tried by IK)",
            counts,
        )
    T_all, q_all, a_all = [], [], []
    for k, q in reach:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = gs.R[k], gs.p[k]
        T_all.append(T_wb @ T)
        qw = q.copy()
        qw[base] = geometry.compose_planar(np.asarray(drive.base_pose_world, np.float64), q[base])
        q_all.append(qw)
        a_all.append(R_wb @ gs.R[k][:, 0])
    T_all, q_all, a_all = np.array(T_all), np.array(q_all), np.array(a_all)
    scores["quality"] = float(gs.quality[reach[0][0]])
    return Proposal(
        base_pose_world=np.asarray(drive.base_pose_world, np.float64), q_view=np.asarray(drive.q_view, np.float64),
        q_grasp=q_all[0], T_world_grasp=T_all[0], approach_world=a_all[0],
        p_world_target=np.asarray(drive.p_world_target, np.float64), candidates=(T_all, q_all, a_all), chosen=0,
        scores=scores, counts=counts, timings={k_: float(v) for k_, v in timings.items() if k_ != "total"},
        order=np.arange(len(T_all)),
    )  # fmt: skip
