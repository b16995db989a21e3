"""Batched inverse kinematics: damped least squares (Levenberg-Marquardt) on a subset of joints.

For one target, iterate a fixed number of times (static, so it vmaps and jits):

    e   = [ p* - p(q) ;  w_rot * log(R* R(q)^T) ]          (world-aligned position / rotation error)
    J_a = W J(q)[:, active]                                 (only the active joints move)
    dq  = J_a^T (J_a J_a^T + lambda I)^-1 e,   lambda = damping * ||e||^2 + damping_floor  (`spd_solve`)
    q   = clip(q + step * dq, lower, upper)                 (projected onto the joint limits)

The error-scaled damping is the usual LM choice (large steps far from the target, Gauss-Newton
close to it). Without ``R_target`` only the position rows are used. A solution is ``converged``
when the position error is within ``pos_tol`` and (if a rotation was asked) the rotation error
within ``rot_tol``; the result is always within limits. Several seeds per target: give ``q_init``
an extra seed axis and use `best_of_seeds`.

Public surface: `IKConfig` (the solver's settings), `spd_solve` (its linear solve), `ik_one` (the kernel: one target, one seed;
vmap it inside your jitted function) and `solve_ik` (the wrapper: shape checks, broadcasting,
vmap).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from joinjax.errors import ShapeError

if TYPE_CHECKING:
    from joinjax.robots.robot import Robot

#: default tolerances: 5 mm and 0.05 rad
POS_TOL = 5e-3
ROT_TOL = 5e-2


@dataclass(frozen=True)
class IKConfig:
    """Settings of the damped least squares (static: hashable, a jit static argument).

    iterations: DLS steps (unrolled by ``fori_loop``, a fixed count so the solve vmaps);
    damping: the error-scaled part of lambda = damping * ||e||^2 + damping_floor;
    damping_floor: its constant part [m^2], which keeps the step bounded at singularities;
    step: the fraction of each DLS step taken; rot_weight: metres per radian of the rotation
    rows (0 with a position-only target); pos_tol [m] / rot_tol [rad]: the ``converged``
    tolerances (``rot_tol`` is ignored without ``R_target``).
    """

    iterations: int = 40
    damping: float = 1e-2
    damping_floor: float = 1e-9
    step: float = 1.0
    rot_weight: float = 0.3
    pos_tol: float = POS_TOL
    rot_tol: float = ROT_TOL

    def __post_init__(self):
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"IKConfig.iterations must be a non-negative integer, got {self.iterations!r}")
        for name in ("damping", "damping_floor", "step", "rot_weight", "pos_tol", "rot_tol"):
            value = getattr(self, name)
            if not value >= 0:
                raise ValueError(f"IKConfig.{name} must be >= 0, got {value!r}")

    def replace(self, **changes) -> "IKConfig":
        return replace(self, **changes)


class IKResult(NamedTuple):
    q: Float[Array, "*batch nq"]  # within limits
    pos_err: Float[Array, "*batch"]  # metres
    rot_err: Float[Array, "*batch"]  # radians (0 for position-only IK)
    converged: Bool[Array, "*batch"]


def so3_log(R):
    """Rotation vector of a rotation matrix (axis * angle): jaxlie's ``SO3.from_matrix(R).log()``
    (NaN-safe Taylor branches near angle 0, a quaternion branch per largest component near pi)."""
    return jaxlie.SO3.from_matrix(R).log()


def spd_solve(A: Float[Array, "n n"], b: Float[Array, " n"]) -> Float[Array, " n"]:
    """x = A^-1 b for a small symmetric positive-definite A (n static: the DLS systems here,
    J W J^T + lambda I with n = 3 or 6), by Cholesky A = L L^T, then L y = b, L^T x = y:

        L_jj = sqrt(A_jj - sum_{k<j} L_jk^2),   L_ij = (A_ij - sum_{k<j} L_ik L_jk) / L_jj   (i > j)

    unrolled entry by entry, so that under vmap every step is one vector operation over the whole
    batch, where XLA:CPU runs `jnp.linalg.solve` as a pivoted LU per small matrix (docs/benchmarks.md
    has what it saves). Only the lower triangle of A is read.
    A pivot that rounding makes smaller than eps * max_j A_jj (A only semi-definite, lambda below
    float resolution; at least the smallest normal float, for A = 0) is raised to it, so the
    result stays finite where a pivoted LU's would be inf or NaN."""
    n = A.shape[-1]
    floor = jnp.maximum(jnp.finfo(A.dtype).eps * jnp.max(jnp.diagonal(A)), jnp.finfo(A.dtype).tiny)
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        d = jnp.sqrt(jnp.maximum(A[j, j] - sum(L[j][k] * L[j][k] for k in range(j)), floor))
        L[j][j] = d
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum(L[i][k] * L[j][k] for k in range(j))) / d
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))) / L[i][i]
    return jnp.stack(x)


