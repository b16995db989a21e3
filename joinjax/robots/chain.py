"""The lean chain evaluator: forward kinematics and geometric Jacobians of one frame.

It reads the same arrays as MJX (`mjx.Model.body_pos`, `body_quat`, `jnt_axis`, ...), but walks
only the bodies between the world and the requested frame, unrolled at trace time, with the
topology (parents, joint types, which dofs move the frame) kept static. Per body ``b`` with parent
``p`` and joints ``j`` (MuJoCo's `mj_kinematics` semantics, ``qpos0`` subtracted):

    R_b = R_p R(body_quat_b),   x_b = x_p + R_p body_pos_b
    hinge j:  a = x_b + R_b jnt_pos_j,  R_b <- R_b Rot(jnt_axis_j, q_j),  x_b <- a - R_b jnt_pos_j
    slide j:  x_b <- x_b + R_b jnt_axis_j q_j

and the geometric Jacobian of a point ``p`` on the chain, in world-aligned axes at ``p``
(Pinocchio's LOCAL_WORLD_ALIGNED), column per dof:

    hinge:  [ (R_b axis) x (p - a) ;  R_b axis ]        slide:  [ R_b axis ; 0 ]

Kernels here take ONE configuration ``q[nq]``; `joinjax.robots.robot.Robot` vmaps them over any
batch shape. Nothing here is jitted: callers jit at their entry points.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from joinjax.errors import UnsupportedModelError

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def quat_to_mat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a MuJoCo (w, x, y, z) quaternion (normalised first), numpy float64
    (scipy's `Rotation`, host side: the chain's constants are built before any trace)."""
    return Rotation.from_quat(np.asarray(quat_wxyz, dtype=np.float64), scalar_first=True).as_matrix()


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class _JointStep:
    """One joint on a chain: static type, axis, anchor offset, qpos / dof address."""

    kind: int
    axis: np.ndarray  # unit axis in the body frame
    pos: np.ndarray  # anchor in the body frame (hinge)
    qposadr: int
    dofadr: int
    qpos0: float


@dataclass(frozen=True)
class _BodyStep:
    pos: np.ndarray
    rot: np.ndarray
    joints: tuple[_JointStep, ...]


@dataclass(frozen=True)
class Chain:
    """The static path from the world to one site, read off an MJX (or C MuJoCo) model."""

    bodies: tuple[_BodyStep, ...]
    site_pos: np.ndarray
    site_rot: np.ndarray
    nq: int
    nv: int

    @staticmethod
    def from_model(model, site_id: int) -> "Chain":
        """Build the chain of site ``site_id``; ``model`` is an `mjx.Model` or `mujoco.MjModel`."""
        arr = lambda name: np.asarray(getattr(model, name))  # noqa: E731
        parent = arr("body_parentid")
        site_body = int(arr("site_bodyid")[site_id])

        path = []
        b = site_body
        while b != 0:
            path.append(b)
            b = int(parent[b])
        path.reverse()

        bodies = tuple(_body_step_of(model, b) for b in path)
        return Chain(
            bodies=bodies,
            site_pos=arr("site_pos")[site_id].astype(np.float64),
            site_rot=quat_to_mat(arr("site_quat")[site_id]),
            nq=int(model.nq),
            nv=int(model.nv),
        )

    def _walk(self, q):
        """World pose of the site and, per joint on the chain, (step, world axis, world anchor)."""
        x, R = jnp.zeros(3, q.dtype), jnp.eye(3, dtype=q.dtype)
        moved = []
        for body in self.bodies:
            x, R, body_moved = _body_step(x, R, body, q)
            moved += body_moved
        return x + R @ _const(self.site_pos, q), R @ _const(self.site_rot, q), moved

    def fk(self, q):
        """(p_world_frame[3], R_world_frame[3, 3]) of the site for one configuration ``q[nq]``."""
        p, R, _ = self._walk(q)
        return p, R

    def fk_jacobian(self, q):
        """(p[3], R[3, 3], J[6, nv]): the pose and its LOCAL_WORLD_ALIGNED geometric Jacobian."""
        p, R, moved = self._walk(q)
        zero = jnp.zeros(3, q.dtype)
        cols = [jnp.zeros(6, q.dtype)] * self.nv
        for js, axis_world, anchor in moved:
            if js.kind == _HINGE:
                col = jnp.concatenate([jnp.cross(axis_world, p - anchor), axis_world])
            else:
                col = jnp.concatenate([axis_world, zero])
            cols[js.dofadr] = cols[js.dofadr] + col
        return p, R, jnp.stack(cols, axis=-1)


