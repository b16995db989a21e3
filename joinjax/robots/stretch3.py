"""Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper): the complement (model: assets/robots/stretch3.xml).

The model is generated from the official SE3 URDF of `hello-robot-stretch-urdf` by
scripts/build_stretch_mjcf.py. The mobile base is three planar joints (x, y, yaw) on the floor;
the four telescoping arm joints are one joint ``joint_arm`` (their sum, 0-0.52 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from joinjax.robots.spec import RobotSpec

NAME = "stretch3"
URDF = "SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf"

JOINTS = (
    "base_x", "base_y", "base_yaw",
    "joint_lift", "joint_arm",
    "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
    "joint_head_pan", "joint_head_tilt",
)  # fmt: skip
#: indices into q of the planar base, the manipulator proper, and the head
BASE = (0, 1, 2)
ARM = (3, 4, 5, 6, 7)
HEAD = (8, 9)

#: base at the origin, lift mid-height, arm retracted, wrist straight out, head turned to the
#: arm side (-y) and tilted down to see the grasp centre.
HOME = np.array([0.0, 0.0, 0.0, 0.6, 0.1, 0.0, 0.0, 0.0, -1.5708, -0.9])
#: nominal joint speed limits (m/s for base / lift / arm, rad/s otherwise), used for safety caps;
#: conservative round numbers below the hardware maxima, override them per deployment.
VELOCITY_LIMIT = np.array([0.3, 0.3, 1.0, 0.11, 0.14, 1.0, 1.0, 1.0, 1.0, 1.0])

#: relative cost of moving each joint while tracking a task motion (a weighted least-norm
#: resolved rate, dq = W^-1 J^T (J W^-1 J^T + lambda I)^-1 e with W = diag(cost)): the base's
#: translation is expensive and the wrist cheap, as in Hello Robot's own Stretch IK, so a task
#: motion moves the base only where the arm cannot. Keys: the base's forward translation
#: (``base_x`` of the base frame, the virtual joint of Phase 3) and the arm joints.
TASK_JOINT_COST = {"base_x": 10.0, "joint_lift": 1.0, "joint_arm": 1.0,
                   "joint_wrist_yaw": 0.5, "joint_wrist_pitch": 0.5, "joint_wrist_roll": 0.5}  # fmt: skip

#: arm joints for looking: retracted, wrist folded back (yaw ~3.4 rad, pitch / roll 0) so the
#: gripper is out of the head camera's view of the workspace.
STOW = {"joint_arm": 0.0, "joint_wrist_yaw": 3.4, "joint_wrist_pitch": 0.0, "joint_wrist_roll": 0.0}


def stowed(q, joint_names=JOINTS):
    """``q`` with the arm stowed (`STOW`); base, lift and head untouched (numpy, one q)."""
    q = np.array(q, dtype=np.float64)
    for name, value in STOW.items():
        q[joint_names.index(name)] = value
    return q


SPEC = RobotSpec(
    name=NAME,
    asset="stretch3.xml",
    home=HOME,
    tool_frame="link_grasp_center",
    velocity_limit=VELOCITY_LIMIT,
)


# ----------------------------------------------------------------------------- closed-form seeds
@dataclass(frozen=True)
class ReachGeometry:
    """The Stretch's grasp-centre reach in its base frame, with wrist pitch = roll = 0:

        p(lift, arm, yaw) = c + lift e_lift + arm e_arm + cos(yaw) r0 + sin(yaw) r90

    exact for our model (prismatic lift and arm, yaw a rotation of the offset r about its
    axis); read off the model by FK at setup (`reach_geometry`), so it follows the MJCF.
    Also the head: pan / tilt pivot ``p_head`` and the camera's look direction at pan = tilt = 0.
    """

    c: np.ndarray
    e_lift: np.ndarray
    e_arm: np.ndarray
    r0: np.ndarray
    r90: np.ndarray
    p_head: np.ndarray


def reach_geometry(robot) -> ReachGeometry:
    """Fit `ReachGeometry` from a handful of FK evaluations (float64, numpy)."""
    i_lift, i_arm, i_yaw = (robot.joint_index(j) for j in ("joint_lift", "joint_arm", "joint_wrist_yaw"))
    q = np.zeros(robot.nq)

    def p(lift=0.0, arm=0.0, yaw=0.0):
        x = q.copy()
        x[[i_lift, i_arm, i_yaw]] = lift, arm, yaw
        return np.asarray(robot.chain("link_grasp_center").fk(np.asarray(x))[0], np.float64)

    import jax

    with jax.enable_x64(True):  # fit in float64 whatever the caller's precision
        p0 = p()
        c = 0.5 * (p0 + p(yaw=np.pi))
        geom = ReachGeometry(
            c=c, e_lift=p(lift=1.0) - p0, e_arm=(p(arm=0.5) - p0) / 0.5, r0=p0 - c, r90=p(yaw=np.pi / 2) - c,
            p_head=np.asarray(robot.chain("link_head_tilt").fk(np.asarray(q))[0], np.float64),
        )  # fmt: skip
    return geom


def reach_seed(geom: ReachGeometry, p_base_target, lower, upper):
    """Closed-form (lift, arm, yaw) putting the grasp centre on ``p_base_target`` (base frame).

    Along m = n x e_arm (n the yaw axis) only the yaw term moves:  A cos(yaw) + B sin(yaw) = C,
    so yaw = atan2(B, A) +- acos(C / hypot(A, B)); then lift and arm by least squares on the rest.
    Of the two branches (each wrapped by 2 pi into the yaw range) the one closest to the joint
    limits is kept. Unreachable targets get the nearest yaw; the IK polish then fails them.
    ``lower`` / ``upper`` are the (lift, arm, yaw) limits. Pure jnp, one target.
    """
    import jax.numpy as jnp

    n = np.cross(geom.r0, geom.r90)
    n = n / np.linalg.norm(n)
    m = np.cross(n, geom.e_arm)
    m = m / np.linalg.norm(m)
    A, B = float(geom.r0 @ m), float(geom.r90 @ m)
    E = np.stack([geom.e_lift, geom.e_arm], axis=1)  # [3, 2]
    E_pinv = np.linalg.pinv(E)
    dtype = p_base_target.dtype
    w = p_base_target - jnp.asarray(geom.c, dtype)
    C = w @ jnp.asarray(m, dtype)
    phi = np.arctan2(B, A)
    half = jnp.arccos(jnp.clip(C / np.hypot(A, B), -1.0, 1.0))
    lower, upper = jnp.asarray(lower, dtype), jnp.asarray(upper, dtype)

    def branch(yaw):
        yaw = jnp.where(yaw < lower[2], yaw + 2 * jnp.pi, yaw)
        yaw = jnp.where(yaw > upper[2], yaw - 2 * jnp.pi, yaw)
        rest = w - jnp.cos(yaw) * jnp.asarray(geom.r0, dtype) - jnp.sin(yaw) * jnp.asarray(geom.r90, dtype)
        lift, arm = jnp.asarray(E_pinv, dtype) @ rest
        x = jnp.stack([lift, arm, yaw])
        violation = jnp.sum(jnp.maximum(lower - x, 0.0) + jnp.maximum(x - upper, 0.0))
        return x, violation

    x1, v1 = branch(phi + half)
    x2, v2 = branch(phi - half)
    return jnp.clip(jnp.where(v1 <= v2, x1, x2), lower, upper)


def look_at_seed(geom: ReachGeometry, p_base_target):
    """Closed-form (pan, tilt) pointing the head toward ``p_base_target`` from the tilt pivot
    (the camera sits a few cm off the axes; a Gauss-Newton step or two finishes the job)."""
    import jax.numpy as jnp

    d = p_base_target - jnp.asarray(geom.p_head, p_base_target.dtype)
    pan = jnp.arctan2(d[1], d[0])
    tilt = jnp.arctan2(d[2], jnp.sqrt(d[0] ** 2 + d[1] ** 2 + 1e-12))
    return pan, tilt
