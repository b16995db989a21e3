"""Rerun visualisation of a JOIN plan: the scene, both robots, the head camera and every phase.

    from joinjax.viz import log_plan
    log_plan(plan, world, path="plan.rrd")       # a recording file (open it with `rerun plan.rrd`)
    log_plan(plan, world, spawn=True)            # a live viewer
    log_plan(plan, world, path="plan.rrd", executed=[q0, q1, ...])  # + the executed motion

One timeline, the sequence ``step``:

    0   the scene, the complement at its summon pose, the wide head view and Phase 1
    1   Phase 2: the base-pose candidates and the best pose; the complement at q_view (driven
        there, head aimed at p*) and the close-range view it takes there
    2   Phase 3: the grasp candidates, the selected grasp; the complement at q*
    3.. the executed complement configurations (``executed``), one step each

Entity paths (world frame, z up, metres; "static" = logged once, valid at every step):

    world                                  ViewCoordinates RIGHT_HAND_Z_UP (static)
    world/scene/floor, .../table,          Mesh3D (static): trimesh meshes of the MuJoCo world's
      .../wheelchair, .../user,              geoms (boxes, cylinders, capsules, spheres,
      .../room/<obstacle>,                   ellipsoids; the floor plane as a thin slab), in world
      .../objects/<object>/<part>            coordinates, coloured by the geoms' rgba
    world/anchor/<link>                    Transform3D (step 0): the Gen3 link pose at q_anchor
    world/anchor/<link>/capsules           Capsules3D (static): the link's collision capsules
    world/complement/<link>                Transform3D at every step: URDF link pose by FK of the
                                             official Stretch 3 URDF (numpy, from the complement's
                                             q at that step; joint_arm is split into l3..l0 = q/4)
    world/complement/<link>/visual         Mesh3D (static): the link's URDF visual meshes (STL);
                                             a visual over _MAX_FACES faces (the D435's .dae) is
                                             drawn as the link's collision box instead
    world/complement/<body>/collision      Boxes3D wireframe (static): the planner's collision
                                             boxes (assets/robots/stretch3.xml; every MJCF body
                                             frame is the URDF frame of the same name)
    world/complement/link_grasp_center,    Transform3D only (no geometry): the tool and head
      .../camera_color_optical_frame         camera frames at each step
    world/camera/head                      Transform3D T_world_cam + Pinhole (OpenCV axes, RDF):
                                             step 0 the wide view, step 1 the close view (arm stowed)
    world/camera/head/rgb, .../depth       Image, DepthImage (metres) of that view
    world/camera/head/target               Points2D: step 0 the Phase-1 target pixel, step 2 the
                                             Phase-3 (refined) one on the close view
    world/camera/head/trajectory           LineStrips2D: the annotation's trajectory_px, if any
    world/camera/cloud                     Points3D: that view's depth as world points, RGB colours
                                             (every ``cloud_stride``-th pixel)
    world/phase1/target                    Points3D: p_world_target
    world/phase1/anchor_tool               Points3D: the anchor's tool point (S_oee's reference)
    world/phase1/direction_linear          Arrows3D (green) from p_world_target: d_world_linear
    world/phase1/direction_angular         Arrows3D (blue) from p_world_target: d_world_angular
    world/phase2/candidates/score          Arrows3D (step 1): one per FEASIBLE candidate, from
                                             (x, y, _Z_GRID) along its heading theta, length
                                             r = 0.4 x the grid spacing, coloured by S (viridis
                                             over the feasible range)
    world/phase2/candidates/filter         Points3D (step 1): EVERY candidate, at the tip of its
                                             heading arrow (x + r cos theta, y + r sin theta),
                                             class id = removed_by (AnnotationContext, static:
                                             joinjax.base_pose.FILTERS, 0 = feasible)
    world/phase2/best                      Transform3D T_world_base of the best pose +
                                             TransformAxes3D (step 1)
    world/phase2/drivable                  Points3D (static): the centres of the drivable cells of
                                             the ``drive`` filter's floor map (`joinjax.free_space`),
                                             every other cell, on the floor
    world/phase3/target                    Points3D (step 2): p_world_target_refined
    world/phase3/candidates/w_task         Arrows3D (step 2): every candidate's approach, ending at
                                             its grasp point (length _APPROACH_LENGTH), coloured
                                             by w_task (viridis over the range of all candidates)
    world/phase3/candidates/filter         Points3D (step 2): every candidate at its arrow's tail,
                                             pushed back by 10 % of the length per roll index,
                                             class id = removed_by (joinjax.grasp.FILTERS)
    world/phase3/grasp                     Transform3D T_world_grasp + TransformAxes3D (step 2)
    plan/summary                           TextDocument (static, markdown): `Plan.summary`
    plan/phase                             TextDocument at every step: what the step shows

The recording carries a blueprint (`blueprint`): the 3-D scene on the left; on the right the
head camera, a top-down view of the Phase-2 grid around p*, and a close view of the Phase-3
candidates around the refined target, in tabs; the plan's summary and the step's text below.
The Kinova is drawn from its MJCF collision geometry (capsules and primitive shapes): no Gen3
mesh ships with any package installable offline (pykinovagen3 has none), so none is drawn.

`log_plan` renders the two head views again from the world (``world.render`` at the summon
pose and at ``plan.q_view`` with the arm stowed: what `joinjax.planner.plan_scene` observed).
"""

