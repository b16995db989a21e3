"""Pinhole camera maths: closed forms, round trips, robust depth, frames, numpy == jax."""

from __future__ import annotations

import math
import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax.camera import (
    CameraError,
    DepthError,
    Intrinsics,
    check_depth_image,
    deproject,
    deproject_pixel,
    invert_transform,
    project,
    robust_depth,
    transform_directions,
    transform_points,
)

D435 = Intrinsics(fx=909.15, fy=908.42, cx=652.7, cy=367.1, width=1280, height=720)


def rotation(axis, angle):
    """Rodrigues: R = I + sin(a) [k]x + (1 - cos(a)) [k]x^2."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def transform(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def look_at(p_world_cam, p_world_target):
    """T_world_cam of an optical-frame camera at p_world_cam looking at p_world_target (world z up)."""
    z = p_world_target - p_world_cam
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])  # image right
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # image down
    return transform(np.stack([x, y, z], axis=1), p_world_cam)


# ------------------------------------------------------------------------------ intrinsics
def test_from_fov_closed_form():
    intr = Intrinsics.from_fov(640, 480, fovy_deg=90.0)
    assert intr.fy == pytest.approx(240.0) and intr.fx == pytest.approx(240.0)
    assert (intr.cx, intr.cy) == (319.5, 239.5)
    # A ray at the top edge of the field of view lands on the top edge of the image extent.
    np.testing.assert_allclose(project([0.0, -1.0, 1.0], intr), [319.5, -0.5], atol=1e-12)
    np.testing.assert_allclose(project([0.0, 1.0, 1.0], intr), [319.5, 479.5], atol=1e-12)
    wide = Intrinsics.from_fov(640, 480, fovy_deg=60.0, fovx_deg=90.0)
    assert wide.fx == pytest.approx(320.0) and wide.fy == pytest.approx(240.0 / math.tan(math.radians(30)))
    np.testing.assert_array_equal(Intrinsics.from_matrix(intr.K, 640, 480).K, intr.K)


@pytest.mark.parametrize("kwargs", [dict(fx=0.0), dict(fy=-1.0), dict(fx=math.nan), dict(width=0)])
def test_invalid_intrinsics_are_refused(kwargs):
    with pytest.raises(ValueError):
        Intrinsics(**{**dict(fx=500.0, fy=500.0, cx=320.0, cy=240.0, width=640, height=480), **kwargs})


def test_project_closed_form_and_behind_the_camera():
    np.testing.assert_allclose(project([0.1, -0.2, 2.0], D435), [909.15 * 0.05 + 652.7, 908.42 * -0.1 + 367.1])
    np.testing.assert_allclose(project([0.0, 0.0, 1.0], D435), [D435.cx, D435.cy])
    assert np.isnan(project([0.0, 0.0, -1.0], D435)).all()
    assert np.isnan(project([0.0, 0.0, 0.0], D435)).all()


# ------------------------------------------------------------------------------ round trips
pixels = st.tuples(st.floats(-0.5, 1279.5), st.floats(-0.5, 719.5))
depths = st.floats(0.1, 10.0)


@settings(max_examples=200, deadline=None)
@given(uv=pixels, z=depths)
def test_deproject_then_project_is_the_identity(uv, z):
    p_cam = deproject(np.array(uv), z, D435)
    assert p_cam[2] == pytest.approx(z)
    np.testing.assert_allclose(project(p_cam, D435), uv, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(p=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.05, 20)))
def test_project_then_deproject_is_the_identity(p):
    p_cam = np.array(p)
    np.testing.assert_allclose(deproject(project(p_cam, D435), p_cam[2], D435), p_cam, atol=1e-9)


@pytest.mark.parametrize("batch", [(), (5,), (2, 3)])
def test_batch_shapes_and_numpy_equals_jax(batch):
    rng = np.random.default_rng(1)
    p_cam = np.concatenate([rng.uniform(-1, 1, batch + (2,)), rng.uniform(0.5, 4, batch + (1,))], axis=-1)
    uv = project(p_cam, D435)
    assert uv.shape == batch + (2,) and uv.dtype == np.float64
    uv_jax = jax.jit(project)(jnp.asarray(p_cam), D435)  # Intrinsics is a pytree
    assert isinstance(uv_jax, jax.Array)
    np.testing.assert_allclose(np.asarray(uv_jax), uv, rtol=1e-5)
    back = jax.jit(deproject)(uv_jax, jnp.asarray(p_cam[..., 2]), D435)
    np.testing.assert_allclose(np.asarray(back), p_cam, rtol=1e-5, atol=1e-5)


def test_jax_vmap_over_intrinsics_and_grad_of_projection():
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), D435, Intrinsics.from_fov(1280, 720, 42.0))
    uv = jax.vmap(project, in_axes=(None, 0))(jnp.array([0.1, 0.2, 2.0]), stacked)
    assert uv.shape == (2, 2)
    # d u / d x = fx / z
    du_dx = jax.grad(lambda p: project(p, D435)[0])(jnp.array([0.1, 0.2, 2.0]))
    np.testing.assert_allclose(np.asarray(du_dx), [D435.fx / 2.0, 0.0, -D435.fx * 0.1 / 4.0], rtol=1e-6)


# ------------------------------------------------------------------------------ robust depth
def test_median_ignores_holes_and_flyers():
    depth = np.full((20, 30), 1.5)
    depth[8:13, 13:18] = [
        [0.0, np.nan, 1.20, 1.21, np.inf],
        [1.19, 0.0, 1.20, 1.22, 0.0],
        [1.18, 1.20, 0.0, 1.20, 9.5],  # 9.5 m flyer, kept (valid) but outvoted
        [np.nan, 1.21, 1.20, -1.0, 1.19],
        [0.05, 1.20, 1.20, 1.23, 25.0],  # 0.05 m < min_depth, 25 m > max_depth
    ]
    valid = [1.20, 1.21, 1.19, 1.20, 1.22, 1.18, 1.20, 1.20, 9.5, 1.21, 1.20, 1.19, 1.20, 1.20, 1.23]
    assert robust_depth(depth, (15.0, 10.0), window=5) == pytest.approx(np.median(valid))
    with pytest.raises(DepthError, match="0 of 1 values"):
        robust_depth(depth, (15.0, 10.0), window=1)  # the centre pixel alone is a hole
    p = deproject_pixel(depth, (15.2, 9.8), Intrinsics(50.0, 50.0, 14.5, 9.5, 30, 20), window=5)
    z = np.median(valid)
    np.testing.assert_allclose(p, [z * 0.7 / 50.0, z * 0.3 / 50.0, z])


def test_window_one_and_nearest_pixel():
    depth = np.arange(1, 13, dtype=float).reshape(3, 4)  # depth[v, u]
    assert robust_depth(depth, (2.4, 1.4), window=1, min_depth=0) == depth[1, 2]
    assert robust_depth(depth, (2.6, 1.6), window=1, min_depth=0, max_depth=20) == depth[2, 3]


def test_window_is_clipped_at_the_border():
    depth = np.full((10, 10), 3.0)
    depth[0, 0], depth[0, 1], depth[1, 0] = 1.0, 1.0, 1.0  # corner 2x2: three 1.0 and one 3.0
    assert robust_depth(depth, (0.0, 0.0), window=3) == 1.0


def test_all_hole_window_raises_depth_error_naming_pixel_window_and_count():
    depth = np.full((40, 60), 2.0)
    depth[15:26, 25:36] = np.where(np.random.default_rng(0).random((11, 11)) < 0.5, 0.0, np.nan)
    with pytest.raises(DepthError) as info:
        deproject_pixel(depth, (30.0, 20.0), Intrinsics.from_fov(60, 40, 60.0), window=7)
    err = info.value
    message = str(err)
    assert "(u=30.0, v=20.0)" in message and "7x7" in message and "0 of 49" in message
    assert (err.pixel, err.window, err.n_valid) == ((30.0, 20.0), 7, 0)
    # A larger window reaches valid depth.
    assert deproject_pixel(depth, (30.0, 20.0), Intrinsics.from_fov(60, 40, 60.0), window=13)[2] == 2.0


def test_depth_error_for_pixels_off_the_image_and_bad_windows():
    depth = np.ones((10, 10))
    with pytest.raises(DepthError, match="outside the 10x10"):
        robust_depth(depth, (10.6, 3.0))
    with pytest.raises(ValueError, match="odd"):
        robust_depth(depth, (3.0, 3.0), window=4)


def test_depth_scale_for_millimetre_images():
    depth_mm = np.full((5, 5), 1234, dtype=np.uint16)
    assert robust_depth(depth_mm, (2, 2), depth_scale=0.001) == pytest.approx(1.234)


# ------------------------------------------------------------------------------ frames
@pytest.mark.parametrize("batch", [(), (5,), (2, 3)])
def test_transform_points_and_directions_against_the_formula(batch):
    rng = np.random.default_rng(2)
    R = rotation(rng.normal(size=3), 1.1)
    T_a_b = transform(R, [0.3, -2.0, 0.7])
    p_b = rng.normal(size=batch + (3,))
    np.testing.assert_allclose(transform_points(T_a_b, p_b), p_b @ R.T + [0.3, -2.0, 0.7], atol=1e-12)
    d_b = 3.0 * rng.normal(size=batch + (3,))
    d_a = transform_directions(T_a_b, d_b)  # 4x4 accepted, translation ignored
    np.testing.assert_allclose(d_a, transform_directions(R, d_b), atol=1e-15)
    expected = d_b @ R.T
    np.testing.assert_allclose(d_a, expected / np.linalg.norm(expected, axis=-1, keepdims=True), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d_a, axis=-1), 1.0, atol=1e-12)
    # jax agrees
    np.testing.assert_allclose(np.asarray(jax.jit(transform_points)(jnp.asarray(T_a_b), jnp.asarray(p_b))),
                               transform_points(T_a_b, p_b), atol=1e-6)


def test_invert_transform_and_batched_transforms():
    rng = np.random.default_rng(3)
    Ts = np.stack([transform(rotation(rng.normal(size=3), a), rng.normal(size=3)) for a in (0.3, 2.0, 3.1)])
    np.testing.assert_allclose(invert_transform(Ts) @ Ts, np.broadcast_to(np.eye(4), (3, 4, 4)), atol=1e-12)
    p = rng.normal(size=(3, 3))
    np.testing.assert_allclose(transform_points(invert_transform(Ts), transform_points(Ts, p)), p, atol=1e-12)
    np.testing.assert_allclose(np.asarray(invert_transform(jnp.asarray(Ts))), invert_transform(Ts), atol=1e-6)


def test_zero_direction_gives_nan_and_bad_shapes_are_named():
    assert np.isnan(transform_directions(np.eye(3), [0.0, 0.0, 0.0])).all()
    with pytest.raises(ValueError, match="p_b"):
        transform_points(np.eye(4), [1.0, 2.0])
    with pytest.raises(ValueError, match="R_a_b"):
        transform_directions(np.eye(2), [1.0, 2.0, 3.0])


# ------------------------------------------------------------------------------ the whole chain
def render_plane_depth(intr, T_world_cam, n_world, c):
    """z-depth image of the plane n . p = c seen by the camera (ray casting, exact)."""
    u, v = np.meshgrid(np.arange(intr.width, dtype=float), np.arange(intr.height, dtype=float))
    rays_cam = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], axis=-1)
    R, t = T_world_cam[:3, :3], T_world_cam[:3, 3]
    denom = rays_cam @ (R.T @ n_world)
    with np.errstate(divide="ignore"):
        z = (c - n_world @ t) / denom
    return np.where(z > 0, z, 0.0)


D435_COLOR = dict(width=1280, height=720, fovy_deg=42.0)  # D435 colour stream, about 69 x 42 deg


def board_scene(seed, view):
    """A tilted board seen by a D435-like head camera, its depth image with 30 % holes."""
    rng = np.random.default_rng(seed)
    intr = Intrinsics.from_fov(**D435_COLOR)
    distance, height = {"close": (0.6, 1.1), "wide": (1.5, 1.3)}[view]
    p_world_target = np.array([distance, 0.0, 0.75]) + rng.uniform(-0.1, 0.1, 3)
    p_world_cam = np.array([0.0, 0.0, height]) + rng.uniform(-0.05, 0.05, 3)
    T_world_cam = look_at(p_world_cam, p_world_target + rng.uniform(-0.05, 0.05, 3))
    n_world = np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.15, 0.15, 3)
    n_world /= np.linalg.norm(n_world)
    depth = render_plane_depth(intr, T_world_cam, n_world, n_world @ p_world_target)
    holes = rng.random(depth.shape) < 0.3  # 30 % missing, as on a real D435 frame
    depth[holes] = rng.choice([0.0, np.nan], size=holes.sum())
    return rng, intr, T_world_cam, n_world, p_world_target, depth


# The window median is exact only up to the depth change across the window's offset from uv:
# at 0.6 m (the close-range Phase 3 view) that stays below 3 mm over 300 random scenes; at
# 1.5 m, seen at about 20 degrees to a table, one pixel spans several millimetres of depth and
# the error reaches 16 mm (Phase 2 only needs centimetres).
@pytest.mark.parametrize("view, bound_m", [("close", 0.005), ("wide", 0.020)])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_world_point_to_pixel_to_world_point(seed, view, bound_m):
    _, intr, T_world_cam, _, p_world_target, depth = board_scene(seed, view)
    T_cam_world = invert_transform(T_world_cam)
    uv = project(transform_points(T_cam_world, p_world_target), intr)
    assert intr.contains(uv)
    p_world = transform_points(T_world_cam, deproject_pixel(depth, uv, intr, window=5))
    assert np.linalg.norm(p_world - p_world_target) < bound_m


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_direction_from_depth_back_to_the_world_within_1_degree(seed):
    rng, intr, T_world_cam, n_world, p_world_target, depth = board_scene(seed, "close")
    T_cam_world = invert_transform(T_world_cam)
    d_world = np.cross(n_world, rng.normal(size=3))  # a direction along the board
    d_world /= np.linalg.norm(d_world)
    p_cam_ends = [
        deproject_pixel(depth, project(transform_points(T_cam_world, p), intr), intr)
        for p in (p_world_target, p_world_target + 0.2 * d_world)
    ]
    d_world_est = transform_directions(T_world_cam[:3, :3], p_cam_ends[1] - p_cam_ends[0])
    assert math.degrees(math.acos(np.clip(d_world_est @ d_world, -1.0, 1.0))) < 1.0
    # A camera-frame direction (what the VLM gives) goes to the world and back exactly.
    d_cam = transform_directions(T_cam_world, d_world)
    np.testing.assert_allclose(transform_directions(T_world_cam, d_cam), d_world, atol=1e-12)


@pytest.mark.parametrize("field,value", [("fx", "600"), ("cy", b"17.5"), ("width", "64"), ("height", None),
                                         ("width", 64.0 + 0j), ("cx", None)])  # fmt: skip
def test_intrinsics_given_text_or_none_are_refused_naming_the_field(field, value):
    # these skipped every check (only numbers and tracers are checked) and failed later, far away
    fields = dict(fx=100.0, fy=100.0, cx=31.5, cy=17.5, width=64, height=36)
    with pytest.raises(CameraError, match=f"Intrinsics.{field}"):
        Intrinsics(**{**fields, field: value})


# ------------------------------------------------------------------------------ review s18 (A7 A8 A9 A12 A14)
def _k(**entries):
    """D435's K with some entries changed: ``_k(k20=31.5)`` sets K[2, 0]."""
    K = D435.K.copy()
    for key, value in entries.items():
        K[int(key[1]), int(key[2])] = value
    return K


