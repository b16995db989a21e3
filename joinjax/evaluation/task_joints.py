"""The complement's task joints: the columns of the task motion's resolved rate, and the pre-grasp.

Execution (`joinjax.evaluation.execution`) moves a mobile complement's base along its heading
only (a differential drive, TIAGo's PMB-2 as the Stretch's base: forward or back, no sideways
step; turning happens while driving) and its arm joints (`RobotSpec.arm_joints`): the
resolved-rate columns are [base forward, arm joints...], J_fwd = cos(theta) J_x + sin(theta) J_y,
weighted by the spec's `RobotSpec.task_joint_cost` (`task_joints`). The head is never a task
joint (it keeps the view's pan / tilt).

The pre-grasp (`pregrasp`) is q* backed off along the approach with the grasp frame's
orientation held: by the prismatic motions alone where they span 3-D (the Stretch's base
forward, lift and telescope translate the gripper without turning it: one linear solve), else
by the weighted resolved rate over every task joint (TIAGo: one prismatic torso).
"""

from __future__ import annotations

import math

import numpy as np

from joinjax.evaluation.kinematics import _I6, rotation_vector
from joinjax.evaluation.sim import KinematicSim

__all__ = ["task_joints", "active_jacobian", "apply_rate", "offset_pose", "pregrasp", "pose_error"]


def task_joints(sim: KinematicSim, joint_cost=None) -> tuple[tuple[int, ...], np.ndarray]:
    """The complement's task joints and their costs: (q indices of the arm joints, cost[1 + n]),
    the base's forward motion along its heading in front (column 0).

    Keys of `RobotSpec.task_joint_cost`: the base's first joint (x of the base frame: forward,
    the Stretch's virtual joint of Phase 3; TIAGo's differential drive moves the same way),
    then every arm joint. A spec pricing another base joint (sideways, turning) is an error:
    the task motion moves a mobile base along its heading only (it turns while driving).
    ``joint_cost`` (one per column; `ExecutionConfig.joint_cost`) replaces the spec's."""
    robot = sim.world.complement
    spec = robot.spec
    forward = robot.joint_names[sim.base_x]
    names = (forward, *spec.arm_joints)
    extra = sorted(set(spec.task_joint_cost) - set(names))
    if extra:
        raise ValueError(f"robot spec {spec.name!r}: task_joint_cost names {extra}, which the task motion does not move "
                         f"(only {forward!r}, the base's forward motion, and the arm joints {spec.arm_joints})")  # fmt: skip
    if joint_cost is not None:
        if len(joint_cost) != len(names):
            raise ValueError(f"ExecutionConfig.joint_cost needs {len(names)} costs for {spec.name} ({', '.join(names)}); "
                             f"got {tuple(joint_cost)} (fix execution.joint_cost)")  # fmt: skip
        cost = np.asarray(joint_cost, np.float64)
    else:
        missing = [j for j in names if j not in spec.task_joint_cost]
        if missing:
            raise ValueError(f"robot spec {spec.name!r} has no task_joint_cost for {missing}; give execution.joint_cost "
                             f"or add them to its RobotSpec.task_joint_cost")  # fmt: skip
        cost = np.array([float(spec.task_joint_cost[j]) for j in names])
    return tuple(int(robot.joint_index(j)) for j in spec.arm_joints), cost


def pose_error(T_ref: np.ndarray, T: np.ndarray) -> np.ndarray:
    """[p_ref - p; log(R_ref R^T)] (`joinjax.evaluation.kinematics.rotation_vector`)."""
    return np.concatenate([T_ref[:3, 3] - T[:3, 3], rotation_vector(T_ref[:3, :3] @ T[:3, :3].T)])


def active_jacobian(sim: KinematicSim, active: tuple[int, ...]) -> np.ndarray:
    """J[6, 1 + n]: the grasp frame's Jacobian over the base's forward motion along its heading,
    J_fwd = cos(theta) J_x + sin(theta) J_y, then the ``active`` joints."""
    J = sim.jacobian()
    th = sim.q[sim.base_yaw]
    fwd = math.cos(th) * J[:, sim.base_x] + math.sin(th) * J[:, sim.base_y]
    return np.column_stack([fwd, J[:, list(active)]])


def apply_rate(sim: KinematicSim, q: np.ndarray, dq_a: np.ndarray, active: tuple[int, ...]) -> np.ndarray:
    q = q.copy()
    th = q[sim.base_yaw]
    q[sim.base_x] += dq_a[0] * math.cos(th)
    q[sim.base_y] += dq_a[0] * math.sin(th)
    q[list(active)] += dq_a[1:]
    return np.clip(q, sim.lower, sim.upper)


