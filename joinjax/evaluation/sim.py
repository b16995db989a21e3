"""`KinematicSim`: a scene's MuJoCo model set up for collision-checked kinematic execution.

No dynamics: a configuration is written into ``qpos``, `mujoco.mj_kinematics` places every
body, `mujoco.mj_collision` finds the contacts. The model is a private copy of the world's
(``world.model`` is never changed), with its collision filters rewritten so that the only
contacts MuJoCo generates are the ones execution cares about:

* "moving" geoms (the complement's, and whatever it carries): ``contype = 1, conaffinity = 0``;
* everything else but the floor (table, room, wheelchair, user, the anchor arm, every object):
  ``contype = 0, conaffinity = 1``; the floor: no contacts at all (the base stands on it);

so moving-vs-static pairs collide, moving-vs-moving and static-vs-static never do (the robot's
own links touch each other by construction; objects rest on the table). Parent filtering is
off, margins are 0: a contact is a real overlap, and ``penetration_tol`` (m) forgives the
sub-millimetre touching of resting or just-grasped geoms. Pairs in ``ignored`` (e.g. the
gripper and the part it holds) are dropped after MuJoCo reports them.

Carrying (kinematic attach): `attach` records, for each geom of the grasped part, its pose in
the grasp frame; every `set_q` afterwards moves those geoms (``geom_pos`` / ``geom_quat`` in
their object's body) so they follow the complement's tool frame (`RobotSpec.tool_frame`);
`detach` leaves them where they are.

The robot is data: joint indices are looked up by name in the complement's `RobotSpec`
(``base_joints`` (x, y, yaw), ``arm_joints``, ``head_joints``), the tool frame and the gripper
geoms come from it (`RobotSpec.gripper`). The gripper (`GripperGeometry.kind`):

* ``"parallel"`` (the Stretch's SG3, the JACO2's hand): the MJCF's fingers are frozen closed;
  while the gripper is open (`set_gripper`) the finger boxes are turned about their pivots to
  the Phase-3 opening (`joinjax.grasp.GripperModel`), so the approach is checked with the
  fingers as they really are;
* ``"fixed_hand"`` (TIAGo's Hey5, frozen open): the boxes stay where the MJCF has them, open or
  "closed" alike; the grasp is judged as the Stretch's is (`joinjax.evaluation.execution`: the
  target part within ``contact_tol`` of the tool frame, the fingers allowed to touch it, then a
  kinematic attach), the hand simply never changes shape.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable

import mujoco
import numpy as np

from joinjax.grasp import GripperModel
from joinjax.scene._se3 import R_to_quat, quat_to_R
from joinjax.scene.labels import ANCHOR_PREFIX, COMPLEMENT_PREFIX

__all__ = ["KinematicSim", "Contact", "SimRobotError"]

_I4 = np.eye(4)  # read-only template of the homogeneous transforms (copied, then filled)
_I4.setflags(write=False)


class SimRobotError(ValueError):
    """A complement the kinematic simulation cannot execute (no planar base, no gripper); the
    message names the `RobotSpec` field to add."""


class Contact(tuple):
    """(label_a, label_b, penetration m): a moving geom's label first."""

    __slots__ = ()

    def __new__(cls, a: str, b: str, depth: float):
        return super().__new__(cls, (a, b, float(depth)))

    def __str__(self) -> str:
        return f"{self[0]} x {self[1]} ({self[2] * 1000:.1f} mm)"


