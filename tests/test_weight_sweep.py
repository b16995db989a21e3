"""Weight sweeps in one call (`joinjax.weight_sweep`): against Phase 2 planned once per weight
vector on a scene, against a brute-force numpy argmax, and the simplex against the evaluation's."""

from __future__ import annotations

from dataclasses import replace

import jax.numpy as jnp
import numpy as np
import pytest

from joinjax.base_pose import BasePoseConfig, BasePosePlanner, make_problem
from joinjax.errors import ShapeError
from joinjax.scene import OracleAnnotator
from joinjax.weight_sweep import WeightSweeper, WeightSweepError, best_per_weights, simplex_weights

SCENE, SEED = "pour", 0


@pytest.fixture(scope="module")
def scene_problem(join_planner, get_world):
    """The Phase-2 problem `JoinPlanner.drive` builds for the scene (and the world, observation)."""
    world = get_world(SCENE, SEED)
    obs = world.observe()
    annotation = OracleAnnotator(world).annotate(obs.rgb, obs.task)
    p_world_target, _, _ = join_planner.locate(obs, annotation)
    c = join_planner.config
    obstacles = world.collision_world(include_target=True)
    problem = make_problem(p_world_target, join_planner.anchor_tool_point(obs), obs.T_world_anchor_base,
                           obstacles, obs.q_complement,
                           buckets=((c.n_boxes, c.n_capsules), (c.n_body_boxes, c.n_body_capsules)),
                           camera=obs.intrinsics,
                           free_space=join_planner.free_space(obstacles, obs.q_complement[:2], p_world_target))  # fmt: skip
    return world, obs, problem


@pytest.fixture(scope="module")
def sweeper(join_planner):
    """One sweeper (one compilation) for the module: every call passes W = 28 weight vectors."""
    return WeightSweeper(join_planner.phase2)


W6 = simplex_weights(6)  # 28 weight vectors, corners and the centre (1/3, 1/3, 1/3) included


def test_the_sweep_picks_what_phase_two_picks_for_each_weight_vector(join_planner, scene_problem, sweeper):
    _, _, problem = scene_problem
    weights = W6
    result, sweep = sweeper(problem, weights)
    assert int(sweep.feasible_count) == int(result.feasible_count) > 0
    distinct = set()
    for k, w in enumerate(weights):
        planned = join_planner.phase2.plan(replace(problem, weights=jnp.asarray(w, problem.weights.dtype)))
        assert int(sweep.best[k]) == int(planned.best), (k, w)
        # two programs that XLA fuses differently: the same formulas to float32 rounding (a few ulp),
        # not bit for bit (the test session's XLA flags change the fusion: tests/conftest.py)
        assert float(sweep.score[k]) == pytest.approx(float(planned.score[planned.best]), rel=1e-6, abs=1e-7), (k, w)
        distinct.add(int(planned.best))
    assert len(distinct) > 1  # the weights matter on this scene: the test can tell a wrong row apart


def test_the_sweep_agrees_with_the_planner_end_to_end(join_planner, scene_problem, sweeper):
    world, obs, problem = scene_problem
    weights = W6.copy()
    weights[1] = (0.2, 0.4, 0.4)  # the default weights, not a simplex point at step 1/6
    result, sweep = sweeper(problem, weights)
    obstacles = world.collision_world(include_target=True)
    corners = [int(np.argmax(np.all(W6 == c, axis=1))) for c in np.eye(3)]
    for k in corners + [1]:
        w = weights[k]
        drive = join_planner.drive(obs, obstacles=obstacles, annotator=OracleAnnotator(world), weights=tuple(w))
        np.testing.assert_array_equal(np.asarray(result.candidates[sweep.best[k]]), drive.base.best_pose)


def test_new_weights_of_the_same_count_do_not_recompile(scene_problem, sweeper):
    _, _, problem = scene_problem
    sweeper(problem, W6)
    rng = np.random.default_rng(0)
    _, sweep = sweeper(problem, rng.dirichlet(np.ones(3), size=len(W6)))
    assert sweeper._solve._cache_size() == 1 and sweep.best.shape == (len(W6),)


def _numpy_best(terms, feasible, weights):
    """Brute force: every weight vector, every candidate, in float64."""
    best, score = [], []
    for w in weights:
        s = [w @ t if ok else -np.inf for t, ok in zip(terms, feasible)]
        best.append(int(np.argmax(s)))
        score.append(max(s))
    return np.array(best), np.array(score)


