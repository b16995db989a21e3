"""Phase-2 weight sweeps in one call: the best base pose for each of W weight vectors.

The three terms of S = w_d S_d + w_oee S_oee + w_obase S_obase (paper eq. 1) and every filter
of Phase 2 (`joinjax.base_pose`) are independent of the weights, so a sweep over the weight
simplex needs the grid evaluated once and then, per weight vector w_k,

    S_k = w_k,d S_d + w_k,oee S_oee + w_k,obase S_obase        ([W, 3] x [3, N])
    best_k = argmax_i  where(feasible_i, S_k,i, -inf)

which is what `JoinPlanner.plan(..., weights=w_k)` picks in Phase 2, for every k at once
(`best_per_weights`; `WeightSweeper` is the Phase-2 solve and the sweep behind one jitted call).
The scores are formed with `joinjax.scores.base_pose_score`, the kernel's own formula, so each
row is the same arithmetic as that weight vector's plan. Refinement (``BasePoseConfig.refine``)
moves a pose along S's gradient, which depends on the weights: a sweep is of the grid only.

    sweeper = WeightSweeper(planner.phase2)
    result, sweep = sweeper(problem, simplex_weights(20))     # 231 weight vectors, one call
    sweep.best[k]                                             # candidate index of weight vector k

Grid densities: a grid of spacing s and H headings holds the grids of spacing k s and H / h
headings (k dividing n_xy - 1, h dividing H) as the sub-lattices of every k-th point and h-th
heading, so `density_masks` turns one evaluation of the finest grid into D coarser ones too:
``sweeper(problem, weights, masks)`` gives the best of every (density, weight vector), [D, W].
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from joinjax import scores
from joinjax.base_pose import BasePosePlanner, BasePoseProblem, BasePoseResult, solve_base_pose
from joinjax.errors import JoinError, ShapeError


class WeightSweepError(JoinError, ValueError):
    """A weight sweep that cannot stand for the per-weight plans (the message names the field)."""


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class WeightSweep:
    """The Phase-2 choice of every weight vector of a sweep (leading batch dims of the terms kept)."""

    weights: jax.Array  # [W, 3] (w_d, w_oee, w_obase)
    best: jax.Array  # [..., W] candidate index (0 where nothing is feasible; see feasible_count)
    score: jax.Array  # [..., W] S of the best candidate (-inf where nothing is feasible)
    feasible_count: jax.Array  # [...] feasible candidates (the same for every weight vector)


def simplex_weights(n_divisions: int) -> np.ndarray:
    """Every weight vector (i, j, n - i - j) / n of the simplex, n = ``n_divisions``, ordered by
    i then j: [(n + 1)(n + 2) / 2, 3] (the order of `joinjax.evaluation.cli.simplex_weights`)."""
    n = int(n_divisions)
    if n < 1:
        raise WeightSweepError(f"n_divisions must be >= 1 (the simplex step is 1 / n_divisions), got {n_divisions}")
    return np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)], np.float64) / n


def density_masks(cfg, strides) -> np.ndarray:
    """[D, N] masks of the sub-grids of ``cfg``'s grid (`joinjax.base_pose.candidate_grid`):
    ``strides`` = ((k_xy, k_heading), ...); row d keeps every k_xy-th grid point along x and y
    and every k_heading-th heading, i.e. the grid of spacing k_xy * cfg.spacing and
    cfg.n_headings / k_heading headings (same extent). Each stride must divide the grid."""
    n_xy, n_h = cfg.n_xy, cfg.n_headings
    ix, iy, ih = np.meshgrid(np.arange(n_xy), np.arange(n_xy), np.arange(n_h), indexing="ij")
    rows = []
    for k_xy, k_h in strides:
        if k_xy < 1 or (n_xy - 1) % k_xy or k_h < 1 or n_h % k_h:
            raise WeightSweepError(
                f"density stride ({k_xy}, {k_h}) does not divide the grid: k_xy must divide n_xy - 1 = {n_xy - 1} "
                f"(the grid's {n_xy} points per axis) and k_heading must divide n_headings = {n_h}"
            )
        rows.append(((ix % k_xy == 0) & (iy % k_xy == 0) & (ih % k_h == 0)).ravel())
    return np.stack(rows)


def best_per_weights(s_d, s_oee, s_obase, feasible, weights) -> WeightSweep:
    """Argmax of S_k = w_k . (S_d, S_oee, S_obase) over the feasible candidates, per weight vector.

    ``s_d``, ``s_oee``, ``s_obase``, ``feasible``: [..., N] (any leading batch, e.g. several
    scenes or grids padded to one N with ``feasible`` False); ``weights``: [W, 3]. Pure JAX.
    """
    weights = jnp.asarray(weights)
    if weights.ndim != 2 or weights.shape[-1] != 3:
        raise ShapeError(f"weights must have shape [W, 3] (w_d, w_oee, w_obase per row), got {weights.shape}")
    w = weights.astype(jnp.result_type(s_d)).T[:, :, None]  # [3, W, 1]: w[0] is w_d per row
    S = scores.base_pose_score(s_d[..., None, :], s_oee[..., None, :], s_obase[..., None, :], w)  # [..., W, N]
    S = jnp.where(feasible[..., None, :], S, -jnp.inf)
    best = jnp.argmax(S, axis=-1)
    return WeightSweep(weights=weights, best=best, score=jnp.max(S, axis=-1), feasible_count=jnp.sum(feasible, axis=-1))


def sweep_result(result: BasePoseResult, weights, masks=None) -> WeightSweep:
    """`best_per_weights` on the candidates of one Phase-2 result (its ``removed_by`` as the
    mask), per weight vector [W], or per row of ``masks`` [D, N] and weight vector [D, W]."""
    feasible = result.removed_by == 0
    if masks is not None:
        feasible = feasible[None] & masks
    return best_per_weights(result.s_d, result.s_oee, result.s_obase, feasible, weights)


class WeightSweeper:
    """Phase 2's grid, filters and terms, then the best candidate of every weight vector, in one
    jitted call: ``sweeper(problem, weights [W, 3], masks [D, N] = None) -> (BasePoseResult,
    WeightSweep)``; with ``masks`` (e.g. `density_masks`) the sweep is [D, W], one row per mask.

    Compiled once per (Phase-2 config, world bucket, W, D); ``problem.weights`` is not used (the
    result's ``score`` / ``best`` are those of ``weights[0]``, the rest is weight-free).
    """

    def __init__(self, phase2: BasePosePlanner):
        if phase2.cfg.refine:
            raise WeightSweepError(
                "base_pose.refine is on: refinement follows S's gradient, which depends on the weights, so one grid "
                "evaluation cannot stand for every weight vector; sweep with refine=False"
            )
        self.phase2 = phase2
        model, cfg = phase2.model, phase2.cfg

        def solve(problem: BasePoseProblem, weights, masks):
            problem = _with_weights(problem, weights[0].astype(problem.weights.dtype))
            result = solve_base_pose(model, cfg, problem)
            return result, sweep_result(result, weights, masks)

        self._solve = jax.jit(solve)

    def __call__(self, problem: BasePoseProblem, weights, masks=None) -> tuple[BasePoseResult, WeightSweep]:
        weights = jnp.asarray(weights, problem.weights.dtype)
        if weights.ndim != 2 or weights.shape[-1] != 3 or weights.shape[0] < 1:
            raise ShapeError(f"weights must have shape [W, 3] with W >= 1, got {weights.shape}")
        if masks is not None:
            masks = jnp.asarray(masks, bool)
            n = self.phase2.cfg.n_candidates
            if masks.ndim != 2 or masks.shape[1] != n:
                raise ShapeError(f"masks must have shape [D, {n}] (one row per sub-grid of the {n} candidates), got {masks.shape}")
        return self._solve(problem, weights, masks)


def _with_weights(problem: BasePoseProblem, w) -> BasePoseProblem:
    from dataclasses import replace

    return replace(problem, weights=w)
