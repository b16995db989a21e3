"""`RobotSpec`: what joinjax needs to know about a robot besides its MJCF model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from joinjax.robots.description import GripperGeometry


@dataclass(frozen=True)
class RobotSpec:
    """A registered robot: its MJCF file under ``assets/robots`` and its named configurations.

    The robot's roles are data, so that no phase names a particular robot's joint:
    ``base_joints`` (the mobile base's planar joints, empty for a fixed base), ``arm_joints`` (the
    manipulator), ``head_joints`` (what aims the camera), ``tool_frame`` (the grasp / TCP site)
    and ``camera_frame`` (the optical frame of the robot's camera, if any); `Robot` checks every
    name against the model when it is loaded.

    ``edit(spec, **options)`` may change the `mujoco.MjSpec` before it is compiled (e.g. the Gen3
    tool offset); ``load_robot(name, **options)`` passes its keyword options through;
    ``options`` names the keyword options ``edit`` takes (the planner passes its ``tool_offset``
    to an anchor only where it is one).

    What the phases read (so that none of them names a joint):

    * ``gripper``: the gripper as boxes of the MJCF (`GripperGeometry`, Phase 3's collision model);
    * ``collision_geoms``: the MJCF collision geoms by role: ``"footprint"`` (what turns with the
      base: Phase 2's footprint filter, Phase 3's base checks, the drive map's sweep),
      ``"arm"`` (Phase 2's arm filter at the reach configuration) and ``"grasp_arm"`` (Phase 3's
      arm filter at q*: every geom but the gripper's and the footprint's);
    * ``lift_joint``: the joint the arm comes down on onto the pre-grasp from its travel height
      (Phase 3's arm filter also checks q* with it raised by ``arm_check_lifts``; None: q*
      alone);
    * ``reach_joints``: the joints of Phase 2's position IK of ``tool_frame`` onto p*;
      ``wrist_frame``: the p_ee of S_o,ee;
    * ``virtual_joints`` / ``virtual_limits``: Phase 3's default virtual base joints (base joints
      the grasp IK may move, in the Phase-2 base frame) and their bounds; ``()`` for an arm that
      reaches a 6-D pose without the base;
    * ``task_joint_cost``: the relative cost of moving each joint (virtual base joints by name,
      then the arm joints) in Phase 3's rollout and in execution;
    * ``stow``: arm joint values for looking (the close-range view is taken with the arm stowed);
    * ``reach_via``: arm configurations (joint name -> value, each a partial configuration over
      the arm joints) the executor's reach may pass through, in order, from the stowed arm to
      the pre-grasp, for a robot without a ``lift_joint`` (its arm unfolds at the goal, after
      the drive): the first collision-free of the direct joint-space move and the moves through
      the first 1, 2, ... of them is taken; ``()``: the direct move only;
    * ``T_mount_base``: an anchor's base frame in the scene's anchor mount frame (4x4; None:
      the identity, the base frame on the mount);
    * ``R_tool_tcp``: an anchor's tcp axes in its ``tool_frame`` (3x3; None: the identity), the
      tcp being the scenes' anchor grasp frame (+z the approach, out of the gripper; +y the
      direction the fingers close along): the scene builder's IK asks ``tool_frame`` for
      ``R_world_tcp R_tool_tcp^T``;
    * ``grasp_roll_joint``: the joint whose mid-range breaks Phase 3's ties (None: the first of
      the tied candidates);
    * optional closed-form seeds, each ``hook(robot) -> object``, built once per planner:
      ``reach_seed`` (an object with ``reach(p_base_target, lower, upper)`` over
      ``reach_joints`` and ``look_at(p_base_target) -> (pan, tilt)`` over ``head_joints``) and
      ``grasp_seed`` (an object with ``seeds(q_base, a, phi, p_target, lower, upper, n_seeds)
      -> [n_seeds, nq]``). Without them the phases fall back to generic damped least squares
      from several seeds;
    * for the simulated evaluation (`joinjax.evaluation`), optional: ``host_ik_seed``
      (``hook(kinematics) -> seed(p_target, R_target, q_nominal) -> q``, a closed-form seed of
      the host IK of `joinjax.evaluation.kinematics.RobotKinematics`; without it, DLS from
      several generic seeds) and ``arm_axis`` (``hook(robot) -> (o_base, u_base)``: the tool
      with the arm retracted and the direction the arm extends, base frame; the stand-in
      baseline's OK-Robot base rule needs it).
    """

    name: str
    asset: str
    home: np.ndarray
    tool_frame: str
    velocity_limit: np.ndarray
    base_joints: tuple[str, ...] = ()
    arm_joints: tuple[str, ...] = ()
    head_joints: tuple[str, ...] = ()
    camera_frame: str | None = None
    edit: Callable | None = None
    options: tuple[str, ...] = ()
    named_configurations: dict[str, np.ndarray] = field(default_factory=dict)
    gripper: GripperGeometry | None = None
    collision_geoms: dict[str, tuple[str, ...]] = field(default_factory=dict)
    reach_joints: tuple[str, ...] = ()
    wrist_frame: str | None = None
    virtual_joints: tuple[str, ...] = ()
    virtual_limits: tuple[tuple[float, float], ...] = ()
    task_joint_cost: dict[str, float] = field(default_factory=dict)
    stow: dict[str, float] = field(default_factory=dict)
    reach_via: tuple[dict[str, float], ...] = ()
    grasp_roll_joint: str | None = None
    lift_joint: str | None = None
    T_mount_base: np.ndarray | None = None
    R_tool_tcp: np.ndarray | None = None
    reach_seed: Callable | None = None
    grasp_seed: Callable | None = None
    host_ik_seed: Callable | None = None
    arm_axis: Callable | None = None

    def geoms(self, role: str) -> tuple[str, ...]:
        """The collision geoms of ``role`` (`collision_geoms`), or a `KeyError` naming the roles."""
        if role not in self.collision_geoms:
            raise KeyError(
                f"robot spec {self.name!r} names no {role!r} collision geoms; roles: {', '.join(self.collision_geoms) or 'none'} "
                f"(add them to its RobotSpec.collision_geoms)"
            )
        return tuple(self.collision_geoms[role])

    def stowed(self, q, joint_names) -> np.ndarray:
        """A copy of ``q`` (one configuration, ``joint_names`` order) with the arm `stow` ed."""
        from joinjax.robots.description import with_joints

        return with_joints(q, joint_names, self.stow)
