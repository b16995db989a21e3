"""The Stretch head's RGB-D camera, simulated by ray casting (no OpenGL), and head aiming.

`render` casts one ray per pixel centre from ``camera_color_optical_frame`` (Stretch FK at
``q_complement``, the base at ``q[:3]``) with `mujoco.mj_multiRay` and returns an `RGBD`:

* ``depth[H, W]`` float32: z-depth in metres along the optical axis (the ray direction of
  pixel (u, v) is ((u - cx) / fx, (v - cy) / fy, 1) in the camera frame, so MuJoCo's ray
  parameter is the z-depth itself); 0 where nothing is hit within ``max_depth`` (the D435
  convention for "no depth"), so `joinjax.camera.robust_depth` treats those pixels as holes;
* ``rgb[H, W, 3]`` uint8: the hit geom's colour under a head light (ambient 0.35 + diffuse
  0.65 |cos|), a light grey background;
* ``segmentation[H, W]`` int32: the hit geom id (-1: none); ``labels[geom id]`` names it
  ("table", "user", "anchor", "<object>/<part>", ...; see `World.geom_labels`);
* ``points_world`` / ``points_cam`` [N, 3] and ``pixels`` [N, 2] (u, v) of the valid pixels.

Which geoms are seen: everything but the complement's head (its camera sits inside
``col_head_tilt``, and ``mj_multiRay`` can exclude geom groups but only one body, so the head
geoms live in their own group, 5, which is never rendered). The complement's own body and arm
(group 4) are rendered by default, as a real head camera sees its gripper; pass
``include_self=False`` to leave them out.

Default camera: `DEFAULT_INTRINSICS`, a D435 colour stream at 640 x 360 with its 69.4 x 42.5
degree field of view (fx = fy = 462). As on the robot, the Stretch head camera is mounted
rolled by 90 degrees: image +x (columns) points down-ish in the world at zero head tilt; the
images are not rotated for display here.

Timing: one 640 x 360 frame of a shipped scene (~100 geoms) costs ~0.3 s of CPU (0.2 s in
``mj_multiRay``, single-threaded; the rest numpy).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from joinjax.camera import Intrinsics
from joinjax.scene import _se3
from joinjax.scene.labels import GROUP_ANCHOR, GROUP_COMPLEMENT, GROUP_ENVIRONMENT, GROUP_OBJECTS

if TYPE_CHECKING:
    from joinjax.scene.world import World

__all__ = ["RGBD", "DEFAULT_INTRINSICS", "render", "aim_head", "aim_head_robot", "camera_rays"]

#: D435 colour stream, 640 x 360, 69.4 x 42.5 degree field of view, principal point at the centre
DEFAULT_INTRINSICS = Intrinsics.from_fov(640, 360, fovy_deg=42.5, fovx_deg=69.4)
_BACKGROUND = np.array([205, 208, 214], dtype=np.uint8)


@dataclasses.dataclass(frozen=True, eq=False)
class RGBD:
    """One rendered head-camera frame (see the module docstring for every field)."""

    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32, metres, 0 = no depth
    segmentation: np.ndarray  # [H, W] int32 geom id, -1 = nothing
    labels: tuple[str, ...]  # geom id -> label
    intrinsics: Intrinsics
    T_world_cam: np.ndarray  # [4, 4]
    points_world: np.ndarray  # [N, 3] float64, valid pixels only
    points_cam: np.ndarray  # [N, 3] float64
    pixels: np.ndarray  # [N, 2] int (u, v)

    @property
    def valid(self) -> np.ndarray:
        """[H, W] bool: pixels with a depth."""
        return self.depth > 0

    def mask(self, label: str) -> np.ndarray:
        """[H, W] bool: pixels whose geom label is ``label`` or starts with ``label + '/'``."""
        ids = [i for i, lab in enumerate(self.labels) if lab == label or lab.startswith(label + "/")]
        return np.isin(self.segmentation, ids)

    def label_at(self, uv) -> str | None:
        """Label of the geom seen at pixel ``uv`` (rounded), ``None`` for background."""
        u, v = (int(np.floor(c + 0.5)) for c in np.asarray(uv, dtype=np.float64))
        height, width = self.segmentation.shape  # the far edges (u = W - 0.5) belong to the border pixel
        gid = int(self.segmentation[min(max(v, 0), height - 1), min(max(u, 0), width - 1)])
        return None if gid < 0 else self.labels[gid]


@functools.lru_cache(maxsize=8)
def camera_rays(intrinsics: Intrinsics) -> np.ndarray:
    """[H * W, 3] camera-frame ray directions with unit z, row-major over (v, u) pixel centres."""
    u = (np.arange(intrinsics.width, dtype=np.float64) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float64) - intrinsics.cy) / intrinsics.fy
    uu, vv = np.meshgrid(u, v)
    rays = np.stack([uu, vv, np.ones_like(uu)], axis=-1).reshape(-1, 3)
    rays.setflags(write=False)
    return rays


def render(
    world: World,
    q_complement=None,
    intrinsics: Intrinsics | None = None,
    *,
    include_self: bool = True,
    max_depth: float = 10.0,
) -> RGBD:
    """Ray-cast the head camera of the complement at ``q_complement`` (default: summon pose).

    The anchor stays at ``world.q_anchor``; ``intrinsics`` default to `DEFAULT_INTRINSICS`.
    """
    K = DEFAULT_INTRINSICS if intrinsics is None else intrinsics
    q = world.q_complement if q_complement is None else np.asarray(q_complement, dtype=np.float64)
    m = world.model
    d = world.scratch(q)
    T_world_cam = world.T_world_camera(q)
    R, p = T_world_cam[:3, :3], T_world_cam[:3, 3]

    rays_cam = camera_rays(K)
    n = rays_cam.shape[0]
    vec = np.ascontiguousarray(rays_cam @ R.T)
    groups = np.zeros(6, dtype=np.uint8)
    groups[[GROUP_ENVIRONMENT, GROUP_OBJECTS, GROUP_ANCHOR]] = 1
    if include_self:
        groups[GROUP_COMPLEMENT] = 1
    gid = np.empty(n, dtype=np.int32)
    dist = np.empty(n, dtype=np.float64)
    normal = np.empty(3 * n, dtype=np.float64)
    mujoco.mj_multiRay(m, d, p.copy(), vec.ravel(), groups, 1, -1, gid, dist, normal, n, float(max_depth))
    hit = (gid >= 0) & (dist > 0) & (dist <= max_depth)
    gid = np.where(hit, gid, -1)
    depth = np.where(hit, dist, 0.0)
    valid_idx = np.flatnonzero(hit)

    # colour: geom rgb under a head light (row-wise, so computed for the hit pixels alone)
    v_hit = vec[valid_idx]
    ray_unit = v_hit / np.linalg.norm(v_hit, axis=1, keepdims=True)
    cos = np.abs(np.einsum("ij,ij->i", normal.reshape(n, 3)[valid_idx], ray_unit))
    shade = 0.35 + 0.65 * cos
    colour = m.geom_rgba[gid[valid_idx], :3] * shade[:, None]
    rgb = np.empty((n, 3), dtype=np.uint8)
    rgb[:] = _BACKGROUND
    rgb[valid_idx] = np.clip(colour * 255.0 + 0.5, 0, 255).astype(np.uint8)

    H, W = K.height, K.width
    points_cam = rays_cam[valid_idx] * depth[valid_idx, None]
    points_world = p + v_hit * depth[valid_idx, None]
    pixels = np.stack([valid_idx % W, valid_idx // W], axis=-1)
    return RGBD(
        rgb=rgb.reshape(H, W, 3),
        depth=depth.reshape(H, W).astype(np.float32),
        segmentation=gid.reshape(H, W),
        labels=world.geom_labels,
        intrinsics=K,
        T_world_cam=T_world_cam,
        points_world=points_world,
        points_cam=points_cam,
        pixels=pixels,
    )


# ---------------------------------------------------------------------------- head aiming
def aim_head(world: World, q_complement, p_world) -> np.ndarray:
    """``q_complement`` with head pan / tilt set so the camera's optical axis meets ``p_world``.

    Only the head joints change. Within the joint limits; a point the head cannot face (e.g.
    straight below it) gives the nearest configuration within limits.
    """
    return aim_head_robot(world.complement, q_complement, p_world)


def aim_head_robot(robot, q_complement, p_world, *, iterations: int = 30, tol: float = 1e-10) -> np.ndarray:
    """`aim_head` for a Stretch `Robot` (C MuJoCo kinematics of its own model)."""
    q = np.array(q_complement, dtype=np.float64)
    if q.shape != (robot.nq,):
        raise ValueError(f"q_complement must have shape ({robot.nq},); got {q.shape}")
    p_world = np.asarray(p_world, dtype=np.float64)
    m = robot.mj_model
    d = mujoco.MjData(m)
    sid = m.site(robot.camera_frame).id
    _PAN, _TILT = robot.head_idx  # q indices of the head's pan and tilt joints (its spec's head_joints)
    pan_joint, tilt_joint = (m.joint(name).id for name in robot.head_joints)
    pan_body = int(m.jnt_bodyid[pan_joint])
    lo, hi = robot.lower[[_PAN, _TILT]], robot.upper[[_PAN, _TILT]]

    dofs = [int(m.jnt_dofadr[j]) for j in (pan_joint, tilt_joint)]

    def angles(qq):
        """e = (atan2(x, z), atan2(y, z)) of p_world in the camera frame, and its Jacobian over
        (pan, tilt) from the site Jacobian (v_k, w_k):  d p_cam = -R^T (v_k + w_k x (p_world - p))."""
        d.qpos[:] = qq
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        R, p = d.site_xmat[sid].reshape(3, 3), d.site_xpos[sid]
        pc = R.T @ (p_world - p)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        dpc = -R.T @ (jp[:, dofs] + np.cross(jr[:, dofs].T, p_world - p).T)  # [3, 2]
        J = np.stack([(pc[2] * dpc[0] - pc[0] * dpc[2]) / (pc[0] ** 2 + pc[2] ** 2),
                      (pc[2] * dpc[1] - pc[1] * dpc[2]) / (pc[1] ** 2 + pc[2] ** 2)])  # fmt: skip
        return np.array([np.arctan2(pc[0], pc[2]), np.arctan2(pc[1], pc[2])]), J

    # initial guess: face the point from the pan joint, tilt down to it
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    R_pan = d.xmat[pan_body].reshape(3, 3)
    rel = R_pan.T @ (p_world - d.xpos[pan_body])
    pan = q[_PAN] + np.arctan2(rel[1], rel[0])
    options = pan + 2 * np.pi * np.arange(-2, 3)  # the pan range spans less than 2 pi
    outside = np.maximum(lo[0] - options, 0) + np.maximum(options - hi[0], 0)
    q[_PAN] = options[np.argmin(outside + 1e-6 * np.abs(options - q[_PAN]))]
    q[_TILT] = np.arctan2(rel[2], np.hypot(rel[0], rel[1]))
    q[[_PAN, _TILT]] = np.clip(q[[_PAN, _TILT]], lo, hi)

    for _ in range(iterations):
        e, J = angles(q)
        if e @ e < tol**2:
            break
        step = np.linalg.lstsq(J, -e, rcond=None)[0]
        q[[_PAN, _TILT]] = np.clip(q[[_PAN, _TILT]] + step, lo, hi)
    return q


def T_world_camera_robot(robot, q_complement) -> np.ndarray:
    """World pose of the robot's ``camera_frame`` from its model alone (C MuJoCo)."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(q_complement, dtype=np.float64)
    mujoco.mj_kinematics(m, d)
    sid = m.site(robot.camera_frame).id
    return _se3.make_T(d.site_xmat[sid].reshape(3, 3).copy(), d.site_xpos[sid].copy())