from __future__ import annotations

import functools
import math
import os
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from joinjax.errors import JoinError, ShapeError
from joinjax.robots import stretch3

__all__ = ["ENTITY_PATHS", "VizError", "blueprint", "log_plan"]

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

_MAX_FACES = 100_000  # larger URDF visuals are drawn as their collision geometry
_Z_GRID = 0.01  # m, height of the Phase-2 candidate markers above the floor
_APPROACH_LENGTH = 0.12  # m, Phase-3 approach arrows
_ARROW_LENGTH = 0.25  # m, Phase-1 direction arrows
_FLOOR_THICKNESS = 0.002  # m

#: class colours of the filter layers (0 = feasible in both phases)
_PHASE2_COLOURS = {
    "feasible": (40, 180, 90),
    "collision": (220, 60, 50),
    "reach": (240, 150, 40),
    "arm_collision": (150, 80, 200),
    "visibility": (120, 130, 160),
    "drive": (30, 120, 220),
}
_PHASE3_COLOURS = {"feasible": (40, 180, 90), "gripper_collision": (220, 60, 50), "ik": (240, 150, 40),
                   "base_collision": (150, 80, 200), "rollout": (30, 120, 220)}  # fmt: skip
_OTHER_COLOUR = (200, 200, 200)

#: viridis at 0, 1/8, ..., 1 (matplotlib's table, rounded)
_VIRIDIS = np.array(
    [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
     [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], dtype=np.float64,
)  # fmt: skip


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


#: the views of `blueprint`: name -> what it shows (entity path queries)
BLUEPRINT_VIEWS = {
    "scene": ["+ world/**"],
    "head camera": ["+ world/camera/head/**"],
    "Phase 2: base-pose grid": ["+ world/scene/**", "+ world/anchor/**", "+ world/phase1/**", "+ world/phase2/**"],
    "Phase 3: grasp candidates": ["+ world/scene/objects/**", "+ world/scene/table/**", "+ world/camera/cloud",
                                  "+ world/phase3/**", "+ world/complement/**"],
    "plan": ["+ plan/summary"],
    "step": ["+ plan/phase"],
}  # fmt: skip

#: eyes of the phase views: Phase 2 from this far above p* (m), Phase 3 from this far from p*_refined
_GRID_EYE_HEIGHT = 3.0
_GRASP_EYE_DISTANCE = 0.6


def blueprint(plan):
    """The rerun blueprint of a plan's recording (see the module docstring): the 3-D scene, the
    head camera, the Phase-2 grid seen from ``_GRID_EYE_HEIGHT`` above p* (x right, y up) and
    the Phase-3 candidates from ``_GRASP_EYE_DISTANCE`` off p*_refined, on the side of the
    selected approach (the eye sits at p*_refined - d * approach, raised 0.3 d)."""
    import rerun.blueprint as rrb

    (grid_eye, grid_target), (grasp_eye, grasp_target) = _phase_eyes(plan)
    v = BLUEPRINT_VIEWS
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", contents=v["scene"], name="scene"),
                rrb.Tabs(
                    rrb.Spatial2DView(origin="world/camera/head", contents=v["head camera"], name="head camera"),
                    rrb.Spatial3DView(
                        origin="world", contents=v["Phase 2: base-pose grid"], name="Phase 2: base-pose grid",
                        eye_controls=rrb.archetypes.EyeControls3D(
                            kind=rrb.components.Eye3DKind.Orbital, position=grid_eye, look_target=grid_target,
                            eye_up=[0.0, 0.0, 1.0]),
                    ),
                    rrb.Spatial3DView(
                        origin="world", contents=v["Phase 3: grasp candidates"], name="Phase 3: grasp candidates",
                        eye_controls=rrb.archetypes.EyeControls3D(
                            kind=rrb.components.Eye3DKind.Orbital, position=grasp_eye, look_target=grasp_target,
                            eye_up=[0.0, 0.0, 1.0]),
                    ),
                    active_tab="head camera",
                ),
                column_shares=[3, 2],
            ),
            rrb.Horizontal(
                rrb.TextDocumentView(origin="plan/summary", contents=v["plan"], name="plan"),
                rrb.TextDocumentView(origin="plan/phase", contents=v["step"], name="step"),
            ),
            row_shares=[4, 1],
        ),
        collapse_panels=False,
    )  # fmt: skip


