"""`build_world`: a scene config and a seed to a `joinjax.scene.world.World` (see that module for
the model, the draw order and the anchor IK).

`_Builder` is the build's state; its parts live in rooms of their own: `joinjax.scene.layout`
(table, wheelchair, furniture, objects), `joinjax.scene.anchor` (anchor grasp and IK),
`joinjax.scene.mjcf` (the MuJoCo model). Here: the top level, the summon pose, the ground truth.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np

from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT, check_role, load_robot
from joinjax.scene import _se3
from joinjax.scene.anchor import _AnchorGrasp
from joinjax.scene.depth import aim_head_robot
from joinjax.scene.errors import SceneError
from joinjax.scene.labels import ANCHOR_PREFIX, COMPLEMENT_PREFIX, GROUP_COMPLEMENT
from joinjax.scene.layout import _Layout
from joinjax.scene.loading import load_scene
from joinjax.scene.mjcf import _Compiler
from joinjax.scene.primitives import aabb_half, part_frame
from joinjax.scene.schema import Direction, SceneConfig
from joinjax.scene.task import resolve_task_motion
from joinjax.scene.world import ObjectState, TaskTruth, World

__all__ = ["build_world"]

_LAYOUT_STREAM = 0x1A7047  # the second seed stream: table, wheelchair and furniture offsets
_LAYOUT_ATTEMPTS = 8  # layouts drawn while the anchor arm or the summon pose collides
_REDRAW_STREAM = 0x5EED2  # the third: whole redraws, when no layout of the seed's draws works
_REDRAWS = 8  # whole variation draws tried after the layouts of the seed's own draws all failed
#: m: how far the target point and the anchor's grasp point may lie from their part's geoms
#: (farther, the anchor would hold air or the complement aim at empty space)
POINT_ON_PART_TOL = 0.05


def build_world(scene: SceneConfig | Mapping | str | Path, seed: int | None = 0, *, anchor: str = DEFAULT_ANCHOR,
                complement: str = DEFAULT_COMPLEMENT) -> World:  # fmt: skip
    """Build the world of a scene (a name in ``configs/scene``, a YAML path, a dict, a config).

    Args:
        scene: anything `load_scene` takes.
        seed: seeds the variation draws (`numpy.random.default_rng`); ``None``: nominal scene.
        anchor / complement: the registered robots (`joinjax.robots.role_robots`): the anchor
            is mounted at the wheelchair's ``anchor_mount`` (composed with its spec's
            ``T_mount_base``), the complement summoned at ``summon.base``.

    Raises:
        SceneError: the scene does not validate, objects cannot be placed, the anchor IK
            fails (residuals given), the solved arm collides, or the summon pose collides.
    """
    if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0):
        raise SceneError(f"seed must be a non-negative integer or None (the nominal scene), got {seed!r:.40}", field="seed")
    cfg = load_scene(scene)
    rng = None if seed is None else np.random.default_rng(seed)
    try:
        return _Builder(cfg, rng, seed, anchor=anchor, complement=complement).build()
    except SceneError as err:
        if err.scene is None:
            raise SceneError(str(err), field=err.field, scene=cfg.name) from None
        raise



class _Builder(_Layout, _AnchorGrasp, _Compiler):
    def __init__(self, cfg: SceneConfig, rng: np.random.Generator | None, seed: int | None, *,
                 anchor: str = DEFAULT_ANCHOR, complement: str = DEFAULT_COMPLEMENT):  # fmt: skip
        self.cfg, self.rng, self.seed = cfg, rng, seed
        # table, wheelchair and furniture offsets come from a second stream of the seed, so that
        # they leave the draws of the objects, the anchor grasp and the summon pose unchanged
        self.layout_rng = None if rng is None or seed is None else np.random.default_rng([_LAYOUT_STREAM, seed])
        self.anchor = load_robot(check_role(anchor, "anchor"))
        self.complement = load_robot(check_role(complement, "complement"))

    def uniform(self, a: float, size=None):
        """U[-a, a] (zeros for the nominal scene)."""
        if self.rng is None or a == 0:
            return 0.0 if size is None else np.zeros(size)
        return self.rng.uniform(-a, a, size)

    # ------------------------------------------------------------------ top level
    def build(self) -> World:
        """The world. A seeded draw is a valid task instance only if the anchor can hold its
        grasp and the summoned complement stands free, so:

        1. with a layout variation, the layout is redrawn (up to ``_LAYOUT_ATTEMPTS`` times, the
           other draws repeated exactly) while the anchor arm or the summoned complement collides;
        2. if every layout of the seed's own draws fails that way, the whole variation is drawn
           again from the streams ``[_REDRAW_STREAM, seed, k]`` / ``[_LAYOUT_STREAM, seed, k]``,
           k = 1 .. ``_REDRAWS`` (rejection sampling: seeds whose own draw works are unchanged;
           ``World.redraws`` = k records it).

        The nominal scene (``seed=None``) and a scene without variation are never redrawn.
        """
        v = self.cfg.variation
        moves = (v.table, v.wheelchair, v.furniture) != (type(v.table)(),) * 3 or any(
            o.variation is not None for o in self.cfg.room.obstacles
        )
        varies = moves or v != type(v)() or any(o.variation is not None for o in self.cfg.objects)
        attempts = _LAYOUT_ATTEMPTS if self.layout_rng is not None and moves else 1
        redraws = _REDRAWS if self.layout_rng is not None and varies else 0
        for redraw in range(redraws + 1):
            for attempt in range(attempts):
                if redraw:
                    self.rng = np.random.default_rng([_REDRAW_STREAM, self.seed, redraw])
                    if attempt == 0:
                        self.layout_rng = np.random.default_rng([_LAYOUT_STREAM, self.seed, redraw])
                elif attempt:
                    self.rng = np.random.default_rng(self.seed)
                try:
                    world = self._build_once()
                    world.redraws = redraw
                    return world
                except SceneError as err:
                    last = redraw == redraws and attempt == attempts - 1
                    if err.field not in ("anchor_grasp", "summon.base") or last:
                        if redraw:
                            raise SceneError(
                                f"{err} (and in {redraws} redraws of the variation of seed {self.seed})",
                                field=err.field,
                            ) from None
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
        if self.anchor.spec.T_mount_base is not None:  # the anchor's own base frame on the mount
            self.T_world_anchor_base = self.T_world_anchor_base @ np.asarray(self.anchor.spec.T_mount_base, np.float64)
        self.T_world_part = {
            o.name: {p.name: self.T_world_object[o.name] @ part_frame(p) for p in o.parts} for o in cfg.objects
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
        self.check_points_on_parts(world, truth, grasp_nominal[0][:3, 3])
        self.check_summon(world)
        # the declared task motion must resolve in this world (a main transport that moves nothing,
        # a direction naming nothing): resolved here at the target point as the grasp centre, so a
        # bad task fails the build, not every trial of it
        resolve_task_motion(world, truth.p_world_target)
        return world

    # ------------------------------------------------------------------ complement
    def summon_base(self) -> np.ndarray:
        s = self.cfg.summon
        var = self.cfg.variation.summon
        dxy = self.uniform(var.xy, 2)
        dyaw = self.uniform(var.yaw_deg)
        return np.array([s.base.xy[0] + dxy[0], s.base.xy[1] + dxy[1], np.radians(s.base.yaw_deg + dyaw)])

    def summon_q(self, world: World, base: np.ndarray) -> np.ndarray:
        s = self.cfg.summon
        robot = self.complement
        # the complement's home, then the summon's joint values of the joints it has (a scene
        # names the Stretch's; another complement keeps its home for them), the base at summon.base
        q = np.array(robot.home, np.float64)
        q[list(robot.base_idx)] = base
        for name, value in s.joint_values().items():
            if name in robot.joint_names:
                i = robot.joint_index(name)
                if name in s.joints and not robot.lower[i] <= value <= robot.upper[i]:  # clipped, it is another pose
                    raise SceneError(f"summon.joints.{name}: {value:g} is outside the {robot.name} joint limits "
                                     f"[{robot.lower[i]:g}, {robot.upper[i]:g}]; give a value within them",
                                     field=f"summon.joints.{name}")  # fmt: skip
                q[i] = value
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
                        f"the complement at its summon pose {np.round(world.q_complement[list(self.complement.base_idx)], 3).tolist()} "
                        f"collides: {m.geom(ga).name} penetrates {m.geom(gb).name} by {-dist * 1000:.1f} mm",
                        field="summon.base",
                    )

    def check_points_on_parts(self, world: World, truth: TaskTruth, p_world_anchor_grasp: np.ndarray) -> None:
        """The target point and the anchor's grasp point lie on (within `POINT_ON_PART_TOL` of
        the bounding boxes of) their parts' geoms; a part without geoms (a named point) is not
        checked."""
        m, d = world.model, world.data
        cfg = self.cfg
        for field, obj, part, p in (
            ("ground_truth.target.point", truth.target_object, truth.target_part, truth.p_world_target),
            ("anchor_grasp.point", cfg.anchor_grasp.object, cfg.anchor_grasp.part, p_world_anchor_grasp),
        ):
            geoms = world.geoms_labelled(f"{obj}/{part}")
            if not geoms:
                continue
            gap = min(
                float(np.linalg.norm(np.maximum(np.abs(p - d.geom_xpos[g]) - aabb_half(m.geom_type[g], m.geom_size[g], d.geom_xmat[g].reshape(3, 3)), 0.0)))
                for g in geoms
            )  # fmt: skip
            if gap > POINT_ON_PART_TOL:
                raise SceneError(
                    f"the point lies {gap * 100:.1f} cm from the geoms of {obj}/{part} (at most "
                    f"{POINT_ON_PART_TOL * 100:.0f} cm): it is in the part's frame, so give it on or inside the part",
                    field=field,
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
        comp_adr = np.array([model.jnt_qposadr[model.joint(COMPLEMENT_PREFIX + n).id] for n in self.complement.joint_names])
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
