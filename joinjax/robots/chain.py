"""The lean chain evaluator: forward kinematics and geometric Jacobians of one frame.

It reads the arrays of a `joinjax.robots.robot.Robot` (the MJX model's ``body_pos``,
``body_quat``, ``jnt_axis``, ... in float64, held as the robot pytree's leaves), but walks only
the bodies between the world and the requested frame, unrolled at trace time, with the
topology (parents, joint types, which dofs move the frame) static (`jdc.Static` fields of the
robot). Per body ``b`` with parent ``p`` and joints ``j`` (MuJoCo's `mj_kinematics` semantics,
``qpos0`` subtracted):

    R_b = R_p R(body_quat_b),   x_b = x_p + R_p body_pos_b
    hinge j:  a = x_b + R_b jnt_pos_j,  R_b <- R_b Rot(jnt_axis_j, q_j),  x_b <- a - R_b jnt_pos_j
    slide j:  x_b <- x_b + R_b jnt_axis_j q_j

with Rot(k, t) = I + sin(t) K + (1 - cos(t)) K^2 (Rodrigues; K = [k]x, and K, K^2 precomputed in
float64 on the host), and the geometric Jacobian of a point ``p`` on the chain, in world-aligned
axes at ``p`` (Pinocchio's LOCAL_WORLD_ALIGNED), column per dof:

    hinge:  [ (R_b axis) x (p - a) ;  R_b axis ]        slide:  [ R_b axis ; 0 ]

Kernels here take ONE configuration ``q[nq]``; `Robot.fk` / `Robot.fk_jacobian` /
`Robot.body_poses` vmap them over any batch shape. Nothing here is jitted: callers jit at their
entry points (passing the robot in as an argument: it is a pytree). A numpy ``q`` with the
robot's numpy leaves is evaluated by numpy, in its (floating) dtype, with nothing traced or compiled: the
planner reads the anchor's TCP once per plan that way (a few dozen operations on the host, where a
jitted call would cost a compilation at start and a dispatch per plan).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import jax_dataclasses as jdc
import mujoco
import numpy as np
from jaxtyping import Array, Float
from scipy.spatial.transform import Rotation

from joinjax.errors import UnsupportedModelError

if TYPE_CHECKING:
    from joinjax.robots.robot import Robot

HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_HINGE, _SLIDE = HINGE, SLIDE


def quat_to_mat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a MuJoCo (w, x, y, z) quaternion (normalised first), numpy float64
    (scipy's `Rotation`, host side: the chain's constants are built before any trace)."""
    return Rotation.from_quat(np.asarray(quat_wxyz, dtype=np.float64), scalar_first=True).as_matrix()


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def model_arrays(model) -> tuple[dict, dict]:
    """``(topology, arrays)`` of a `mujoco.MjModel` (or `mjx.Model`): the static description
    (parents, joints per body, joint types and addresses, the body of each site) and the float64
    parameters the kernels read. Only hinge and slide joints (`UnsupportedModelError` else)."""
    arr = lambda name: np.asarray(getattr(model, name))  # noqa: E731
    jnt_type = arr("jnt_type")
    for j, kind in enumerate(jnt_type):
        if int(kind) not in (HINGE, SLIDE):
            raise UnsupportedModelError(
                f"joint {j} of body {int(arr('jnt_bodyid')[j])} has type {mujoco.mjtJoint(int(kind)).name}; the chain "
                "evaluator handles hinge and slide joints only (model free / ball joints "
                "as three slides or hinges, as the Stretch base is modelled)"
            )
    adr, num = arr("body_jntadr"), arr("body_jntnum")
    axis = arr("jnt_axis").astype(np.float64).reshape(-1, 3)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    qposadr = tuple(int(a) for a in arr("jnt_qposadr"))
    topology = dict(
        body_parent=tuple(int(p) for p in arr("body_parentid")),
        body_joints=tuple(tuple(range(int(adr[b]), int(adr[b]) + int(num[b]))) for b in range(len(adr))),
        joint_type=tuple(int(k) for k in jnt_type),
        joint_qposadr=qposadr,
        joint_dofadr=tuple(int(a) for a in arr("jnt_dofadr")),
        site_body=tuple(int(b) for b in arr("site_bodyid")),
    )
    skews = np.stack([_skew(a) for a in axis]) if len(axis) else np.zeros((0, 3, 3))
    arrays = dict(
        body_pos=arr("body_pos").astype(np.float64).reshape(-1, 3),
        body_rot=np.stack([quat_to_mat(q) for q in arr("body_quat")]),
        joint_axis=axis,
        joint_pos=arr("jnt_pos").astype(np.float64).reshape(-1, 3),
        joint_qpos0=np.array([arr("qpos0")[a] for a in qposadr], np.float64),
        joint_K=skews,
        joint_K2=skews @ skews,
        site_pos=arr("site_pos").astype(np.float64).reshape(-1, 3),
        site_rot=np.stack([quat_to_mat(q) for q in arr("site_quat")]) if int(model.nsite) else np.zeros((0, 3, 3)),
    )
    return topology, arrays


