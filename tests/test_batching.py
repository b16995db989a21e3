"""`joinjax.batching.map_where` and the two phases' costly filters on the survivors of the cheap ones.

`map_where` against `jax.vmap` (every chunk size, nothing kept, everything kept). Phase 2:
`solve_base_pose` runs the arm / visibility stage only on the candidates that pass the footprint
and reach filters (`base_pose.view_stage_survivors`), checked against the one-candidate kernel that
runs both stages on every candidate (`base_pose._evaluate_candidate`, vmapped): same verdicts,
scores and clearances wherever the stage ran (several steps of 7 candidates, a partial last one
included), and on grids where nothing, or every reachable candidate, survives; its footprint
culled to one box and one capsule per candidate, so that the whole-world fallback
(`base_pose.footprint_uncertified`) runs on many of them. Phase 3: the arm
clearance where filters 1-3 pass is `grasp.arm_clearance` of that candidate, NaN elsewhere; filters
2-5 and the ranking where filter 1 passes (`grasp.grasp_stage`, in steps of the default
``ik_chunk``) are those of every candidate evaluated in one vmap (``ik_chunk`` = 0), NaN elsewhere."""

from __future__ import annotations

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import joinjax
from joinjax import base_pose
from joinjax.base_pose import BasePoseConfig, BasePosePlanner, make_problem
from joinjax.batching import map_where
from joinjax.collision import CollisionWorld

CFG = BasePoseConfig(extent=0.9, spacing=0.15, n_headings=6)  # 13 x 13 x 6 = 1014 candidates

pytestmark = pytest.mark.x64  # two float64 evaluations of the same formulas, compared at 1e-9


@pytest.mark.parametrize("chunk", [1, 3, 10, 64])
@pytest.mark.parametrize("kept", ["some", "none", "all"])
def test_map_where_is_vmap_where_kept_and_fill_elsewhere(chunk, kept):
    rng = np.random.default_rng(chunk)
    x = rng.normal(size=(10, 3))
    mask = {"some": rng.random(10) < 0.5, "none": np.zeros(10, bool), "all": np.ones(10, bool)}[kept]
    if kept == "some":
        mask[[0, 9]] = [False, True]  # a kept last row, a skipped first one
    fn = lambda row: (jnp.sum(row[0] ** 2), row[1] * 2.0)  # noqa: E731
    fill = (np.full(10, -1.0), np.zeros((10, 3)))
    got = jax.jit(lambda m, a, b: map_where(fn, m, (a, b), fill, chunk))(mask, x, x + 1.0)
    want = jax.vmap(fn)((x, x + 1.0))
    for g, w, f in zip(got, want, fill):
        np.testing.assert_allclose(np.asarray(g)[mask], np.asarray(w)[mask], rtol=1e-12)
        np.testing.assert_array_equal(np.asarray(g)[~mask], f[~mask])


def _problem(stretch, *, clutter=True):
    """A table (top at 0.75 m, one leg) with the target above it, a user and an anchor arm beside
    it; ``clutter=False``: only a post 8 m away (every reachable candidate survives filter 1)."""
    boxes = [(np.array([0.0, 0.0, 0.725]), np.eye(3), np.array([0.6, 0.4, 0.025]), "environment"),
             (np.array([0.0, 0.0, 0.35]), np.eye(3), np.array([0.05, 0.05, 0.35]), "environment")] if clutter else [
        (np.array([8.0, 0.0, 0.5]), np.eye(3), np.array([0.05, 0.05, 0.5]), "environment")]  # fmt: skip
    caps = [(np.array([-0.2, -0.85, 0.5]), np.array([-0.2, -0.85, 1.3]), 0.25, "user"),
            (np.array([0.1, -0.55, 0.75]), np.array([0.15, -0.3, 0.85]), 0.05, "anchor")] if clutter else []  # fmt: skip
    world = CollisionWorld.build(boxes, caps).padded(4, 4)
    T_world_anchor = np.eye(4)
    T_world_anchor[:3, 3] = [0.1, -0.6, 0.7]
    return make_problem([0.1, -0.1, 0.85], [0.15, -0.3, 0.85], T_world_anchor, world, stretch.home)


@pytest.fixture(scope="module")
def stretch():
    return joinjax.load_robot("stretch3")


#: the survivor stage in steps of 7 candidates; the footprint culled to the nearest box and capsule,
#: so that its whole-world fallback runs often, in steps of 5 (`base_pose.footprint_uncertified`)
PLANNER_CFG = replace(CFG, view_chunk=7, footprint_cull=1, footprint_chunk=5)


@pytest.fixture(scope="module")
def planner(stretch):
    """Phase 2 at `PLANNER_CFG` (one compiled program for the module)."""
    return BasePosePlanner(stretch, PLANNER_CFG)


@pytest.fixture(scope="module")
def every_candidate(stretch):
    """Both stages on every candidate (the one-candidate kernel vmapped over the grid), jitted."""
    model = base_pose.complement_model(stretch)

    @jax.jit
    def run(problem):
        grid = base_pose.candidate_grid(problem.p_world_target, problem.T_world_anchor, CFG)
        return jax.vmap(lambda pose: base_pose._evaluate_candidate(model, CFG, problem, pose))(grid)

    return run


