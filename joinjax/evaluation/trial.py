"""One trial: build the scene at a seed, plan with a method under noise, execute, measure.

The metrics (the simulated analogues of the paper's Section 5.4; one table row per trial):

* ``success``: the right object AND part grasped, drive / reach / approach collision-free, the
  task's main motion completed collision-free within joint limits (`joinjax.evaluation.tasks`);
  the paper's success criterion of Table 1, with kinematics in place of the operator.
* ``completion``: the fraction of the task's main motion executed (0 when the grasp failed or a
  preparatory motion stopped); the paper has no analogue (a trial either succeeds or not), it
  grades partial success.
* ``regrasps``: regrasps of the rotation tasks (the paper counts them on bottle opening).
* ``adjust_translation`` (m) / ``adjust_rotation_deg``: the GRASP ADJUSTMENT, the simulated
  t_grasp: the distance from the proposed grasp to the nearest grasp of the SAME candidate set
  (the method's feasible candidates) whose execution succeeds, i.e. what an operator would have
  had to correct. Candidates are tried in increasing d = |dp| + ``rot_scale`` * angle
  (``rot_scale`` = 0.1 m/rad) until one succeeds; 0 when the proposal succeeds; NaN when none
  does (``adjust_found`` False). Phase-3 candidates share one position (p3*), so JOIN's
  translation part is the base motion only, 0 here; the baseline's vary.
* ``t_phase1``, ``t_phase2``, ``t_close_view``, ``t_phase3_annotate``, ``t_phase3``,
  ``t_plan``: planner wall-clock per phase (s), the simulated t_pre without the driving;
  ``t_execute``: the kinematic execution (not a robot time).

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
from joinjax.evaluation.methods import MethodConfig, Proposal, propose
from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.tasks import task_kind

__all__ = ["TrialConfig", "run_trial", "grasp_adjustment", "ROT_SCALE"]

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
    if first.stage == "drive":  # every candidate shares the drive to the same base pose
        order = order[:1] if proposal.chosen in order[:1] else np.array([proposal.chosen])
    out = {"adjust_found": False, "adjust_translation": float("nan"), "adjust_rotation_deg": float("nan"),
           "adjust_evaluated": 0, "adjust_candidates": int(len(T_all)), "adjust_best_completion": first.completion}  # fmt: skip
    for k in order:
        r = first if k == proposal.chosen else execute(world, proposal.base_pose_world, proposal.q_view, q_all[k], a_all[k], cfg, sim)
        out["adjust_evaluated"] += 1
        out["adjust_best_completion"] = max(out["adjust_best_completion"], r.completion)
        if r.success:
            out.update(adjust_found=True, adjust_translation=float(dp[k]), adjust_rotation_deg=math.degrees(dr[k]))
            break
    return out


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

    row: dict = {"seed": int(trial.seed), "method": trial.method.name, "scene": _scene_name(trial.scene)}
    t0 = time.perf_counter()
    try:
        world = build_world(trial.scene, seed=trial.seed)
    except (JoinError, ValueError) as err:
        row.update(_failed("scene", err))
        return row
    row["scene"] = world.name
    row["task_kind"] = task_kind(world)
    row["t_build"] = time.perf_counter() - t0
    ss = np.random.SeedSequence([int(trial.seed), 0x101D])
    rng_ann, rng_depth, rng_method = (np.random.default_rng(s) for s in ss.spawn(3))
    annotator = NoisyAnnotator(OracleAnnotator(world), trial.noise, rng_ann)
    observe = NoisyObserver(world, trial.noise, rng_depth)

    t0 = time.perf_counter()
    try:
        proposal = propose(trial.method, world, planner, annotator, observe, rng_method, kin)
    except (JoinError, ValueError) as err:  # NoFeasibleBasePose / NoFeasibleGrasp / AnnotationError / DepthError
        row.update(_failed("plan", err))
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

    t0 = time.perf_counter()
    sim = KinematicSim(world, penetration_tol=trial.execution.penetration_tol)
    result = execute(world, proposal.base_pose_world, proposal.q_view, proposal.q_grasp, proposal.approach_world,
                     trial.execution, sim)  # fmt: skip
    row.update(dataclasses.asdict(result))
    row["t_execute"] = time.perf_counter() - t0
    if trial.adjustment:
        t0 = time.perf_counter()
        row.update(grasp_adjustment(world, proposal, trial.execution, sim, result, trial.max_adjust_candidates))
        row["t_adjust"] = time.perf_counter() - t0
    return row
