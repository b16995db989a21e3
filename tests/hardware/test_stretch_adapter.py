"""StretchBodyAdapter against a TEST DOUBLE of stretch_body.robot.Robot (tests/hardware/fakes.py).

The double records every SDK call; these tests check that a plan becomes the expected calls,
in order and in stretch_body's units (m, rad, m/s, rad/s, gripper pct), that out-of-limit
commands are refused before any call, that errors and timeouts stop the robot, and that the
SDK is imported only when the adapter has to make its own Robot.
"""

from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest

from joinjax.camera import Intrinsics
from joinjax.hardware import (
    ExecutionConfig,
    MissingSDKError,
    MotionTimeout,
    RobotStateError,
    SafetyError,
    StretchBodyAdapter,
    execute_plan,
    plan_commands,
)

from .fakes import FakeClock, FakeStretchRobot
from .plans import Q_GRASP, Q_START, make_plan


def make_adapter(fake, safety, **kwargs):
    clock = fake.clock
    return StretchBodyAdapter(fake, safety=safety, clock=clock, sleep=clock.sleep, **kwargs)


def grasp_error(stretch, q, plan) -> float:
    p, _ = stretch.fk(q, "link_grasp_center")
    return float(np.linalg.norm(np.asarray(p) - plan.T_world_grasp[:3, 3]))


def test_plan_becomes_ordered_sdk_calls_in_sdk_units(stretch, safety):
    plan = make_plan(stretch)
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    cfg = ExecutionConfig()
    commands = execute_plan(plan, adapter, safety=safety, dry_run=False, log=lambda s: None, config=cfg)

    calls = [c for c in fake.motion_calls() if c.name != "push_command"]
    names = [c.name if c.name.startswith(("base", "lift", "arm")) else f"{c.name}:{c.args[0]}" for c in calls]
    expected = (
        ["end_of_arm.move_to:stretch_gripper", "head.move_to:head_pan", "head.move_to:head_tilt",
         "base.rotate_by", "base.translate_by", "base.rotate_by",
         "lift.move_to", "arm.move_to",
         "end_of_arm.move_to:wrist_yaw", "end_of_arm.move_to:wrist_pitch", "end_of_arm.move_to:wrist_roll"]
        + ["base.translate_by", "lift.move_to", "arm.move_to"] * cfg.approach_steps
        + ["end_of_arm.move_to:stretch_gripper"]
    )  # fmt: skip
    assert names == expected

    # every motion group is sent with one push_command, then waited for
    pushes = [c.name for c in fake.calls if c.name in ("push_command", "wait_command")]
    assert pushes.count("push_command") == len([c for c in commands if c.name not in ("hand_back",)])

    # units: gripper pct, head in rad with rad/s, base rotate in rad, translate in m, lift in m with m/s
    assert calls[0].args == ("stretch_gripper", 50.0)
    assert calls[1].args == ("head_pan", pytest.approx(Q_GRASP[8])) and calls[1].kwargs["v_r"] == pytest.approx(0.5)
    x_pre, y_pre = commands[3].args["x"], commands[3].args["y"]
    bearing = math.atan2(y_pre, x_pre)
    assert calls[3].args[0] == pytest.approx(bearing, abs=1e-9)  # radians, not degrees
    assert calls[3].kwargs["v_r"] == pytest.approx(0.5 * safety.angular_cap)
    assert calls[4].args[0] == pytest.approx(math.hypot(x_pre, y_pre), abs=1e-9)  # metres
    assert calls[4].kwargs["v_m"] == pytest.approx(0.5 * safety.linear_cap)
    assert calls[5].args[0] == pytest.approx(Q_GRASP[2] - bearing, abs=1e-9)
    assert calls[6].kwargs["v_m"] == pytest.approx(0.5 * safety.cap("joint_lift"))  # 0.055 m/s
    assert calls[8].args == ("wrist_yaw", pytest.approx(Q_GRASP[5]))
    assert calls[-1].args == ("stretch_gripper", -100.0)
    # the last approach step puts lift and arm at q*
    assert calls[-3].args[0] == pytest.approx(Q_GRASP[3]) and calls[-2].args[0] == pytest.approx(Q_GRASP[4])

    # the double ends where the plan wanted the gripper, and nothing stopped the robot
    assert grasp_error(stretch, fake.q(), plan) < 0.01
    assert "stop" not in [c.name for c in fake.calls]
    assert adapter.handed_back


def test_dry_run_sends_nothing(stretch, safety):
    fake = FakeStretchRobot(Q_START)
    lines = []
    commands = execute_plan(make_plan(stretch), make_adapter(fake, safety), safety=safety, log=lines.append)
    assert fake.motion_calls() == []
    assert "DRY RUN" in lines[0] and len(lines) == len(commands) + 1
    assert any("move_base" in line and "rad" in line for line in lines)


