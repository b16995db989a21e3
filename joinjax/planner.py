"""`JoinPlanner`: the three JOIN phases behind compiled calls with fixed shape buckets.

    planner = JoinPlanner(PlannerConfig())
    plan = planner.plan(observation, obstacles=..., close_view=..., annotator=...)

1. Phase 1 (plan): the annotator (Gemini Robotics-ER on a robot, the scene oracle in
   simulation, recorded replies in tests) reads the wide view; the target pixel becomes
   p_world_target by a robust depth deprojection; the camera-frame directions become world ones.
2. Phase 2 (drive): `joinjax.base_pose` on the SE(2) grid, one jitted call.
3. Phase 3 (grasp): ``close_view(q_look)`` returns the close-range observation at the Phase-2
   pose, where ``q_look`` is the reach configuration with the arm stowed (`RobotSpec.stow`)
   and the head aimed at p* (the robot drives there and looks; in simulation the scene renders
   it: a view with the gripper already at the target would see the gripper); the annotator
   is asked again with the first description; p3*, the directions and the point cloud go to the
   complement base frame; `joinjax.grasp` ranks N x M candidates, one jitted call.

Shape buckets (documented, fixed per config): the obstacle set is padded to
``(n_boxes, n_capsules)``; the close-range cloud is cropped around p3* and padded / subsampled
to ``grasp.point_bucket``; grid and candidate counts follow the config. A new scene of the same
buckets never recompiles (``compile_count`` counts the compilations).

The pair of robots is data: ``JoinPlanner(config, anchor=..., complement=...)`` takes any
registered anchor arm and mobile complement (`joinjax.robots.role_robots`; the paper's
Kinova Gen3 and Stretch 3 by default), and every robot fact the phases use comes from their
`joinjax.robots.spec.RobotSpec`.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import jax
import numpy as np

from joinjax import camera, geometry
from joinjax import free_space as fs
from joinjax import planner_checks as entry
from joinjax.base_pose import BODY_GROUPS, BasePoseConfig, BasePosePlanner, BasePoseResult, footprint_sweep, make_problem
from joinjax.collision import CollisionWorld
from joinjax.config_checks import ConfigError, check_planner_config, check_weights, checked_settings
from joinjax.grasp import GraspConfig, GraspResult, even_stride
from joinjax.plan import Plan
from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT, REGISTRY, Robot, check_role, load_robot
from joinjax.settings import from_mapping


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the planner needs; the phases' own configs plus the shape buckets.

    Each field is defined here once, with its ``#:`` comment; ``planner=default`` of the Hydra
    configs is these defaults (`joinjax._hydra.register_configs`), and `from_dict` builds one
    from plain data (`joinjax.settings.from_mapping`). Every key is optional; unknown keys are
    errors naming them.
    """

    #: Phase 2 (`joinjax.base_pose.BasePoseConfig`)
    base_pose: BasePoseConfig = field(default_factory=BasePoseConfig)
    #: Phase 3 (`joinjax.grasp.GraspConfig`)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    #: the floor map of Phase 2's ``drive`` filter (`joinjax.free_space.FreeSpaceConfig`)
    free_space: fs.FreeSpaceConfig = field(default_factory=fs.FreeSpaceConfig)
    #: obstacle bucket of the whole world (line of sight): worlds are padded to this many boxes
    #: and ``n_capsules`` capsules, so scenes share one compiled planner; a larger world is an
    #: error that names these fields
    n_boxes: int = 96
    #: capsules of the whole world's obstacle bucket (see ``n_boxes``)
    n_capsules: int = 32
    #: the same bucket for the `joinjax.base_pose.BODY_GROUPS` part of the world, the obstacles
    #: the robot body is checked against (footprint and arm checks): boxes ...
    n_body_boxes: int = 32
    #: ... and capsules
    n_body_capsules: int = 24
    #: pixels: the (odd) median window of the target-pixel deprojection
    depth_window: int = 7
    #: m: the anchor gripper's TCP beyond pinch_site (Robotiq 2F-85 on the Gen3), for an anchor
    #: whose spec takes a ``tool_offset`` option (`joinjax.robots.kinova_gen3`; other anchors
    #: ignore it)
    tool_offset: float = 0.120

    def __post_init__(self):
        # every range checked here, naming the field (`joinjax.config_checks`); weights that
        # do not sum to 1 are normalised with a logged note
        weights = check_planner_config(self)
        if tuple(weights) != tuple(self.base_pose.weights):
            object.__setattr__(self, "base_pose", replace(self.base_pose, weights=weights))

    @staticmethod
    @checked_settings  # ranges and types checked, every error a ConfigError naming the field
    def from_dict(d: dict | None) -> "PlannerConfig":
        """From a plain (e.g. Hydra) dictionary of any subset of the fields, nested groups as
        dictionaries, lists for tuples (`joinjax.settings.from_mapping`); unknown keys are a
        `ConfigError` naming them. ``PlannerConfig.from_dict(c.to_dict()) == c``."""
        return from_mapping(PlannerConfig, d, "planner")

    def to_dict(self) -> dict:
        """Every field as plain data (nested dictionaries; tuples kept as tuples)."""
        return asdict(self)


