"""Phase 3's base-collision and task-motion rollout filters (`joinjax.grasp.rollout`), on cases
with a closed-form answer: with the grasp frame's orientation held, the Stretch's wrist angles
are fixed, so a translation of the grasp centre along the base's heading can only come from the
base (x), along -y only from the arm, along z only from the lift."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import joinjax
from joinjax.collision import CollisionWorld
from joinjax.grasp import FILTERS, GraspConfig, GraspPlanner
from joinjax.robots import stretch3

TARGET = np.array([0.0, -0.6, 0.9])  # base frame, in front of the arm
K = 8


@pytest.fixture(scope="module")
def robot():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def planner(robot):
    return GraspPlanner(robot, GraspConfig(point_bucket=64, n_directions=16, rollout=True, rollout_steps=K))


def translations(v, k=K) -> np.ndarray:
    """``k`` waypoints of a straight translation by ``v`` [3] (base frame), M_i = (I, i/k v)."""
    M = np.broadcast_to(np.eye(4), (k, 4, 4)).copy()
    M[:, :3, 3] = np.outer(np.arange(1, k + 1) / k, v)
    return M


def solve(planner, **kw):
    """The planner on TARGET; ``obstacles`` padded to the default's bucket (one box, one capsule:
    `GraspPlanner.make_problem`), so a scene with a post compiles nothing new."""
    if kw.get("obstacles") is not None:
        kw["obstacles"] = kw["obstacles"].padded(1, 1)
    problem = planner.make_problem(TARGET, (1.0, 0.0, 0.0), None, np.zeros((0, 3)), motion_type="linear", **kw)
    return jax.device_get(planner.solve(problem))


def test_identity_motion_completes_without_base_travel(planner):
    res = solve(planner)
    ik_ok = np.asarray(res.ik_converged) & ~np.asarray(res.collision)
    assert ik_ok.sum() > 0
    np.testing.assert_allclose(np.asarray(res.rollout_completion)[ik_ok], 1.0)
    np.testing.assert_allclose(np.asarray(res.rollout_base_travel)[ik_ok], 0.0, atol=1e-4)
    assert res.counts()["rollout"] == 0


def test_a_translation_along_the_heading_is_carried_by_the_base_alone(planner):
    res = solve(planner, task_motion=translations([0.08, 0.0, 0.0]))
    ok = np.asarray(res.removed_by) == 0
    assert ok.sum() > 0
    np.testing.assert_allclose(np.asarray(res.rollout_base_travel)[ok], 0.08, atol=5e-3)


def test_a_translation_along_the_arm_needs_no_base(planner):
    res = solve(planner, task_motion=translations([0.0, -0.08, 0.0]))
    ok = np.asarray(res.removed_by) == 0
    assert ok.sum() > 0
    assert np.all(np.asarray(res.rollout_base_travel)[ok] < 0.01)  # the base is 10x as expensive


@pytest.fixture(scope="module")
def bounded_planner(robot):
    """The rollout's virtual base-x bounded as the IK's (-0.3 .. +0.3 m)."""
    cfg = GraspConfig(point_bucket=64, n_directions=16, rollout=True, rollout_steps=K, rollout_virtual_limits=((-0.3, 0.3),))
    return GraspPlanner(robot, cfg)


def test_a_motion_past_the_rollout_base_limit_is_removed_with_its_completion(bounded_planner):
    # 0.7 m along the heading: more than the bounded virtual base-x's whole range (-0.3 .. +0.3 m)
    res = solve(bounded_planner, task_motion=translations([0.7, 0.0, 0.0]))
    reached = np.asarray(res.ik_converged) & ~np.asarray(res.collision) & (np.asarray(res.removed_by) != FILTERS.index("base_collision"))
    assert reached.sum() > 0
    assert np.all(np.asarray(res.removed_by)[reached] == FILTERS.index("rollout"))
    done = np.asarray(res.rollout_completion)[reached]
    assert np.all(done < 1.0) and np.any(done > 0.0)
    q_x = np.asarray(res.q_star_base)[reached, 0]
    # the waypoints k with k/K * 0.7 <= 0.3 - q*_x (+ the 1 cm tracking tolerance) are reached
    np.testing.assert_allclose(done, np.floor(K * (0.3 - q_x) / 0.7 + 1e-6) / K, atol=1.0 / K + 1e-6)


def test_by_default_the_base_drives_as_far_as_the_task_needs(planner):
    # unbounded (as in execution): the IK's +-0.3 m bound the reach, not the task
    res = solve(planner, task_motion=translations([0.7, 0.0, 0.0]))
    ok = np.asarray(res.removed_by) == 0
    assert ok.sum() > 0
    np.testing.assert_allclose(np.asarray(res.rollout_completion)[ok], 1.0)
    np.testing.assert_allclose(np.asarray(res.rollout_base_travel)[ok], 0.7, atol=1e-2)


def test_an_obstacle_ahead_stops_the_base_where_it_stands(planner):
    # a post 0.5 m ahead of the base origin (every q* ends 0.4 m or more ahead without it): whatever
    # q*'s virtual x, the base stops at the same place
    post = CollisionWorld.build([(np.array([0.5, 0.0, 0.3]), np.eye(3), np.array([0.03, 0.03, 0.3]), "environment")])
    res = solve(planner, task_motion=translations([0.7, 0.0, 0.0]), obstacles=post)
    reached = np.asarray(res.ik_converged) & ~np.asarray(res.collision) & (np.asarray(res.removed_by) != FILTERS.index("base_collision"))
    assert reached.sum() > 1
    assert np.all(np.asarray(res.removed_by)[reached] == FILTERS.index("rollout"))
    done = np.asarray(res.rollout_completion)[reached]
    assert np.all(done < 1.0)
    stop = np.asarray(res.q_star_base)[reached, 0] + done * 0.7  # the base's virtual x at its last waypoint
    assert stop.max() - stop.min() <= 0.7 / K + 1e-2  # one waypoint + the tracking tolerance
    assert stop.max() < 0.5  # short of the post


def test_main_mask_counts_only_the_main_waypoints(bounded_planner):
    main = np.zeros(K, bool)
    main[K // 2 :] = True
    # the first half (preparatory) along the arm, the main half too far along the heading
    M = translations([0.0, -0.04, 0.0])
    M[K // 2 :, :3, 3] = M[K // 2 - 1, :3, 3] + np.outer(np.arange(1, K // 2 + 1) / (K // 2), [0.7, 0.0, 0.0])
    res = solve(bounded_planner, task_motion=M, task_main=main)
    done = np.asarray(res.rollout_completion)[np.asarray(res.ik_converged) & ~np.asarray(res.collision)]
    assert np.all(done < 1.0) and np.all(done * (K // 2) == np.round(done * (K // 2)))


def test_the_base_at_q_star_is_checked_against_the_obstacles(planner, robot):
    far = CollisionWorld.build([(np.array([5.0, 5.0, 0.3]), np.eye(3), np.array([0.1, 0.1, 0.3]), "environment")])
    # a post 0.45 m behind the base origin: only q* that back the base up meet it
    post = CollisionWorld.build([(np.array([-0.45, 0.0, 0.3]), np.eye(3), np.array([0.03, 0.03, 0.3]), "environment")])
    r_far = solve(planner, obstacles=far)
    r_post = solve(planner, obstacles=post)
    assert r_far.counts()["base_collision"] == 0
    hit = np.asarray(r_post.removed_by) == FILTERS.index("base_collision")
    assert hit.any()
    # exactly those whose base clearance is below the margin (and that passed the earlier filters)
    earlier = np.asarray(r_post.collision) | ~np.asarray(r_post.ik_converged)
    np.testing.assert_array_equal(hit, ~earlier & (np.asarray(r_post.base_clearance) <= planner.cfg.base_margin))
    # moving the base back (smaller virtual x) brings it closer to the post
    x = np.asarray(r_post.q_star_base)[:, 0]
    assert x[hit].max() < x[~earlier & ~hit].min() + 1e-9


@pytest.mark.x64
def test_rollout_off_completes_everything(robot):
    # tests/test_grasp_arm.py's planner (rollout off by default, its 32 waypoints) and problem
    # shapes (one box, far away, for the base and the arm), at its float64: the session compiles
    # that program once (the persistent cache), not a float32 one of its own for this test
    planner = GraspPlanner(robot, GraspConfig(point_bucket=64, n_directions=16))
    assert not planner.cfg.rollout
    far = CollisionWorld.build([(np.array([5.0, 5.0, 0.3]), np.eye(3), np.full(3, 0.1), "environment")])
    problem = planner.make_problem(TARGET, (1.0, 0.0, 0.0), None, np.zeros((0, 3)), motion_type="linear", obstacles=far,
                                   task_motion=translations([0.5, 0.0, 0.0], planner.cfg.rollout_steps))  # fmt: skip
    res = jax.device_get(planner.solve(problem))
    np.testing.assert_allclose(np.asarray(res.rollout_completion), 1.0)
    assert res.counts()["rollout"] == 0


def test_bad_rollout_settings_are_refused():
    with pytest.raises(ValueError, match="rollout_joint_cost"):
        GraspConfig(rollout_joint_cost=(1.0, 2.0)).for_robot(stretch3.SPEC)  # 6 joints: base_x + the arm
    with pytest.raises(ValueError, match="rollout_steps"):
        GraspConfig(rollout_steps=0)
