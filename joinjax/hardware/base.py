"""The robot interfaces, the safety limits every adapter enforces, and stop-on-error.

Interfaces
----------
* `ComplementRobot`: the mobile manipulator that joins (the Stretch 3). Units are SI (m, rad,
  m/s, rad/s, s); joint names and the order of `joint_state` are those of
  ``load_robot("stretch3").joint_names``: base_x, base_y, base_yaw, joint_lift, joint_arm,
  joint_wrist_yaw, joint_wrist_pitch, joint_wrist_roll, joint_head_pan, joint_head_tilt.
  The base pose ``(x, y, theta)`` is in the WORLD frame of the planner; each adapter knows how its
  odometry relates to it (for a real robot the world frame is usually the odometry frame).
* `AnchorRobot`: the user's wheelchair-mounted arm (the Kinova Gen3). joinjax only READS it:
  ``joint_angles()`` in rad, order joint_1..joint_7; the anchor grasp follows by FK.

Safety
------
`SafetyLimits` holds the joint limits (from the robot model), velocity caps, a box the base must
stay in, and the longest any one motion may take. Its ``check_*`` methods raise `SafetyError`
naming the joint, the value and the limit; adapters call them before anything reaches the SDK.
`stop_on_error` (a context manager) and `stops_on_error` (a method decorator) call ``stop()`` (a
safe halt: joints held, grasp and SDK session kept) on ANY exception, KeyboardInterrupt
included, then re-raise it.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from joinjax.camera import Intrinsics
from joinjax.geometry import compose_planar, invert_planar, wrap_angle
from joinjax.hardware.errors import RobotStateError, SafetyError
from joinjax.robots import kinova_gen3, stretch3

__all__ = [
    "STRETCH_JOINTS",
    "ARM_JOINTS",
    "HEAD_JOINTS",
    "BASE_JOINTS",
    "GEN3_JOINTS",
    "HeadFrame",
    "CameraSource",
    "ComplementRobot",
    "AnchorRobot",
    "SafetyLimits",
    "stop_on_error",
    "stops_on_error",
    "wrap_angle",
    "compose_se2",
    "inverse_se2",
    "base_segments",
    "arm_targets",
]

#: the Stretch's joints (`joinjax.robots.stretch3.JOINTS`, the one list)
STRETCH_JOINTS = stretch3.JOINTS
BASE_JOINTS = stretch3.BASE_JOINTS
#: the joints `ComplementRobot.move_arm` moves, in the order a vector argument lists them
ARM_JOINTS = stretch3.ARM_JOINTS
HEAD_JOINTS = stretch3.HEAD_JOINTS
GEN3_JOINTS = kinova_gen3.JOINTS


class HeadFrame(NamedTuple):
    """One head RGB-D capture: ``rgb`` [H, W, 3] uint8, ``depth`` [H, W] z-depth in metres
    (registered to ``rgb``), the colour camera's `Intrinsics`, and ``T_world_cam`` (4x4, OpenCV
    optical frame) at the joint state of the capture."""

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    T_world_cam: np.ndarray


#: a pluggable camera: ``camera() -> (rgb [H, W, 3] uint8, depth [H, W] metres, Intrinsics)``
CameraSource = Callable[[], tuple[np.ndarray, np.ndarray, Intrinsics]]


@runtime_checkable
class ComplementRobot(Protocol):
    """The complement (Stretch 3). Every motion blocks until done, raises `MotionTimeout` (after
    stopping) when not done within ``timeout`` seconds, and `SafetyError` (before moving) when
    outside the limits. Speeds default to the adapter's safety caps times its default fraction."""

    def move_base_to(
        self, pose: Sequence[float], *, timeout: float, linear_speed: float | None = None,
        angular_speed: float | None = None,
    ) -> None:
        """Drive the base to ``pose = (x, y, theta)`` (world frame; m, m, rad)."""

    def move_arm(
        self, joints: Mapping[str, float] | Sequence[float], *, timeout: float,
        velocity: Mapping[str, float] | None = None,
    ) -> None:
        """Move some of lift / arm (m) and wrist yaw / pitch / roll (rad), by name, or all five
        as a vector in `ARM_JOINTS` order; ``joint_arm`` is the telescoping arm's total extension."""

    def open_gripper(self, *, timeout: float | None = None) -> None: ...

    def close_gripper(self, *, timeout: float | None = None) -> None: ...

    def point_head(
        self, pan: float, tilt: float, *, timeout: float, velocity: Mapping[str, float] | None = None
    ) -> None:
        """Head pan / tilt (rad)."""

    def joint_state(self) -> np.ndarray:
        """The 10 joint values in `STRETCH_JOINTS` order (base pose in the world frame)."""

    def head_rgbd(self) -> HeadFrame: ...

    def stop(self) -> None:
        """Halt every motion now, holding position and grasp and keeping the session (not a
        shutdown). Must not raise; safe to call more than once."""

    def hand_back(self) -> None:
        """End autonomous control: the operator teleoperates from here (the robot keeps its grasp)."""


