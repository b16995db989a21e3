"""Image checks, resizing and encoding for VLM requests, and the 0-1000 point conversion.

Point convention of Gemini: ``[y, x]`` normalised to 0-1000 over the image extent, so
``x / 1000 * W`` is a position along the image in pixel widths, with 0 at the left edge of
the first pixel. In the pixel-centre convention of this package (integers at pixel centres)
that position is ``u = x / 1000 * W - 0.5``.
"""

from __future__ import annotations

import hashlib
import io
import math
from collections.abc import Sequence

import numpy as np

from joinjax.errors import ShapeError  # a ValueError: callers catching ValueError still do

__all__ = [
    "check_image_rgb",
    "check_size",
    "resized_size",
    "resize_image",
    "encode_image",
    "normalized_to_pixel",
    "pixel_to_normalized",
    "sha256_hex",
]

_MIME = {"png": "image/png", "jpeg": "image/jpeg"}


def check_size(size: object, name: str = "size") -> tuple[int, int]:
    """``size`` as ``(width, height)`` Python ints, or `ShapeError` naming ``name``: a pair of
    whole numbers (ints, or floats without a fraction) in ``[1, MAX_IMAGE_SIDE]``."""
    from joinjax.camera import MAX_IMAGE_SIDE

    def side(v: object) -> int | None:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            return None
        if not (math.isfinite(v) and float(v).is_integer() and 1 <= v <= MAX_IMAGE_SIDE):
            return None
        return int(v)

    sides = [side(v) for v in size] if isinstance(size, (tuple, list)) and len(size) == 2 else [None]
    if None in sides:
        text = repr(size) if len(repr(size)) <= 60 else repr(size)[:57] + "..."
        raise ShapeError(f"{name} must be (width, height), two whole numbers of pixels in [1, {MAX_IMAGE_SIDE}], got {text}")
    return sides[0], sides[1]


def check_image_rgb(image_rgb: np.ndarray) -> tuple[int, int]:
    """Validate an ``[H, W, 3]`` uint8 RGB image and return its ``(width, height)``."""
    if not isinstance(image_rgb, np.ndarray):
        raise TypeError(f"image_rgb must be a numpy array, got {type(image_rgb).__name__}")
    if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
        raise ShapeError(
            f"image_rgb must be an [H, W, 3] uint8 RGB array, got shape {image_rgb.shape} "
            f"dtype {image_rgb.dtype}"
        )
    height, width = image_rgb.shape[:2]
    if width == 0 or height == 0:
        raise ShapeError(f"image_rgb is empty: shape {image_rgb.shape}")
    return int(width), int(height)


def resized_size(size: tuple[int, int], max_side: int | None) -> tuple[int, int]:
    """``(width, height)`` after shrinking so that the longer side is at most ``max_side``.

    Aspect ratio kept (each side rounded, at least 1 px); images already small enough, and
    ``max_side=None``, are left as they are. Never enlarges.
    """
    width, height = size
    if max_side is None or max(width, height) <= max_side:
        return width, height
    if max_side < 1:
        raise ShapeError(f"max_side must be >= 1 or None, got {max_side}")
    scale = max_side / max(width, height)
    return max(1, round(width * scale)), max(1, round(height * scale))


def resize_image(image_rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Resize an RGB image to ``(width, height)`` with Lanczos filtering (Pillow)."""
    from PIL import Image

    width, height = check_image_rgb(image_rgb)
    if (width, height) == tuple(size):
        return image_rgb
    resized = Image.fromarray(image_rgb).resize(tuple(size), Image.Resampling.LANCZOS)
    return np.asarray(resized, dtype=np.uint8)


def encode_image(image_rgb: np.ndarray, image_format: str = "png", jpeg_quality: int = 95) -> tuple[bytes, str]:
    """Encode an RGB image as PNG (lossless) or JPEG; returns ``(bytes, mime_type)``."""
    from PIL import Image

    check_image_rgb(image_rgb)
    fmt = image_format.lower()
    if fmt == "jpg":
        fmt = "jpeg"
    if fmt not in _MIME:
        raise ShapeError(f"image_format must be 'png' or 'jpeg', got {image_format!r}")
    buffer = io.BytesIO()
    pil = Image.fromarray(np.ascontiguousarray(image_rgb))
    if fmt == "png":
        pil.save(buffer, format="PNG")
    else:
        pil.save(buffer, format="JPEG", quality=int(jpeg_quality))
    return buffer.getvalue(), _MIME[fmt]


def normalized_to_pixel(
    point_yx: Sequence[float],
    sent_size: tuple[int, int],
    original_size: tuple[int, int] | None = None,
) -> tuple[float, float]:
    """``[y, x]`` in 0-1000 over the sent image -> ``(u, v)`` pixel of the original image.

    u_sent = x / 1000 * W_sent - 0.5, v_sent = y / 1000 * H_sent - 0.5 (pixel centres);
    then u = (u_sent + 0.5) * W_orig / W_sent - 0.5, likewise v: the resize maps the image
    extent onto itself, so pixel edges (not centres) scale by W_orig / W_sent.
    """
    y, x = (float(c) for c in point_yx)
    w_sent, h_sent = check_size(sent_size, "sent_size")
    w_orig, h_orig = check_size(original_size, "original_size") if original_size is not None else (w_sent, h_sent)
    u_sent = x / 1000.0 * w_sent - 0.5
    v_sent = y / 1000.0 * h_sent - 0.5
    u = (u_sent + 0.5) * (w_orig / w_sent) - 0.5
    v = (v_sent + 0.5) * (h_orig / h_sent) - 0.5
    return u, v


def pixel_to_normalized(uv: Sequence[float], size: tuple[int, int]) -> tuple[float, float]:
    """``(u, v)`` pixel of an image of ``size = (W, H)`` -> ``(y, x)`` in 0-1000 (floats).

    y = (v + 0.5) / H * 1000, x = (u + 0.5) / W * 1000 (the inverse of `normalized_to_pixel`).

    Raises:
        ShapeError: ``size`` is not two whole numbers in ``[1, MAX_IMAGE_SIDE]`` (names ``size``),
            or the pixel is not finite.
    """
    u, v = (float(c) for c in uv)
    width, height = check_size(size, "size")
    if not (math.isfinite(u) and math.isfinite(v)):
        raise ShapeError(f"pixel_to_normalized: pixel must be finite, got {(u, v)}")
    return (v + 0.5) / height * 1000.0, (u + 0.5) / width * 1000.0


def sha256_hex(data: bytes) -> str:
    """Hex SHA-256 of ``data`` (identifies the exact image bytes of a request)."""
    return hashlib.sha256(data).hexdigest()