def _check_same(result, full):
    removed = np.asarray(result.removed_by)
    np.testing.assert_array_equal(removed, np.asarray(full.removed_by))
    viewed = (removed != 1) & (removed != 2)
    for name, ours, theirs in (("s_d", result.s_d, full.s_d), ("s_oee", result.s_oee, full.s_oee),
                               ("s_obase", result.s_obase, full.s_obase), ("reach_err", result.reach_err, full.reach_err),
                               ("d_footprint", result.d_footprint, full.d_footprint)):  # fmt: skip
        np.testing.assert_allclose(np.asarray(ours), np.asarray(theirs), atol=1e-9, err_msg=name)
    d_arm = np.asarray(result.d_arm)
    assert np.array_equal(np.isnan(d_arm), ~viewed)  # NaN exactly where the stage did not run
    np.testing.assert_allclose(d_arm[viewed], np.asarray(full.d_arm)[viewed], atol=1e-9)
    np.testing.assert_allclose(np.asarray(result.q_reach)[viewed], np.asarray(full.q_view)[viewed], atol=1e-9)
    feasible = removed == 0
    np.testing.assert_allclose(np.asarray(result.score)[feasible], np.asarray(full.score)[feasible], atol=1e-9)
    assert np.all(np.isneginf(np.asarray(result.score)[~feasible]))
    return viewed


def test_the_survivor_stage_equals_both_stages_on_every_candidate(stretch, planner, every_candidate):
    problem = _problem(stretch)
    result = planner.solve(problem)
    viewed = _check_same(result, every_candidate(problem))
    counts = result.counts()
    # the case is not vacuous: the footprint and reach remove some, the arm or view stage runs on
    # several steps of 7 candidates, a partial last one included, and some candidates survive all
    assert counts["collision"] > 0 and counts["reach"] > 0 and counts["feasible"] > 0
    assert viewed.sum() > 7 and viewed.sum() % 7 != 0
    assert int(result.best) == int(np.argmax(np.asarray(result.score)))
    # and the footprint's cull is not vacuous either: its fallback ran on several steps of 5 and
    # the bound certified the others (the whole-world distances above are therefore both kinds)
    model = base_pose.complement_model(stretch)
    reach = jax.jit(lambda pr: jax.vmap(lambda pose: base_pose._reach_stage(model, PLANNER_CFG, pr, pose, cull=True))(
        base_pose.candidate_grid(pr.p_world_target, pr.T_world_anchor, PLANNER_CFG)))(problem)  # fmt: skip
    unsure = int(np.sum(~np.asarray(reach.foot_sure)))
    assert 5 < unsure < 0.9 * CFG.n_candidates and unsure % 5 != 0, unsure  # a partial last step included
    assert np.all(np.asarray(reach.d_footprint) >= np.asarray(result.d_footprint) - 1e-12)  # the cull's: never nearer


def test_no_survivor_and_an_obstacle_free_floor(stretch, planner, every_candidate):
    # out of reach from everywhere: no candidate reaches the stage, which then never runs
    far = _problem(stretch)
    far = replace(far, p_world_target=np.array([0.1, -0.1, 3.0]))
    result = planner.solve(far)
    assert result.counts()["feasible"] == 0 and np.all(np.isnan(np.asarray(result.d_arm)))
    _check_same(result, every_candidate(far))
    # nothing near the floor: every reachable candidate reaches the stage (many steps of 7)
    free = _problem(stretch, clutter=False)
    result = planner.solve(free)
    viewed = _check_same(result, every_candidate(free))
    assert result.counts()["collision"] == 0 and viewed.sum() > 7 * 10


@pytest.fixture(scope="module")
def pour_phase3(join_planner, get_world):
    """(the session planner's Phase 3, the Phase-3 problem its plan of `pour` seed 0 builds)."""
    from joinjax.planner import plan_scene

    phase3, captured = join_planner.phase3, {}
    plan = phase3.plan

    def spy(problem):
        captured["problem"] = problem
        return plan(problem)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(phase3, "plan", spy)
        plan_scene(get_world("pour", 0), join_planner)
    return phase3, captured["problem"]


@pytest.mark.x64(False)
def test_phase3_checks_the_arm_where_filters_1_to_3_pass(pour_phase3):
    from joinjax.grasp import arm_clearance

    phase3, problem = pour_phase3
    res = phase3.solve(problem)
    removed = np.asarray(res.removed_by)
    checked = ~np.isin(removed, (1, 2, 3))
    assert 0 < checked.sum() < len(removed)  # both kinds present
    d = np.asarray(res.arm_clearance)
    assert np.array_equal(np.isnan(d), ~checked)
    every = jax.jit(jax.vmap(lambda q, pr: arm_clearance(phase3.model, phase3.cfg, pr, q), in_axes=(0, None)))
    np.testing.assert_allclose(d[checked], np.asarray(every(res.q_star_base, problem))[checked], atol=1e-6)