def _prismatic_pregrasp(sim: KinematicSim, q_grasp: np.ndarray, a: np.ndarray, standoff: float,
                        prismatic: tuple[int, ...]) -> tuple[np.ndarray, float]:  # fmt: skip
    """q* moved back along -a by base forward and the ``prismatic`` arm joints (they translate
    the grasp frame without turning it): dq = lstsq(J_pos, -a) per metre, s shortened at their
    limits (the base has none)."""
    J = active_jacobian(sim, prismatic)[:3]
    dq = np.linalg.lstsq(J, -a, rcond=None)[0]  # per metre
    s = float(standoff)
    for k, i in enumerate(prismatic, start=1):
        if dq[k] > 1e-12:
            s = min(s, (sim.upper[i] - q_grasp[i]) / dq[k])
        elif dq[k] < -1e-12:
            s = min(s, (sim.lower[i] - q_grasp[i]) / dq[k])
    s = max(s, 0.0)
    q = q_grasp.copy()
    th = q[sim.base_yaw]
    q[sim.base_x] += s * dq[0] * math.cos(th)
    q[sim.base_y] += s * dq[0] * math.sin(th)
    for k, i in enumerate(prismatic, start=1):
        q[i] += s * dq[k]
    return q, s


def offset_pose(sim: KinematicSim, q: np.ndarray, dp_world, *, joint_cost=None, damping: float = 1e-4,
                iterations: int = 20) -> np.ndarray:  # fmt: skip
    """q with the grasp frame moved by ``dp_world`` (m, world) and its orientation held: the
    weighted resolved rate of the task motion over the task joints (`task_joints`),

        dq = W^-1 J^T (J W^-1 J^T + damping I)^-1 e,   e = [p_0 + dp - p; log(R_0 R^T)],

    ``iterations`` steps from q, clipped to the joint limits (short of dp where a joint runs
    out; the caller measures what was reached). Leaves ``sim`` at the result."""
    active, cost = task_joints(sim, joint_cost)
    w_inv = 1.0 / cost
    q = np.asarray(q, np.float64).copy()
    sim.set_q(q)
    T_goal = sim.T_world_grasp()
    T_goal[:3, 3] += np.asarray(dp_world, np.float64)
    for _ in range(iterations):
        e = pose_error(T_goal, sim.T_world_grasp())
        if np.linalg.norm(e[:3]) < 1e-4 and np.linalg.norm(e[3:]) < 1e-3:
            break
        J = active_jacobian(sim, active)
        dq = w_inv * (J.T @ np.linalg.solve((J * w_inv) @ J.T + damping * _I6, e))
        q = apply_rate(sim, q, dq, active)
        sim.set_q(q)
    return q


def _ik_pregrasp(sim: KinematicSim, q_grasp: np.ndarray, a: np.ndarray, standoff: float, joint_cost,
                 damping: float) -> tuple[np.ndarray, float]:  # fmt: skip
    """q* moved back along -a with the orientation held (`offset_pose` from q*); the standoff
    used is what the grasp frame moved along -a: s = (p* - p_pre) . a (short of ``standoff``
    where a joint ran out)."""
    sim.set_q(q_grasp)
    p_grasp = sim.T_world_grasp()[:3, 3].copy()
    q = offset_pose(sim, q_grasp, -float(standoff) * a, joint_cost=joint_cost, damping=damping)
    s = float((p_grasp - sim.T_world_grasp()[:3, 3]) @ a)
    return q, max(s, 0.0)


def pregrasp(sim: KinematicSim, q_grasp: np.ndarray, approach_world, standoff: float, *, joint_cost=None,
             damping: float = 1e-4) -> tuple[np.ndarray, float]:  # fmt: skip
    """(q_pre, standoff used): q* moved ``standoff`` back along the approach, the grasp frame's
    orientation held. Where base forward and the arm's prismatic joints span 3-D (the Stretch:
    base forward, lift, arm) a linear solve on their position Jacobian columns, shortened at
    their limits (`_prismatic_pregrasp`); otherwise (TIAGo: one prismatic torso) the resolved
    rate over every task joint (`_ik_pregrasp`; ``joint_cost`` / ``damping`` as the task motion's)."""
    q_grasp = np.asarray(q_grasp, np.float64)
    sim.set_q(q_grasp)
    a = np.asarray(approach_world, np.float64)
    a = a / np.linalg.norm(a)
    arm = sim.world.complement.spec.arm_joints
    prismatic = tuple(i for i in (sim.index(j) for j in arm) if sim.prismatic[i])
    if np.linalg.matrix_rank(active_jacobian(sim, prismatic)[:3], tol=1e-6) == 3:
        return _prismatic_pregrasp(sim, q_grasp, a, standoff, prismatic)
    return _ik_pregrasp(sim, q_grasp, a, standoff, joint_cost, damping)
