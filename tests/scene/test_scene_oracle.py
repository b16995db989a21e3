"""The oracle annotator: the ground truth as exactly what Phase 1 returns, or the VLM's errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from joinjax.camera import invert_transform, project, transform_directions, transform_points
from joinjax.scene import OracleAnnotator
from joinjax.vlm import Annotation, AnnotationError, Annotator

from .conftest import SCENES, SEEDS


@pytest.mark.parametrize("name,seed", [(s, seed) for s in SCENES for seed in SEEDS])
def test_oracle_annotates_the_summon_view(get_world, get_capture, name, seed):
    w, (obs, rgbd) = get_world(name, seed), get_capture(name, seed)
    oracle = OracleAnnotator(w)
    assert isinstance(oracle, Annotator)
    ann = oracle.annotate(obs.rgb, obs.task)
    assert isinstance(ann, Annotation)
    t = w.truth
    assert ann.mode == t.mode and ann.motion_type == t.motion_type and ann.target_description == t.description
    assert ann.image_size == obs.image_size
    T_cam_world = invert_transform(obs.T_world_cam)
    np.testing.assert_allclose(ann.uv, project(transform_points(T_cam_world, t.p_world_target), obs.intrinsics), atol=1e-9)
    for got, d_world in ((ann.d_cam_linear, t.d_world_linear), (ann.d_cam_angular, t.d_world_angular)):
        if d_world is None:
            assert got is None
        else:
            np.testing.assert_allclose(got, T_cam_world[:3, :3] @ d_world, atol=1e-12)
    # the pixel shows the target part (the ray cast image agrees with the projection)
    assert rgbd.label_at(ann.uv).split("/")[0] == t.target_object
    assert all(obs.intrinsics.contains(np.asarray(p)) for p in ann.trajectory_px)
    # JSON round trip: the unit directions are renormalised on validation, which may move
    # their last bit; everything else is exact
    back = Annotation.model_validate_json(ann.model_dump_json())
    for key in ("d_cam_linear", "d_cam_angular"):
        a, b = getattr(ann, key), getattr(back, key)
        assert (a is None) == (b is None) and (a is None or np.allclose(a, b, rtol=0, atol=1e-15))
    assert back.model_copy(update={"d_cam_linear": ann.d_cam_linear, "d_cam_angular": ann.d_cam_angular}) == ann


def test_box_lift_pixel_is_on_the_left_side(get_world, get_capture):
    obs, rgbd = get_capture("box_lift", 0)
    ann = OracleAnnotator(get_world("box_lift", 0)).annotate(obs.rgb, "Help lift the box onto the cutting board")
    assert rgbd.label_at(ann.uv) == "box/left_side"


def test_unknown_image_is_an_annotation_error(get_world, get_obs):
    w, obs = get_world("pour", 0), get_obs("pour", 0)
    with pytest.raises(AnnotationError) as info:
        OracleAnnotator(w).annotate(np.zeros_like(obs.rgb), obs.task)
    assert info.value.field == "image_rgb"


def test_an_equal_copy_or_a_bound_view_is_recognised(get_world, get_obs):
    w, obs = get_world("pour", 0), get_obs("pour", 0)
    a = OracleAnnotator(w).annotate(obs.rgb.copy(), obs.task)
    b = OracleAnnotator(w).for_view(obs).annotate(np.zeros_like(obs.rgb), obs.task)
    assert a == b
    with pytest.raises(AnnotationError) as info:
        OracleAnnotator(w, view=obs).annotate(np.zeros((10, 10, 3), np.uint8), obs.task)
    assert info.value.field == "image_rgb"


def test_wrong_task_is_an_annotation_error(get_world, get_obs):
    w, obs = get_world("pour", 0), get_obs("pour", 0)
    with pytest.raises(AnnotationError) as info:
        OracleAnnotator(w).annotate(obs.rgb, "Help open the jar")
    assert info.value.field == "task"


def test_target_outside_the_image_is_a_target_pixel_error(get_world):
    w = get_world("open_bottle", 0)
    q = w.aim_head(w.T_world_camera()[:3, 3] + np.array([0.0, 3.0, -0.5]))  # look away, to the north
    obs = w.observe(q)
    with pytest.raises(AnnotationError, match="outside the image|behind the camera") as info:
        OracleAnnotator(w).annotate(obs.rgb, obs.task)
    assert info.value.field == "target_pixel"


def test_target_behind_the_user_is_occluded(get_world):
    """Seen from behind the wheelchair, the user's torso hides the bottle's lid."""
    w = get_world("open_bottle", 0)
    q = w.q_complement.copy()
    q[:3] = [0.0, -2.05, np.pi / 2]
    q = w.aim_head(w.truth.p_world_target, q)
    obs = w.observe(q)
    with pytest.raises(AnnotationError, match="occluded: 'user'") as info:
        OracleAnnotator(w).annotate(obs.rgb, obs.task)
    assert info.value.field == "target_pixel"
    ann = OracleAnnotator(w, check_occlusion=False).annotate(obs.rgb, obs.task)
    assert obs.intrinsics.contains(ann.uv)


def test_target_facing_away_is_occluded(get_world, get_obs):
    """A point on the far side of the pot's wall: the near wall is hit well before it."""
    w, obs = get_world("stir_pot", 0), get_obs("stir_pot", 0)
    pot = w.objects["pot"].T_world_object
    away = pot[:3, 3] - obs.T_world_cam[:3, 3]
    away[2] = 0
    p = pot[:3, 3] + 0.11 * away / np.linalg.norm(away) + np.array([0, 0, 0.07])
    truth = dataclasses.replace(w.truth, target_object="pot", target_part="rim", p_world_target=p)
    oracle = OracleAnnotator(dataclasses.replace(w, truth=truth)).for_view(obs)
    with pytest.raises(AnnotationError, match="faces away"):
        oracle.annotate(obs.rgb, obs.task)


def test_refine_description_is_accepted(get_world, get_obs):
    w, obs = get_world("stir_pot", 0), get_obs("stir_pot", 0)
    a = OracleAnnotator(w).annotate(obs.rgb, obs.task)
    b = OracleAnnotator(w).annotate(obs.rgb, obs.task, refine_description=a.target_description)
    assert a == b


def test_observation_fields(get_world, get_obs):
    w, obs = get_world("tray_lift", 1), get_obs("tray_lift", 1)
    np.testing.assert_array_equal(obs.q_anchor, w.q_anchor)
    np.testing.assert_array_equal(obs.T_world_anchor_base, w.T_world_anchor_base)
    np.testing.assert_array_equal(obs.q_complement, w.q_complement)
    assert obs.rgb.dtype == np.uint8 and obs.rgb.shape == (360, 640, 3)
    assert obs.depth.dtype == np.float32 and obs.depth.shape == (360, 640)
    assert obs.task == w.task
    np.testing.assert_allclose(obs.T_world_base[:2, 3], w.q_complement[:2])
    np.testing.assert_allclose(transform_directions(obs.T_world_base, [1, 0, 0])[:2], [np.cos(w.q_complement[2]), np.sin(w.q_complement[2])])
