"""Collision kernels against closed-form distances and against each other."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from joinjax.collision import (
    CollisionWorld, RobotSpheres, robot_world_distance, segment_box_hit, segment_segment_distance,
    sphere_box_distance, sphere_capsule_distance, sphere_world_distance, spheres_for_box,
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