@pytest.mark.parametrize("K, entry", [(D435.K.T, "K[2,0]"), (_k(k01=50.0), "K[0,1]"), (_k(k10=3.0), "K[1,0]"),
                                      (_k(k21=1e-3), "K[2,1]"), (2.0 * D435.K, "K[2,2]"), (_k(k22=np.nan), "K[2,2]"),
                                      (_k(k01=np.inf), "K[0,1]"), (_k(k00=np.nan), "K[0,0]")],
                         ids=["transposed", "skew", "K10", "K21", "scaled 2x", "nan K22", "inf skew", "nan fx"])  # fmt: skip
def test_from_matrix_refuses_a_transposed_skewed_or_unnormalised_K_naming_the_entry(K, entry):
    # only K[0,0], K[1,1], K[0,2], K[1,2] were read: a transposed K became cx = cy = 0 (p* ~0.8 m off)
    with pytest.raises(CameraError, match=re.escape(f"from_matrix: {entry}")):
        Intrinsics.from_matrix(K, 1280, 720)


def test_from_matrix_keeps_a_float32_K_and_refuses_text_or_bools():
    # float32 storage rounds fx, cx but keeps the zeros and the 1 exact: accepted, equal to a float32 round trip
    K32 = Intrinsics.from_matrix(D435.K.astype(np.float32), 1280, 720)
    np.testing.assert_array_equal(K32.K, D435.K.astype(np.float32).astype(np.float64))
    for K in (D435.K.astype(str), np.eye(3, dtype=bool), [[1, 0, 0], [0, 1, 0], [0, 0, 1j]]):
        with pytest.raises(CameraError, match="from_matrix: K must be a 3x3 matrix of numbers"):
            Intrinsics.from_matrix(K, 1280, 720)


