"""Every score of the JOIN paper: one pure function each, its formula in the docstring.

Each function is written for ONE candidate (the planner vmaps it over its grids) and also
broadcasts, NumPy-gufunc style (`jax.numpy.vectorize`), over leading batch axes of its array
arguments: ``distance_score(p_bases[N, 3], p_target[3])`` gives N scores, the same as a vmap or
a loop. Scalar parameters (``delta_star``, ``sigma_d``, ``t``, ``damping``) are not broadcast.
Arrays are world-frame unless the name says otherwise. Phase 2 (base pose, paper eqs. (1)-(4))
works in the workspace XY plane; Phase 3 (grasp, eqs. (5)-(8)) on Jacobians at the IK solution.
Degenerate directions (a zero vector where a direction is needed) give a cosine of 0, i.e. the
neutral score 1/2, and a zero task direction a manipulability of 0 (all with finite gradients).
"""

from __future__ import annotations

import functools
import inspect

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

#: (beta_v, beta_w) per Phase-1 motion type (paper Section 4.3)
MOTION_BETAS = {
    "linear": (1.0, 0.0),
    "mixed_linear": (0.7, 0.3),
    "balanced": (0.5, 0.5),
    "mixed_rotational": (0.3, 0.7),
    "rotational": (0.0, 1.0),
}
#: (w_d, w_oee, w_obase), paper eq. (1)
DEFAULT_WEIGHTS = (0.30, 0.35, 0.35)
DELTA_STAR = 0.6  # m, centre of the Stretch's reachable range
SIGMA_D = 0.20  # m
RUNWAY_T = 1.0  # s

_EPS = 1e-9


def _broadcasting(signature: str, scalars: tuple[str, ...] = ()):
    """Make a one-candidate score broadcast over leading axes (`jax.numpy.vectorize` with the gufunc
    ``signature`` of its array arguments); the arguments named in ``scalars`` pass through as they
    are (Python floats stay Python floats, so a single candidate traces exactly as before)."""

    def wrap(fn):
        sig = inspect.signature(fn)
        excluded = frozenset(i for i, name in enumerate(sig.parameters) if name in scalars)
        vectorized = jnp.vectorize(fn, signature=signature, excluded=excluded)

        @functools.wraps(fn)
        def scored(*args, **kwargs):
            bound = sig.bind(*args, **kwargs)
            bound.apply_defaults()
            return vectorized(*bound.args)

        return scored

    return wrap


def _cosine(a, b):
    """cos(angle(a, b)); 0 when either vector is (numerically) zero (with finite gradients)."""
    sa, sb = jnp.dot(a, a), jnp.dot(b, b)
    ok = (sa > _EPS**2) & (sb > _EPS**2)
    # double-where: the untaken branch must not see sqrt(0), whose gradient is inf
    denom = jnp.sqrt(jnp.where(ok, sa, 1.0) * jnp.where(ok, sb, 1.0))
    return jnp.where(ok, jnp.clip(jnp.dot(a, b) / denom, -1.0, 1.0), 0.0)


def _xy(v):
    return v[..., :2]


@_broadcasting("(3),(3)->()", scalars=("delta_star", "sigma_d"))
def distance_score(p_world_base: Float[Array, "*batch 3"], p_world_target: Float[Array, "*batch 3"], delta_star=DELTA_STAR, sigma_d=SIGMA_D) -> Float[Array, "*batch"]:
    """S_d = exp(-(delta - delta*)^2 / sigma_d^2), delta = ||(p* - p_base)_xy||   (paper eq. 2).

    ``p_world_base`` is the base origin (its z is ignored, as is the target's).
    """
    dxy = _xy(p_world_target) - _xy(p_world_base)
    delta = jnp.sqrt(jnp.dot(dxy, dxy) + 1e-30)
    return jnp.exp(-((delta - delta_star) ** 2) / sigma_d**2)


@_broadcasting("(3),(3),(3)->()")
def ee_opposition_score(p_world_target: Float[Array, "*batch 3"], p_world_anchor_ee: Float[Array, "*batch 3"], p_world_ee: Float[Array, "*batch 3"]) -> Float[Array, "*batch"]:
    """S_o,ee = 1/2 (1 + cos angle(p* - p_A_ee, p_ee - p*)), all projected on XY   (paper eq. 3).

    1 when the complement's end effector sits on the far side of the target from the anchor's,
    0 when both approach from the same side. joinjax passes the complement's wrist (not the grasp
    centre, which sits on p* at the reach configuration) as ``p_world_ee``.
    """
    return 0.5 * (1.0 + _cosine(_xy(p_world_target - p_world_anchor_ee), _xy(p_world_ee - p_world_target)))


