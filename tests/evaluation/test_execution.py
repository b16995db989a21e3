"""Kinematic execution and the trial metrics, on one planned scene and on constructed motions."""

import dataclasses
import math

import numpy as np
import pytest

from joinjax.evaluation.execution import ExecutionConfig, _run_task, _track, execute, grasped_part
from joinjax.evaluation.methods import Proposal
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.tasks import TaskSpec
from joinjax.evaluation.trial import TrialConfig, grasp_adjustment, run_trial
from joinjax.robots import stretch3
from joinjax.task_motion import Rotate, TaskMotion, Translate

from .conftest import SCENE, SEED

#: q indices of the Stretch (the session planner's complement)
LIFT, ROLL = (stretch3.JOINTS.index(j) for j in ("joint_lift", "joint_wrist_roll"))


def test_join_proposal_executes_and_lifts_the_box(planned):
    world, proposal = planned
    sim = KinematicSim(world)
    box = np.array(world.target_object.all_geom_ids)
    z0 = sim.data.geom_xpos[box, 2].copy()
    r = execute(world, proposal.base_pose_world, proposal.q_view, proposal.q_grasp, proposal.approach_world, sim=sim)
    assert r.success, r
    assert (r.grasped_object, r.grasped_part) == (world.truth.target_object, world.truth.target_part)
    assert r.approach_collision_free and r.motion_collision_free and r.completion == 1.0 and r.regrasps == 0
    assert r.grasp_distance < 0.02 and r.drive_length > 0
    # the carried box went up by the task's extent, rigidly; the anchor did not move
    np.testing.assert_allclose(sim.data.geom_xpos[box, 2] - z0, 0.15, atol=0.01)
    assert np.allclose(sim.data.qpos[world.anchor_qpos_adr], world.q_anchor)
    assert np.allclose(world.data.qpos[world.complement_qpos_adr], world.q_complement)  # the world is untouched


def test_a_grasp_in_the_air_fails_at_the_grasp(planned):
    world, proposal = planned
    q = proposal.q_grasp.copy()
    q[LIFT] += 0.08
    r = execute(world, proposal.base_pose_world, proposal.q_view, q, proposal.approach_world)
    assert not r.success and r.stage == "grasp" and "nothing between the fingers" in r.reason
    assert r.completion == 0.0


def test_collisions_are_found_and_reported_by_label(planned):
    world, _ = planned
    sim = KinematicSim(world)
    assert sim.contacts() == []  # the summon pose is free
    q = world.q_complement.copy()
    q[:2] = world.T_world_table[:2, 3]  # the base in the middle of the table's legs and top
    q[LIFT] = 0.9
    sim.set_q(q)
    hits = sim.contacts()
    assert hits and any(c[1].startswith("table") for c in hits)
    assert all(c[0].startswith("complement/") for c in hits)


def _free_sim(world, lift=1.0, pitch=0.0):
    sim = KinematicSim(world)
    q = world.q_complement.copy()
    q[[3, 4, 5, 6, 7]] = [lift, 0.3, 0.0, pitch, 0.0]
    sim.set_q(q)
    assert sim.contacts() == []
    return sim


def test_a_lift_into_the_joint_limit_stops_where_the_lift_runs_out(planned):
    world, _ = planned
    sim = _free_sim(world, lift=1.05)
    frac, status, _, _ = _track(sim, Translate(np.array([0.0, 0.0, 0.15])), ExecutionConfig())
    assert status == "limit"
    # the lift stops at its limit (5 cm up); tracking gives up one tolerance (1 cm) later
    cfg = ExecutionConfig()
    assert frac == pytest.approx((1.1 - 1.05 + cfg.track_pos_tol) / 0.15, abs=cfg.task_step / 0.15 + 1e-9)
    assert sim.q[LIFT] <= 1.1 + 1e-9


def test_two_turns_with_a_vertical_roll_axis_take_two_regrasps(planned):
    """About the approach axis only the wrist roll turns: its range [-3.14, 3.14] from roll 0
    gives 180 deg, (back 360) 360 deg, (back 360) the last 180 deg: two regrasps."""
    world, _ = planned
    sim = _free_sim(world, lift=1.0, pitch=0.0)
    T = sim.T_world_grasp()
    seg = Rotate(T[:3, 0].copy(), 4 * math.pi, T[:3, 3].copy(), main=True)
    task = TaskSpec("unscrew", TaskMotion((seg,)), (), False, True)
    from joinjax.evaluation.execution import ExecutionResult

    out = ExecutionResult()
    _run_task(sim, task, out, ExecutionConfig())
    assert out.stage == "" and out.completion == pytest.approx(1.0)
    assert out.regrasps == 2
    assert abs(sim.q[ROLL]) <= 3.14 + 1e-9