@runtime_checkable
class AnchorRobot(Protocol):
    """The anchor (Kinova Gen3), read-only."""

    def joint_angles(self) -> np.ndarray:
        """The 7 joint angles (rad), joint_1..joint_7, wrapped into the model's joint ranges."""


# --------------------------------------------------------------------------- SE(2) helpers
def compose_se2(pose_a, pose_b) -> np.ndarray:
    """Pose of frame b given in frame a, composed with a's pose, heading wrapped (float64):
    `joinjax.geometry.compose_planar` with ``wrap=True``."""
    return compose_planar(np.asarray(pose_a, np.float64), np.asarray(pose_b, np.float64), wrap=True)


def inverse_se2(pose) -> np.ndarray:
    """The inverse planar pose, heading wrapped: compose_se2(pose, inverse_se2(pose)) = (0, 0, 0)
    (`joinjax.geometry.invert_planar`)."""
    return invert_planar(np.asarray(pose, np.float64), wrap=True)


def base_segments(
    start: Sequence[float], goal: Sequence[float], *, position_tol: float = 1e-3, heading_tol: float = 1e-3,
    bearing_tol: float = 0.0, allow_reverse: bool = True,
) -> list[tuple[str, float]]:
    """The motions a differential-drive base makes to go from ``start`` to ``goal`` (x, y, theta).

    Rotate to face the goal, translate, rotate to the goal heading:
    ``[("rotate", dtheta_1), ("translate", d), ("rotate", dtheta_2)]`` (rad, m; rotations wrapped
    into [-pi, pi)), leaving out motions smaller than the tolerances. When the goal lies straight
    ahead of (or, with ``allow_reverse``, straight behind) the start heading -- its sideways
    offset at most ``position_tol``, or its bearing within ``bearing_tol`` of the heading -- the
    first rotation is skipped and the translation (signed) is the projection on the heading.

    A non-finite ``start`` (an odometry reading) is a `RobotStateError`, a non-finite ``goal`` a
    `SafetyError` (quantity ``"base"``): NaN compares False with every tolerance, so it would
    read as "already there" and the motion would be skipped yet reported done.
    """
    x0, y0, th0 = _planar(start, "start")
    x1, y1, th1 = _planar(goal, "goal")
    for name, tol in (("position_tol", position_tol), ("heading_tol", heading_tol), ("bearing_tol", bearing_tol)):
        if not (isinstance(tol, (int, float, np.integer, np.floating)) and not isinstance(tol, bool) and tol >= 0):
            raise ValueError(f"base_segments: {name} must be a number >= 0 (m or rad), got {tol!r}")
    dx, dy = x1 - x0, y1 - y0
    dist = math.hypot(dx, dy)
    segments: list[tuple[str, float]] = []
    heading = th0
    if dist > position_tol:
        bearing = math.atan2(dy, dx)
        ahead = float(wrap_angle(bearing - th0))
        behind = float(wrap_angle(ahead + math.pi))
        # sideways error if we drove along the current heading: dist * |sin(angle off the heading)|
        in_line = abs(dist * math.sin(ahead)) <= position_tol
        if abs(ahead) < math.pi / 2 and (in_line or abs(ahead) <= bearing_tol):
            segments.append(("translate", dist * math.cos(ahead)))
        elif allow_reverse and abs(ahead) >= math.pi / 2 and (in_line or abs(behind) <= bearing_tol):
            segments.append(("translate", dist * math.cos(ahead)))  # negative: straight back
        else:
            segments.append(("rotate", ahead))
            segments.append(("translate", dist))
            heading = bearing
    final = float(wrap_angle(th1 - heading))
    if abs(final) > heading_tol:
        segments.append(("rotate", final))
    return segments


