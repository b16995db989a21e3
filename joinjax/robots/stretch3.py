"""Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper): the complement (model: assets/robots/stretch3.xml).

The model is generated from the official SE3 URDF of `hello-robot-stretch-urdf` by
scripts/build_stretch_mjcf.py. The mobile base is three planar joints (x, y, yaw) on the floor;
the four telescoping arm joints are one joint ``joint_arm`` (their sum, 0-0.52 m).
"""

from __future__ import annotations

import numpy as np

from joinjax.robots.spec import RobotSpec

NAME = "stretch3"
URDF = "SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf"

JOINTS = (
    "base_x", "base_y", "base_yaw",
    "joint_lift", "joint_arm",
    "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
    "joint_head_pan", "joint_head_tilt",
)  # fmt: skip
#: indices into q of the planar base, the manipulator proper, and the head
BASE = (0, 1, 2)
ARM = (3, 4, 5, 6, 7)
HEAD = (8, 9)

#: base at the origin, lift mid-height, arm retracted, wrist straight out, head turned to the
#: arm side (-y) and tilted down to see the grasp centre.
HOME = np.array([0.0, 0.0, 0.0, 0.6, 0.1, 0.0, 0.0, 0.0, -1.5708, -0.9])
#: nominal joint speed limits (m/s for base / lift / arm, rad/s otherwise), used for safety caps;
#: conservative round numbers below the hardware maxima, override them per deployment.
VELOCITY_LIMIT = np.array([0.3, 0.3, 1.0, 0.11, 0.14, 1.0, 1.0, 1.0, 1.0, 1.0])

SPEC = RobotSpec(
    name=NAME,
    asset="stretch3.xml",
    home=HOME,
    tool_frame="link_grasp_center",
    velocity_limit=VELOCITY_LIMIT,
)