def test_world_from_odom_turns_world_goals_into_odometry_motions(stretch, safety):
    # odometry frame at (1, 2) turned +90 deg in the world: the world goal (1, 3, pi/2) is 1 m
    # straight ahead of the odometry origin
    fake = FakeStretchRobot(np.zeros(10))
    adapter = make_adapter(fake, safety, world_from_odom=(1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(adapter.joint_state()[:3], [1.0, 2.0, math.pi / 2], atol=1e-12)
    adapter.move_base_to((1.0, 3.0, math.pi / 2), timeout=20.0)
    base_calls = [c for c in fake.calls if c.name.startswith("base.")]
    assert [c.name for c in base_calls] == ["base.translate_by"]
    assert base_calls[0].args[0] == pytest.approx(1.0)
    np.testing.assert_allclose(adapter.joint_state()[:3], [1.0, 3.0, math.pi / 2], atol=1e-9)


def test_joint_state_reads_status_in_our_order():
    q = np.arange(10) / 10.0
    adapter = StretchBodyAdapter(FakeStretchRobot(q))
    np.testing.assert_allclose(adapter.joint_state(), q)


@pytest.mark.parametrize(
    ("change", "quantity", "limit"),
    [
        ({"joint_lift": 1.3}, "joint_lift", 1.1),  # above the lift's 1.1 m
        ({"joint_wrist_pitch": 0.9}, "joint_wrist_pitch", 0.56),
        ({"base_x": 5.0}, "base_x", 3.0),  # outside the default 6 m workspace square
    ],
)
def test_out_of_limit_plan_is_refused_before_any_call(stretch, safety, change, quantity, limit):
    q = Q_GRASP.copy()
    for name, value in change.items():
        q[stretch.joint_index(name)] = value
    plan = make_plan(stretch, q)
    fake = FakeStretchRobot(Q_START)
    with pytest.raises(SafetyError) as info:
        execute_plan(plan, make_adapter(fake, safety), safety=safety, dry_run=False, log=lambda s: None)
    assert info.value.quantity == quantity and info.value.limit == pytest.approx(limit)
    assert quantity in str(info.value) and f"{limit:.3f}"[:4] in str(info.value)
    assert fake.motion_calls() == [] and "stop" not in [c.name for c in fake.calls]


def test_adapter_refuses_bad_single_commands_before_any_call(safety):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError, match="joint_lift speed 0.5000 m/s exceeds its cap 0.1100 m/s"):
        adapter.move_arm({"joint_lift": 0.5}, timeout=10.0, velocity={"joint_lift": 0.5})
    with pytest.raises(SafetyError, match="joint_arm target -0.1000 m is below its lower limit 0.0000 m"):
        adapter.move_arm({"joint_arm": -0.1}, timeout=10.0)
    with pytest.raises(SafetyError, match="more than the 60.0 s"):
        adapter.point_head(0.0, 0.0, timeout=120.0)
    with pytest.raises(SafetyError, match="base_y = -4.000 m is outside the workspace"):
        adapter.move_base_to((0.0, -4.0, 0.0), timeout=10.0)
    with pytest.raises(SafetyError, match="base_angular speed"):
        adapter.move_base_to((0.5, 0.0, 0.0), timeout=10.0, angular_speed=3.0)
    assert fake.motion_calls() == []


def test_exception_mid_execution_stops_the_robot(stretch, safety):
    fake = FakeStretchRobot(Q_START, fail_on="arm.move_to")
    adapter = make_adapter(fake, safety)
    with pytest.raises(RuntimeError, match="simulated USB error"):
        execute_plan(make_plan(stretch), adapter, safety=safety, dry_run=False, log=lambda s: None)
    names = [c.name for c in fake.calls]
    assert names.count("stop") == 1  # the adapter's and execute_plan's guards stop it once
    assert names.index("stop") == len(names) - 1  # nothing was sent after stopping
    with pytest.raises(RobotStateError, match="stopped"):
        adapter.move_arm({"joint_lift": 0.5}, timeout=10.0)


def test_keyboard_interrupt_stops_the_robot(stretch, safety):
    class Interrupting(FakeStretchRobot):
        def push_command(self):
            if any(c.name.startswith("base.") for c in self.calls):
                raise KeyboardInterrupt
            super().push_command()

    fake = Interrupting(Q_START)
    with pytest.raises(KeyboardInterrupt):
        execute_plan(make_plan(stretch), make_adapter(fake, safety), safety=safety, dry_run=False, log=lambda s: None)
    assert [c.name for c in fake.calls][-1] == "stop"


def test_motion_over_its_timeout_raises_and_stops(stretch, safety):
    clock = FakeClock()
    fake = FakeStretchRobot(Q_START, stuck={"lift"}, clock=clock)
    adapter = make_adapter(fake, safety)
    with pytest.raises(MotionTimeout) as info:
        execute_plan(make_plan(stretch), adapter, safety=safety, dry_run=False, log=lambda s: None)
    err = info.value
    assert err.motion == "move_arm (joint_lift)" and "joint_lift" in err.errors
    assert err.errors["joint_lift"] < -0.1  # the jammed lift is still at its start, below the target
    assert [c.name for c in fake.calls][-1] == "stop"
    lift_command = next(c for c in plan_commands(make_plan(stretch), Q_START, safety=safety) if "joint_lift" in c.args)
    assert clock.now >= lift_command.timeout  # it waited the whole timeout (fake time), no longer
    assert clock.now < lift_command.timeout + 30.0


def test_gripper_open_waits_for_the_opening_and_close_does_not(safety):
    clock = FakeClock()
    fake = FakeStretchRobot(Q_START, stuck={"stretch_gripper"}, clock=clock)
    adapter = make_adapter(fake, safety)
    adapter.close_gripper(timeout=3.0)  # a grasp stalls before the setpoint: no timeout
    assert not adapter.stopped
    with pytest.raises(MotionTimeout, match="open_gripper"):
        adapter.open_gripper(timeout=3.0)
    assert fake.calls[-1].name == "stop"


def test_head_rgbd_uses_the_camera_source_and_fk(stretch):
    intr = Intrinsics(300.0, 300.0, 15.5, 11.5, 32, 24)
    rgb, depth = np.zeros((24, 32, 3), np.uint8), np.full((24, 32), 1.5)
    adapter = StretchBodyAdapter(FakeStretchRobot(Q_GRASP), camera=lambda: (rgb, depth, intr), kinematics=stretch)
    frame = adapter.head_rgbd()
    p, R = stretch.fk(Q_GRASP, "camera_color_optical_frame")
    np.testing.assert_allclose(frame.T_world_cam[:3, 3], np.asarray(p), atol=1e-9)
    np.testing.assert_allclose(frame.T_world_cam[:3, :3], np.asarray(R), atol=1e-9)
    assert frame.intrinsics is intr and frame.depth.shape == (24, 32)
    with pytest.raises(ValueError, match="must be"):
        StretchBodyAdapter(FakeStretchRobot(Q_GRASP), camera=lambda: (rgb[:10], depth, intr), kinematics=stretch).head_rgbd()
    with pytest.raises(RobotStateError, match="no camera source"):
        StretchBodyAdapter(FakeStretchRobot(Q_GRASP)).head_rgbd()


def test_stretch_body_is_imported_only_to_make_a_robot(monkeypatch):
    made = []

    class Robot(FakeStretchRobot):
        def __init__(self):
            super().__init__(Q_START, started=False)
            made.append(self)

    pkg, mod = types.ModuleType("stretch_body"), types.ModuleType("stretch_body.robot")
    mod.Robot, pkg.robot = Robot, mod
    monkeypatch.setitem(sys.modules, "stretch_body", pkg)
    monkeypatch.setitem(sys.modules, "stretch_body.robot", mod)
    adapter = StretchBodyAdapter()
    assert made and made[0].calls[0].name == "startup" and adapter.robot is made[0]


def test_missing_stretch_body_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "stretch_body", None)  # import fails as if not installed
    monkeypatch.setitem(sys.modules, "stretch_body.robot", None)
    with pytest.raises(MissingSDKError, match=r"pip install 'joinjax\[stretch\]'"):
        StretchBodyAdapter()


def test_unhomed_robot_is_refused():
    with pytest.raises(RobotStateError, match="not homed"):
        StretchBodyAdapter(FakeStretchRobot(Q_START, homed=False))


def test_realsense_camera_returns_rgb_depth_in_metres_and_intrinsics(monkeypatch):
    from joinjax.hardware import RealSenseCamera

    from .fakes import fake_pyrealsense2

    rs = fake_pyrealsense2(width=8, height=6)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    rgb, depth, intr = RealSenseCamera(width=8, height=6, fps=15, warmup_frames=2)()
    assert rs.enabled == [("color", 8, 6, "rgb8", 15), ("depth", 8, 6, "z16", 15)]
    assert rgb.shape == (6, 8, 3) and rgb.dtype == np.uint8
    np.testing.assert_allclose(depth, 1.5)  # uint16 units x depth scale = metres
    assert intr == Intrinsics(300.0, 301.0, 3.5, 2.5, 8, 6)


def test_missing_pyrealsense2_says_how_to_install(monkeypatch):
    from joinjax.hardware import RealSenseCamera

    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(MissingSDKError, match="pip install pyrealsense2"):
        RealSenseCamera()
