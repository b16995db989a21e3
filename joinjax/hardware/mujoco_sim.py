"""MuJoCo stand-ins for the two robots: the same calls as the hardware adapters, on a simulated
scene's model, so that a plan is executed end to end in simulation.

`MujocoComplement` moves the Stretch's joints of a ``(MjModel, MjData)`` along interpolated
paths (each joint at its commanded speed, the base as rotate / translate / rotate like the real
differential drive), setting ``qpos`` and running ``mj_kinematics`` at ``rate_hz`` steps per
simulated second; ``on_step(model, data)`` is called after every step (a viewer, a logger).
It is kinematic: no dynamics, no contacts; the gripper's open / closed state is recorded (the
Stretch model's fingers are frozen). Simulated time is ``sim_time``; a motion longer than its
timeout stops where it is at the timeout and raises `MotionTimeout`, as on the robot.
`MujocoAnchor` reads the Gen3's joints (read-only, as the hardware adapter).

The Stretch's joints are found by name, with whatever prefix the scene gave them (found by
looking for ``*joint_lift``; pass ``prefix`` when there are several). The base pose is read as
the world pose of the planar base joints (their body may sit at a planar offset in the world).
`MujocoComplement.from_world` / `MujocoAnchor.from_world` take a `joinjax.scene.World` (the
Stretch as ``complement/``, the Gen3 as ``anchor/``); the complement's head RGB-D is then the
scene's ray-cast camera at the current joint state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from joinjax.hardware._common import CAMERA_FRAME, ComplementAdapter, check_head_frame
from joinjax.hardware.base import (
    GEN3_JOINTS,
    STRETCH_JOINTS,
    CameraSource,
    HeadFrame,
    SafetyLimits,
    base_segments,
    compose_se2,
    wrap_angle,
)
from joinjax.hardware.errors import MotionTimeout, RobotStateError
from joinjax.hardware.kinova import wrap_to_ranges

__all__ = ["MujocoComplement", "MujocoAnchor", "find_prefix"]

GRASP_FRAME = "link_grasp_center"


def _joint_names(model: mujoco.MjModel) -> list[str]:
    return [model.joint(j).name for j in range(model.njnt)]


def find_prefix(model: mujoco.MjModel, names: Sequence[str], prefix: str | None = None) -> str:
    """The one prefix ``p`` for which every ``p + name`` is a joint of ``model`` (or check ``prefix``)."""
    joints = set(_joint_names(model))
    if prefix is not None:
        missing = [prefix + n for n in names if prefix + n not in joints]
        if missing:
            raise RobotStateError(f"the MuJoCo model has no joints {missing} (prefix {prefix!r})")
        return prefix
    anchor = names[-1]
    candidates = sorted({j[: -len(anchor)] for j in joints if j.endswith(anchor)})
    found = [p for p in candidates if all(p + n in joints for n in names)]
    if len(found) != 1:
        raise RobotStateError(
            f"cannot tell which joints of the MuJoCo model are {', '.join(names)}: prefixes found {found}; "
            "pass prefix= explicitly"
        )
    return found[0]


class MujocoComplement(ComplementAdapter):
    """`ComplementRobot` on a MuJoCo model holding the Stretch 3 (see the module docstring).

    Args:
        model, data: the scene's ``MjModel`` / ``MjData`` (``data`` is written).
        prefix: the Stretch joints' name prefix (found when ``None``).
        safety: limits every call is checked against (default `SafetyLimits.for_stretch`).
        camera: a head RGB-D source (rgb, depth m, Intrinsics); ``T_world_cam`` is read from the
            model's ``<prefix>camera_color_optical_frame`` site.
        rate_hz: interpolation steps per simulated second; speed_fraction: default speeds.
        on_step: called as ``on_step(model, data)`` after every step.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        prefix: str | None = None,
        safety: SafetyLimits | None = None,
        camera: CameraSource | None = None,
        rate_hz: float = 50.0,
        speed_fraction: float = 0.5,
        gripper_time: float = 0.5,
        on_step: Callable[[mujoco.MjModel, mujoco.MjData], Any] | None = None,
        log: Callable[[str], Any] | None = None,
    ):
        super().__init__(safety=safety, camera=camera, speed_fraction=speed_fraction, log=log)
        self.model, self.data = model, data
        self.prefix = find_prefix(model, STRETCH_JOINTS, prefix)
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.prefix + n) for n in STRETCH_JOINTS]
        self._qadr = np.array([model.jnt_qposadr[j] for j in jids])
        self._base_offset = self._planar_offset(model, jids[0], jids[:3])
        self.rate_hz = float(rate_hz)
        self.gripper_time = float(gripper_time)
        self.on_step = on_step
        self.sim_time = 0.0
        self.gripper_closed = False
        mujoco.mj_kinematics(model, data)

    @classmethod
    def from_world(cls, world: Any, **kwargs) -> MujocoComplement:
        """On a `joinjax.scene.World`: its ``model`` / ``data`` (moved in place: ``world.data``
        follows the executed motion) and, unless ``camera`` is given, its ray-cast head camera
        rendered at the adapter's current joint state (``world.render``)."""
        sim = cls(world.model, world.data, **kwargs)
        if sim.camera is None and hasattr(world, "render"):

            def camera():
                rgbd = world.render(sim.joint_state())
                return rgbd.rgb, rgbd.depth, rgbd.intrinsics

            sim.camera = camera
        return sim

    @staticmethod
    def _planar_offset(model, body_joint: int, base_joints: Sequence[int]) -> np.ndarray:
        body = int(model.jnt_bodyid[body_joint])
        if any(int(model.jnt_bodyid[j]) != body for j in base_joints) or int(model.body_parentid[body]) != 0:
            raise RobotStateError(
                "MujocoComplement needs base_x, base_y, base_yaw on one body that is a child of the world body"
            )
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.body_quat[body])
        if abs(R[8] - 1.0) > 1e-9:
            raise RobotStateError("MujocoComplement: the Stretch base body is tilted in the world (it must stand upright)")
        return np.array([model.body_pos[body][0], model.body_pos[body][1], math.atan2(R[3], R[0])])

    # ----------------------------------------------------------------- state
    def _q(self) -> np.ndarray:
        return np.asarray(self.data.qpos[self._qadr], dtype=np.float64).copy()

    def joint_state(self) -> np.ndarray:
        q = self._q()
        q[:3] = compose_se2(self._base_offset, q[:3])
        return q

    def _set(self, q_world: np.ndarray) -> None:
        q = np.asarray(q_world, dtype=np.float64).copy()
        # world base pose -> joint values: (x, y, yaw) = offset^-1 * pose
        ox, oy, oth = self._base_offset
        c, s = math.cos(oth), math.sin(oth)
        dx, dy = q[0] - ox, q[1] - oy
        q[0], q[1], q[2] = c * dx + s * dy, -s * dx + c * dy, q[2] - oth
        self.data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, self.data)

    def site_pose(self, name: str) -> np.ndarray:
        """``T_world_<site>`` (4x4) of a Stretch site (without prefix), e.g. ``"link_grasp_center"``."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, self.prefix + name)
        if sid < 0:
            raise RobotStateError(f"the MuJoCo model has no site {self.prefix + name!r}")
        T = np.eye(4)
        T[:3, :3] = np.asarray(self.data.site_xmat[sid]).reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[sid]
        return T

    def camera_pose(self, q=None) -> np.ndarray:
        if q is not None:
            self._set(q)
        return self.site_pose(CAMERA_FRAME)

    def head_rgbd(self) -> HeadFrame:
        if self.camera is None:
            raise RobotStateError("head_rgbd: this MujocoComplement has no camera source (pass camera=...)")
        rgb, depth, intrinsics = self.camera()
        return check_head_frame(rgb, depth, intrinsics, self.site_pose(CAMERA_FRAME))

    # ----------------------------------------------------------------- stepping
    def _run(self, motion: str, duration: float, timeout: float, at: Callable[[float], np.ndarray], target_errors):
        """Step ``at(t)`` for t in (0, min(duration, timeout)]; past the timeout: stop, `MotionTimeout`."""
        end = min(duration, timeout)
        n = max(1, math.ceil(end * self.rate_hz))
        for k in range(1, n + 1):
            t = end * k / n
            self._set(at(t))
            if self.on_step is not None:
                self.on_step(self.model, self.data)
        self.sim_time += end
        if duration > timeout:
            errors = target_errors()
            self.stop()
            raise MotionTimeout(
                f"{motion} needs {duration:.2f} s at the commanded speeds but its timeout is {timeout:.2f} s; "
                "stopped where it was at the timeout",
                motion=motion, timeout=timeout, errors=errors,
            )

    def _finite_state(self, motion: str) -> np.ndarray:
        """`joint_state`, or (after `stop`) a `RobotStateError` naming the joints whose ``qpos`` is
        not finite: a path from NaN is NaN, and the motion could not be told done from not done."""
        q = self.joint_state()
        bad = [name for name, v in zip(STRETCH_JOINTS, q) if not math.isfinite(v)]
        if bad:
            self.stop()
            raise RobotStateError(f"{motion}: the simulated {', '.join(bad)} qpos is not finite ({q.tolist()}); "
                                  "nothing was moved (the robot was stopped)")  # fmt: skip
        return q

    def _joint_motion(self, motion: str, targets: Mapping[str, float], speeds: Mapping[str, float], timeout: float):
        q0 = self._finite_state(motion)
        idx = [STRETCH_JOINTS.index(n) for n in targets]
        goal = np.array(list(targets.values()))
        v = np.array([speeds[n] for n in targets])
        delta = goal - q0[idx]
        duration = float(np.max(np.abs(delta) / v)) if len(idx) else 0.0

        def at(t):
            q = q0.copy()
            q[idx] = q0[idx] + np.sign(delta) * np.minimum(v * t, np.abs(delta))
            return q

        def errors():
            q = self.joint_state()
            return {n: float(q[i] - g) for n, i, g in zip(targets, idx, goal)}

        self._run(motion, duration, timeout, at, errors)

    # ----------------------------------------------------------------- motions
    def move_base_to(self, pose, *, timeout: float, linear_speed: float | None = None, angular_speed: float | None = None):
        goal = self.safety.check_base_pose(pose)
        v, w = self._base_speeds(linear_speed, angular_speed)
        timeout = self.safety.check_timeout(timeout, motion="move_base_to")
        self._require_active("move_base_to")
        q0 = self._finite_state("move_base_to")
        segments = base_segments(q0[:3], goal, position_tol=1e-6, heading_tol=1e-9)
        # piecewise path: (start pose, kind, amount, start time, duration)
        pieces, pose_k, t0 = [], q0[:3].copy(), 0.0
        for kind, amount in segments:
            dt = abs(amount) / (w if kind == "rotate" else v)
            pieces.append((pose_k.copy(), kind, amount, t0, dt))
            if kind == "rotate":
                pose_k[2] = pose_k[2] + amount
            else:
                pose_k[:2] += amount * np.array([math.cos(pose_k[2]), math.sin(pose_k[2])])
            t0 += dt
        duration = t0

        def at(t):
            q = q0.copy()
            for start, kind, amount, ts, dt in pieces:
                f = 1.0 if dt == 0 else min(max((t - ts) / dt, 0.0), 1.0)
                if t < ts:
                    break
                if kind == "rotate":
                    q[:3] = (start[0], start[1], start[2] + f * amount)
                else:
                    d = f * amount
                    q[:3] = (start[0] + d * math.cos(start[2]), start[1] + d * math.sin(start[2]), start[2])
            q[2] = float(wrap_angle(q[2]))
            return q

        def errors():
            q = self.joint_state()
            return {"base_position": float(np.hypot(*(q[:2] - goal[:2]))), "base_yaw": float(wrap_angle(q[2] - goal[2]))}

        self._run("move_base_to", duration, timeout, at, errors)
        if segments:  # land exactly on the goal (the interpolation's round-off)
            q = self.joint_state()
            q[:3] = goal
            self._set(q)

    def move_arm(self, joints, *, timeout: float, velocity: Mapping[str, float] | None = None):
        targets, speeds, timeout = self._checked_arm(joints, velocity, timeout)
        self._require_active("move_arm")
        self._joint_motion(f"move_arm ({', '.join(targets)})", targets, speeds, timeout)

    def point_head(self, pan: float, tilt: float, *, timeout: float, velocity: Mapping[str, float] | None = None):
        targets, speeds, timeout = self._checked_head(pan, tilt, velocity, timeout)
        self._require_active("point_head")
        self._joint_motion("point_head", targets, speeds, timeout)

    def _gripper(self, closed: bool, timeout: float | None, what: str):
        timeout = self.safety.check_timeout(5.0 if timeout is None else timeout, motion=what)
        self._require_active(what)
        q = self.joint_state()
        self._run(what, self.gripper_time, timeout, lambda t: q, lambda: {})
        self.gripper_closed = closed

    def open_gripper(self, *, timeout: float | None = None):
        self._gripper(False, timeout, "open_gripper")

    def close_gripper(self, *, timeout: float | None = None):
        self._gripper(True, timeout, "close_gripper")

    def _halt(self) -> None:
        pass  # kinematic: nothing moves between steps


class MujocoAnchor:
    """`AnchorRobot` on a MuJoCo model holding the Gen3 (joints ``<prefix>joint_1..7``), read-only."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, prefix: str | None = None):
        self.model, self.data = model, data
        self.prefix = find_prefix(model, GEN3_JOINTS, prefix)
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.prefix + n) for n in GEN3_JOINTS]
        self._qadr = np.array([model.jnt_qposadr[j] for j in jids])
        limited = model.jnt_limited[jids].astype(bool)
        self.lower = np.where(limited, model.jnt_range[jids, 0], -np.inf)
        self.upper = np.where(limited, model.jnt_range[jids, 1], np.inf)
        self.joint_names = GEN3_JOINTS

    @classmethod
    def from_world(cls, world: Any, **kwargs) -> MujocoAnchor:
        """On a `joinjax.scene.World` (its ``model`` / ``data``)."""
        return cls(world.model, world.data, **kwargs)

    def joint_angles(self) -> np.ndarray:
        return wrap_to_ranges(np.asarray(self.data.qpos[self._qadr], dtype=np.float64), self.lower, self.upper)