def test_grasp_adjustment_finds_the_nearest_succeeding_candidate(planned):
    world, proposal = planned
    T_good, q_good, a_good = proposal.T_world_grasp, proposal.q_grasp, proposal.approach_world
    T_bad, q_bad = T_good.copy(), q_good.copy()
    T_bad[2, 3] += 0.08
    q_bad[LIFT] += 0.08
    p = dataclasses.replace(proposal, q_grasp=q_bad, T_world_grasp=T_bad, chosen=0,
                            candidates=(np.stack([T_bad, T_good]), np.stack([q_bad, q_good]), np.stack([a_good, a_good])))
    sim = KinematicSim(world)
    first = execute(world, p.base_pose_world, p.q_view, p.q_grasp, p.approach_world, sim=sim)
    assert not first.success
    adj = grasp_adjustment(world, p, ExecutionConfig(), sim, first)
    assert adj["adjust_found"] and adj["adjust_evaluated"] == 2
    assert adj["adjust_translation"] == pytest.approx(0.08) and adj["adjust_rotation_deg"] == pytest.approx(0.0, abs=1e-6)
    # a proposal that succeeds needs no adjustment
    ok = dataclasses.replace(proposal, candidates=(T_good[None], q_good[None], a_good[None]), chosen=0)
    r = execute(world, ok.base_pose_world, ok.q_view, ok.q_grasp, ok.approach_world, sim=sim)
    adj = grasp_adjustment(world, ok, ExecutionConfig(), sim, r)
    assert adj["adjust_found"] and adj["adjust_translation"] == 0.0 and adj["adjust_evaluated"] == 1


def test_run_trial_row_has_every_metric(planner):
    p, kin = planner
    from joinjax.evaluation.methods import METHODS

    row = run_trial(TrialConfig(SCENE, SEED, METHODS["join"], adjustment=True), p, kin)
    for key in ("success", "stage", "reason", "completion", "regrasps", "adjust_translation", "adjust_rotation_deg",
                "adjust_found", "t_phase1", "t_phase2", "t_close_view", "t_phase3_annotate", "t_phase3", "t_plan",
                "t_execute", "grasped_object", "grasped_part", "target_error", "score_w_task", "n_grasp_feasible"):
        assert key in row, key
    assert row["success"] and row["stage"] == "" and row["adjust_translation"] == 0.0
    assert row["t_plan"] == pytest.approx(sum(row[k] for k in ("t_phase1", "t_phase2", "t_close_view", "t_phase3_annotate", "t_phase3")))
    assert row["target_error"] < 0.05


def test_an_infeasible_plan_is_a_failed_trial_not_a_crash(planner):
    p, kin = planner
    from joinjax.evaluation.methods import METHODS

    row = run_trial(TrialConfig(SCENE, SEED, METHODS["join"]), _NoBase(p), kin)
    assert row["success"] is False and row["stage"] == "plan" and "NoFeasibleBasePose" in row["reason"]
    assert row["completion"] == 0.0 and "collision" in row["failure_counts"]


class _NoBase:
    """A planner whose Phase 2 finds nothing."""

    def __init__(self, planner):
        self._p = planner

    def __getattr__(self, name):
        return getattr(self._p, name)

    def drive(self, *a, **kw):
        from joinjax.base_pose import NoFeasibleBasePose

        raise NoFeasibleBasePose("no feasible base pose among 0 candidates", {"collision": 1})


def test_the_tracking_error_is_scipys_rotation_vector():
    """`_pose_error` (MuJoCo's quaternion maths) against scipy's `Rotation` as the reference,
    random poses and angles from 1e-6 rad to just under pi."""
    from scipy.spatial.transform import Rotation

    from joinjax.evaluation.task_joints import pose_error as _pose_error

    rng = np.random.default_rng(7)
    for angle in (1e-6, 1e-3, 0.3, 2.0, math.pi - 1e-4):
        for _ in range(20):
            T, T_ref = np.eye(4), np.eye(4)
            T[:3, :3], T[:3, 3] = Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3)
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            T_ref[:3, :3], T_ref[:3, 3] = Rotation.from_rotvec(angle * axis).as_matrix() @ T[:3, :3], rng.normal(size=3)
            e = _pose_error(T_ref, T)
            np.testing.assert_allclose(e[:3], T_ref[:3, 3] - T[:3, 3], atol=1e-15)
            np.testing.assert_allclose(e[3:], angle * axis, atol=1e-9)
