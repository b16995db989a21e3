"""Issue 5's round trip on the simulated depth camera (Phase 1's geometry):

world point -> oracle pixel -> depth deprojection (median window) -> world point, within 5 mm;
world direction -> oracle camera-frame vector -> world direction, within 1 degree.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from joinjax.camera import deproject_pixel, transform_directions, transform_points
from joinjax.scene import OracleAnnotator
from joinjax.vlm import AnnotationError, MotionType

from .conftest import SCENES, SEEDS

TOL_M = 5e-3
TOL_DEG = 1.0


def with_truth(world, **changes):
    """The same world (model, camera) with its ground truth changed."""
    return dataclasses.replace(world, truth=dataclasses.replace(world.truth, **changes))


def roundtrip_point(world, obs, obj, part, p_world, rgbd=None) -> np.ndarray | None:
    """p_world -> oracle pixel -> 5 x 5 median depth -> world point; None when ``rgbd`` shows
    the window straddling an occlusion edge (other geoms than the part's in it: the median
    then mixes surfaces, which is not what the round trip measures)."""
    truth = dict(target_object=obj, target_part=part, p_world_target=np.asarray(p_world))
    ann = OracleAnnotator(with_truth(world, **truth)).for_view(obs).annotate(obs.rgb, obs.task)
    if rgbd is not None:
        u, v = np.round(ann.uv).astype(int)
        window = rgbd.segmentation[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3].ravel()
        if any(g < 0 or rgbd.labels[g] != f"{obj}/{part}" for g in window):
            return None
    p_cam = deproject_pixel(obs.depth, ann.uv, obs.intrinsics, window=5)
    return transform_points(obs.T_world_cam, p_cam)


@pytest.mark.parametrize("name,seed", [(s, seed) for s in ("box_lift", "tray_lift") for seed in SEEDS])
def test_surface_target_round_trip(get_world, get_obs, name, seed):
    """These scenes' targets lie on a face the summon view sees."""
    w, obs = get_world(name, seed), get_obs(name, seed)
    ann = OracleAnnotator(w).annotate(obs.rgb, obs.task)
    p = transform_points(obs.T_world_cam, deproject_pixel(obs.depth, ann.uv, obs.intrinsics))
    assert np.linalg.norm(p - w.truth.p_world_target) < TOL_M


def facing_points(world, obs):
    """Surface points of the objects that face the camera: on every upright cylinder the point at
    mid-height toward the camera; on every box the centre of each vertical face (at least
    3.5 x 3.5 cm) turned toward the camera by less than 60 degrees."""
    m, d = world.model, world.data
    cam = obs.T_world_cam[:3, 3]
    out = []
    for obj in world.objects.values():
        for part, g in ((part, g) for part, ids in obj.geom_ids.items() for g in ids):
            c, R, size = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
            to_cam = cam - c
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
                if size[0] < 0.02 or size[1] < 0.025 or abs(R[2, 2]) < 0.99:
                    continue
                u = to_cam.copy()
                u[2] = 0
                out.append((obj.name, part, m.geom(g).name, c + size[0] * u / np.linalg.norm(u)))
            elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                for k in range(3):
                    n = R[:, k] * np.sign(R[:, k] @ to_cam)
                    face = [size[j] for j in range(3) if j != k]
                    if abs(n[2]) > 0.1 or min(face) < 0.0175 or n @ to_cam < 0.5 * np.linalg.norm(to_cam):
                        continue
                    out.append((obj.name, part, f"{m.geom(g).name}[{k}]", c + size[k] * n))
    return out


@pytest.mark.parametrize("name", SCENES)
def test_facing_surface_points_round_trip(get_world, get_capture, name):
    checked = 0
    for seed in SEEDS:
        w, (obs, rgbd) = get_world(name, seed), get_capture(name, seed)
        for obj, part, geom, p in facing_points(w, obs):
            try:
                p_back = roundtrip_point(w, obs, obj, part, p, rgbd)
            except AnnotationError:  # outside this view, or hidden (e.g. behind the anchor's hand)
                continue
            if p_back is None:  # partly hidden: an occlusion edge within the depth window
                continue
            assert np.linalg.norm(p_back - p) < TOL_M, (seed, geom, np.linalg.norm(p_back - p))
            checked += 1
    assert checked >= 2


@pytest.mark.parametrize("name", SCENES)
def test_deprojected_target_is_the_surface_in_front_of_it(get_world, get_obs, name):
    """p* from the oracle pixel and the depth lies on the target part, toward the camera."""
    w, obs = get_world(name, 0), get_obs(name, 0)
    ann = OracleAnnotator(w).annotate(obs.rgb, obs.task)
    p = transform_points(obs.T_world_cam, deproject_pixel(obs.depth, ann.uv, obs.intrinsics))
    m = w.model
    size = max(float(np.max(m.geom_size[g][:2] if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX else np.min(m.geom_size[g])))
               for g in w.target_object.geom_ids[w.truth.target_part])  # fmt: skip
    err = p - w.truth.p_world_target
    assert np.linalg.norm(err) < size + TOL_M
    to_cam = obs.T_world_cam[:3, 3] - w.truth.p_world_target
    assert err @ to_cam >= -TOL_M * np.linalg.norm(to_cam)


@pytest.mark.parametrize("name,seed", [(s, seed) for s in SCENES for seed in SEEDS])
def test_task_directions_round_trip(get_world, get_obs, name, seed):
    w, obs = get_world(name, seed), get_obs(name, seed)
    ann = OracleAnnotator(w).annotate(obs.rgb, obs.task)
    R_world_cam = obs.T_world_cam[:3, :3]
    for d_cam, d_world in ((ann.d_cam_linear, w.truth.d_world_linear), (ann.d_cam_angular, w.truth.d_world_angular)):
        if d_world is None:
            continue
        back = transform_directions(R_world_cam, np.asarray(d_cam))
        assert np.degrees(np.arccos(np.clip(back @ d_world, -1, 1))) < TOL_DEG


def test_random_directions_round_trip(get_world, get_obs):
    rng = np.random.default_rng(5)
    w, obs = get_world("pour", 1), get_obs("pour", 1)
    for _ in range(50):
        lin, ang = rng.normal(size=(2, 3))
        lin, ang = lin / np.linalg.norm(lin), ang / np.linalg.norm(ang)
        wt = with_truth(w, motion_type=MotionType.BALANCED, d_world_linear=lin, d_world_angular=ang)
        ann = OracleAnnotator(wt).for_view(obs).annotate(obs.rgb, obs.task)
        for d_cam, d_world in ((ann.d_cam_linear, lin), (ann.d_cam_angular, ang)):
            back = transform_directions(obs.T_world_cam, np.asarray(d_cam))
            assert np.degrees(np.arccos(np.clip(back @ d_world, -1, 1))) < TOL_DEG
