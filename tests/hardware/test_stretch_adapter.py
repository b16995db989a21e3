"""StretchBodyAdapter against a TEST DOUBLE of stretch_body.robot.Robot (tests/hardware/fakes.py).

The double records every SDK call and behaves like stretch_body where the adapter can tell
(clips, ignores, moves Dynamixels at once, theta in [0, 2 pi), stop() ends the session). These
tests check that a plan becomes the expected calls, in order and in stretch_body's units (m, rad,
m/s, rad/s, gripper pct), that out-of-limit commands are refused before any call, that what the
SDK would silently ignore is a `RobotNotReady` saying why, that errors and timeouts HALT the
robot (grasp and session kept) while `shutdown` ends the session, and that the SDK is imported
only when the adapter has to make its own Robot.
"""

from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest

from joinjax.camera import CameraError, Intrinsics
from joinjax.hardware import (
    ExecutionConfig,
    KortexAnchorAdapter,
    MissingSDKError,
    MotionTimeout,
    RobotNotReady,
    RobotStateError,
    SafetyError,
    StretchBodyAdapter,
    StretchTolerances,
    execute_plan,
    observe_robots,
    plan_commands,
)
from joinjax.hardware.stretch import gripper_pct_for_aperture

from .fakes import GRIPPER_PARAMS, SDK_HARD_LIMITS, FakeBaseCyclic, FakeClock, FakeStretchRobot
from .plans import Q_GRASP, Q_START, make_plan

#: the SG3's calibration in stretch_body's SE3 template: 0.09 m of aperture at 70 pct, 0 m at 0 pct
PCT_PER_M = 70.0 / 0.09
#: the Dynamixel joints the halt commands to where they are (the gripper is left alone)
HALT_DXL = ["wrist_yaw", "wrist_pitch", "wrist_roll", "head_pan", "head_tilt"]


def halt_calls(fake, since: int = 0) -> list[str]:
    """The calls a safe halt makes, as names, among ``fake.calls[since:]``."""
    return [f"{c.name}:{c.args[0]}" if c.name.startswith(("end_of_arm.", "head.")) else c.name
            for c in fake.calls[since:] if c.name != "wait_command"]  # fmt: skip


def assert_halted_not_shut_down(fake, adapter, since: int = 0):
    names = halt_calls(fake, since)
    assert "base.set_velocity" in names
    tail = names[names.index("base.set_velocity"):]
    assert tail == ["base.set_velocity", "lift.move_to", "arm.move_to"] + [
        f"{'head' if j.startswith('head') else 'end_of_arm'}.move_to:{j}" for j in HALT_DXL
    ] + ["push_command"]
    assert "stop" not in [c.name for c in fake.calls]  # robot.stop() would end the session
    assert fake.session and all(fake.torque.values())
    assert adapter.stopped and not adapter.shut_down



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
    # open to the Phase-3 gripper model's 0.10 m, in pct by the SDK's calibration (not "50 pct")
    assert calls[0].args == ("stretch_gripper", pytest.approx(0.10 * PCT_PER_M))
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
    q[2] = -0.3  # stretch_body reports theta in [0, 2 pi): 2 pi - 0.3
    fake = FakeStretchRobot(q)
    assert fake.get_status()["base"]["theta"] == pytest.approx(2 * math.pi - 0.3)
    adapter = StretchBodyAdapter(fake)
    np.testing.assert_allclose(adapter.joint_state(), q, atol=1e-12)