def _planar(pose, which: str) -> tuple[float, float, float]:
    """``pose`` (x, y, theta) as three finite floats for `base_segments`; ``which`` is ``"start"``
    (a reading: `RobotStateError`) or ``"goal"`` (a command: `SafetyError`)."""
    values = tuple(float(v) for v in pose)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        if which == "start":
            raise RobotStateError(
                f"base_segments: the start pose (the odometry reading) {values} is not 3 finite numbers (x, y, theta): "
                "the base motion cannot be computed or verified; check the odometry, then home the robot"
            )
        raise SafetyError(
            f"refused: base goal {values} must be 3 finite numbers (x, y, theta)", quantity="base", value=values
        )
    return values


def arm_targets(joints: Mapping[str, float] | Sequence[float]) -> dict[str, float]:
    """``move_arm``'s argument as ``{joint name: value}``: a mapping over `ARM_JOINTS` names, or
    a vector of all five in `ARM_JOINTS` order. Unknown names are a `KeyError` listing the valid ones.

    The values are passed on as given, NOT converted: `SafetyLimits.check_joint` refuses text,
    booleans and None (``"0.5"`` and ``True`` are not joint targets; converting them here first
    would parse them into a motion). Text or bytes in place of the whole argument is a `SafetyError`.
    """
    if isinstance(joints, Mapping):
        out = {}
        for name, value in joints.items():
            if name not in ARM_JOINTS:
                raise KeyError(f"move_arm: unknown joint {name!r}; valid joints: {', '.join(ARM_JOINTS)}")
            out[name] = value
        return out
    if isinstance(joints, (str, bytes)):
        raise SafetyError(
            f"refused: move_arm targets must be a mapping {{joint: number}} or {len(ARM_JOINTS)} numbers "
            f"({', '.join(ARM_JOINTS)}), got {joints!r:.60}", quantity="move_arm", value=None,
        )
    values = np.asarray(joints, dtype=object).reshape(-1)  # elements kept as given (a float array: floats)
    if values.shape != (len(ARM_JOINTS),):
        raise ValueError(
            f"move_arm: a vector must hold {len(ARM_JOINTS)} values ({', '.join(ARM_JOINTS)}), got {values.shape[0]}"
        )
    return dict(zip(ARM_JOINTS, values.tolist()))