def pose_error(p, R, p_target, R_target):
    """(position error[3], rotation error[3]) in world axes: p* - p and log(R* R^T)."""
    return p_target - p, so3_log(R_target @ R.T)


def ik_one(
    robot: "Robot",
    frame: str,
    active: Int[np.ndarray, " n_active"],
    q0: Float[Array, " nq"],
    p_target: Float[Array, "3"],
    R_target: Float[Array, "3 3"] | None = None,
    config: IKConfig = IKConfig(),
    *,
    lower: Float[Array, " nq"] | None = None,
    upper: Float[Array, " nq"] | None = None,
) -> IKResult:
    """IK of ``frame`` onto one target from one seed ``q0`` (the kernel: vmap it, jit outside).

    ``active``: the q indices that move (the others keep ``q0``'s values); ``lower`` / ``upper``
    override the robot's joint limits (e.g. to bound or pin virtual base joints). Without
    ``R_target`` only the position rows are solved. ``robot`` is a pytree: pass it into the
    caller's jitted function.
    """
    lower = jnp.asarray(robot.lower if lower is None else lower, q0.dtype)
    upper = jnp.asarray(robot.upper if upper is None else upper, q0.dtype)
    kernel = robot.chain(frame).fk_jacobian
    use_rot = R_target is not None
    w = jnp.asarray([1.0, 1.0, 1.0] + ([config.rot_weight] * 3 if use_rot else []), q0.dtype)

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
        lam = config.damping * jnp.dot(e, e) + config.damping_floor
        dq_a = Ja.T @ spd_solve(Ja @ Ja.T + lam * jnp.eye(Ja.shape[0], dtype=q.dtype), e)
        return jnp.clip(q.at[active].add(config.step * dq_a), lower, upper)

    q = jax.lax.fori_loop(0, config.iterations, body, jnp.clip(q0, lower, upper))
    _, _, e_p, e_r = error(q)
    # sqrt(|e|^2 + tiny): differentiable at an exact solution (the refinement differentiates this)
    pos_err, rot_err = jnp.sqrt(jnp.dot(e_p, e_p) + 1e-30), jnp.sqrt(jnp.dot(e_r, e_r) + 1e-30)
    converged = (pos_err <= config.pos_tol) & ((rot_err <= config.rot_tol) if use_rot else True)
    return IKResult(q, pos_err, rot_err, converged)


