"""World building: one MuJoCo model of a scene with both robots, at a seed-drawn state.

    world = build_world("pour", seed=0)
    world.q_anchor, world.T_world_anchor_base, world.q_complement    # solved / summoned
    world.truth.p_world_target, world.truth.d_world_angular          # the Phase 1 ground truth
    world.collision_world()                                          # Phase 2 obstacles
    obs = world.observe()                                            # head RGB-D at the summon pose

The model (built with `mujoco.MjSpec`, compiled once per build):

* worldbody: the floor plane ``floor``, the table (``table/top``, ``table/leg_<i>``) and the
  room's obstacles (``room/<name>/<i>``), all static;
* body ``wheelchair`` at the wheelchair pose W: geoms ``wheelchair/<name>`` and
  ``user/<name>``, and a frame at ``wheelchair.anchor_mount`` to which the Gen3 MJCF is
  attached with the name prefix ``anchor/`` (joints ``anchor/joint_1..7``, site ``anchor/tcp``);
* the Stretch 3 MJCF attached at the world origin with the prefix ``complement/``: its planar
  joints ``complement/base_x, base_y, base_yaw`` are the world pose of its base, so the
  complement's q (10 values, `joinjax.robots.stretch3.JOINTS` order) is its qpos slice;
* one fixed body per object, ``object/<name>``, at its resting pose, with geoms
  ``object/<name>/<part>/<i>`` and one site per part, ``object/<name>/<part>`` (the part frame);
  sites ``truth/target`` (the ground-truth target point) and ``anchor/grasp_target`` (the tcp
  pose the anchor IK was asked for).

Geom groups (what the ray-cast camera sees, `joinjax.scene.depth`): 0 floor, table, room,
wheelchair and user; 1 objects; 2 the anchor arm; 4 the complement; 5 the complement's head
(``col_head``, ``col_head_pan``, ``col_head_tilt``: the camera sits inside them, so they are
never rendered). The robots' contype / conaffinity are left as their MJCF files set them.

The build is deterministic per seed: one `numpy.random.Generator` from the seed draws, in this
order, every object's placement (redrawn until no two objects overlap and each lies on the
table), the anchor-grasp jitter and the summon-pose jitter. A second generator of the same seed
(``[_LAYOUT_STREAM, seed]``) draws the layout, so it leaves those draws unchanged: the table's
and the wheelchair's planar offsets (redrawn until the wheelchair and its user penetrate neither
the table nor a wall), then each furniture piece's offset and turn about the centre of its geoms
(redrawn until it penetrates no wall, the table, the wheelchair or a piece placed before it).
When the anchor arm or the summon pose collides in a layout, the layout is drawn again
(``_LAYOUT_ATTEMPTS``, the first generator restarted). ``seed=None`` builds the nominal scene,
with no jitter at all.

The anchor configuration is solved by `joinjax.robots.ik.solve_ik` on the Gen3 ``tcp`` frame
(position and orientation, batched over IK seeds and, when the grasp leaves the roll free,
12 rolls about the approach axis); of the converged solutions the one nearest the seed whose
arm does not penetrate the table, room, wheelchair, user or objects (the hand may touch the
object it holds) is kept. Otherwise `SceneError`, with the residuals or the colliding pair.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from joinjax.collision import CollisionWorld
from joinjax.robots import kinova_gen3, load_robot, stretch3
from joinjax.robots.ik import solve_ik
from joinjax.robots.robot import REGISTRY, assets_dir
from joinjax.scene import _se3
from joinjax.scene.errors import SceneError
from joinjax.scene.schema import (
    AnchorGrasp,
    Box,
    Capsule,
    Cylinder,
    Direction,
    SceneConfig,
    SceneObject,
    Sphere,
    Tube,
    load_scene,
)
from joinjax.vlm.schema import Mode, MotionType

if TYPE_CHECKING:
    from joinjax.camera import Intrinsics
    from joinjax.observation import Observation
    from joinjax.scene.depth import RGBD

__all__ = [
    "World",
    "ObjectState",
    "TaskTruth",
    "build_world",
    "ANCHOR_PREFIX",
    "COMPLEMENT_PREFIX",
    "GROUP_ENVIRONMENT",
    "GROUP_OBJECTS",
    "GROUP_ANCHOR",
    "GROUP_COMPLEMENT",
    "GROUP_COMPLEMENT_HEAD",
]

ANCHOR_PREFIX = "anchor/"
COMPLEMENT_PREFIX = "complement/"
GROUP_ENVIRONMENT = 0
GROUP_OBJECTS = 1
GROUP_ANCHOR = 2
GROUP_COMPLEMENT = 4
GROUP_COMPLEMENT_HEAD = 5
#: complement geoms the head camera sits in (never rendered)
COMPLEMENT_HEAD_GEOMS = ("col_head", "col_head_pan", "col_head_tilt")
#: anchor geoms allowed to touch the object the anchor holds
ANCHOR_HAND_GEOMS = ("col_gripper", "col_bracelet_link", "col_spherical_wrist_2_link")
#: anchor geoms fixed at the mount (not checked against the wheelchair and its user)
ANCHOR_MOUNT_GEOMS = ("col_base_link", "col_shoulder_link")

_N_ROLLS = 12  # rolls tried about the approach when the grasp leaves the roll free
_IK_ITERATIONS = 200
_IK_POS_TOL = 1e-3  # m
_IK_ROT_TOL = 1e-2  # rad
_PENETRATION_TOL = 1e-3  # m: the anchor arm may not sink deeper into anything
_LAYOUT_STREAM = 0x1A7047  # the second seed stream: table, wheelchair and furniture offsets
_LAYOUT_ATTEMPTS = 8  # layouts drawn while the anchor arm or the summon pose collides
_WALL_RGBA = (0.90, 0.88, 0.84, 1.0)
_FURNITURE_RGBA = (0.55, 0.45, 0.38, 1.0)
_FLOOR_RGBA = (0.72, 0.68, 0.62, 1.0)


# ---------------------------------------------------------------------------- primitives -> MuJoCo geoms
@dataclasses.dataclass(frozen=True)
class _Atom:
    """One MuJoCo geom: type, MuJoCo size (half extents), pose in its parent frame."""

    kind: int
    size: tuple[float, float, float]
    T: np.ndarray
    rgba: tuple[float, float, float, float] | None
    name: str | None


def _atoms(prim) -> list[_Atom]:
    T = _se3.pose_T(prim.pos, prim.rpy_deg)
    if isinstance(prim, Box):
        return [_Atom(mujoco.mjtGeom.mjGEOM_BOX, tuple(0.5 * s for s in prim.size), T, prim.rgba, prim.name)]
    if isinstance(prim, Cylinder):
        return [_Atom(mujoco.mjtGeom.mjGEOM_CYLINDER, (prim.radius, 0.5 * prim.height, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Capsule):
        return [_Atom(mujoco.mjtGeom.mjGEOM_CAPSULE, (prim.radius, 0.5 * prim.length, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Sphere):
        return [_Atom(mujoco.mjtGeom.mjGEOM_SPHERE, (prim.radius, 0.0, 0.0), T, prim.rgba, prim.name)]
    if isinstance(prim, Tube):
        n = prim.segments
        r_mid = prim.radius - 0.5 * prim.thickness
        width = 2.0 * prim.radius * np.tan(np.pi / n)
        out = []
        for k in range(n):
            a = 2.0 * np.pi * k / n
            T_k = T @ _se3.make_T(_se3.rot_z(a), np.array([r_mid * np.cos(a), r_mid * np.sin(a), 0.0]))
            size = (0.5 * prim.thickness, 0.5 * width, 0.5 * prim.height)
            out.append(_Atom(mujoco.mjtGeom.mjGEOM_BOX, size, T_k, prim.rgba, None))
        return out
    raise TypeError(f"not a primitive: {prim!r}")  # pragma: no cover


def _aabb_half(kind: int, size, R: np.ndarray) -> np.ndarray:
    """Half extents along the parent's axes of a geom with rotation R (exact for each type)."""
    size = np.asarray(size, dtype=np.float64)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.abs(R) @ size
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.full(3, size[0])
    axis = np.abs(R[:, 2])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return axis * size[1] + size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return axis * size[1] + size[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
    raise ValueError(f"unsupported geom type {kind}")  # pragma: no cover


def _object_atoms(obj: SceneObject) -> list[tuple[str, _Atom]]:
    return [(part.name, atom) for part in obj.parts for prim in part.geoms for atom in _atoms(prim)]


def _part_frame(part) -> np.ndarray:
    """T_object_part: the part's frame, else its first geom's centre with the object's axes."""
    if part.frame is not None:
        return _se3.pose_T(part.frame.pos, part.frame.rpy_deg)
    return _se3.make_T(None, np.asarray(part.geoms[0].pos, dtype=np.float64))


# ---------------------------------------------------------------------------- results
@dataclasses.dataclass(frozen=True)
class ObjectState:
    """One object as built: its pose, its parts' frames and its geoms."""

    name: str
    description: str
    T_world_object: np.ndarray  # [4, 4]
    T_world_part: Mapping[str, np.ndarray]  # part name -> [4, 4]
    geom_ids: Mapping[str, tuple[int, ...]]  # part name -> MuJoCo geom ids
    body_id: int

    @property
    def all_geom_ids(self) -> tuple[int, ...]:
        return tuple(g for ids in self.geom_ids.values() for g in ids)


@dataclasses.dataclass(frozen=True)
class TaskTruth:
    """The ground-truth Phase 1 answer of a built scene, in the world frame.

    ``p_world_target`` is the named target point (it may lie inside its part, e.g. the axis of
    a handle; a depth deprojection of its pixel gives the visible surface in front of it).
    ``d_world_linear`` / ``d_world_angular`` are unit vectors, ``None`` where the motion type
    does not use them (angular: right-hand rule).
    """

    task: str
    mode: Mode
    target_object: str
    target_part: str
    p_world_target: np.ndarray  # [3]
    motion_type: MotionType
    d_world_linear: np.ndarray | None  # [3]
    d_world_angular: np.ndarray | None  # [3]
    description: str
    anchor_object: str
    anchor_part: str


# ---------------------------------------------------------------------------- the world
@dataclasses.dataclass(eq=False)
class World:
    """A built scene. Arrays are float64 numpy, in the world frame unless named otherwise.

    ``model`` / ``data``: the MuJoCo model and a MjData at the scene state (anchor at
    ``q_anchor``, complement at ``q_complement``); rendering and the oracle use a private
    scratch MjData, so ``data`` stays at the scene state.
    """

    scene: SceneConfig
    seed: int | None
    model: mujoco.MjModel
    data: mujoco.MjData
    anchor: Any  # joinjax Robot (kinova_gen3)
    complement: Any  # joinjax Robot (stretch3)
    T_world_table: np.ndarray  # [4, 4] table-top centre, z up
    table_size: np.ndarray  # [2] top extents
    T_world_wheelchair: np.ndarray  # [4, 4] W
    T_world_anchor_base: np.ndarray  # [4, 4] the anchor base frame A (+x forward, +z up)
    q_anchor: np.ndarray  # [7]
    T_world_anchor_grasp: np.ndarray  # [4, 4] the tcp pose asked of the IK
    anchor_ik_error: tuple[float, float]  # (position m, rotation rad) of the kept solution
    q_complement: np.ndarray  # [10] the summon configuration
    objects: Mapping[str, ObjectState]
    truth: TaskTruth
    geom_labels: tuple[str, ...]  # per geom id: "table", "user", "anchor", "<object>/<part>", ...
    anchor_qpos_adr: np.ndarray  # [7] qpos indices of the anchor joints
    complement_qpos_adr: np.ndarray  # [10] qpos indices of the complement joints
    _scratch: mujoco.MjData = dataclasses.field(repr=False, default=None)
    _views: list = dataclasses.field(repr=False, default_factory=list)

    # ------------------------------------------------------------------ basic views
    @property
    def name(self) -> str:
        return self.scene.name

    @property
    def task(self) -> str:
        return self.scene.task

    @property
    def T_world_anchor_tcp(self) -> np.ndarray:
        """World pose of the anchor's tool (``anchor/tcp``) at ``q_anchor``."""
        sid = self.model.site(ANCHOR_PREFIX + "tcp").id
        return _se3.make_T(self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy())

    @property
    def p_world_anchor_ee(self) -> np.ndarray:
        return self.T_world_anchor_tcp[:3, 3].copy()

    @property
    def target_object(self) -> ObjectState:
        return self.objects[self.truth.target_object]

    @property
    def task_motion(self):
        """The scene's declared task motion in the world frame (`joinjax.scene.task.resolve_task_motion`)."""
        from joinjax.scene.task import resolve_task_motion

        return resolve_task_motion(self)

    def geoms_labelled(self, prefix: str) -> tuple[int, ...]:
        """Geom ids whose label equals ``prefix`` or starts with ``prefix + '/'``."""
        return tuple(i for i, lab in enumerate(self.geom_labels) if lab == prefix or lab.startswith(prefix + "/"))

    # ------------------------------------------------------------------ state
    def set_state(self, data: mujoco.MjData, q_complement=None, q_anchor=None) -> mujoco.MjData:
        """Write the scene state (with optional overrides) into ``data`` and run forward kinematics."""
        q_c = self.q_complement if q_complement is None else np.asarray(q_complement, dtype=np.float64)
        q_a = self.q_anchor if q_anchor is None else np.asarray(q_anchor, dtype=np.float64)
        if q_c.shape != (10,):
            raise ValueError(f"q_complement must have shape (10,) ordered as {stretch3.JOINTS}; got {q_c.shape}")
        if q_a.shape != (7,):
            raise ValueError(f"q_anchor must have shape (7,); got {q_a.shape}")
        data.qpos[:] = self.model.qpos0
        data.qpos[self.anchor_qpos_adr] = q_a
        data.qpos[self.complement_qpos_adr] = q_c
        mujoco.mj_kinematics(self.model, data)
        return data

    def scratch(self, q_complement=None, q_anchor=None) -> mujoco.MjData:
        """The private scratch MjData set to the scene state (with overrides)."""
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
        return self.set_state(self._scratch, q_complement, q_anchor)

    def T_world_camera(self, q_complement=None) -> np.ndarray:
        """World pose of the head camera (``camera_color_optical_frame``, OpenCV axes)."""
        d = self.scratch(q_complement)
        sid = self.model.site(COMPLEMENT_PREFIX + "camera_color_optical_frame").id
        return _se3.make_T(d.site_xmat[sid].reshape(3, 3).copy(), d.site_xpos[sid].copy())

    # ------------------------------------------------------------------ collision geometry
    def collision_geoms(self, include_target: bool = False) -> tuple[list[int], list[str]]:
        """Geom ids and `joinjax.collision.GROUPS` names of the Phase 2 obstacles.

        Table and room ("environment"), wheelchair, user, the anchor arm (all its capsules, at
        ``q_anchor``), the non-target objects ("object"), and the target object ("target")
        only if ``include_target``. The floor and the complement are never included.
        """
        ids, groups = [], []
        target = set(self.target_object.all_geom_ids)
        for gid, label in enumerate(self.geom_labels):
            head = label.split("/", 1)[0]
            if head in ("table", "room"):
                group = "environment"
            elif head in ("wheelchair", "user", "anchor"):
                group = head
            elif label.count("/") == 1 and head in self.objects:
                group = "target" if gid in target else "object"
            else:
                continue  # floor, complement
            if group == "target" and not include_target:
                continue
            ids.append(gid)
            groups.append(group)
        return ids, groups

    def collision_world(self, include_target: bool = False) -> CollisionWorld:
        """`CollisionWorld` of the obstacles of `collision_geoms` (cylinders as bounding boxes)."""
        ids, groups = self.collision_geoms(include_target)
        return CollisionWorld.from_mujoco(self.model, self.data, ids, groups)

    def target_collision_world(self) -> CollisionWorld:
        """`CollisionWorld` of the target object's geoms alone (group "target")."""
        ids = list(self.target_object.all_geom_ids)
        return CollisionWorld.from_mujoco(self.model, self.data, ids, ["target"] * len(ids))

    def collision_names(self, include_target: bool = False) -> tuple[list[str], list[str]]:
        """Geom names of `collision_world`'s boxes and capsules, in its order."""
        ids, _ = self.collision_geoms(include_target)
        boxes, caps = [], []
        for gid in ids:
            kind = int(self.model.geom_type[gid])
            name = self.model.geom(gid).name
            (boxes if kind in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER) else caps).append(name)
        return boxes, caps

    # ------------------------------------------------------------------ sensing
    def render(self, q_complement=None, intrinsics: Intrinsics | None = None, **kwargs) -> RGBD:
        """Head RGB-D at ``q_complement`` (default: the summon pose); see `joinjax.scene.depth.render`."""
        from joinjax.scene.depth import render

        return render(self, self.q_complement if q_complement is None else q_complement, intrinsics, **kwargs)

    def observe(self, q_complement=None, intrinsics: Intrinsics | None = None) -> Observation:
        """What the robots provide to the planner at ``q_complement`` (default: the summon pose).

        The observation is remembered (the last 16), so an `OracleAnnotator` of this world can
        recognise its image.
        """
        return self.capture(q_complement, intrinsics)[0]

    def capture(self, q_complement=None, intrinsics: Intrinsics | None = None) -> tuple[Observation, RGBD]:
        """`observe`, plus the simulator's `RGBD` of the same frame (segmentation, point cloud)."""
        from joinjax.observation import Observation

        q = self.q_complement if q_complement is None else np.asarray(q_complement, dtype=np.float64)
        rgbd = self.render(q, intrinsics)
        obs = Observation(
            q_anchor=self.q_anchor.copy(),
            T_world_anchor_base=self.T_world_anchor_base.copy(),
            q_complement=q.copy(),
            rgb=rgbd.rgb,
            depth=rgbd.depth,
            intrinsics=rgbd.intrinsics,
            T_world_cam=rgbd.T_world_cam,
            task=self.task,
        )
        self._views.append(obs)
        del self._views[:-16]
        return obs, rgbd

    def find_view(self, image_rgb: np.ndarray) -> Observation | None:
        """The remembered observation whose image is ``image_rgb`` (same array, else equal)."""
        for obs in reversed(self._views):
            if obs.rgb is image_rgb:
                return obs
        for obs in reversed(self._views):
            if obs.rgb.shape == np.shape(image_rgb) and np.array_equal(obs.rgb, image_rgb):
                return obs
        return None

    def aim_head(self, p_world, q_complement=None) -> np.ndarray:
        """``q_complement`` with the head turned to look at ``p_world`` (`depth.aim_head`)."""
        from joinjax.scene.depth import aim_head

        return aim_head(self, self.q_complement if q_complement is None else q_complement, p_world)

    def __repr__(self) -> str:
        return f"World({self.name!r}, seed={self.seed}, objects={list(self.objects)}, ngeom={self.model.ngeom})"


