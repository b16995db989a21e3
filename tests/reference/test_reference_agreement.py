"""The JAX planner against its numpy + Pinocchio reference (`joinjax.reference`), float64.

Same formulas, filters, seeds and tolerances, independent kinematics (Pinocchio on our MJCF):
per-candidate scores agree to 1e-5, filter verdicts agree except at knife edges (within 1e-6
of a threshold, asserted), and both pick the same base pose and grasp. Scenes: the constructed
tabletop of tests/test_base_pose.py and simulated scenes (`joinjax.scene.build_world`), their
problems built as `joinjax.planner.JoinPlanner` builds them.

Conditioning. At the wrist-yaw singularity (yaw ~ +-pi/2: the yaw column of the reach
Jacobian turns parallel to the arm's) the reach IK's damping lambda = 1e-2 ||e||^2 + 1e-9 is
tiny once ||e|| is a millimetre, so its steps amplify differences in the last bits of the
kinematics (~3e-15 between Pinocchio and the chain evaluator) into millimetres of q_reach and
~1e-3 of S_oee. Such candidates are identified by the reference itself: rerun with 1e-13
Gaussian noise on its Jacobians, their results move by far more than 1e-7. There the JAX
value must lie within that spread; elsewhere within 1e-5.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import joinjax
from joinjax.base_pose import FILTERS, BasePoseConfig, BasePosePlanner, make_problem
from joinjax.reference import ReferenceBasePose, ReferenceGrasp, ReferenceGraspModel, ReferenceStretch

pytestmark = pytest.mark.x64  # the float64 numpy + Pinocchio reference, scores to 1e-5

TOL = 1e-5  # score agreement
EDGE = 1e-6  # a verdict may differ only this close to its threshold
NOISE = 1e-13  # Jacobian noise of the conditioning probe
COARSE = BasePoseConfig(extent=1.0, spacing=0.25, n_headings=8)  # 9 x 9 x 8 = 648 candidates
TABLETOP = BasePoseConfig(extent=1.0, spacing=0.125, n_headings=8)  # tests/test_base_pose.py's CFG


def _tabletop():
    spec = importlib.util.spec_from_file_location("_tabletop_scene", Path(__file__).parents[1] / "test_base_pose.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.tabletop()


@pytest.fixture(scope="module")
def stretch():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def ref_robot():
    return ReferenceStretch()


@pytest.fixture(scope="module")
def tabletop_problem(stretch):
    world, T_a, p_target, p_anchor_ee = _tabletop()
    return make_problem(p_target, p_anchor_ee, T_a, world, stretch.home)


@pytest.fixture(scope="module")
def tabletop_ref(ref_robot, tabletop_problem):
    return ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem)


@pytest.fixture(scope="module")
def scenes():
    """Simulated scenes planned end to end by one `JoinPlanner` (coarse Phase-2 grid, default
    Phase 3), with the exact `BasePoseProblem` / `GraspProblem` it built captured on the way."""
    from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene
    from joinjax.scene import build_world

    planner = JoinPlanner(PlannerConfig(base_pose=COARSE))
    captured = {}
    for phase, key in ((planner.phase2, "phase2"), (planner.phase3, "phase3")):
        def spy(problem, _plan=phase.plan, _key=key):  # instance attribute: shadows the method
            captured[_key] = problem
            return _plan(problem)
        phase.plan = spy
    out = {}
    for name in SCENES:
        plan = plan_scene(build_world(name, seed=0), planner)
        out[name] = (plan, captured["phase2"], captured["phase3"])
    return planner, out


SCENES = ("pour", "stir_pot")


# ---------------------------------------------------------------------------- Phase 2
def compare_phase2(jax_result, ref, problem, cfg, ref_robot):
    """Assert the agreement of a JAX `BasePoseResult` and a `ReferenceBasePoseResult`; returns
    the indices of the ill-conditioned candidates."""
    j = {k: np.asarray(getattr(jax_result, k)) for k in ("candidates", "s_d", "s_oee", "s_obase", "reach_err",
                                                         "q_reach", "removed_by", "score")}  # fmt: skip
    np.testing.assert_allclose(j["candidates"], ref.candidates, atol=1e-12)
    # scores that depend on the pose alone: everywhere
    np.testing.assert_allclose(j["s_d"], ref.s_d, atol=TOL)
    np.testing.assert_allclose(j["s_obase"], ref.s_obase, atol=TOL)
    w = np.asarray(problem.weights)
    raw_jax = w[0] * j["s_d"] + w[1] * j["s_oee"] + w[2] * j["s_obase"]
    np.testing.assert_allclose(raw_jax, ref.raw_score, atol=1e-12 + np.abs(w[1]) * np.abs(j["s_oee"] - ref.s_oee).max())

    # scores that depend on the reach IK: 1e-5, or within the reference's own spread
    dev = np.maximum.reduce([np.abs(j["s_oee"] - ref.s_oee), np.abs(raw_jax - ref.raw_score),
                             np.abs(j["q_reach"] - ref.q_reach).max(axis=1), np.abs(j["reach_err"] - ref.reach_err)])  # fmt: skip
    off = np.flatnonzero(dev > TOL)
    if len(off):
        noisy = ReferenceBasePose(cfg, ref_robot, jacobian_noise=NOISE)(problem, ref.candidates[off])
        spread = np.maximum.reduce([np.abs(noisy.s_oee - ref.s_oee[off]), np.abs(noisy.raw_score - ref.raw_score[off]),
                                    np.abs(noisy.q_reach - ref.q_reach[off]).max(axis=1)])  # fmt: skip
        assert np.all(spread > 1e-7), (off[spread <= 1e-7], dev[off][spread <= 1e-7])  # well-conditioned ones agree
        assert np.all(dev[off] <= 10 * spread + TOL), (off, dev[off], spread)
        assert len(off) <= 0.1 * len(dev), f"{len(off)} of {len(dev)} candidates are ill-conditioned"

    # verdicts: equal, except within EDGE of a threshold (and then only a handful)
    differ = np.flatnonzero(j["removed_by"] != ref.removed_by)
    assert np.all(ref.threshold_gap[differ] <= EDGE), [(int(i), j["removed_by"][i], ref.removed_by[i],
                                                        ref.threshold_gap[i]) for i in differ]  # fmt: skip
    assert len(differ) <= max(2, len(dev) // 500)
    both = (j["removed_by"] == 0) & (ref.removed_by == 0)
    well = np.ones(len(dev), bool)
    well[off] = False
    np.testing.assert_allclose(j["score"][both & well], ref.score[both & well], atol=TOL)

    # the choice
    assert int(jax_result.best) == ref.best, (int(jax_result.best), ref.best, j["score"][ref.best], ref.score.max())
    np.testing.assert_allclose(np.asarray(jax_result.best_pose), ref.candidates[ref.best], atol=1e-12)
    return off


def test_phase2_tabletop_agrees_with_the_reference(stretch, ref_robot, tabletop_problem, tabletop_ref):
    jax_result = BasePosePlanner(stretch, TABLETOP).solve(tabletop_problem)
    ref = tabletop_ref
    counts = ref.counts()
    assert counts["collision"] > 0 and counts["reach"] > 0 and counts["arm_collision"] > 0 and counts["feasible"] > 0
    compare_phase2(jax_result, ref, tabletop_problem, TABLETOP, ref_robot)


@pytest.mark.parametrize("scene", SCENES)
def test_phase2_simulated_scene_agrees_with_the_reference(scene, scenes, ref_robot):
    _, plans = scenes
    plan, problem, _ = plans[scene]
    ref = ReferenceBasePose(COARSE, ref_robot)(problem)
    assert ref.feasible_count > 0 and ref.counts()["collision"] > 0
    compare_phase2(plan.extras["base"], ref, problem, COARSE, ref_robot)


def test_reference_filters_fire_in_order_on_single_candidates(ref_robot, tabletop_problem):
    """The reference on the known single-candidate answers of tests/test_base_pose.py."""
    p_target = np.asarray(tabletop_problem.p_world_target)
    poses = np.array([[p_target[0] - 0.1, p_target[1] + 0.65, 0.0], [0.0, 0.0, 0.0], [p_target[0], p_target[1] + 2.0, 0.0]])
    ref = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem, poses)
    assert [FILTERS[i] for i in ref.removed_by] == ["feasible", "collision", "reach"]
    # the feasible one reaches p* and looks at it
    assert ref.reach_err[0] <= TABLETOP.reach_tol


def test_feasible_base_pose_scores_are_insensitive_to_rounding(ref_robot, tabletop_problem, tabletop_ref):
    """Regression: with a 1e-9 DLS damping floor, 3e-15 Jacobian noise moved feasible S by ~1e-2 at
    the wrist-yaw singularity; BasePoseConfig.ik_damping_floor = 1e-5 makes it ~1e-10."""
    feasible = tabletop_ref.candidates[tabletop_ref.removed_by == 0]
    a = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem, feasible)
    b = ReferenceBasePose(TABLETOP, ref_robot, jacobian_noise=3e-15)(tabletop_problem, feasible)
    assert np.abs(a.raw_score - b.raw_score).max() < 1e-7


# ---------------------------------------------------------------------------- Phase 3
def compare_phase3(jax_result, ref, problem, cfg, model):
    """Assert the agreement of a JAX `GraspResult` and a `ReferenceGraspResult`."""
    j = {k: np.asarray(getattr(jax_result, k)) for k in ("n_colliding", "pos_err", "rot_err", "q_star", "q_star_base",
                                                         "w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task", "score",
                                                         "removed_by", "approach", "roll")}  # fmt: skip
    np.testing.assert_allclose(np.asarray(jax_result.T_base_grasp)[:, :3, :3], ref.R_base_grasp, atol=1e-12)
    np.testing.assert_allclose(j["approach"], ref.approach, atol=1e-12)
    np.testing.assert_allclose(j["roll"], ref.roll, atol=1e-12)
    # the collision count is exact away from the box faces
    differ = np.flatnonzero(j["n_colliding"] != ref.n_colliding)
    assert np.all(ref.threshold_gap[differ] <= EDGE), differ

    keys = ("pos_err", "rot_err", "w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task")
    dev = np.maximum.reduce([np.abs(j[k] - getattr(ref, k)) for k in keys] + [np.abs(j["q_star"] - ref.q_star).max(axis=1)])
    off = np.flatnonzero(dev > TOL)
    if len(off):
        noisy = ReferenceGrasp(cfg, model, jacobian_noise=NOISE)(problem, off)
        spread = np.maximum.reduce([np.abs(getattr(noisy, k) - getattr(ref, k)[off]) for k in keys]
                                   + [np.abs(noisy.q_star - ref.q_star[off]).max(axis=1)])  # fmt: skip
        assert np.all(spread > 1e-7), (off[spread <= 1e-7], dev[off][spread <= 1e-7])
        assert np.all(dev[off] <= 10 * spread + TOL), (off, dev[off], spread)
        assert len(off) <= 0.1 * len(dev), f"{len(off)} of {len(dev)} grasp candidates are ill-conditioned"

    differ = np.flatnonzero(j["removed_by"] != ref.removed_by)
    assert np.all(ref.threshold_gap[differ] <= EDGE), [(int(i), j["removed_by"][i], ref.removed_by[i]) for i in differ]
    assert len(differ) <= 2
    both = (j["removed_by"] == 0) & (ref.removed_by == 0)
    np.testing.assert_allclose(j["score"][both], ref.score[both], atol=TOL)
    assert int(jax_result.best) == ref.best
    return off


@pytest.mark.parametrize("scene", SCENES)
def test_phase3_simulated_scene_agrees_with_the_reference(scene, scenes):
    planner, plans = scenes
    plan, _, problem = plans[scene]
    cfg = planner.config.grasp
    model = ReferenceGraspModel(cfg)
    ref = ReferenceGrasp(cfg, model)(problem)
    counts = ref.counts()
    assert counts["feasible"] > 0 and counts["gripper_collision"] > 0 and counts["ik"] > 0, counts
    compare_phase3(plan.extras["grasp"], ref, problem, cfg, model)
    # the plan's grasp is the reference's choice, in the world
    np.testing.assert_allclose(plan.q_grasp, ref.q_star[ref.best], atol=TOL)


def test_phase3_ranks_a_hand_built_cloud_like_the_reference(stretch):
    """A free-standing target with a wall behind it: every filter fires, the ranking is live."""
    from joinjax.grasp import GraspConfig, GraspPlanner

    cfg = GraspConfig(n_directions=32, n_rolls=4, point_bucket=512)
    planner = GraspPlanner(stretch, cfg)
    target = np.array([0.05, -0.62, 0.85])
    rng = np.random.default_rng(1)
    wall = np.column_stack([rng.uniform(-0.2, 0.3, 3000), np.full(3000, -0.75), rng.uniform(0.7, 1.0, 3000)])
    problem = planner.make_problem(target, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], wall, motion_type="mixed_linear",
                                   base_pose=(0.4, -0.2, 0.3), q_nominal=stretch.home)  # fmt: skip
    model = ReferenceGraspModel(cfg)
    ref = ReferenceGrasp(cfg, model)(problem)
    counts = ref.counts()
    assert counts["feasible"] > 0 and counts["gripper_collision"] > 0, counts
    compare_phase3(planner.solve(problem), ref, problem, cfg, model)
