"""The ray-cast head camera: known depths on constructed geometry, point cloud, head aiming."""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml

from joinjax.camera import Intrinsics, deproject, project, transform_points, invert_transform
from joinjax.scene import DEFAULT_INTRINSICS, RGBD, aim_head, build_world, render, scenes_dir

PROBE_FACE_X = -1.9  # east face of the probe box
PROBE_Y, PROBE_Z = (1.2, 1.8), (1.0, 1.6)
WALL_FACE_X = -2.6  # inner face of the west wall


@pytest.fixture(scope="module")
def probe_world():
    """box_lift's room with the Stretch at (-1.2, 1.5) facing -x, head level, in front of a box
    whose east face is the plane x = -1.9 (and the west wall x = -2.6 behind it)."""
    data = yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())
    data["room"]["obstacles"] = [o for o in data["room"]["obstacles"] if o["name"] != "floor_lamp"]
    data["room"]["obstacles"].append(
        {"name": "probe", "kind": "furniture", "geoms": [{"shape": "box", "size": [0.2, 0.6, 0.6], "pos": [-2.0, 1.5, 1.3]}]}
    )
    data["summon"] = {"base": {"xy": [-1.2, 1.5], "yaw_deg": 180}, "look_at": None,
                      "joints": {"joint_head_pan": 0.0, "joint_head_tilt": 0.0}}  # fmt: skip
    return build_world(data, seed=None)


@pytest.fixture(scope="module")
def probe_rgbd(probe_world) -> RGBD:
    return probe_world.render()


def plane_depth(rgbd: RGBD, x_plane: float) -> np.ndarray:
    """[H, W] analytic z-depth of the plane x = x_plane along every pixel's ray."""
    K = rgbd.intrinsics
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    d_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)], axis=-1)
    d_world = d_cam @ rgbd.T_world_cam[:3, :3].T
    return (x_plane - rgbd.T_world_cam[0, 3]) / d_world[..., 0]


def test_depth_of_a_box_face_at_known_distance(probe_rgbd):
    rgbd = probe_rgbd
    assert rgbd.depth.dtype == np.float32 and rgbd.depth.shape == (360, 640)
    expected = plane_depth(rgbd, PROBE_FACE_X)
    # where the analytic ray meets the face well inside its rectangle, the camera sees the probe
    K = rgbd.intrinsics
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    d_world = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(u.shape)], -1) @ rgbd.T_world_cam[:3, :3].T
    hit = rgbd.T_world_cam[:3, 3] + expected[..., None] * d_world
    inside = (hit[..., 1] > PROBE_Y[0] + 0.01) & (hit[..., 1] < PROBE_Y[1] - 0.01) & (hit[..., 2] > PROBE_Z[0] + 0.01) & (hit[..., 2] < PROBE_Z[1] - 0.01)
    assert inside.sum() > 10000
    assert np.all(rgbd.mask("room/probe")[inside])
    np.testing.assert_allclose(rgbd.depth[inside], expected[inside], atol=1e-3)
    # the centre pixel: the camera is level, so the depth is the horizontal distance to the face
    c = rgbd.depth[int(K.cy), int(K.cx) + 1]
    assert abs(c - (rgbd.T_world_cam[0, 3] - PROBE_FACE_X)) < 2e-3
    # and the wall behind it, around the probe
    wall = rgbd.mask("room/wall_west")
    assert wall.sum() > 1000
    np.testing.assert_allclose(rgbd.depth[wall], plane_depth(rgbd, WALL_FACE_X)[wall], atol=1e-3)


