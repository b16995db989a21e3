"""Collision kernels against closed-form distances and against each other."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from joinjax.collision import (
    CollisionWorld, RobotSpheres, robot_world_distance, robot_world_distance_culled, segment_box_hit, segment_segment_distance,
    sphere_box_distance, sphere_capsule_distance, sphere_clusters, sphere_world_distance, spheres_for_box,
)  # fmt: skip

pytestmark = pytest.mark.x64  # distances against closed forms at float64 tolerances


def yaw(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_sphere_box_distance_closed_forms():
    R = yaw(0.3)
    center, half = np.array([1.0, 2.0, 0.5]), np.array([0.3, 0.2, 0.1])
    face = center + R @ np.array([0.3 + 0.25, 0.0, 0.0])  # 0.25 beyond the +x face
    assert float(sphere_box_distance(face, 0.05, center, R, half)) == pytest.approx(0.20, abs=1e-6)
    corner = center + R @ (half + np.array([0.03, 0.04, 0.0]))
    assert float(sphere_box_distance(corner, 0.0, center, R, half)) == pytest.approx(0.05, abs=1e-6)
    assert float(sphere_box_distance(center, 0.0, center, R, half)) == pytest.approx(-0.1, abs=1e-9)  # inside


def test_sphere_capsule_and_segment_distances():
    a, b = np.zeros(3), np.array([0.0, 0.0, 1.0])
    assert float(sphere_capsule_distance(np.array([0.5, 0, 0.5]), 0.1, a, b, 0.2)) == pytest.approx(0.2, abs=1e-6)
    assert float(sphere_capsule_distance(np.array([0, 0, 1.6]), 0.1, a, b, 0.2)) == pytest.approx(0.3, abs=1e-6)
    d = segment_segment_distance(np.array([-1.0, 0.3, 0.5]), np.array([1.0, 0.3, 0.5]), a, b)
    assert float(d) == pytest.approx(0.3, abs=1e-6)
    assert float(segment_segment_distance(a, a, np.array([0.0, 1, 0]), np.array([0.0, 1, 0]))) == pytest.approx(1.0)


def test_segment_box_hit_cases():
    center, half, R = np.zeros(3), np.array([0.5, 0.5, 0.5]), np.eye(3)
    assert bool(segment_box_hit(np.array([-2.0, 0, 0]), np.array([2.0, 0, 0]), center, R, half))
    assert not bool(segment_box_hit(np.array([-2.0, 0.6, 0]), np.array([2.0, 0.6, 0]), center, R, half))
    assert not bool(segment_box_hit(np.array([-2.0, 0, 0]), np.array([-1.0, 0, 0]), center, R, half))  # stops short
    assert bool(segment_box_hit(np.array([-2.0, 0.6, 0]), np.array([2.0, 0.6, 0]), center, R, half, 0.2))


def test_robot_world_distance_matches_the_per_sphere_kernel():
    rng = np.random.default_rng(0)
    boxes = [(rng.uniform(-1, 1, 3), yaw(rng.uniform(-3, 3)), rng.uniform(0.05, 0.4, 3), "environment") for _ in range(7)]
    caps = [(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(0.02, 0.2), "user") for _ in range(5)]
    world = CollisionWorld.build(boxes, caps).padded(10, 8)
    centres, radii = rng.uniform(-1.5, 1.5, (40, 3)), rng.uniform(0.01, 0.1, 40)
    d, g = robot_world_distance(jnp.asarray(centres), jnp.asarray(radii), world)
    per = [sphere_world_distance(jnp.asarray(c), r, world) for c, r in zip(centres, radii)]
    i = int(np.argmin([float(x[0]) for x in per]))
    assert float(d) == pytest.approx(float(per[i][0]), abs=1e-9) and int(g) == int(per[i][1])


def _robot_near_world(rng, n_boxes=9, n_caps=6):
    """A random world (padded) and a random robot of 30 spheres on 3 "geoms" placed among it."""
    boxes = [(rng.uniform(-1, 1, 3), yaw(rng.uniform(-3, 3)), rng.uniform(0.05, 0.4, 3), "environment") for _ in range(n_boxes)]
    caps = [(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(0.02, 0.2), "user") for _ in range(n_caps)]
    world = CollisionWorld.build(boxes, caps).padded(n_boxes + 3, n_caps + 2)
    base = rng.uniform(-1.2, 1.2, 3)
    centres = base + np.concatenate([rng.normal(0, s, (10, 3)) for s in (0.05, 0.2, 0.5)])
    return world, centres, rng.uniform(0.01, 0.12, 30), np.repeat([0, 1, 2], 10)


def test_sphere_clusters_partition_the_spheres_within_the_excess():
    rng = np.random.default_rng(3)
    _, centres, radii, geom = _robot_near_world(rng)
    for excess in (0.0, 0.1, 0.3, 10.0):
        clusters = sphere_clusters(centres, radii, geom, excess)
        assert sorted(np.concatenate(clusters).tolist()) == list(range(30))  # each sphere exactly once
        for ix in clusters:
            assert len(set(geom[ix])) == 1  # never across geoms
            bound = np.max(np.linalg.norm(centres[ix] - centres[ix].mean(0), axis=1) + radii[ix])
            assert len(ix) == 1 or bound - radii[ix].max() <= excess + 1e-12
    assert len(sphere_clusters(centres, radii, geom, 10.0)) == 3 and len(sphere_clusters(centres, radii, geom, 0.0)) == 30


@pytest.mark.parametrize("seed", range(2))
def test_the_culled_distance_is_the_whole_worlds_wherever_it_is_certified(seed):
    """`robot_world_distance_culled` against `robot_world_distance` on random worlds and robots
    moved about: where ``certified``, the same distance and group; with every primitive kept,
    always certified; with one of each kept, sometimes not (the caller's fallback is needed)."""
    rng = np.random.default_rng(seed)
    world, centres, radii, geom = _robot_near_world(rng)
    clusters = sphere_clusters(centres, radii, geom, 0.2)
    full = jax.jit(jax.vmap(lambda c: robot_world_distance(c, jnp.asarray(radii), world)))
    shifts = rng.uniform(-1.0, 1.0, (200, 3))
    poses = jnp.asarray(centres[None] + shifts[:, None])  # the robot moved rigidly to 200 places
    d_full, g_full = map(np.asarray, full(poses))
    certified_somewhere = {}
    for kb, kc in ((1, 1), (2, 1), (3, 3), (0, 2), (world.n_boxes, world.n_capsules)):
        culled = jax.jit(jax.vmap(lambda c, kb=kb, kc=kc: robot_world_distance_culled(c, jnp.asarray(radii), world, clusters, kb, kc)))
        d, g, ok = map(np.asarray, culled(poses))
        np.testing.assert_allclose(d[ok], d_full[ok], rtol=0, atol=1e-12, err_msg=f"k = {kb}, {kc}")
        np.testing.assert_array_equal(g[ok], g_full[ok])
        assert np.all(d >= d_full - 1e-12)  # a subset of the primitives: never nearer than the whole world
        certified_somewhere[kb, kc] = ok.mean()
    assert certified_somewhere[world.n_boxes, world.n_capsules] == 1.0
    assert 0.0 < certified_somewhere[1, 1] < 1.0


def test_padding_never_collides_and_select_keeps_groups():
    world = CollisionWorld.build([(np.zeros(3), np.eye(3), np.ones(3) * 0.1, "object")],
                                 [(np.zeros(3), np.ones(3), 0.1, "user")])  # fmt: skip
    padded = world.padded(4, 3)
    d, _ = robot_world_distance(jnp.array([[5.0, 5.0, 5.0]]), jnp.array([0.1]), padded)
    assert float(d) > 1.0
    assert padded.select("user").n_boxes == 0 and padded.select("user").n_capsules == 1
    with pytest.raises(ValueError, match="bucket"):
        world.padded(0, 3)


def test_spheres_cover_their_box():
    half = np.array([0.3, 0.05, 0.12])
    centres, radii = spheres_for_box(half)
    pts = np.random.default_rng(1).uniform(-half, half, (2000, 3))
    covered = np.min(np.linalg.norm(pts[:, None] - centres[None], axis=-1) - radii[None], axis=1) <= 1e-12
    assert covered.all()


def test_robot_spheres_follow_the_bodies():
    import joinjax

    robot = joinjax.load_robot("stretch3")
    spheres = RobotSpheres.from_model(robot.mj_model, ["col_arm_inner"])
    q = robot.home.copy()
    p0 = spheres.world_spheres(*robot.body_poses(q))
    q[robot.joint_index("joint_arm")] += 0.2
    p1 = spheres.world_spheres(*robot.body_poses(q))
    # the arm extends along the base's -y
    np.testing.assert_allclose(np.asarray(p1 - p0), np.tile([0.0, -0.2, 0.0], (len(spheres.radius), 1)), atol=1e-4)
    with pytest.raises(KeyError, match="col_nope"):
        RobotSpheres.from_model(robot.mj_model, ["col_nope"])