@dataclass(frozen=True)
class DriveResult:
    """Phases 1 and 2: what the complement needs to drive, and what Phase 3 starts from."""

    annotation: object  # joinjax.vlm.Annotation of the wide view
    p_world_target: np.ndarray
    d_world_linear: np.ndarray | None
    d_world_angular: np.ndarray | None
    base: BasePoseResult
    base_pose_world: np.ndarray  # [3]
    q_view: np.ndarray  # [nq] reach configuration, head aimed at p*
    timings: dict[str, float]
    free_space: fs.FreeSpace | None = None  # the drivable map of the drive filter (host arrays)
    obstacles: CollisionWorld | None = None  # the body obstacles (padded), for Phase 3's base checks
    world: CollisionWorld | None = None  # everything known (padded, objects too), for Phase 3's arm check
    complement: Robot | None = None  # whose configurations these are (its spec's stow)

    @property
    def q_look(self) -> np.ndarray:
        """Where the close-range view is taken: ``q_view`` with the arm stowed (`RobotSpec.stow`)."""
        if self.complement is None:
            raise ValueError("DriveResult.complement is not set: no robot to stow the arm of")
        return self.complement.spec.stowed(self.q_view, self.complement.joint_names)

    def ranked(self, rank: int) -> "DriveResult | None":
        """The same Phase-2 result with its ``rank``-th best feasible candidate as the choice
        (rank 0: the argmax); None when fewer candidates are feasible. What a planner (or an
        operator) falls back to when Phase 3 finds no grasp at the best pose."""
        score = np.asarray(self.base.score)
        order = np.argsort(-score, kind="stable")
        order = order[np.isfinite(score[order])]
        if rank >= len(order):
            return None
        i = int(order[rank])
        base = replace(self.base, best=np.asarray(i))
        return replace(self, base=base, base_pose_world=np.asarray(base.candidates[i], np.float64),
                       q_view=np.asarray(base.q_reach[i], np.float64))  # fmt: skip