@pytest.mark.parametrize("value", [np.array([np.nan]), np.array([600.0, np.nan]), np.zeros((0,)),
                                   np.array([[600.0, 0.5], [600.0, 600.0]]), np.array([[-5.0]])],
                         ids=["[nan]", "a batch with a nan", "empty", "2x2 with 0.5 px", "[[-5]]"])  # fmt: skip
def test_numpy_array_intrinsics_are_checked_not_stored_unchecked(value):
    # a 1-D numpy array skipped every check: fx=[nan] was stored and deproject gave NaN of shape [1, 3]
    with pytest.raises(CameraError, match="Intrinsics.fx"):
        Intrinsics(value, 600.0, 31.5, 23.5, 64, 48)


def test_a_one_value_numpy_array_becomes_a_float_and_deprojects_like_one():
    K = Intrinsics(np.array([600.0]), np.array([[500.0]]), 31.5, 23.5, 64, 48)
    assert (type(K.fx), type(K.fy), K.fx, K.fy) == (float, float, 600.0, 500.0)
    # p = z ((u - cx) / fx, (v - cy) / fy, 1), by hand
    np.testing.assert_allclose(deproject([1.5, 2.5], 2.0, K), [2.0 * -30.0 / 600.0, 2.0 * -21.0 / 500.0, 2.0])


