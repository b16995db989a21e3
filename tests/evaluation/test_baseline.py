"""The baseline's geometric grasp sampler on constructed point clouds with known answers."""

import math

import numpy as np
import pytest

from joinjax.evaluation.baseline import SamplerConfig, estimate_normals, proximity_index, sample_grasps


@pytest.fixture(scope="module")
def gripper():
    from joinjax.grasp import GripperModel
    from joinjax.robots import load_robot

    return GripperModel.from_model(load_robot("stretch3").mj_model, 0.10)


def _cylinder(radius, height, centre, n_around=72, n_up=30, arc=(0.0, 2 * math.pi)):
    a = np.linspace(*arc, n_around, endpoint=False)
    z = np.linspace(-height / 2, height / 2, n_up)
    A, Z = np.meshgrid(a, z)
    return np.stack([radius * np.cos(A).ravel(), radius * np.sin(A).ravel(), Z.ravel()], -1) + centre


def test_normals_of_a_plane_face_the_camera():
    g = np.linspace(-0.05, 0.05, 15)
    X, Y = np.meshgrid(g, g)
    pts = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], -1)
    for view, sign in (([0.0, 0.0, 1.0], 1.0), ([0.1, 0.0, -1.0], -1.0)):
        n = estimate_normals(pts, np.array(view), k=8)
        np.testing.assert_allclose(n[:, 2], sign, atol=1e-9)


def test_normals_of_a_cylinder_are_radial():
    c = np.array([0.5, 0.0, 0.8])
    pts = _cylinder(0.03, 0.12, c)
    n = estimate_normals(pts, c, k=10)  # a viewpoint on the axis: normals point inward
    radial = (pts - c) * [1, 1, 0]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.min(np.abs(np.sum(n * radial, axis=1))) > 0.98


def test_best_grasp_of_an_upright_bottle_closes_horizontally_across_it(gripper):
    centre = np.array([0.0, -0.6, 0.85])
    bottle = _cylinder(0.03, 0.16, centre, arc=(-math.pi, 0.0))  # the half the camera sees (y < axis)
    camera = np.array([0.0, -1.2, 1.0])
    cfg = SamplerConfig(n_samples=80, seed=1)
    gs = sample_grasps(bottle, bottle, camera, gripper, cfg)
    assert gs.valid.any()
    k = int(np.argmax(np.where(gs.valid, gs.quality, -1.0)))
    y = gs.R[k][:, 1]
    assert abs(y[2]) < 0.3, "the fingers close horizontally, across the bottle"
    a = gs.R[k][:, 0]
    assert abs(a[2]) < 0.5, "approached from the side the normals face"
    # frames are rotations; a vertical finger axis scores lower than the best horizontal one
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", gs.R, gs.R), np.broadcast_to(np.eye(3), gs.R.shape), atol=1e-9)
    vertical = gs.valid & (np.abs(gs.R[:, 2, 1]) > 0.9)
    if vertical.any():
        assert gs.quality[vertical].max() < gs.quality[k]


def test_an_object_wider_than_the_opening_never_fits(gripper):
    # a 0.20 m cube face-on: nothing fits between fingers 0.10 m apart
    g = np.linspace(-0.1, 0.1, 25)
    Y, Z = np.meshgrid(g, g)
    face = np.stack([np.full(Y.size, 0.5), Y.ravel(), 0.8 + Z.ravel()], -1)
    gs = sample_grasps(face, face, np.array([0.0, 0.0, 0.8]), gripper, SamplerConfig(n_samples=40))
    centre_hits = np.abs(gs.p[:, 1]) < 0.03
    assert not (gs.fits & centre_hits & (np.abs(gs.R[:, 1, 1]) > 0.9)).any()


def test_a_wall_behind_the_grasp_is_a_collision(gripper):
    centre = np.array([0.0, -0.6, 0.85])
    bottle = _cylinder(0.03, 0.16, centre, arc=(-math.pi, 0.0))
    camera = np.array([0.0, -1.2, 1.0])
    free = sample_grasps(bottle, bottle, camera, gripper, SamplerConfig(n_samples=60, seed=2))
    # a wall of points right where the palm must go (in front of the bottle, toward the camera)
    g = np.linspace(-0.15, 0.15, 40)
    X, Z = np.meshgrid(g, g)
    wall = np.stack([X.ravel(), np.full(X.size, -0.66), 0.85 + Z.ravel()], -1)
    blocked = sample_grasps(bottle, np.concatenate([bottle, wall]), camera, gripper, SamplerConfig(n_samples=60, seed=2))
    front = np.abs(free.R[:, 1, 0]) > 0.8  # approaching along +y (from the camera side)
    assert (~free.collision & front).any()
    assert blocked.collision[front].all()


