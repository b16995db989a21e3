"""`StretchBodyAdapter`: the complement interface over Hello Robot's ``stretch_body`` SDK.

``stretch_body`` (PyPI ``hello-robot-stretch-body``, the ``stretch`` extra of joinjax) is
imported only when an adapter is made without a robot object; it runs on the Stretch's own
computer. Units are stretch_body's: metres for the base, lift and arm, radians for the wrist and
head, and the gripper's unitless "pct" (about -100 closed to +50 open).

Joint mapping (joinjax name -> stretch_body call / status):

    base_x, base_y, base_yaw  robot.base.translate_by(x_m, v_m) / rotate_by(x_r, v_r), relative
                              motions computed from the odometry status['base'] x, y, theta
    joint_lift                robot.lift.move_to(x_m, v_m)             status['lift']['pos']
    joint_arm                 robot.arm.move_to(x_m, v_m)  (total telescoping extension)  status['arm']['pos']
    joint_wrist_yaw/pitch/roll robot.end_of_arm.move_to('wrist_yaw' | 'wrist_pitch' | 'wrist_roll', x_r, v_r)
                                                       status['end_of_arm'][name]['pos']
    gripper                   robot.end_of_arm.move_to('stretch_gripper', pct)
    joint_head_pan/tilt       robot.head.move_to('head_pan' | 'head_tilt', x_r, v_r)   status['head'][name]['pos']

Each motion queues its commands, calls ``robot.push_command()``, then waits: first
``robot.wait_command(timeout)`` when the SDK has it, then polling the status until every moved
joint is within tolerance of its target. Not there by the deadline: `MotionTimeout`, after
``stop()``. ``stop()`` calls ``robot.stop()``, stretch_body's documented way to halt: it also ends
the SDK's threads and (by its ``disable_torque_on_stop`` parameter) relaxes the Dynamixel joints,
so the gripper may let go; the adapter refuses motions afterwards.

World frame: the planner's world frame is the odometry frame unless ``world_from_odom`` (the
odometry frame's planar pose in the world) says otherwise.

Head RGB-D: a pluggable ``camera`` callable returning ``(rgb [H, W, 3] uint8, depth [H, W] in
metres registered to rgb, Intrinsics)``; `RealSenseCamera` is one for the head D435i (it needs
``pyrealsense2``, imported when it is made). ``T_world_cam`` comes from joinjax's Stretch model
(``camera_color_optical_frame``) at the joint state of the capture.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from joinjax.camera import Intrinsics
from joinjax.hardware._common import ComplementAdapter
from joinjax.hardware.base import (
    CameraSource,
    SafetyLimits,
    base_segments,
    compose_se2,
    inverse_se2,
    stop_on_error,
    wrap_angle,
)
from joinjax.hardware.errors import MissingSDKError, MotionTimeout, RobotStateError

__all__ = ["StretchBodyAdapter", "StretchTolerances", "RealSenseCamera", "import_stretch_body"]

INSTALL_STRETCH = (
    "pip install 'joinjax[stretch]' (Hello Robot's hello-robot-stretch-body SDK) on the Stretch's computer"
)
#: joinjax joint -> stretch_body end_of_arm / head joint name
EOA_NAMES = {"joint_wrist_yaw": "wrist_yaw", "joint_wrist_pitch": "wrist_pitch", "joint_wrist_roll": "wrist_roll"}
HEAD_NAMES = {"joint_head_pan": "head_pan", "joint_head_tilt": "head_tilt"}
GRIPPER = "stretch_gripper"


def import_stretch_body():
    """``stretch_body.robot`` or a `MissingSDKError` saying how to install it."""
    try:
        import stretch_body.robot as robot_module
    except ImportError as exc:
        raise MissingSDKError(
            f"StretchBodyAdapter needs stretch_body, which is not installed ({exc}); {INSTALL_STRETCH}"
        ) from exc
    return robot_module


@dataclass(frozen=True)
class StretchTolerances:
    """When a motion counts as done: base position (m) and heading (rad) against the expected
    odometry; prismatic joints (m); revolute joints (rad); gripper opening (pct). ``bearing``
    (rad): a goal within this angle of the current heading is reached by driving straight;
    ``min_translation`` (m) / ``min_rotation`` (rad): smaller base motions are not made."""

    min_translation: float = 0.002
    min_rotation: float = 0.005
    base_position: float = 0.02
    base_heading: float = 0.03
    bearing: float = 0.03
    prismatic: float = 0.005
    revolute: float = 0.03
    gripper_pct: float = 5.0


class StretchBodyAdapter(ComplementAdapter):
    """`ComplementRobot` over ``stretch_body.robot.Robot``.

    Args:
        robot: a started ``stretch_body.robot.Robot`` (or a test double of one); ``None`` makes
            one and calls ``startup()`` (importing stretch_body here, not before).
        safety: limits every call is checked against (default: the Stretch 3 model's joint
            limits and velocity caps, `SafetyLimits.for_stretch`).
        camera: head RGB-D source (see the module docstring); needed only by `head_rgbd`.
        world_from_odom: (x, y, theta) of the odometry frame in the planner's world frame.
        speed_fraction: default commanded speed as a fraction of the caps.
        gripper_open / gripper_closed: stretch_body gripper pct for open / closed.
        clock, sleep: time source and sleeper (tests pass fakes); poll_interval (s).
    """

    def __init__(
        self,
        robot: Any = None,
        *,
        safety: SafetyLimits | None = None,
        camera: CameraSource | None = None,
        world_from_odom: Sequence[float] = (0.0, 0.0, 0.0),
        tolerances: StretchTolerances = StretchTolerances(),
        speed_fraction: float = 0.5,
        gripper_open: float = 50.0,
        gripper_closed: float = -100.0,
        poll_interval: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], Any] = time.sleep,
        log: Callable[[str], Any] | None = None,
        kinematics=None,
    ):
        super().__init__(safety=safety, camera=camera, speed_fraction=speed_fraction, log=log, kinematics=kinematics)
        if not -100.0 <= gripper_closed < gripper_open <= 100.0:
            raise ValueError(f"gripper pct must satisfy -100 <= closed < open <= 100, got {gripper_closed}, {gripper_open}")
        if robot is None:
            robot = import_stretch_body().Robot()
            if not robot.startup():
                raise RobotStateError(
                    "stretch_body could not start the robot: is another process (the ROS driver, a teleop "
                    "tool) holding it, and is it powered and its runstop released?"
                )
        for attr in ("base", "lift", "arm", "end_of_arm", "head", "push_command", "get_status", "stop"):
            if not hasattr(robot, attr):
                raise TypeError(f"robot object {type(robot).__name__} has no {attr!r}: not a stretch_body Robot")
        homed = getattr(robot, "is_homed", None) or getattr(robot, "is_calibrated", None)
        if homed is not None and not homed():
            raise RobotStateError("the Stretch is not homed: run stretch_robot_home.py first")
        self.robot = robot
        self.world_from_odom = np.asarray(world_from_odom, dtype=np.float64).reshape(3)
        self.tol = tolerances
        self.gripper_open_pct = float(gripper_open)
        self.gripper_closed_pct = float(gripper_closed)
        self.poll_interval = float(poll_interval)
        self._clock, self._sleep = clock, sleep

    # ----------------------------------------------------------------- status
    def _status(self) -> dict:
        return self.robot.get_status()

    def odometry_pose(self) -> np.ndarray:
        """(x, y, theta) of the base in the odometry frame (stretch_body status['base'])."""
        base = self._status()["base"]
        return np.array([float(base["x"]), float(base["y"]), float(base["theta"])])

    def joint_state(self) -> np.ndarray:
        """The 10 joints in joinjax order: odometry pose mapped to the world, then lift, arm, wrist, head."""
        s = self._status()
        base = s["base"]
        pose = compose_se2(self.world_from_odom, (base["x"], base["y"], base["theta"]))
        eoa, head = s["end_of_arm"], s["head"]
        values = [
            *pose,
            s["lift"]["pos"], s["arm"]["pos"],
            eoa["wrist_yaw"]["pos"], eoa["wrist_pitch"]["pos"], eoa["wrist_roll"]["pos"],
            head["head_pan"]["pos"], head["head_tilt"]["pos"],
        ]  # fmt: skip
        return np.asarray(values, dtype=np.float64)

    def _joint_value(self, name: str, status: dict | None = None) -> float:
        s = status or self._status()
        if name == "joint_lift":
            return float(s["lift"]["pos"])
        if name == "joint_arm":
            return float(s["arm"]["pos"])
        if name in EOA_NAMES:
            return float(s["end_of_arm"][EOA_NAMES[name]]["pos"])
        return float(s["head"][HEAD_NAMES[name]]["pos"])

    # ----------------------------------------------------------------- waiting
    def _wait(self, motion: str, deadline: float, timeout: float, remaining: Callable[[], dict[str, float]]) -> None:
        """Block until ``remaining()`` (errors beyond tolerance) is empty, or raise `MotionTimeout`."""
        wait_command = getattr(self.robot, "wait_command", None)
        if wait_command is not None:
            wait_command(timeout=max(deadline - self._clock(), 0.1))  # stretch_body needs > 0.1 s
        while True:
            errors = remaining()
            if not errors:
                return
            if self._clock() >= deadline:
                detail = ", ".join(f"{k} off by {v:+.4f}" for k, v in errors.items())
                raise MotionTimeout(
                    f"{motion} did not finish within its {timeout:.1f} s timeout ({detail}); the robot was stopped",
                    motion=motion, timeout=timeout, errors=errors,
                )
            self._sleep(self.poll_interval)

    def _joint_errors(self, targets: Mapping[str, float]) -> Callable[[], dict[str, float]]:
        def remaining():
            s = self._status()
            out = {}
            for name, target in targets.items():
                tol = self.tol.prismatic if name in ("joint_lift", "joint_arm") else self.tol.revolute
                err = self._joint_value(name, s) - target
                if abs(err) > tol:
                    out[name] = err
            return out

        return remaining

    # ----------------------------------------------------------------- motions
    def move_base_to(self, pose, *, timeout: float, linear_speed: float | None = None, angular_speed: float | None = None):
        """Drive to the world pose (x, y, theta): rotate_by / translate_by from the current odometry."""
        goal = self.safety.check_base_pose(pose)
        v, w = self._base_speeds(linear_speed, angular_speed)
        timeout = self.safety.check_timeout(timeout, motion="move_base_to")
        self._require_active("move_base_to")
        goal_odom = compose_se2(inverse_se2(self.world_from_odom), goal)
        deadline = self._clock() + timeout
        with stop_on_error(self):
            segments = base_segments(
                self.odometry_pose(), goal_odom, position_tol=self.tol.min_translation,
                heading_tol=self.tol.min_rotation, bearing_tol=self.tol.bearing,
            )
            for kind, amount in segments:
                start = self.odometry_pose()
                if kind == "rotate":
                    self.robot.base.rotate_by(amount, v_r=w)
                    expected = (start[0], start[1], float(wrap_angle(start[2] + amount)))
                else:
                    self.robot.base.translate_by(amount, v_m=v)
                    expected = (start[0] + amount * math.cos(start[2]), start[1] + amount * math.sin(start[2]), start[2])
                self.robot.push_command()
                self._wait(f"move_base_to ({kind} {amount:+.4f})", deadline, timeout, self._base_errors(kind, expected))

    def _base_errors(self, kind: str, expected) -> Callable[[], dict[str, float]]:
        def remaining():
            x, y, th = self.odometry_pose()
            out = {}
            if kind == "translate":
                err = math.hypot(x - expected[0], y - expected[1])
                if err > self.tol.base_position:
                    out["base_position"] = err
            else:
                err = float(wrap_angle(th - expected[2]))
                if abs(err) > self.tol.base_heading:
                    out["base_yaw"] = err
            return out

        return remaining

    def move_arm(self, joints, *, timeout: float, velocity: Mapping[str, float] | None = None):
        """lift.move_to, arm.move_to, end_of_arm.move_to(wrist ...) for the joints given, one push_command."""
        targets, speeds, timeout = self._checked_arm(joints, velocity, timeout)
        self._require_active("move_arm")
        deadline = self._clock() + timeout
        with stop_on_error(self):
            for name, target in targets.items():
                if name == "joint_lift":
                    self.robot.lift.move_to(target, v_m=speeds[name])
                elif name == "joint_arm":
                    self.robot.arm.move_to(target, v_m=speeds[name])
                else:
                    self.robot.end_of_arm.move_to(EOA_NAMES[name], target, v_r=speeds[name])
            self.robot.push_command()
            self._wait(f"move_arm ({', '.join(targets)})", deadline, timeout, self._joint_errors(targets))

    def point_head(self, pan: float, tilt: float, *, timeout: float, velocity: Mapping[str, float] | None = None):
        """head.move_to('head_pan', pan), head.move_to('head_tilt', tilt) (rad)."""
        targets, speeds, timeout = self._checked_head(pan, tilt, velocity, timeout)
        self._require_active("point_head")
        deadline = self._clock() + timeout
        with stop_on_error(self):
            for name, target in targets.items():
                self.robot.head.move_to(HEAD_NAMES[name], target, v_r=speeds[name])
            self.robot.push_command()
            self._wait("point_head", deadline, timeout, self._joint_errors(targets))

    def _gripper(self, pct: float, check_reached: bool, timeout: float | None, what: str):
        timeout = self.safety.check_timeout(5.0 if timeout is None else timeout, motion=what)
        self._require_active(what)
        deadline = self._clock() + timeout
        with stop_on_error(self):
            self.robot.end_of_arm.move_to(GRIPPER, pct)
            self.robot.push_command()

            def remaining():
                if not check_reached:
                    return {}
                err = float(self._status()["end_of_arm"][GRIPPER]["pos_pct"]) - pct
                return {"gripper_pct": err} if abs(err) > self.tol.gripper_pct else {}

            self._wait(what, deadline, timeout, remaining)

    def open_gripper(self, *, timeout: float | None = None):
        """end_of_arm.move_to('stretch_gripper', gripper_open pct); waits until open."""
        self._gripper(self.gripper_open_pct, True, timeout, "open_gripper")

    def close_gripper(self, *, timeout: float | None = None):
        """end_of_arm.move_to('stretch_gripper', gripper_closed pct); a grasp stalls before the
        setpoint, so this waits for the SDK's motion to end (wait_command), not for the setpoint."""
        self._gripper(self.gripper_closed_pct, False, timeout, "close_gripper")

    def _halt(self) -> None:
        self.robot.stop()