def _const(a: np.ndarray, q):
    """A static numpy constant in ``q``'s dtype."""
    return jnp.asarray(a, dtype=q.dtype)


def _body_step_of(model, b: int) -> "_BodyStep":
    """The static description of body ``b``: its pose in the parent and its joints."""
    arr = lambda name: np.asarray(getattr(model, name))  # noqa: E731
    jnt_type, jnt_axis, jnt_pos = arr("jnt_type"), arr("jnt_axis"), arr("jnt_pos")
    jnt_qposadr, jnt_dofadr, qpos0 = arr("jnt_qposadr"), arr("jnt_dofadr"), arr("qpos0")
    start, count = int(arr("body_jntadr")[b]), int(arr("body_jntnum")[b])
    joints = []
    for j in range(start, start + count):
        kind = int(jnt_type[j])
        if kind not in (_HINGE, _SLIDE):
            raise UnsupportedModelError(
                f"joint {j} of body {b} has type {mujoco.mjtJoint(kind).name}; the chain "
                "evaluator handles hinge and slide joints only (model free / ball joints "
                "as three slides or hinges, as the Stretch base is modelled)"
            )
        axis = jnt_axis[j].astype(np.float64)
        joints.append(
            _JointStep(
                kind=kind,
                axis=axis / np.linalg.norm(axis),
                pos=jnt_pos[j].astype(np.float64),
                qposadr=int(jnt_qposadr[j]),
                dofadr=int(jnt_dofadr[j]),
                qpos0=float(qpos0[int(jnt_qposadr[j])]),
            )
        )
    return _BodyStep(pos=arr("body_pos")[b].astype(np.float64), rot=quat_to_mat(arr("body_quat")[b]), joints=tuple(joints))


def _body_step(x, R, body: "_BodyStep", q):
    """Pose of a body from its parent's world pose ``(x, R)``; also its joints' world axes."""
    x = x + R @ _const(body.pos, q)
    R = R @ _const(body.rot, q)
    moved = []
    for js in body.joints:
        qj = q[js.qposadr] - js.qpos0
        axis_world = R @ _const(js.axis, q)
        if js.kind == _HINGE:
            anchor = x + R @ _const(js.pos, q)
            K = _skew(js.axis)
            R = R @ (_const(np.eye(3), q) + jnp.sin(qj) * _const(K, q) + (1.0 - jnp.cos(qj)) * _const(K @ K, q))
            x = anchor - R @ _const(js.pos, q)
        else:
            anchor = x
            x = x + axis_world * qj
        moved.append((js, axis_world, anchor))
    return x, R, moved


@dataclass(frozen=True)
class BodyTree:
    """All bodies of a model, walked once in MuJoCo's (topological) body order."""

    parents: tuple[int, ...]
    bodies: tuple[_BodyStep, ...]

    @staticmethod
    def from_model(model) -> "BodyTree":
        parents = tuple(int(p) for p in np.asarray(model.body_parentid))
        return BodyTree(parents=parents, bodies=(None,) + tuple(_body_step_of(model, b) for b in range(1, len(parents))))

    def poses(self, q):
        """World poses of every body for one ``q[nq]``: ``(p[nbody, 3], R[nbody, 3, 3])``."""
        xs, Rs = [jnp.zeros(3, q.dtype)], [jnp.eye(3, dtype=q.dtype)]
        for b in range(1, len(self.parents)):
            x, R, _ = _body_step(xs[self.parents[b]], Rs[self.parents[b]], self.bodies[b], q)
            xs.append(x)
            Rs.append(R)
        return jnp.stack(xs), jnp.stack(Rs)
