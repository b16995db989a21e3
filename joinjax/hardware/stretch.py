"""`StretchBodyAdapter`: the complement interface over Hello Robot's ``stretch_body`` SDK.

``stretch_body`` (PyPI ``hello-robot-stretch-body``, the ``stretch`` extra of joinjax) is
imported only when an adapter is made without a robot object; it runs on the Stretch's own
computer. Units are stretch_body's: metres for the base, lift and arm, radians for the wrist and
head, and the gripper's unitless "pct" (-100 fully closed, 0 fingers just touching, about 178
fully open on an SG3).

Joint mapping (joinjax name -> stretch_body call / status):

    base_x, base_y, base_yaw  robot.base.translate_by(x_m, v_m) / rotate_by(x_r, v_r), relative
                              motions computed from the odometry status['base'] x, y, theta
                              (theta in [0, 2 pi) there; wrapped into [-pi, pi) here)
    joint_lift                robot.lift.move_to(x_m, v_m)             status['lift']['pos']
    joint_arm                 robot.arm.move_to(x_m, v_m)  (total telescoping extension)  status['arm']['pos']
    joint_wrist_yaw/pitch/roll robot.end_of_arm.move_to('wrist_yaw' | 'wrist_pitch' | 'wrist_roll', x_r, v_r)
                                                       status['end_of_arm'][name]['pos']
    gripper                   robot.end_of_arm.move_to('stretch_gripper', pct)   status[...]['pos_pct']
    joint_head_pan/tilt       robot.head.move_to('head_pan' | 'head_tilt', x_r, v_r)   status['head'][name]['pos']

The steppers (base, lift, arm) move at ``robot.push_command()``; the Dynamixels (wrist, gripper,
head) move at once. Each motion queues its commands, calls ``push_command()``, then waits: first
``robot.wait_command(timeout)``, then polling the status until every moved joint is within
tolerance of its target. Not there by the deadline: `MotionTimeout`, after ``stop()``.

What stretch_body silently ignores is checked here instead, before and while moving, as a
`RobotNotReady` naming the reason: a robot not started (``startup()``), not homed, its runstop
pressed (``status['pimu']['runstop_event']``), a joint in collision stop in the commanded
direction (the device's ``in_collision_stop``). Targets outside the SDK's range, which it would
clip, are refused by the safety limits (narrowed to the live robot's ``soft_motion_limits``);
non-finite targets are refused too. A non-finite status reading (odometry, a joint position) of a
commanded motion halts the robot and raises `RobotStateError` naming it: NaN fails every
comparison, so it would pass as "within tolerance" and an unverified motion as done.

Stopping: ``stop()`` (used on every error) is a safe halt: base velocity zero, lift / arm /
wrist / head commanded to where they are, gripper left as commanded (a grasp stays squeezed),
the session kept; ``resume()`` allows motions again. ``shutdown()`` ends the session with
``robot.stop()``, which also ends the SDK's threads and (by ``disable_torque_on_stop``) relaxes
the gripper, wrist yaw and head: the grasp may drop. An adapter that made its own robot shuts it
down in ``close()`` (or at the end of a ``with`` block); one given a robot leaves that to its caller.

Gripper: "open" is the opening the Phase-3 gripper model assumes (``GraspConfig.open_width``,
0.10 m), converted to pct by the SDK's own calibration (`gripper_pct_for_aperture`: the device's
``gripper_conversion``), at most its full opening (`gripper_max_open_pct`).

World frame: the planner's world frame is the odometry frame unless ``world_from_odom`` (the
odometry frame's planar pose in the world) says otherwise.

Head RGB-D: a pluggable ``camera`` callable returning ``(rgb [H, W, 3] uint8, depth [H, W] in
metres registered to rgb, Intrinsics)``; `RealSenseCamera` is one for the head D435i (it needs
``pyrealsense2``, imported when it is made). ``T_world_cam`` comes from joinjax's Stretch model
(``camera_color_optical_frame``) at the joint state of the capture.
"""

from __future__ import annotations