@pytest.mark.x64(False)
def test_phase3_runs_filters_2_to_5_where_the_gripper_clears_the_cloud(pour_phase3):
    from joinjax.grasp import FILTERS, GraspPlanner

    phase3, problem = pour_phase3
    every = GraspPlanner(phase3.robot, replace(phase3.cfg, ik_chunk=0)).solve(problem)
    kept = ~np.asarray(every.collision)
    assert 0 < kept.sum() < len(kept)  # both kinds
    assert np.all(np.isfinite(np.asarray(every.pos_err)))  # ik_chunk = 0: every candidate's values
    res = phase3.solve(problem)
    for name in ("removed_by", "n_colliding", "collision", "best", "feasible_count"):
        np.testing.assert_array_equal(np.asarray(getattr(res, name)), np.asarray(getattr(every, name)), err_msg=name)
    conv = np.asarray(res.ik_converged)
    np.testing.assert_array_equal(conv[kept], np.asarray(every.ik_converged)[kept])
    assert not conv[~kept].any()
    for name in ("pos_err", "rot_err", "q_star", "q_star_base", "w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task",
                 "base_clearance"):  # fmt: skip
        got, want = np.asarray(getattr(res, name)), np.asarray(getattr(every, name))
        np.testing.assert_allclose(got[kept], want[kept], rtol=1e-5, atol=1e-6, err_msg=name)
        assert np.isnan(got[~kept]).all(), name
    assert not phase3.cfg.rollout  # a filter that is off keeps its constants on every candidate
    np.testing.assert_array_equal(np.asarray(res.rollout_completion), 1.0)
    np.testing.assert_array_equal(np.asarray(res.rollout_base_travel), 0.0)
    score, want = np.asarray(res.score), np.asarray(every.score)
    np.testing.assert_array_equal(np.isfinite(score), np.isfinite(want))
    np.testing.assert_allclose(score[np.isfinite(want)], want[np.isfinite(want)], rtol=1e-6)
    assert (np.asarray(every.removed_by)[~kept] == FILTERS.index("gripper_collision")).all()


@pytest.mark.x64(False)
@pytest.mark.parametrize("x64", [False, True])
@pytest.mark.parametrize("rollout", [False, True])
def test_the_moot_fill_has_the_stage_s_shapes_and_dtypes(pour_phase3, rollout, x64):
    # `map_where` scatters the stage's rows into the fill: a fill of another dtype would cast them
    # silently. Shapes only (`jax.eval_shape`: nothing compiled), in float32 and in float64.
    from joinjax import grasp

    phase3, problem = pour_phase3
    cfg = replace(phase3.cfg, rollout=rollout)
    f = np.float64 if x64 else np.float32
    with jax.enable_x64(x64):
        i = np.int64 if x64 else np.int32  # every leaf in the precision's own dtypes, as make_problem gives them
        kind = lambda a: np.asarray(a).dtype  # noqa: E731
        problem = jax.tree.map(lambda a: np.asarray(a, f) if np.issubdtype(kind(a), np.floating)
                               else np.asarray(a, i) if np.issubdtype(kind(a), np.integer) else a, problem)  # fmt: skip
        model = grasp.GraspPlanner(phase3.robot, cfg).model if x64 else phase3.model  # built in its precision
        R, a, phi = grasp.grasp_candidates(jnp.asarray(problem.p_base_target), cfg, model.gripper.one_sided)
        q_base = jnp.asarray(problem.q_nominal)
        stage = jax.eval_shape(jax.vmap(lambda row: grasp.grasp_stage(model, cfg, problem, q_base, *row, defer_arm=True)),
                               (R, a, phi))  # fmt: skip
        fill = grasp._moot(cfg, R.shape[0], q_base.shape[0], q_base.dtype)
        assert q_base.dtype == f and stage.w_task.dtype == f  # the case is the precision it names
        for name in grasp.GraspStage._fields:
            want, got = getattr(stage, name), getattr(fill, name)
            assert (got.shape, got.dtype) == (want.shape, want.dtype), name
    assert not np.asarray(fill.converged).any() and np.isnan(np.asarray(fill.w_task)).all()
    assert np.isposinf(np.asarray(fill.d_arm)).all()
    if rollout:  # computed where the stage runs: NaN elsewhere
        assert np.isnan(np.asarray(fill.completion)).all() and np.isnan(np.asarray(fill.travel)).all()
    else:
        assert (np.asarray(fill.completion) == 1).all() and (np.asarray(fill.travel) == 0).all()


@pytest.mark.x64(False)
def test_the_chunks_and_the_footprint_cull_must_be_in_range():
    with pytest.raises(ValueError, match="view_chunk must be >= 1"):
        BasePoseConfig(view_chunk=0)
    for bad in ({"footprint_cull": -1}, {"footprint_chunk": 0}):
        with pytest.raises(ValueError, match="footprint_cull must be >= 0 .* footprint_chunk >= 1"):
            BasePoseConfig(**bad)
    from joinjax.grasp import GraspConfig

    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="ik_chunk must be an integer >= 0"):
            GraspConfig(ik_chunk=bad)
