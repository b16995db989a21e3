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
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

# the checks of camera data live in camera_checks; the public ones are this module's API too
from joinjax.camera_checks import (
    K_TOL,
    MAX_FOCAL_PX,
    MAX_IMAGE_SIDE,
    MAX_MEDIAN_DEPTH,
    MIN_FOCAL_PX,
    PIXEL_SLACK,
    RIGID_TOL,
    CameraError,
    DepthError,
    _depth_array,
    _image_side,
    _is_concrete_number,
    _is_host_real,
    _not_a_number,
    _real,
    _scalar_like,
    _whole_number,
    check_depth_image,
    check_rigid,
)

__all__ = [
    "Intrinsics",
    "DepthError",
    "CameraError",
    "check_rigid",
    "check_depth_image",
    "MIN_FOCAL_PX",
    "MAX_FOCAL_PX",
    "MAX_IMAGE_SIDE",
    "RIGID_TOL",
    "MAX_MEDIAN_DEPTH",
    "K_TOL",
    "PIXEL_SLACK",
    "project",
    "deproject",
    "robust_depth",
    "deproject_pixel",
    "transform_points",
    "transform_directions",
    "invert_transform",
]



@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, OpenCV convention: u = fx x / z + cx, v = fy y / z + cy.

    A jax pytree: ``fx, fy, cx, cy`` are leaves (traceable), ``width, height`` are static.

    Host values are checked on construction (`CameraError` naming the field): a number, finite,
    fx and fy in [MIN_FOCAL_PX, MAX_FOCAL_PX], cx and cy on the image; a numpy array of one
    value (0-d, shape [1], [1, 1]) becomes a float, a numpy array of several values (a batch
    brought to the host, ``jax.device_get`` of a vmapped one) is kept and every value checked.
    jax values (tracers, jax arrays) are kept unchecked, because jax rebuilds the pytree with
    whatever leaves it computes; `Observation` checks them.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        # Host numbers are checked; a scalar-like one (a 0-d or one-value numpy array, Decimal,
        # Fraction) is made a float first, a numpy array of several values checked value by value. jax
        # values (tracers, arrays, sentinels: jax rebuilds the pytree with them, a gradient's
        # leaves are any numbers) are not checked here; `Observation` checks them. Text, None,
        # bools and containers are refused rather than failing far away.
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if _not_a_number(value):
                raise CameraError(f"Intrinsics.{name} must be a number of pixels, got {value!r:.40}")
            if isinstance(value, np.ndarray) and value.size != 1:
                continue  # a batch on the host (jax.device_get of a vmapped one): checked value by value below
            if isinstance(value, np.ndarray) or _scalar_like(value):
                try:
                    object.__setattr__(self, name, float(value.reshape(()) if isinstance(value, np.ndarray) else value))
                except (TypeError, ValueError, OverflowError):
                    raise CameraError(f"Intrinsics.{name} must be a number of pixels, got {value!r:.40}") from None
        for name in ("width", "height"):  # static: always the caller's values, made Python ints
            object.__setattr__(self, name, _image_side(getattr(self, name), f"Intrinsics.{name}"))
        self._check_host_batch()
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

    def _check_host_batch(self) -> None:
        """The range checks of `__post_init__` on the numpy arrays of several values among fx, fy,
        cx, cy (a batch of intrinsics brought to the host: every value is checked, NaN refused)."""
        limits = {"fx": (MIN_FOCAL_PX, MAX_FOCAL_PX), "fy": (MIN_FOCAL_PX, MAX_FOCAL_PX),
                  "cx": (-0.5, self.width - 0.5), "cy": (-0.5, self.height - 0.5)}  # fmt: skip
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not (isinstance(value, np.ndarray) and value.size != 1):
                continue
            with np.errstate(invalid="ignore"):
                bad = ~(np.isfinite(value) & (value >= lo) & (value <= hi))
            if value.size == 0 or bad.any():
                got = "no values" if value.size == 0 else f"{value[bad].ravel()[0]} (of {int(bad.sum())} of {value.size})"
                raise CameraError(f"Intrinsics.{name}: every value of a batch must be finite and in [{lo:g}, {hi:g}] px, "
                                  f"got {got}")  # fmt: skip

    @classmethod
    def from_fov(
        cls, width: int, height: int, fovy_deg: float, fovx_deg: float | None = None
    ) -> Intrinsics:
        """Intrinsics of an ideal camera (principal point at the image centre).

        fy = (H / 2) / tan(fovy / 2); fx = (W / 2) / tan(fovx / 2), or fx = fy (square pixels)
        when ``fovx_deg`` is None, as for a MuJoCo camera (which specifies ``fovy``).
        cx = (W - 1) / 2, cy = (H - 1) / 2 in the pixel-centre convention of this module.

        Raises:
            CameraError: ``width`` / ``height`` not a whole number of pixels in [1,
                MAX_IMAGE_SIDE] (640.5 is refused, not truncated), a field of view not a number
                in (0, 180) degrees.
        """
        width = _image_side(width, "Intrinsics.from_fov: width")
        height = _image_side(height, "Intrinsics.from_fov: height")
        for name, value in (("fovy_deg", fovy_deg), ("fovx_deg", fovx_deg)):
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
        return cls(fx, fy, (width - 1) / 2.0, (height - 1) / 2.0, width, height)

    @classmethod
    def from_matrix(cls, K: Any, width: int, height: int) -> Intrinsics:
        """Intrinsics from a 3x3 camera matrix ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``.

        Every entry is checked, not only the four read: ``K[1,0]``, ``K[2,0]``, ``K[2,1]`` must
        be 0 (|x| <= K_TOL) and ``K[2,2]`` 1 (a transposed K has cx, cy in its bottom row; a
        K scaled by s must be divided by ``K[2,2]`` first). The skew ``K[0,1]`` must be 0 too:
        this model has no skew term (u = fx x / z + cx), and dropping one would move every
        pixel by skew * y / z; calibrate without skew (OpenCV's default).

        Raises:
            CameraError: naming the entry (``K[i,j]``) that is not finite or breaks that form,
                or the `Intrinsics` field whose value is implausible.
        """
        raw = K
        try:
            A = np.asarray(K)
        except (TypeError, ValueError, OverflowError):
            A = None
        if A is None or A.dtype.kind not in "iuf":  # float64 would parse text and bools
            got = f"{A.dtype} values" if A is not None else f"{type(raw).__name__} {raw!r:.40}"
            raise CameraError(f"Intrinsics.from_matrix: K must be a 3x3 matrix of numbers (int or float), got {got}")
        if A.shape != (3, 3):
            raise CameraError(f"Intrinsics.from_matrix: K must be 3x3, got shape {A.shape}")
        A = A.astype(np.float64)
        bad = np.argwhere(~np.isfinite(A))
        if bad.size:
            i, j = (int(c) for c in bad[0])
            raise CameraError(f"Intrinsics.from_matrix: K[{i},{j}] = {A[i, j]} is not finite")
        hint = {(0, 1): "this pinhole model has no skew; calibrate without skew (OpenCV's default)",
                (1, 0): "K must be upper triangular: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]",
                (2, 0): "is K transposed? its bottom row must be [0, 0, 1]",
                (2, 1): "is K transposed? its bottom row must be [0, 0, 1]"}  # fmt: skip
        for (i, j), why in hint.items():
            if abs(A[i, j]) > K_TOL:
                raise CameraError(f"Intrinsics.from_matrix: K[{i},{j}] = {A[i, j]:g} must be 0; {why}")
        if abs(A[2, 2] - 1.0) > K_TOL:
            raise CameraError(f"Intrinsics.from_matrix: K[2,2] = {A[2, 2]:g} must be 1; divide K by K[2,2] "
                              "(a homogeneous scale) or check that it is a camera matrix")  # fmt: skip
        return cls(float(A[0, 0]), float(A[1, 1]), float(A[0, 2]), float(A[1, 2]), width, height)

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

    Args:
        depth_image: ``[H, W]`` floats (metres times ``depth_scale``), or integers with a
            ``depth_scale`` other than 1; not bools, text or complex.
        uv: the pixel ``(u, v)``: two real numbers.
        window: an odd whole number >= 1 (pixels).
        min_depth, max_depth: real numbers (m), ``min_depth <= max_depth``.
        depth_scale: a finite real number > 0.

    Raises:
        CameraError: an argument of the wrong type or value, naming it.
        DepthError: the pixel is not finite or off the image, or the patch holds no valid depth.
    """
    return _robust_depth("robust_depth", depth_image, uv, window, min_depth, max_depth, depth_scale)


def _pixel(uv: Any, name: str) -> np.ndarray:
    """``uv`` as a float64 [2] array, or `CameraError` (text, bools, None, not 2 values)."""
    try:
        raw = np.asarray(uv)
    except (TypeError, ValueError, OverflowError):
        raw = None
    if raw is None or raw.dtype.kind not in "iuf" or raw.size != 2:
        raise CameraError(f"{name} must be a pixel (u, v) of 2 real numbers, got {uv!r:.60}")
    return raw.astype(np.float64).reshape(2)


def _robust_depth(where: str, depth_image: Any, uv: Any, window: Any, min_depth: Any, max_depth: Any,
                  depth_scale: Any) -> float:  # fmt: skip
    """`robust_depth`, its arguments checked with messages that start with ``where``."""
    depth_image = _depth_array(depth_image, f"{where}: depth_image")
    depth_scale = _real(depth_scale, f"{where}: depth_scale")
    if not (math.isfinite(depth_scale) and depth_scale > 0):
        raise CameraError(f"{where}: depth_scale must be finite and > 0 (metres per unit of the image), got {depth_scale}")
    if depth_image.dtype.kind == "b":
        raise CameraError(f"{where}: depth image is bool, expected float metres (or integers with a depth_scale)")
    if depth_image.dtype.kind in "iu" and depth_scale == 1.0:
        raise CameraError(f"{where}: depth image is {depth_image.dtype} with depth_scale=1 (read as metres); "
                          "a uint16 D435 image is in millimetres: pass depth_scale=0.001")  # fmt: skip
    if depth_image.ndim != 2:
        raise CameraError(f"{where}: depth_image must be [H, W], got shape {depth_image.shape}")
    size = _whole_number(window)
    if size is None or size < 1 or size % 2 == 0:
        raise CameraError(f"{where}: window must be an odd integer >= 1, got {window!r:.40}")
    window = size
    min_depth, max_depth = _real(min_depth, f"{where}: min_depth"), _real(max_depth, f"{where}: max_depth")
    if math.isnan(min_depth) or math.isnan(max_depth) or min_depth > max_depth:
        raise CameraError(f"{where}: min_depth must be <= max_depth (m), got min_depth={min_depth}, max_depth={max_depth}")
    height, width = depth_image.shape
    u, v = (float(c) for c in _pixel(uv, f"{where}: uv"))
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
    with np.errstate(over="ignore"):  # a raw value times the scale beyond float64 is inf: not valid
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
        CameraError: ``intrinsics`` not an `Intrinsics`, a depth image of another size, or an
            argument `robust_depth` refuses (naming it).
        DepthError: see `robust_depth`.
    """
    if not isinstance(intrinsics, Intrinsics):
        raise CameraError(f"deproject_pixel: intrinsics must be a joinjax.camera.Intrinsics, got "
                          f"{type(intrinsics).__name__}")  # fmt: skip
    depth_image = _depth_array(depth_image, "deproject_pixel: depth_image")
    if depth_image.shape != (intrinsics.height, intrinsics.width):
        raise CameraError(
            f"deproject_pixel: depth image is {depth_image.shape[::-1]} (W, H) but the "
            f"intrinsics are for {intrinsics.width}x{intrinsics.height}"
        )
    p_uv = _pixel(uv, "deproject_pixel: uv")
    z = _robust_depth("deproject_pixel", depth_image, p_uv, window, min_depth, max_depth, depth_scale)
    return np.asarray(deproject(p_uv, z, intrinsics))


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