def test_a_numpy_batch_of_intrinsics_is_checked_value_by_value_and_a_jax_batch_still_jits_vmaps_and_differentiates():
    # the exemption from the checks is for jax values (a batch stacked with jnp, jit's outputs,
    # tracers); a numpy batch was stored unchecked, NaN included: now every value is checked
    K2 = Intrinsics.from_fov(1280, 720, 42.0)
    host = jax.tree_util.tree_map(lambda *x: np.stack(x), D435, K2)
    np.testing.assert_array_equal(host.fx, [D435.fx, K2.fx])
    fields = dict(fx=host.fx, fy=host.fy, cx=host.cx, cy=host.cy, width=1280, height=720)
    for field, bad in (("fx", np.nan), ("cy", 720.0), ("cx", -1.0)):  # cx on [-0.5, 1279.5], cy on [-0.5, 719.5]
        with pytest.raises(CameraError, match=f"Intrinsics.{field}: every value of a batch must be finite and in"):
            Intrinsics(**{**fields, field: np.array([getattr(D435, field), bad])})
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), D435, K2)
    back = jax.device_get(stacked)  # a vmapped batch brought to the host: numpy leaves, checked and kept
    np.testing.assert_allclose(back.fx, [D435.fx, K2.fx], rtol=1e-6)
    p = jnp.array([0.1, 0.2, 2.0])
    uv = jax.jit(jax.vmap(project, in_axes=(None, 0)))(p, stacked)
    np.testing.assert_allclose(np.asarray(uv), [project(np.asarray(p), D435), project(np.asarray(p), K2)], rtol=1e-5)
    scaled = jax.jit(lambda k: jax.tree_util.tree_map(lambda x: 0.5 * x, k))(D435)  # rebuilt from jax arrays
    assert isinstance(scaled.fx, jax.Array) and float(scaled.fx) == pytest.approx(D435.fx / 2, rel=1e-6)
    du_dcx = jax.grad(lambda k: project(p, k)[0])(D435).cx  # u = fx x / z + cx: du/dcx = 1
    assert float(du_dcx) == pytest.approx(1.0)
    back = jax.device_get(jax.device_put(D435))  # 0-d numpy leaves: made floats again, and checked
    assert type(back.fx) is float and back.fx == pytest.approx(D435.fx, rel=1e-6)