def solve_ik(
    robot: "Robot",
    frame: str,
    p_target: Float[Array, "*batch 3"],
    R_target: Float[Array, "*batch 3 3"] | None = None,
    *,
    q_init: Float[Array, "*batch nq"],
    active=None,
    config: IKConfig | None = None,
    lower: Float[Array, " nq"] | None = None,
    upper: Float[Array, " nq"] | None = None,
    **settings,
) -> IKResult:
    """Solve IK of ``frame`` for targets ``p_target[..., 3]`` (and ``R_target[..., 3, 3]``).

    The public entry point over `ik_one`: checks the shapes, broadcasts the leading dimensions
    of ``q_init[..., nq]`` (the seeds and the values of the inactive joints), ``p_target`` and
    ``R_target``, and vmaps. ``active`` lists the joint indices (or names) that may move
    (default: all). ``config`` (default `IKConfig()`), or its fields as keywords
    (``iterations=20``), sets the solver. Pure JAX: jit it with the robot as an argument.
    """
    if config is None:
        config = IKConfig(**settings)
    elif settings:
        config = config.replace(**settings)
    q_init = robot.check_q(q_init)
    dtype = q_init.dtype
    p_target = jnp.asarray(p_target, dtype)
    if active is None:
        active = tuple(range(robot.nq))
    active = np.array([robot.joint_index(a) if isinstance(a, str) else int(a) for a in active], int)
    if active.ndim != 1 or np.any((active < 0) | (active >= robot.nq)):
        raise ShapeError(f"active must list joint indices in [0, {robot.nq}) or names of {robot.joint_names}; got {active}")
    if p_target.shape[-1:] != (3,):
        raise ShapeError(f"p_target must have shape (..., 3); got {p_target.shape}")
    if R_target is not None and jnp.shape(R_target)[-2:] != (3, 3):
        raise ShapeError(f"R_target must have shape (..., 3, 3); got {jnp.shape(R_target)}")
    for name, bound in (("lower", lower), ("upper", upper)):
        if bound is not None and jnp.shape(bound) != (robot.nq,):
            raise ShapeError(f"{name} must have shape ({robot.nq},); got {jnp.shape(bound)}")
    batch = jnp.broadcast_shapes(q_init.shape[:-1], p_target.shape[:-1], () if R_target is None else jnp.shape(R_target)[:-2])
    q_b = jnp.broadcast_to(q_init, batch + (robot.nq,)).reshape(-1, robot.nq)
    p_b = jnp.broadcast_to(p_target, batch + (3,)).reshape(-1, 3)
    one = lambda q0, p, R: ik_one(robot, frame, active, q0, p, R, config, lower=lower, upper=upper)  # noqa: E731
    if R_target is None:
        out = jax.vmap(lambda q0, p: one(q0, p, None))(q_b, p_b)
    else:
        R_b = jnp.broadcast_to(jnp.asarray(R_target, dtype), batch + (3, 3)).reshape(-1, 3, 3)
        out = jax.vmap(one)(q_b, p_b, R_b)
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


#: golden-ratio increments of `spread_seeds` over the joint ranges
_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)


def spread_seeds(q0: Float[Array, " nq"], active, lower, upper, n_seeds: int) -> Float[Array, "n_seeds nq"]:
    """``n_seeds`` generic IK seeds for a robot without a closed form: ``q0`` first, then each
    ``active`` joint halfway between its ``q0`` value and a point spread over its range,

        q_s,j = (q0_j + lo_j + f_s,j (hi_j - lo_j)) / 2,   f_s,j = frac(s (j + 1) g),  g = (sqrt 5 - 1) / 2

    (an unlimited joint spreads over q0_j +- pi), within the limits. ``lower`` / ``upper`` are
    the robot's [nq] limits (-inf / +inf where unlimited). One target, pure jnp (vmap outside)."""
    dtype = q0.dtype
    active = jnp.asarray(active)
    lo, hi = jnp.asarray(lower, dtype)[active], jnp.asarray(upper, dtype)[active]
    finite = jnp.isfinite(lo) & jnp.isfinite(hi)
    base = q0[active]
    lo_f, hi_f = jnp.where(finite, lo, base - jnp.pi), jnp.where(finite, hi, base + jnp.pi)
    s = np.arange(1, n_seeds)[:, None]
    j = np.arange(active.shape[0])[None, :]
    frac = jnp.asarray(np.mod(s * (j + 1) * _GOLDEN, 1.0), dtype)  # [n_seeds - 1, n_active]
    spread = jnp.clip(0.5 * (base + lo_f + frac * (hi_f - lo_f)), lo_f, hi_f)
    seeds = jnp.broadcast_to(q0, (n_seeds, q0.shape[0]))
    return seeds.at[1:, active].set(spread)