# --------------------------------------------------------------------------- safety
@dataclass(frozen=True, eq=False)
class SafetyLimits:
    """Limits every command is checked against before it is sent.

    ``joint_names`` / ``lower`` / ``upper`` / ``units`` (``"m"`` or ``"rad"``): position limits
    (+-inf for unlimited joints such as the base); ``velocity_cap``: the largest speed a command
    may ask for, per joint (m/s or rad/s; the base's linear cap is base_x's, its angular cap
    base_yaw's); ``workspace``: ``(x_min, y_min, x_max, y_max)`` (m, world frame) the base must
    stay in (the box is convex, so a straight drive between two poses inside it stays inside);
    ``motion_timeout``: the longest any one motion may be allowed (s); ``tolerance``: slack on the
    position limits, for values that sit on a limit up to rounding.
    """

    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity_cap: np.ndarray
    units: tuple[str, ...]
    workspace: tuple[float, float, float, float] = (-3.0, -3.0, 3.0, 3.0)
    motion_timeout: float = 60.0
    tolerance: float = 1e-6
    robot_name: str = "robot"
    _index: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        n = len(self.joint_names)
        for name in ("lower", "upper", "velocity_cap"):
            arr = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(f"SafetyLimits.{name} must have {n} values (one per joint), got {arr.shape[0]}")
            object.__setattr__(self, name, arr)
        if len(self.units) != n:
            raise ValueError(f"SafetyLimits.units must have {n} entries, got {len(self.units)}")
        if np.any(~(self.velocity_cap > 0)):
            raise ValueError(f"SafetyLimits.velocity_cap must be > 0 for every joint, got {self.velocity_cap}")
        x0, y0, x1, y1 = (float(v) for v in self.workspace)
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"SafetyLimits.workspace must be (x_min, y_min, x_max, y_max) with min < max, got {self.workspace}")
        if not self.motion_timeout > 0:
            raise ValueError(f"SafetyLimits.motion_timeout must be > 0 s, got {self.motion_timeout}")
        object.__setattr__(self, "workspace", (x0, y0, x1, y1))
        object.__setattr__(self, "_index", {name: i for i, name in enumerate(self.joint_names)})

    @classmethod
    def from_robot(
        cls, robot, *, velocity_scale: float = 1.0, workspace=(-3.0, -3.0, 3.0, 3.0), motion_timeout: float = 60.0,
        velocity_cap: Mapping[str, float] | None = None,
    ) -> SafetyLimits:
        """Limits of a `joinjax.robots.Robot`: its joint limits, ``velocity_scale`` times its
        ``velocity_limit`` as caps (overridden per joint by ``velocity_cap``), and the given
        workspace / timeout. The default workspace is a 6 m square around the world origin:
        configure it to the room the robot is in."""
        import mujoco

        m = robot.mj_model
        units = tuple("m" if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE else "rad" for j in range(m.njnt))
        caps = np.asarray(robot.velocity_limit, dtype=np.float64) * float(velocity_scale)
        if velocity_cap:
            caps = caps.copy()
            for name, value in velocity_cap.items():
                caps[list(robot.joint_names).index(name)] = float(value)
        return cls(
            joint_names=tuple(robot.joint_names), lower=np.asarray(robot.lower), upper=np.asarray(robot.upper),
            velocity_cap=caps, units=units, workspace=tuple(workspace), motion_timeout=motion_timeout,
            robot_name=robot.name,
        )

    @classmethod
    def for_stretch(cls, **kwargs) -> SafetyLimits:
        """`from_robot` of ``load_robot("stretch3")``: its joint limits are the URDF's narrowed to
        stretch_body's (`joinjax.robots.stretch3.planner_limits`), so nothing the SDK would clip passes."""
        from joinjax.robots import load_robot

        return cls.from_robot(load_robot("stretch3"), **kwargs)

    def replace(self, **changes) -> SafetyLimits:
        return replace(self, **changes)

    # ----------------------------------------------------------------- lookups
    def index(self, name: str) -> int:
        if name not in self._index:
            raise KeyError(f"SafetyLimits of {self.robot_name!r} know no joint {name!r}; joints: {', '.join(self.joint_names)}")
        return self._index[name]

    def cap(self, name: str) -> float:
        return float(self.velocity_cap[self.index(name)])

    def unit(self, name: str) -> str:
        return self.units[self.index(name)]

    @property
    def linear_cap(self) -> float:
        """The base's linear speed cap (m/s): base_x's cap."""
        return self.cap("base_x")

    @property
    def angular_cap(self) -> float:
        """The base's angular speed cap (rad/s): base_yaw's cap."""
        return self.cap("base_yaw")

    # ----------------------------------------------------------------- checks
    def check_joint(self, name: str, value: float) -> float:
        """``value`` if within ``name``'s limits, else `SafetyError` naming joint, value and limit."""
        i = self.index(name)
        unit = self.units[i]
        value = _real(value, name)
        if not math.isfinite(value):
            raise SafetyError(f"refused: {name} target {value} is not a finite number", quantity=name, value=value)
        lo, hi = float(self.lower[i]), float(self.upper[i])
        if value < lo - self.tolerance:
            raise SafetyError(
                f"refused: {name} target {value:.4f} {unit} is below its lower limit {lo:.4f} {unit} "
                f"(the {self.robot_name} joint range is [{lo:.4f}, {hi:.4f}] {unit})",
                quantity=name, value=value, limit=lo,
            )
        if value > hi + self.tolerance:
            raise SafetyError(
                f"refused: {name} target {value:.4f} {unit} is above its upper limit {hi:.4f} {unit} "
                f"(the {self.robot_name} joint range is [{lo:.4f}, {hi:.4f}] {unit})",
                quantity=name, value=value, limit=hi,
            )
        return value

    def check_joints(self, targets: Mapping[str, float]) -> dict[str, float]:
        return {name: self.check_joint(name, value) for name, value in targets.items()}

    def check_velocity(self, name: str, speed: float) -> float:
        """``speed`` if in (0, cap], else `SafetyError`. ``name`` is a joint, or ``"base_linear"``
        / ``"base_angular"`` for the base."""
        if name == "base_linear":
            cap, unit = self.linear_cap, "m/s"
        elif name == "base_angular":
            cap, unit = self.angular_cap, "rad/s"
        else:
            cap, unit = self.cap(name), self.unit(name) + "/s"
        speed = _real(speed, name, what="speed")
        if not (math.isfinite(speed) and speed > 0):
            raise SafetyError(f"refused: {name} speed {speed} must be a finite number > 0", quantity=name, value=speed, limit=cap)
        if speed > cap * (1.0 + 1e-9):
            raise SafetyError(
                f"refused: {name} speed {speed:.4f} {unit} exceeds its cap {cap:.4f} {unit}",
                quantity=name, value=speed, limit=cap,
            )
        return speed

    def check_base_pose(self, pose: Sequence[float]) -> np.ndarray:
        """``pose`` (x, y, theta) if finite and (x, y) is inside the workspace box, else `SafetyError`."""
        if isinstance(pose, (str, bytes)) or any(isinstance(v, (str, bytes, bool)) for v in np.asarray(pose, dtype=object).reshape(-1)):
            raise SafetyError(f"refused: base pose must be 3 numbers (x, y, theta), got {pose!r:.120}", quantity="base", value=None)
        pose = np.asarray(pose, dtype=np.float64).reshape(-1)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise SafetyError(f"refused: base pose must be 3 finite numbers (x, y, theta), got {pose}", quantity="base", value=pose)
        x0, y0, x1, y1 = self.workspace
        for axis, value, lo, hi in (("x", pose[0], x0, x1), ("y", pose[1], y0, y1)):
            if not lo - self.tolerance <= value <= hi + self.tolerance:
                bound = lo if value < lo else hi
                raise SafetyError(
                    f"refused: base_{axis} = {value:.3f} m is outside the workspace [{lo:.3f}, {hi:.3f}] m "
                    f"(workspace box x in [{x0}, {x1}], y in [{y0}, {y1}] m, world frame)",
                    quantity=f"base_{axis}", value=float(value), limit=bound,
                )
        return pose

    def check_timeout(self, timeout: float, *, motion: str = "motion") -> float:
        """``timeout`` if a number in (0, motion_timeout], else `SafetyError` (text and booleans
        are refused: ``timeout=True`` is not 1 s)."""
        timeout = _real(timeout, motion, what="timeout", quantity="timeout")
        if not (math.isfinite(timeout) and timeout > 0):
            raise SafetyError(f"refused: {motion} needs a timeout > 0 s, got {timeout}", quantity="timeout", value=timeout)
        if timeout > self.motion_timeout:
            raise SafetyError(
                f"refused: {motion} would need a timeout of {timeout:.1f} s, more than the {self.motion_timeout:.1f} s "
                "any one motion may take (SafetyLimits.motion_timeout)",
                quantity="timeout", value=timeout, limit=self.motion_timeout,
            )
        return timeout


