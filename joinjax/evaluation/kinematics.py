"""Stretch kinematics on the C MuJoCo model (numpy): Jacobians at given q and a small DLS IK.

The evaluation needs a few hundred FK / Jacobian evaluations per trial at configurations the
planner did not produce (the baseline's grasps, the isotropic ablation's re-ranking); MuJoCo's
C functions do that without a JAX compilation. Frames as in `joinjax.grasp`: the complement's
base frame at the base pose (base joints = the virtual motion), Jacobians of
``link_grasp_center`` with world-aligned axes at the site, linear rows first, over the Phase-3
IK columns (base_x, lift, arm, wrist yaw, pitch, roll).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["StretchKinematics", "IK_COLUMNS", "rotation_vector"]

IK_COLUMNS = ("base_x", "joint_lift", "joint_arm", "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll")


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """log(R) as a rotation vector [3] (angle in [0, pi] times the unit axis), by MuJoCo's host
    quaternion maths (`mju_mat2Quat`, then `mju_quat2Vel` over a unit time); equal to scipy's
    ``Rotation.from_matrix(R).as_rotvec()`` (tested) at a tenth of its cost, which matters where
    it is called thousands of times a trial (the tracking error, this module's IK)."""
    quat, v = np.empty(4), np.empty(3)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R, dtype=np.float64).ravel())
    mujoco.mju_quat2Vel(v, quat, 1.0)
    return v


class StretchKinematics:
    """FK, Jacobian and IK of the standalone Stretch model (``robot.mj_model``)."""

    def __init__(self, robot, frame: str = "link_grasp_center"):
        self.robot = robot
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        self.site = self.model.site(frame).id
        self.cols = np.array([robot.joint_index(j) for j in IK_COLUMNS])
        self.dofs = np.array([self.model.jnt_dofadr[self.model.joint(j).id] for j in IK_COLUMNS])
        self.lower = np.asarray(robot.lower, np.float64).copy()
        self.upper = np.asarray(robot.upper, np.float64).copy()

    def fk_jacobian(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p[3], R[3, 3], J[6, 6]) of the frame at ``q`` over `IK_COLUMNS`."""
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, self.site)
        J = np.vstack([jp, jr])[:, self.dofs]
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy(), J

    def yoshikawa(self, q) -> float:
        """Isotropic manipulability w = sqrt(det(J J^T)) (Yoshikawa 1985) over `IK_COLUMNS`."""
        _, _, J = self.fk_jacobian(q)
        return float(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def ik(self, p_target, R_target, q0, *, base_x_limits=(-0.3, 0.3), iterations: int = 40, damping: float = 1e-2,
           rot_weight: float = 0.3, pos_tol: float = 5e-3, rot_tol: float = 5e-2) -> tuple[np.ndarray, bool, float, float]:  # fmt: skip
        """DLS IK of the frame in the base frame (base_y, base_yaw held at q0's): (q, converged, pos err, rot err).

            e = [p* - p; w log(R* R^T)],  dq = J^T (J J^T + (damping |e|^2 + 1e-9) I)^-1 e  (weighted rows)
        """
        lo, hi = self.lower.copy(), self.upper.copy()
        bx = self.robot.joint_index("base_x")
        lo[bx], hi[bx] = base_x_limits
        w = np.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
        q = np.clip(np.asarray(q0, np.float64).copy(), lo, hi)
        for _ in range(iterations):
            p, R, J = self.fk_jacobian(q)
            e = np.concatenate([p_target - p, rotation_vector(R_target @ R.T)])
            if np.linalg.norm(e[:3]) < pos_tol * 0.2 and np.linalg.norm(e[3:]) < rot_tol * 0.2:
                break
            e, Jw = e * w, J * w[:, None]
            lam = damping * float(e @ e) + 1e-9
            dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + lam * np.eye(6), e)
            q[self.cols] += dq
            q = np.clip(q, lo, hi)
        p, R, _ = self.fk_jacobian(q)
        pos_err = float(np.linalg.norm(p_target - p))
        rot_err = float(np.linalg.norm(rotation_vector(R_target @ R.T)))
        return q, (pos_err <= pos_tol) and (rot_err <= rot_tol), pos_err, rot_err

    def seed(self, p_target, R_target, q_nominal) -> np.ndarray:
        """An analytic IK seed (as `joinjax.grasp`'s seed 0): wrist yaw / pitch from the approach
        axis (the frame's x), roll from its finger axis, then lift / arm / base_x by one FK."""
        r = self.robot
        a, y = R_target[:, 0], R_target[:, 1]
        q = np.asarray(q_nominal, np.float64).copy()
        i = {n: r.joint_index(n) for n in ("base_x", "base_y", "base_yaw") + IK_COLUMNS[1:]}
        q[[i["base_x"], i["base_y"], i["base_yaw"]]] = 0.0
        yaw = math.atan2(a[0], -a[1])
        if yaw < self.lower[i["joint_wrist_yaw"]]:
            yaw += 2 * math.pi
        pitch = math.asin(float(np.clip(a[2], -1.0, 1.0)))
        q[i["joint_wrist_yaw"]], q[i["joint_wrist_pitch"]], q[i["joint_wrist_roll"]] = yaw, pitch, 0.0
        q[i["joint_lift"]], q[i["joint_arm"]] = 0.0, 0.0
        q = np.clip(q, self.lower, self.upper)
        _, R0, _ = self.fk_jacobian(q)
        # roll: the angle about a from the roll-0 finger axis to the target's
        y0 = R0[:, 1]
        q[i["joint_wrist_roll"]] = math.atan2(float(np.cross(y0, y) @ a), float(y0 @ y))
        q = np.clip(q, self.lower, self.upper)
        p, _, _ = self.fk_jacobian(q)
        d = np.asarray(p_target) - p
        q[i["joint_lift"]] += d[2]
        q[i["joint_arm"]] += -d[1]
        q[i["base_x"]] += d[0]
        return q
