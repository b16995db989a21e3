"""Phase 2: filters on cases with a known answer, reach against an independent Pinocchio IK,
traced weights (no recompile), SE(2) equivariance of the whole plan, typed errors."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import joinjax
from joinjax import base_pose, scores
from joinjax.base_pose import BasePoseConfig, BasePosePlanner, NoFeasibleBasePose, make_problem
from joinjax.collision import CollisionWorld

pytestmark = pytest.mark.x64  # closed forms, Pinocchio IK and the formulas at float64 tolerances

CFG = BasePoseConfig(extent=1.0, spacing=0.125, n_headings=8)


def yaw_R(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def tabletop(transform=np.eye(4)):
    """A 1.2 x 0.8 m table (top at 0.75 m) at the origin, a user capsule and an anchor arm
    capsule on the table's -y side, the anchor base facing +x; all moved by ``transform``."""
    R, t = transform[:3, :3], transform[:3, 3]
    P = lambda p: R @ np.asarray(p, float) + t  # noqa: E731
    boxes = [(P([0, 0, 0.725]), R, np.array([0.6, 0.4, 0.025]), "environment"),
             (P([0, 0, 0.35]), R, np.array([0.05, 0.05, 0.35]), "environment")]  # fmt: skip
    caps = [(P([-0.2, -0.85, 0.5]), P([-0.2, -0.85, 1.3]), 0.25, "user"),
            (P([0.1, -0.55, 0.75]), P([0.15, -0.3, 0.85]), 0.05, "anchor")]  # fmt: skip
    world = CollisionWorld.build(boxes, caps).padded(8, 8)
    T_world_anchor = np.eye(4)
    T_world_anchor[:3, :3] = R
    T_world_anchor[:3, 3] = P([0.1, -0.6, 0.7])
    return world, T_world_anchor, P([0.1, -0.1, 0.85]), P([0.15, -0.3, 0.85])


@pytest.fixture(scope="module")
def stretch():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def planner(stretch):
    return BasePosePlanner(stretch, CFG)


@pytest.fixture(scope="module")
def result(planner, stretch):
    world, T_a, p_target, p_anchor_ee = tabletop()
    return planner.plan(make_problem(p_target, p_anchor_ee, T_a, world, stretch.home))


def test_grid_shape_and_centre(stretch):
    world, T_a, p_target, _ = tabletop()
    grid = np.asarray(jax.jit(base_pose.candidate_grid, static_argnums=2)(p_target, T_a, CFG))  # one program, not ~20 eager ops
    assert grid.shape == (CFG.n_xy**2 * CFG.n_headings, 3) == (17 * 17 * 8, 3)
    np.testing.assert_allclose(grid[:, :2].mean(axis=0), p_target[:2], atol=1e-9)
    assert np.ptp(grid[:, 0]) == pytest.approx(2 * CFG.extent)


def test_best_is_the_argmax_of_feasible_and_its_scores_follow_the_formulas(result, stretch):
    world, T_a, p_target, p_anchor_ee = tabletop()
    score = np.asarray(result.score)
    feasible = np.asarray(result.removed_by) == 0
    assert feasible.sum() == int(result.feasible_count) > 0
    assert np.all(np.isneginf(score[~feasible]))
    assert int(result.best) == int(np.argmax(np.where(feasible, score, -np.inf)))
    # recompute the three terms from the reach configuration by hand
    x, y, _ = np.asarray(result.best_pose)
    q = np.asarray(result.best_q)
    # the two frames in one program (eagerly, each op of the kinematics compiles on its own)
    (p_grasp, _), (p_wrist, _) = jax.jit(lambda q: (stretch.fk(q, "link_grasp_center"), stretch.fk(q, "link_wrist_yaw")))(q)
    np.testing.assert_allclose(p_grasp, p_target, atol=CFG.reach_tol)
    delta = np.hypot(p_target[0] - x, p_target[1] - y)
    s_d = np.exp(-((delta - 0.6) ** 2) / 0.2**2)
    a, b = (p_target - p_anchor_ee)[:2], (np.asarray(p_wrist) - p_target)[:2]
    s_oee = 0.5 * (1 + a @ b / np.linalg.norm(a) / np.linalg.norm(b))
    v = T_a[:3, :3] @ (np.diag([1, -1, 1]) @ (T_a[:3, :3].T @ (p_target - T_a[:3, 3])))
    c = np.array([p_target[0] - x, p_target[1] - y])
    s_ob = 0.5 * (1 + v[:2] @ c / np.linalg.norm(v[:2]) / np.linalg.norm(c))
    i = int(result.best)
    np.testing.assert_allclose([result.s_d[i], result.s_oee[i], result.s_obase[i]], [s_d, s_oee, s_ob], atol=1e-9)
    assert float(score[i]) == pytest.approx(0.3 * s_d + 0.35 * s_oee + 0.35 * s_ob, abs=1e-9)
    assert np.all(stretch.lower - 1e-9 <= q) and np.all(q <= stretch.upper + 1e-9)