def test_point_cloud_deprojects_back_to_the_box_face(probe_rgbd):
    rgbd = probe_rgbd
    on_probe = rgbd.mask("room/probe")[rgbd.pixels[:, 1], rgbd.pixels[:, 0]]
    pts = rgbd.points_world[on_probe]
    np.testing.assert_allclose(pts[:, 0], PROBE_FACE_X, atol=1e-3)
    assert np.all((pts[:, 1] > PROBE_Y[0] - 1e-3) & (pts[:, 1] < PROBE_Y[1] + 1e-3))
    assert np.all((pts[:, 2] > PROBE_Z[0] - 1e-3) & (pts[:, 2] < PROBE_Z[1] + 1e-3))
    # the cloud is the deprojection of (pixel, depth) in both frames
    depth = rgbd.depth[rgbd.pixels[:, 1], rgbd.pixels[:, 0]]
    p_cam = deproject(rgbd.pixels.astype(float), depth, rgbd.intrinsics)
    np.testing.assert_allclose(rgbd.points_cam, p_cam, atol=1e-5)
    np.testing.assert_allclose(rgbd.points_world, transform_points(rgbd.T_world_cam, p_cam), atol=1e-5)
    # and projects back onto its pixels
    uv = project(transform_points(invert_transform(rgbd.T_world_cam), rgbd.points_world), rgbd.intrinsics)
    np.testing.assert_allclose(uv, rgbd.pixels, atol=1e-3)


def test_no_hit_is_zero_depth_and_no_label(probe_world):
    K = Intrinsics.from_fov(64, 48, fovy_deg=40.0)
    q = probe_world.q_complement.copy()
    q[9] = 0.79  # head tilted up as far as it goes: part of the view is above the walls
    rgbd = render(probe_world, q, K, max_depth=1.0)  # only the probe is within 1 m
    assert (rgbd.depth == 0).any() and (rgbd.depth > 0).any()
    np.testing.assert_array_equal(rgbd.depth == 0, rgbd.segmentation < 0)
    assert len(rgbd.points_world) == int((rgbd.depth > 0).sum())
    assert np.all(rgbd.rgb[rgbd.depth == 0] == rgbd.rgb[rgbd.depth == 0][0])  # background colour


def test_camera_pose_is_the_stretch_fk(probe_world):
    q = probe_world.q_complement.copy()
    q[:3] = [-1.0, 1.2, 2.9]
    rgbd = render(probe_world, q, Intrinsics.from_fov(32, 18, fovy_deg=42.5, fovx_deg=69.4))
    p, R = (np.asarray(a) for a in probe_world.complement.fk(q, "camera_color_optical_frame"))
    np.testing.assert_allclose(rgbd.T_world_cam[:3, 3], p, atol=1e-6)
    np.testing.assert_allclose(rgbd.T_world_cam[:3, :3], R, atol=1e-6)


def test_default_intrinsics_are_a_d435_colour_stream():
    K = DEFAULT_INTRINSICS
    assert (K.width, K.height) == (640, 360)
    assert abs(2 * np.degrees(np.arctan(K.width / 2 / K.fx)) - 69.4) < 1e-9
    assert abs(2 * np.degrees(np.arctan(K.height / 2 / K.fy)) - 42.5) < 1e-9


def test_render_is_fast(get_world):
    w = get_world("stir_pot", 0)
    w.render()  # warm caches
    t = time.perf_counter()
    w.render()
    assert time.perf_counter() - t < 1.0


def test_self_and_head_geoms(get_world):
    w = get_world("box_lift", 0)
    q = w.q_complement.copy()
    q[8], q[9] = -1.5708, -1.2  # look down at the own arm side
    q[4], q[5] = 0.3, 0.0  # arm out, wrist straight: the gripper below the camera
    seen = render(w, q, Intrinsics.from_fov(160, 90, fovy_deg=42.5, fovx_deg=69.4))
    assert seen.mask("complement").any()
    unseen = render(w, q, Intrinsics.from_fov(160, 90, fovy_deg=42.5, fovx_deg=69.4), include_self=False)
    assert not unseen.mask("complement").any()
    head_ids = [w.model.geom(f"complement/{n}").id for n in ("col_head", "col_head_pan", "col_head_tilt")]
    assert not np.isin(seen.segmentation, head_ids).any()