def _phase_eyes(plan):
    """((eye, target) of the Phase-2 view, (eye, target) of the Phase-3 view), world frame:
    Phase 2 looks down at the floor under p* from ``_GRID_EYE_HEIGHT`` above p* (1 mm south, so
    the up vector z stays defined); Phase 3 looks at p*_refined from
    p*_refined - d a + (0, 0, 0.3 d), d = ``_GRASP_EYE_DISTANCE``, a the selected approach."""
    p = np.asarray(plan.p_world_target, np.float64)
    q = np.asarray(plan.p_world_target if plan.p_world_target_refined is None else plan.p_world_target_refined,
                   np.float64)  # fmt: skip
    a = np.asarray(plan.approach_world, np.float64)
    a = a / max(float(np.linalg.norm(a)), 1e-9)
    grid = (p + np.array([0.0, -1e-3, _GRID_EYE_HEIGHT]), np.array([p[0], p[1], 0.0]))
    grasp = (q - _GRASP_EYE_DISTANCE * a + np.array([0.0, 0.0, 0.3 * _GRASP_EYE_DISTANCE]), q)
    return grid, grasp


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
                R = [_quat_wxyz_to_R(m.geom_quat[g]) for g in caps]
                self.log(f"{entity}/capsules", rr.Capsules3D(
                    lengths=2 * half, radii=[m.geom_size[g][0] for g in caps],
                    translations=[m.geom_pos[g] - R_g[:, 2] * h for g, R_g, h in zip(caps, R, half)],
                    quaternions=[_xyzw(m.geom_quat[g]) for g in caps],
                    colors=[_rgba8(m.geom_rgba[g]) for g in caps],
                ), static=True)  # fmt: skip
            other = [g for g in gids if g not in caps]
            if other:
                parts = []
                for g in other:
                    mesh = _geom_mesh(m, g)
                    if mesh is not None:
                        T = np.eye(4)
                        T[:3, :3] = _quat_wxyz_to_R(m.geom_quat[g])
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
                quaternions=[_xyzw(m.geom_quat[g]) for g in gids], colors=[(90, 140, 220)] * len(gids),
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


def _rgba8(rgba) -> tuple[int, int, int, int]:
    return tuple(int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba)


def _xyzw(q_wxyz) -> list[float]:
    w, x, y, z = (float(v) for v in q_wxyz)
    return [x, y, z, w]


def _quat_wxyz_to_R(q) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, np.float64))
    return R.reshape(3, 3)


def _viridis(values) -> np.ndarray:
    """[n, 3] uint8 viridis colours of ``values`` normalised over their finite range (NaN: grey)."""
    v = np.asarray(values, np.float64)
    out = np.tile(np.array(_OTHER_COLOUR, np.uint8), (len(v), 1))
    ok = np.isfinite(v)
    if not np.any(ok):
        return out
    lo, hi = v[ok].min(), v[ok].max()
    t = np.zeros(ok.sum()) if hi - lo < 1e-12 else (v[ok] - lo) / (hi - lo)
    x = np.linspace(0.0, 1.0, len(_VIRIDIS))
    out[ok] = np.stack([np.interp(t, x, _VIRIDIS[:, c]) for c in range(3)], axis=-1).round().astype(np.uint8)
    return out


def _annotation_context(rr, names: Sequence[str], colours: dict):
    return rr.AnnotationContext([(i, name, colours.get(name, _OTHER_COLOUR)) for i, name in enumerate(names)])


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


