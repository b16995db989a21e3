"""The robustness wrappers inject exactly the noise they document (statistics of many draws)."""

import math

import numpy as np
import pytest

from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver, noisy_depth, perturb_direction, perturb_pixel
from joinjax.vlm import Annotation


@pytest.mark.parametrize("angle_deg", [0.0, 5.0, 30.0, 90.0])
def test_perturb_direction_turns_by_exactly_the_angle_toward_a_uniform_azimuth(angle_deg):
    rng = np.random.default_rng(1)
    d = np.array([0.3, -0.5, 0.81])
    d /= np.linalg.norm(d)
    out = np.array([perturb_direction(d, math.radians(angle_deg), rng) for _ in range(4000)])
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.degrees(np.arccos(np.clip(out @ d, -1, 1))), angle_deg, atol=1e-5)
    if angle_deg > 0:
        # the deviations are isotropic about d: their mean vanishes, each in-plane axis carries half
        dev = out - np.outer(out @ d, d)
        dev /= np.linalg.norm(dev, axis=1, keepdims=True)
        np.testing.assert_allclose(dev.mean(axis=0), 0.0, atol=0.05)
        e1 = np.cross(d, [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        assert abs(np.mean((dev @ e1) ** 2) - 0.5) < 0.03


def test_perturb_pixel_is_gaussian_and_stays_in_the_image():
    rng = np.random.default_rng(2)
    uv = np.array([[*perturb_pixel((320.0, 180.0), 5.0, 640, 360, rng)] for _ in range(5000)])
    np.testing.assert_allclose(uv.mean(axis=0), [320.0, 180.0], atol=0.3)
    np.testing.assert_allclose(uv.std(axis=0), 5.0, rtol=0.05)
    edge = np.array([perturb_pixel((0.0, 359.0), 50.0, 640, 360, rng) for _ in range(500)])
    assert edge[:, 0].min() >= -0.5 and edge[:, 1].max() <= 359.5


def test_depth_noise_grows_with_the_square_of_the_range():
    rng = np.random.default_rng(3)
    z = np.concatenate([np.full((100, 100), 0.5), np.full((100, 100), 2.0)], axis=1).astype(np.float32)
    z[0, 0] = 0.0  # a hole stays a hole
    out = noisy_depth(z, rng, depth_std=0.01)
    r_near = (out[:, :100] - 0.5)[1:].ravel()
    r_far = (out[:, 100:] - 2.0).ravel()
    assert abs(r_near.std() / 0.25 - 0.01) < 0.001  # sigma(z) = 0.01 z^2
    assert abs(r_far.std() / 4.0 - 0.01) < 0.001
    assert abs(r_far.mean()) < 0.002 and out[0, 0] == 0.0 and np.all(out[z > 0] > 0)


@pytest.mark.parametrize("fraction", [0.05, 0.3])
def test_depth_holes_cover_the_requested_fraction_in_square_blobs(fraction):
    rng = np.random.default_rng(4)
    z = np.ones((240, 320), np.float32)
    out = noisy_depth(z, rng, hole_fraction=fraction, hole_size=8)
    holes = out == 0
    assert fraction <= holes.mean() < fraction + 64 / holes.size + 1e-9
    # blobs, not salt: a hole pixel has hole neighbours
    inner = holes[1:-1, 1:-1] & holes[:-2, 1:-1] | holes[1:-1, 1:-1] & holes[2:, 1:-1]
    assert inner.sum() > 0.7 * holes[1:-1, 1:-1].sum()


class _Fixed:
    def __init__(self, ann):
        self.ann = ann

    def annotate(self, image_rgb, task, *, refine_description=None):
        return self.ann


def test_noisy_annotator_moves_pixel_and_turns_directions():
    d_lin, d_ang = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
    ann = Annotation(image_size=(640, 360), mode="same_object", target_pixel=(300.0, 200.0), target_description="x",
                     motion_type="balanced", d_cam_linear=d_lin, d_cam_angular=d_ang)
    noisy = NoisyAnnotator(_Fixed(ann), NoiseConfig(angle_deg=20.0, pixel_std=3.0), np.random.default_rng(5))
    pix, ang_l, ang_a = [], [], []
    for _ in range(800):
        out = noisy.annotate(np.zeros((360, 640, 3), np.uint8), "t")
        pix.append(out.target_pixel)
        ang_l.append(math.degrees(math.acos(np.clip(np.dot(out.d_cam_linear, d_lin), -1, 1))))
        ang_a.append(math.degrees(math.acos(np.clip(np.dot(out.d_cam_angular, d_ang), -1, 1))))
        assert out.motion_type == ann.motion_type and out.mode == ann.mode
    np.testing.assert_allclose(ang_l, 20.0, atol=1e-4)
    np.testing.assert_allclose(ang_a, 20.0, atol=1e-4)
    pix = np.array(pix)
    np.testing.assert_allclose(pix.mean(axis=0), [300.0, 200.0], atol=0.4)
    np.testing.assert_allclose(pix.std(axis=0), 3.0, rtol=0.1)
    assert noisy.calls == 800
    # no noise: the very same annotation
    assert NoisyAnnotator(_Fixed(ann), NoiseConfig(), np.random.default_rng(0)).annotate(None, "t") is ann


class _World:
    def __init__(self):
        self.rgb = np.zeros((4, 6, 3), np.uint8)

    def observe(self, q=None):
        import dataclasses

        @dataclasses.dataclass(frozen=True)
        class Obs:
            rgb: np.ndarray
            depth: np.ndarray

        return Obs(self.rgb, np.full((4, 6), 1.0, np.float32))


def test_noisy_observer_keeps_the_image_so_the_oracle_still_recognises_it():
    world = _World()
    obs = NoisyObserver(world, NoiseConfig(depth_std=0.05), np.random.default_rng(6))()
    assert obs.rgb is world.rgb
    assert not np.allclose(obs.depth, 1.0)


def test_noise_config_rejects_bad_levels():
    with pytest.raises(ValueError, match="angle_deg"):
        NoiseConfig(angle_deg=-1)
    with pytest.raises(ValueError, match="hole_fraction"):
        NoiseConfig(hole_fraction=1.0)
