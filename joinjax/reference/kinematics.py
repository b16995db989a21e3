"""The Stretch 3 through Pinocchio: frame poses, LOCAL_WORLD_ALIGNED Jacobians, body placements.

The model is OUR MJCF (``assets/robots/stretch3.xml``) read by ``pin.buildModelFromMJCF``, so the
reference shares the robot model with joinjax but none of its JAX kinematics. Pinocchio turns
the MJCF's three planar base joints (slide x, slide y, hinge z of ``base_link``) into one
composite joint; its configuration vector keeps MuJoCo's qpos order (checked at load):

    base_x base_y base_yaw joint_lift joint_arm joint_wrist_yaw joint_wrist_pitch
    joint_wrist_roll joint_head_pan joint_head_tilt

MJCF sites become OP_FRAME frames and bodies BODY frames (a site may share its body's name,
e.g. ``link_wrist_yaw``, hence the explicit frame types). Everything is float64 numpy.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from joinjax.robots import assets_dir, stretch3

LWA = pin.LOCAL_WORLD_ALIGNED


class PinocchioStretch:
    """Pinocchio model + data of the Stretch MJCF, with the few queries the reference needs.

    One instance holds one ``pin.Data``: not thread-safe, like any Pinocchio data.
    """

    def __init__(self, mjcf_path=None):
        path = str(mjcf_path or assets_dir() / "robots" / "stretch3.xml")
        self.model = pin.buildModelFromMJCF(path)
        self.data = self.model.createData()
        self.nq, self.nv = int(self.model.nq), int(self.model.nv)
        if self.nq != len(stretch3.JOINTS) or self.nv != len(stretch3.JOINTS):
            raise ValueError(f"Pinocchio read nq={self.nq}, nv={self.nv} from {path}; expected {len(stretch3.JOINTS)}")
        names = [self.model.names[j] for j in range(1, self.model.njoints)]
        # joint 1 is the composite planar base (3 dofs at q[0:3]); the rest map one to one
        expected = list(stretch3.JOINTS[3:])
        if names[1:] != expected or self.model.idx_qs[1] != 0 or self.model.nqs[1] != 3:
            raise ValueError(f"unexpected Pinocchio joint order {names} for {path}")
        # the MJCF's (URDF) ranges narrowed to stretch_body's, as load_robot("stretch3") narrows them
        self.lower, self.upper = stretch3.narrow_limits(
            stretch3.JOINTS, self.model.lowerPositionLimit, self.model.upperPositionLimit
        )
        self._frames: dict[tuple[str, int], int] = {}

    def frame_id(self, name: str, kind=pin.OP_FRAME) -> int:
        key = (name, int(kind))
        if key not in self._frames:
            if not self.model.existFrame(name, kind):
                raise KeyError(f"Pinocchio model has no {kind} frame {name!r}")
            self._frames[key] = int(self.model.getFrameId(name, kind))
        return self._frames[key]

    def body_frame_ids(self, body_names) -> list[int]:
        return [self.frame_id(n, pin.BODY) for n in body_names]

    # ------------------------------------------------------------------ queries
    def fk(self, q, fid: int):
        """(p[3], R[3, 3]) of frame ``fid`` (world)."""
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, fid)
        return M.translation, M.rotation

    def fk_jacobian(self, q, fid: int):
        """(p, R, J[6, nv]) of frame ``fid``: J in world-aligned axes at the frame origin."""
        J = pin.computeFrameJacobian(self.model, self.data, q, fid, LWA)  # also sets data.oMf[fid]
        M = self.data.oMf[fid]
        return M.translation, M.rotation, J

    def frame_poses(self, q, fids):
        """World poses (p[k, 3], R[k, 3, 3]) of the frames ``fids`` (one kinematics pass)."""
        pin.forwardKinematics(self.model, self.data, q)
        p, R = np.empty((len(fids), 3)), np.empty((len(fids), 3, 3))
        for k, fid in enumerate(fids):
            M = pin.updateFramePlacement(self.model, self.data, fid)
            p[k], R[k] = M.translation, M.rotation
        return p, R


@lru_cache(maxsize=2)
def load_stretch(mjcf_path: str | None = None) -> PinocchioStretch:
    """A cached `PinocchioStretch` of the repository's MJCF (or ``mjcf_path``)."""
    return PinocchioStretch(mjcf_path)
