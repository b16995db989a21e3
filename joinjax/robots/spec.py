"""`RobotSpec`: what joinjax needs to know about a robot besides its MJCF model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class RobotSpec:
    """A registered robot: its MJCF file under ``assets/robots`` and its named configurations.

    The robot's roles are data, so that no phase names a particular robot's joint:
    ``base_joints`` (the mobile base's planar joints, empty for a fixed base), ``arm_joints`` (the
    manipulator), ``head_joints`` (what aims the camera), ``tool_frame`` (the grasp / TCP site)
    and ``camera_frame`` (the optical frame of the robot's camera, if any); `Robot` checks every
    name against the model when it is loaded.

    ``edit(spec, **options)`` may change the `mujoco.MjSpec` before it is compiled (e.g. the Gen3
    tool offset); ``load_robot(name, **options)`` passes its keyword options through.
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
    named_configurations: dict[str, np.ndarray] = field(default_factory=dict)