def _real(value, name: str, *, what: str = "target", quantity: str | None = None) -> float:
    """``value`` as a float, refusing strings, booleans and None (``"0.5"`` is not a joint target,
    ``True`` is not a speed or a timeout): a `SafetyError` naming ``name``'s ``what``, with
    ``quantity`` (default ``name``). Real numbers (Python, numpy, 0-d arrays) are converted."""
    if isinstance(value, (str, bytes, bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        if not (isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf"):
            raise SafetyError(
                f"refused: {name} {what} {value!r:.60} is not a number (give a float; text and booleans are not parsed)",
                quantity=quantity or name, value=None,
            )
    return float(value)


# --------------------------------------------------------------------------- stop on error
def _safe_stop(robot: Any, exc: BaseException | None = None, log: Callable[[str], Any] | None = None) -> None:
    """``robot.stop()``, never raising: a failure to stop is attached to ``exc`` as a note."""
    try:
        robot.stop()
    except Exception as stop_exc:  # noqa: BLE001 - the original exception must propagate
        message = f"robot.stop() failed while handling the error: {type(stop_exc).__name__}: {stop_exc}"
        if exc is not None:
            exc.add_note(message)
        if log is not None:
            log(message)


@contextlib.contextmanager
def stop_on_error(robot: Any, *, log: Callable[[str], Any] | None = None) -> Iterator[Any]:
    """Within the block, ANY exception (KeyboardInterrupt included) calls ``robot.stop()`` and is re-raised.

        with stop_on_error(complement):
            complement.move_base_to(pose, timeout=20.0)
    """
    try:
        yield robot
    except BaseException as exc:
        if log is not None:
            log(f"stopping the robot: {type(exc).__name__}: {exc}")
        _safe_stop(robot, exc, log)
        raise


def stops_on_error(method: Callable) -> Callable:
    """Method decorator: any exception inside ``method`` calls ``self.stop()`` and is re-raised."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except BaseException as exc:
            _safe_stop(self, exc)
            raise

    return wrapper
