"""The reference's own collision geometry: the MJCF's boxes as written, posed by MuJoCo, measured by coal.

The planner approximates each robot collision box by a cover of spheres (`joinjax.collision`);
the reference does not: it takes the robot's collision geoms of the MJCF as they are (boxes;
capsules and spheres would be taken as they are too), places them with MuJoCo's forward
kinematics (``mj_kinematics`` on the same MJCF, neither Pinocchio nor the planner's chain),
and measures the exact signed distance of each robot geom to each world primitive with coal
(GJK / EPA, tolerances 1e-10):

    d(robot, world) = min over robot geoms g, primitives w of  sd(g, w)
    sd > 0: the Euclidean gap;  sd < 0: minus the penetration depth;  +1e3 with no primitive

Pairs are visited in increasing bounding-sphere lower bound ||c_g - c_w|| - r_g - r_w and the
search stops once that bound reaches the best distance so far, so the minimum is exact.
MuJoCo's own ``mj_geomDistance`` is not used: in MuJoCo 4.0.1 it reported 13 of 3000 random
box / capsule pairs whose capsule axis passes through the box as apart (positive distance),
where coal reported none (a check made when this was written; coal is tested against a dense
sampling of capsule axes and against ``mj_geomDistance`` on separated box pairs in
tests/reference/test_reference_geometry.py).

Which geoms a filter checks is read off the MJCF's tree (`filter_geoms`), not the planner's
name lists. The world is an input: `NumpyWorld` holds the valid primitives of a
`joinjax.collision.CollisionWorld` (the scene, as the planner receives it). The line-of-sight
test (`segment_world_hit`: the slab test for boxes, Ericson's segment-segment distance for
capsules) is the reference's numpy version of the same test on the same world.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import mujoco
import numpy as np

from joinjax.collision import GROUP  # the scene's group labels: part of the input's encoding

_FAR = 1e3
#: the MJCF's collision geoms (class stretch3_collision; every robot MJCF of assets/robots)
COLLISION_GROUP = 3


# ----------------------------------------------------------------------------- the world
@dataclass(frozen=True)
class NumpyWorld:
    """The valid primitives of a `CollisionWorld` (world frame, float64)."""

    box_center: np.ndarray  # [nb, 3]
    box_rot: np.ndarray  # [nb, 3, 3]
    box_half: np.ndarray  # [nb, 3]
    box_group: np.ndarray  # [nb]
    cap_a: np.ndarray  # [nc, 3]
    cap_b: np.ndarray
    cap_radius: np.ndarray  # [nc]
    cap_group: np.ndarray

    @staticmethod
    def from_world(world) -> "NumpyWorld":
        """The valid primitives of a (padded) `CollisionWorld`, float64."""
        bv, cv = np.asarray(world.box_valid, bool), np.asarray(world.cap_valid, bool)
        f = lambda a, m: np.asarray(a, np.float64)[m]  # noqa: E731
        return NumpyWorld(
            f(world.box_center, bv), f(world.box_rot, bv), f(world.box_half, bv), np.asarray(world.box_group)[bv],
            f(world.cap_a, cv), f(world.cap_b, cv), f(world.cap_radius, cv), np.asarray(world.cap_group)[cv],
        )  # fmt: skip

    def without_groups(self, *groups: str) -> "NumpyWorld":
        codes = [GROUP[g] for g in groups]
        kb, kc = ~np.isin(self.box_group, codes), ~np.isin(self.cap_group, codes)
        return NumpyWorld(self.box_center[kb], self.box_rot[kb], self.box_half[kb], self.box_group[kb],
                          self.cap_a[kc], self.cap_b[kc], self.cap_radius[kc], self.cap_group[kc])  # fmt: skip


class CoalWorld:
    """A `NumpyWorld` as coal shapes: boxes as boxes, capsules as capsules (spheres when a == b)."""

    def __init__(self, world: NumpyWorld):
        self.shapes, self.transforms, centres, rbound = [], [], [], []
        for c, R, h in zip(world.box_center, world.box_rot, world.box_half):
            self.shapes.append(coal.Box(*(2.0 * h)))
            self.transforms.append(coal.Transform3s(R.copy(), c.copy()))
            centres.append(c)
            rbound.append(np.linalg.norm(h))
        for a, b, r in zip(world.cap_a, world.cap_b, world.cap_radius):
            axis = b - a
            length = float(np.linalg.norm(axis))
            centre = 0.5 * (a + b)
            if length < 1e-12:
                self.shapes.append(coal.Sphere(float(r)))
                R = np.eye(3)
            else:
                self.shapes.append(coal.Capsule(float(r), length))  # along its frame's z, centred
                R = _frame_with_z(axis / length)
            self.transforms.append(coal.Transform3s(R, centre.copy()))
            centres.append(centre)
            rbound.append(r + 0.5 * length)
        self.centres = np.array(centres, np.float64).reshape(-1, 3)
        self.rbound = np.array(rbound, np.float64)

    def __len__(self) -> int:
        return len(self.shapes)


def _frame_with_z(z) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    t = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(t, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = 1e-10
    req.epa_tolerance = 1e-10
    return req


# ----------------------------------------------------------------------------- the robot
def filter_geoms(mj_model: mujoco.MjModel, arm_root: str = "link_lift", arm_end: str | None = "link_wrist_pitch"):
    """(footprint, arm) collision geom names of the MJCF's tree, by the filters' definitions:

    footprint: every collision geom that does not move with the lift (base, mast, head);
    arm:       every collision geom on the lift's subtree but not on ``arm_end``'s (by default
               the wrist pitch, roll and gripper, which Phase 2 leaves to Phase 3; None: the
               whole subtree).
    """

    def under(body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = int(mj_model.body_parentid[body])
        return False

    root, end = mj_model.body(arm_root).id, (None if arm_end is None else mj_model.body(arm_end).id)
    foot, arm = [], []
    for g in range(mj_model.ngeom):
        if int(mj_model.geom_group[g]) != COLLISION_GROUP:
            continue
        body = int(mj_model.geom_bodyid[g])
        if not under(body, root):
            foot.append(mj_model.geom(g).name)
        elif end is None or not under(body, end):
            arm.append(mj_model.geom(g).name)
    return tuple(foot), tuple(arm)


class MjRobot:
    """The robot MJCF in MuJoCo: its collision geoms at a configuration (qpos order = the
    Pinocchio configuration of `joinjax.reference.kinematics`, checked by joint name)."""

    def __init__(self, mjcf_path: str, joint_names):
        self.model = mujoco.MjModel.from_xml_path(str(mjcf_path))
        self.data = mujoco.MjData(self.model)
        names = [self.model.joint(j).name for j in range(self.model.njnt)]
        if names != list(joint_names) or self.model.nq != len(joint_names):
            raise ValueError(f"MuJoCo joints {names} of {mjcf_path} are not the reference's {list(joint_names)}")
        self.footprint_geoms, self.arm_geoms = filter_geoms(self.model)
        # Phase 3's arm filter: every geom that moves with the lift but the gripper's three (its
        # palm and fingers, which filter 1 checks against the cloud; they share link_wrist_roll
        # with col_wrist_roll, so the tree alone cannot tell them apart)
        from joinjax.reference.gripper import FINGERS, PALM

        lift_tree = filter_geoms(self.model, arm_end=None)[1]
        self.grasp_arm_geoms = tuple(g for g in lift_tree if g not in (PALM, *FINGERS))

    def geoms(self, names) -> "RobotGeoms":
        return RobotGeoms(self, names)

    def place(self, q) -> None:
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)


class RobotGeoms:
    """Some collision geoms of an `MjRobot` as coal shapes; `distance` to a `CoalWorld` at q."""

    def __init__(self, robot: MjRobot, names):
        m = robot.model
        self.robot, self.names = robot, tuple(names)
        self.ids = np.array([m.geom(n).id for n in self.names], int)
        self.shapes = [_coal_shape(m, g) for g in self.ids]
        self.rbound = np.array([_rbound(m, g) for g in self.ids])
        self._req = _request()

    def distance(self, q, world: CoalWorld) -> float:
        """Exact min signed distance of these geoms at ``q`` to ``world`` (+1e3 if it is empty)."""
        if not len(world):
            return _FAR
        self.robot.place(q)
        d = self.robot.data
        xpos, xmat = d.geom_xpos[self.ids], d.geom_xmat[self.ids]
        gap = np.linalg.norm(xpos[:, None, :] - world.centres[None], axis=-1)
        lb = gap - self.rbound[:, None] - world.rbound[None]
        best, nw, placed = _FAR, len(world), {}
        for k in np.argsort(lb, axis=None):
            if lb.flat[k] >= best:
                break
            s, w = divmod(int(k), nw)
            if s not in placed:
                placed[s] = coal.Transform3s(xmat[s].reshape(3, 3).copy(), xpos[s].copy())
            res = coal.DistanceResult()
            best = min(best, float(coal.distance(self.shapes[s], placed[s], world.shapes[w], world.transforms[w],
                                                 self._req, res)))  # fmt: skip
        return best


def _coal_shape(m: mujoco.MjModel, g: int):
    kind, size = int(m.geom_type[g]), m.geom_size[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return coal.Box(*(2.0 * size))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return coal.Capsule(float(size[0]), 2.0 * float(size[1]))
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return coal.Sphere(float(size[0]))
    raise ValueError(f"geom {m.geom(g).name!r}: the reference measures boxes, capsules and spheres")


def _rbound(m: mujoco.MjModel, g: int) -> float:
    kind, size = int(m.geom_type[g]), m.geom_size[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(np.linalg.norm(size))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(size[0] + size[1])
    return float(size[0])


# ----------------------------------------------------------------------------- line of sight
def segment_boxes_hit(p0, p1, center, R, half, margin=0.0) -> np.ndarray:
    """[nb] bool: the segment [p0, p1] passes through each box grown by ``margin`` (slab test)."""
    a = np.einsum("bji,bj->bi", R, p0[None] - center)
    d = np.einsum("bji,j->bi", R, p1 - p0)
    h = half + margin
    small = np.abs(d) < 1e-12
    safe = np.where(small, 1e-12, d)
    t1, t2 = (-h - a) / safe, (h - a) / safe
    inside = np.abs(a) <= h
    t_lo = np.where(small, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_hi = np.where(small, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    enter, leave = np.max(t_lo, axis=-1), np.min(t_hi, axis=-1)
    return (enter <= leave) & (leave >= 0.0) & (enter <= 1.0)


def segment_segments_distance(p0, p1, q0, q1) -> np.ndarray:
    """[k] distances between the segment [p0, p1] and segments [q0[k], q1[k]] (Ericson 5.1.9)."""
    d1, d2, r = p1 - p0, q1 - q0, p0[None] - q0
    a, e, f = float(d1 @ d1), np.sum(d2 * d2, -1), np.sum(d2 * r, -1)
    c, b = r @ d1, d2 @ d1
    eps = 1e-12
    denom = a * e - b * b
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.maximum(denom, eps), 0.0, 1.0), 0.0)
    s = np.where(a > eps, s, 0.0)
    t = np.where(e > eps, (b * s + f) / np.maximum(e, eps), 0.0)
    s = np.where(t < 0.0, np.where(a > eps, np.clip(-c / max(a, eps), 0.0, 1.0), 0.0), s)
    s = np.where(t > 1.0, np.where(a > eps, np.clip((b - c) / max(a, eps), 0.0, 1.0), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    diff = p0[None] + d1[None] * s[:, None] - (q0 + d2 * t[:, None]) + 1e-12
    return np.sqrt(np.sum(diff * diff, -1))


def segment_world_hit(p0, p1, world: NumpyWorld, margin=0.0) -> bool:
    """True if the segment [p0, p1] passes through any primitive of ``world``."""
    if len(world.box_half) and np.any(segment_boxes_hit(p0, p1, world.box_center, world.box_rot, world.box_half, margin)):
        return True
    if len(world.cap_radius):
        return bool(np.any(segment_segments_distance(p0, p1, world.cap_a, world.cap_b) < world.cap_radius + margin))
    return False