def test_proximity_picks_the_nearest_feasible_candidate():
    cands = np.array([[0.0, 0.0, 0.0], [0.9, 0.0, 1.0], [0.5, 0.5, 0.0], [0.3, 0.0, 2.0]])
    removed = np.array([0, 0, 0, 1])  # the nearest one (0.3) is infeasible
    assert proximity_index(cands, removed, np.array([0.0, 0.05, 0.8])) == 0
    assert proximity_index(cands, removed, np.array([0.6, 0.4, 0.8])) == 2
    with pytest.raises(ValueError):
        proximity_index(cands, np.ones(4), np.zeros(3))


# ----------------------------------------------------------------------------- OK-Robot base rule
def _T_world_base(pose):
    """An independent planar transform (homogeneous 3x3) of a base pose (x, y, theta)."""
    x, y, th = pose
    return np.array([[math.cos(th), -math.sin(th), x], [math.sin(th), math.cos(th), y], [0.0, 0.0, 1.0]])


def _target_in_base(pose, p_world):
    return (np.linalg.inv(_T_world_base(pose)) @ np.array([p_world[0], p_world[1], 1.0]))[:2]


O_BASE, U_BASE = np.array([-0.02, -0.415]), np.array([0.0, -1.0])  # the Stretch's (reach_geometry)


def test_comfortable_cost_matches_the_formula_in_each_base_frame():
    from joinjax.evaluation.baseline import BaseRuleConfig, comfortable_base_cost

    rng = np.random.default_rng(0)
    cfg = BaseRuleConfig(reach_extension=0.26, facing_weight=0.2, drive_weight=0.05)
    cands = np.column_stack([rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40), rng.uniform(-math.pi, math.pi, 40)])
    target, start = np.array([0.3, 0.2, 0.8]), np.array([2.0, -1.0])
    cost = comfortable_base_cost(cands, target, start, O_BASE, U_BASE, cfg)
    for c, got in zip(cands, cost):
        rel = _target_in_base(c, target) - O_BASE
        s, lat = rel @ U_BASE, rel @ np.array([1.0, 0.0])  # u_perp of u = (0, -1) is (1, 0)
        want = abs(s - 0.26) + 0.2 * abs(math.atan2(abs(lat), s)) + 0.05 * np.linalg.norm(c[:2] - start)
        assert got == pytest.approx(want, abs=1e-12)


def test_base_rule_parks_at_comfortable_reach_facing_the_target_not_tucked_in():
    from joinjax.evaluation.baseline import BaseRuleConfig, comfortable_base_order

    target = np.array([0.0, 0.0, 0.8])
    # the pose that puts the target on the arm's line at r_c: base at target - R(theta) (o + r_c u)
    th = 0.4
    R = _T_world_base((0.0, 0.0, th))[:2, :2]
    good_xy = target[:2] - R @ (O_BASE + 0.26 * U_BASE)
    cands = np.array([
        [0.05, 0.05, th],                 # nearest the target (the old proximity pick): tucked in
        [*good_xy, th],                   # comfortable and facing
        [*good_xy, th + math.pi / 2],     # same place, arm pointing away
        [*(good_xy + 0.02), th],          # almost as good, but infeasible
    ])  # fmt: skip
    removed = np.array([0, 0, 0, 1])
    order = comfortable_base_order(cands, removed, target, np.array([3.0, 3.0]), O_BASE, U_BASE, BaseRuleConfig(), k=8)
    assert order[0] == 1
    assert 3 not in order
    rel = _target_in_base(cands[order[0]], target) - O_BASE
    assert rel @ U_BASE == pytest.approx(0.26, abs=1e-9) and abs(rel[0]) < 1e-9
    with pytest.raises(ValueError):
        comfortable_base_order(cands, np.ones(4, int), target, np.zeros(2), O_BASE, U_BASE)


def test_diverse_order_keeps_ranked_poses_apart():
    from joinjax.evaluation.baseline import diverse_order

    rng = np.random.default_rng(1)
    cands = np.column_stack([rng.uniform(-0.5, 0.5, 300), rng.uniform(-0.5, 0.5, 300), rng.uniform(-math.pi, math.pi, 300)])
    key = rng.uniform(size=300)
    removed = (rng.uniform(size=300) < 0.3).astype(int)
    order = diverse_order(cands, key, removed, 8, 0.15, 30.0)
    assert len(order) == 8 and np.all(removed[order] == 0)
    assert order[0] == np.argmin(np.where(removed == 0, key, np.inf))  # the best one first
    assert np.all(np.diff(key[order]) > 0)
    for a in range(len(order)):
        for b in range(a):
            i, j = order[a], order[b]
            dth = abs((cands[i, 2] - cands[j, 2] + math.pi) % (2 * math.pi) - math.pi)
            assert np.linalg.norm(cands[i, :2] - cands[j, :2]) >= 0.15 or math.degrees(dth) >= 30.0


