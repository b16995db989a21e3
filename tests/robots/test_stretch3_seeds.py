"""The Stretch's closed-form reach and look-at seeds against FK of the model."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import joinjax
from joinjax.robots import stretch3

REACH = ("joint_lift", "joint_arm", "joint_wrist_yaw")


@pytest.fixture(scope="module")
def robot():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def geom(robot):
    return stretch3.reach_geometry(robot)


@pytest.fixture(scope="module")
def kernels(robot, geom):
    """(reach_seed of targets [B, 3], FK of the grasp centre of q [B, nq]): each one compiled
    kernel for the whole batch (not op by op per call)."""
    idx = [robot.joint_index(j) for j in REACH]
    lower, upper = robot.lower[idx], robot.upper[idx]
    seed = jax.jit(jax.vmap(lambda p: stretch3.reach_seed(geom, p, lower, upper)))
    fk = jax.jit(lambda q: robot.fk(q, "link_grasp_center")[0])
    return (lambda p: np.asarray(seed(jnp.asarray(p)))), (lambda q: np.asarray(fk(jnp.asarray(q))))


def test_reach_seed_inverts_fk_over_the_whole_joint_range(robot, kernels):
    seed, fk = kernels
    idx = [robot.joint_index(j) for j in REACH]
    # 100 configurations over the joint range (the draws of 100 rng.uniform(lower, upper) calls)
    q = np.zeros((100, robot.nq))
    q[:, idx] = np.random.default_rng(0).uniform(robot.lower[idx], robot.upper[idx], size=(100, 3))
    target = fk(q)
    x = seed(target)
    assert x.shape == (100, 3)
    assert np.all(x >= robot.lower[idx] - 1e-12) and np.all(x <= robot.upper[idx] + 1e-12)
    q2 = q.copy()
    q2[:, idx] = x
    np.testing.assert_allclose(fk(q2), target, atol=1e-6)


def test_reach_seed_of_an_unreachable_target_stays_in_limits_and_misses(robot, kernels):
    seed, fk = kernels
    idx = [robot.joint_index(j) for j in REACH]
    target = np.array([0.0, -2.0, 0.8])  # 2 m out along the arm
    (x,) = seed(target[None])
    assert np.all(x >= robot.lower[idx]) and np.all(x <= robot.upper[idx])
    q = np.zeros(robot.nq)
    q[idx] = x
    assert np.linalg.norm(fk(q[None])[0] - target) > 0.5


def test_look_at_seed_points_the_camera_within_a_few_degrees(robot, geom):
    i_pan, i_tilt = robot.joint_index("joint_head_pan"), robot.joint_index("joint_head_tilt")
    # 50 targets around the robot (the draws of 50 (x, y, z) rng.uniform calls), those within
    # 0.5 m of the base axis left out; seeded and FK'd in one batch each
    target = np.random.default_rng(1).uniform([-1.5, -1.5, 0.4], [1.5, 1.5, 1.0], size=(50, 3))
    target = target[np.hypot(target[:, 0], target[:, 1]) >= 0.5]
    assert len(target) > 30
    pan, tilt = map(np.asarray, jax.jit(jax.vmap(lambda p: stretch3.look_at_seed(geom, p)))(jnp.asarray(target)))
    q = np.tile(robot.home, (len(target), 1))
    q[:, :3] = 0.0
    q[:, i_pan], q[:, i_tilt] = pan, tilt
    p, R = map(np.asarray, jax.jit(lambda q: robot.fk(q, "camera_color_optical_frame"))(jnp.asarray(q)))
    u = (target - p) / np.linalg.norm(target - p, axis=1, keepdims=True)
    assert np.all(np.degrees(np.arccos(np.clip(np.einsum("ki,ki->k", u, R[:, :, 2]), -1, 1))) < 6.0)
