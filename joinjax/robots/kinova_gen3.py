"""Kinova Gen3 7-DoF: the anchor arm, mounted on the wheelchair (model: assets/robots/kinova_gen3.xml).

Parameters from Kinova's published kinematics (shared/robots/kinova_gen3.md). The anchor's
gripper is not part of the published arm; its tool centre point is the site ``tcp``, placed
``TOOL_OFFSET`` beyond ``pinch_site`` along the tool axis.
"""

from __future__ import annotations

import numpy as np

from joinjax.robots.spec import RobotSpec

NAME = "kinova_gen3"
#: the arm's joints, base to wrist
JOINTS = tuple(f"joint_{i}" for i in range(1, 8))
#: pinch_site -> gripper TCP distance along the tool axis (m). 0.120 m is the tool frame Kinova's
#: kortex configuration uses for the Robotiq 2F-85; change it for another gripper.
TOOL_OFFSET = 0.120
#: flange -> pinch_site distance along the tool axis (m), published.
PINCH_OFFSET = 0.061525

HOME = np.array([0.0, 0.26179939, 3.14159265, -2.26892803, 0.0, 0.95993109, 1.57079633])
RETRACT = np.array([0.0, -0.34906585, 3.14159265, -2.54818071, 0.0, -0.87266463, 1.57079633])
#: spec-sheet joint speed limits (rad/s): "large" actuators 1-4, "small" 5-7.
VELOCITY_LIMIT = np.array([1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22])


def _edit(spec, *, tool_offset: float = TOOL_OFFSET) -> None:
    """Place the ``tcp`` site ``tool_offset`` beyond ``pinch_site`` (MjSpec edit before compile)."""
    is_number = isinstance(tool_offset, (int, float, np.integer, np.floating)) and not isinstance(tool_offset, bool)
    if not is_number or not np.isfinite(tool_offset) or not 0.0 <= tool_offset <= 0.5:
        raise ValueError(f"tool_offset must be a distance in [0, 0.5] m, got {tool_offset!r}")
    spec.site("tcp").pos = [0.0, 0.0, -(PINCH_OFFSET + float(tool_offset))]


SPEC = RobotSpec(
    name=NAME,
    asset="kinova_gen3.xml",
    home=HOME,
    tool_frame="tcp",
    velocity_limit=VELOCITY_LIMIT,
    arm_joints=tuple(f"joint_{i}" for i in range(1, 8)),
    edit=_edit,
    options=("tool_offset",),
    # the mount (fixed at the wheelchair: not checked against it and its user) and the hand (may
    # touch the object it holds)
    collision_geoms={"mount": ("col_base_link", "col_shoulder_link"),
                     "hand": ("col_gripper", "col_bracelet_link", "col_spherical_wrist_2_link")},  # fmt: skip
)
