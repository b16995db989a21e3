"""Small numpy SE(3) helpers of the scene builder (host side only, float64): 4x4 transforms from
scene fields. Rotations are `scipy.spatial.transform.Rotation`'s (matrix <-> quaternion MuJoCo's C functions, on the hot path); MuJoCo quaternions are (w, x, y, z),
scipy's (x, y, z, w) unless ``scalar_first=True``."""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation


def rot_z(a: float) -> np.ndarray:
    """Rotation by ``a`` (rad) about +z."""
    return Rotation.from_euler("z", a).as_matrix()


def rpy_deg_to_R(rpy_deg) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees (the URDF / ROS fixed-axis convention;
    scipy's extrinsic "xyz")."""
    return Rotation.from_euler("xyz", np.asarray(rpy_deg, dtype=np.float64), degrees=True).as_matrix()


def make_T(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def pose_T(pos, rpy_deg) -> np.ndarray:
    return make_T(rpy_deg_to_R(rpy_deg), np.asarray(pos, dtype=np.float64))


def se2_T(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """Planar pose (yaw in radians) as a 4x4 transform."""
    return make_T(rot_z(yaw), np.array([x, y, z], dtype=np.float64))


def R_to_quat(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternion of a rotation matrix (MuJoCo order, w >= 0), by MuJoCo's own
    ``mju_mat2Quat`` (C: the scene builder and the simulator call this thousands of times a
    trial, where scipy's ``Rotation.from_matrix`` costs ~0.5 ms each with its checks)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return -q if q[0] < 0.0 else q  # canonical sign, w >= 0 (q and -q: the same matrix, bit for bit)


def quat_to_R(q) -> np.ndarray:
    """The rotation matrix of a (w, x, y, z) quaternion, by MuJoCo's ``mju_quat2Mat``."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.ascontiguousarray(q, dtype=np.float64))
    return R.reshape(3, 3)


def axis_angle_R(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about ``axis`` (normalised first)."""
    axis = np.asarray(axis, dtype=np.float64)
    return Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()


def any_perpendicular(v: np.ndarray) -> np.ndarray:
    v = v / np.linalg.norm(v)
    helper = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    w = np.cross(v, helper)
    return w / np.linalg.norm(w)


def frame_from_z(z_axis, y_hint=None) -> np.ndarray:
    """Rotation whose +z is ``z_axis`` and whose +y is ``y_hint`` made orthogonal (any if None)."""
    z = np.asarray(z_axis, dtype=np.float64)
    z = z / np.linalg.norm(z)
    if y_hint is None:
        y = any_perpendicular(z)
    else:
        y = np.asarray(y_hint, dtype=np.float64)
        y = y - z * np.dot(y, z)
        n = np.linalg.norm(y)
        if n < 1e-9:
            raise ValueError("y_hint is parallel to z_axis")
        y = y / n
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)