import dataclasses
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
from joinjax.hardware.errors import MissingSDKError, MotionTimeout, RobotNotReady, RobotStateError
from joinjax.robots.stretch3 import SDK_DEVICES, SE3_TEMPLATE_PARAMS

__all__ = [
    "StretchBodyAdapter",
    "StretchTolerances",
    "RealSenseCamera",
    "import_stretch_body",
    "gripper_pct_for_aperture",
    "gripper_max_open_pct",
    "sdk_soft_limits",
    "sdk_gripper_params",
    "missing_status",
    "joint_state_from_status",
]

INSTALL_STRETCH = (
    "pip install 'joinjax[stretch]' (Hello Robot's hello-robot-stretch-body SDK) on the Stretch's computer"
)
#: joinjax joint -> stretch_body end_of_arm / head joint name
EOA_NAMES = {"joint_wrist_yaw": "wrist_yaw", "joint_wrist_pitch": "wrist_pitch", "joint_wrist_roll": "wrist_roll"}
HEAD_NAMES = {"joint_head_pan": "head_pan", "joint_head_tilt": "head_tilt"}
GRIPPER = "stretch_gripper"
#: what a started robot's status must hold (an unstarted Robot() has empty head / end_of_arm dicts)
STARTED_KEYS = {"end_of_arm": (*EOA_NAMES.values(), GRIPPER), "head": tuple(HEAD_NAMES.values())}


def import_stretch_body():
    """``stretch_body.robot`` or a `MissingSDKError` saying how to install it."""
    try:
        import stretch_body.robot as robot_module
    except ImportError as exc:
        raise MissingSDKError(
            f"StretchBodyAdapter needs stretch_body, which is not installed ({exc}); {INSTALL_STRETCH}"
        ) from exc
    return robot_module


# --------------------------------------------------------------------------- gripper pct
def gripper_pct_for_aperture(aperture_m: float, conversion: Mapping) -> float:
    """stretch_body's gripper pct for an opening of ``aperture_m`` (its ``GripperConversion``,
    linear between the calibrated closed and open points):

        pct = closed_robotis + (aperture - closed_aperture_m) (open_robotis - closed_robotis)
                               / (open_aperture_m - closed_aperture_m)

    A calibration whose values are not finite, or whose open and closed points coincide (in
    metres or in pct: no line through them), is a `ValueError` naming the fields.
    """
    c = {k: float(conversion[k]) for k in ("open_aperture_m", "closed_aperture_m", "open_robotis", "closed_robotis")}
    bad = [k for k, v in c.items() if not math.isfinite(v)]
    if bad:
        raise ValueError(f"gripper_conversion {', '.join(bad)} must be finite, got {c}: check the gripper's calibration")
    d_aperture = c["open_aperture_m"] - c["closed_aperture_m"]
    d_pct = c["open_robotis"] - c["closed_robotis"]
    if d_aperture == 0 or d_pct == 0:
        which = "open_aperture_m and closed_aperture_m" if d_aperture == 0 else "open_robotis and closed_robotis"
        raise ValueError(
            f"gripper_conversion {which} coincide ({c}): the calibration's open and closed points must differ "
            "to convert an opening to pct; recalibrate the gripper, or pass gripper_open= (pct) explicitly"
        )
    return c["closed_robotis"] + (float(aperture_m) - c["closed_aperture_m"]) * d_pct / d_aperture


def gripper_max_open_pct(device: Mapping) -> float:
    """The SDK's fully open pct (``StretchGripper.pct_max_open``) from the device's ``range_t`` /
    ``zero_t``: pct = 100 range_t[1] / (zero_t - range_t[0]) - 100 (about 177.6 on an SG3)."""
    lo, hi = (float(t) for t in device["range_t"])
    return 100.0 * hi / (float(device["zero_t"]) - lo) - 100.0