class JoinPlanner:
    """The JOIN planner. Build once (it compiles on first use, or in `warmup`), call `plan`."""

    def __init__(self, config: PlannerConfig | None = None, *, anchor: str = DEFAULT_ANCHOR,
                 complement: str = DEFAULT_COMPLEMENT):  # fmt: skip
        if config is not None and not isinstance(config, PlannerConfig):
            raise ConfigError(f"expected a PlannerConfig, got {type(config).__name__}; build one from settings with "
                              "PlannerConfig.from_dict(settings) (None: the defaults)", field="planner")  # fmt: skip
        self.config = config if config is not None else PlannerConfig()
        self.complement = load_robot(check_role(complement, "complement"))
        anchor_options = {"tool_offset": self.config.tool_offset} if "tool_offset" in REGISTRY[check_role(anchor, "anchor")].options else {}
        self.anchor = load_robot(anchor, **anchor_options)
        self.phase2 = BasePosePlanner(self.complement, self.config.base_pose)
        self.phase3 = entry.grasp_planner(self.complement, self.config.grasp)
        # the anchor's TCP: its chain evaluated by numpy in float64 on the host (robots.chain), once per
        # plan, whatever the anchor's default backend (the chain is the one that runs without tracing)
        self._anchor_tcp = self.anchor.chain(self.anchor.tool_frame)
        self.sweep = footprint_sweep(self.complement)  # what the base sweeps turning in place
        self._free_cache: tuple | None = None

    @property
    def compile_count(self) -> int:
        """Compilations of the jitted phases so far (stays constant across same-bucket scenes)."""
        return self.phase2._solve._cache_size() + self.phase3._solve._cache_size()

    def warmup(self) -> "JoinPlanner":
        """Compile both phases now (robot scripts call this at start-up) on dummy inputs of the
        configured buckets; with the persistent compilation cache a later start loads them."""
        c = self.config
        problem = make_problem([1.0, 0.0, 0.8], [1.2, 0.2, 0.8], np.eye(4), CollisionWorld.empty(), self.complement.home,
                               buckets=((c.n_boxes, c.n_capsules), (c.n_body_boxes, c.n_body_capsules)),
                               free_space=fs.unrestricted(c.free_space.size))  # fmt: skip
        jax.block_until_ready(self.phase2.solve(problem))
        grasp = self.phase3.make_problem([0.0, -0.6, 0.8], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], np.zeros((0, 3)),
                                         betas=(0.5, 0.5), q_nominal=self.complement.home, obstacles=problem.obstacles,
                                         world=problem.world)  # fmt: skip
        jax.block_until_ready(self.phase3.solve(grasp))
        return self

    # ------------------------------------------------------------------ phase 1 helpers
    def locate(self, obs, annotation):
        """(p_world_target, d_world_linear, d_world_angular) of an annotation of ``obs``.

        Raises `AnnotationError` when the annotation was made for an image of another size
        (its pixels would point elsewhere)."""
        from joinjax.vlm.errors import AnnotationError
        from joinjax.vlm.schema import Annotation

        if not isinstance(annotation, Annotation):
            raise AnnotationError("annotation", "a joinjax.vlm.Annotation from the annotator's annotate(rgb, task)",
                                  type(annotation).__name__)  # fmt: skip
        size = annotation.image_size
        if tuple(size) != tuple(obs.image_size):
            raise AnnotationError("image_size", f"the observation's image size {tuple(obs.image_size)} (width, height)",
                                  tuple(size), detail="the annotation was made for another image")  # fmt: skip
        p_cam = camera.deproject_pixel(obs.depth, annotation.uv, obs.intrinsics, window=self.config.depth_window)
        p_world = np.asarray(camera.transform_points(obs.T_world_cam, np.asarray(p_cam)), dtype=np.float64)
        R = obs.T_world_cam[:3, :3]
        d_lin = None if annotation.d_cam_linear is None else R @ annotation.d_cam_linear_array()
        d_ang = None if annotation.d_cam_angular is None else R @ annotation.d_cam_angular_array()
        return p_world, d_lin, d_ang

    def anchor_tool_point(self, obs) -> np.ndarray:
        """World position of the anchor's TCP from its joint state (FK at the mount)."""
        entry.check_q("anchor", self.anchor, obs.q_anchor)
        p_anchor_tcp, _ = self._anchor_tcp.fk(np.asarray(obs.q_anchor, np.float64))
        return obs.T_world_anchor_base[:3, :3] @ p_anchor_tcp + obs.T_world_anchor_base[:3, 3]

    def free_space(self, obstacles: CollisionWorld, start_xy, p_world_target) -> fs.FreeSpace:
        """The drivable map for the body obstacles of ``obstacles`` from ``start_xy`` (cached: the
        same obstacles and start reuse it while it covers the candidate grid around the target)."""
        body = obstacles.select(*BODY_GROUPS)
        key = (hash(tuple(np.asarray(a).tobytes() for a in jax.tree.leaves(body))), np.asarray(start_xy, np.float64).tobytes())
        ext = self.config.base_pose.extent
        if self._free_cache is not None and self._free_cache[0] == key and fs.covers(self._free_cache[1], p_world_target[:2], ext):
            return self._free_cache[1]
        free = fs.build_free_space(body, self.sweep, start_xy, self.config.free_space, region_xy=p_world_target[:2], extent=ext)
        self._free_cache = (key, free)
        return free

    def check_observation(self, obs, field: str = "obs") -> None:
        """`ShapeError` unless ``obs`` holds a configuration of each of this planner's robots;
        `InputError` naming ``field`` (``obs``, ``close_view``) unless it is an `Observation`."""
        entry.check_observation(obs, self.anchor, self.complement, field)

    # ------------------------------------------------------------------ phases
    def drive(self, obs, *, obstacles: CollisionWorld, annotator, weights=None,
              free_space: fs.FreeSpace | None = None) -> DriveResult:  # fmt: skip
        """Phases 1 and 2 on the wide view ``obs``. The ``drive`` filter's map is built from
        ``obstacles`` and the complement's base position in ``obs`` unless ``free_space`` is given."""
        if weights is not None:
            check_weights(weights)
        self.check_observation(obs)
        entry.check_annotator(annotator)
        entry.check_obstacles(obstacles)
        t0 = time.perf_counter()
        annotation = annotator.annotate(obs.rgb, obs.task)
        p_world_target, d_lin, d_ang = self.locate(obs, annotation)
        t1 = time.perf_counter()
        c = self.config
        if free_space is None:
            free_space = self.free_space(obstacles, np.asarray(obs.q_complement)[list(self.complement.base_idx[:2])], p_world_target)
        problem = make_problem(
            p_world_target, self.anchor_tool_point(obs), obs.T_world_anchor_base, obstacles, obs.q_complement,
            weights=c.base_pose.weights if weights is None else weights,
            buckets=((c.n_boxes, c.n_capsules), (c.n_body_boxes, c.n_body_capsules)), camera=obs.intrinsics,
            free_space=free_space,
        )  # fmt: skip
        base = jax.device_get(self.phase2.plan(problem))
        t2 = time.perf_counter()
        return DriveResult(
            annotation=annotation, p_world_target=p_world_target, d_world_linear=d_lin, d_world_angular=d_ang,
            base=base, base_pose_world=np.asarray(base.best_pose, np.float64), q_view=np.asarray(base.best_q, np.float64),
            timings={"phase1": t1 - t0, "phase2": t2 - t1}, free_space=free_space, obstacles=problem.obstacles,
            world=problem.world,
            complement=self.complement,
        )  # fmt: skip

    def grasp(self, close_obs, drive: DriveResult, *, annotator, task_motion=None) -> Plan:
        """Phase 3 on the close-range view taken at the Phase-2 pose. ``task_motion`` (a
        `joinjax.task_motion.TaskMotion`, world frame) feeds the rollout filter when
        ``grasp.rollout`` is on; None: the default motion of the annotation's motion type and
        directions (`TaskMotion.from_annotation`)."""
        self.check_observation(close_obs, "close_view")  # the same checks as the wide view's
        entry.check_annotator(annotator)
        t0 = time.perf_counter()
        ann = drive.annotation
        refined = annotator.annotate(close_obs.rgb, close_obs.task, refine_description=ann.target_description)
        p_world_refined, _, _ = self.locate(close_obs, refined)
        # the base frame where the robot actually is for the close view (odometry on a robot;
        # the Phase-2 pose in simulation)
        base_pose = np.asarray(np.asarray(close_obs.q_complement)[list(self.complement.base_idx)], np.float64)
        T_world_base = planar_base_transform(base_pose)
        R_wb, t_wb = T_world_base[:3, :3], T_world_base[:3, 3]
        p_base_target = R_wb.T @ (p_world_refined - t_wb)
        to_base = lambda d: None if d is None else R_wb.T @ d  # noqa: E731
        points_base = (cloud_world(close_obs, near=(p_world_refined, self.phase3.crop_radius),
                                   max_points=self.phase3.cfg.point_bucket) - t_wb) @ R_wb
        t1 = time.perf_counter()
        motion_type = str(ann.motion_type.value if hasattr(ann.motion_type, "value") else ann.motion_type)
        M_base, main = self._task_waypoints(task_motion, motion_type, drive, p_world_refined, T_world_base)
        problem = self.phase3.make_problem(
            p_base_target, to_base(drive.d_world_linear), to_base(drive.d_world_angular), points_base,
            motion_type=motion_type, base_pose=base_pose, q_nominal=drive.q_view, obstacles=drive.obstacles,
            world=drive.world,
            task_motion=M_base, task_main=main,
        )  # fmt: skip
        result = jax.device_get(self.phase3.plan(problem))
        t2 = time.perf_counter()
        return self._assemble(close_obs, drive, refined, p_world_refined, result, T_world_base,
                              {**drive.timings, "phase3_annotate": t1 - t0, "phase3": t2 - t1})  # fmt: skip

    def _task_waypoints(self, task_motion, motion_type, drive: DriveResult, p_world_grasp, T_world_base):
        """The rollout's K waypoint motions in the base frame (M_B = T_BW M_W T_WB) and the main mask;
        (None, None) when the rollout is off."""
        if not self.config.grasp.rollout:
            return None, None
        from joinjax.task_motion import TaskMotion

        if task_motion is None:
            task_motion = TaskMotion.from_annotation(motion_type, drive.d_world_linear, drive.d_world_angular)
        g = self.config.grasp
        rollout = task_motion.for_rollout(g.rollout_regrasp_span)
        if len(rollout.segments) > g.rollout_steps:  # every segment gets at least one waypoint
            raise ConfigError(f"the task motion has {len(rollout.segments)} segments, more than the rollout's {g.rollout_steps} "
                              f"waypoints; set planner.grasp.rollout_steps >= {len(rollout.segments)}",
                              field="planner.grasp.rollout_steps")  # fmt: skip
        M_world, main = rollout.world_motions(g.rollout_steps, np.asarray(p_world_grasp, np.float64))
        T_base_world = np.linalg.inv(T_world_base)
        return T_base_world @ np.asarray(M_world, np.float64) @ T_world_base, np.asarray(main, bool)

    def plan(self, obs, *, obstacles: CollisionWorld, close_view: Callable[[np.ndarray], object], annotator,
             weights=None, free_space: fs.FreeSpace | None = None, task_motion=None, base_fallbacks: int = 0) -> Plan:  # fmt: skip
        """All three phases: ``close_view(q)`` must return the Observation at configuration ``q``
        (`DriveResult.q_look`: drive there, stow the arm and look on a robot; render in simulation).
        ``base_fallbacks``: when Phase 3 finds no grasp, try up to this many next-best Phase-2
        poses (`DriveResult.ranked`) before raising `NoFeasibleGrasp` (0: the paper's JOIN)."""
        from joinjax.grasp import NoFeasibleGrasp

        if not isinstance(base_fallbacks, (int, np.integer)) or isinstance(base_fallbacks, bool) or base_fallbacks < 0:
            raise ConfigError(f"expected an integer >= 0 (next-best Phase-2 poses to try; 0: the paper's JOIN), got "
                              f"{base_fallbacks!r:.40}", field="base_fallbacks")  # fmt: skip
        entry.check_close_view(close_view)
        first = self.drive(obs, obstacles=obstacles, annotator=annotator, weights=weights, free_space=free_space)
        last = None
        for rank in range(base_fallbacks + 1):
            drive = first.ranked(rank)
            if drive is None:
                break
            t0 = time.perf_counter()
            close = close_view(drive.q_look)
            drive = replace(drive, timings={**drive.timings, "close_view": time.perf_counter() - t0})
            try:
                plan = self.grasp(close, drive, annotator=annotator, task_motion=task_motion)
            except NoFeasibleGrasp as err:
                last = err
                continue
            plan.extras["base_rank"] = rank
            return plan
        raise last

    def _assemble(self, close_obs, drive: DriveResult, refined, p_world_refined, g: GraspResult, T_world_base,
                  timings) -> Plan:  # fmt: skip
        b, k = drive.base, int(g.best)
        i = int(b.best)
        T_base_grasp = np.asarray(g.T_base_grasp[k], np.float64)
        ann = drive.annotation
        scores = {
            "S": float(b.score[i]), "S_d": float(b.s_d[i]), "S_oee": float(b.s_oee[i]), "S_obase": float(b.s_obase[i]),
            "w_dir_v": float(g.w_dir_v[k]), "w_dir_w": float(g.w_dir_w[k]), "w_cmb": float(g.w_cmb[k]),
            "sigma": float(g.sigma[k]), "w_task": float(g.w_task[k]),
            "rollout_completion": float(g.rollout_completion[k]), "rollout_base_travel": float(g.rollout_base_travel[k]),
        }  # fmt: skip
        timings = {**timings, "total": sum(timings.values())}
        return Plan(
            task=close_obs.task, mode=_value(ann.mode), motion_type=_value(ann.motion_type),
            target_description=ann.target_description, p_world_target=drive.p_world_target,
            p_world_target_refined=p_world_refined, d_world_linear=drive.d_world_linear,
            d_world_angular=drive.d_world_angular, base_pose_world=drive.base_pose_world, q_view=drive.q_view,
            T_world_grasp=T_world_base @ T_base_grasp, T_base_grasp=T_base_grasp,
            q_grasp=np.asarray(g.q_star[k], np.float64),
            approach_world=T_world_base[:3, :3] @ np.asarray(g.approach[k], np.float64), scores=scores,
            counts={"phase2": b.counts(), "phase3": g.counts()}, timings=timings,
            joint_names=self.complement.joint_names,
            extras={"base": b, "grasp": g, "annotation": ann, "refined_annotation": refined, "free_space": drive.free_space},
        )  # fmt: skip