def _geom_mesh(m: mujoco.MjModel, gid: int, floor_size=None):
    """trimesh of geom ``gid`` in its own frame (None for types not drawn: hfield, mesh, sdf)."""
    import trimesh

    kind, size = int(m.geom_type[gid]), np.asarray(m.geom_size[gid], np.float64)
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
        mesh.unmerge_vertices()  # flat-shaded faces
        return mesh
    if kind == G.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    if kind == G.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[24, 12])
    if kind == G.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if kind == G.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        mesh.apply_scale(size)
        return mesh
    if kind == G.mjGEOM_PLANE:
        sx, sy = size[:2]
        if (sx <= 0 or sy <= 0) and floor_size is not None:
            sx, sy = floor_size[0] / 2, floor_size[1] / 2
        if sx <= 0 or sy <= 0:
            sx = sy = 5.0
        mesh = trimesh.creation.box(extents=[2 * sx, 2 * sy, _FLOOR_THICKNESS])
        mesh.apply_translation([0.0, 0.0, -_FLOOR_THICKNESS / 2])
        mesh.unmerge_vertices()
        return mesh
    return None


def _mesh3d(rr, parts):
    """One Mesh3D of several (trimesh, rgba in [0, 1]) parts, coloured per vertex."""
    verts, faces, normals, colours = [], [], [], []
    n = 0
    for mesh, rgba in parts:
        verts.append(np.asarray(mesh.vertices, np.float32))
        faces.append(np.asarray(mesh.faces, np.uint32) + n)
        normals.append(np.asarray(mesh.vertex_normals, np.float32))
        colours.append(np.tile(np.array(_rgba8(rgba), np.uint8), (len(mesh.vertices), 1)))
        n += len(mesh.vertices)
    return rr.Mesh3D(vertex_positions=np.concatenate(verts), triangle_indices=np.concatenate(faces),
                     vertex_normals=np.concatenate(normals), vertex_colors=np.concatenate(colours))  # fmt: skip


# ---------------------------------------------------------------------------- Stretch URDF
@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str  # fixed | revolute | continuous | prismatic
    parent: str
    child: str
    T_parent_joint: np.ndarray  # [4, 4] the <origin>
    axis: np.ndarray  # [3]


