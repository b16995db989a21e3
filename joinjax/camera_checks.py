"""The checks of camera data: what counts as a pixel count, a real number, a rigid transform
and a depth image in metres, with the errors and limits they raise and use (`joinjax.camera`
re-exports the public ones: import them from there).
"""

from __future__ import annotations

import decimal
import math
import numbers
from typing import Any

import numpy as np

from joinjax.errors import JoinError

__all__ = [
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
#: largest |entry| accepted where `Intrinsics.from_matrix` needs a 0 (K[0,1], K[1,0], K[2,0],
#: K[2,1]), and largest |K[2,2] - 1|: a K written out in float32 or from an RQ decomposition passes
K_TOL = 1e-6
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


def _whole_number(value: Any) -> int | None:
    """``value`` as an int if it is a host number with a whole value (5, 5.0, np.int64(5), a 0-d
    array), else None (text, bools, None, arrays of several values, 5.5, NaN, inf, tracers)."""
    if _not_a_number(value) or isinstance(value, np.ndarray) and value.ndim:
        return None
    try:
        number = float(value)
    except Exception:  # noqa: BLE001 - a tracer, an object without __float__: not a count
        return None
    return int(number) if math.isfinite(number) and number.is_integer() else None


def _image_side(value: Any, name: str) -> int:
    """An image width or height: a whole number of pixels in [1, MAX_IMAGE_SIDE], or `CameraError`."""
    number = _whole_number(value)
    if number is None or not 1 <= number <= MAX_IMAGE_SIDE:
        raise CameraError(f"{name} must be a whole number of pixels in [1, {MAX_IMAGE_SIDE}], got {value!r:.40}")
    return number


def _real(value: Any, name: str) -> float:
    """A host real number (not text, None, a bool, complex, a container or an array of several
    values) as a float, or `CameraError` naming ``name``."""
    if _not_a_number(value) or isinstance(value, np.ndarray) and value.ndim or not _is_host_real(value):
        raise CameraError(f"{name} must be a number, got {value!r:.40}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise CameraError(f"{name} must be a number, got {value!r:.40}") from None


def _depth_array(depth: Any, name: str) -> np.ndarray:
    """``depth`` as a numpy array of bools, integers or floats (what each caller accepts of those
    is its own rule), or `CameraError`: ragged rows, text, bytes, complex or object values."""
    try:
        raw = np.asarray(depth)
    except (TypeError, ValueError, OverflowError):  # a ragged list of rows
        raise CameraError(f"{name}: expected an [H, W] float array of metres, got {type(depth).__name__} of rows of "
                          "different lengths") from None  # fmt: skip
    if raw.dtype.kind not in "biuf":  # text would be parsed as metres, complex lose its imaginary part
        raise CameraError(f"{name}: is {raw.dtype}, expected float metres")
    return raw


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
    (finite, > 0) value exceeds ``MAX_MEDIAN_DEPTH`` m (millimetres stored as floats); text,
    bytes, complex, object values and ragged rows. A float64 value beyond float32's range
    becomes inf (no depth), without a warning.
    """
    raw = _depth_array(depth, name)
    if raw.dtype.kind in "iub":
        raise CameraError(f"{name}: is {raw.dtype}, expected float metres (a uint16 D435 image is in "
                          "millimetres: pass depth * 0.001)")  # fmt: skip
    with np.errstate(over="ignore"):  # a float64 beyond float32's range becomes inf: no depth, no warning
        out = raw.astype(np.float32, copy=False)
    valid = out[np.isfinite(out) & (out > 0)]
    if valid.size and float(np.median(valid)) > MAX_MEDIAN_DEPTH:
        raise CameraError(f"{name}: median depth {float(np.median(valid)):.1f} m is implausible (> {MAX_MEDIAN_DEPTH} m); "
                          "is the image in millimetres? pass depth * 0.001")  # fmt: skip
    return out