# ----------------------------------------------------------------------------- its own collisions
def test_a_plate_in_the_approach_path_removes_the_grasps_that_sweep_through_it(gripper):
    centre = np.array([0.0, -0.6, 0.85])
    bottle = _cylinder(0.03, 0.16, centre, arc=(-math.pi, 0.0))
    camera = np.array([0.0, -1.2, 1.0])
    cfg = SamplerConfig(n_samples=60, seed=2, approach_distance=0.10, approach_step=0.01, approach_top_k=240)
    free = sample_grasps(bottle, bottle, camera, gripper, cfg)
    # a plate across the path of grasps approaching along +y, behind every gripper box at the
    # grasp pose (so the final pose is untouched) but inside the last 10 cm of the approach
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    corners = gripper.center[:, None, :] + np.einsum("bij,bkj->bki", gripper.rot, signs[None] * gripper.half[:, None, :])
    min_x = float(corners[..., 0].min())  # the gripper's back end, grasp frame (x = approach)
    y_plate = centre[1] - 0.03 + min_x - 0.04  # 4 cm behind the back of a grasp on the surface
    g = np.linspace(-0.04, 0.04, 20)
    X, Z = np.meshgrid(g, g)
    plate = np.stack([X.ravel(), np.full(X.size, y_plate), 0.85 + Z.ravel()], -1)
    blocked = sample_grasps(bottle, np.concatenate([bottle, plate]), camera, gripper, cfg)
    a = free.R[:, :, 0]
    front = free.valid & (a[:, 1] > 0.99) & (np.abs(free.p[:, 0]) < 0.01) & (np.abs(free.p[:, 2] - 0.85) < 0.02)  # +y, near the plate's axis
    assert front.any() and free.approach_free[front].all()
    assert not blocked.collision[front].any(), "the plate is out of reach of the gripper at the grasp pose"
    assert not blocked.approach_free[front].any() and not blocked.usable[front].any()


def test_pregrasp_room_is_the_distance_to_the_first_joint_limit():
    from joinjax.evaluation.baseline import pregrasp_room

    # columns: base forward (+x), lift (+z), arm (-y)
    J = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    lo, hi = np.array([-np.inf, 0.0, 0.0]), np.array([np.inf, 1.1, 0.52])
    q = np.array([0.0, 1.05, 0.03])
    # approach out along the arm (-y): backing off retracts the arm, 0.03 m left
    assert pregrasp_room(J, q, lo, hi, np.array([0.0, -1.0, 0.0])) == pytest.approx(0.03)
    # top-down: backing off raises the lift, 0.05 m left
    assert pregrasp_room(J, q, lo, hi, np.array([0.0, 0.0, -1.0])) == pytest.approx(0.05)
    # along the heading: the base has no limit
    assert pregrasp_room(J, q, lo, hi, np.array([1.0, 0.0, 0.0])) == np.inf
    # 45 degrees down and out: both move at 1/sqrt(2) per metre; the arm runs out first
    a = np.array([0.0, -1.0, -1.0]) / math.sqrt(2)
    assert pregrasp_room(J, q, lo, hi, a) == pytest.approx(0.03 * math.sqrt(2))


def test_chunked_collision_counts_equal_one_vmap_over_a_rendered_scene_cloud(gripper):
    """`_collision_counts` (candidates in chunks) gives, candidate by candidate, the count of a
    single vmap of `gripper_collision` over all of them, on a shipped scene's close cloud with
    candidates on and around the target (some free, some colliding), for a bucket that is not
    a multiple of the chunk."""
    import jax
    import jax.numpy as jnp
    from scipy.spatial.transform import Rotation

    from joinjax.evaluation.baseline import _collision_counts
    from joinjax.grasp import gripper_collision
    from joinjax.scene import build_world

    world = build_world("pour", seed=0)
    rgbd = world.render()
    rng = np.random.default_rng(0)
    cloud = rgbd.points_world[rng.choice(len(rgbd.points_world), 4096, replace=False)]
    valid = rng.random(4096) > 0.1
    seen = rgbd.mask(world.truth.target_object)[rgbd.pixels[:, 1], rgbd.pixels[:, 0]]
    obj = rgbd.points_world[seen]
    K = 101
    p = obj[rng.choice(len(obj), K)] + rng.normal(0.0, 0.03, (K, 3))
    R = Rotation.random(K, random_state=3).as_matrix()
    f = jnp.result_type(float)
    ref = jax.vmap(lambda g_R, g_p: gripper_collision(gripper, jnp.asarray(0.005, f), g_R, g_p, jnp.asarray(cloud, f),
                                                      jnp.asarray(valid)))(jnp.asarray(R, f), jnp.asarray(p, f))  # fmt: skip
    ref = np.asarray(ref)
    assert (ref == 0).any() and (ref > 0).any(), "the case needs free and colliding candidates"
    np.testing.assert_array_equal(_collision_counts(gripper, 0.005, R, p, cloud, valid, 101), ref)
    np.testing.assert_array_equal(_collision_counts(gripper, 0.005, R[:7], p[:7], cloud, valid, 128), ref[:7])