# --------------------------------------------------------------------------- RealSense
class RealSenseCamera:
    """A camera source for the Stretch head's RealSense D435i through ``pyrealsense2``.

    Streams colour (rgb8) and depth (z16) at ``width`` x ``height``, aligns depth to colour, and
    returns ``(rgb uint8 [H, W, 3], depth metres [H, W], Intrinsics of the colour stream)``. The
    images are the sensor's own (not rotated upright), matching ``camera_color_optical_frame``.
    ``pyrealsense2`` is imported here; `MissingSDKError` says how to install it.
    """

    def __init__(self, width: int = 640, height: int = 480, fps: int = 15, *, warmup_frames: int = 15):
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            raise MissingSDKError(
                f"RealSenseCamera needs pyrealsense2, which is not installed ({exc}): pip install pyrealsense2 "
                "(stretch_body's own install brings it on the robot)"
            ) from exc
        self._rs = rs
        self._pipeline = rs.pipeline()
        config = rs.config()
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        profile = self._pipeline.start(config)
        self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        for _ in range(warmup_frames):  # auto-exposure settles over the first frames
            self._pipeline.wait_for_frames()

    def __call__(self) -> tuple[np.ndarray, np.ndarray, Intrinsics]:
        frames = self._align.process(self._pipeline.wait_for_frames())
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not color or not depth:
            raise RobotStateError("RealSenseCamera: the camera returned no colour or depth frame")
        intr = color.profile.as_video_stream_profile().get_intrinsics()
        intrinsics = Intrinsics(float(intr.fx), float(intr.fy), float(intr.ppx), float(intr.ppy), int(intr.width), int(intr.height))
        rgb = np.asanyarray(color.get_data()).copy()
        depth_m = np.asanyarray(depth.get_data()).astype(np.float64) * self._depth_scale
        return rgb, depth_m, intrinsics

    def close(self) -> None:
        self._pipeline.stop()