@pytest.mark.parametrize(
    ("change", "quantity", "limit"),
    [
        ({"joint_lift": 1.3}, "joint_lift", 1.1),  # above the lift's 1.1 m
        ({"joint_wrist_pitch": 0.5}, "joint_wrist_pitch", SDK_HARD_LIMITS["wrist_pitch"][1]),  # URDF 0.56
        ({"joint_wrist_yaw": -1.6}, "joint_wrist_yaw", SDK_HARD_LIMITS["wrist_yaw"][0]),  # URDF -1.75
        ({"joint_head_tilt": 0.6}, "joint_head_tilt", SDK_HARD_LIMITS["head_tilt"][1]),  # URDF 0.79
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


def test_exception_mid_execution_halts_the_robot_and_keeps_the_session(stretch, safety):
    fake = FakeStretchRobot(Q_START, fail_on="arm.move_to")
    lines = []
    adapter = make_adapter(fake, safety, log=lines.append)
    with pytest.raises(RuntimeError, match="simulated USB error"):
        execute_plan(make_plan(stretch), adapter, safety=safety, dry_run=False, log=lambda s: None)
    names = [c.name for c in fake.calls]
    first_fail = names.index("arm.move_to")
    # one halt (the adapter's and execute_plan's guards halt once), every joint tried although
    # arm.move_to fails again inside it, and nothing sent after it
    assert names.count("base.set_velocity") == 1 and names[-1] == "push_command"
    assert "base.set_velocity" in names[first_fail:]
    assert "stop" not in names and fake.session and all(fake.torque.values())
    assert any("halt was incomplete" in line and "arm.move_to" in line for line in lines)
    with pytest.raises(RobotStateError, match="stopped.*resume"):
        adapter.move_arm({"joint_lift": 0.5}, timeout=10.0)
    fake.fail_on = None  # the USB error cleared: the same session moves again after resume()
    adapter.resume()
    adapter.move_arm({"joint_lift": 0.5}, timeout=10.0)
    assert fake.lift.pos == pytest.approx(0.5)


def test_keyboard_interrupt_stops_the_robot(stretch, safety):
    class Interrupting(FakeStretchRobot):
        def push_command(self):
            if any(c.name.startswith("base.") for c in self.calls):
                raise KeyboardInterrupt
            super().push_command()

    class InterruptingOnce(FakeStretchRobot):
        interrupted = False

        def push_command(self):
            if not self.interrupted and any(c.name.startswith("base.") for c in self.calls):
                self.interrupted = True
                raise KeyboardInterrupt
            super().push_command()

    fake = InterruptingOnce(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(KeyboardInterrupt):
        execute_plan(make_plan(stretch), adapter, safety=safety, dry_run=False, log=lambda s: None)
    assert_halted_not_shut_down(fake, adapter)
    assert halt_calls(fake)[-1] == "push_command"


def test_motion_over_its_timeout_raises_and_stops(stretch, safety):
    clock = FakeClock()
    fake = FakeStretchRobot(Q_START, stuck={"lift"}, clock=clock)
    adapter = make_adapter(fake, safety)
    with pytest.raises(MotionTimeout) as info:
        execute_plan(make_plan(stretch), adapter, safety=safety, dry_run=False, log=lambda s: None)
    err = info.value
    assert err.motion == "move_arm (joint_lift)" and "joint_lift" in err.errors
    assert err.errors["joint_lift"] < -0.1  # the jammed lift is still at its start, below the target
    assert_halted_not_shut_down(fake, adapter)
    lift_command = next(c for c in plan_commands(make_plan(stretch), Q_START, safety=safety) if "joint_lift" in c.args)
    assert clock.now >= lift_command.timeout  # it waited the whole timeout (fake time), no longer
    assert clock.now < lift_command.timeout + 30.0


def test_gripper_open_waits_for_the_opening_and_close_does_not(safety):
    clock = FakeClock()
    fake = FakeStretchRobot(Q_START, stuck={"stretch_gripper"}, clock=clock)
    adapter = make_adapter(fake, safety)
    adapter.close_gripper(timeout=3.0)  # a grasp stalls before the setpoint: no timeout
    assert not adapter.stopped
    n = len(fake.calls)
    with pytest.raises(MotionTimeout, match="open_gripper"):
        adapter.open_gripper(timeout=3.0)
    assert_halted_not_shut_down(fake, adapter, since=n)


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
    with StretchBodyAdapter() as adapter:
        assert made and made[0].calls[0].name == "startup" and adapter.robot is made[0]
    assert made[0].calls[-1].name == "stop" and adapter.shut_down  # the adapter made it: it shuts it down
    # a robot passed in is its caller's: close() leaves it running
    fake = FakeStretchRobot(Q_START)
    StretchBodyAdapter(fake).close()
    assert "stop" not in [c.name for c in fake.calls]


def test_missing_stretch_body_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "stretch_body", None)  # import fails as if not installed
    monkeypatch.setitem(sys.modules, "stretch_body.robot", None)
    with pytest.raises(MissingSDKError, match=r"pip install 'joinjax\[stretch\]'"):
        StretchBodyAdapter()


def test_unhomed_robot_is_refused():
    with pytest.raises(RobotNotReady, match="not homed: run stretch_robot_home.py") as info:
        StretchBodyAdapter(FakeStretchRobot(Q_START, homed=False))
    assert info.value.reason == "not homed"


def test_unstarted_robot_says_not_started_not_unhomed():
    # an unstarted Robot(): empty head / end_of_arm status, is_homed() False
    with pytest.raises(RobotNotReady, match=r"not started.*robot.startup\(\)") as info:
        StretchBodyAdapter(FakeStretchRobot(Q_START, started=False))
    assert info.value.reason == "not started" and "head.head_pan" in str(info.value)


def test_safe_halt_keeps_grasp_torque_and_session_shutdown_ends_it(safety):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    adapter.close_gripper(timeout=3.0)
    grip = fake.gripper_pct
    n = len(fake.calls)
    adapter.stop()
    assert_halted_not_shut_down(fake, adapter, since=n)
    assert fake.gripper_pct == grip  # the gripper was not re-commanded: the grasp keeps its squeeze
    np.testing.assert_allclose(fake.q(), Q_START, atol=1e-12)  # everything held where it was
    adapter.stop()  # a second stop while stopped does nothing
    assert len([c for c in fake.calls[n:] if c.name == "base.set_velocity"]) == 1

    adapter.shutdown()
    assert fake.calls[-1].name == "stop" and not fake.session
    assert not fake.torque["stretch_gripper"] and adapter.shut_down  # what robot.stop() does: hence not on errors
    with pytest.raises(RobotStateError, match="shut down"):
        adapter.resume()
    with pytest.raises(RobotStateError, match="shut down"):
        adapter.point_head(0.0, -0.5, timeout=5.0)


def test_runstop_is_reported_before_moving_not_after_the_timeout(safety):
    clock = FakeClock()
    fake = FakeStretchRobot(Q_START, clock=clock)
    fake.runstop = True
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotNotReady, match="runstop is pressed") as info:
        adapter.move_arm({"joint_lift": 0.8}, timeout=20.0)
    assert info.value.reason == "runstop"
    assert [c.name for c in fake.calls if c.name == "lift.move_to"] == []  # nothing was sent
    assert clock.now == 0.0


def test_runstop_pressed_mid_motion_raises_at_once(safety):
    class PressedWhileMoving(FakeStretchRobot):
        def push_command(self):
            self.runstop = True  # pressed as the command goes out: the steppers ignore it
            super().push_command()

    clock = FakeClock()
    fake = PressedWhileMoving(Q_START, clock=clock)
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotNotReady, match="runstop") as info:
        adapter.move_arm({"joint_lift": 0.8}, timeout=20.0)
    assert info.value.reason == "runstop"
    assert clock.now < 1.0  # not the 20 s timeout
    assert adapter.stopped and fake.session