# ---------------------------------------------------------------------------- building
def build_world(scene: SceneConfig | Mapping | str | Path, seed: int | None = 0) -> World:
    """Build the world of a scene (a name in ``configs/scene``, a YAML path, a dict, a config).

    Args:
        scene: anything `load_scene` takes.
        seed: seeds the variation draws (`numpy.random.default_rng`); ``None``: nominal scene.

    Raises:
        SceneError: the scene does not validate, objects cannot be placed, the anchor IK
            fails (residuals given), the solved arm collides, or the summon pose collides.
    """
    cfg = load_scene(scene)
    rng = None if seed is None else np.random.default_rng(seed)
    try:
        return _Builder(cfg, rng, seed).build()
    except SceneError as err:
        if err.scene is None:
            raise SceneError(str(err), field=err.field, scene=cfg.name) from None
        raise


class _Builder:
    def __init__(self, cfg: SceneConfig, rng: np.random.Generator | None, seed: int | None):
        self.cfg, self.rng, self.seed = cfg, rng, seed
        # table, wheelchair and furniture offsets come from a second stream of the seed, so that
        # they leave the draws of the objects, the anchor grasp and the summon pose unchanged
        self.layout_rng = None if rng is None or seed is None else np.random.default_rng([_LAYOUT_STREAM, seed])
        self.anchor = load_robot(kinova_gen3.NAME)
        self.complement = load_robot(stretch3.NAME)

    def uniform(self, a: float, size=None):
        """U[-a, a] (zeros for the nominal scene)."""
        if self.rng is None or a == 0:
            return 0.0 if size is None else np.zeros(size)
        return self.rng.uniform(-a, a, size)

    # ------------------------------------------------------------------ top level
    def build(self) -> World:
        """The world; with a layout variation, the layout is redrawn (up to ``_LAYOUT_ATTEMPTS``
        times, the other draws repeated exactly) while the anchor arm or the summoned complement
        collides in it."""
        v = self.cfg.variation
        moves = (v.table, v.wheelchair, v.furniture) != (type(v.table)(),) * 3 or any(
            o.variation is not None for o in self.cfg.room.obstacles
        )
        attempts = _LAYOUT_ATTEMPTS if self.layout_rng is not None and moves else 1
        for attempt in range(attempts):
            if attempt:
                self.rng = np.random.default_rng(self.seed)
            try:
                return self._build_once()
            except SceneError as err:
                if err.field not in ("anchor_grasp", "summon.base") or attempt == attempts - 1:
                    raise
        raise AssertionError("unreachable")  # pragma: no cover

    def _build_once(self) -> World:
        cfg = self.cfg
        self.place_table_and_wheelchair()
        self.T_world_obstacle = self.place_furniture()
        self.T_world_object = self.place_objects()
        self.T_world_anchor_base = self.T_world_wheelchair @ _se3.pose_T(
            cfg.wheelchair.anchor_mount.pos, cfg.wheelchair.anchor_mount.rpy_deg
        )
        self.T_world_part = {
            o.name: {p.name: self.T_world_object[o.name] @ _part_frame(p) for p in o.parts} for o in cfg.objects
        }
        grasp_nominal = self.anchor_grasp_targets(jitter=False)
        grasp_targets = self.anchor_grasp_targets(jitter=True)
        summon_base = self.summon_base()
        truth = self.resolve_truth()

        model, labels = self.compile(grasp_targets[0], truth.p_world_target)
        world = self.make_world(model, labels, truth)

        # the jittered grasp is solved from the solution of the grasp without jitter, so that
        # seeds vary the arm's configuration continuously
        q_ref = None
        if self.rng is not None and self.cfg.variation.anchor_grasp != type(self.cfg.variation.anchor_grasp)():
            q_ref = self.solve_anchor(world, grasp_nominal)[0]
        q_anchor, err, k = self.solve_anchor(world, grasp_targets, q_ref)
        world.q_anchor = q_anchor
        world.anchor_ik_error = err
        world.T_world_anchor_grasp = grasp_targets[k]
        world.q_complement = self.summon_q(world, summon_base)
        world.set_state(world.data)
        self.check_summon(world)
        return world

    # ------------------------------------------------------------------ layout: table, wheelchair, furniture
    def layout_uniform(self, a: float, size=None):
        """U[-a, a] from the layout stream (zeros for the nominal scene)."""
        if self.layout_rng is None or a == 0:
            return 0.0 if size is None else np.zeros(size)
        return self.layout_rng.uniform(-a, a, size)

    def table_geoms(self) -> list[tuple[str, int, list[float], np.ndarray]]:
        """(name, MuJoCo type, half sizes, T_world_geom) of the table top and legs (or base)."""
        t = self.cfg.table
        box = mujoco.mjtGeom.mjGEOM_BOX
        out = [("table/top", box, [t.top_size[0] / 2, t.top_size[1] / 2, t.thickness / 2],
                self.T_world_table @ _se3.make_T(None, [0.0, 0.0, -t.thickness / 2]))]  # fmt: skip
        h = t.height - t.thickness
        if t.legs is None:
            T = self.T_world_table @ _se3.make_T(None, [0.0, 0.0, -t.thickness - h / 2])
            return out + [("table/base", box, [t.top_size[0] / 2, t.top_size[1] / 2, h / 2], T)]
        ox = t.top_size[0] / 2 - t.legs.inset - t.legs.size / 2
        oy = t.top_size[1] / 2 - t.legs.inset - t.legs.size / 2
        for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
            T = self.T_world_table @ _se3.make_T(None, [sx * ox, sy * oy, -t.thickness - h / 2])
            out.append((f"table/leg_{k}", box, [t.legs.size / 2, t.legs.size / 2, h / 2], T))
        return out

    def _table_atoms(self) -> list[tuple[np.ndarray, _Atom]]:
        return [(T, _Atom(kind, tuple(size), np.eye(4), None, name)) for name, kind, size, T in self.table_geoms()]

    def _wheelchair_atoms(self) -> list[tuple[np.ndarray, _Atom]]:
        wc = self.cfg.wheelchair
        return [(self.T_world_wheelchair @ a.T, a) for prim in wc.body + wc.user for a in _atoms(prim)]

    def _room_atoms(self, kind: str, skip: str | None = None) -> list[tuple[np.ndarray, _Atom]]:
        return [
            (self.T_world_obstacle.get(o.name, np.eye(4)) @ a.T, a)
            for o in self.cfg.room.obstacles
            if o.kind == kind and o.name != skip
            for prim in o.geoms
            for a in _atoms(prim)
        ]

    def place_table_and_wheelchair(self) -> None:
        """T_world_table and T_world_wheelchair: nominal plus the layout draws, redrawn until the
        wheelchair and its user penetrate neither the table nor a wall (``max_tries``)."""
        cfg = self.cfg
        t, w = cfg.table, cfg.wheelchair.pose
        vt, vw = cfg.variation.table, cfg.variation.wheelchair
        tries = 1 if self.layout_rng is None or (vt == vw == type(vt)()) else cfg.variation.max_tries
        self.T_world_obstacle = {}
        for _ in range(tries):
            dt, dyt = self.layout_uniform(vt.xy, 2), self.layout_uniform(vt.yaw_deg)
            dw, dyw = self.layout_uniform(vw.xy, 2), self.layout_uniform(vw.yaw_deg)
            self.T_world_table = _se3.se2_T(t.center[0] + dt[0], t.center[1] + dt[1], np.radians(t.yaw_deg + dyt), t.height)
            self.T_world_wheelchair = _se3.se2_T(w.xy[0] + dw[0], w.xy[1] + dw[1], np.radians(w.yaw_deg + dyw))
            if tries == 1:
                return
            d = _min_distance(self._wheelchair_atoms(), self._table_atoms() + self._room_atoms("wall"))
            if d > -_PENETRATION_TOL:
                return
        raise SceneError(
            f"in {tries} draws of variation.table / variation.wheelchair the wheelchair or its user always "
            f"penetrates the table or a wall (last: {-d * 1000:.1f} mm); reduce them or move the wheelchair",
            field="variation.wheelchair",
        )

    def place_furniture(self) -> dict[str, np.ndarray]:
        """Per obstacle a rigid world motion of its geoms (identity for walls and the nominal scene):
        a turn about the centre of its geoms' positions and an offset, redrawn (``max_tries``)
        until the piece penetrates no wall, table, wheelchair or user, nor a piece placed before it."""
        cfg = self.cfg
        out: dict[str, np.ndarray] = {o.name: np.eye(4) for o in cfg.room.obstacles}
        self.T_world_obstacle = out
        for i, o in enumerate(cfg.room.obstacles):
            if o.kind != "furniture":
                continue
            var = o.variation
            a_xy = var.xy if var is not None and var.xy is not None else cfg.variation.furniture.xy
            a_yaw = var.yaw_deg if var is not None and var.yaw_deg is not None else cfg.variation.furniture.yaw_deg
            if self.layout_rng is None or (a_xy == 0 and a_yaw == 0):
                continue
            c = np.mean([np.asarray(p.pos, dtype=np.float64) for p in o.geoms], axis=0)
            c[2] = 0.0
            mine = [a for prim in o.geoms for a in _atoms(prim)]
            others = self._room_atoms("wall") + self._table_atoms() + self._wheelchair_atoms()
            placed = [(out[p.name] @ a.T, a) for p in cfg.room.obstacles[:i] if p.kind == "furniture"
                      for prim in p.geoms for a in _atoms(prim)]  # fmt: skip
            for _ in range(cfg.variation.max_tries):
                dxy, dyaw = self.layout_uniform(a_xy, 2), self.layout_uniform(a_yaw)
                T = _se3.make_T(None, c + np.array([dxy[0], dxy[1], 0.0])) @ _se3.se2_T(0.0, 0.0, np.radians(dyaw)) @ _se3.make_T(None, -c)
                d = _min_distance([(T @ a.T, a) for a in mine], others + placed)
                if d > -_PENETRATION_TOL:
                    out[o.name] = T
                    break
            else:
                raise SceneError(
                    f"cannot place furniture {o.name!r} in {cfg.variation.max_tries} draws within its variation: "
                    f"it penetrates a wall, the table, the wheelchair or other furniture by {-d * 1000:.1f} mm; reduce "
                    "its variation (room.obstacles[].variation) or move it",
                    field=f"room.obstacles[{i}].variation",
                )
        return out

    # ------------------------------------------------------------------ objects
    def place_objects(self) -> dict[str, np.ndarray]:
        cfg = self.cfg
        half_table = 0.5 * np.asarray(cfg.table.top_size)
        placed: dict[str, np.ndarray] = {}  # T_table_object
        for i, obj in enumerate(cfg.objects):
            atoms = _object_atoms(obj)
            min_z = min(a.T[2, 3] - _aabb_half(a.kind, a.size, a.T[:3, :3])[2] for _, a in atoms)
            var = obj.variation
            a_xy = var.xy if var is not None and var.xy is not None else cfg.variation.objects.xy
            a_yaw = var.yaw_deg if var is not None and var.yaw_deg is not None else cfg.variation.objects.yaw_deg
            tries = 1 if self.rng is None else cfg.variation.max_tries
            problem = ""
            for _ in range(tries):
                dxy = self.uniform(a_xy, 2)
                dyaw = self.uniform(a_yaw)
                T = _se3.make_T(
                    _se3.rot_z(np.radians(obj.yaw_deg + dyaw)),
                    np.array([obj.xy[0] + dxy[0], obj.xy[1] + dxy[1], -min_z]),
                )
                problem = self._placement_problem(obj, atoms, T, half_table, placed)
                if not problem:
                    placed[obj.name] = T
                    break
            else:
                how = "as written" if self.rng is None else f"in {tries} draws within its variation"
                raise SceneError(f"cannot place object {obj.name!r} {how}: {problem}", field=f"objects[{i}].xy")
        return {name: self.T_world_table @ T for name, T in placed.items()}

    def _placement_problem(self, obj, atoms, T_table_obj, half_table, placed) -> str:
        lo, hi = self._aabb(atoms, T_table_obj)
        if np.any(lo[:2] < -half_table - 1e-9) or np.any(hi[:2] > half_table + 1e-9):
            return (
                f"it reaches x [{lo[0]:.3f}, {hi[0]:.3f}], y [{lo[1]:.3f}, {hi[1]:.3f}] in the table frame, "
                f"beyond the table top (+-{half_table[0]:.3f}, +-{half_table[1]:.3f})"
            )
        for other_name, T_other in placed.items():
            other_atoms = _object_atoms(self.cfg.object(other_name))
            olo, ohi = self._aabb(other_atoms, T_other)
            if np.any(hi < olo) or np.any(ohi < lo):
                continue
            d = _min_distance([(T_table_obj @ a.T, a) for _, a in atoms], [(T_other @ a.T, a) for _, a in other_atoms])
            if d < -1e-6:
                return f"it overlaps {other_name!r} by {-d * 1000:.1f} mm"
        return ""

    @staticmethod
    def _aabb(atoms, T) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for _, a in atoms:
            Tg = T @ a.T
            h = _aabb_half(a.kind, a.size, Tg[:3, :3])
            lo, hi = np.minimum(lo, Tg[:3, 3] - h), np.maximum(hi, Tg[:3, 3] + h)
        return lo, hi

    # ------------------------------------------------------------------ anchor grasp
    def anchor_grasp_targets(self, jitter: bool = True) -> list[np.ndarray]:
        """Candidate tcp poses (one per roll) of the anchor grasp, with or without its jitter."""
        g: AnchorGrasp = self.cfg.anchor_grasp
        var = self.cfg.variation.anchor_grasp if jitter else type(self.cfg.variation.anchor_grasp)()
        T_world_part = self.T_world_part[g.object][g.part]
        R_wp = T_world_part[:3, :3] if g.axes == "part" else np.eye(3)
        point = np.asarray(g.point, dtype=np.float64) + self.uniform(var.point, 3)
        approach = R_wp @ np.asarray(g.approach, dtype=np.float64)
        approach /= np.linalg.norm(approach)
        closing = None if g.closing is None else R_wp @ np.asarray(g.closing, dtype=np.float64)
        if self.rng is not None and var.tilt_deg > 0:
            perp = _se3.any_perpendicular(approach)
            axis = _se3.axis_angle_R(approach, self.rng.uniform(0, 2 * np.pi)) @ perp
            tilt = _se3.axis_angle_R(axis, np.radians(self.rng.uniform(0, var.tilt_deg)))
            approach = tilt @ approach
            closing = None if closing is None else tilt @ closing
        roll = np.radians(self.uniform(var.roll_deg))
        R0 = _se3.frame_from_z(approach, closing)
        rolls = [roll] if closing is not None else [roll + 2 * np.pi * k / _N_ROLLS for k in range(_N_ROLLS)]
        p = T_world_part @ np.append(point, 1.0)
        return [_se3.make_T(R0 @ _se3.rot_z(r), p[:3]) for r in rolls]

    def solve_anchor(self, world: World, targets: list[np.ndarray], q_ref=None) -> tuple[np.ndarray, tuple[float, float], int]:
        """(q, (pos_err, rot_err), roll index): the kept anchor IK solution.

        Solutions from the seed ``q_ref`` (default ``anchor_grasp.q_init`` or the Gen3 home)
        come first, nearest first; then those of the other seeds.
        """
        g = self.cfg.anchor_grasp
        robot = self.anchor
        if q_ref is None:
            q_ref = g.q_init if g.q_init is not None else robot.home
        q_ref = np.asarray(q_ref, dtype=np.float64)
        seeds = _ik_seeds(q_ref)
        # the Gen3 model's FK is in its own base frame: express the targets there
        T_base_world = np.linalg.inv(self.T_world_anchor_base)
        targets_base = [T_base_world @ T for T in targets]
        R = np.stack([T[:3, :3] for T in targets_base] + [targets_base[0][:3, :3]] * (_N_ROLLS - len(targets)))
        p = targets_base[0][:3, 3]
        res = _anchor_ik()(jnp.asarray(seeds)[:, None, :], jnp.asarray(p), jnp.asarray(R)[None])
        q = np.asarray(res.q, dtype=np.float64).reshape(-1, 7)
        pos_err = np.asarray(res.pos_err, dtype=np.float64).ravel()
        rot_err = np.asarray(res.rot_err, dtype=np.float64).ravel()
        roll_index = np.tile(np.arange(_N_ROLLS), len(seeds))
        valid = roll_index < len(targets)
        ok = np.asarray(res.converged).ravel() & valid & np.asarray(robot.within_limits(jnp.asarray(q), 1e-9))
        if not ok.any():
            i = int(np.argmin(np.where(valid, pos_err + 0.3 * rot_err, np.inf)))
            raise SceneError(
                f"anchor IK failed: the Gen3 tcp cannot reach the grasp of "
                f"{g.object}/{g.part} at {np.round(targets[0][:3, 3], 3).tolist()} (world; "
                f"{np.round(p, 3).tolist()} in the anchor base frame); best residuals over "
                f"{len(seeds)} seeds x {len(targets)} rolls: position {pos_err[i] * 1000:.1f} mm, rotation "
                f"{np.degrees(rot_err[i]):.2f} deg (tolerances {_IK_POS_TOL * 1000:.0f} mm, "
                f"{np.degrees(_IK_ROT_TOL):.2f} deg); move the object or the wheelchair, or change "
                f"anchor_grasp.approach",
                field="anchor_grasp",
            )
        q = _wrap_continuous(q, q_ref, robot)
        seed_index = np.repeat(np.arange(len(seeds)), _N_ROLLS)
        cost = np.linalg.norm(q - q_ref, axis=1) + 10.0 * (seed_index > 0) + 1e3 * ~ok
        collision = ""
        for i in np.argsort(cost):
            if not ok[i]:
                break
            collision = self.anchor_collision(world, q[i])
            if not collision:
                return q[i], (float(pos_err[i]), float(rot_err[i])), int(roll_index[i])
        raise SceneError(
            f"every converged anchor IK solution for {g.object}/{g.part} collides ({int(ok.sum())} tried); "
            f"the nearest to the IK seed: {collision}. Change anchor_grasp.approach / q_init or the layout",
            field="anchor_grasp",
        )

    def anchor_collision(self, world: World, q_anchor: np.ndarray) -> str:
        """'' if the anchor arm at ``q_anchor`` penetrates nothing, else which pair collides."""
        m = world.model
        d = world.scratch(q_anchor=q_anchor)
        held = set(world.objects[self.cfg.anchor_grasp.object].all_geom_ids)
        others = [
            i for i, lab in enumerate(world.geom_labels) if lab.split("/", 1)[0] not in ("floor", "anchor", "complement")
        ]
        for ga in world.geoms_labelled("anchor"):
            short = m.geom(ga).name[len(ANCHOR_PREFIX) :]
            for gb in others:
                label = world.geom_labels[gb]
                if short in ANCHOR_HAND_GEOMS and gb in held:
                    continue
                if short in ANCHOR_MOUNT_GEOMS and label in ("wheelchair", "user"):
                    continue
                dist = mujoco.mj_geomDistance(m, d, ga, gb, 0.05, None)
                if dist < -_PENETRATION_TOL:
                    return f"{m.geom(ga).name} penetrates {m.geom(gb).name} by {-dist * 1000:.1f} mm"
        return ""

    # ------------------------------------------------------------------ complement
    def summon_base(self) -> np.ndarray:
        s = self.cfg.summon
        var = self.cfg.variation.summon
        dxy = self.uniform(var.xy, 2)
        dyaw = self.uniform(var.yaw_deg)
        return np.array([s.base.xy[0] + dxy[0], s.base.xy[1] + dxy[1], np.radians(s.base.yaw_deg + dyaw)])

    def summon_q(self, world: World, base: np.ndarray) -> np.ndarray:
        from joinjax.scene.depth import aim_head_robot

        s = self.cfg.summon
        q = np.zeros(10)
        q[:3] = base
        for name, value in s.joint_values().items():
            q[stretch3.JOINTS.index(name)] = value
        q = np.clip(q, self.complement.lower, self.complement.upper)
        if s.look_at is None:
            return q
        if s.look_at == "table":
            p = self.T_world_table[:3, 3]
        elif s.look_at == "objects":
            p = np.mean([world.objects[o].T_world_object[:3, 3] for o in world.objects], axis=0)
        else:
            p = np.asarray(s.look_at, dtype=np.float64)
        return aim_head_robot(self.complement, q, p)

    def check_summon(self, world: World) -> None:
        m, d = world.model, world.data
        mine = [g for g in world.geoms_labelled("complement") if m.geom_group[g] == GROUP_COMPLEMENT]
        others = [i for i, lab in enumerate(world.geom_labels) if lab.split("/", 1)[0] not in ("floor", "complement")]
        for ga in mine:
            for gb in others:
                dist = mujoco.mj_geomDistance(m, d, ga, gb, 0.05, None)
                if dist < 0.0:
                    raise SceneError(
                        f"the complement at its summon pose {np.round(world.q_complement[:3], 3).tolist()} "
                        f"collides: {m.geom(ga).name} penetrates {m.geom(gb).name} by {-dist * 1000:.1f} mm",
                        field="summon.base",
                    )

    # ------------------------------------------------------------------ ground truth
    def resolve_truth(self) -> TaskTruth:
        cfg = self.cfg
        gt = cfg.ground_truth
        T_part = self.T_world_part[gt.target.object][gt.target.part]
        p = (T_part @ np.append(np.asarray(gt.target.point, dtype=np.float64), 1.0))[:3]
        lin = None if gt.linear is None else self._direction(gt.linear, "ground_truth.linear")
        ang = None if gt.angular is None else self._direction(gt.angular, "ground_truth.angular")
        return TaskTruth(
            task=cfg.task,
            mode=gt.mode,
            target_object=gt.target.object,
            target_part=gt.target.part,
            p_world_target=p,
            motion_type=gt.motion_type,
            d_world_linear=lin,
            d_world_angular=ang,
            description=gt.description,
            anchor_object=cfg.anchor_grasp.object,
            anchor_part=cfg.anchor_grasp.part,
        )

    def _direction(self, d: Direction, path: str) -> np.ndarray:
        target = self.cfg.ground_truth.target.object
        if d.vector is not None:
            frames = {
                "world": np.eye(3),
                "table": self.T_world_table[:3, :3],
                "wheelchair": self.T_world_wheelchair[:3, :3],
                "anchor_base": self.T_world_anchor_base[:3, :3],
            }
            R = frames[d.frame] if d.frame in frames else self.T_world_object[d.frame][:3, :3]
            v = R @ np.asarray(d.vector, dtype=np.float64)
            return v / np.linalg.norm(v)
        other = d.toward if d.toward is not None else d.tip_toward
        u = self.T_world_object[other][:3, 3] - self.T_world_object[target][:3, 3]
        u[2] = 0.0
        if np.linalg.norm(u) < 1e-6:
            raise SceneError(f"{other!r} stands right above the target; no horizontal direction", field=path)
        u /= np.linalg.norm(u)
        return u if d.toward is not None else np.cross([0.0, 0.0, 1.0], u)

    # ------------------------------------------------------------------ the MuJoCo model
    def compile(self, T_world_grasp: np.ndarray, p_world_target: np.ndarray) -> tuple[mujoco.MjModel, list[str]]:
        cfg = self.cfg
        spec = mujoco.MjSpec()
        spec.modelname = f"joinjax_{cfg.name}"
        spec.compiler.degree = False
        wb = spec.worldbody
        self._added = []  # (MjsGeom, label)

        fx, fy = cfg.room.floor_size
        floor = wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[fx / 2, fy / 2, 0.05])
        floor.rgba = _FLOOR_RGBA
        self._added.append((floor, "floor"))

        # table
        t = cfg.table
        for name, kind, size, T in self.table_geoms():
            self._geom(wb, name, kind, size, T, t.rgba, "table", GROUP_ENVIRONMENT)

        # room
        for obstacle in cfg.room.obstacles:
            default = _WALL_RGBA if obstacle.kind == "wall" else _FURNITURE_RGBA
            k = 0
            for prim in obstacle.geoms:
                for atom in _atoms(prim):
                    self._atom(wb, f"room/{obstacle.name}/{k}", atom, self.T_world_obstacle[obstacle.name], atom.rgba or default, f"room/{obstacle.name}", GROUP_ENVIRONMENT)
                    k += 1

        # wheelchair, user, anchor
        wc = cfg.wheelchair
        chair = wb.add_body(name="wheelchair", pos=self.T_world_wheelchair[:3, 3], quat=_se3.R_to_quat(self.T_world_wheelchair[:3, :3]))
        for kind, prims, rgba in (("wheelchair", wc.body, wc.rgba), ("user", wc.user, wc.user_rgba)):
            for k, prim in enumerate(prims):
                for j, atom in enumerate(_atoms(prim)):
                    name = f"{kind}/{prim.name or k}" + (f"_{j}" if j else "")
                    self._atom(chair, name, atom, np.eye(4), atom.rgba or rgba, kind, GROUP_ENVIRONMENT)
        mount = chair.add_frame(pos=list(wc.anchor_mount.pos), quat=_se3.R_to_quat(_se3.rpy_deg_to_R(wc.anchor_mount.rpy_deg)))
        spec.attach(_robot_spec(kinova_gen3.NAME), prefix=ANCHOR_PREFIX, frame=mount)
        spec.attach(_robot_spec(stretch3.NAME), prefix=COMPLEMENT_PREFIX, frame=wb.add_frame())

        # objects
        for obj in cfg.objects:
            T_obj = self.T_world_object[obj.name]
            body = wb.add_body(name=f"object/{obj.name}", pos=T_obj[:3, 3], quat=_se3.R_to_quat(T_obj[:3, :3]))
            for part in obj.parts:
                k = 0
                for prim in part.geoms:
                    for atom in _atoms(prim):
                        self._atom(body, f"object/{obj.name}/{part.name}/{k}", atom, np.eye(4), atom.rgba or obj.rgba, f"{obj.name}/{part.name}", GROUP_OBJECTS)
                        k += 1
                T_part = _part_frame(part)
                body.add_site(name=f"object/{obj.name}/{part.name}", pos=T_part[:3, 3], quat=_se3.R_to_quat(T_part[:3, :3]), size=[0.01, 0.01, 0.01], group=4)
        wb.add_site(name="truth/target", pos=p_world_target, size=[0.012, 0.012, 0.012], rgba=[1, 0, 0, 1], group=4)
        wb.add_site(name="anchor/grasp_target", pos=T_world_grasp[:3, 3], quat=_se3.R_to_quat(T_world_grasp[:3, :3]), size=[0.01, 0.01, 0.01], group=4)

        # robot geoms: groups for the ray-cast camera, opaque colours
        for g in spec.geoms:
            if g.name.startswith(ANCHOR_PREFIX):
                g.group = GROUP_ANCHOR
                g.rgba = [0.25, 0.27, 0.30, 1.0]
                self._added.append((g, "anchor"))
            elif g.name.startswith(COMPLEMENT_PREFIX):
                short = g.name[len(COMPLEMENT_PREFIX) :]
                g.group = GROUP_COMPLEMENT_HEAD if short in COMPLEMENT_HEAD_GEOMS else GROUP_COMPLEMENT
                g.rgba = [0.15, 0.15, 0.17, 1.0] if short.startswith(("col_base", "col_mast", "col_head")) else [0.75, 0.76, 0.78, 1.0]
                self._added.append((g, "complement"))
        model = spec.compile()
        by_name = {g.name: label for g, label in self._added}
        labels = [by_name[model.geom(i).name] for i in range(model.ngeom)]
        return model, labels

    def _geom(self, body, name, kind, size, T, rgba, label, group):
        g = body.add_geom(name=name, type=kind, size=list(size) + [0.0] * (3 - len(size)), pos=T[:3, 3], quat=_se3.R_to_quat(T[:3, :3]))
        g.rgba = list(rgba)
        g.group = group
        self._added.append((g, label))
        return g

    def _atom(self, body, name, atom: _Atom, T_parent, rgba, label, group):
        return self._geom(body, name, atom.kind, atom.size, T_parent @ atom.T, rgba, label, group)

    def make_world(self, model: mujoco.MjModel, labels: list[str], truth: TaskTruth) -> World:
        cfg = self.cfg
        objects = {}
        for obj in cfg.objects:
            ids = {p.name: tuple(i for i in range(model.ngeom) if labels[i] == f"{obj.name}/{p.name}") for p in obj.parts}
            objects[obj.name] = ObjectState(
                name=obj.name,
                description=obj.description,
                T_world_object=self.T_world_object[obj.name],
                T_world_part=dict(self.T_world_part[obj.name]),
                geom_ids=ids,
                body_id=model.body(f"object/{obj.name}").id,
            )
        anchor_adr = np.array([model.jnt_qposadr[model.joint(ANCHOR_PREFIX + n).id] for n in self.anchor.joint_names])
        comp_adr = np.array([model.jnt_qposadr[model.joint(COMPLEMENT_PREFIX + n).id] for n in stretch3.JOINTS])
        data = mujoco.MjData(model)
        return World(
            scene=cfg,
            seed=self.seed,
            model=model,
            data=data,
            anchor=self.anchor,
            complement=self.complement,
            T_world_table=self.T_world_table,
            table_size=np.asarray(cfg.table.top_size, dtype=np.float64),
            T_world_wheelchair=self.T_world_wheelchair,
            T_world_anchor_base=self.T_world_anchor_base,
            q_anchor=np.asarray(self.anchor.home, dtype=np.float64),
            T_world_anchor_grasp=np.eye(4),
            anchor_ik_error=(np.nan, np.nan),
            q_complement=np.asarray(self.complement.home, dtype=np.float64),
            objects=objects,
            truth=truth,
            geom_labels=tuple(labels),
            anchor_qpos_adr=anchor_adr,
            complement_qpos_adr=comp_adr,
        )


