"""The reference's own gripper: the SG3's boxes from the MJCF, its finger pivots from the URDF.

The simplified SG3 of Phase 3 is the palm box and the two finger boxes of the MJCF
(``col_gripper``, ``col_finger_left``, ``col_finger_right``), in link_grasp_center coordinates,
with the fingers opened: the MJCF freezes them closed, so each finger box is turned about its
finger joint (origin and axis of ``joint_gripper_finger_left`` / ``_right`` in the official
URDF, read by Pinocchio) by the angle alpha that puts its inner face's crossing of the grasp
frame's y axis at +-open_width / 2. With n0 the inner face's normal (pointing at the grasp
axis) and o = n . c + h_k its plane n . p = o, turning by alpha about the unit axis u through
the pivot p0 gives

    n(alpha) = cos(alpha) n0 + sin(alpha) (u x n0) + (1 - cos(alpha)) (u . n0) u
    o(alpha) = n(alpha) . p0 + n0 . (c0 - p0) + h_k

and the crossing y* = o / n_y = +-w/2 is  n(alpha) . (p0 - y* e_y) + n0 . (c0 - p0) + h_k = 0,
i.e. A cos(alpha) + B sin(alpha) = C, solved in closed form (the root of least |alpha|), not by
the planner's bisection. Points between the fingers are the object, not a collision: inside
both inner faces, between the palm's front face and the fingertips along x and within the
fingers' height along z (the definitions of `joinjax.grasp.GripperModel`'s docstring).

Box poses are read through MuJoCo's kinematics (geom and site frames at qpos0), not from the
MJCF's quaternions by hand. Shared with the planner: the MJCF and URDF files, the geom and
joint names above, the frame name, ``open_width`` and ``collision_margin`` (its settings).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from joinjax._optional import require

PALM, FINGERS = "col_gripper", ("col_finger_left", "col_finger_right")
FINGER_JOINTS = ("joint_gripper_finger_left", "joint_gripper_finger_right")
GRASP_SITE = "link_grasp_center"


def stretch_urdf_path() -> Path:
    """The official SE3 URDF the MJCF was generated from (``hello-robot-stretch-urdf``)."""
    from joinjax.robots import stretch3

    pkg = require("stretch_urdf", needed_for="joinjax.reference's gripper (the URDF's finger joints)", extra="reference")
    return Path(pkg.__file__).parent / stretch3.URDF


def _rotate(u, alpha) -> np.ndarray:
    """Rotation by ``alpha`` about the unit axis ``u`` (Rodrigues)."""
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + np.sin(alpha) * K + (1.0 - np.cos(alpha)) * (K @ K)


def _inner_face(c, R, half):
    """(k, n, o): the face of box (c, R, half) whose normal points most at the grasp frame's x
    axis (toward -sign(c_y) e_y), its inward normal n and plane offset o (n . p = o)."""
    toward = np.array([0.0, -np.sign(c[1]), 0.0])
    k = int(np.argmax(np.abs(R.T @ toward)))
    n = R[:, k] * np.sign(R[:, k] @ toward)
    return k, n, float(n @ c + half[k])


def _opening_angle(c0, R0, half, pivot, u, y_star) -> float:
    """The alpha of the module docstring: A cos(alpha) + B sin(alpha) = C, least |alpha|."""
    k, n0, _ = _inner_face(c0, R0, half)
    v = pivot - y_star * np.array([0.0, 1.0, 0.0])
    un, uv = float(u @ n0), float(u @ v)
    A, B = float(n0 @ v) - un * uv, float(np.cross(u, n0) @ v)
    C = -(float(n0 @ (c0 - pivot)) + half[k]) - un * uv
    rho = np.hypot(A, B)
    if abs(C) > rho:
        raise ValueError(f"no finger opening puts the inner face at y = {y_star}")
    phi, delta = np.arctan2(B, A), np.arccos(C / rho)
    roots = np.angle(np.exp(1j * np.array([phi + delta, phi - delta])))  # wrapped to (-pi, pi]
    return float(roots[np.argmin(np.abs(roots))])


@dataclass(frozen=True)
class ReferenceGripper:
    """Palm and opened finger boxes in grasp coordinates (``center[3, 3]``, ``rot[3, 3, 3]`` =
    R_grasp_box, ``half[3, 3]``; order palm, left, right), the inner faces (n . p = o) and the
    grasp region's x range and half height."""

    center: np.ndarray
    rot: np.ndarray
    half: np.ndarray
    inner_normal: np.ndarray  # [2, 3]
    inner_offset: np.ndarray  # [2]
    region_x: tuple[float, float]
    region_half_z: float
    open_angle: tuple[float, float]

    @staticmethod
    def build(mjcf_path, open_width: float, urdf_path=None) -> "ReferenceGripper":
        m = mujoco.MjModel.from_xml_path(str(mjcf_path))
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        site = m.site(GRASP_SITE).id
        p_s, R_s = d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()
        center, rot, half = [], [], []
        for name in (PALM, *FINGERS):
            g = m.geom(name).id
            if int(m.geom_type[g]) != mujoco.mjtGeom.mjGEOM_BOX:
                raise ValueError(f"gripper geom {name!r} must be a box")
            center.append(R_s.T @ (d.geom_xpos[g] - p_s))
            rot.append(R_s.T @ d.geom_xmat[g].reshape(3, 3))
            half.append(m.geom_size[g].copy())
        center, rot, half = np.array(center), np.array(rot), np.array(half)

        pivots, axes = _finger_joints(urdf_path or stretch_urdf_path())
        angles = []
        for f, y_star in ((1, 0.5 * open_width), (2, -0.5 * open_width)):
            k0 = _inner_face(center[f], rot[f], half[f])[0]
            alpha = _opening_angle(center[f], rot[f], half[f], pivots[f - 1], axes[f - 1], y_star)
            Q = _rotate(axes[f - 1], alpha)
            center[f], rot[f] = pivots[f - 1] + Q @ (center[f] - pivots[f - 1]), Q @ rot[f]
            if _inner_face(center[f], rot[f], half[f])[0] != k0:
                raise ValueError(f"{FINGERS[f - 1]}: opening to {open_width} m turns a different face inward")
            angles.append(alpha)
        faces = [_inner_face(center[f], rot[f], half[f])[1:] for f in (1, 2)]
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], np.float64)
        corners = center[:, None, :] + np.einsum("bij,bkj->bki", rot, signs[None] * half[:, None, :])  # [3, 8, 3]
        return ReferenceGripper(
            center=center, rot=rot, half=half,
            inner_normal=np.array([n for n, _ in faces]), inner_offset=np.array([o for _, o in faces]),
            region_x=(float(corners[0, :, 0].max()), float(corners[1:, :, 0].max())),
            region_half_z=float(np.abs(corners[1:, :, 2]).max()), open_angle=(angles[0], angles[1]),
        )  # fmt: skip

    def collisions(self, R_base_grasp, p_base_grasp, points, valid, margin: float, diagnostics: bool = True):
        """(colliding points, smallest gap of a valid point to a decision boundary; inf without
        ``diagnostics``) of the gripper at (R, p) in the base frame:

            p_g = R^T (p - p_grasp);   in_box(b) = all |R_b^T (p_g - c_b)| <= h_b + margin
            colliding = valid & (in_box(palm) | ((in_box(left) | in_box(right)) & ~between))
        """
        p_g = (points - p_base_grasp) @ R_base_grasp
        local = [(p_g - self.center[b]) @ self.rot[b] for b in range(3)]
        h = self.half + margin
        inside = [np.all(np.abs(local[b]) <= h[b], axis=-1) for b in range(3)]
        faces = p_g @ self.inner_normal.T  # [P, 2]
        between = (np.all(faces > self.inner_offset, axis=-1) & (p_g[:, 0] >= self.region_x[0])
                   & (p_g[:, 0] <= self.region_x[1]) & (np.abs(p_g[:, 2]) <= self.region_half_z))  # fmt: skip
        colliding = valid & (inside[0] | ((inside[1] | inside[2]) & ~between))
        gap = np.inf
        if diagnostics and np.any(valid):
            v = valid
            gaps = [np.abs(np.abs(local[b][v]) - h[b]).min() for b in range(3)]
            gaps += [np.abs(faces[v] - self.inner_offset).min(), np.abs(p_g[v, 0] - self.region_x[0]).min(),
                     np.abs(p_g[v, 0] - self.region_x[1]).min(), np.abs(np.abs(p_g[v, 2]) - self.region_half_z).min()]  # fmt: skip
            gap = float(min(gaps))
        return int(np.sum(colliding)), gap


def _finger_joints(urdf_path):
    """([2, 3] origins, [2, 3] unit axes) of the finger joints in link_grasp_center coordinates
    (Pinocchio on the URDF, neutral configuration)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf_path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    T_gc = data.oMf[model.getFrameId(GRASP_SITE)]
    origins, axes = [], []
    for name in FINGER_JOINTS:
        M = T_gc.inverse() * data.oMi[model.getJointId(name)]
        origins.append(np.array(M.translation))
        axes.append(M.rotation @ _joint_axis(model, name))
    return np.array(origins), np.array(axes)


def _joint_axis(model, name) -> np.ndarray:
    """The revolute axis of joint ``name`` in its own frame (Pinocchio's RX / RY / RZ or unaligned)."""
    j = model.joints[model.getJointId(name)]
    short = j.shortname()
    fixed = {"JointModelRX": [1.0, 0.0, 0.0], "JointModelRY": [0.0, 1.0, 0.0], "JointModelRZ": [0.0, 0.0, 1.0]}
    if short in fixed:
        return np.array(fixed[short])
    if short == "JointModelRevoluteUnaligned":
        return np.asarray(j.extract().axis, np.float64)
    raise ValueError(f"URDF joint {name!r} is {short}, not a revolute joint")
