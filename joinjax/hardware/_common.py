"""What the complement adapters share: safety checks of each call, default speeds, the stopped /
shut-down / handed-back state, and the head camera pose by FK.

Two ways to stop: `ComplementAdapter.stop` is a safe HALT (every joint holds where it is, the
grasp is kept, the SDK session stays open; `resume` allows motions again), used on every error;
`ComplementAdapter.shutdown` ends the SDK session for good (for the Stretch: ``Robot.stop()``,
which relaxes the gripper, wrist yaw and head)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from joinjax.hardware.base import ARM_JOINTS, CameraSource, HeadFrame, SafetyLimits, arm_targets
from joinjax.hardware.errors import RobotStateError

CAMERA_FRAME = "camera_color_optical_frame"


class ComplementAdapter:
    """Base of the `ComplementRobot` adapters: subclasses implement the ``_do_*`` motions and
    ``_halt``; the public methods check every request against ``safety`` first."""

    def __init__(
        self, *, safety: SafetyLimits | None, camera: CameraSource | None, speed_fraction: float,
        log: Callable[[str], Any] | None, kinematics=None,
    ):
        if not 0 < speed_fraction <= 1:
            raise ValueError(f"speed_fraction must be in (0, 1] (a fraction of the safety caps), got {speed_fraction}")
        self.safety = safety if safety is not None else SafetyLimits.for_stretch()
        self.camera = camera
        self.speed_fraction = float(speed_fraction)
        self.log = log or (lambda message: None)
        self._kinematics = kinematics
        self.stopped = False
        self.shut_down = False
        self.handed_back = False

    # ----------------------------------------------------------------- state
    def _require_active(self, what: str) -> None:
        if self.shut_down:
            raise RobotStateError(f"{what} refused: the robot's SDK session was shut down; start a new one to move it")
        if self.stopped:
            raise RobotStateError(
                f"{what} refused: the robot was stopped (halted, torque held); call resume() once it is safe to move again"
            )
        if self.handed_back:
            raise RobotStateError(f"{what} refused: control was handed back to the operator")

    def stop(self) -> None:
        """Halt every motion now, holding position and grasp, keeping the SDK session (a safe
        halt, not a shutdown). Motions are refused until `resume`. Never raises (failures are
        logged); a second call while stopped does nothing."""
        if self.stopped:
            return
        self.stopped = True
        try:
            self._halt()
        except Exception as exc:  # noqa: BLE001 - stop() is called while handling other errors
            self.log(f"stop failed: {type(exc).__name__}: {exc}")

    def resume(self) -> None:
        """Allow motions again after `stop` (the session was kept). Not after `shutdown`."""
        if self.shut_down:
            raise RobotStateError("resume refused: the robot's SDK session was shut down; start a new one")
        self.stopped = False

    def shutdown(self) -> None:
        """Halt, then end the SDK session (threads, ports; the SDK may relax some joints). The
        adapter refuses everything afterwards. Never raises; safe to call more than once."""
        if self.shut_down:
            return
        self.stop()
        self.shut_down = True
        try:
            self._shutdown()
        except Exception as exc:  # noqa: BLE001
            self.log(f"shutdown failed: {type(exc).__name__}: {exc}")

    def _halt(self) -> None:  # pragma: no cover - subclasses implement
        raise NotImplementedError

    def _shutdown(self) -> None:
        """End the SDK session; nothing to do unless the subclass holds one."""

    def hand_back(self) -> None:
        """End autonomous control; the robot keeps its pose and grasp for the operator's teleoperation."""
        self.handed_back = True

    # ----------------------------------------------------------------- checks
    def _joint_speeds(self, names: Sequence[str], velocity: Mapping[str, float] | None) -> dict[str, float]:
        velocity = dict(velocity or {})
        unknown = set(velocity) - set(names)
        if unknown:
            raise KeyError(f"velocity given for joints that are not moved: {sorted(unknown)}")
        return {
            name: self.safety.check_velocity(name, velocity.get(name, self.speed_fraction * self.safety.cap(name)))
            for name in names
        }

    def _base_speeds(self, linear: float | None, angular: float | None) -> tuple[float, float]:
        v = self.safety.check_velocity("base_linear", linear if linear is not None else self.speed_fraction * self.safety.linear_cap)
        w = self.safety.check_velocity(
            "base_angular", angular if angular is not None else self.speed_fraction * self.safety.angular_cap
        )
        return v, w

    def _checked_arm(self, joints, velocity, timeout) -> tuple[dict, dict, float]:
        targets = self.safety.check_joints(arm_targets(joints))
        if not targets:
            raise ValueError(f"move_arm: no joint given; joints: {', '.join(ARM_JOINTS)}")
        speeds = self._joint_speeds(list(targets), velocity)
        return targets, speeds, self.safety.check_timeout(timeout, motion="move_arm")

    def _checked_head(self, pan, tilt, velocity, timeout) -> tuple[dict, dict, float]:
        targets = self.safety.check_joints({"joint_head_pan": pan, "joint_head_tilt": tilt})
        speeds = self._joint_speeds(list(targets), velocity)
        return targets, speeds, self.safety.check_timeout(timeout, motion="point_head")

    # ----------------------------------------------------------------- camera
    @property
    def kinematics(self):
        if self._kinematics is None:
            from joinjax.robots import load_robot

            self._kinematics = load_robot("stretch3")
        return self._kinematics

    def camera_pose(self, q: Sequence[float] | None = None) -> np.ndarray:
        """``T_world_cam`` (4x4) of the head colour camera's optical frame at ``q`` (default: now)."""
        q = self.joint_state() if q is None else np.asarray(q, dtype=np.float64)
        p, R = self.kinematics.fk(q, CAMERA_FRAME)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = np.asarray(R, dtype=np.float64), np.asarray(p, dtype=np.float64)
        return T

    def head_rgbd(self) -> HeadFrame:
        """One capture of the pluggable camera source, with the camera pose at the current joint state."""
        if self.camera is None:
            raise RobotStateError(
                "head_rgbd: no camera source; pass camera=<callable returning (rgb, depth_m, Intrinsics)>, "
                "e.g. joinjax.hardware.stretch.RealSenseCamera() on the robot"
            )
        q = self.joint_state()
        rgb, depth, intrinsics = self.camera()
        return check_head_frame(rgb, depth, intrinsics, self.camera_pose(q))

    def joint_state(self) -> np.ndarray:  # pragma: no cover - subclasses implement
        raise NotImplementedError


def check_head_frame(rgb, depth, intrinsics, T_world_cam) -> HeadFrame:
    """A `HeadFrame` with its shapes checked against the intrinsics. The images keep their dtype:
    `joinjax.observation.Observation` checks it (a uint16 depth in mm is refused there by name;
    converting it to float here first would hide it as a depth in metres a thousand times too far)."""
    rgb, depth = np.asarray(rgb), np.asarray(depth)
    shape = (intrinsics.height, intrinsics.width)
    if rgb.shape != shape + (3,) or depth.shape != shape:
        raise ValueError(
            f"camera source: rgb {rgb.shape} and depth {depth.shape} must be {shape + (3,)} and {shape} "
            f"(the {intrinsics.width}x{intrinsics.height} intrinsics; depth registered to rgb, in metres)"
        )
    return HeadFrame(rgb, depth, intrinsics, np.asarray(T_world_cam, dtype=np.float64))
