"""Pinhole camera maths: intrinsics, projection, robust deprojection, frame transforms.

Conventions
-----------
* Camera frame = OpenCV optical frame: x right, y down, z forward (the frame the VLM is asked
  to answer in, and ``camera_color_optical_frame`` on the Stretch head).
* Pixels ``(u, v)`` = (column, row), integer values at pixel centres: pixel ``(i, j)`` of an
  image array is ``image[j, i]`` and the image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.
  This is the convention of OpenCV / ROS ``CameraInfo`` and of RealSense intrinsics.
* Depth is z-depth (distance along the optical axis, metres), as a D435 or a linearised
  MuJoCo depth buffer gives it; not the distance along the ray.
* Transforms are 4x4 homogeneous arrays named ``T_a_b``: ``p_a = T_a_b @ [p_b, 1]``.

`project`, `deproject`, `transform_points` and `transform_directions` are pure and work on
numpy arrays (float64 results) and on jax arrays / tracers (jit, vmap, grad), with any
leading batch shape. `deproject_pixel` is numpy only: it reads an image and may raise.
"""

from __future__ import annotations

import dataclasses
import decimal
import math
import numbers
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from joinjax.errors import JoinError

__all__ = [
    "Intrinsics",
    "DepthError",
    "CameraError",
    "check_rigid",
    "check_depth_image",
    "MAX_FOCAL_PX",
    "MAX_IMAGE_SIDE",
    "project",
    "deproject",
    "robust_depth",
    "deproject_pixel",
    "transform_points",
    "transform_directions",
    "invert_transform",
]


class DepthError(JoinError, ValueError):
    """No valid depth around a pixel (holes are common on real D435 images).

    Attributes: ``pixel`` (u, v), ``window`` (side in pixels), ``n_valid`` (valid values found).
    """

    def __init__(self, message: str, *, pixel: tuple[float, float], window: int, n_valid: int):
        self.pixel = pixel
        self.window = window
        self.n_valid = n_valid
        super().__init__(message)


class CameraError(JoinError, ValueError):
    """Camera data that cannot be right: implausible intrinsics, a transform that is not rigid,
    a depth image in the wrong unit. The message names the field and what would be valid."""


#: plausible pinhole focal lengths (pixels): a D435 colour camera has about 600 at 640 wide
MIN_FOCAL_PX, MAX_FOCAL_PX = 1.0, 1.0e5
#: largest image side accepted (pixels)
MAX_IMAGE_SIDE = 16384
#: tolerance of `check_rigid` on R^T R = I, det R = 1 and the bottom row (float32 poses pass)
RIGID_TOL = 1e-4
#: a depth image whose median valid value exceeds this (m) is in another unit (millimetres)
MAX_MEDIAN_DEPTH = 50.0
#: float round-off (px) allowed past the image border [-0.5, W - 0.5] (`robust_depth`, `Annotation`)
PIXEL_SLACK = 1e-6


def _is_concrete_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating))


def _not_a_number(x: Any) -> bool:
    """Text, None, a bool, a complex number, a container or a non-real numpy value: never a pixel count."""
    if x is None or isinstance(x, (str, bytes, bytearray, bool, np.bool_, complex, list, tuple, dict, set, frozenset)):
        return True
    if isinstance(x, (np.ndarray, np.generic)):
        return x.dtype.kind not in "iuf"
    return isinstance(x, numbers.Complex) and not isinstance(x, numbers.Real)


def _is_host_real(x: Any) -> bool:
    return _is_concrete_number(x) or _scalar_like(x)


def _scalar_like(x: Any) -> bool:
    """A host number that is not a plain int / float / numpy scalar (kept as given, for numerics)."""
    if isinstance(x, np.ndarray):
        return x.ndim == 0
    return isinstance(x, (numbers.Real, decimal.Decimal)) and not _is_concrete_number(x)


