"""The JAX planner against its numpy + Pinocchio + coal reference (`joinjax.reference`), float64.

Same formulas, filters, seeds and tolerances; independent kinematics (Pinocchio on our MJCF)
and independent geometry (the MJCF's collision boxes as they are, posed by MuJoCo, measured
exactly by coal; the gripper's boxes from the MJCF opened about the URDF's finger joints):
per-candidate scores agree to 1e-5, both pick the same base pose and grasp. Scenes: the
constructed tabletop of tests/test_base_pose.py and simulated scenes
(`joinjax.scene.build_world`), their problems built as `joinjax.planner.JoinPlanner` builds them.

Collision verdicts. The planner checks spheres that COVER the MJCF's boxes
(`joinjax.collision.spheres_for_box`), the reference the boxes themselves, so the planner's
clearances are a conservative bound on the exact ones, with a known slack:

    d_ref - COVER  <=  d_jax  <=  max(d_ref, 0) + DIST_TOL          (every candidate)

(COVER: the spheres protrude at most 6.6 cm beyond their box, col_mast's; ``max(d_ref, 0)``:
when the exact boxes overlap an obstacle some sphere does too). The right inequality is tight
(a box corner lies on its corner sphere), so a sphere shrunk or moved by a centimetre breaks
it (test_agreement_catches_a_shrunk_sphere). Verdicts are then identical except (a) at knife
edges, within EDGE of a threshold of the reference (a handful), and (b) COVER FLIPS: the
planner removes a candidate by a collision filter (its spheres within the margin) that the
exact boxes clear by less than margin + COVER; never the other way round. Flips are counted
and bounded (at most FLIP_FRACTION of the candidates; ~6 % on these scenes), and both
planners pick the same pose among the candidates the planner keeps.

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
from joinjax.grasp import GraspConfig
from joinjax.reference import ReferenceBasePose, ReferenceGrasp, ReferenceGraspModel, ReferenceStretch

pytestmark = pytest.mark.x64  # the float64 numpy + Pinocchio reference, scores to 1e-5

TOL = 1e-5  # score agreement
EDGE = 1e-6  # a verdict may differ only this close to its threshold (or by a cover flip)
COVER = 0.07  # m: the planner's spheres protrude at most this far beyond the MJCF boxes they cover
DIST_TOL = 1e-5  # m: the cover inequality's rounding (q agrees to 1e-5 where well-conditioned)
FLIP_FRACTION = 0.10  # at most this fraction of candidates may be cover flips
NOISE = 1e-13  # Jacobian noise of the conditioning probe
COARSE = BasePoseConfig(extent=1.0, spacing=0.25, n_headings=8)  # 9 x 9 x 8 = 648 candidates
TABLETOP = BasePoseConfig(extent=1.0, spacing=0.125, n_headings=8)  # tests/test_base_pose.py's CFG
#: Phase 3 of the module's planner (the simulated scenes and the hand-built cloud): 32 directions x
#: 4 rolls = 128 candidates (every filter still fires on each problem: asserted by the tests)
GRASP = GraspConfig(n_directions=32)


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
def planner():
    """The module's one `JoinPlanner` (float64): the simulated scenes are planned with it and the
    hand-built Phase-3 problem is solved by its `GraspPlanner` (padded to its buckets), so both
    run one compiled Phase 3."""
    from joinjax.planner import JoinPlanner, PlannerConfig

    return JoinPlanner(PlannerConfig(base_pose=COARSE, grasp=GRASP))


@pytest.fixture(scope="module")
def scenes(planner):
    """Simulated scenes planned end to end by the module's `JoinPlanner` (coarse Phase-2 grid,
    Phase 3 at `GRASP`), with the exact `BasePoseProblem` / `GraspProblem` it built captured on
    the way."""
    from joinjax.planner import plan_scene
    from joinjax.scene import build_world

    captured = {}
    for phase, key in ((planner.phase2, "phase2"), (planner.phase3, "phase3")):
        def spy(problem, _plan=phase.plan, _key=key):  # instance attribute: shadows the method
            captured[_key] = problem
            return _plan(problem)
        phase.plan = spy
    out = {}
    try:
        for name in SCENES:
            plan = plan_scene(build_world(name, seed=0), planner)
            out[name] = (plan, captured["phase2"], captured["phase3"])
    finally:
        del planner.phase2.plan, planner.phase3.plan  # the methods again
    return planner, out


SCENES = ("pour", "stir_pot")


# ---------------------------------------------------------------------------- collision verdicts
def check_cover(d_jax, d_ref, where, what):
    """The planner's sphere clearance against the exact one: d_ref - COVER <= d_jax <= max(d_ref, 0)
    + DIST_TOL at the candidates ``where``."""
    over = np.flatnonzero(where & (d_jax > np.maximum(d_ref, 0.0) + DIST_TOL))
    assert not len(over), (f"{what}: the planner's spheres clear the obstacles by more than the exact MJCF boxes "
                           f"(they do not cover the boxes) at {over[:10]}: d_jax {d_jax[over[:10]]}, d_ref {d_ref[over[:10]]}")
    slack = np.flatnonzero(where & (d_ref >= 0.0) & (d_jax < d_ref - COVER))
    assert not len(slack), f"{what}: the planner's spheres overstate contact by more than {COVER} m at {slack[:10]}"


def cover_flips(removed_jax, removed_ref, code, d_jax, d_ref, margin):
    """[n] bool: filter ``code`` removed the candidate in the planner only (the reference passes
    it and every filter before it), its spheres within ``margin`` while the exact boxes clear
    it by (margin, margin + COVER]."""
    later = (removed_ref == 0) | (removed_ref > code)
    return (removed_jax == code) & later & (d_jax <= margin) & (d_ref > margin) & (d_ref <= margin + COVER)


def check_verdicts(removed_jax, removed_ref, explained, threshold_gap):
    """Every verdict difference is a knife edge of the reference or an explained cover flip;
    returns the flips' count (reported by the callers, bounded here)."""
    differ = removed_jax != removed_ref
    edge = differ & ~explained & (threshold_gap <= EDGE)
    bad = np.flatnonzero(differ & ~explained & ~edge)
    assert not len(bad), [(int(i), int(removed_jax[i]), int(removed_ref[i]), float(threshold_gap[i])) for i in bad[:10]]
    assert edge.sum() <= max(2, len(differ) // 500), f"{edge.sum()} knife-edge verdicts"
    flips = int(np.sum(differ & explained))
    assert flips <= FLIP_FRACTION * len(differ), f"{flips} of {len(differ)} candidates are cover flips"
    return flips


# ---------------------------------------------------------------------------- Phase 2
def compare_phase2(jax_result, ref, problem, cfg, ref_robot):
    """Assert the agreement of a JAX `BasePoseResult` and a `ReferenceBasePoseResult`; returns
    (indices of the ill-conditioned candidates, number of cover flips)."""
    j = {k: np.asarray(getattr(jax_result, k)) for k in ("candidates", "s_d", "s_oee", "s_obase", "reach_err",
                                                         "q_reach", "removed_by", "score", "d_footprint", "d_arm")}  # fmt: skip
    np.testing.assert_allclose(j["candidates"], ref.candidates, atol=1e-12)
    # scores that depend on the pose alone: everywhere
    np.testing.assert_allclose(j["s_d"], ref.s_d, atol=TOL)
    np.testing.assert_allclose(j["s_obase"], ref.s_obase, atol=TOL)
    w = np.asarray(problem.weights)
    raw_jax = w[0] * j["s_d"] + w[1] * j["s_oee"] + w[2] * j["s_obase"]
    np.testing.assert_allclose(raw_jax, ref.raw_score, atol=1e-12 + np.abs(w[1]) * np.abs(j["s_oee"] - ref.s_oee).max())

    # the planner runs its view stage (head aiming, arm, line of sight) only where filters 1 and 2
    # pass: elsewhere d_arm is NaN and q_reach's head joints are the closed-form seed's, not aimed
    viewed = ~np.isin(j["removed_by"], (1, 2))
    assert np.array_equal(np.isnan(j["d_arm"]), ~viewed)
    head = np.zeros(j["q_reach"].shape[1], bool)
    head[np.asarray(ref_robot.head_active)] = True
    aimed = viewed[:, None] | ~head[None, :]  # the entries of q_reach both sides computed the same way

    def q_dev(q_jax, q_ref, rows=slice(None)):
        return np.where(aimed[rows], np.abs(q_jax - q_ref), 0.0).max(axis=1)

    # scores that depend on the reach IK: 1e-5, or within the reference's own spread
    dev = np.maximum.reduce([np.abs(j["s_oee"] - ref.s_oee), np.abs(raw_jax - ref.raw_score),
                             q_dev(j["q_reach"], ref.q_reach), np.abs(j["reach_err"] - ref.reach_err)])  # fmt: skip
    off = np.flatnonzero(dev > TOL)
    if len(off):
        noisy = ReferenceBasePose(cfg, ref_robot, jacobian_noise=NOISE)(problem, ref.candidates[off])
        spread = np.maximum.reduce([np.abs(noisy.s_oee - ref.s_oee[off]), np.abs(noisy.raw_score - ref.raw_score[off]),
                                    q_dev(noisy.q_reach, ref.q_reach[off], off)])  # fmt: skip
        assert np.all(spread > 1e-7), (off[spread <= 1e-7], dev[off][spread <= 1e-7])  # well-conditioned ones agree
        assert np.all(dev[off] <= 10 * spread + TOL), (off, dev[off], spread)
        assert len(off) <= 0.1 * len(dev), f"{len(off)} of {len(dev)} candidates are ill-conditioned"
    well = np.ones(len(dev), bool)
    well[off] = False

    # clearances: the spheres cover the exact boxes (footprint at the seed; arm at q_reach, well-conditioned)
    check_cover(j["d_footprint"], ref.d_footprint, np.ones(len(dev), bool), "footprint")
    check_cover(j["d_arm"], ref.d_arm, well & viewed, "arm")
    # verdicts: equal, except knife edges and cover flips
    rj, rr, m = j["removed_by"], ref.removed_by, cfg.margin
    flips = cover_flips(rj, rr, 1, j["d_footprint"], ref.d_footprint, m) | cover_flips(rj, rr, 3, j["d_arm"], ref.d_arm, m)
    n_flips = check_verdicts(rj, rr, flips, ref.threshold_gap)
    both = (rj == 0) & (rr == 0)
    np.testing.assert_allclose(j["score"][both & well], ref.score[both & well], atol=TOL)

    # the choice: the reference's best among the candidates the planner keeps (its own best but
    # for a cover flip)
    kept = np.where(rj == 0, ref.score, -np.inf)
    assert int(jax_result.best) == int(np.argmax(kept)), (int(jax_result.best), int(np.argmax(kept)), ref.best)
    if not n_flips:
        assert int(jax_result.best) == ref.best
    np.testing.assert_allclose(np.asarray(jax_result.best_pose), ref.candidates[int(jax_result.best)], atol=1e-12)
    print(f"phase 2: {len(dev)} candidates, {n_flips} cover flips, {len(off)} ill-conditioned; reference best "
          f"{ref.best}, planner best {int(jax_result.best)}")
    return off, n_flips


def test_phase2_tabletop_agrees_with_the_reference(stretch, ref_robot, tabletop_problem, tabletop_ref):
    jax_result = BasePosePlanner(stretch, TABLETOP).solve(tabletop_problem)
    ref = tabletop_ref
    counts = ref.counts()
    assert counts["collision"] > 0 and counts["reach"] > 0 and counts["arm_collision"] > 0 and counts["feasible"] > 0
    compare_phase2(jax_result, ref, tabletop_problem, TABLETOP, ref_robot)


def test_agreement_catches_a_shrunk_sphere(stretch, ref_robot, tabletop_problem, tabletop_ref):
    """The injected bug: one footprint sphere (the one at col_base's (-x, -y) corner) 2 cm too
    small. The planner's clearance then exceeds the exact one where that corner is nearest an
    obstacle, and the agreement check fails."""
    import dataclasses

    planner = BasePosePlanner(stretch, TABLETOP)
    fp = planner.model.footprint
    base = np.flatnonzero(fp.geom == stretch.mj_model.geom("col_base").id)
    k = base[np.argmin(fp.centre_body[base, 0] + fp.centre_body[base, 1])]
    radius = fp.radius.copy()
    radius[k] -= 0.02
    buggy = dataclasses.replace(planner.model, footprint=dataclasses.replace(fp, radius=radius))
    result = planner._solve(buggy, TABLETOP, tabletop_problem)
    with pytest.raises(AssertionError, match="do not cover the boxes"):
        compare_phase2(result, tabletop_ref, tabletop_problem, TABLETOP, ref_robot)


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
def compare_phase3(jax_result, ref, problem, cfg, model, planner_model):
    """Assert the agreement of a JAX `GraspResult` and a `ReferenceGraspResult`; returns
    (indices of the ill-conditioned candidates, number of cover flips)."""
    j = {k: np.asarray(getattr(jax_result, k)) for k in ("n_colliding", "pos_err", "rot_err", "q_star", "q_star_base",
                                                         "w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task", "score",
                                                         "removed_by", "approach", "roll", "base_clearance", "arm_clearance")}  # fmt: skip
    np.testing.assert_allclose(np.asarray(jax_result.T_base_grasp)[:, :3, :3], ref.R_base_grasp, atol=1e-12)
    np.testing.assert_allclose(j["approach"], ref.approach, atol=1e-12)
    np.testing.assert_allclose(j["roll"], ref.roll, atol=1e-12)
    # the collision count is exact away from the box faces (both sides use boxes)
    differ = np.flatnonzero((j["n_colliding"] != ref.n_colliding) & (ref.threshold_gap > EDGE))
    assert not len(differ), (f"collision counts differ away from the box faces at {differ[:10]}: "
                             f"{j['n_colliding'][differ[:10]]} vs {ref.n_colliding[differ[:10]]}")

    # the virtual base's runway. The planner's spheres see obstacles first, so its runway lies
    # inside the exact one; it can be shorter only if some sample's exact clearance is within
    # base_margin + COVER (else it is the same, and a planner's runway bug shows in sigma below).
    # Where it may differ, it is checked to lie inside and the ranking is compared on it.
    if np.any(ref.runway_clearance <= cfg.base_margin + COVER):
        lo, hi = _planner_runway(planner_model, cfg, problem)
        assert np.all(lo >= ref.runway[0] - 1e-12) and np.all(hi <= ref.runway[1] + 1e-12), (lo, hi, ref.runway)
        ref = ReferenceGrasp(cfg, model)(problem, runway=(lo, hi))

    keys = ("pos_err", "rot_err", "w_dir_v", "w_dir_w", "w_cmb", "sigma", "w_task")
    # filters 2-5 and the ranking run where the planner's filter 1 passes (NaN elsewhere); there
    # they are compared with the reference's, which evaluates every filter on every candidate
    staged = ~np.asarray(jax_result.collision)
    for k in (*keys, "base_clearance", "q_star", "q_star_base"):
        moot = np.isnan(j[k]).reshape(len(staged), -1).all(axis=1)
        assert np.array_equal(moot, ~staged), f"{k}: NaN exactly where the gripper collides"
    assert not np.asarray(jax_result.ik_converged)[~staged].any()
    dev = np.maximum.reduce([np.abs(j[k] - getattr(ref, k)) for k in keys] + [np.abs(j["q_star"] - ref.q_star).max(axis=1)])
    dev = np.where(staged, dev, 0.0)
    off = np.flatnonzero(dev > TOL)
    if len(off):
        noisy = ReferenceGrasp(cfg, model, jacobian_noise=NOISE)(problem, off, runway=ref.runway)
        spread = np.maximum.reduce([np.abs(getattr(noisy, k) - getattr(ref, k)[off]) for k in keys]
                                   + [np.abs(noisy.q_star - ref.q_star[off]).max(axis=1)])  # fmt: skip
        assert np.all(spread > 1e-7), (off[spread <= 1e-7], dev[off][spread <= 1e-7])
        assert np.all(dev[off] <= 10 * spread + TOL), (off, dev[off], spread)
        assert len(off) <= 0.1 * staged.sum(), f"{len(off)} of {staged.sum()} grasp candidates are ill-conditioned"
    well = staged.copy()
    well[off] = False

    check_cover(j["base_clearance"], ref.base_clearance, well, "base footprint at q*")
    if cfg.arm_collision:
        # the planner checks the arm only where filters 1-3 pass (NaN elsewhere)
        checked = ~np.isin(j["removed_by"], (1, 2, 3))
        assert np.array_equal(np.isnan(j["arm_clearance"]), ~checked)
        check_cover(j["arm_clearance"], ref.arm_clearance, well & checked, "arm at q* and raised")
    rj, rr = j["removed_by"], ref.removed_by
    flips = cover_flips(rj, rr, 3, j["base_clearance"], ref.base_clearance, cfg.base_margin)
    if cfg.arm_collision:
        flips |= cover_flips(rj, rr, 4, j["arm_clearance"], ref.arm_clearance, cfg.arm_margin)
    n_flips = check_verdicts(rj, rr, flips, ref.threshold_gap)
    both = (rj == 0) & (rr == 0)
    np.testing.assert_allclose(j["score"][both], ref.score[both], atol=TOL)
    if n_flips:  # the reference's choice among the candidates the planner keeps
        kept = np.where(rj == 0, ref.score, -np.inf)
        assert int(jax_result.best) == int(np.argmax(kept))
    else:
        assert int(jax_result.best) == ref.best
    print(f"phase 3: {len(dev)} candidates, {n_flips} cover flips, {len(off)} ill-conditioned")
    return off, n_flips


def _planner_runway(planner_model, cfg, problem):
    """(lower, upper) of the planner's virtual-joint runway (`joinjax.grasp.base_travel_limits`)."""
    n = len(cfg.virtual_joints)
    if not cfg.base_runway or not n:
        return np.full(n, -np.inf), np.full(n, np.inf)
    import jax
    import jax.numpy as jnp

    from joinjax.grasp import base_travel_limits

    q_base = jnp.asarray(problem.q_nominal).at[jnp.asarray(planner_model.base_idx)].set(0.0)
    # jitted, as inside the planner (eagerly, each of its ops compiled on its own)
    lo, hi = jax.jit(lambda pr, q: base_travel_limits(planner_model, cfg, pr, q))(problem, q_base)
    return np.asarray(lo, np.float64), np.asarray(hi, np.float64)


@pytest.mark.parametrize("scene", SCENES)
def test_phase3_simulated_scene_agrees_with_the_reference(scene, scenes):
    planner, plans = scenes
    plan, _, problem = plans[scene]
    cfg = planner.config.grasp
    model = ReferenceGraspModel(cfg)
    ref = ReferenceGrasp(cfg, model)(problem)
    counts = ref.counts()
    assert counts["feasible"] > 0 and counts["gripper_collision"] > 0 and counts["ik"] > 0, counts
    compare_phase3(plan.extras["grasp"], ref, problem, cfg, model, planner.phase3.model)
    # the plan's grasp is the reference's choice, in the world
    np.testing.assert_allclose(plan.q_grasp, ref.q_star[ref.best], atol=TOL)


@pytest.fixture(scope="module")
def hand_built(planner):
    """A free-standing target with a wall behind it and a table leg 25 cm ahead of the base (the
    virtual base's runway ends there): (cfg, planner, problem, reference model, result). The
    module planner's Phase 3 (`GRASP`), the leg padded to its buckets: the scenes' program."""
    from joinjax.collision import CollisionWorld

    stretch, pc = planner.complement, planner.config
    planner = planner.phase3
    cfg = planner.cfg  # resolved for the Stretch (`GraspConfig.for_robot`: its virtual joints)
    target = np.array([0.05, -0.62, 0.85])
    rng = np.random.default_rng(1)
    wall = np.column_stack([rng.uniform(-0.2, 0.3, 3000), np.full(3000, -0.75), rng.uniform(0.7, 1.0, 3000)])
    x, y, theta = 0.4, -0.2, 0.3
    c, s = np.cos(theta), np.sin(theta)
    R_leg = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    leg = CollisionWorld.build(boxes=[((x + 0.25 * c, y + 0.25 * s, 0.35), R_leg, (0.03, 0.03, 0.35), "environment")])
    problem = planner.make_problem(target, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], wall, motion_type="mixed_linear",
                                   base_pose=(x, y, theta), q_nominal=stretch.home,
                                   obstacles=leg.padded(pc.n_body_boxes, pc.n_body_capsules),
                                   world=leg.padded(pc.n_boxes, pc.n_capsules))  # fmt: skip
    model = ReferenceGraspModel(cfg)
    return cfg, planner, problem, model, ReferenceGrasp(cfg, model)(problem)


def test_phase3_ranks_a_hand_built_cloud_like_the_reference(hand_built):
    """Every filter fires, the ranking is live, the runway binds."""
    cfg, planner, problem, model, ref = hand_built
    counts = ref.counts()
    assert counts["feasible"] > 0 and counts["gripper_collision"] > 0, counts
    assert 0.1 < ref.runway[1][0] < 0.2 and ref.runway_clearance[0] <= cfg.base_margin, ref.runway
    compare_phase3(planner.solve(problem), ref, problem, cfg, model, planner.model)


def test_agreement_catches_a_moved_finger(hand_built):
    """The injected bug: the planner's left finger box 1 cm off (along the grasp frame's x, toward
    the fingertips). The collision counts then differ away from any box face, and the agreement
    check fails."""
    import dataclasses

    cfg, planner, problem, model, ref = hand_built
    g = planner.model.gripper
    center = g.center.copy()
    center[1, 0] += 0.01
    buggy = dataclasses.replace(planner.model, gripper=dataclasses.replace(g, center=center))
    with pytest.raises(AssertionError, match="collision counts differ"):
        compare_phase3(planner._solve(buggy, cfg, problem), ref, problem, cfg, model, planner.model)