@pytest.mark.parametrize("point", [(0.0, 0.0, 0.75), (-0.5, 0.3, 1.5), (0.4, -0.3, 0.0), "below"])
def test_aim_head_puts_the_point_on_the_optical_axis(get_world, point):
    w = get_world("box_lift", 0)
    q0 = w.q_complement
    if point == "below":  # straight under the camera: beyond the tilt limit
        point = tuple(w.T_world_camera(q0)[:2, 3]) + (0.0,)
        q = aim_head(w, q0, np.array(point))
        assert q[9] == w.complement.lower[9]
        return
    q = aim_head(w, q0, np.array(point))
    assert np.all(w.complement.within_limits(q))
    changed = np.flatnonzero(q != q0)
    assert set(changed.tolist()) <= {8, 9}
    T = w.T_world_camera(q)
    p_cam = T[:3, :3].T @ (np.asarray(point) - T[:3, 3])
    assert p_cam[2] > 0
    uv = project(p_cam, DEFAULT_INTRINSICS)
    np.testing.assert_allclose(uv, [DEFAULT_INTRINSICS.cx, DEFAULT_INTRINSICS.cy], atol=0.05)


def test_aim_head_turns_around(get_world):
    w = get_world("box_lift", 0)
    q0 = w.q_complement
    behind = w.T_world_camera(q0)[:3, 3] - 2.0 * w.T_world_camera(q0)[:3, 2]
    behind[2] = 0.8
    q = aim_head(w, q0, behind)
    T = w.T_world_camera(q)
    p_cam = T[:3, :3].T @ (behind - T[:3, 3])
    assert p_cam[2] > 0 and np.hypot(p_cam[0], p_cam[1]) / p_cam[2] < 1e-4


def _same_frame(a: RGBD, b: RGBD) -> bool:
    fields = ("rgb", "depth", "segmentation", "T_world_cam", "points_world", "points_cam", "pixels")
    return all(getattr(a, f).dtype == getattr(b, f).dtype and np.array_equal(getattr(a, f), getattr(b, f)) for f in fields)


def test_world_render_memo_is_the_fresh_render_and_follows_every_input():
    """`World.render` reuses a frame only for the very same inputs: each result equals a fresh
    `depth.render` (no memo), after a head move, an anchor move, a moved or recoloured geom."""
    world = build_world("pour", seed=1)
    q = world.q_complement.copy()
    a = world.render(q)
    assert world.render(q.copy()) is a, "the same view is not cast again"
    assert _same_frame(a, render(world, q))
    with pytest.raises(ValueError):
        a.depth[0, 0] = 1.0  # the shared frame is read-only
    q2 = q.copy()
    q2[-1] += 0.05  # head tilt
    b = world.render(q2)
    assert b is not a and _same_frame(b, render(world, q2)) and not _same_frame(a, b)
    assert world.render(q, include_self=False) is not a
    assert _same_frame(world.render(q, include_self=False), render(world, q, include_self=False))

    tgt = world.target_object.all_geom_ids[0]
    seen = a.segmentation == tgt
    assert seen.any(), "the target is in view"
    world.model.geom_rgba[tgt, :3] = [1.0, 0.0, 0.0]
    c = world.render(q)
    assert c is not a and _same_frame(c, render(world, q)) and not np.array_equal(c.rgb, a.rgb)
    world.model.geom_pos[tgt, 2] += 0.05
    d = world.render(q)
    assert d is not c and _same_frame(d, render(world, q)) and not np.array_equal(d.depth, c.depth)
    qa = np.asarray(world.q_anchor, np.float64).copy()
    world.q_anchor = qa + 0.3
    e = world.render(q)
    assert e is not d and _same_frame(e, render(world, q))
    world.q_anchor = qa
    assert _same_frame(world.render(q), d)
