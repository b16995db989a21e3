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
from joinjax.reference import ReferenceBasePose, ReferenceStretch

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


def scene_problem(name: str, seed: int, cfg: BasePoseConfig):
    """Phase 1 and the Phase-2 problem of a simulated scene, exactly as `JoinPlanner.drive`
    builds them (oracle annotation of the wide view, padded obstacle bucket)."""
    from joinjax.planner import JoinPlanner, PlannerConfig
    from joinjax.scene import OracleAnnotator, build_world

    world = build_world(name, seed=seed)
    planner = JoinPlanner(PlannerConfig(base_pose=cfg))
    obs = world.observe()
    annotation = OracleAnnotator(world).annotate(obs.rgb, obs.task)
    p_world_target, _, _ = planner.locate(obs, annotation)
    obstacles = world.collision_world(include_target=True).padded(planner.config.n_boxes, planner.config.n_capsules)
    problem = make_problem(p_world_target, planner.anchor_tool_point(obs), obs.T_world_anchor_base, obstacles,
                           obs.q_complement, weights=cfg.weights)  # fmt: skip
    return planner, problem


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


def test_phase2_tabletop_agrees_with_the_reference(stretch, ref_robot, tabletop_problem):
    jax_result = BasePosePlanner(stretch, TABLETOP).solve(tabletop_problem)
    ref = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem)
    counts = ref.counts()
    assert counts["collision"] > 0 and counts["reach"] > 0 and counts["arm_collision"] > 0 and counts["feasible"] > 0
    compare_phase2(jax_result, ref, tabletop_problem, TABLETOP, ref_robot)


@pytest.mark.parametrize("scene", ["pour", "stir_pot"])
def test_phase2_simulated_scene_agrees_with_the_reference(scene, ref_robot):
    planner, problem = scene_problem(scene, 0, COARSE)
    jax_result = planner.phase2.solve(problem)
    ref = ReferenceBasePose(COARSE, ref_robot)(problem)
    assert ref.feasible_count > 0 and ref.counts()["collision"] > 0
    compare_phase2(jax_result, ref, problem, COARSE, ref_robot)


def test_reference_filters_fire_in_order_on_single_candidates(ref_robot, tabletop_problem):
    """The reference on the known single-candidate answers of tests/test_base_pose.py."""
    p_target = np.asarray(tabletop_problem.p_world_target)
    poses = np.array([[p_target[0] - 0.1, p_target[1] + 0.65, 0.0], [0.0, 0.0, 0.0], [p_target[0], p_target[1] + 2.0, 0.0]])
    ref = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem, poses)
    assert [FILTERS[i] for i in ref.removed_by] == ["feasible", "collision", "reach"]
    # the feasible one reaches p* and looks at it
    assert ref.reach_err[0] <= TABLETOP.reach_tol


@pytest.mark.xfail(strict=True, reason="reach IK damping floor 1e-9 (joinjax.robots.ik._solve_one): at the wrist-yaw "
                   "singularity feasible candidates' S moves by ~1e-2 under 3e-15 Jacobian noise; a floor of "
                   "1e-5 makes it 1e-10 (raise it in ik.py and in ReferenceBasePose.dls_floor, then drop this xfail)")  # fmt: skip
def test_feasible_base_pose_scores_are_insensitive_to_rounding(ref_robot, tabletop_problem):
    ref = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem)
    feasible = ref.candidates[ref.removed_by == 0]
    a = ReferenceBasePose(TABLETOP, ref_robot)(tabletop_problem, feasible)
    b = ReferenceBasePose(TABLETOP, ref_robot, jacobian_noise=3e-15)(tabletop_problem, feasible)
    assert np.abs(a.raw_score - b.raw_score).max() < 1e-7
