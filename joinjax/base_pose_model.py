"""Phase 2's static model of the mobile complement: `ComplementModel` (the robot, its footprint
and arm spheres, the footprint's clusters for the cull's bound, the reach and head joints, the
closed-form seed), read off the robot's `RobotSpec` once per planner by `complement_model`; and
`footprint_sweep`, what the base sweeps turning in place (the floor's free space).
`joinjax.base_pose` imports these; the kernels live there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from joinjax.collision import RobotSpheres, sphere_clusters
from joinjax.robots.robot import Robot, robot_leaves


@robot_leaves
@dataclass(frozen=True, eq=False)
class ComplementModel:
    """The complement's data of the kernel: a pytree whose child is the robot (traced when
    passed into jit); the precomputed tables, all read off the robot's spec, are static by
    identity (`joinjax.robots.robot.robot_leaves`). ``seed``: the spec's closed-form
    `RobotSpec.reach_seed` object, or None (the generic fallback)."""

    robot: Robot
    footprint: RobotSpheres
    footprint_clusters: tuple  #: `collision.sphere_clusters` of the footprint at home
    arm: RobotSpheres
    reach_active: np.ndarray
    head_active: np.ndarray
    seed: object | None
    base_idx: tuple
    grasp_frame: str
    wrist_frame: str
    camera_frame: str


def complement_model(robot) -> ComplementModel:
    """Phase 2's static model of the mobile complement ``robot`` (everything from its spec)."""
    spec = robot.spec
    if len(robot.base_joints) != 3 or not spec.reach_joints or len(robot.head_joints) != 2 or robot.camera_frame is None:
        raise ValueError(f"robot {robot.name!r} cannot be Phase 2's complement: its spec needs three planar base_joints, "
                         f"reach_joints, two head_joints (pan, tilt) and a camera_frame")  # fmt: skip
    m = robot.mj_model
    foot = RobotSpheres.from_model(m, spec.geoms("footprint"))
    return ComplementModel(
        robot=robot,
        footprint=foot,
        footprint_clusters=sphere_clusters(_home_spheres(robot, foot), foot.radius, foot.geom),
        arm=RobotSpheres.from_model(m, spec.geoms("arm")),
        reach_active=np.array([robot.joint_index(j) for j in spec.reach_joints]),
        head_active=np.array(robot.head_idx),
        seed=None if spec.reach_seed is None else spec.reach_seed(robot),
        base_idx=robot.base_idx,
        grasp_frame=robot.tool_frame,
        wrist_frame=spec.wrist_frame or robot.tool_frame,
        camera_frame=robot.camera_frame,
    )


#: the names before the spec carried the robot's facts (kept for callers of the Stretch era)
stretch_model = complement_model


def _home_spheres(robot, spheres: RobotSpheres, q=None) -> np.ndarray:
    """Centres [ns, 3] of ``spheres`` at ``q`` (default the robot's home) with the base at the
    origin: the body poses by the chain evaluator in numpy float64 (`joinjax.robots.chain`),
    nothing compiled at build."""
    q = np.array(robot.home if q is None else q, np.float64)
    q[list(robot.base_idx)] = 0.0
    p_world_body, R_world_body = robot.tree.poses(q)
    body = np.asarray(spheres.body)
    return p_world_body[body] + np.einsum("kij,kj->ki", R_world_body[body], np.asarray(spheres.centre_body, np.float64))


def footprint_sweep(robot, q=None) -> np.ndarray:
    """Per footprint sphere (rho, z_lo, z_hi) of `joinjax.free_space.sweep_radii` at ``q``
    (default the robot's home; the base joints are ignored): what the base sweeps turning in place."""
    from joinjax.free_space import sweep_radii

    foot = RobotSpheres.from_model(robot.mj_model, robot.spec.geoms("footprint"))
    return sweep_radii(_home_spheres(robot, foot, q), np.asarray(foot.radius))