@pytest.mark.parametrize("kw, field", [(dict(width=640.5), "width"), (dict(height=math.nan), "height"),
                                       (dict(width=math.inf), "width"), (dict(height=0), "height"),
                                       (dict(width=True), "width"), (dict(height=np.array([480])), "height")])  # fmt: skip
def test_from_fov_refuses_sizes_that_are_not_whole_pixels_naming_them(kw, field):
    # 640.5 was truncated to 640 (with cx from 640.5); NaN and inf gave ValueError / OverflowError
    with pytest.raises(CameraError, match=f"from_fov: {field} must be a whole number of pixels"):
        Intrinsics.from_fov(**{**dict(width=640, height=480, fovy_deg=60.0), **kw})
    # whole numbers of other types are sizes: made ints
    K = Intrinsics.from_fov(640.0, np.int64(480), 90.0)
    assert (K.width, K.height, type(K.width), type(K.height)) == (640, 480, int, int)
    assert (K.fy, K.cx, K.cy) == (pytest.approx(240.0), 319.5, 239.5)  # (H / 2) / tan(45 deg), (W - 1) / 2


def test_depth_beyond_float32_is_no_depth_without_a_warning():
    depth = np.full((5, 5), 1e39)  # float64, above float32's 3.4e38
    depth[2, 2] = 1.25
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "overflow encountered in cast" was a RuntimeWarning
        out = check_depth_image(depth)
        assert out.dtype == np.float32 and np.isposinf(out[0, 0]) and out[2, 2] == 1.25
        assert robust_depth(out, (2, 2), window=5, max_depth=np.inf) == 1.25  # the cast's inf is no depth
        with pytest.raises(DepthError, match="0 of 1 values"):  # 1e300 m x 1e10 overflows float64: inf, not valid
            robust_depth(np.full((3, 3), 1e300), (1, 1), window=1, depth_scale=1e10, max_depth=np.inf)