def _value(x) -> str:
    return str(getattr(x, "value", x))


#: `geometry.T_world_base_from_pose` compiled (one program in float64; eager, its dozen ops cost
#: more host time per plan than the cloud crop)
_T_world_base = jax.jit(geometry.T_world_base_from_pose)


def planar_base_transform(pose) -> np.ndarray:
    """T_world_base of a planar pose (x, y, theta), float64 numpy (`geometry.T_world_base_from_pose`)."""
    with jax.enable_x64(True):
        return np.asarray(_T_world_base(np.asarray(pose, np.float64)), np.float64)


#: the name before any mobile complement's base was planar (kept for its callers)
stretch_base_transform = planar_base_transform


#: depths beyond this (m) are left out of the Phase-3 cloud (a D435 sees up to about 10 m;
#: farther values are sensor outliers that would only fill the point bucket)
MAX_CLOUD_DEPTH = 10.0


def _near_window(obs, p_world, radius: float, slack: float = 1e-6):
    """(rows, cols, p*_cam) of `cloud_world`'s ``near`` test: the slices of the image whose ray slopes
    can reach the ball (the whole frame when the ball does not lie in front of the camera) and p*
    in the camera frame (``slack``: m / ray slope of room for the rounding of p*'s camera
    coordinates)."""
    T = np.asarray(obs.T_world_cam, np.float64)
    x_s, y_s, z_s = (np.asarray(p_world, np.float64) - T[:3, 3]) @ T[:3, :3]  # p* in the camera frame
    H, W = obs.depth.shape
    window = [slice(0, H), slice(0, W)]
    if z_s - radius > slack:  # the ball lies in front of the camera: its rays fill a window of slopes
        K = obs.intrinsics
        zs = (z_s - radius, z_s + radius)
        for axis, c_s, f, c in ((1, x_s, K.fx, K.cx), (0, y_s, K.fy, K.cy)):
            slopes = [(c_s + sgn * radius) / z for sgn in (-1.0, 1.0) for z in zs]
            pix = (np.arange((H, W)[axis], dtype=np.float64) - c) / f
            inside = np.flatnonzero((pix >= min(slopes) - slack) & (pix <= max(slopes) + slack))  # one interval
            window[axis] = slice(int(inside[0]), int(inside[-1]) + 1) if len(inside) else slice(0, 0)
    return window[0], window[1], np.array([x_s, y_s, z_s])


