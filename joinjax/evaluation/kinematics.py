"""A complement's kinematics on the C MuJoCo model (numpy): Jacobians at given q and a small DLS IK.

The evaluation needs a few hundred FK / Jacobian evaluations per trial at configurations the
planner did not produce (the baseline's grasps, the isotropic ablation's re-ranking); MuJoCo's
C functions do that without a JAX compilation. Frames as in `joinjax.grasp`: the complement's
base frame at the base pose (base joints = the virtual motion), Jacobians of the tool frame
(`RobotSpec.tool_frame`) with world-aligned axes at the site, linear rows first, over the
Phase-3 IK columns (`ik_columns`: the spec's ``virtual_joints`` then its ``arm_joints``;
Stretch: base_x, lift, arm, wrist yaw, pitch, roll; TIAGo: torso, arm 1-7).

IK seeds: the spec's closed form where it has one (``RobotSpec.host_ik_seed``: the Stretch's
wrist, `joinjax.robots.stretch3.host_wrist_seed`), else damped least squares from several
generic seeds (`joinjax.robots.ik.spread_seeds`), the best of them kept (`RobotKinematics.solve`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["RobotKinematics", "ik_columns", "rotation_vector"]

_I6 = np.eye(6)  # read-only: scaled (a new array) wherever it is used
_I6.setflags(write=False)


def ik_columns(spec) -> tuple[str, ...]:
    """The joints of Phase 3's grasp IK: ``spec.virtual_joints`` then ``spec.arm_joints``."""
    return tuple(spec.virtual_joints) + tuple(spec.arm_joints)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """log(R) as a rotation vector [3] (angle in [0, pi] times the unit axis), by MuJoCo's host
    quaternion maths (`mju_mat2Quat`, then `mju_quat2Vel` over a unit time); equal to scipy's
    ``Rotation.from_matrix(R).as_rotvec()`` (tested) at a tenth of its cost, which matters where
    it is called thousands of times a trial (the tracking error, this module's IK)."""
    quat, v = np.empty(4), np.empty(3)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R, dtype=np.float64).ravel())
    mujoco.mju_quat2Vel(v, quat, 1.0)
    return v


class RobotKinematics:
    """FK, Jacobian and IK of a standalone complement model (``robot.mj_model``) over `ik_columns`."""

    def __init__(self, robot, frame: str | None = None, *, n_seeds: int = 4):
        self.robot = robot
        spec = robot.spec
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        self.site = self.model.site(frame or spec.tool_frame).id
        self.columns = ik_columns(spec)
        self.cols = np.array([robot.joint_index(j) for j in self.columns])
        self.dofs = np.array([self.model.jnt_dofadr[self.model.joint(j).id] for j in self.columns])
        self.lower = np.asarray(robot.lower, np.float64).copy()
        self.upper = np.asarray(robot.upper, np.float64).copy()
        #: the tie-break joint of the re-ranking (`RobotSpec.grasp_roll_joint`; None: the first tied)
        self.roll_idx = None if spec.grasp_roll_joint is None else robot.joint_index(spec.grasp_roll_joint)
        #: the IK's columns that translate the tool without turning it (virtual base joints and
        #: prismatic arm joints), for the pre-grasp room of the baseline
        self.prismatic_columns = tuple(j for j in self.columns if j in spec.virtual_joints
                                       or int(self.model.jnt_type[self.model.joint(j).id]) == int(mujoco.mjtJoint.mjJNT_SLIDE))  # fmt: skip
        self.n_seeds = int(n_seeds)
        self._seed = None if spec.host_ik_seed is None else spec.host_ik_seed(self)

    def fk_jacobian(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p[3], R[3, 3], J[6, n]) of the frame at ``q`` over the IK columns."""
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, self.site)
        J = np.vstack([jp, jr])[:, self.dofs]
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy(), J

    def yoshikawa(self, q) -> float:
        """Isotropic manipulability w = sqrt(det(J J^T)) (Yoshikawa 1985) over the IK columns."""
        _, _, J = self.fk_jacobian(q)
        return float(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def _limits(self, virtual_limits):
        lo, hi = self.lower.copy(), self.upper.copy()
        spec = self.robot.spec
        for j, (a, b) in zip(spec.virtual_joints, spec.virtual_limits if virtual_limits is None else virtual_limits):
            i = self.robot.joint_index(j)
            lo[i], hi[i] = a, b
        return lo, hi

    def ik(self, p_target, R_target, q0, *, virtual_limits=None, iterations: int = 40, damping: float = 1e-2,
           rot_weight: float = 0.3, pos_tol: float = 5e-3, rot_tol: float = 5e-2) -> tuple[np.ndarray, bool, float, float]:  # fmt: skip
        """DLS IK of the frame in the base frame (the base joints other than the virtual ones held
        at q0's; the virtual ones within ``virtual_limits``, default the spec's): (q, converged,
        pos err, rot err).

            e = [p* - p; w log(R* R^T)],  dq = J^T (J J^T + (damping |e|^2 + 1e-9) I)^-1 e  (weighted rows)
        """
        lo, hi = self._limits(virtual_limits)
        w = np.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
        q = np.clip(np.asarray(q0, np.float64).copy(), lo, hi)
        for _ in range(iterations):
            p, R, J = self.fk_jacobian(q)
            e = np.concatenate([p_target - p, rotation_vector(R_target @ R.T)])
            if np.linalg.norm(e[:3]) < pos_tol * 0.2 and np.linalg.norm(e[3:]) < rot_tol * 0.2:
                break
            e, Jw = e * w, J * w[:, None]
            lam = damping * float(e @ e) + 1e-9
            dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + lam * _I6, e)
            q[self.cols] += dq
            q = np.clip(q, lo, hi)
        p, R, _ = self.fk_jacobian(q)
        pos_err = float(np.linalg.norm(p_target - p))
        rot_err = float(np.linalg.norm(rotation_vector(R_target @ R.T)))
        return q, (pos_err <= pos_tol) and (rot_err <= rot_tol), pos_err, rot_err

    def seeds(self, p_target, R_target, q_nominal) -> np.ndarray:
        """[S, nq] IK seeds, the base at the origin of its frame: the spec's closed form (one seed)
        where it has one, else ``q_nominal`` and `joinjax.robots.ik.spread_seeds` over the IK
        columns (``n_seeds`` in all)."""
        if self._seed is not None:
            return self._seed(p_target, R_target, q_nominal)[None]
        import jax

        from joinjax.robots.ik import spread_seeds

        q0 = np.asarray(q_nominal, np.float64).copy()
        q0[list(self.robot.base_idx)] = 0.0
        with jax.enable_x64(True):
            out = np.asarray(spread_seeds(q0, self.cols, self.lower, self.upper, self.n_seeds), np.float64)
        return out

    def seed(self, p_target, R_target, q_nominal) -> np.ndarray:
        """The first of `seeds` (the closed form where the spec has one)."""
        return self.seeds(p_target, R_target, q_nominal)[0]

    def solve(self, p_target, R_target, q_nominal, **ik_options) -> tuple[np.ndarray, bool, float, float]:
        """`ik` from every one of `seeds`; the first converged, else the one of least
        ``pos_err + 0.3 rot_err`` (the result of `ik`)."""
        best = None
        for q0 in self.seeds(p_target, R_target, q_nominal):
            out = self.ik(p_target, R_target, q0, **ik_options)
            if out[1]:
                return out
            if best is None or out[2] + 0.3 * out[3] < best[2] + 0.3 * best[3]:
                best = out
        return best
