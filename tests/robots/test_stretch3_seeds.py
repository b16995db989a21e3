"""The Stretch's closed-form reach and look-at seeds against FK of the model."""

import jax.numpy as jnp
import numpy as np

import joinjax
from joinjax.robots import stretch3


def test_reach_seed_inverts_fk_over_the_whole_joint_range():
    robot = joinjax.load_robot("stretch3")
    geom = stretch3.reach_geometry(robot)
    idx = [robot.joint_index(j) for j in ("joint_lift", "joint_arm", "joint_wrist_yaw")]
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = np.zeros(robot.nq)
        q[idx] = rng.uniform(robot.lower[idx], robot.upper[idx])
        target = np.asarray(robot.fk(q, "link_grasp_center")[0])
        x = np.asarray(stretch3.reach_seed(geom, jnp.asarray(target), robot.lower[idx], robot.upper[idx]))
        assert np.all(x >= robot.lower[idx] - 1e-12) and np.all(x <= robot.upper[idx] + 1e-12)
        q2 = q.copy()
        q2[idx] = x
        np.testing.assert_allclose(robot.fk(q2, "link_grasp_center")[0], target, atol=1e-6)


def test_reach_seed_of_an_unreachable_target_stays_in_limits_and_misses():
    robot = joinjax.load_robot("stretch3")
    geom = stretch3.reach_geometry(robot)
    idx = [robot.joint_index(j) for j in ("joint_lift", "joint_arm", "joint_wrist_yaw")]
    target = np.array([0.0, -2.0, 0.8])  # 2 m out along the arm
    x = np.asarray(stretch3.reach_seed(geom, jnp.asarray(target), robot.lower[idx], robot.upper[idx]))
    assert np.all(x >= robot.lower[idx]) and np.all(x <= robot.upper[idx])
    q = np.zeros(robot.nq)
    q[idx] = x
    assert np.linalg.norm(np.asarray(robot.fk(q, "link_grasp_center")[0]) - target) > 0.5


def test_look_at_seed_points_the_camera_within_a_few_degrees():
    robot = joinjax.load_robot("stretch3")
    geom = stretch3.reach_geometry(robot)
    i_pan, i_tilt = robot.joint_index("joint_head_pan"), robot.joint_index("joint_head_tilt")
    rng = np.random.default_rng(1)
    for _ in range(50):
        target = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(0.4, 1.0)])
        if np.hypot(target[0], target[1]) < 0.5:
            continue
        pan, tilt = stretch3.look_at_seed(geom, jnp.asarray(target))
        q = robot.home.copy()
        q[:3] = 0.0
        q[i_pan], q[i_tilt] = float(pan), float(tilt)
        p, R = map(np.asarray, robot.fk(q, "camera_color_optical_frame"))
        u = (target - p) / np.linalg.norm(target - p)
        assert np.degrees(np.arccos(np.clip(u @ R[:, 2], -1, 1))) < 6.0