@_broadcasting("(3),(4,4)->(3)")
def mirrored_anchor_vector(p_world_target: Float[Array, "*batch 3"], T_world_anchor: Float[Array, "*batch 4 4"]) -> Float[Array, "*batch 3"]:
    """v~ = R_world_anchor diag(1, -1, 1) p*_anchor: the anchor-base-to-target vector mirrored
    across the anchor's forward (x) axis, in world axes (paper, before eq. 4)."""
    R, t = T_world_anchor[:3, :3], T_world_anchor[:3, 3]
    p_anchor_target = R.T @ (p_world_target - t)
    return R @ (jnp.asarray([1.0, -1.0, 1.0], p_anchor_target.dtype) * p_anchor_target)


@_broadcasting("(3),(3),(4,4)->()")
def base_opposition_score(p_world_target: Float[Array, "*batch 3"], p_world_base: Float[Array, "*batch 3"], T_world_anchor: Float[Array, "*batch 4 4"]) -> Float[Array, "*batch"]:
    """S_o,base = 1/2 (1 + cos angle(v~, p* - p_base)) on XY, v~ from `mirrored_anchor_vector`
    (paper eq. 4): 1 when the complement base sees the target as the anchor's mirror image."""
    v = mirrored_anchor_vector(p_world_target, T_world_anchor)
    return 0.5 * (1.0 + _cosine(_xy(v), _xy(p_world_target - p_world_base)))


def base_pose_score(s_d: Float[Array, "*batch"], s_oee: Float[Array, "*batch"], s_obase: Float[Array, "*batch"], weights: Float[Array, "3"]) -> Float[Array, "*batch"]:
    """S = w_d S_d + w_oee S_oee + w_obase S_obase   (paper eq. 1)."""
    return weights[0] * s_d + weights[1] * s_oee + weights[2] * s_obase