def _in_ball(depth, rows: slice, cols: slice, intrinsics, p_cam, radius: float) -> np.ndarray:
    """[h, w] mask of the window's pixels whose deprojected point lies within ``radius`` of
    ``p_cam`` (camera frame): |p_cam(u, v) - p*|^2 <= r^2 with p_cam(u, v) = z ((u - cx) / fx,
    (v - cy) / fy, 1), evaluated per row and column before any point is made (NaN depths: False)."""
    K = intrinsics
    x_s, y_s, z_s = (float(c) for c in p_cam)
    a = (np.arange(cols.start, cols.stop, dtype=np.float64) - K.cx) / K.fx  # x / z of each column
    b = (np.arange(rows.start, rows.stop, dtype=np.float64) - K.cy) / K.fy  # y / z of each row
    with np.errstate(invalid="ignore"):  # in place: two [h, w] buffers (each new one is page faults)
        d2 = depth - z_s
        d2 *= d2
        t = depth * b[:, None]
        t -= y_s
        t *= t
        d2 += t
        np.multiply(depth, a[None, :], out=t)
        t -= x_s
        t *= t
        d2 += t
        return d2 <= radius * radius


def cloud_world(obs, near: tuple[np.ndarray, float] | None = None, max_points: int | None = None) -> np.ndarray:
    """World-frame points [P, 3] of every valid depth pixel of ``obs`` (finite, in (0, MAX_CLOUD_DEPTH] m),
    in pixel order.

    ``near = (p_world, radius)`` keeps only pixels whose point lies within ``radius`` of
    p_world (camera coordinates p* = (x*, y*, z*), r = radius). When z* > r, a window of rows and
    columns is cut out first: the pixel's ray slope (u - cx) / fx within the extremes of x / z over
    x in [x* - r, x* + r], z in [z* - r, z* + r] (likewise v). In that window the distance is
    tested per pixel from its depth and its row's and column's slopes (`_in_ball`), before any
    point is made, so only the ball's points are deprojected and transformed. Both tests keep
    1e-6 m of slack: a superset of the ball, for a caller that crops to it exactly in its own frame.

    ``max_points``: when more pixels pass, only the even-stride subsample of `grasp.pad_points`
    over them (`grasp.even_stride`, pixel order) is made. With ``near``, the per-pixel test then
    has no slack (the camera frame's distances are any rigid frame's up to rounding), so the
    points are those ``pad_points(cloud_world(obs), max_points, p_world, radius)`` keeps (up to
    points on the sphere within rounding, or within `camera.RIGID_TOL` of a camera pose that is
    not exactly rigid): Phase 3 asks for its point bucket this way, and deprojects and transforms
    ~4k of the ~40k points a close view holds in the gripper's reach.
    """
    if max_points is not None and (isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 1):
        raise ValueError(f"cloud_world: max_points must be an integer >= 1 (None: every point), got {max_points!r:.40}")
    rows, cols = slice(0, obs.depth.shape[0]), slice(0, obs.depth.shape[1])
    if near is not None:
        slack = 1e-6
        rows, cols, p_s = _near_window(obs, near[0], float(near[1]), slack)
    depth = obs.depth[rows, cols].astype(np.float64)
    with np.errstate(invalid="ignore"):
        ok = (depth > 0) & (depth <= MAX_CLOUD_DEPTH)  # False for NaN and +-inf
    if near is not None:
        ok &= _in_ball(depth, rows, cols, obs.intrinsics, p_s, float(near[1]) + (0.0 if max_points is not None else slack))
    idx = np.flatnonzero(ok)  # row-major: pixel order
    if max_points is not None and len(idx) > max_points:
        idx = idx[even_stride(len(idx), int(max_points))]
    v, u = np.divmod(idx, depth.shape[1])
    uv = np.stack([u + cols.start, v + rows.start], axis=-1).astype(np.float64)
    p_cam = np.asarray(camera.deproject(uv, depth.reshape(-1)[idx], obs.intrinsics), np.float64)
    return p_cam @ obs.T_world_cam[:3, :3].T + obs.T_world_cam[:3, 3]