@pytest.mark.parametrize(("direction", "target", "blocked"), [("pos", 0.9, True), ("pos", 0.3, False), ("neg", 0.3, True)])
def test_collision_stop_in_the_commanded_direction_is_named(safety, direction, target, blocked):
    fake = FakeStretchRobot(Q_START)  # lift at Q_START[3]
    fake.lift.in_collision_stop[direction] = True
    adapter = make_adapter(fake, safety)
    if not blocked:
        adapter.move_arm({"joint_lift": target}, timeout=20.0)
        assert fake.lift.pos == pytest.approx(target)
        return
    with pytest.raises(RobotNotReady, match="collision stop") as info:
        adapter.move_arm({"joint_lift": target, "joint_arm": 0.2}, timeout=20.0)
    assert info.value.reason == "collision stop" and info.value.joints == ("joint_lift",)
    assert [c.name for c in fake.calls if c.name.endswith("move_to")] == []


def test_nan_targets_are_refused_before_any_call(safety):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError, match="not a finite number"):
        adapter.move_arm({"joint_wrist_pitch": float("nan")}, timeout=10.0)
    with pytest.raises(SafetyError, match="not a finite number"):
        adapter.point_head(float("nan"), 0.0, timeout=10.0)
    assert fake.motion_calls() == []


def test_safety_follows_the_live_sdk_soft_limits(safety):
    fake = FakeStretchRobot(Q_START)
    fake.end_of_arm.get_joint("wrist_pitch").soft_motion_limits["current"] = [-1.0, 0.3]  # a user limit
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError) as info:
        adapter.move_arm({"joint_wrist_pitch": 0.4}, timeout=10.0)
    assert info.value.limit == pytest.approx(0.3)
    # without the narrowing the SDK would clip to 0.3 and the adapter wait for 0.4 until its timeout
    fake.end_of_arm.get_joint("wrist_pitch").move_to(0.4)
    assert fake.end_of_arm.get_joint("wrist_pitch").pos == pytest.approx(0.3)