@_broadcasting("(3)->(3)")
def unit_direction(d: Float[Array, "*batch 3"]) -> Float[Array, "*batch 3"]:
    """d^ = d / ||d||, or 0 where ||d|| <= 1e-9 (no direction): the unit task direction of eqs. (5)-(7).

    Its gradient is finite at d = 0 (zero there): the norm is taken of a squared length kept off 0."""
    sq = jnp.dot(d, d)
    ok = sq > 1e-18  # ||d|| > 1e-9
    return jnp.where(ok, d / jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


@_broadcasting("(3,n),(3)->()")
def directional_manipulability(J_part: Float[Array, "*batch 3 n"], d: Float[Array, "*batch 3"]) -> Float[Array, "*batch"]:
    """w_dir = sqrt(d^T J J^T d^) = ||J^T d^||, d^ = `unit_direction` (d): the manipulability
    ellipsoid's length along the direction ``d`` (paper eq. 5; a ``d`` of any length is its unit
    direction, a zero ``d`` gives 0). ``J_part`` is J_p (3 x n) for a linear direction and J_r for
    an angular axis, in the same frame as ``d``."""
    v = J_part.T @ unit_direction(d)
    sq = jnp.dot(v, v)
    ok = sq > 0.0  # exactly 0 for a zero d or J (double-where: a finite gradient there too)
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


def combined_manipulability(J: Float[Array, "*batch 6 n"], d_linear: Float[Array, "*batch 3"] | None,
                            d_angular: Float[Array, "*batch 3"] | None, beta_v, beta_w) -> Float[Array, "*batch"]:  # fmt: skip
    """w_cmb = beta_v w_dir(d_v; J_p) + beta_w w_dir(d_w; J_r)   (paper eq. 6), J = [J_p; J_r].

    A direction that is absent (None: the paper's d_w = {0} of a linear task, or no d_v for a
    rotational one) drops its term, so w_cmb = w_dir of the one given; its beta must then be 0
    (a concrete beta > 0 raises ValueError; under jit ``GraspPlanner.make_problem`` checks it).
    """
    terms = []
    for name, d, beta, rows in (("d_linear", d_linear, beta_v, J[..., :3, :]), ("d_angular", d_angular, beta_w, J[..., 3:, :])):
        if d is None:
            _check_absent(name, beta)
        else:
            terms.append(beta * directional_manipulability(rows, d))
    return sum(terms[1:], terms[0]) if terms else jnp.zeros(J.shape[:-2], J.dtype)


def _check_absent(name, beta):
    try:
        b = float(beta)
    except (TypeError, jax.errors.ConcretizationTypeError):
        return  # traced: the caller's problem checks it
    if b > 0:
        raise ValueError(f"combined_manipulability: {name} is None but its beta is {b:g}; give the direction or a beta of 0")


@_broadcasting("(m,n),(m)->(n)", scalars=("damping",))
def task_joint_velocity(J: Float[Array, "*batch m n"], twist: Float[Array, "*batch m"], damping=1e-3) -> Float[Array, "*batch n"]:
    """qdot = (J^T J + lambda^2 I_n)^-1 J^T xi = J^T (J J^T + lambda^2 I_m)^-1 xi: the damped
    pseudo-inverse of J on the task twist (the least-squares J^+ xi as lambda -> 0).

    Solved as the least-squares problem it is, min ||J qdot - xi||^2 + lambda^2 ||qdot||^2, by a QR
    factorisation of the stacked [J; lambda I_n] (whose smallest singular value is >= lambda), not
    by the normal equations, which square J's condition number. At float32, on 300 random
    full-rank 6 x 6 Jacobians the largest error against float64 is 1.6e-4 of |qdot| (the normal
    equations: 21 of them over 1 %, one x2.7 off); a rank-deficient J (a singular wrist) gives
    finite speeds where the normal equations gave NaN or inf. Along J's null directions float32's
    own rounding of J still moves the damped answer (by ~eps ||J|| / lambda^2): no float32 solve
    does better at this lambda. Any m, n.
    """
    m, n = J.shape
    A = jnp.concatenate([J, damping * jnp.eye(n, dtype=J.dtype)], axis=0)  # [m + n, n]
    b = jnp.concatenate([twist, jnp.zeros(n, J.dtype)])
    Q, R = jnp.linalg.qr(A)  # reduced: Q [m + n, n], R [n, n] upper triangular, nonsingular
    return jax.scipy.linalg.solve_triangular(R, Q.T @ b, lower=False)


@_broadcasting("(n),(n),(n),(n)->()")
def time_to_limit(q: Float[Array, "*batch n"], qdot: Float[Array, "*batch n"], lower: Float[Array, "*batch n"],
                  upper: Float[Array, "*batch n"]) -> Float[Array, "*batch"]:  # fmt: skip
    """Delta_limit = min_i max(t_i, 0), t_i = (upper_i - q_i)/qdot_i if qdot_i > 1e-12,
    (lower_i - q_i)/qdot_i if qdot_i < -1e-12, +inf if |qdot_i| <= 1e-12 (the task does not move
    the joint) or the joint is unlimited in that direction. A joint at (or past) the limit it moves
    toward has t_i = 0; one moving away from a limit it sits at does not bind. A joint whose q_i or
    qdot_i is NaN binds at once (t_i = 0): a runway that cannot be computed is not an ample one."""
    tiny = 1e-12
    t_up = jnp.where(qdot > tiny, (upper - q) / jnp.where(qdot > tiny, qdot, 1.0), jnp.inf)
    t_lo = jnp.where(qdot < -tiny, (lower - q) / jnp.where(qdot < -tiny, qdot, -1.0), jnp.inf)
    t = jnp.minimum(jnp.where(jnp.isfinite(upper), t_up, jnp.inf), jnp.where(jnp.isfinite(lower), t_lo, jnp.inf))
    t = jnp.where(jnp.isnan(t) | jnp.isnan(q) | jnp.isnan(qdot), 0.0, t)
    return jnp.min(jnp.maximum(t, 0.0))


@_broadcasting("(n),(m,n),(m),(n),(n)->()", scalars=("t", "damping"))
def runway_penalty(q: Float[Array, "*batch n"], J: Float[Array, "*batch m n"], twist: Float[Array, "*batch m"],
                   lower: Float[Array, "*batch n"], upper: Float[Array, "*batch n"], t=RUNWAY_T, damping=1e-3
                   ) -> Float[Array, "*batch"]:  # fmt: skip
    """sigma = tanh(Delta_limit / t), Delta_limit = `time_to_limit` of qdot = J^+ xi   (paper eq. 7).

    ``twist`` = [beta_v d^_v; beta_w d^_w] (unit directions, `unit_direction`; `joinjax.grasp.rank_grasp`); ``q``, ``lower``, ``upper`` are the joints of J's
    columns. sigma -> 1 with ample travel, -> 0 at a limit the task motion drives into.
    """
    delta = time_to_limit(q, task_joint_velocity(J, twist, damping), lower, upper)
    return jnp.tanh(delta / t)


def task_score(w_cmb: Float[Array, "*batch"], sigma: Float[Array, "*batch"]) -> Float[Array, "*batch"]:
    """w_task = w_cmb * sigma   (paper, below eq. 7; eq. 8 is its argmax over the candidates)."""
    return w_cmb * sigma