class KinematicSim:
    """Collision-checked kinematic state of one `joinjax.scene.World` (see the module docstring)."""

    def __init__(self, world, *, penetration_tol: float = 0.003, open_width: float = 0.10):
        self.world = world
        m = copy.deepcopy(world.model)
        self.model, self.data = m, mujoco.MjData(m)
        self.penetration_tol = float(penetration_tol)
        self.labels = list(world.geom_labels)
        self.names = [m.geom(g).name for g in range(m.ngeom)]
        robot = world.complement
        spec = robot.spec
        if len(robot.base_idx) != 3:
            raise SimRobotError(f"complement {robot.name!r}: execution drives a planar base (x, y, yaw); its "
                                f"RobotSpec.base_joints are {spec.base_joints} (name three)")  # fmt: skip
        if spec.gripper is None:
            raise SimRobotError(f"complement {robot.name!r} has no RobotSpec.gripper (a GripperGeometry): nothing to grasp with")
        #: q indices of the complement (its `RobotSpec` roles, looked up by name)
        self.base_x, self.base_y, self.base_yaw = (int(i) for i in robot.base_idx)
        self.arm_idx = tuple(int(i) for i in robot.arm_idx)
        self.head_idx = tuple(int(i) for i in robot.head_idx)
        self.gripper_kind = spec.gripper.kind
        self.complement_geoms = np.array(world.geoms_labelled("complement"), int)
        self.floor_geoms = np.array(world.geoms_labelled("floor"), int)
        by_name = {n: g for g, n in enumerate(self.names)}
        #: palm first, then the fingers (`GripperGeometry.geoms`)
        self.gripper_geoms = np.array([by_name[COMPLEMENT_PREFIX + n] for n in spec.gripper.geoms], int)
        self.palm_geoms = self.gripper_geoms[: len(spec.gripper.palm)]
        self.finger_geoms = self.gripper_geoms[len(spec.gripper.palm) :]
        self.anchor_geoms = np.array(world.geoms_labelled("anchor"), int)
        hand = world.anchor.spec.collision_geoms.get("hand", ())
        self.anchor_hand_geoms = np.array([by_name[ANCHOR_PREFIX + n] for n in hand if ANCHOR_PREFIX + n in by_name], int)
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
        m.geom_margin[:] = 0.0
        m.geom_gap[:] = 0.0
        self.grasp_site = COMPLEMENT_PREFIX + spec.tool_frame
        self.site = m.site(self.grasp_site).id
        self._comp_adr = np.asarray(world.complement_qpos_adr, int)
        self._anchor_adr = np.asarray(world.anchor_qpos_adr, int)
        self._comp_dof = np.array([m.jnt_dofadr[m.joint(COMPLEMENT_PREFIX + n).id] for n in world.complement.joint_names])
        #: per complement joint: prismatic (True) or revolute (False), from the MJCF
        self.prismatic = np.array([int(m.jnt_type[m.joint(COMPLEMENT_PREFIX + n).id]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
                                   for n in world.complement.joint_names])  # fmt: skip
        self.lower = np.asarray(world.complement.lower, np.float64)
        self.upper = np.asarray(world.complement.upper, np.float64)
        # fingers: closed (as in the MJCF) and, for a parallel gripper, opened to the Phase-3 width
        self._finger_closed = {g: (m.geom_pos[g].copy(), m.geom_quat[g].copy()) for g in self.finger_geoms}
        if self.gripper_kind == "parallel":
            self._finger_open = self._opened_fingers(world.complement.mj_model, spec.gripper, open_width)
        else:  # a fixed hand: open as modelled
            self._finger_open = self._finger_closed
        self._saved = {k: getattr(m, k).copy() for k in ("geom_pos", "geom_quat", "geom_contype", "geom_conaffinity")}
        self.reset()

    def index(self, joint: str) -> int:
        """The q index of the complement joint ``joint`` (a `KeyError` naming the joints)."""
        return int(self.world.complement.joint_index(joint))

    # ------------------------------------------------------------------ setup
    def _opened_fingers(self, robot_model, gripper, open_width: float) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        gm = GripperModel.from_model(robot_model, open_width, frame=self.world.complement.spec.tool_frame, gripper=gripper)
        m = self.model
        R_body_site = quat_to_R(m.site_quat[self.site])
        p_body_site = m.site_pos[self.site].copy()
        out = {}
        for k, g in enumerate(self.finger_geoms, start=len(self.palm_geoms)):
            if int(m.geom_bodyid[g]) != int(m.site_bodyid[self.site]):
                raise ValueError(f"{self.names[g]} is not on the body of {self.grasp_site}")
            out[g] = (p_body_site + R_body_site @ gm.center[k], R_to_quat(R_body_site @ gm.rot[k]))
        return out

    def reset(self) -> None:
        """Back to the world's state: no carried geoms, gripper open, nothing ignored."""
        m = self.model
        for k, v in self._saved.items():
            getattr(m, k)[:] = v
        m.geom_contype[:] = 0
        m.geom_conaffinity[:] = 1
        m.geom_conaffinity[self.floor_geoms] = 0
        m.geom_contype[self.complement_geoms] = 1
        m.geom_conaffinity[self.complement_geoms] = 0
        self.carried: dict[int, np.ndarray] = {}  # geom -> T_grasp_geom
        self.ignored: set[tuple[int, int]] = set()
        self.gripper_open = None
        self.data.qpos[:] = m.qpos0
        self.data.qpos[self._anchor_adr] = self.world.q_anchor
        self.set_gripper(True)
        self.q = np.asarray(self.world.q_complement, np.float64).copy()
        self.set_q(self.q)

    # ------------------------------------------------------------------ state
    def set_gripper(self, open_: bool) -> None:
        if self.gripper_open is open_:
            return
        src = self._finger_open if open_ else self._finger_closed
        for g, (pos, quat) in src.items():
            self.model.geom_pos[g] = pos
            self.model.geom_quat[g] = quat
        self.gripper_open = open_

    def set_q(self, q) -> None:
        """Put the complement at ``q`` (its joints, `Robot.joint_names` order, world base pose); carried geoms follow."""
        q = np.asarray(q, np.float64)
        self.q = q.copy()
        self.data.qpos[self._comp_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        if self.carried:
            T_wg = self.T_world_grasp()
            m, d = self.model, self.data
            T_bw_wg: dict[int, np.ndarray] = {}  # body -> inv(T_wb) @ T_wg (the carried geoms share bodies)
            for g, T_gg in self.carried.items():
                b = int(m.geom_bodyid[g])
                if b not in T_bw_wg:
                    T_wb = _I4.copy()
                    T_wb[:3, :3] = d.xmat[b].reshape(3, 3)
                    T_wb[:3, 3] = d.xpos[b]
                    T_bw_wg[b] = np.linalg.inv(T_wb) @ T_wg
                T_bg = T_bw_wg[b] @ T_gg
                m.geom_pos[g] = T_bg[:3, 3]
                m.geom_quat[g] = R_to_quat(T_bg[:3, :3])
            mujoco.mj_kinematics(m, d)

    def T_world_grasp(self) -> np.ndarray:
        T = _I4.copy()
        T[:3, :3] = self.data.site_xmat[self.site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.site]
        return T

    def T_world_geom(self, g: int) -> np.ndarray:
        T = _I4.copy()
        T[:3, :3] = self.data.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = self.data.geom_xpos[g]
        return T

    def jacobian(self) -> np.ndarray:
        """J[6, nq] of the tool frame (world axes at the site; linear rows first) over the
        complement's joints at the current state."""
        jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mujoco.mj_comPos(self.model, self.data)  # mj_jac reads cdof / subtree_com
        mujoco.mj_jacSite(self.model, self.data, jp, jr, self.site)
        return np.vstack([jp, jr])[:, self._comp_dof]

    # ------------------------------------------------------------------ carrying
    def attach(self, geoms: Iterable[int]) -> None:
        """The geoms follow the grasp frame from now on (they stop being static obstacles)."""
        T_gw = np.linalg.inv(self.T_world_grasp())
        for g in geoms:
            g = int(g)
            self.carried[g] = T_gw @ self.T_world_geom(g)
            self.model.geom_contype[g] = 1
            self.model.geom_conaffinity[g] = 0

    def detach(self) -> None:
        """The carried geoms stay where they are and are static obstacles again."""
        for g in self.carried:
            self.model.geom_contype[g] = 0
            self.model.geom_conaffinity[g] = 1
        self.carried = {}

    def ignore(self, a: Iterable[int], b: Iterable[int]) -> None:
        """Never report contacts between a geom of ``a`` and one of ``b``."""
        for i in a:
            for j in b:
                self.ignored.add((min(int(i), int(j)), max(int(i), int(j))))

    def unignore(self, a: Iterable[int], b: Iterable[int]) -> None:
        for i in a:
            for j in b:
                self.ignored.discard((min(int(i), int(j)), max(int(i), int(j))))

    # ------------------------------------------------------------------ collision
    def contacts(self) -> list[Contact]:
        """Overlaps deeper than ``penetration_tol`` at the current state, ignored pairs left out."""
        m, d = self.model, self.data
        mujoco.mj_collision(m, d)
        out = []
        moving = set(self.complement_geoms.tolist()) | set(self.carried)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            depth = -float(c.dist)
            if depth <= self.penetration_tol or (min(g1, g2), max(g1, g2)) in self.ignored:
                continue
            if g1 not in moving:
                g1, g2 = g2, g1
            out.append(Contact(self._label(g1), self._label(g2), depth))
        return out

    def _label(self, g: int) -> str:
        lab = self.labels[g]
        if lab in ("complement", "anchor", "table") or lab.startswith("room/"):
            return self.names[g]
        return lab + (" (carried)" if g in self.carried else "")

    def geoms_of(self, label: str) -> np.ndarray:
        """Geom ids whose label is ``label`` or starts with ``label + '/'``."""
        return np.array([g for g, lab in enumerate(self.labels) if lab == label or lab.startswith(label + "/")], int)