def plan_scene(world, planner: JoinPlanner | None = None, annotator=None, weights=None, task_motion=None,
               base_fallbacks: int = 0) -> Plan:  # fmt: skip
    """Plan a simulated scene (`joinjax.scene.World`) end to end with its oracle by default; with
    the rollout on, the scene's declared task motion unless ``task_motion`` is given."""
    from joinjax.scene import OracleAnnotator

    planner = planner or JoinPlanner(anchor=world.anchor.name, complement=world.complement.name)
    if (planner.anchor.name, planner.complement.name) != (world.anchor.name, world.complement.name):
        raise ValueError(f"plan_scene: the planner's robots (anchor {planner.anchor.name}, complement "
                         f"{planner.complement.name}) are not the scene's (anchor {world.anchor.name}, complement "
                         f"{world.complement.name}); build both with the same robots.anchor / robots.complement")  # fmt: skip
    annotator = annotator or OracleAnnotator(world)
    if task_motion is None and planner.config.grasp.rollout:
        from joinjax.scene import resolve_task_motion

        task_motion = resolve_task_motion(world, world.truth.p_world_target)
    return planner.plan(world.observe(), obstacles=world.collision_world(include_target=True),
                        close_view=world.observe, annotator=annotator, weights=weights, task_motion=task_motion,
                        base_fallbacks=base_fallbacks)  # fmt: skip