def check_rigid(T: Any, name: str = "T") -> np.ndarray:
    """``T`` as a float64 [4, 4] array if it is a finite rigid transform, else `CameraError`.

    Rigid: the rotation block R satisfies |R^T R - I| <= RIGID_TOL and |det R - 1| <= RIGID_TOL
    (no scale, shear or reflection), and the bottom row is [0, 0, 0, 1].
    """
    try:
        A = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise CameraError(f"{name}: expected a 4x4 rigid transform of numbers") from None
    if A.shape != (4, 4):
        raise CameraError(f"{name}: expected a 4x4 rigid transform, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise CameraError(f"{name}: has non-finite values")
    if not np.allclose(A[3], [0.0, 0.0, 0.0, 1.0], atol=RIGID_TOL, rtol=0.0):
        raise CameraError(f"{name}: bottom row must be [0, 0, 0, 1], got {A[3].tolist()}")
    R = A[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if err > RIGID_TOL or abs(det - 1.0) > RIGID_TOL:
        what = "a reflection" if det < 0 else "scaled or sheared"
        raise CameraError(f"{name}: rotation block is not a rotation ({what}: max |R^T R - I| = {err:.2e}, "
                          f"det R = {det:.4f}); give a rigid transform")  # fmt: skip
    return A


def check_depth_image(depth: Any, name: str = "depth") -> np.ndarray:
    """A depth image in metres as float32 [H, W], or `CameraError`.

    Refused: integer images (a D435 gives uint16 millimetres: convert with ``depth * 0.001``
    first, or pass ``depth_scale`` to `robust_depth`), and float images whose median valid
    (finite, > 0) value exceeds ``MAX_MEDIAN_DEPTH`` m (millimetres stored as floats).
    """
    try:
        raw = np.asarray(depth)
    except (TypeError, ValueError, OverflowError):  # a ragged list of rows
        raise CameraError(f"{name}: expected an [H, W] float array of metres, got {type(depth).__name__} of rows of "
                          "different lengths") from None  # fmt: skip
    if raw.dtype.kind in "iub":
        raise CameraError(f"{name}: is {raw.dtype}, expected float metres (a uint16 D435 image is in "
                          "millimetres: pass depth * 0.001)")  # fmt: skip
    if raw.dtype.kind != "f":
        raise CameraError(f"{name}: is {raw.dtype}, expected float metres")
    out = raw.astype(np.float32, copy=False)
    valid = out[np.isfinite(out) & (out > 0)]
    if valid.size and float(np.median(valid)) > MAX_MEDIAN_DEPTH:
        raise CameraError(f"{name}: median depth {float(np.median(valid)):.1f} m is implausible (> {MAX_MEDIAN_DEPTH} m); "
                          "is the image in millimetres? pass depth * 0.001")  # fmt: skip
    return out


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, OpenCV convention: u = fx x / z + cx, v = fy y / z + cy.

    A jax pytree: ``fx, fy, cx, cy`` are leaves (traceable), ``width, height`` are static.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        # Host numbers are checked; a scalar-like one (a 0-d numpy array, Decimal, Fraction) is
        # made a float first. jax values (tracers, arrays, sentinels: jax rebuilds the pytree
        # with them, a gradient's leaves are any numbers) are not checked here; `Observation`
        # checks them. Text, None, bools and containers are refused rather than failing far away.
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if _not_a_number(value):
                raise CameraError(f"Intrinsics.{name} must be a number of pixels, got {value!r:.40}")
            if _scalar_like(value):
                try:
                    object.__setattr__(self, name, float(value))
                except (TypeError, ValueError, OverflowError):
                    raise CameraError(f"Intrinsics.{name} must be a number of pixels, got {value!r:.40}") from None
        for name in ("width", "height"):  # static: always the caller's values, made Python ints
            value = getattr(self, name)
            try:
                number = None if _not_a_number(value) or isinstance(value, np.ndarray) and value.ndim else float(value)
            except Exception:  # noqa: BLE001 - a tracer, an object without __float__: not a size
                number = None
            if number is None or not (math.isfinite(number) and number.is_integer() and 1 <= number <= MAX_IMAGE_SIDE):
                raise CameraError(f"Intrinsics.{name} must be a whole number of pixels in [1, {MAX_IMAGE_SIDE}], "
                                  f"got {value!r:.40}")  # fmt: skip
            object.__setattr__(self, name, int(number))
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if _is_concrete_number(value) and not (math.isfinite(value) and value > 0):
                raise CameraError(f"Intrinsics.{name} must be finite and > 0, got {value}")
            if _is_concrete_number(value) and not MIN_FOCAL_PX <= value <= MAX_FOCAL_PX:
                raise CameraError(f"Intrinsics.{name} = {value} px is implausible; a pinhole focal length is in "
                                  f"[{MIN_FOCAL_PX:g}, {MAX_FOCAL_PX:g}] px (fx = (W / 2) / tan(fovx / 2))")  # fmt: skip
        for name, side in (("cx", self.width), ("cy", self.height)):
            value = getattr(self, name)
            if _is_concrete_number(value) and _is_concrete_number(side):
                if not (math.isfinite(value) and -0.5 <= value <= side - 0.5):
                    raise CameraError(f"Intrinsics.{name} = {value} must be finite and on the image "
                                      f"([-0.5, {side - 0.5}] px)")  # fmt: skip

    @classmethod
    def from_fov(
        cls, width: int, height: int, fovy_deg: float, fovx_deg: float | None = None
    ) -> Intrinsics:
        """Intrinsics of an ideal camera (principal point at the image centre).

        fy = (H / 2) / tan(fovy / 2); fx = (W / 2) / tan(fovx / 2), or fx = fy (square pixels)
        when ``fovx_deg`` is None, as for a MuJoCo camera (which specifies ``fovy``).
        cx = (W - 1) / 2, cy = (H - 1) / 2 in the pixel-centre convention of this module.
        """
        for name, value in (("width", width), ("height", height), ("fovy_deg", fovy_deg), ("fovx_deg", fovx_deg)):
            if (value is not None or name != "fovx_deg") and (_not_a_number(value) or not _is_host_real(value)):
                raise CameraError(f"Intrinsics.from_fov: {name} must be a number, got {value!r:.40}")
        if not 0.0 < fovy_deg < 180.0:
            raise CameraError(f"Intrinsics.from_fov: fovy_deg must be in (0, 180), got {fovy_deg}")
        fy = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
        if fovx_deg is None:
            fx = fy
        else:
            if not 0.0 < fovx_deg < 180.0:
                raise CameraError(
                    f"Intrinsics.from_fov: fovx_deg must be in (0, 180), got {fovx_deg}"
                )
            fx = (width / 2.0) / math.tan(math.radians(fovx_deg) / 2.0)
        return cls(fx, fy, (width - 1) / 2.0, (height - 1) / 2.0, int(width), int(height))

    @classmethod
    def from_matrix(cls, K: Any, width: int, height: int) -> Intrinsics:
        """Intrinsics from a 3x3 camera matrix ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        try:
            K = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise CameraError(f"Intrinsics.from_matrix: K must be a 3x3 matrix of numbers, got {K!r:.60}") from None
        if K.shape != (3, 3):
            raise CameraError(f"Intrinsics.from_matrix: K must be 3x3, got shape {K.shape}")
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), width, height)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix (float64)."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    def contains(self, uv: Any) -> Any:
        """True where ``uv`` lies on the image: u in [-0.5, W - 0.5], v in [-0.5, H - 0.5]."""
        xp = _xp(uv)
        uv = xp.asarray(uv)
        u, v = uv[..., 0], uv[..., 1]
        return (u >= -0.5) & (u <= self.width - 0.5) & (v >= -0.5) & (v <= self.height - 0.5)


jax.tree_util.register_dataclass(
    Intrinsics, data_fields=["fx", "fy", "cx", "cy"], meta_fields=["width", "height"]
)


def _xp(*arrays: Any) -> Any:
    """jax.numpy if any input is a jax array or tracer, else numpy."""
    return jnp if any(isinstance(a, jax.Array) for a in arrays) else np


def _asfloat(xp: Any, x: Any) -> Any:
    return np.asarray(x, dtype=np.float64) if xp is np else jnp.asarray(x, dtype=jnp.result_type(float))


def _intrinsics_leaves(intrinsics: Intrinsics) -> tuple[Any, Any, Any, Any]:
    return intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy


def project(p_cam: Any, intrinsics: Intrinsics) -> Any:
    """Pixel of camera-frame points: u = fx x / z + cx, v = fy y / z + cy.

    Args:
        p_cam: ``[..., 3]`` points in the camera optical frame.
    Returns:
        ``[..., 2]`` pixels ``(u, v)``; NaN for points with z <= 0 (behind the camera).
    """
    xp = _xp(p_cam, *_intrinsics_leaves(intrinsics))
    p = _asfloat(xp, p_cam)
    if p.shape[-1:] != (3,):
        raise CameraError(f"project: p_cam must have shape [..., 3], got {p.shape}")
    z = p[..., 2]
    z_safe = xp.where(z > 0, z, xp.nan)
    u = intrinsics.fx * p[..., 0] / z_safe + intrinsics.cx
    v = intrinsics.fy * p[..., 1] / z_safe + intrinsics.cy
    return xp.stack([u, v], axis=-1)


def deproject(uv: Any, depth: Any, intrinsics: Intrinsics) -> Any:
    """Camera-frame point at pixel ``uv`` and z-depth ``depth``.

    p_cam = (z (u - cx) / fx, z (v - cy) / fy, z).

    Args:
        uv: ``[..., 2]`` pixels; depth: ``[...]`` z-depths (broadcast against ``uv[..., 0]``).
    Returns:
        ``[..., 3]`` points in the camera optical frame.
    """
    xp = _xp(uv, depth, *_intrinsics_leaves(intrinsics))
    uv = _asfloat(xp, uv)
    if uv.shape[-1:] != (2,):
        raise CameraError(f"deproject: uv must have shape [..., 2], got {uv.shape}")
    z = _asfloat(xp, depth)
    x = z * (uv[..., 0] - intrinsics.cx) / intrinsics.fx
    y = z * (uv[..., 1] - intrinsics.cy) / intrinsics.fy
    x, y, z = xp.broadcast_arrays(x, y, z)
    return xp.stack([x, y, z], axis=-1)


def robust_depth(
    depth_image: np.ndarray,
    uv: Any,
    *,
    window: int = 5,
    min_depth: float = 0.1,
    max_depth: float = 10.0,
    depth_scale: float = 1.0,
) -> float:
    """Median of the valid depths in a ``window x window`` patch centred on pixel ``uv``.

    A depth is valid when finite, > 0 and within ``[min_depth, max_depth]`` (after
    multiplying the raw image by ``depth_scale``, e.g. 0.001 for a D435 uint16 image in mm).
    The patch is centred on the nearest pixel and clipped at the image border.

    Raises:
        DepthError: the pixel is off the image, or the patch holds no valid depth.
    """
    depth_image = np.asarray(depth_image)
    if depth_image.dtype.kind in "iub" and depth_scale == 1.0:
        raise CameraError(f"robust_depth: depth image is {depth_image.dtype} with depth_scale=1 (read as metres); "
                          "a uint16 D435 image is in millimetres: pass depth_scale=0.001")  # fmt: skip
    if depth_image.ndim != 2:
        raise CameraError(f"robust_depth: depth_image must be [H, W], got shape {depth_image.shape}")
    if window < 1 or window % 2 == 0:
        raise CameraError(f"robust_depth: window must be an odd integer >= 1, got {window}")
    height, width = depth_image.shape
    u, v = (float(c) for c in np.asarray(uv, dtype=np.float64).reshape(2))
    if not (math.isfinite(u) and math.isfinite(v)):
        raise DepthError(
            f"pixel (u={u}, v={v}) is not finite", pixel=(u, v), window=window, n_valid=0
        )
    # pixel (i, j) covers [i - 0.5, i + 0.5) x [j - 0.5, j + 0.5); the image's far edges
    # (u = W - 0.5, Gemini's 1000) and round-off past any edge (PIXEL_SLACK, as `Annotation`
    # allows) belong to the border pixel
    on_image = (-0.5 - PIXEL_SLACK <= u <= width - 0.5 + PIXEL_SLACK
                and -0.5 - PIXEL_SLACK <= v <= height - 0.5 + PIXEL_SLACK)  # fmt: skip
    if not on_image:
        raise DepthError(
            f"pixel (u={u:.1f}, v={v:.1f}) is outside the {width}x{height} depth image",
            pixel=(u, v),
            window=window,
            n_valid=0,
        )
    col = min(max(int(math.floor(u + 0.5)), 0), width - 1)
    row = min(max(int(math.floor(v + 0.5)), 0), height - 1)
    half = window // 2
    patch = depth_image[
        max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1
    ].astype(np.float64) * depth_scale
    valid = patch[np.isfinite(patch) & (patch > 0) & (patch >= min_depth) & (patch <= max_depth)]
    if valid.size == 0:
        raise DepthError(
            f"no valid depth around pixel (u={u:.1f}, v={v:.1f}): 0 of {patch.size} values in "
            f"the {window}x{window} window are finite and within [{min_depth}, {max_depth}] m; "
            f"try a larger window or another pixel",
            pixel=(u, v),
            window=window,
            n_valid=0,
        )
    return float(np.median(valid))


def deproject_pixel(
    depth_image: np.ndarray,
    uv: Any,
    intrinsics: Intrinsics,
    window: int = 5,
    *,
    min_depth: float = 0.1,
    max_depth: float = 10.0,
    depth_scale: float = 1.0,
) -> np.ndarray:
    """Camera-frame point of pixel ``uv`` using the `robust_depth` median around it.

    p_cam = deproject(uv, median of valid depths in the window). The depth image must be
    registered to the image ``uv`` refers to (same size as ``intrinsics``).

    Raises:
        DepthError: see `robust_depth`.
    """
    depth_image = np.asarray(depth_image)
    if depth_image.shape != (intrinsics.height, intrinsics.width):
        raise CameraError(
            f"deproject_pixel: depth image is {depth_image.shape[::-1]} (W, H) but the "
            f"intrinsics are for {intrinsics.width}x{intrinsics.height}"
        )
    z = robust_depth(
        depth_image, uv, window=window, min_depth=min_depth, max_depth=max_depth,
        depth_scale=depth_scale,
    )
    return np.asarray(deproject(np.asarray(uv, dtype=np.float64), z, intrinsics))


def _check_transform(T: Any, name: str) -> None:
    if T.shape[-2:] != (4, 4):
        raise CameraError(f"{name}: T_a_b must have shape [..., 4, 4], got {T.shape}")


def transform_points(T_a_b: Any, p_b: Any) -> Any:
    """Points of frame b expressed in frame a: p_a = R_a_b p_b + t_a_b.

    Args:
        T_a_b: ``[..., 4, 4]`` homogeneous transforms; p_b: ``[..., 3]`` (batch dims broadcast).
    """
    xp = _xp(T_a_b, p_b)
    T = _asfloat(xp, T_a_b)
    p = _asfloat(xp, p_b)
    _check_transform(T, "transform_points")
    if xp is np and T.ndim == 2:
        check_rigid(T, "transform_points: T_a_b")
    if p.shape[-1:] != (3,):
        raise CameraError(f"transform_points: p_b must have shape [..., 3], got {p.shape}")
    R, t = T[..., :3, :3], T[..., :3, 3]
    return (R @ p[..., None])[..., 0] + t


def transform_directions(R_a_b: Any, d_b: Any) -> Any:
    """Unit directions of frame b expressed in frame a: d_a = R_a_b d_b / |R_a_b d_b|.

    Directions rotate only (a translation does not move a direction) and are re-normalised.
    A zero direction gives NaN.

    Args:
        R_a_b: ``[..., 3, 3]`` rotations, or ``[..., 4, 4]`` transforms (rotation block used).
        d_b: ``[..., 3]`` directions.
    """
    xp = _xp(R_a_b, d_b)
    R = _asfloat(xp, R_a_b)
    d = _asfloat(xp, d_b)
    if R.shape[-2:] == (4, 4):
        R = R[..., :3, :3]
    if R.shape[-2:] != (3, 3):
        raise CameraError(
            f"transform_directions: R_a_b must have shape [..., 3, 3] or [..., 4, 4], got {R.shape}"
        )
    if d.shape[-1:] != (3,):
        raise CameraError(f"transform_directions: d_b must have shape [..., 3], got {d.shape}")
    if xp is np and R.ndim == 2:
        R4 = np.eye(4)
        R4[:3, :3] = R
        check_rigid(R4, "transform_directions: R_a_b")
        # scale first so that a direction of huge components (1e200) does not overflow to inf
        scale = np.max(np.abs(d), axis=-1, keepdims=True)
        d = d / np.where(scale > 0, scale, 1.0)
    d_a = (R @ d[..., None])[..., 0]
    norm = xp.linalg.norm(d_a, axis=-1, keepdims=True)
    return d_a / xp.where(norm > 0, norm, xp.nan)


def invert_transform(T_a_b: Any) -> Any:
    """T_b_a = T_a_b^-1 = [[R^T, -R^T t], [0, 1]] (rigid transforms only)."""
    xp = _xp(T_a_b)
    T = _asfloat(xp, T_a_b)
    _check_transform(T, "invert_transform")
    if xp is np and T.ndim == 2:
        check_rigid(T, "invert_transform: T_a_b")
    R_t = xp.swapaxes(T[..., :3, :3], -1, -2)
    t = -(R_t @ T[..., :3, 3][..., None])[..., 0]
    top = xp.concatenate([R_t, t[..., None]], axis=-1)
    bottom = xp.broadcast_to(xp.asarray([0.0, 0.0, 0.0, 1.0], dtype=T.dtype), T.shape[:-2] + (1, 4))
    return xp.concatenate([top, bottom], axis=-2)