def test_every_filter_fires_on_this_scene(result):
    counts = result.counts()
    assert set(counts) == set(base_pose.FILTERS)
    assert sum(counts.values()) == CFG.n_candidates
    assert counts["collision"] > 0 and counts["reach"] > 0 and counts["feasible"] > 0


_KERNELS = {}


def _single(stretch, world, T_a, p_target, p_anchor_ee, pose):
    """removed_by code of one candidate pose (the vmapped kernel, unbatched). Every world and its
    obstacles are padded to one bucket (9 boxes, 8 capsules: the tabletop and one wall), so the
    kernel compiles once."""
    if stretch not in _KERNELS:
        model = base_pose.stretch_model(stretch)
        _KERNELS[stretch] = jax.jit(lambda pr, pz: base_pose._evaluate_candidate(model, CFG, pr, pz))
    problem = make_problem(p_target, p_anchor_ee, T_a, world, stretch.home, buckets=((9, 8), (9, 8)))
    return int(_KERNELS[stretch](problem, jnp.asarray(pose, float))[4])


@pytest.mark.x64(False)  # filter verdicts and properties, no float64 oracle: the planner's float32
def test_known_answers_for_single_candidates(stretch):
    world, T_a, p_target, p_anchor_ee = tabletop()
    # the arm (base -y) points at the target from 0.6 m: feasible
    good = np.array([p_target[0] - 0.1, p_target[1] + 0.65, 0.0])
    assert _single(stretch, world, T_a, p_target, p_anchor_ee, good) == 0
    # the base centre under the table's middle leg: footprint collision
    assert _single(stretch, world, T_a, p_target, p_anchor_ee, [0.0, 0.0, 0.0]) == 1
    # 2 m away: nothing reaches
    assert _single(stretch, world, T_a, p_target, p_anchor_ee, [p_target[0], p_target[1] + 2.0, 0.0]) == 2
    # a thin wall between the head camera and the target, above the arm: occluded, not colliding
    # (the head camera sits near (0.01, 0.51, 1.29) there; the wall straddles its line of sight
    # a quarter of the way to the target, 0.2 m above the arm)
    wall_at = np.array([0.03, 0.355, 1.18])
    wall = CollisionWorld.build([(wall_at, np.eye(3), np.array([0.3, 0.01, 0.05]), "environment")])
    occluded = world.concat(wall).padded(9, 8)
    assert _single(stretch, occluded, T_a, p_target, p_anchor_ee, good) == 4
    # the same wall in the "target" group is see-through (the target may occlude itself)
    wall_t = CollisionWorld.build([(wall_at, np.eye(3), np.array([0.3, 0.01, 0.05]), "target")])
    assert _single(stretch, world.concat(wall_t).padded(9, 8), T_a, p_target, p_anchor_ee, good) == 0


def test_weights_are_traced_and_change_the_choice_without_recompiling(planner, stretch):
    world, T_a, p_target, p_anchor_ee = tabletop()
    before = planner._solve._cache_size()
    r1 = planner.solve(make_problem(p_target, p_anchor_ee, T_a, world, stretch.home, weights=(1.0, 0.0, 0.0)))
    r2 = planner.solve(make_problem(p_target, p_anchor_ee, T_a, world, stretch.home, weights=(0.0, 0.0, 1.0)))
    assert planner._solve._cache_size() == max(before, 1)
    # distance-only picks the best S_d, base-opposition-only the best S_obase
    feasible = np.asarray(r1.removed_by) == 0
    assert float(r1.s_d[r1.best]) == pytest.approx(float(np.max(np.asarray(r1.s_d)[feasible])))
    assert float(r2.s_obase[r2.best]) == pytest.approx(float(np.max(np.asarray(r2.s_obase)[feasible])))


def test_no_feasible_pose_reports_counts(planner, stretch):
    world, T_a, _, p_anchor_ee = tabletop()
    with pytest.raises(NoFeasibleBasePose, match="reach") as err:
        planner.plan(make_problem([0.1, -0.1, 2.5], p_anchor_ee, T_a, world, stretch.home))
    assert err.value.counts["feasible"] == 0 and err.value.counts["reach"] > 0


def test_bad_problem_shapes_are_rejected(stretch):
    world, T_a, p_target, p_anchor_ee = tabletop()
    with pytest.raises(joinjax.ShapeError, match="p_world_target"):
        make_problem(p_target[:2], p_anchor_ee, T_a, world, stretch.home)
    with pytest.raises(ValueError, match="non-finite"):
        make_problem([np.nan, 0, 0], p_anchor_ee, T_a, world, stretch.home)
    with pytest.raises(ValueError, match="weights"):
        BasePoseConfig(weights=(0.5, -0.1, 0.6))


