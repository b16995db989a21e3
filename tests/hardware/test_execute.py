"""Plan -> commands, the safety checker, stop-on-error, base motion decomposition, lazy SDK imports."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax.hardware import (
    PlanExecutionError,
    RobotStateError,
    SafetyError,
    SafetyLimits,
    base_segments,
    plan_commands,
    pregrasp_configuration,
    stop_on_error,
    stops_on_error,
)
from joinjax.hardware.base import wrap_angle

from .plans import Q_GRASP, Q_START, make_plan


def test_commands_come_in_the_documented_order(stretch, safety):
    commands = plan_commands(make_plan(stretch), Q_START, safety=safety)
    stages = [c.stage for c in commands]
    assert stages == sorted(stages, key=["prepare", "drive", "reach", "approach", "grasp", "handback"].index)
    assert [c.name for c in commands[:2]] == ["open_gripper", "point_head"]
    assert [c.name for c in commands if c.stage == "reach"] == ["move_arm"] * 3
    reach = [list(c.args) for c in commands if c.stage == "reach"]
    assert reach == [["joint_lift"], ["joint_arm"], ["joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll"]]
    assert [c.name for c in commands[-2:]] == ["close_gripper", "hand_back"]
    for c in commands:
        assert c.name == "hand_back" or 0 < c.timeout <= safety.motion_timeout
        for key in c.args:
            assert c.units[key] in ("m", "rad")


def test_drive_is_rotate_translate_rotate_with_consistent_waypoints(stretch, safety):
    drive = [c for c in plan_commands(make_plan(stretch), Q_START, safety=safety) if c.stage == "drive"]
    assert [c.note.split(": ")[1].split()[0] for c in drive] == ["rotate", "translate", "rotate"]
    first, second, third = (np.array([c.args["x"], c.args["y"], c.args["theta"]]) for c in drive)
    np.testing.assert_allclose(first[:2], Q_START[:2])  # turn on the spot
    assert first[2] == pytest.approx(math.atan2(second[1], second[0]))  # to face the goal
    assert second[2] == pytest.approx(first[2]) and third[:2] == pytest.approx(second[:2])


@pytest.mark.x64  # a float64 numpy oracle at float64 tolerance
def test_pregrasp_is_the_standoff_back_along_the_approach(stretch):
    plan = make_plan(stretch)
    q_pre, s, _ = pregrasp_configuration(plan, stretch, 0.08)
    assert s == pytest.approx(0.08)
    p_pre, R_pre = stretch.fk(q_pre, "link_grasp_center")
    np.testing.assert_allclose(np.asarray(p_pre), plan.T_world_grasp[:3, 3] - 0.08 * plan.approach_world, atol=1e-9)
    np.testing.assert_allclose(np.asarray(R_pre), plan.T_world_grasp[:3, :3], atol=1e-9)  # not turned


def test_standoff_shrinks_at_the_arm_limit(stretch, safety):
    # arm almost retracted and approaching outward along the arm (base -y): the pre-grasp would
    # need a negative extension, so the standoff is cut to what the arm has left (3 cm)
    q = Q_GRASP.copy()
    q[4], q[5], q[6], q[7] = 0.03, 0.0, 0.0, 0.0
    plan = make_plan(stretch, q)
    _, s, dq = pregrasp_configuration(plan, stretch, 0.10)
    assert dq[2] == pytest.approx(-1.0, abs=1e-6) and s == pytest.approx(0.03, abs=1e-6)
    commands = plan_commands(plan, Q_START, safety=safety)
    assert any("shortened" in c.note for c in commands)


def test_inconsistent_or_foreign_plans_are_refused(stretch, safety):
    plan = make_plan(stretch)
    T = plan.T_world_grasp.copy()
    T[2, 3] += 0.05
    with pytest.raises(PlanExecutionError, match="5.0 cm apart"):
        plan_commands(make_plan(stretch, T_world_grasp=T), Q_START, safety=safety)
    with pytest.raises(PlanExecutionError, match="not the Stretch 3 joints"):
        plan_commands(make_plan(stretch, joint_names=tuple(reversed(plan.joint_names))), Q_START, safety=safety)


def test_a_slow_cap_that_needs_a_longer_timeout_than_allowed_is_refused(stretch):
    slow = SafetyLimits.from_robot(stretch, velocity_scale=0.05, motion_timeout=30.0)
    with pytest.raises(SafetyError) as info:
        plan_commands(make_plan(stretch), Q_START, safety=slow)
    assert info.value.quantity == "timeout" and info.value.limit == 30.0


def test_safety_messages_name_joint_value_and_limit(safety):
    with pytest.raises(SafetyError) as info:
        safety.check_joint("joint_wrist_yaw", 4.5)
    err = info.value
    assert (err.joint, err.value, err.limit) == ("joint_wrist_yaw", 4.5, 4.0)
    assert str(err).startswith("refused: joint_wrist_yaw target 4.5000 rad is above its upper limit 4.0000 rad")
    with pytest.raises(SafetyError, match="not a finite number"):
        safety.check_joint("joint_lift", float("nan"))
    assert safety.check_joint("base_yaw", 100.0) == 100.0  # unlimited joints have no position limit
    with pytest.raises(ValueError, match="min < max"):
        safety.replace(workspace=(1.0, 0.0, 0.0, 1.0))


class _Robot:
    def __init__(self, fail=False):
        self.stops = 0
        self.fail = fail

    def stop(self):
        self.stops += 1
        if self.fail:
            raise OSError("bus down")

    @stops_on_error
    def move(self, exc):
        raise exc


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt(), SafetyError("x", quantity="q")])
def test_stop_on_error_stops_and_reraises(exc):
    robot = _Robot()
    with pytest.raises(type(exc)):
        with stop_on_error(robot):
            raise exc
    assert robot.stops == 1
    with pytest.raises(type(exc)):
        robot.move(exc)
    assert robot.stops == 2


def test_a_failing_stop_does_not_hide_the_error():
    robot = _Robot(fail=True)
    with pytest.raises(RuntimeError, match="boom") as info:
        with stop_on_error(robot):
            raise RuntimeError("boom")
    assert any("bus down" in note for note in info.value.__notes__)


def test_nothing_happens_without_an_error():
    robot = _Robot()
    with stop_on_error(robot):
        pass
    assert robot.stops == 0


def _apply(start, segments):
    x, y, th = start
    for kind, amount in segments:
        if kind == "rotate":
            th += amount
        else:
            x, y = x + amount * math.cos(th), y + amount * math.sin(th)
    return np.array([x, y, th])


coords = st.floats(-3.0, 3.0)
angles = st.floats(-math.pi, math.pi)


@settings(max_examples=300, deadline=None)
@given(coords, coords, angles, coords, coords, angles)
def test_base_segments_reach_the_goal(x0, y0, t0, x1, y1, t1):
    segments = base_segments((x0, y0, t0), (x1, y1, t1), position_tol=1e-3, heading_tol=1e-3)
    end = _apply((x0, y0, t0), segments)
    assert math.hypot(end[0] - x1, end[1] - y1) <= 1e-3 + 1e-9
    assert abs(float(wrap_angle(end[2] - t1))) <= 1e-3 + 1e-9
    assert len(segments) <= 3
    assert all(abs(a) <= math.pi for kind, a in segments if kind == "rotate")


def test_goal_straight_behind_is_a_reverse_drive():
    assert base_segments((0, 0, 0), (-0.5, 0, 0)) == [("translate", -0.5)]
    assert base_segments((0, 0, 0), (-0.5, 0, 0), allow_reverse=False)[0] == ("rotate", pytest.approx(-math.pi))


def test_importing_the_robot_package_imports_no_sdk():
    code = (
        "import sys, joinjax.hardware, joinjax.hardware.stretch, joinjax.hardware.kinova, joinjax.hardware.mujoco_sim\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('stretch_body', 'kortex_api', 'pyrealsense2')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)


def test_the_robot_drives_the_free_space_path_through_a_door(safety):
    """A wall with a 1.2 m door between the start and the Phase-2 pose: the drive goes through the
    door (every translation stays in drivable cells), then turns to the goal heading."""
    from types import SimpleNamespace

    import jax.numpy as jnp

    from joinjax import free_space as fs
    from joinjax.collision import CollisionWorld
    from joinjax.hardware import drive_commands, drive_waypoints

    I3 = np.eye(3)
    walls = [(np.array(c, float), I3, np.array(h, float), "environment") for c, h in (
        ([0, 2.05, 1], [2.1, 0.05, 1]), ([0, -2.05, 1], [2.1, 0.05, 1]), ([2.05, 0, 1], [0.05, 2.1, 1]),
        ([-2.05, 0, 1], [0.05, 2.1, 1]), ([0, 1.3, 1], [0.05, 0.7, 1]), ([0, -1.3, 1], [0.05, 0.7, 1]))]  # fmt: skip
    start = np.array([-1.2, 1.2, 0.0])
    goal = np.array([1.2, 1.2, math.pi / 2])
    free = fs.build_free_space(CollisionWorld.build(walls), np.array([[0.30, 0.0, 0.2], [0.10, 0.0, 1.3]]), start[:2],
                               fs.FreeSpaceConfig(size=128, resolution=0.05))  # fmt: skip
    drive = SimpleNamespace(free_space=free, base_pose_world=goal)
    q_start = np.array(Q_START, float)
    q_start[:3] = start
    via = drive_waypoints(drive, q_start)
    assert len(via) >= 1  # the straight line crosses the wall
    commands = [c for c in drive_commands(goal, Q_START, q_start, safety=safety, waypoints=via) if c.name == "move_base"]
    poses = np.array([[c.args["x"], c.args["y"], c.args["theta"]] for c in commands])
    legs = np.vstack([start[:2], poses[:, :2]])
    for a, b in zip(legs[:-1], legs[1:]):
        for t in np.linspace(0.0, 1.0, 40):
            assert bool(fs.drivable_at(free, jnp.asarray(a + t * (b - a)))), (a, b, t)
    for c, (a, b) in zip(commands, zip(legs[:-1], legs[1:])):  # a translation moves along the heading it keeps
        if "translate" in c.note and np.linalg.norm(b - a) > 1e-6:
            assert math.atan2(*(b - a)[::-1]) == pytest.approx(c.args["theta"], abs=1e-6)
    np.testing.assert_allclose(poses[-1], goal, atol=1e-9)
    # no map (the drive filter off): no waypoints, the straight drive
    assert drive_waypoints(SimpleNamespace(free_space=fs.unrestricted(), base_pose_world=goal), q_start).shape == (0, 2)
    with pytest.raises(PlanExecutionError, match="re-plan"):
        drive_waypoints(SimpleNamespace(free_space=free, base_pose_world=np.array([0.0, 1.5, 0.0])), q_start)  # in the wall


# --------------------------------------------------------------------------- review s18: A2
@pytest.mark.parametrize("goal", [(math.nan, 0.0, 0.0), (1.0, math.inf, 0.0), (1.0, 0.5, math.nan)])
def test_base_segments_refuse_a_non_finite_goal_instead_of_reporting_already_there(goal):
    # before the fix: base_segments((0, 0, 0), (nan, 0, 0)) was [] ("already there")
    with pytest.raises(SafetyError, match="base goal .* must be 3 finite numbers") as info:
        base_segments((0.0, 0.0, 0.0), goal)
    assert info.value.quantity == "base"


@pytest.mark.parametrize("start", [(math.nan, 0.0, 0.0), (0.0, 0.0, math.nan)])
def test_base_segments_refuse_a_non_finite_odometry_start(start):
    with pytest.raises(RobotStateError, match="start pose .*odometry.* is not 3 finite numbers"):
        base_segments(start, (1.0, 0.5, 0.3))


@pytest.mark.parametrize("tol", ["position_tol", "heading_tol", "bearing_tol"])
def test_base_segments_refuse_a_nan_or_negative_tolerance(tol):
    for value in (math.nan, -1e-3):
        with pytest.raises(ValueError, match=f"{tol} must be a number >= 0"):
            base_segments((0.0, 0.0, 0.0), (1.0, 0.5, 0.3), **{tol: value})