class _StretchUrdf:
    """The official Stretch 3 URDF: numpy FK of every link and the links' visual meshes.

    ``link_poses(q)`` takes the joinjax configuration (`joinjax.robots.stretch3.JOINTS`): the
    planar base (x, y, yaw) places base_link; ``joint_arm`` is shared equally by the four
    telescoping joints joint_arm_l3..l0 (as in scripts/build_robot_mjcf.py); every other
    movable URDF joint (wheels, fingers) is at 0.
    """

    TOOL_FRAMES = ("link_grasp_center", "camera_color_optical_frame")
    ARM_CHAIN = ("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0")

    def __init__(self, urdf_path: Path):
        from joinjax.robots import stretch3

        self.path = Path(urdf_path)
        root = ET.parse(self.path).getroot()
        self.root_link = "base_link"
        self.joint_names = stretch3.JOINTS
        materials = {el.get("name"): _urdf_rgba(el) for el in root.findall("material")}
        by_parent: dict[str, list[_Joint]] = {}
        for el in root.findall("joint"):
            axis_el = el.find("axis")
            axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
            j = _Joint(el.get("name"), el.get("type"), el.find("parent").get("link"), el.find("child").get("link"),
                       _urdf_origin(el.find("origin")), axis)  # fmt: skip
            by_parent.setdefault(j.parent, []).append(j)
        self.joints: list[_Joint] = []  # parents before children
        stack = [self.root_link]
        while stack:
            link = stack.pop()
            for j in by_parent.get(link, []):
                self.joints.append(j)
                stack.append(j.child)
        self.meshes: dict[str, tuple] = {}
        for el in root.findall("link"):
            mesh = _link_visual(el, self.path.parent, materials)
            if mesh is not None:
                self.meshes[el.get("name")] = mesh
        links = {self.root_link} | {j.child for j in self.joints}
        for frame in self.TOOL_FRAMES:
            assert frame in links, frame
        #: links whose transform is logged: those with a mesh, the MJCF bodies and the tool frames
        bodies = ("base_link", "link_lift", "link_arm_l0", "link_wrist_yaw", "link_wrist_pitch", "link_wrist_roll",
                  "link_head_pan", "link_head_tilt")  # fmt: skip
        self.shown = tuple(sorted(set(self.meshes) | set(bodies) | set(self.TOOL_FRAMES)))

    def joint_values(self, q) -> dict[str, float]:
        q = np.asarray(q, np.float64)
        values = {n: float(v) for n, v in zip(self.joint_names, q)}
        for n in self.ARM_CHAIN:
            values[n] = values["joint_arm"] / len(self.ARM_CHAIN)
        return values

    def link_poses(self, q) -> dict[str, np.ndarray]:
        """T_world_link [4, 4] of every URDF link at the joinjax configuration ``q`` [10]."""
        values = self.joint_values(q)
        x, y, yaw = values["base_x"], values["base_y"], values["base_yaw"]
        T0 = np.eye(4)
        T0[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        T0[:2, 3] = x, y
        poses = {self.root_link: T0}
        for j in self.joints:
            v = values.get(j.name, 0.0) if j.kind != "fixed" else 0.0
            M = np.eye(4)
            if j.kind in ("revolute", "continuous"):
                M[:3, :3] = _axis_angle(j.axis, v)
            elif j.kind == "prismatic":
                M[:3, 3] = j.axis * v
            poses[j.child] = poses[j.parent] @ j.T_parent_joint @ M
        return poses


@functools.lru_cache(maxsize=1)
def _stretch_urdf() -> _StretchUrdf:
    from joinjax._optional import require

    stretch_urdf = require("stretch_urdf", needed_for="the Stretch's meshes in rerun recordings")  # the `viz` extra

    from joinjax.robots import stretch3

    return _StretchUrdf(Path(stretch_urdf.__file__).parent / stretch3.URDF)


def _urdf_origin(el) -> np.ndarray:
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()] if el is not None else [0.0] * 3
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()] if el is not None else [0.0] * 3
    r, p, y = rpy
    Rx = _axis_angle(np.array([1.0, 0, 0]), r)
    Ry = _axis_angle(np.array([0, 1.0, 0]), p)
    Rz = _axis_angle(np.array([0, 0, 1.0]), y)
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx  # URDF: R = Rz(yaw) Ry(pitch) Rx(roll)
    T[:3, 3] = xyz
    return T


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: R = I + sin(a) [k]x + (1 - cos(a)) [k]x^2, k = axis / |axis|."""
    k = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _urdf_rgba(material_el) -> tuple[int, int, int, int] | None:
    if material_el is None:
        return None
    c = material_el.find("color")
    if c is None or c.get("rgba") is None:
        return None
    return _rgba8([float(v) for v in c.get("rgba").split()])


def _link_visual(link_el, base_dir: Path, materials: dict):
    """(vertices, faces, normals, rgba) of a link's visuals in the link frame, or None."""
    import trimesh

    parts, rgba = [], None
    for vis in link_el.findall("visual"):
        geom = vis.find("geometry")
        T = _urdf_origin(vis.find("origin"))
        mesh = None
        mesh_el = geom.find("mesh") if geom is not None else None
        if mesh_el is not None:
            mesh = trimesh.load(str((base_dir / mesh_el.get("filename")).resolve()), force="mesh")
            if mesh_el.get("scale"):
                mesh.apply_scale([float(s) for s in mesh_el.get("scale").split()])
            if len(mesh.faces) > _MAX_FACES:
                mesh, T = _collision_box(link_el)
        elif geom is not None and geom.find("box") is not None:
            mesh = trimesh.creation.box(extents=[float(s) for s in geom.find("box").get("size").split()])
        if mesh is None:
            continue
        parts.append(mesh.apply_transform(T))
        mat = vis.find("material")
        colour = _urdf_rgba(mat) if mat is not None else None
        if colour is None and mat is not None:
            colour = materials.get(mat.get("name"))
        rgba = rgba or colour
    if not parts:
        return None
    mesh = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
    return (np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32),
            np.asarray(mesh.vertex_normals, np.float32), rgba or (200, 205, 220, 255))  # fmt: skip


def _collision_box(link_el):
    """The first <box> collision of a link as (trimesh, T_link_box), else a 2 cm cube."""
    import trimesh

    for col in link_el.findall("collision"):
        box = col.find("geometry/box")
        if box is not None:
            extents = [float(s) for s in box.get("size").split()]
            return trimesh.creation.box(extents=extents), _urdf_origin(col.find("origin"))
    return trimesh.creation.box(extents=[0.02, 0.02, 0.02]), np.eye(4)