@settings(max_examples=4, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-np.pi, np.pi))
def test_rigid_motion_of_the_scene_moves_the_chosen_pose(planner, stretch, result, tx, ty, yaw):
    T = np.eye(4)
    T[:3, :3] = yaw_R(yaw)
    T[:3, 3] = [tx, ty, 0.0]
    world, T_a, p_target, p_anchor_ee = tabletop(T)
    moved = planner.plan(make_problem(p_target, p_anchor_ee, T_a, world, stretch.home))
    x, y, th = np.asarray(result.best_pose)
    expected_xy = yaw_R(yaw)[:2, :2] @ np.array([x, y]) + [tx, ty]
    np.testing.assert_allclose(np.asarray(moved.best_pose)[:2], expected_xy, atol=1e-6)
    dth = np.angle(np.exp(1j * (float(moved.best_pose[2]) - th - yaw)))
    assert abs(dth) < 1e-6
    assert float(moved.score[moved.best]) == pytest.approx(float(result.score[result.best]), abs=1e-6)


# ---------------------------------------------------------------- reach vs Pinocchio
def _pinocchio_reach(p_base_target, seeds=6):
    """Independent check: position IK with Pinocchio on the official URDF + scipy bounded least
    squares over lift, the four telescoping joints (equal shares) and wrist yaw."""
    import pinocchio as pin
    import stretch_urdf
    from scipy.optimize import least_squares

    from joinjax.robots import stretch3

    model = pin.buildModelFromUrdf(str(Path(stretch_urdf.__file__).parent / stretch3.URDF))
    data = model.createData()
    fid = model.getFrameId("link_grasp_center")
    idx = {n: model.idx_qs[model.getJointId(n)] for n in
           ["joint_lift", "joint_arm_l0", "joint_arm_l1", "joint_arm_l2", "joint_arm_l3", "joint_wrist_yaw"]}  # fmt: skip

    def residual(x):
        q = pin.neutral(model)
        q[idx["joint_lift"]] = x[0]
        for k in ("joint_arm_l0", "joint_arm_l1", "joint_arm_l2", "joint_arm_l3"):
            q[idx[k]] = x[1] / 4
        q[idx["joint_wrist_yaw"]] = x[2]
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].translation - p_base_target

    best = np.inf
    rng = np.random.default_rng(0)
    for _ in range(seeds):
        x0 = rng.uniform([0, 0, -1.75], [1.1, 0.52, 4.0])
        sol = least_squares(residual, x0, bounds=([0, 0, -1.75], [1.1, 0.52, 4.0]))
        best = min(best, float(np.linalg.norm(sol.fun)))
    return best


def test_reach_filter_agrees_with_pinocchio_ik(result, stretch):
    _, _, p_target, _ = tabletop()
    rng = np.random.default_rng(3)
    removed = np.asarray(result.removed_by)
    candidates = np.asarray(result.candidates)
    checked = 0
    for i in rng.permutation(len(candidates))[:200]:
        if removed[i] == 1:  # footprint collision: reach not evaluated meaningfully
            continue
        x, y, th = candidates[i]
        p_base = yaw_R(th).T @ (p_target - np.array([x, y, 0.0]))
        err = _pinocchio_reach(p_base)
        if 0.5 * CFG.reach_tol < err < 3 * CFG.reach_tol:
            continue  # on the boundary of the reachable set: either answer is fine
        assert (removed[i] != 2) == (err <= CFG.reach_tol), (i, err, float(result.reach_err[i]))
        checked += 1
        if checked >= 40:
            break
    assert checked >= 20


@pytest.mark.x64(False)  # filter verdicts and properties, no float64 oracle: the planner's float32
def test_optax_refinement_never_returns_a_worse_or_infeasible_pose(stretch):
    from dataclasses import replace

    coarse = BasePoseConfig(extent=1.0, spacing=0.25, n_headings=4)  # room for refinement to help
    world, T_a, p_target, p_anchor_ee = tabletop()
    problem = make_problem(p_target, p_anchor_ee, T_a, world, stretch.home)
    refined = BasePosePlanner(stretch, replace(coarse, refine=True)).plan(problem)
    n = coarse.n_candidates
    assert refined.candidates.shape[0] == n + 1  # the refined pose is one extra row, after the grid's
    # the grid's own rows are the grid-only plan (one program: refinement is a stage after the grid)
    grid = base_pose.candidate_grid(problem.p_world_target, problem.T_world_anchor, coarse)
    np.testing.assert_allclose(np.asarray(refined.candidates[:n]), np.asarray(grid), atol=1e-6)
    grid_feasible = np.asarray(refined.removed_by[:n]) == 0
    assert grid_feasible.any()
    grid_best = float(np.asarray(refined.score[:n])[grid_feasible].max())
    best = int(refined.best)
    assert float(refined.score[best]) >= grid_best - 1e-12
    assert int(refined.removed_by[best]) == 0
    # on this coarse grid the continuous optimum is clearly better than the best grid point
    assert best == n
    assert float(refined.score[best]) > grid_best + 0.02
    # and the refined pose passes the exact filters again when evaluated on its own
    assert _single(stretch, world, T_a, p_target, p_anchor_ee, np.asarray(refined.best_pose)) == 0