def _xp(q, robot: "Robot | None" = None):
    """The array namespace of a kernel call: numpy when ``q`` (and the robot's leaves, if given)
    are numpy arrays (host evaluation), else jax.numpy (a traced or device ``q``, or a robot
    passed into jit whose leaves are tracers)."""
    host = isinstance(q, np.ndarray) and (robot is None or not isinstance(robot.body_pos, jax.Array))
    return np if host else jnp


def _c(a, q):
    """A robot parameter (numpy constant or traced leaf) in ``q``'s dtype, numpy unless either is a
    JAX array or tracer."""
    xp = np if isinstance(q, np.ndarray) and not isinstance(a, jax.Array) else jnp
    return xp.asarray(a, dtype=q.dtype)


def _float_q(q):
    """``q`` as given when floating; an integer or boolean configuration as float64 numpy / JAX's
    default float (the parameters are cast to ``q``'s dtype: integers would round them away)."""
    if isinstance(q, np.ndarray):
        return q if np.issubdtype(q.dtype, np.floating) else q.astype(np.float64)
    q = jnp.asarray(q)
    return q if jnp.issubdtype(q.dtype, jnp.floating) else q.astype(jnp.result_type(float))


def body_path(robot: "Robot", body: int) -> tuple[int, ...]:
    """The bodies from the world's child down to ``body`` (static, from the parent indices)."""
    path = []
    while body != 0:
        path.append(body)
        body = robot.body_parent[body]
    return tuple(reversed(path))


def body_step(robot: "Robot", b: int, x, R, q):
    """Pose of body ``b`` from its parent's world pose ``(x, R)``; also, per joint of the body,
    ``(joint id, world axis, world anchor)``."""
    xp = _xp(q, robot)
    x = x + R @ _c(robot.body_pos[b], q)
    R = R @ _c(robot.body_rot[b], q)
    moved = []
    for j in robot.body_joints[b]:
        qj = q[robot.joint_qposadr[j]] - _c(robot.joint_qpos0[j], q)
        axis_world = R @ _c(robot.joint_axis[j], q)
        if robot.joint_type[j] == HINGE:
            anchor = x + R @ _c(robot.joint_pos[j], q)
            rot = xp.eye(3, dtype=q.dtype) + xp.sin(qj) * _c(robot.joint_K[j], q) + (1.0 - xp.cos(qj)) * _c(robot.joint_K2[j], q)
            R = R @ rot
            x = anchor - R @ _c(robot.joint_pos[j], q)
        else:
            anchor = x
            x = x + axis_world * qj
        moved.append((j, axis_world, anchor))
    return x, R, moved


def _walk_body(robot: "Robot", body: int, q):
    """World pose of body ``body``'s frame and the joints that move it (see `body_step`)."""
    xp = _xp(q, robot)
    x, R = xp.zeros(3, q.dtype), xp.eye(3, dtype=q.dtype)
    moved = []
    for b in body_path(robot, body):
        x, R, body_moved = body_step(robot, b, x, R, q)
        moved += body_moved
    return x, R, moved


def _walk(robot: "Robot", site: int, q):
    x, R, moved = _walk_body(robot, robot.site_body[site], q)
    return x + R @ _c(robot.site_pos[site], q), R @ _c(robot.site_rot[site], q), moved


def _jacobian(robot: "Robot", p, moved, q):
    """The geometric Jacobian [6, nv] of point ``p`` moved by the joints ``moved``."""
    xp = _xp(q, robot)
    zero = xp.zeros(3, q.dtype)
    cols = [xp.zeros(6, q.dtype)] * robot.nv
    for j, axis_world, anchor in moved:
        if robot.joint_type[j] == HINGE:
            col = xp.concatenate([xp.cross(axis_world, p - anchor), axis_world])
        else:
            col = xp.concatenate([axis_world, zero])
        d = robot.joint_dofadr[j]
        cols[d] = cols[d] + col
    return xp.stack(cols, axis=-1)