def test_best_per_weights_against_a_brute_force_argmax():
    rng = np.random.default_rng(1)
    terms = rng.uniform(0.0, 1.0, (2, 300, 3))  # two "grids", 300 candidates each
    feasible = rng.uniform(size=(2, 300)) < 0.3
    feasible[1, 250:] = False  # padding of a smaller grid
    weights = simplex_weights(20)
    sweep = best_per_weights(terms[..., 0], terms[..., 1], terms[..., 2], feasible, weights)
    for b in range(2):
        best, score = _numpy_best(terms[b], feasible[b], weights)
        np.testing.assert_array_equal(np.asarray(sweep.best[b]), best)
        np.testing.assert_allclose(np.asarray(sweep.score[b]), score, rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(sweep.feasible_count), feasible.sum(axis=1))
    # the best infeasible candidate is never chosen: make one infeasible candidate dominate
    terms[0, ~feasible[0]] = 2.0
    again = best_per_weights(terms[..., 0], terms[..., 1], terms[..., 2], feasible, weights)
    np.testing.assert_array_equal(np.asarray(again.best), np.asarray(sweep.best))


def test_nothing_feasible_scores_minus_infinity():
    z = np.zeros((1, 4))
    sweep = best_per_weights(z, z, z, np.zeros((1, 4), bool), simplex_weights(2))
    assert np.all(np.isneginf(np.asarray(sweep.score))) and int(sweep.feasible_count[0]) == 0


def test_simplex_is_the_evaluation_simplex():
    from joinjax.evaluation.cli import simplex_size
    from joinjax.evaluation.cli import simplex_weights as eval_simplex

    w = simplex_weights(20)
    assert w.shape == (simplex_size(0.05), 3) == (231, 3)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w, [eval_simplex(i, 0.05) for i in range(231)], atol=1e-10)
    assert len(simplex_weights(44)) >= 1000


def test_refinement_and_bad_shapes_are_errors(join_planner, scene_problem, sweeper):
    robot = join_planner.complement
    with pytest.raises(WeightSweepError, match="base_pose.refine"):
        WeightSweeper(BasePosePlanner(robot, BasePoseConfig(refine=True)))
    with pytest.raises(ShapeError, match=r"\[W, 3\]"):
        sweeper(scene_problem[2], np.ones(3))
    with pytest.raises(WeightSweepError, match="n_divisions"):
        simplex_weights(0)


def test_density_masks_are_the_coarser_grids_and_sweep_them(join_planner, scene_problem, sweeper):
    import jax

    from joinjax.base_pose import candidate_grid
    from joinjax.weight_sweep import density_masks, sweep_result

    candidate_grid = jax.jit(candidate_grid, static_argnums=2)  # as the planner runs it: one program per grid
    _, _, problem = scene_problem
    cfg = join_planner.phase2.cfg  # 11 x 11 points, 6 headings
    strides = ((1, 1), (2, 1), (1, 2), (1, 3), (5, 2), (10, 3))
    masks = density_masks(cfg, strides)
    fine = np.asarray(candidate_grid(problem.p_world_target, problem.T_world_anchor, cfg))
    for (k_xy, k_h), mask in zip(strides, masks):
        coarse = replace(cfg, spacing=cfg.spacing * k_xy, n_headings=cfg.n_headings // k_h)
        grid = np.asarray(candidate_grid(problem.p_world_target, problem.T_world_anchor, coarse))
        np.testing.assert_allclose(fine[mask], grid, atol=1e-5)  # the same candidates, in the same order
    result, _ = sweeper(problem, W6)
    sweep = sweep_result(result, W6, masks)
    terms = np.stack([np.asarray(result.s_d), np.asarray(result.s_oee), np.asarray(result.s_obase)], axis=-1)
    for d, mask in enumerate(masks):
        ok = (np.asarray(result.removed_by) == 0) & mask
        assert int(sweep.feasible_count[d]) == int(ok.sum())
        if not ok.any():  # a sparse sub-grid may hold no feasible pose: nothing is chosen
            assert np.all(np.isneginf(np.asarray(sweep.score[d])))
            continue
        best, score = _numpy_best(terms, ok, W6)
        chosen = np.asarray(sweep.best[d])
        assert np.all(ok[chosen])  # in this sub-grid and feasible
        np.testing.assert_allclose(np.einsum("wk,wk->w", W6, terms[chosen]), score, atol=1e-6)
        S = np.where(ok, W6 @ terms.T, -np.inf)
        gap = np.sort(S, axis=1)[:, -1] - np.sort(S, axis=1)[:, -2]
        clear = gap > 1e-5  # float32 sums vs float64: the same index wherever the winner is clear
        np.testing.assert_array_equal(chosen[clear], best[clear])
    assert int(np.sum(np.asarray(sweep.feasible_count) > 0)) >= 3  # and the sparsest rows hold none here
    with pytest.raises(WeightSweepError, match="must divide n_xy - 1 = 10"):
        density_masks(cfg, ((3, 1),))
