"""`OracleAnnotator`: the scene's ground truth, returned as exactly what Phase 1 returns.

    annotator = OracleAnnotator(world)
    obs = world.observe()                              # the oracle knows this view's camera
    ann = annotator.annotate(obs.rgb, obs.task)        # -> joinjax.vlm.Annotation

Which view: the pixel and the camera-frame vectors depend on the camera that took the image.
The oracle finds it in one of two ways, in this order:

1. bound: ``OracleAnnotator(world, view=obs)`` or ``annotator.for_view(obs)`` (an `Observation`
   with its ``T_world_cam``, ``intrinsics`` and ``q_complement``);
2. recognised: an image returned by ``world.observe()`` (the world remembers its last 16
   observations; the array itself or an equal copy), so the planner can call it exactly as it
   calls the VLM.

An image from neither raises `AnnotationError` (field ``image_rgb``).

What it returns (`joinjax.vlm.Annotation`):

* ``target_pixel``: the projection of ``world.truth.p_world_target`` (sub-pixel, not rounded);
* ``d_cam_linear`` / ``d_cam_angular``: R_cam_world d_world (unit; ``None`` where the motion
  type does not use them); ``mode``, ``motion_type``, ``target_description`` from the truth;
* ``trajectory_px``: for pictures: the target moved ``trajectory_length`` along d_linear,
  or around d_angular (radius 5 cm) for a rotational task, points inside the image only.

Like the VLM path, a target the view cannot show is an `AnnotationError` on ``target_pixel``:
behind the camera or outside the image, or occluded: the first surface on the line of sight
(ray cast in the world at the view's complement configuration) belongs to another object, or
to the target object more than ``occlusion_tolerance`` in front of the target point (the
target faces away), unless the geom hit holds the target point (a point inside its part, e.g.
on a handle's axis, is seen through that geom's near surface). ``refine_description`` is accepted and ignored (the oracle needs no
refinement); a ``task`` other than the scene's is an `AnnotationError` on ``task``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from joinjax.camera import invert_transform, project, transform_directions, transform_points
from joinjax.observation import Observation
from joinjax.scene.labels import GROUP_ANCHOR, GROUP_COMPLEMENT, GROUP_ENVIRONMENT, GROUP_OBJECTS
from joinjax.scene.world import World
from joinjax.vlm.errors import AnnotationError
from joinjax.vlm.image import check_image_rgb
from joinjax.vlm.schema import Annotation, MotionType

__all__ = ["OracleAnnotator"]


class OracleAnnotator:
    """Annotator protocol over a `World`'s ground truth (see the module docstring)."""

    def __init__(
        self,
        world: World,
        view: Observation | None = None,
        *,
        occlusion_tolerance: float = 0.04,
        check_occlusion: bool = True,
        trajectory_length: float = 0.15,
    ):
        self.world = world
        self.view = view
        self.occlusion_tolerance = float(occlusion_tolerance)
        self.check_occlusion = bool(check_occlusion)
        self.trajectory_length = float(trajectory_length)

    def for_view(self, view: Observation) -> OracleAnnotator:
        """A copy bound to ``view``."""
        return OracleAnnotator(
            self.world,
            view,
            occlusion_tolerance=self.occlusion_tolerance,
            check_occlusion=self.check_occlusion,
            trajectory_length=self.trajectory_length,
        )

    # ------------------------------------------------------------------ the protocol
    def annotate(self, image_rgb: np.ndarray, task: str, *, refine_description: str | None = None) -> Annotation:
        width, height = check_image_rgb(image_rgb)
        view = self.view if self.view is not None else self.world.find_view(image_rgb)
        if view is None:
            raise AnnotationError(
                "image_rgb",
                "an image from this world's observe(), or an oracle bound to its view with for_view(obs)",
                f"an unknown {width}x{height} image",
            )
        if view.image_size != (width, height):
            raise AnnotationError("image_rgb", f"the {view.image_size[0]}x{view.image_size[1]} image of the bound view", (width, height))
        truth = self.world.truth
        if task.strip() != truth.task.strip():
            raise AnnotationError("task", f"the scene's task {truth.task!r} (the oracle knows no other)", task)

        T_cam_world = invert_transform(view.T_world_cam)
        uv = self.target_pixel(view)
        lin = None if truth.d_world_linear is None else transform_directions(T_cam_world, truth.d_world_linear)
        ang = None if truth.d_world_angular is None else transform_directions(T_cam_world, truth.d_world_angular)
        return Annotation(
            image_size=(width, height),
            mode=truth.mode,
            target_pixel=(float(uv[0]), float(uv[1])),
            target_description=truth.description,
            motion_type=truth.motion_type,
            d_cam_linear=None if lin is None else tuple(float(c) for c in lin),
            d_cam_angular=None if ang is None else tuple(float(c) for c in ang),
            trajectory_px=self._trajectory(view),
        )

    # ------------------------------------------------------------------ pieces
    def target_pixel(self, view: Observation) -> np.ndarray:
        """Pixel (u, v) of the target in ``view``; `AnnotationError` if it cannot be seen."""
        K = view.intrinsics
        p_world = self.world.truth.p_world_target
        p_cam = transform_points(invert_transform(view.T_world_cam), p_world)
        where = f"the target ({self.world.truth.target_object}/{self.world.truth.target_part})"
        if p_cam[2] <= 0:
            raise AnnotationError(
                "target_pixel", "a target in front of the camera", None,
                detail=f"{where} is {-p_cam[2]:.2f} m behind the camera of this view; aim the head at it",
            )  # fmt: skip
        uv = project(p_cam, K)
        if not bool(K.contains(uv)):
            raise AnnotationError(
                "target_pixel",
                f"a pixel inside the {K.width}x{K.height} image (u in [-0.5, {K.width - 0.5}], v in [-0.5, {K.height - 0.5}])",
                (round(float(uv[0]), 1), round(float(uv[1]), 1)),
                detail=f"{where} projects outside the image of this view",
            )
        if self.check_occlusion:
            blocker = self.occluder(view)
            if blocker:
                raise AnnotationError("target_pixel", "a visible target", None, detail=f"{where} is occluded: {blocker}")
        return np.asarray(uv, dtype=np.float64)

    def occluder(self, view: Observation) -> str:
        """'' if the line of sight to the target is clear, else what blocks it."""
        w = self.world
        d = w.scratch(view.q_complement)
        p_cam = np.asarray(view.T_world_cam[:3, 3], dtype=np.float64)
        vec = w.truth.p_world_target - p_cam
        dist_target = float(np.linalg.norm(vec))
        groups = np.zeros(6, dtype=np.uint8)
        groups[[GROUP_ENVIRONMENT, GROUP_OBJECTS, GROUP_ANCHOR, GROUP_COMPLEMENT]] = 1
        gid = np.array([-1], dtype=np.int32)
        x = mujoco.mj_ray(w.model, d, p_cam, vec / dist_target, groups, 1, -1, gid)
        if gid[0] < 0 or x < 0:
            return ""  # nothing at all on the line of sight (a point in free space)
        label = w.geom_labels[int(gid[0])]
        target_ids = set(w.target_object.all_geom_ids)
        if int(gid[0]) in target_ids and point_geom_distance(w.model, d, int(gid[0]), w.truth.p_world_target) < 1e-3:
            return ""  # the near surface of the geom that holds the target point
        if int(gid[0]) not in target_ids:
            if x >= dist_target:
                return ""
            return f"'{label}' is on the line of sight {x:.3f} m from the camera (the target is at {dist_target:.3f} m)"
        if x < dist_target - self.occlusion_tolerance:
            return (
                f"the target object's own surface ('{label}') is hit {dist_target - x:.3f} m in front of the target "
                f"point (tolerance {self.occlusion_tolerance} m): the target faces away from this view"
            )
        return ""

    def _trajectory(self, view: Observation) -> tuple[tuple[float, float], ...]:
        truth = self.world.truth
        p = truth.p_world_target
        s = np.linspace(0.0, 1.0, 8)
        if truth.d_world_linear is not None and truth.motion_type is not MotionType.ROTATIONAL:
            pts = p + self.trajectory_length * s[:, None] * truth.d_world_linear
        else:
            axis = truth.d_world_angular
            helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            e1 = np.cross(axis, helper)
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(axis, e1)
            a = 1.5 * np.pi * s
            pts = p + 0.05 * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)
        p_cam = transform_points(invert_transform(view.T_world_cam), pts)
        uv = project(p_cam, view.intrinsics)
        inside = (p_cam[:, 2] > 0) & np.asarray(view.intrinsics.contains(uv)) & np.all(np.isfinite(uv), axis=1)
        return tuple((float(u), float(v)) for u, v in uv[inside])


def point_geom_distance(model: mujoco.MjModel, data: mujoco.MjData, gid: int, p_world: np.ndarray) -> float:
    """Signed distance from a point to a box / cylinder / capsule / sphere geom (< 0 inside)."""
    R = data.geom_xmat[gid].reshape(3, 3)
    p = R.T @ (np.asarray(p_world, dtype=np.float64) - data.geom_xpos[gid])
    size = model.geom_size[gid]
    kind = int(model.geom_type[gid])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        q = np.abs(p) - size
        return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(np.linalg.norm(p) - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(p[2], -size[1], size[1])
        return float(np.linalg.norm(p - np.array([0.0, 0.0, z])) - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        q = np.array([np.hypot(p[0], p[1]) - size[0], abs(p[2]) - size[1]])
        return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))
    return float("inf")
