"""One trial: build the scene at a seed, plan with a method under noise, execute, measure.

The paper's protocol (Section 5.3): the system runs autonomously up to a proposed grasp, then an
expert operator "may adjust the grasp before executing the collaborative motion"; the Teleop
condition is teleoperated throughout. Its success rate is therefore success AFTER the
operator's adjustment, and t_grasp measures that adjustment. Simulated here:

* ``success``: the PROPOSAL as executed, with no adjustment: the right object AND part grasped,
  drive / reach / approach collision-free, the task's main motion completed collision-free
  within joint limits (`joinjax.evaluation.tasks`); kinematics in place of the operator.
* ``success_adjusted``: the paper's success criterion: ``success``, or a grasp adjustment
  found (below). This is the column to compare with the paper's Table 2.
* ``completion``: the fraction of the task's main motion executed (0 when the grasp failed or a
  preparatory motion stopped); the paper has no analogue, it grades partial success.
* ``regrasps``: regrasps of the rotation tasks (the paper counts them on bottle opening and
  reports the mean over completed trials; the report does the same: successful trials whose
  ``task_kind`` is a rotation).
* ``adjust_translation`` (m) / ``adjust_rotation_deg``: the GRASP ADJUSTMENT, the simulated
  t_grasp (the paper defines it for JOIN and AnyGrasp only, over completed trials): the
  distance from the proposed grasp to the nearest grasp of the SAME candidate set (the
  method's feasible candidates) whose execution succeeds, i.e. what an operator would have had
  to correct. Candidates are tried in increasing d = |dp| + ``rot_scale`` * angle
  (``rot_scale`` = 0.1 m/rad) until one succeeds, at most ``max_adjust_candidates``; 0 when
  the proposal succeeds; NaN when none does (``adjust_found`` False). Phase-3 candidates share
  one position (p3*), so JOIN's translation part is the base motion only, 0 here; the
  baseline's vary.
* ``adjust_base_distance`` (m) / ``adjust_base_rotation_deg``: the BASE ADJUSTMENT. A drive
  that fails is the same drive for every grasp at that base pose; an operator would move the
  base instead. The adjustment then tries the method's next ranked base poses
  (`joinjax.evaluation.methods.BaseSearch.order`, ``method.adjust_bases`` of them): at each
  the method proposes again (new view, new Phase 3) and the grasp adjustment runs on that
  proposal's set; the distance (XY) and heading change from the first base pose are
  recorded (0 when the first base pose served; NaN when nothing was found), and
  ``adjust_translation`` / ``adjust_rotation_deg`` are measured from the new proposal's grasp.
* the TELEOP ORACLE (``method.base == "oracle"``, `oracle_search`): no proposal to adjust; it
  executes the ``max_grasps`` best Phase-3 candidates (by w_task) at each of the ``max_bases``
  best base poses (by S) and keeps the first that succeeds (else the one that got furthest):
  ``oracle_executions`` / ``oracle_bases_tried`` say what that cost; its adjustment columns are
  NaN (the paper: undefined for Teleop).
* ``t_phase1``, ``t_phase2``, ``t_close_view``, ``t_phase3_annotate``, ``t_phase3``,
  ``t_plan``: planner wall-clock per phase (s), the simulated t_pre without the driving;
  ``t_execute``: the kinematic execution (not a robot time); ``t_adjust`` / ``t_oracle``: the
  searches.

The pair of robots (``anchor``, ``complement``: registered names, `joinjax.robots.REGISTRY`)
is part of the trial: the scene is built with them and the planner must have been built with
them too; every row records them (``anchor``, ``complement`` columns).

A trial that cannot be planned (NoFeasibleBasePose, NoFeasibleGrasp, an annotation the view
cannot support, a scene that does not build) is a failed trial with ``stage`` = "scene" or
"plan" and ``reason`` the error's type and message, never a crash.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from joinjax.evaluation.execution import ExecutionConfig, ExecutionResult, execute
from joinjax.evaluation.methods import (
    BaseSearch,
    MethodConfig,
    Proposal,
    UnsupportedRobotError,
    propose_at,
    propose_first,
    start,
)
from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.tasks import task_kind
from joinjax.geometry import wrap_angle
from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT

__all__ = ["TrialConfig", "run_trial", "grasp_adjustment", "base_adjustment", "oracle_search", "ROT_SCALE"]

#: metres per radian in the candidate ordering of the grasp adjustment
ROT_SCALE = 0.1
#: noise streams (independent generators per source)
_STREAM_ANNOTATION, _STREAM_DEPTH, _STREAM_METHOD = 1, 2, 3


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    scene: object  # a scene name, YAML path or dict (`joinjax.scene.load_scene`)
    seed: int
    method: MethodConfig = dataclasses.field(default_factory=MethodConfig)
    noise: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)
    execution: ExecutionConfig = dataclasses.field(default_factory=ExecutionConfig)
    adjustment: bool = True
    max_adjust_candidates: int = 64
    anchor: str = DEFAULT_ANCHOR
    complement: str = DEFAULT_COMPLEMENT


def _rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """angle(Ra^T Rb) = atan2(|vee(M - M^T)| / 2, (tr M - 1) / 2), M = Ra^T Rb: the same angle as
    acos((tr M - 1) / 2), without its loss near 0 (acos turns a 1e-7 departure from
    orthonormality, e.g. a float32 rotation, into ~0.03 deg between two copies of it)."""
    M = np.asarray(Ra, np.float64).T @ np.asarray(Rb, np.float64)
    s = 0.5 * math.hypot(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])
    return float(math.atan2(s, (np.trace(M) - 1.0) / 2.0))


def grasp_adjustment(world, proposal: Proposal, cfg: ExecutionConfig, sim: KinematicSim, first: ExecutionResult,
                     max_candidates: int = 64) -> dict:  # fmt: skip
    """The grasp-adjustment metric (see the module docstring)."""
    T_all, q_all, a_all = proposal.candidates
    T0 = proposal.T_world_grasp
    dp = np.linalg.norm(T_all[:, :3, 3] - T0[:3, 3], axis=1)
    dr = np.array([_rotation_angle(T0[:3, :3], T[:3, :3]) for T in T_all])
    order = np.argsort(dp + ROT_SCALE * dr, kind="stable")[:max_candidates]
    out = {"adjust_found": False, "adjust_translation": float("nan"), "adjust_rotation_deg": float("nan"),
           "adjust_evaluated": 0, "adjust_candidates": int(len(T_all)), "adjust_best_completion": first.completion}  # fmt: skip
    if first.stage == "drive" and not first.success:
        order = np.array([proposal.chosen])  # the others share the failed drive: not executed again
    for k in order:
        r = first if k == proposal.chosen else execute(world, proposal.base_pose_world, proposal.q_view, q_all[k], a_all[k], cfg, sim)
        out["adjust_evaluated"] += 1
        out["adjust_best_completion"] = max(out["adjust_best_completion"], r.completion)
        if r.success:
            out.update(adjust_found=True, adjust_translation=float(dp[k]), adjust_rotation_deg=math.degrees(dr[k]))
            break
    return out


def _base_delta(a, b) -> tuple[float, float]:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    dth = wrap_angle(b[2] - a[2])
    return float(np.linalg.norm(b[:2] - a[:2])), abs(math.degrees(dth))


def base_adjustment(search: BaseSearch, proposal: Proposal, cfg: ExecutionConfig, sim: KinematicSim,
                    first: ExecutionResult, rng: np.random.Generator, max_candidates: int = 64) -> dict:  # fmt: skip
    """The grasp adjustment (`grasp_adjustment`), moving the base after a failed drive (see the
    module docstring): the first base pose's adjustment, then, if its drive failed, the method's
    next ``method.adjust_bases`` ranked base poses."""
    out = grasp_adjustment(search.world, proposal, cfg, sim, first, max_candidates)
    out.update(adjust_base_distance=0.0 if out["adjust_found"] else float("nan"),
               adjust_base_rotation_deg=0.0 if out["adjust_found"] else float("nan"), adjust_bases_tried=1)  # fmt: skip
    if out["adjust_found"] or first.stage != "drive":
        return out
    from joinjax.errors import JoinError

    for j in search.order[1 : 1 + search.method.adjust_bases]:
        out["adjust_bases_tried"] += 1
        try:
            prop = propose_at(search, int(j), rng)
        except (JoinError, ValueError):
            continue
        r = execute(search.world, prop.base_pose_world, prop.q_view, prop.q_grasp, prop.approach_world, cfg, sim)
        sub = grasp_adjustment(search.world, prop, cfg, sim, r, max_candidates)
        out["adjust_evaluated"] += sub["adjust_evaluated"]
        out["adjust_best_completion"] = max(out["adjust_best_completion"], sub["adjust_best_completion"])
        if sub["adjust_found"]:
            d, dth = _base_delta(proposal.base_pose_world, prop.base_pose_world)
            out.update(adjust_found=True, adjust_translation=sub["adjust_translation"], adjust_rotation_deg=sub["adjust_rotation_deg"],
                       adjust_candidates=sub["adjust_candidates"], adjust_base_distance=d, adjust_base_rotation_deg=dth)  # fmt: skip
            break
    return out


def oracle_search(search: BaseSearch, cfg: ExecutionConfig, sim: KinematicSim, rng: np.random.Generator
                  ) -> tuple[Proposal | None, ExecutionResult | None, dict]:  # fmt: skip
    """The teleop upper bound: at each of the ranked base poses (``search.order``, at most
    ``method.max_bases``), the method's Phase-3 candidates in its order, at most
    ``method.max_grasps``, are EXECUTED until one succeeds. Returns (proposal, result, info) of
    the success, or of the execution that completed most (None, None when no base pose had a
    feasible grasp); ``info``: oracle_executions, oracle_bases_tried, oracle_found."""
    from dataclasses import replace

    from joinjax.errors import JoinError

    m = search.method
    info = {"oracle_executions": 0, "oracle_bases_tried": 0, "oracle_found": False}
    best: tuple[float, Proposal | None, ExecutionResult | None] = (-1.0, None, None)
    for i in search.order[: m.max_bases]:
        info["oracle_bases_tried"] += 1
        try:
            prop = propose_at(search, int(i), rng)
        except (JoinError, ValueError):
            continue
        T_all, q_all, a_all = prop.candidates
        for k in prop.order[: m.max_grasps]:
            r = execute(search.world, prop.base_pose_world, prop.q_view, q_all[k], a_all[k], cfg, sim)
            info["oracle_executions"] += 1
            if r.success or r.completion > best[0] or best[1] is None:
                chosen = replace(prop, q_grasp=q_all[k], T_world_grasp=T_all[k], approach_world=a_all[k], chosen=int(k))
                best = (r.completion + (2.0 if r.success else 0.0), chosen, r)
            if r.success:
                info["oracle_found"] = True
                return best[1], best[2], info
            if r.stage == "drive":
                break  # every grasp at this base shares the drive
    return best[1], best[2], info


def _scene_name(scene) -> str:
    from pathlib import Path

    if isinstance(scene, dict):
        return str(scene.get("name", "?"))
    return str(getattr(scene, "name", None) or Path(str(scene)).stem)


def _failed(stage: str, err: BaseException) -> dict:
    return {"success": False, "stage": stage, "reason": f"{type(err).__name__}: {err}"[:500], "completion": 0.0}


def run_trial(trial: TrialConfig, planner, kin=None) -> dict:
    """Run one trial; a flat dict of metrics (no provenance: `joinjax.evaluation.results` adds it)."""
    from joinjax.errors import JoinError
    from joinjax.scene import OracleAnnotator, build_world

    row: dict = {"seed": int(trial.seed), "method": trial.method.name, "scene": _scene_name(trial.scene),
                 "anchor": trial.anchor, "complement": trial.complement}  # fmt: skip
    robots = (planner.anchor.name, planner.complement.name)
    if robots != (trial.anchor, trial.complement):
        raise ValueError(f"run_trial: the planner's robots (anchor {robots[0]}, complement {robots[1]}) are not the trial's "
                         f"(anchor {trial.anchor}, complement {trial.complement}); build the planner with the trial's robots")  # fmt: skip
    t0 = time.perf_counter()
    try:
        world = build_world(trial.scene, seed=trial.seed, anchor=trial.anchor, complement=trial.complement)
    except (JoinError, ValueError) as err:
        row.update(_failed("scene", err))
        return row
    row["scene"] = world.name
    row["task_kind"] = task_kind(world)
    row["scene_redraws"] = int(world.redraws)
    row["t_build"] = time.perf_counter() - t0
    ss = np.random.SeedSequence([int(trial.seed), 0x101D])
    rng_ann, rng_depth, rng_method = (np.random.default_rng(s) for s in ss.spawn(3))
    annotator = NoisyAnnotator(OracleAnnotator(world), trial.noise, rng_ann)
    observe = NoisyObserver(world, trial.noise, rng_depth)

    t0 = time.perf_counter()
    oracle = trial.method.is_oracle
    sim = None
    try:
        search = start(trial.method, world, planner, annotator, observe, kin)
        if oracle:
            sim = KinematicSim(world, penetration_tol=trial.execution.penetration_tol)
            proposal, result, info = oracle_search(search, trial.execution, sim, rng_method)
            row.update(info)
            row["t_oracle"] = time.perf_counter() - t0
            if proposal is None:
                from joinjax.grasp import NoFeasibleGrasp

                raise NoFeasibleGrasp(f"teleop oracle: no feasible grasp at any of {info['oracle_bases_tried']} base poses", {})
        else:
            proposal = propose_first(search, rng_method)
    except UnsupportedRobotError:
        raise  # a configuration error, not a trial outcome
    except (JoinError, ValueError) as err:  # NoFeasibleBasePose / NoFeasibleGrasp / AnnotationError / DepthError
        row.update(_failed("plan", err))
        row["success_adjusted"] = False
        row["t_plan_wall"] = time.perf_counter() - t0
        counts = getattr(err, "counts", None)
        if counts:
            row["failure_counts"] = str(counts)
        return row
    row["t_plan_wall"] = time.perf_counter() - t0
    for key, value in proposal.timings.items():
        row[f"t_{key}"] = float(value)
    row["t_plan"] = float(sum(proposal.timings.values()))
    row.update({f"score_{k}": float(v) for k, v in proposal.scores.items()})
    row.update({f"n_{k}": int(v) for k, v in proposal.counts.items()})
    row["base_x"], row["base_y"], row["base_theta"] = (float(v) for v in proposal.base_pose_world)
    row["target_error"] = float(np.linalg.norm(proposal.p_world_target - world.truth.p_world_target))
    p, a = proposal.T_world_grasp[:3, 3], proposal.approach_world
    row.update({"grasp_x": float(p[0]), "grasp_y": float(p[1]), "grasp_z": float(p[2]),
                "approach_x": float(a[0]), "approach_y": float(a[1]), "approach_z": float(a[2])})  # fmt: skip

    row["base_index"] = int(proposal.base_index)
    if oracle:  # executed by the search; no proposal to adjust (the paper: undefined for Teleop)
        row.update(dataclasses.asdict(result))
        row["success_adjusted"] = bool(result.success)
        return row
    t0 = time.perf_counter()
    sim = KinematicSim(world, penetration_tol=trial.execution.penetration_tol)
    result = execute(world, proposal.base_pose_world, proposal.q_view, proposal.q_grasp, proposal.approach_world,
                     trial.execution, sim)  # fmt: skip
    row.update(dataclasses.asdict(result))
    row["t_execute"] = time.perf_counter() - t0
    row["success_adjusted"] = bool(result.success)
    if trial.adjustment:
        t0 = time.perf_counter()
        adj = base_adjustment(search, proposal, trial.execution, sim, result, rng_method, trial.max_adjust_candidates)
        row.update(adj)
        row["success_adjusted"] = bool(result.success or adj["adjust_found"])
        row["t_adjust"] = time.perf_counter() - t0
    return row