# --------------------------------------------------------------------------- reading the SDK
def _device(robot, joint: str):
    """The stretch_body device of a joinjax joint (``lift``, ``arm``, an end_of_arm / head motor)."""
    if joint == "joint_lift":
        return robot.lift
    if joint == "joint_arm":
        return robot.arm
    if joint in EOA_NAMES:
        return robot.end_of_arm.get_joint(EOA_NAMES[joint])
    if joint == GRIPPER:
        return robot.end_of_arm.get_joint(GRIPPER)
    return robot.head.get_joint(HEAD_NAMES[joint])


def sdk_soft_limits(robot) -> dict[str, tuple[float, float]]:
    """``{joint: (lower, upper)}``: each device's ``soft_motion_limits['current']`` (what
    stretch_body clips a target to: its hard range, narrowed by user and collision limits), for
    the devices that have them. Works on an unstarted ``Robot()`` (the devices exist)."""
    out = {}
    for joint in SDK_DEVICES:
        limits = getattr(_device(robot, joint), "soft_motion_limits", None)
        current = (limits or {}).get("current", (None, None))
        if None not in current:
            out[joint] = (float(current[0]), float(current[1]))
    return out


def sdk_gripper_params(robot) -> Mapping:
    """The gripper device's params (``range_t``, ``zero_t``, ``gripper_conversion``), or the SE3
    template's where the robot object has none."""
    params = getattr(_device(robot, GRIPPER), "params", None)
    return params if params is not None and "gripper_conversion" in params else SE3_TEMPLATE_PARAMS[GRIPPER]


def missing_status(status: Mapping) -> list[str]:
    """The ``part.joint`` entries a started robot's status has and this one lacks (an unstarted
    ``Robot()`` has empty ``head`` and ``end_of_arm`` dicts)."""
    return [f"{part}.{k}" for part, keys in STARTED_KEYS.items() for k in keys if k not in (status.get(part) or {})]


def _not_started(missing: list[str]) -> RobotNotReady:
    return RobotNotReady(
        f"the Stretch is not started (its status has no {', '.join(missing)}): call robot.startup() "
        "before making the adapter, or pass robot=None and the adapter starts it",
        reason="not started",
    )