# ---------------------------------------------------------------------------- helpers
def _robot_spec(name: str) -> mujoco.MjSpec:
    """The robot's MJCF as a spec, with its registered default edit (e.g. the Gen3 tcp offset)."""
    rs = REGISTRY[name]
    spec = mujoco.MjSpec.from_file(str(assets_dir() / "robots" / rs.asset))
    if rs.edit is not None:
        rs.edit(spec)
    return spec


def _ik_seeds(q_ref: np.ndarray) -> np.ndarray:
    """IK seeds around ``q_ref``: itself and the shoulder turned +-0.6 rad and +-1.2 rad."""
    seeds = [q_ref.copy()]
    for dq in (0.6, -0.6, 1.2, -1.2):
        s = q_ref.copy()
        s[0] += dq
        seeds.append(s)
    return np.stack(seeds)


def _wrap_continuous(q: np.ndarray, q_ref: np.ndarray, robot) -> np.ndarray:
    """Continuous (unlimited) joints moved by 2 pi multiples to within pi of ``q_ref``."""
    q = q.copy()
    free = ~np.isfinite(robot.lower)
    q[..., free] = q_ref[free] + (q[..., free] - q_ref[free] + np.pi) % (2 * np.pi) - np.pi
    return q


@functools.lru_cache(maxsize=4)
def _anchor_ik_cached(x64: bool):
    robot = load_robot(kinova_gen3.NAME)

    def solve(q0, p, R):
        return solve_ik(
            robot, "tcp", p, R, q_init=q0, iterations=_IK_ITERATIONS, pos_tol=_IK_POS_TOL, rot_tol=_IK_ROT_TOL
        )

    return jax.jit(solve)


def _anchor_ik():
    """The jitted, batched anchor IK (compiled once per precision)."""
    return _anchor_ik_cached(bool(jax.config.jax_enable_x64))


def _min_distance(a: Sequence[tuple[np.ndarray, _Atom]], b: Sequence[tuple[np.ndarray, _Atom]]) -> float:
    """Smallest signed distance between two sets of placed geoms (MuJoCo's collision functions)."""
    spec = mujoco.MjSpec()
    for k, (T, atom) in enumerate(list(a) + list(b)):
        spec.worldbody.add_geom(name=f"g{k}", type=atom.kind, size=list(atom.size), pos=T[:3, 3], quat=_se3.R_to_quat(T[:3, :3]))
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    best = np.inf
    for i in range(len(a)):
        for j in range(len(a), len(a) + len(b)):
            best = min(best, mujoco.mj_geomDistance(m, d, i, j, 0.01, None))
    return float(best)