BAD_DEPTH_ARGS = [
    (dict(window=5.5), "window"), (dict(window="5"), "window"), (dict(window=True), "window"),
    (dict(window=math.nan), "window"), (dict(uv=None), "uv"), (dict(uv=(1, 2, 3)), "uv"), (dict(uv=("1", "2")), "uv"),
    (dict(uv=(True, False)), "uv"), (dict(depth_scale=-1.0), "depth_scale"), (dict(depth_scale="0.001"), "depth_scale"),
    (dict(depth_scale=math.nan), "depth_scale"), (dict(depth_scale=True), "depth_scale"),
    (dict(min_depth="0.1"), "min_depth"), (dict(max_depth=None), "max_depth"), (dict(min_depth=2.0, max_depth=1.0), "min_depth"),
    (dict(depth_image=np.full((8, 8), "1.5")), "depth_image"), (dict(depth_image=np.full((8, 8), 1.5 + 2j)), "depth_image"),
    (dict(depth_image=np.ones((8, 8), bool), depth_scale=0.001), "depth image is bool"), (dict(depth_image=[[1.5] * 8] * 7 + [[1.5]]), "depth_image"),
]  # fmt: skip


@pytest.mark.parametrize("kw, name", BAD_DEPTH_ARGS, ids=[",".join(f"{k}={v!r:.12}" for k, v in kw.items()) for kw, _ in BAD_DEPTH_ARGS])
@pytest.mark.parametrize("call", ["robust_depth", "deproject_pixel"])
def test_depth_reading_arguments_of_the_wrong_type_are_camera_errors_naming_them(call, kw, name):
    # window=5.0 sliced with a float (TypeError), None / 3 values gave numpy errors, text was parsed as
    # metres, a complex image lost its imaginary part, a negative scale read -D as D
    args = dict(depth_image=np.full((8, 8), 1.5), uv=(3.0, 4.0), window=3, min_depth=0.1, max_depth=10.0, depth_scale=1.0)
    args.update(kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(CameraError, match=f"{call}: {re.escape(name)}"):
            if call == "robust_depth":
                robust_depth(args.pop("depth_image"), args.pop("uv"), **args)
            else:
                deproject_pixel(args.pop("depth_image"), args.pop("uv"), Intrinsics(8.0, 8.0, 3.5, 3.5, 8, 8),
                                args.pop("window"), **args)  # fmt: skip


def test_a_whole_float_window_reads_like_the_integer_one():
    depth = np.arange(1.0, 50.0).reshape(7, 7)
    assert robust_depth(depth, (3, 3), window=3.0, max_depth=100) == robust_depth(depth, (3, 3), window=3, max_depth=100)
    assert robust_depth(depth, (3, 3), window=3.0, max_depth=100) == np.median(depth[2:5, 2:5])