@pytest.mark.parametrize("width", [0.05, 0.10, 0.20])
def test_gripper_opens_to_the_requested_aperture_in_sdk_pct(safety, width):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety, open_width=width)
    adapter.open_gripper(timeout=3.0)
    assert fake.gripper_pct == pytest.approx(width * PCT_PER_M)  # 0.20 m: 155.6 pct, still below full open


def test_gripper_wider_than_the_sdk_full_open_is_refused(safety):
    with pytest.raises(ValueError, match="177.6"):  # the SG3's full opening: 9102 / 3279 * 100 - 100 pct
        make_adapter(FakeStretchRobot(Q_START), safety, open_width=0.25)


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


# --------------------------------------------------------------------------- review s18: A1, A2, B
@pytest.mark.parametrize(
    "joints",
    [
        {"joint_lift": "0.5"},  # was parsed into a 0.5 m lift motion
        {"joint_lift": True},  # was read as 1.0 m
        {"joint_lift": None},  # was a bare TypeError
        {"joint_lift": b"0.5"},
        ["0.3", "0.1", "0", "0", "0"],  # a vector of text: was parsed into a motion
        [True, 0.1, 0.0, 0.0, 0.0],
        np.array(["0.3", "0.1", "0", "0", "0"]),
    ],
)
def test_arm_targets_that_are_not_numbers_are_refused_not_parsed(safety, joints):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError, match="joint_lift target .* is not a number") as info:
        adapter.move_arm(joints, timeout=10.0)
    assert info.value.quantity == "joint_lift"
    assert fake.motion_calls() == [] and fake.lift.pos == Q_START[3] and not adapter.stopped


def test_arm_targets_as_a_whole_text_are_refused_and_numbers_of_any_kind_move(safety):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError, match="move_arm targets must be a mapping"):
        adapter.move_arm("0.30.10000", timeout=10.0)
    assert fake.motion_calls() == []
    # numpy scalars, ints and float vectors are numbers: they move (the refusal is not blanket)
    adapter.move_arm({"joint_lift": np.float32(0.625)}, timeout=10.0)
    assert fake.lift.pos == pytest.approx(0.625)
    adapter.move_arm(np.array([0.5, 0.1, 0.0, 0.0, 0.0]), timeout=10.0)
    assert (fake.lift.pos, fake.arm.pos) == pytest.approx((0.5, 0.1))


@pytest.mark.parametrize(
    ("call", "quantity"),
    [
        (lambda a: a.move_arm({"joint_lift": 0.5}, timeout="5"), "timeout"),
        (lambda a: a.move_arm({"joint_lift": 0.5}, timeout=True), "timeout"),  # was read as 1 s
        (lambda a: a.point_head(0.0, -0.5, timeout=10.0, velocity={"joint_head_pan": "0.1"}), "joint_head_pan"),
        (lambda a: a.move_base_to((0.5, 0.0, 0.0), timeout=10.0, linear_speed="0.1"), "base_linear"),
        (lambda a: a.move_base_to((0.5, 0.0, 0.0), timeout=10.0, angular_speed=True), "base_angular"),
        (lambda a: a.open_gripper(timeout="3"), "timeout"),
    ],
)
def test_speeds_and_timeouts_that_are_not_numbers_are_refused(safety, call, quantity):
    fake = FakeStretchRobot(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(SafetyError, match="is not a number") as info:
        call(adapter)
    assert info.value.quantity == quantity and fake.motion_calls() == []


def test_nan_odometry_halts_and_raises_instead_of_reporting_the_drive_done(safety):
    # before the fix: rotate_by(0.2999) was sent, the translation skipped, and move_base_to returned
    fake = FakeStretchRobot(Q_START)
    fake.odom = [float("nan"), 0.0, 0.0]
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotStateError, match="base odometry x reads nan"):
        adapter.move_base_to((1.0, 0.5, 0.3), timeout=10.0)
    assert not [c for c in fake.calls if c.name in ("base.rotate_by", "base.translate_by")]
    assert_halted_not_shut_down(fake, adapter)


def test_odometry_turning_nan_mid_drive_halts_and_raises(safety):
    class HeadingLost(FakeStretchRobot):
        def push_command(self):
            super().push_command()
            if any(c.name == "base.rotate_by" for c in self.calls):
                self.odom[2] = float("nan")  # the IMU / wheel odometry fails after the first rotation

    fake = HeadingLost(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotStateError, match="base odometry theta reads nan"):
        adapter.move_base_to((1.0, 0.5, 0.3), timeout=10.0)
    assert not [c for c in fake.calls if c.name == "base.translate_by"]  # nothing sent after the loss
    assert adapter.stopped


