"""What the robots give the planner: one `joinjax.observation.Observation` read from the adapters.

``T_world_anchor_base`` (the Gen3 base frame A in the world) is a calibration, not a reading: on
the robots it is where the wheelchair's arm stands in the Stretch's odometry frame, measured for
the session (``scripts/run_join.py --anchor-pose``). The Phase-1 annotator is not part of the
observation; the planner is given it.
"""

from __future__ import annotations

import numpy as np

from joinjax.observation import Observation
from joinjax.hardware.errors import RobotStateError

__all__ = ["observe_robots"]


def observe_robots(complement, anchor, *, task: str, T_world_anchor_base) -> Observation:
    """Read the anchor's joints, the complement's joints and one head RGB-D frame, as an `Observation`.

    The anchor's reading is one joint vector: as many values as the anchor's ``joint_names``
    where it declares them (the Gen3 adapters: 7), else any length (a JACO2's 6), which the
    planner checks against its anchor model. Anything else is a `RobotStateError`.
    """
    T_world_anchor_base = np.asarray(T_world_anchor_base, dtype=np.float64)
    if T_world_anchor_base.shape != (4, 4):
        raise ValueError(f"T_world_anchor_base must be a 4x4 transform, got shape {T_world_anchor_base.shape}")
    q_anchor = np.asarray(anchor.joint_angles(), dtype=np.float64)
    names = getattr(anchor, "joint_names", None)
    if q_anchor.ndim != 1 or q_anchor.size == 0 or (names is not None and q_anchor.shape != (len(names),)):
        expected = f"{len(names)} ({', '.join(names)})" if names is not None else "a vector of joint angles"
        raise RobotStateError(
            f"the anchor {type(anchor).__name__} returned joint angles of shape {q_anchor.shape}; expected {expected}"
        )
    q_complement = complement.joint_state()
    frame = complement.head_rgbd()
    return Observation(
        q_anchor=q_anchor, T_world_anchor_base=T_world_anchor_base, q_complement=q_complement,
        rgb=frame.rgb, depth=frame.depth, intrinsics=frame.intrinsics, T_world_cam=frame.T_world_cam, task=task,
    )
