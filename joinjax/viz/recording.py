"""`log_plan`: a JOIN plan, its world and the executed motion as one rerun recording (entity paths:
`joinjax.viz`)."""

from __future__ import annotations

import math
import os
import uuid
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from joinjax.errors import JoinError, ShapeError
from joinjax.robots import stretch3
from joinjax.viz.blueprint import blueprint
from joinjax.viz.colours import _PHASE2_COLOURS, _PHASE3_COLOURS, _annotation_context, _rgba8, _viridis
from joinjax.viz.meshes import _geom_mesh, _mesh3d
from joinjax.viz.urdf import _stretch_urdf

#: the fixed entity paths `log_plan` writes (per-link / per-object paths come on top of them)
ENTITY_PATHS = (
    "world/scene/table",
    "world/scene/wheelchair",
    "world/scene/user",
    "world/camera/head",
    "world/camera/head/rgb",
    "world/camera/head/depth",
    "world/camera/head/target",
    "world/camera/cloud",
    "world/phase1/target",
    "world/phase1/anchor_tool",
    "world/phase2/candidates/score",
    "world/phase2/candidates/filter",
    "world/phase2/best",
    "world/phase2/drivable",
    "world/phase3/target",
    "world/phase3/candidates/w_task",
    "world/phase3/candidates/filter",
    "world/phase3/grasp",
    "plan/summary",
    "plan/phase",
)

TIMELINE = "step"
STEP_PHASE1, STEP_PHASE2, STEP_PHASE3, STEP_EXECUTED = 0, 1, 2, 3

_Z_GRID = 0.01  # m, height of the Phase-2 candidate markers above the floor
_APPROACH_LENGTH = 0.12  # m, Phase-3 approach arrows
_ARROW_LENGTH = 0.25  # m, Phase-1 direction arrows



class VizError(JoinError, OSError):
    """The recording cannot be written (or the viewer cannot be started); says where and why."""



# ---------------------------------------------------------------------------- public entry
def log_plan(
    plan,
    world,
    *,
    recording=None,
    path: str | os.PathLike | None = None,
    spawn: bool = False,
    executed: Sequence[np.ndarray] | None = None,
    cloud_stride: int = 2,
    send_blueprint: bool = True,
):
    """Log ``plan`` (a `joinjax.plan.Plan` with its ``extras``) of ``world`` to rerun.

    Args:
        plan: from `joinjax.planner.plan_scene` / `JoinPlanner.plan` (``extras`` must hold
            "base", "grasp", "annotation" and "refined_annotation").
        world: the `joinjax.scene.World` it was planned in.
        recording: a ``rerun.RecordingStream`` to log into, with the caller's sinks; if given,
            ``path`` and ``spawn`` must be left out.
        path: write a recording file (``.rrd``) there, atomically: it is written next to
            ``path`` under a temporary name and renamed at the end, so a failure leaves no file.
        spawn: open a rerun viewer and stream to it (with ``path``: both).
        executed: complement configurations [10] of the executed motion, steps 3, 4, ...
        cloud_stride: log every n-th pixel (in u and v) of the head views as world points.
        send_blueprint: also send `blueprint` (the views' layout) into the recording.

    Returns:
        The ``rerun.RecordingStream`` logged into (disconnected when ``path`` or ``spawn`` made it).

    Raises:
        ValueError: ``recording`` together with ``path`` / ``spawn``; a ``path`` not ending in
            ``.rrd``; missing ``plan.extras``.
        ShapeError: an ``executed`` configuration that is not a finite [10] vector.
        VizError: the folder of ``path`` cannot be created or written, or the viewer does not start.
    """
    import rerun as rr

    missing = [k for k in ("base", "grasp", "annotation", "refined_annotation") if k not in plan.extras]
    if missing:
        raise ValueError(f"log_plan needs the plan's extras {missing} (a Plan from JoinPlanner.plan has them)")
    steps = _check_executed(executed, world.complement.nq)
    if int(cloud_stride) < 1:
        raise ValueError(f"cloud_stride must be >= 1; got {cloud_stride}")
    if recording is not None and (path is not None or spawn):
        raise ValueError("log_plan: pass either recording (with your own sinks) or path / spawn, not both")
    out = tmp = None
    if path is not None:
        out = Path(path)
        if out.suffix != ".rrd":
            raise ValueError(f"log_plan: path must name a .rrd file; got {str(out)!r}")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise VizError(f"cannot write the recording {str(out)!r}: its folder cannot be created ({err})") from err
        if not os.access(out.parent, os.W_OK):
            raise VizError(f"cannot write the recording {str(out)!r}: its folder is not writable")
        tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:8]}.part")

    rec = recording
    if rec is None:
        rec = rr.RecordingStream("joinjax", recording_id=uuid.uuid4())
        try:
            if spawn:
                rec.spawn(connect=tmp is None)
                if tmp is not None:
                    rec.set_sinks(rr.GrpcSink(), rr.FileSink(str(tmp)))
            elif tmp is not None:
                rec.save(tmp)
        except Exception as err:  # noqa: BLE001 - the SDK raises plain exceptions
            _discard(rec, tmp)
            what = "start the rerun viewer" if spawn else f"open {str(tmp)!r}"
            raise VizError(f"log_plan: cannot {what}: {err}") from err
        rec.send_recording_name(f"{world.name} seed {world.seed}")
    try:
        if send_blueprint:
            rec.send_blueprint(blueprint(plan))
        _Logger(rr, rec, plan, world, int(cloud_stride)).log_all(steps)
        if recording is None:
            rec.flush()
            rec.disconnect()
    except BaseException:
        if recording is None:
            _discard(rec, tmp)
        raise
    if tmp is not None:
        if not tmp.is_file():
            raise VizError(f"log_plan: rerun wrote no file at {str(tmp)!r} (for {str(out)!r})")
        os.replace(tmp, out)
    return rec



