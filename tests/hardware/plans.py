"""Plans for the robot tests, built from the Stretch model's own FK (so they are exactly consistent)."""

from __future__ import annotations

import numpy as np

from joinjax.plan import Plan
from joinjax.hardware.base import STRETCH_JOINTS

#: a reachable grasp configuration: base at (1.0, 0.5) heading 0.3 rad, lift 0.8 m, arm 0.3 m
Q_GRASP = np.array([1.0, 0.5, 0.3, 0.8, 0.3, 0.1, -0.3, 0.2, -1.5, -0.7])
#: the summon pose the tests start from: base at the origin, arm retracted, wrist stowed
Q_START = np.array([0.0, 0.0, 0.0, 0.6, 0.05, 3.0, 0.0, 0.0, 0.0, -0.6])


def make_plan(robot, q_grasp=Q_GRASP, approach=None, **changes) -> Plan:
    """A `Plan` whose T_world_grasp is FK(q_grasp) and whose approach is the grasp frame's x axis."""
    q_grasp = np.asarray(q_grasp, dtype=np.float64)
    p, R = robot.fk(q_grasp, "link_grasp_center")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.asarray(R), np.asarray(p)
    c, s = np.cos(q_grasp[2]), np.sin(q_grasp[2])
    T_world_base = np.array([[c, -s, 0, q_grasp[0]], [s, c, 0, q_grasp[1]], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    a = T[:3, 0] if approach is None else np.asarray(approach, dtype=np.float64)
    fields = dict(
        task="help lift the box", mode="same_object", motion_type="linear", target_description="the left side",
        p_world_target=T[:3, 3].copy(), p_world_target_refined=T[:3, 3].copy(), d_world_linear=np.array([0, 0, 1.0]),
        d_world_angular=None, base_pose_world=q_grasp[:3].copy(), q_view=q_grasp.copy(), T_world_grasp=T,
        T_base_grasp=np.linalg.inv(T_world_base) @ T, q_grasp=q_grasp, approach_world=a / np.linalg.norm(a),
        scores={"S": 0.8, "w_task": 0.1}, counts={}, timings={}, joint_names=STRETCH_JOINTS,
    )
    fields.update(changes)
    return Plan(**fields)
