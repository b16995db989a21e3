"""Robustness axes: what a real VLM and a real depth camera get wrong, injected in simulation.

Four independent noise sources, each a sweep axis of `joinjax eval` (``noise.*``):

* ``angle_deg`` (VLM direction error): each camera-frame direction the annotator returns
  (``d_cam_linear``, ``d_cam_angular``) is turned by EXACTLY ``angle_deg`` about an axis drawn
  uniformly on the circle perpendicular to it (`perturb_direction`), so the sweep value is the
  angular error itself, not a standard deviation:  d' = cos(a) d + sin(a) u,  u _|_ d uniform.
* ``pixel_std`` (VLM pointing error): the target pixel of every annotation (wide view and close
  view independently) moves by an isotropic Gaussian, du, dv ~ N(0, pixel_std^2) (pixels),
  clipped into the image.
* ``depth_std`` (depth noise): on every valid pixel, z' = z + N(0, (depth_std z^2)^2): a
  stereo camera's error grows with the square of the range; ``depth_std`` is the standard
  deviation at 1 m (metres). Values stay > 0.
* ``hole_fraction`` (depth holes): square holes of ``hole_size`` pixels (D435 holes come in
  blobs, not single pixels) at uniform positions set depth to 0 ("no depth", as the camera
  reports it) until at least ``hole_fraction`` of the image has none.

Every draw comes from a `numpy.random.Generator` the caller seeds (the trial seed and a
per-source stream id), so a trial is reproducible and the sources do not share a stream.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "NoiseConfig",
    "NoisyAnnotator",
    "NoisyObserver",
    "noisy_depth",
    "perturb_direction",
    "perturb_pixel",
]


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Noise levels (all 0: the oracle's exact answers and the ray-cast depth as rendered)."""

    angle_deg: float = 0.0
    pixel_std: float = 0.0
    depth_std: float = 0.0
    hole_fraction: float = 0.0
    hole_size: int = 8

    def __post_init__(self):
        if not 0.0 <= self.angle_deg <= 180.0:
            raise ValueError(f"noise.angle_deg must be in [0, 180] degrees, got {self.angle_deg}")
        if self.pixel_std < 0 or self.depth_std < 0:
            raise ValueError("noise.pixel_std and noise.depth_std must be >= 0")
        if not 0.0 <= self.hole_fraction < 1.0:
            raise ValueError(f"noise.hole_fraction must be in [0, 1), got {self.hole_fraction}")
        if self.hole_size < 1:
            raise ValueError(f"noise.hole_size must be >= 1 pixel, got {self.hole_size}")

    @property
    def annotation_noise(self) -> bool:
        return self.angle_deg > 0 or self.pixel_std > 0

    @property
    def depth_noise(self) -> bool:
        return self.depth_std > 0 or self.hole_fraction > 0


def perturb_direction(d, angle_rad: float, rng: np.random.Generator) -> np.ndarray:
    """``d`` (any non-zero 3-vector, normalised) turned by exactly ``angle_rad`` toward a
    direction u drawn uniformly on the unit circle perpendicular to d:
    d' = cos(angle) d + sin(angle) u."""
    d = np.asarray(d, np.float64)
    d = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    psi = rng.uniform(0.0, 2.0 * math.pi)
    u = math.cos(psi) * e1 + math.sin(psi) * e2
    out = math.cos(angle_rad) * d + math.sin(angle_rad) * u
    return out / np.linalg.norm(out)


def perturb_pixel(uv, std: float, width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """(u, v) + N(0, std^2 I), clipped into the image [-0.5, W - 0.5] x [-0.5, H - 0.5]."""
    uv = np.asarray(uv, np.float64) + (rng.normal(0.0, std, 2) if std > 0 else 0.0)
    return np.clip(uv, [-0.5, -0.5], [width - 0.5, height - 0.5])


def noisy_depth(depth, rng: np.random.Generator, depth_std: float = 0.0, hole_fraction: float = 0.0,
                hole_size: int = 8) -> np.ndarray:  # fmt: skip
    """A noisy copy of a z-depth image (0 = no depth): see the module docstring."""
    depth = np.array(depth, dtype=np.float32, copy=True)
    valid = np.isfinite(depth) & (depth > 0)
    if depth_std > 0:
        z = depth[valid].astype(np.float64)
        noisy = z + rng.normal(0.0, 1.0, z.shape) * depth_std * z**2
        depth[valid] = np.maximum(noisy, 1e-3).astype(np.float32)
    if hole_fraction > 0:
        H, W = depth.shape
        holes = np.zeros((H, W), bool)
        target = hole_fraction * H * W
        s = int(hole_size)
        for _ in range(100 * int(math.ceil(H * W / s**2)) + 1):  # bounded; ends long before
            if holes.sum() >= target:
                break
            v, u = int(rng.integers(0, max(H - s, 0) + 1)), int(rng.integers(0, max(W - s, 0) + 1))
            holes[v : v + s, u : u + s] = True
        depth[holes] = 0.0
    return depth


class NoisyAnnotator:
    """Wraps an annotator (the oracle, usually): each answer's directions and pixel get noise.

    The wrapped annotator is called as usual; the returned `joinjax.vlm.Annotation` is rebuilt
    with its target pixel moved (`perturb_pixel`) and its directions turned (`perturb_direction`).
    ``calls`` counts the annotations made (tests read the injected noise back from ``last``).
    """

    def __init__(self, inner, noise: NoiseConfig, rng: np.random.Generator):
        self.inner = inner
        self.noise = noise
        self.rng = rng
        self.calls = 0
        self.last = None

    def annotate(self, image_rgb, task, *, refine_description=None):
        ann = self.inner.annotate(image_rgb, task, refine_description=refine_description)
        self.calls += 1
        if not self.noise.annotation_noise:
            self.last = ann
            return ann
        width, height = ann.image_size
        update = {}
        if self.noise.pixel_std > 0:
            uv = perturb_pixel(ann.target_pixel, self.noise.pixel_std, width, height, self.rng)
            update["target_pixel"] = (float(uv[0]), float(uv[1]))
        if self.noise.angle_deg > 0:
            a = math.radians(self.noise.angle_deg)
            for key in ("d_cam_linear", "d_cam_angular"):
                d = getattr(ann, key)
                if d is not None:
                    update[key] = tuple(float(c) for c in perturb_direction(d, a, self.rng))
        data = ann.model_dump()
        data.update(update)
        out = type(ann)(**data)
        self.last = out
        return out


class NoisyObserver:
    """``observe(q)`` of a `joinjax.scene.World` with depth noise and holes (`noisy_depth`).

    The RGB image is the world's own array, so the oracle still recognises the view.
    """

    def __init__(self, world, noise: NoiseConfig, rng: np.random.Generator):
        self.world = world
        self.noise = noise
        self.rng = rng

    def __call__(self, q_complement=None):
        obs = self.world.observe(q_complement)
        if not self.noise.depth_noise:
            return obs
        depth = noisy_depth(obs.depth, self.rng, self.noise.depth_std, self.noise.hole_fraction, self.noise.hole_size)
        return dataclasses.replace(obs, depth=depth)