def _discard(rec, tmp: Path | None) -> None:
    try:
        rec.disconnect()
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)


def _check_executed(executed, nq: int) -> list[np.ndarray]:
    if executed is None:
        return []
    out = []
    for i, q in enumerate(executed):
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (nq,) or not np.all(np.isfinite(q)):
            raise ShapeError(f"executed[{i}] must be a finite complement configuration of shape ({nq},); "
                             f"got shape {q.shape}")  # fmt: skip
        out.append(q)
    return out


# ---------------------------------------------------------------------------- the logger
class _Logger:
    def __init__(self, rr, rec, plan, world, cloud_stride: int):
        self.rr, self.rec, self.plan, self.world, self.stride = rr, rec, plan, world, cloud_stride
        self.stretch = _stretch_urdf()

    def log(self, entity: str, *archetypes, static: bool = False) -> None:
        self.rec.log(entity, *archetypes, static=static)

    def at(self, step: int) -> None:
        self.rec.set_time(TIMELINE, sequence=int(step))

    def log_all(self, executed: list[np.ndarray]) -> None:
        from joinjax.planner import stretch_base_transform

        rr, plan = self.rr, self.plan
        self.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        summary = rr.TextDocument(self.summary_markdown(), media_type=rr.MediaType.MARKDOWN)
        self.log("plan/summary", summary, static=True)
        self.log_scene()
        self.log_anchor_static()
        self.log_complement_static()

        self.at(STEP_PHASE1)
        self.phase_text("Step 0: the scene and Phase 1 (wide head view at the summon pose).")
        self.log_anchor_pose()
        self.log_complement(self.world.q_complement)
        wide = self.world.render(self.world.q_complement)
        self.log_view(wide, plan.extras["annotation"])
        self.log_phase1()

        self.at(STEP_PHASE2)
        x, y, th = plan.base_pose_world
        self.phase_text(f"Step 1: Phase 2: drive to x={x:+.3f} m, y={y:+.3f} m, theta={math.degrees(th):+.1f} deg "
                        "(Stretch at q_view; close-range view).")  # fmt: skip
        self.log_complement(plan.q_view)
        close = self.world.render(stretch3.stowed(plan.q_view))  # where the planner looked
        self.log_view(close, None)
        self.log_phase2(stretch_base_transform)

        self.at(STEP_PHASE3)
        self.phase_text(f"Step 2: Phase 3: grasp with w_task={plan.scores.get('w_task', float('nan')):.4f} "
                        "(Stretch at q*).")  # fmt: skip
        self.log_complement(plan.q_grasp)
        self.log_target_pixel(plan.extras["refined_annotation"])
        self.log_phase3(stretch_base_transform)

        for k, q in enumerate(executed):
            self.at(STEP_EXECUTED + k)
            self.phase_text(f"Step {STEP_EXECUTED + k}: executed motion, frame {k + 1} of {len(executed)}.")
            self.log_complement(q)

    # ------------------------------------------------------------------ text
    def phase_text(self, text: str) -> None:
        self.log("plan/phase", self.rr.TextDocument(text))

    def summary_markdown(self) -> str:
        w = self.world
        return f"# JOIN plan: scene `{w.name}`, seed {w.seed}\n\n```\n{self.plan.summary()}\n```\n"

    # ------------------------------------------------------------------ scene
    def log_scene(self) -> None:
        """Every non-robot geom as a trimesh mesh in world coordinates, one entity per label."""
        w, m = self.world, self.world.model
        d = w.set_state(mujoco.MjData(m))
        groups: dict[str, list[tuple[object, np.ndarray]]] = {}
        for gid, label in enumerate(w.geom_labels):
            if label in ("anchor", "complement"):
                continue
            mesh = _geom_mesh(m, gid, floor_size=getattr(w.scene.room, "floor_size", None))
            if mesh is None:
                continue
            T = np.eye(4)
            T[:3, :3] = d.geom_xmat[gid].reshape(3, 3)
            T[:3, 3] = d.geom_xpos[gid]
            mesh.apply_transform(T)
            groups.setdefault(_scene_entity(label, w.objects), []).append((mesh, m.geom_rgba[gid].copy()))
        for entity, parts in groups.items():
            self.log(entity, _mesh3d(self.rr, parts), static=True)

    # ------------------------------------------------------------------ anchor (Gen3 primitives)
    def log_anchor_static(self) -> None:
        rr, m = self.rr, self.world.model
        by_body: dict[int, list[int]] = {}
        for gid, label in enumerate(self.world.geom_labels):
            if label == "anchor":
                by_body.setdefault(int(m.geom_bodyid[gid]), []).append(gid)
        self._anchor_bodies = sorted(by_body)
        for bid, gids in by_body.items():
            entity = f"world/anchor/{_short(m.body(bid).name)}"
            caps = [g for g in gids if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
            if caps:
                half = np.array([m.geom_size[g][1] for g in caps])
                R = Rotation.from_quat(m.geom_quat[caps], scalar_first=True).as_matrix()
                self.log(f"{entity}/capsules", rr.Capsules3D(
                    lengths=2 * half, radii=[m.geom_size[g][0] for g in caps],
                    translations=[m.geom_pos[g] - R_g[:, 2] * h for g, R_g, h in zip(caps, R, half)],
                    quaternions=Rotation.from_quat(m.geom_quat[caps], scalar_first=True).as_quat(),
                    colors=[_rgba8(m.geom_rgba[g]) for g in caps],
                ), static=True)  # fmt: skip
            other = [g for g in gids if g not in caps]
            if other:
                parts = []
                for g in other:
                    mesh = _geom_mesh(m, g)
                    if mesh is not None:
                        T = np.eye(4)
                        T[:3, :3] = Rotation.from_quat(m.geom_quat[g], scalar_first=True).as_matrix()
                        T[:3, 3] = m.geom_pos[g]
                        parts.append((mesh.apply_transform(T), m.geom_rgba[g].copy()))
                if parts:
                    self.log(f"{entity}/meshes", _mesh3d(self.rr, parts), static=True)

    def log_anchor_pose(self) -> None:
        w, m = self.world, self.world.model
        d = w.set_state(mujoco.MjData(m))
        for bid in self._anchor_bodies:
            T = self.transform(d.xmat[bid].reshape(3, 3), d.xpos[bid])
            self.log(f"world/anchor/{_short(m.body(bid).name)}", T)

    # ------------------------------------------------------------------ complement (URDF meshes)
    def log_complement_static(self) -> None:
        rr, m = self.rr, self.world.model
        for link, (verts, faces, normals, rgba) in self.stretch.meshes.items():
            self.log(f"world/complement/{link}/visual", rr.Mesh3D(
                vertex_positions=verts, triangle_indices=faces, vertex_normals=normals, albedo_factor=rgba,
            ), static=True)  # fmt: skip
        by_body: dict[int, list[int]] = {}
        for gid, label in enumerate(self.world.geom_labels):
            if label == "complement" and m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX:
                by_body.setdefault(int(m.geom_bodyid[gid]), []).append(gid)
        for bid, gids in by_body.items():
            link = _short(m.body(bid).name)
            if link not in self.stretch.shown:
                continue
            self.log(f"world/complement/{link}/collision", rr.Boxes3D(
                half_sizes=[m.geom_size[g] for g in gids], centers=[m.geom_pos[g] for g in gids],
                quaternions=Rotation.from_quat(m.geom_quat[gids], scalar_first=True).as_quat(), colors=[(90, 140, 220)] * len(gids),
                fill_mode=rr.components.FillMode.MajorWireframe, labels=[_short(m.geom(g).name) for g in gids],
                show_labels=False,
            ), static=True)  # fmt: skip

    def log_complement(self, q) -> None:
        poses = self.stretch.link_poses(q)
        for link in self.stretch.shown:
            T = poses[link]
            self.log(f"world/complement/{link}", self.transform(T[:3, :3], T[:3, 3]))

    def transform(self, R, p):
        return self.rr.Transform3D(translation=np.asarray(p, np.float64), mat3x3=np.asarray(R, np.float64))

    # ------------------------------------------------------------------ head camera
    def log_view(self, view, annotation) -> None:
        """The head camera at ``view.T_world_cam``: pinhole, RGB, depth, and the world cloud."""
        rr = self.rr
        K = view.intrinsics
        H, W = view.depth.shape
        self.log("world/camera/head", self.transform(view.T_world_cam[:3, :3], view.T_world_cam[:3, 3]),
                 rr.Pinhole(image_from_camera=[[K.fx, 0.0, K.cx], [0.0, K.fy, K.cy], [0.0, 0.0, 1.0]],
                            resolution=[W, H], camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.25))  # fmt: skip
        self.log("world/camera/head/rgb", rr.Image(np.ascontiguousarray(view.rgb)))
        depth = np.asarray(view.depth, dtype=np.float32)
        depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)
        self.log("world/camera/head/depth", rr.DepthImage(depth, meter=1.0))
        points, colours = _cloud_world(view, self.stride)
        self.log("world/camera/cloud", rr.Points3D(points, colors=colours, radii=0.003))
        if annotation is not None:
            self.log_target_pixel(annotation)
        else:  # the close view has no pixel until Phase 3 annotates it
            self.log("world/camera/head/target", rr.Clear(recursive=False))
            self.log("world/camera/head/trajectory", rr.Clear(recursive=False))

    def log_target_pixel(self, annotation) -> None:
        rr = self.rr
        self.log("world/camera/head/target", rr.Points2D([annotation.uv], radii=5.0, colors=[(255, 40, 40)],
                                                          labels=[annotation.target_description]))  # fmt: skip
        traj = np.asarray(annotation.trajectory_px, dtype=np.float64).reshape(-1, 2)
        if len(traj) >= 2:
            self.log("world/camera/head/trajectory", rr.LineStrips2D([traj], colors=[(255, 200, 0)], radii=1.5))
        else:
            self.log("world/camera/head/trajectory", rr.Clear(recursive=False))

    # ------------------------------------------------------------------ phases
    def log_phase1(self) -> None:
        rr, plan = self.rr, self.plan
        p = np.asarray(plan.p_world_target, np.float64)
        self.log("world/phase1/target", rr.Points3D([p], radii=0.015, colors=[(255, 40, 40)],
                                                    labels=[plan.target_description]))  # fmt: skip
        self.log("world/phase1/anchor_tool", rr.Points3D([self.world.p_world_anchor_ee], radii=0.012,
                                                         colors=[(255, 140, 0)], labels=["anchor tool"]))  # fmt: skip
        for name, d, colour in (("direction_linear", plan.d_world_linear, (30, 200, 60)),
                                ("direction_angular", plan.d_world_angular, (40, 90, 255))):  # fmt: skip
            entity = f"world/phase1/{name}"
            if d is None or not np.any(d):
                self.log(entity, rr.Clear(recursive=False))
                continue
            d = np.asarray(d, np.float64)
            self.log(entity, rr.Arrows3D(origins=[p], vectors=[_ARROW_LENGTH * d / np.linalg.norm(d)],
                                         colors=[colour], radii=0.006))  # fmt: skip

    def log_phase2(self, base_transform) -> None:
        from joinjax import base_pose

        rr, plan, b = self.rr, self.plan, self.plan.extras["base"]
        cand = np.asarray(b.candidates, np.float64).reshape(-1, 3)
        score = np.asarray(b.score, np.float64)
        removed = np.asarray(b.removed_by, np.int64)
        r = 0.4 * _grid_spacing(cand[:, :2])
        heading = np.stack([np.cos(cand[:, 2]), np.sin(cand[:, 2]), np.zeros(len(cand))], axis=-1)
        origins = np.column_stack([cand[:, :2], np.full(len(cand), _Z_GRID)])
        feasible = (removed == 0) & np.isfinite(score)
        s = score[feasible]
        self.log("world/phase2/candidates/score", rr.Arrows3D(
            origins=origins[feasible], vectors=r * heading[feasible], colors=_viridis(s), radii=0.0025,
            labels=[f"S={v:.3f}" for v in s], show_labels=False,
        ))  # fmt: skip
        legend = _annotation_context(rr, base_pose.FILTERS, _PHASE2_COLOURS)
        self.log("world/phase2/candidates/filter", legend, static=True)
        self.log("world/phase2/candidates/filter", rr.Points3D(origins + r * heading, class_ids=removed, radii=0.006))
        T = base_transform(plan.base_pose_world)
        self.log("world/phase2/best", self.transform(T[:3, :3], T[:3, 3]), rr.TransformAxes3D(0.3))
        free = plan.extras.get("free_space")
        if free is not None:
            ij = np.argwhere(np.asarray(free.drivable, bool)[::2, ::2]) * 2
            xy = free.cell_center(ij[:, 0], ij[:, 1]).reshape(-1, 2)
            self.log("world/phase2/drivable", rr.Points3D(np.column_stack([xy, np.full(len(xy), 0.003)]),
                                                          colors=_PHASE2_COLOURS["drive"], radii=0.004), static=True)  # fmt: skip

    def log_phase3(self, base_transform) -> None:
        from joinjax import grasp

        rr, plan, g = self.rr, self.plan, self.plan.extras["grasp"]
        T_wb = base_transform(plan.base_pose_world)
        T_bg = np.asarray(g.T_base_grasp, np.float64).reshape(-1, 4, 4)
        p_world = T_bg[:, :3, 3] @ T_wb[:3, :3].T + T_wb[:3, 3]
        a_world = np.asarray(g.approach, np.float64).reshape(-1, 3) @ T_wb[:3, :3].T
        a_world /= np.linalg.norm(a_world, axis=-1, keepdims=True)
        w_task = np.asarray(g.w_task, np.float64)
        removed = np.asarray(g.removed_by, np.int64)
        roll = np.asarray(g.roll, np.float64)
        j = np.searchsorted(np.unique(roll), roll)
        self.log("world/phase3/target", rr.Points3D([plan.p_world_target_refined], radii=0.012,
                                                    colors=[(255, 40, 40)]))  # fmt: skip
        self.log("world/phase3/candidates/w_task", rr.Arrows3D(
            origins=p_world - _APPROACH_LENGTH * a_world, vectors=_APPROACH_LENGTH * a_world,
            colors=_viridis(w_task), radii=0.002,
        ))  # fmt: skip
        legend = _annotation_context(rr, grasp.FILTERS, _PHASE3_COLOURS)
        self.log("world/phase3/candidates/filter", legend, static=True)
        tails = p_world - _APPROACH_LENGTH * (1.0 + 0.1 * j)[:, None] * a_world
        self.log("world/phase3/candidates/filter", rr.Points3D(tails, class_ids=removed, radii=0.004))
        T = np.asarray(plan.T_world_grasp, np.float64)
        self.log("world/phase3/grasp", self.transform(T[:3, :3], T[:3, 3]), rr.TransformAxes3D(0.1))



