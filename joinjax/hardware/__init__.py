"""Robot adapters: the only part of joinjax that talks to hardware.

* interfaces `ComplementRobot` (the Stretch 3) and `AnchorRobot` (the Kinova Gen3, read-only);
* `SafetyLimits` (joint limits, velocity caps, base workspace, per-motion timeout), `SafetyError`,
  `MotionTimeout`, and `stop_on_error` / `stops_on_error` (any exception stops the robot);
* `plan_commands` / `execute_plan`: a `Plan` as an ordered list of `Command` records, dry run by
  default;
* adapters: `StretchBodyAdapter` (stretch_body), `KortexAnchorAdapter` (kortex_api), and the
  MuJoCo stand-ins `MujocoComplement` / `MujocoAnchor`.

Importing this package imports neither stretch_body nor kortex_api (nor pyrealsense2): each is
imported by the adapter that needs it, when it is made, with a `MissingSDKError` saying how to
install it.
"""

from joinjax.hardware.base import (
    ARM_JOINTS,
    GEN3_JOINTS,
    HEAD_JOINTS,
    STRETCH_JOINTS,
    AnchorRobot,
    CameraSource,
    ComplementRobot,
    HeadFrame,
    SafetyLimits,
    base_segments,
    stop_on_error,
    stops_on_error,
)
from joinjax.hardware.errors import (
    MissingSDKError,
    MotionTimeout,
    PlanExecutionError,
    RobotNotReady,
    RobotStateError,
    SafetyError,
)
from joinjax.hardware.execute import (
    STAGES,
    Command,
    ExecutionConfig,
    drive_commands,
    drive_waypoints,
    execute_drive,
    execute_plan,
    plan_commands,
    pregrasp_configuration,
    run_commands,
)
from joinjax.hardware.kinova import KortexAnchorAdapter, degrees_to_joint_angles
from joinjax.hardware.mujoco_sim import MujocoAnchor, MujocoComplement
from joinjax.hardware.observe import observe_robots
from joinjax.hardware.stretch import RealSenseCamera, StretchBodyAdapter, StretchTolerances

__all__ = [
    "ARM_JOINTS",
    "STAGES",
    "GEN3_JOINTS",
    "HEAD_JOINTS",
    "STRETCH_JOINTS",
    "AnchorRobot",
    "CameraSource",
    "Command",
    "ComplementRobot",
    "ExecutionConfig",
    "HeadFrame",
    "KortexAnchorAdapter",
    "MissingSDKError",
    "MotionTimeout",
    "MujocoAnchor",
    "MujocoComplement",
    "PlanExecutionError",
    "RealSenseCamera",
    "RobotNotReady",
    "RobotStateError",
    "SafetyError",
    "SafetyLimits",
    "StretchBodyAdapter",
    "StretchTolerances",
    "base_segments",
    "degrees_to_joint_angles",
    "drive_commands",
    "drive_waypoints",
    "execute_drive",
    "execute_plan",
    "observe_robots",
    "plan_commands",
    "pregrasp_configuration",
    "run_commands",
    "stop_on_error",
    "stops_on_error",
]
