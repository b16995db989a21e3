"""The built world: `World`, `ObjectState`, `TaskTruth` (the build itself: `joinjax.scene.build`). One MuJoCo model of a scene with both robots, at a seed-drawn state.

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
  complement's q (10 values, `joinjax.robots.stretch3.JOINTS` order; another complement's
  ``joint_names``) is its qpos slice;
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

The anchor configuration is solved by `joinjax.robots.ik.solve_ik` on the anchor's tool frame
(the Gen3 ``tcp``; another anchor's with the tcp axes of its `RobotSpec.R_tool_tcp`: +z the
approach, +y the closing direction) (position and orientation, batched over IK seeds and, when the grasp leaves the roll free,
12 rolls about the approach axis); of the converged solutions the one nearest the seed whose
arm does not penetrate the table, room, wheelchair, user or objects (the hand may touch the
object it holds) is kept. Otherwise `SceneError`, with the residuals or the colliding pair.
"""


from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from joinjax.collision import CollisionWorld
from joinjax.scene import _se3
from joinjax.scene.labels import (
    ANCHOR_PREFIX,
    COMPLEMENT_PREFIX,
    GROUP_ANCHOR,
    GROUP_COMPLEMENT,
    GROUP_COMPLEMENT_HEAD,
    GROUP_ENVIRONMENT,
    GROUP_OBJECTS,
)
from joinjax.scene.schema import SceneConfig
from joinjax.vlm.schema import Mode, MotionType

if TYPE_CHECKING:
    from joinjax.camera import Intrinsics
    from joinjax.observation import Observation
    from joinjax.scene.depth import RGBD

__all__ = [
    "World",
    "ObjectState",
    "TaskTruth",
    "ANCHOR_PREFIX",
    "COMPLEMENT_PREFIX",
    "GROUP_ENVIRONMENT",
    "GROUP_OBJECTS",
    "GROUP_ANCHOR",
    "GROUP_COMPLEMENT",
    "GROUP_COMPLEMENT_HEAD",
]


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
    anchor: Any  # joinjax Robot (the anchor arm: kinova_gen3 by default, or jaco2)
    complement: Any  # joinjax Robot (the mobile complement: stretch3 by default, or tiago)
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
    redraws: int = 0  # whole variation redraws the seed needed (`joinjax.scene.build`); 0: its own draw
    _scratch: mujoco.MjData = dataclasses.field(repr=False, default=None)
    _views: list = dataclasses.field(repr=False, default_factory=list)
    _renders: dict = dataclasses.field(repr=False, default_factory=dict)  # `render`'s memo: key -> RGBD

    # ------------------------------------------------------------------ basic views
    @property
    def name(self) -> str:
        return self.scene.name

    @property
    def task(self) -> str:
        return self.scene.task

    @property
    def T_world_anchor_tcp(self) -> np.ndarray:
        """World pose of the anchor's tcp at ``q_anchor``: its tool frame (``anchor/tcp`` for the
        Gen3) with the tcp axes of `RobotSpec.R_tool_tcp` (+z the approach, +y the closing)."""
        sid = self.model.site(ANCHOR_PREFIX + self.anchor.tool_frame).id
        R = self.data.site_xmat[sid].reshape(3, 3).copy()
        if self.anchor.spec.R_tool_tcp is not None:
            R = R @ np.asarray(self.anchor.spec.R_tool_tcp, np.float64)
        return _se3.make_T(R, self.data.site_xpos[sid].copy())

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
        if q_c.shape != (self.complement.nq,):
            raise ValueError(f"q_complement must have shape ({self.complement.nq},) ordered as "
                             f"{self.complement.joint_names}; got {q_c.shape}")  # fmt: skip
        if q_a.shape != (self.anchor.nq,):
            raise ValueError(f"q_anchor must have shape ({self.anchor.nq},); got {q_a.shape}")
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
        """World pose of the complement's head camera (its spec's ``camera_frame``, OpenCV axes)."""
        d = self.scratch(q_complement)
        sid = self.model.site(COMPLEMENT_PREFIX + self.complement.camera_frame).id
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
        from joinjax.scene.depth import DEFAULT_INTRINSICS, render

        q = self.q_complement if q_complement is None else q_complement
        q = np.asarray(q, dtype=np.float64)
        key = self._render_key(q, DEFAULT_INTRINSICS if intrinsics is None else intrinsics, kwargs)
        hit = self._renders.pop(key, None)
        if hit is None:
            hit = render(self, q, intrinsics, **kwargs)
            for f in ("rgb", "depth", "segmentation", "T_world_cam", "points_world", "points_cam", "pixels"):
                getattr(hit, f).setflags(write=False)  # shared by every caller of this view
        self._renders[key] = hit  # most recent last
        while len(self._renders) > 4:
            self._renders.pop(next(iter(self._renders)))
        return hit

    def _render_key(self, q: np.ndarray, intrinsics: Intrinsics, kwargs) -> tuple:
        """Everything a frame depends on: the complement's q, the anchor's, the camera, the
        render options, and the model arrays the ray cast and the shading read (geometry,
        placement, groups, colours, the default qpos of every other joint)."""
        m = self.model
        arrays = (m.qpos0, m.body_pos, m.body_quat, m.geom_pos, m.geom_quat, m.geom_size, m.geom_rgba, m.geom_type,
                  m.geom_group, m.geom_dataid, m.geom_bodyid)  # fmt: skip
        return (q.tobytes(), np.asarray(self.q_anchor, np.float64).tobytes(), intrinsics, tuple(sorted(kwargs.items())),
                b"".join(np.ascontiguousarray(a).tobytes() for a in arrays))  # fmt: skip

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

