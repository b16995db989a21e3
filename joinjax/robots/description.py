"""Declarative robot facts beyond the MJCF (plain frozen dataclasses of names and numbers).

A robot module (``jaco2.py``, ``tiago.py``) states, as data: its joints by role, its frames,
named configurations, joint speed limits, its gripper geometry (`GripperGeometry`, for Phase 3's
collision model) and which collision geoms of its MJCF feed which sphere set (`collision_spheres`,
read by `joinjax.collision.RobotSpheres.from_model`). Nothing here is traced or jitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GripperGeometry:
    """A gripper as boxes of the robot's MJCF, in the coordinates of its tool ``frame``.

    ``kind``: ``"parallel"`` (two fingers turning about ``finger_pivots`` [2, 3] (left = +y first,
    then right), about the axis ``pivot_axis`` of ``frame``; the left finger opens with a positive
    angle about it, the right with a negative one: the Stretch's SG3 convention of
    `joinjax.grasp.GripperModel`) or ``"fixed_hand"`` (the boxes stay where the MJCF has them;
    no finger model). ``palm`` / ``fingers``: geom names (``fingers`` = (left, right) for a
    parallel gripper). The frame's x axis is the approach direction in both kinds.
    """

    kind: str
    frame: str
    palm: tuple[str, ...]
    fingers: tuple[str, ...]
    finger_pivots: np.ndarray | None = None
    pivot_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @property
    def geoms(self) -> tuple[str, ...]:
        return self.palm + self.fingers


def with_joints(q, joint_names, values) -> np.ndarray:
    """A copy of ``q`` (one configuration, numpy) with the joints named in ``values`` set:
    e.g. ``with_joints(q, tiago.JOINTS, tiago.STOW)`` stows the arm, leaving the rest."""
    q = np.array(q, dtype=np.float64)
    names = list(joint_names)
    for name, value in values.items():
        q[names.index(name)] = value
    return q
