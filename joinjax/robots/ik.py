"""Batched inverse kinematics: damped least squares (Levenberg-Marquardt) on a subset of joints.

For one target, iterate a fixed number of times (static, so it vmaps and jits):

    e   = [ p* - p(q) ;  w_rot * log(R* R(q)^T) ]          (world-aligned position / rotation error)
    J_a = W J(q)[:, active]                                 (only the active joints move)
    dq  = J_a^T (J_a J_a^T + lambda I)^-1 e,   lambda = damping * ||e||^2 + damping_floor
    q   = clip(q + step * dq, lower, upper)                 (projected onto the joint limits)

The error-scaled damping is the usual LM choice (large steps far from the target, Gauss-Newton
close to it). Without ``R_target`` only the position rows are used. A solution is ``converged``
when the position error is within ``pos_tol`` and (if a rotation was asked) the rotation error
within ``rot_tol``; the result is always within limits. Several seeds per target: give ``q_init``
an extra seed axis and use `best_of_seeds`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

#: default tolerances: 5 mm and 0.05 rad
POS_TOL = 5e-3
ROT_TOL = 5e-2


class IKResult(NamedTuple):
    q: jax.Array  # [..., nq] within limits
    pos_err: jax.Array  # [...] metres
    rot_err: jax.Array  # [...] radians (0 for position-only IK)
    converged: jax.Array  # [...] bool


def so3_log(R):
    """Rotation vector of a rotation matrix (axis * angle): jaxlie's ``SO3.from_matrix(R).log()``
    (NaN-safe Taylor branches near angle 0, a quaternion branch per largest component near pi)."""
    return jaxlie.SO3.from_matrix(R).log()


def pose_error(p, R, p_target, R_target):
    """(position error[3], rotation error[3]) in world axes: p* - p and log(R* R^T)."""
    return p_target - p, so3_log(R_target @ R.T)


def _solve_one(robot, frame, active, iterations, damping, step, rot_weight, pos_tol, rot_tol, q0, p_target, R_target,
               lower=None, upper=None, damping_floor=1e-9):  # fmt: skip
    """One target from one seed; ``lower`` / ``upper`` [nq] override the joint limits (e.g. to
    bound virtual base joints); ``damping_floor`` keeps the step bounded at singularities."""
    lower = jnp.asarray(robot.lower if lower is None else lower, q0.dtype)
    upper = jnp.asarray(robot.upper if upper is None else upper, q0.dtype)
    kernel = robot.chain(frame).fk_jacobian
    use_rot = R_target is not None
    w = jnp.asarray([1.0, 1.0, 1.0] + ([rot_weight] * 3 if use_rot else []), q0.dtype)

    def error(q):
        p, R, J = kernel(q)
        e_p = p_target - p
        if use_rot:
            e_r = so3_log(R_target @ R.T)
            return jnp.concatenate([e_p, e_r]), J, e_p, e_r
        return e_p, J[:3], e_p, jnp.zeros(3, q.dtype)

    def body(_, q):
        e, J, _, _ = error(q)
        e = e * w
        Ja = J[:, active] * w[:, None]
        lam = damping * jnp.dot(e, e) + damping_floor
        dq_a = Ja.T @ jnp.linalg.solve(Ja @ Ja.T + lam * jnp.eye(Ja.shape[0], dtype=q.dtype), e)
        return jnp.clip(q.at[active].add(step * dq_a), lower, upper)

    q = jax.lax.fori_loop(0, iterations, body, jnp.clip(q0, lower, upper))
    _, _, e_p, e_r = error(q)
    # sqrt(|e|^2 + tiny): differentiable at an exact solution (the refinement differentiates this)
    pos_err, rot_err = jnp.sqrt(jnp.dot(e_p, e_p) + 1e-30), jnp.sqrt(jnp.dot(e_r, e_r) + 1e-30)
    converged = (pos_err <= pos_tol) & ((rot_err <= rot_tol) if use_rot else True)
    return IKResult(q, pos_err, rot_err, converged)


def solve_ik(
    robot,
    frame: str,
    p_target,
    R_target=None,
    *,
    q_init,
    active=None,
    iterations: int = 40,
    damping: float = 1e-2,
    step: float = 1.0,
    rot_weight: float = 0.3,
    pos_tol: float = POS_TOL,
    rot_tol: float = ROT_TOL,
) -> IKResult:
    """Solve IK of ``frame`` for targets ``p_target[..., 3]`` (and ``R_target[..., 3, 3]``).

    ``q_init[..., nq]`` holds the seeds and the values of the inactive joints; ``active`` lists
    the joint indices (or names) that may move (default: all). Leading dimensions broadcast.
    Pure JAX: jit and vmap freely. ``rot_weight`` (m/rad) trades rotation against position.
    """
    q_init = robot.check_q(q_init)
    dtype = q_init.dtype
    p_target = jnp.asarray(p_target, dtype)
    if active is None:
        active = tuple(range(robot.nq))
    active = np.array([robot.joint_index(a) if isinstance(a, str) else int(a) for a in active], int)
    if p_target.shape[-1:] != (3,):
        raise ValueError(f"p_target must have shape (..., 3); got {p_target.shape}")
    batch = jnp.broadcast_shapes(q_init.shape[:-1], p_target.shape[:-1], () if R_target is None else jnp.shape(R_target)[:-2])
    q_b = jnp.broadcast_to(q_init, batch + (robot.nq,)).reshape(-1, robot.nq)
    p_b = jnp.broadcast_to(p_target, batch + (3,)).reshape(-1, 3)
    args = dict(robot=robot, frame=frame, active=active, iterations=iterations, damping=damping, step=step,
                rot_weight=rot_weight, pos_tol=pos_tol, rot_tol=rot_tol)  # fmt: skip
    if R_target is None:
        out = jax.vmap(lambda q0, p: _solve_one(q0=q0, p_target=p, R_target=None, **args))(q_b, p_b)
    else:
        R_b = jnp.broadcast_to(jnp.asarray(R_target, dtype), batch + (3, 3)).reshape(-1, 3, 3)
        out = jax.vmap(lambda q0, p, R: _solve_one(q0=q0, p_target=p, R_target=R, **args))(q_b, p_b, R_b)
    return IKResult(*(jnp.reshape(a, batch + a.shape[1:]) for a in out))


def best_of_seeds(result: IKResult, axis: int = -1, rot_weight: float = 0.3) -> IKResult:
    """Per target, the seed with the smallest combined error (converged seeds first).

    ``axis`` is the seed axis of the result's leading dimensions (not counting q's last axis).
    """
    axis = axis % result.pos_err.ndim
    score = result.pos_err + rot_weight * result.rot_err + jnp.where(result.converged, 0.0, 1e3)
    i = jnp.argmin(score, axis=axis)
    take = lambda a, extra: jnp.take_along_axis(a, jnp.expand_dims(i, axis).reshape(i.shape[:axis] + (1,) + i.shape[axis:] + (1,) * extra), axis=axis).squeeze(axis)  # noqa: E731
    return IKResult(take(result.q, 1), take(result.pos_err, 0), take(result.rot_err, 0), take(result.converged, 0))