def joint_state_from_status(status: Mapping, world_from_odom: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The 10 joints in joinjax order from a stretch_body status: the odometry pose mapped to
    the world (theta wrapped into [-pi, pi)), lift, arm, wrist yaw / pitch / roll, head pan / tilt.
    `RobotNotReady` ("not started") when the wrist or head entries are missing."""
    missing = missing_status(status)
    if missing:
        raise _not_started(missing)
    base = status["base"]
    pose = compose_se2(world_from_odom, (base["x"], base["y"], base["theta"]))
    eoa, head = status["end_of_arm"], status["head"]
    values = [
        *pose,
        status["lift"]["pos"], status["arm"]["pos"],
        eoa["wrist_yaw"]["pos"], eoa["wrist_pitch"]["pos"], eoa["wrist_roll"]["pos"],
        head["head_pan"]["pos"], head["head_tilt"]["pos"],
    ]  # fmt: skip
    return np.asarray(values, dtype=np.float64)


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

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            real = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
            if not (real and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"StretchTolerances.{f.name} must be a finite number >= 0 (m, rad or pct), got {value!r}: "
                    "a NaN or negative tolerance makes every motion count as done, or none"
                )


def _planar_calibration(pose, field: str) -> np.ndarray:
    """``pose`` (x, y, theta; m, m, rad) as 3 finite float64, else a `ValueError` naming ``field``
    (text and booleans are not parsed: a calibration is numbers)."""
    values = np.asarray(pose, dtype=object).reshape(-1)
    numbers = all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) for v in values)
    if not (numbers and values.size == 3 and all(math.isfinite(v) for v in values)):
        raise ValueError(
            f"{field} must be 3 finite numbers (x, y, theta in m, m, rad: the odometry frame's pose in the world), "
            f"got {pose!r:.80}"
        )
    return values.astype(np.float64)


def _finite_reading(name: str, value) -> float:
    """``value`` (a status reading of ``name``) as a float, or `RobotStateError` when not finite:
    NaN compares False with every tolerance, so a motion would count as done without happening."""
    value = float(value)
    if not math.isfinite(value):
        raise RobotStateError(
            f"the Stretch's {name} reads {value}: a motion cannot be verified against it, so nothing more is sent "
            "(the robot was halted); check the sensor / driver, then home the robot"
        )
    return value


class StretchBodyAdapter(ComplementAdapter):
    """`ComplementRobot` over ``stretch_body.robot.Robot``.

    Args:
        robot: a started ``stretch_body.robot.Robot`` (or a test double of one); ``None`` makes
            one and calls ``startup()`` (importing stretch_body here, not before); the adapter
            then owns it and ``close()`` shuts it down.
        safety: limits every call is checked against (default: the Stretch 3 model's joint
            limits, already narrowed to the SDK's, and velocity caps, `SafetyLimits.for_stretch`);
            narrowed further to the live robot's ``soft_motion_limits['current']`` where it has them.
        camera: head RGB-D source (see the module docstring); needed only by `head_rgbd`.
        world_from_odom: (x, y, theta) of the odometry frame in the planner's world frame.
        speed_fraction: default commanded speed as a fraction of the caps.
        open_width: the gripper opening (m) `open_gripper` goes to (default: the Phase-3 gripper
            model's, ``GraspConfig.open_width``); converted to pct by the robot's calibration.
        gripper_open / gripper_closed: explicit pct for open / closed (``gripper_open`` overrides
            ``open_width``).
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
        open_width: float | None = None,
        gripper_open: float | None = None,
        gripper_closed: float = -100.0,
        poll_interval: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], Any] = time.sleep,
        log: Callable[[str], Any] | None = None,
        kinematics=None,
    ):
        super().__init__(safety=safety, camera=camera, speed_fraction=speed_fraction, log=log, kinematics=kinematics)
        self._owns_robot = robot is None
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
        self.robot = robot
        self.world_from_odom = _planar_calibration(world_from_odom, "world_from_odom")
        self.tol = tolerances
        self.poll_interval = float(poll_interval)
        self._clock, self._sleep = clock, sleep
        self._require_started()
        self._require_homed()
        self.safety = self._narrowed_to_sdk(self.safety)
        gripper_params = sdk_gripper_params(self.robot)
        self.gripper_max_pct = gripper_max_open_pct(gripper_params)
        if gripper_open is None:
            if open_width is None:
                from joinjax.grasp import GraspConfig

                open_width = GraspConfig().open_width
            gripper_open = gripper_pct_for_aperture(open_width, gripper_params["gripper_conversion"])
        if not -100.0 <= gripper_closed < gripper_open <= self.gripper_max_pct + 1e-9:
            raise ValueError(
                f"gripper pct must satisfy -100 <= closed < open <= {self.gripper_max_pct:.1f} (the SDK's full "
                f"opening), got closed {gripper_closed}, open {gripper_open:.1f}"
                + (f" (from open_width {open_width} m)" if open_width is not None else "")
            )
        self.gripper_open_pct = float(gripper_open)
        self.gripper_closed_pct = float(gripper_closed)

    # ----------------------------------------------------------------- SDK state
    def _device(self, joint: str):
        return _device(self.robot, joint)

    def _narrowed_to_sdk(self, safety: SafetyLimits) -> SafetyLimits:
        """``safety`` with each joint's range intersected with `sdk_soft_limits` (what the SDK clips to)."""
        lower, upper = safety.lower.copy(), safety.upper.copy()
        for joint, (lo, hi) in sdk_soft_limits(self.robot).items():
            i = safety.index(joint)
            lower[i], upper[i] = max(lower[i], lo), min(upper[i], hi)
            if not lower[i] < upper[i]:
                raise RobotStateError(
                    f"{joint}: the safety range and the SDK's soft motion limits [{lo:.4f}, {hi:.4f}] do not overlap"
                )
        return safety.replace(lower=lower, upper=upper)

    def _require_started(self) -> None:
        missing = missing_status(self._status())
        if missing:
            raise _not_started(missing)

    def _require_homed(self) -> None:
        homed = getattr(self.robot, "is_homed", None)
        if homed is not None and not homed():
            raise RobotNotReady("the Stretch is not homed: run stretch_robot_home.py first", reason="not homed")

    def _check_ready(self, what: str, targets: Mapping[str, float] | None = None) -> None:
        """`RobotNotReady` when the SDK would ignore ``what``: runstop pressed, or a joint of
        ``targets`` in collision stop in the direction of its target (homing: `_require_homed`)."""
        s = self._status()
        if (s.get("pimu") or {}).get("runstop_event"):
            raise RobotNotReady(
                f"{what}: the runstop is pressed (status['pimu']['runstop_event']); release it (then resume() if the motion was under way)",
                reason="runstop",
            )
        try:
            current = {joint: self._joint_value(joint, s) for joint in targets or {}}
        except RobotStateError:
            self.stop()  # a non-finite reading: what the joint does cannot be known; halt
            raise
        blocked = []
        for joint, target in (targets or {}).items():
            stop = getattr(self._device(joint), "in_collision_stop", None) or {}
            err = target - current[joint]
            if (err > 0 and stop.get("pos")) or (err < 0 and stop.get("neg")):
                blocked.append(joint)
        if blocked:
            raise RobotNotReady(
                f"{what}: stretch_body's collision manager blocks {', '.join(blocked)} in the commanded direction "
                "(collision stop); move the robot clear by teleoperation",
                reason="collision stop", joints=tuple(blocked),
            )

    # ----------------------------------------------------------------- status
    def _status(self) -> dict:
        return self.robot.get_status()

    def odometry_pose(self) -> np.ndarray:
        """(x, y, theta) of the base in the odometry frame (stretch_body status['base']; theta
        wrapped into [-pi, pi)). A non-finite value is a `RobotStateError` naming it."""
        base = self._status()["base"]
        x, y, theta = (_finite_reading(f"base odometry {k}", base[k]) for k in ("x", "y", "theta"))
        return np.array([x, y, float(wrap_angle(theta))])

    def joint_state(self) -> np.ndarray:
        """The 10 joints in joinjax order (`joint_state_from_status`)."""
        return joint_state_from_status(self._status(), self.world_from_odom)

    def _joint_value(self, name: str, status: dict | None = None) -> float:
        """The status reading of joint ``name`` (m, rad, or pct for the gripper); a non-finite
        reading is a `RobotStateError` naming the joint (see `_finite_reading`)."""
        s = status or self._status()
        if name == "joint_lift":
            value = s["lift"]["pos"]
        elif name == "joint_arm":
            value = s["arm"]["pos"]
        elif name in EOA_NAMES:
            value = s["end_of_arm"][EOA_NAMES[name]]["pos"]
        elif name == GRIPPER:
            value = s["end_of_arm"][GRIPPER]["pos_pct"]
        else:
            value = s["head"][HEAD_NAMES[name]]["pos"]
        return _finite_reading(name, value)

    # ----------------------------------------------------------------- waiting
    def _wait(
        self, motion: str, deadline: float, timeout: float, remaining: Callable[[], dict[str, float]],
        targets: Mapping[str, float] | None = None,
    ) -> None:
        """Block until ``remaining()`` (errors beyond tolerance) is empty, or raise `MotionTimeout`;
        `RobotNotReady` as soon as the runstop or a collision stop of a moved joint shows."""
        wait_command = getattr(self.robot, "wait_command", None)
        if wait_command is not None:
            wait_command(timeout=max(deadline - self._clock(), 0.1))  # stretch_body needs > 0.1 s
        while True:
            errors = remaining()
            if not errors:
                return
            self._check_ready(motion, {k: v for k, v in (targets or {}).items() if k in errors})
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
        self._require_homed()
        self._check_ready("move_base_to")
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
        what = f"move_arm ({', '.join(targets)})"
        self._require_homed()
        self._check_ready(what, targets)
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
            self._wait(what, deadline, timeout, self._joint_errors(targets), targets)

    def point_head(self, pan: float, tilt: float, *, timeout: float, velocity: Mapping[str, float] | None = None):
        """head.move_to('head_pan', pan), head.move_to('head_tilt', tilt) (rad)."""
        targets, speeds, timeout = self._checked_head(pan, tilt, velocity, timeout)
        self._require_active("point_head")
        self._require_homed()
        self._check_ready("point_head", targets)
        deadline = self._clock() + timeout
        with stop_on_error(self):
            for name, target in targets.items():
                self.robot.head.move_to(HEAD_NAMES[name], target, v_r=speeds[name])
            self.robot.push_command()
            self._wait("point_head", deadline, timeout, self._joint_errors(targets), targets)

    def _gripper(self, pct: float, check_reached: bool, timeout: float | None, what: str):
        timeout = self.safety.check_timeout(5.0 if timeout is None else timeout, motion=what)
        self._require_active(what)
        self._require_homed()
        self._check_ready(what, {GRIPPER: pct})
        deadline = self._clock() + timeout
        with stop_on_error(self):
            self.robot.end_of_arm.move_to(GRIPPER, pct)
            self.robot.push_command()

            def remaining():
                if not check_reached:
                    return {}
                err = self._joint_value(GRIPPER) - pct
                return {GRIPPER: err} if abs(err) > self.tol.gripper_pct else {}

            self._wait(what, deadline, timeout, remaining, {GRIPPER: pct})

    def open_gripper(self, *, timeout: float | None = None):
        """end_of_arm.move_to('stretch_gripper', gripper_open pct); waits until open."""
        self._gripper(self.gripper_open_pct, True, timeout, "open_gripper")

    def close_gripper(self, *, timeout: float | None = None):
        """end_of_arm.move_to('stretch_gripper', gripper_closed pct); a grasp stalls before the
        setpoint, so this waits for the SDK's motion to end (wait_command), not for the setpoint."""
        self._gripper(self.gripper_closed_pct, False, timeout, "close_gripper")

    # ----------------------------------------------------------------- stopping
    def _halt(self) -> None:
        """Safe halt, the session kept: base velocity zero; lift and arm (at push_command) and the
        wrist and head Dynamixels (at once) commanded to where they are, holding torque. The
        gripper keeps its command: re-commanding its position would slacken a grasp. Each command
        is tried even when an earlier one fails; the failures are raised together at the end."""
        failures: list[str] = []

        def attempt(what: str, command: Callable[[], Any]) -> None:
            try:
                command()
            except Exception as exc:  # noqa: BLE001 - halt as much of the robot as still answers
                failures.append(f"{what}: {type(exc).__name__}: {exc}")

        try:
            s = self._status()
        except Exception as exc:  # noqa: BLE001
            s = None
            failures.append(f"get_status: {type(exc).__name__}: {exc}")
        attempt("base.set_velocity", lambda: self.robot.base.set_velocity(0.0, 0.0))
        if s is not None:
            # a joint whose reading is not finite is not re-commanded (no NaN is sent): a failure
            attempt("lift.move_to", lambda: self.robot.lift.move_to(self._joint_value("joint_lift", s)))
            attempt("arm.move_to", lambda: self.robot.arm.move_to(self._joint_value("joint_arm", s)))
            for joint, name in EOA_NAMES.items():
                attempt(f"end_of_arm.move_to({name})", lambda j=joint, n=name: self.robot.end_of_arm.move_to(n, self._joint_value(j, s)))
            for joint, name in HEAD_NAMES.items():
                attempt(f"head.move_to({name})", lambda j=joint, n=name: self.robot.head.move_to(n, self._joint_value(j, s)))
        attempt("push_command", self.robot.push_command)
        if failures:
            raise RobotStateError("the halt was incomplete: " + "; ".join(failures))

    def _shutdown(self) -> None:
        self.robot.stop()

    def close(self) -> None:
        """Shut down the robot this adapter made (``robot=None``); a robot passed in is left running."""
        if self._owns_robot:
            self.shutdown()

    def __enter__(self) -> StretchBodyAdapter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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