def site_pose(robot: "Robot", site: int, q: Float[Array, " nq"]) -> tuple[Float[Array, "3"], Float[Array, "3 3"]]:
    """(p_world_frame, R_world_frame) of site ``site`` for one configuration ``q``."""
    p, R, _ = _walk(robot, site, _float_q(q))
    return p, R


def site_pose_jacobian(
    robot: "Robot", site: int, q: Float[Array, " nq"]
) -> tuple[Float[Array, "3"], Float[Array, "3 3"], Float[Array, "6 nv"]]:
    """(p, R, J): the pose and its LOCAL_WORLD_ALIGNED geometric Jacobian (linear rows first)."""
    q = _float_q(q)
    p, R, moved = _walk(robot, site, q)
    return p, R, _jacobian(robot, p, moved, q)


def body_pose(robot: "Robot", body: int, q: Float[Array, " nq"]) -> tuple[Float[Array, "3"], Float[Array, "3 3"]]:
    """(p_world_body, R_world_body) of body ``body``'s frame (a URDF link's) for one ``q``."""
    p, R, _ = _walk_body(robot, body, _float_q(q))
    return p, R


def body_pose_jacobian(robot: "Robot", body: int, q: Float[Array, " nq"]):
    """(p, R, J): `body_pose` and the LOCAL_WORLD_ALIGNED geometric Jacobian at the body's origin."""
    q = _float_q(q)
    p, R, moved = _walk_body(robot, body, q)
    return p, R, _jacobian(robot, p, moved, q)


def body_poses(robot: "Robot", q: Float[Array, " nq"]) -> tuple[Float[Array, "nbody 3"], Float[Array, "nbody 3 3"]]:
    """World poses of every body for one ``q``, walked once in MuJoCo's (topological) order."""
    q = _float_q(q)
    xp = _xp(q, robot)
    xs, Rs = [xp.zeros(3, q.dtype)], [xp.eye(3, dtype=q.dtype)]
    for b in range(1, len(robot.body_parent)):
        p = robot.body_parent[b]
        x, R, _ = body_step(robot, b, xs[p], Rs[p], q)
        xs.append(x)
        Rs.append(R)
    return xp.stack(xs), xp.stack(Rs)


@jdc.pytree_dataclass
class Chain:
    """The path from the world to one site of ``robot``: one-configuration kernels ``fk(q)`` and
    ``fk_jacobian(q)`` (a view; building it costs nothing, nothing is cached)."""

    robot: "Robot"
    site: jdc.Static[int]

    def fk(self, q: Float[Array, " nq"]) -> tuple[Float[Array, "3"], Float[Array, "3 3"]]:
        """(p_world_frame[3], R_world_frame[3, 3]) of the site for one configuration ``q[nq]``."""
        return site_pose(self.robot, self.site, q)

    def fk_jacobian(self, q: Float[Array, " nq"]):
        """(p[3], R[3, 3], J[6, nv]): the pose and its LOCAL_WORLD_ALIGNED geometric Jacobian."""
        return site_pose_jacobian(self.robot, self.site, q)


@jdc.pytree_dataclass
class BodyChain:
    """`Chain`'s kernels for the frame of one body of ``robot`` (a URDF link that is no site)."""

    robot: "Robot"
    body: jdc.Static[int]

    def fk(self, q: Float[Array, " nq"]) -> tuple[Float[Array, "3"], Float[Array, "3 3"]]:
        """(p_world_body[3], R_world_body[3, 3]) for one configuration ``q[nq]``."""
        return body_pose(self.robot, self.body, q)

    def fk_jacobian(self, q: Float[Array, " nq"]):
        """(p[3], R[3, 3], J[6, nv]) at the body's origin."""
        return body_pose_jacobian(self.robot, self.body, q)


@jdc.pytree_dataclass
class BodyTree:
    """All bodies of ``robot``: ``poses(q)`` for one configuration (a view, see `body_poses`)."""

    robot: "Robot"

    def poses(self, q: Float[Array, " nq"]):
        """World poses of every body for one ``q[nq]``: ``(p[nbody, 3], R[nbody, 3, 3])``."""
        return body_poses(self.robot, q)