def test_nan_joint_reading_halts_and_raises_instead_of_counting_as_arrived(safety):
    # before the fix: |nan - target| > tol is False, so a jammed lift reading NaN "arrived"
    fake = FakeStretchRobot(Q_START, stuck={"lift"})
    fake.lift.pos = float("nan")
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotStateError, match="joint_lift reads nan"):
        adapter.move_arm({"joint_lift": 0.5}, timeout=10.0)
    assert adapter.stopped and fake.session
    assert not [c for c in fake.calls if c.name == "lift.move_to"]  # no target, and no NaN sent by the halt


def test_joint_reading_turning_nan_mid_motion_halts_and_raises(safety):
    class PitchLost(FakeStretchRobot):
        def push_command(self):
            super().push_command()
            self.end_of_arm.motors["wrist_pitch"].pos = float("nan")  # the Dynamixel's reading fails

    fake = PitchLost(Q_START)
    adapter = make_adapter(fake, safety)
    with pytest.raises(RobotStateError, match="joint_wrist_pitch reads nan"):
        adapter.move_arm({"joint_wrist_pitch": -0.5}, timeout=10.0)
    assert adapter.stopped


@pytest.mark.parametrize("world_from_odom", [(float("nan"), 0.0, 0.0), (0.0, 0.0, float("inf")), ("0.5", 0.0, 0.0),
                                             (True, 0.0, 0.0), (0.0, 0.0)])  # fmt: skip
def test_world_from_odom_must_be_three_finite_numbers(safety, world_from_odom):
    with pytest.raises(ValueError, match="world_from_odom must be 3 finite numbers"):
        make_adapter(FakeStretchRobot(Q_START), safety, world_from_odom=world_from_odom)


@pytest.mark.parametrize(
    ("change", "fields"),
    [
        ({"open_aperture_m": 0.0}, "open_aperture_m and closed_aperture_m coincide"),  # was ZeroDivisionError
        ({"open_robotis": 0.0}, "open_robotis and closed_robotis coincide"),  # was ZeroDivisionError
        ({"open_robotis": float("nan")}, "open_robotis must be finite"),
    ],
)
def test_a_degenerate_gripper_calibration_is_a_value_error_naming_it(change, fields):
    # a sound calibration is the line through its points: closed (0.01 m, -20 pct), open
    # (0.11 m, 80 pct) is 1000 pct per m, so 0.06 m -> 30 pct (the rewritten formula, by hand)
    line = {"open_aperture_m": 0.11, "closed_aperture_m": 0.01, "open_robotis": 80.0, "closed_robotis": -20.0}
    assert gripper_pct_for_aperture(0.06, line) == pytest.approx(30.0)
    assert gripper_pct_for_aperture(0.01, line) == pytest.approx(-20.0)
    conversion = {**GRIPPER_PARAMS["gripper_conversion"], **change}
    with pytest.raises(ValueError, match=fields):
        gripper_pct_for_aperture(0.05, conversion)


@pytest.mark.parametrize(("field", "value"), [("prismatic", -0.005), ("revolute", float("nan")),
                                              ("base_position", float("inf")), ("gripper_pct", "5"), ("bearing", True)])  # fmt: skip
def test_stretch_tolerances_must_be_finite_and_not_negative(field, value):
    with pytest.raises(ValueError, match=f"StretchTolerances.{field} must be a finite number >= 0"):
        StretchTolerances(**{field: value})


def test_a_uint16_depth_reaches_observation_as_uint16_and_is_refused_by_name(stretch):
    intr = Intrinsics(300.0, 300.0, 15.5, 11.5, 32, 24)
    depth_mm = np.full((24, 32), 1500, np.uint16)  # a D435 image not yet scaled to metres
    adapter = StretchBodyAdapter(FakeStretchRobot(Q_GRASP), camera=lambda: (np.zeros((24, 32, 3), np.uint8), depth_mm, intr),
                                 kinematics=stretch)  # fmt: skip
    assert adapter.head_rgbd().depth.dtype == np.uint16  # not silently turned into 1500 "metres"
    with pytest.raises(CameraError, match="uint16"):
        observe_robots(adapter, KortexAnchorAdapter(base_cyclic=FakeBaseCyclic([10.0] * 7)), task="t",
                       T_world_anchor_base=np.eye(4))  # fmt: skip