# ---------------------------------------------------------------------------- helpers
def _short(name: str) -> str:
    return name.split("/", 1)[1] if "/" in name else name


def _scene_entity(label: str, objects) -> str:
    import rerun as rr

    parts = label.split("/")
    if parts[0] in objects:
        parts = ["objects", *parts]
    return "world/scene/" + "/".join(rr.escape_entity_path_part(p) for p in parts)



def _grid_spacing(xy: np.ndarray) -> float:
    """Median nearest-neighbour distance of the distinct candidate positions (0.1 if undefined)."""
    u = np.unique(np.round(xy, 6), axis=0)
    if len(u) < 2:
        return 0.1
    if len(u) > 2000:
        u = u[np.random.default_rng(0).choice(len(u), 2000, replace=False)]
    d = np.linalg.norm(u[:, None, :] - u[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    return float(np.median(d.min(axis=1)))


def _cloud_world(view, stride: int) -> tuple[np.ndarray, np.ndarray]:
    from joinjax import camera

    depth = np.asarray(view.depth, np.float64)[::stride, ::stride]
    rgb = np.asarray(view.rgb)[::stride, ::stride]
    H, W = depth.shape
    v, u = np.mgrid[0:H, 0:W] * stride
    ok = np.isfinite(depth) & (depth > 0)
    uv = np.stack([u[ok], v[ok]], axis=-1).astype(np.float64)
    p_cam = np.asarray(camera.deproject(uv, depth[ok], view.intrinsics), np.float64)
    T = view.T_world_cam
    return p_cam @ T[:3, :3].T + T[:3, 3], rgb[ok][:, :3]
