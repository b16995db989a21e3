"""The Annotation schema: normalisation, rejections with the field named, the beta table."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from joinjax.errors import JoinError
from joinjax.vlm import Annotation, AnnotationError, Annotator, Mode, MotionType, beta_for_motion_type

BASE = dict(
    image_size=(640, 480),
    mode="different_object",
    target_pixel=(320.0, 200.0),
    target_description="the handle of the pot",
    motion_type="balanced",
    d_cam_linear=(0.0, -2.0, 0.0),
    d_cam_angular=(3.0, 0.0, 4.0),
)


def make(**update):
    return Annotation(**{**BASE, **update})


def test_vectors_are_renormalised_and_enums_parsed():
    a = make()
    assert a.d_cam_linear == (0.0, -1.0, 0.0)
    assert a.d_cam_angular == pytest.approx((0.6, 0.0, 0.8), abs=1e-15)
    assert a.mode is Mode.DIFFERENT_OBJECT and a.motion_type is MotionType.BALANCED
    np.testing.assert_array_equal(a.uv, [320.0, 200.0])


@given(st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3).filter(lambda v: math.hypot(*v) > 1e-6))
def test_any_nonzero_finite_vector_becomes_unit_and_keeps_direction(v):
    a = make(d_cam_linear=tuple(v))
    d = np.asarray(a.d_cam_linear)
    assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(d * np.linalg.norm(v), v, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "update, field, words",
    [
        (dict(d_cam_linear=(0.0, 0.0, 0.0)), "d_cam_linear", "nonzero"),
        (dict(d_cam_angular=(1e-12, 0.0, 0.0)), "d_cam_angular", "nonzero"),
        (dict(d_cam_linear=(math.nan, 0.0, 1.0)), "d_cam_linear", "finite"),
        (dict(d_cam_angular=(math.inf, 0.0, 1.0)), "d_cam_angular", "finite"),
        (dict(target_pixel=(640.0, 10.0)), "target_pixel", "inside the 640x480 image"),
        (dict(target_pixel=(10.0, -0.6)), "target_pixel", "inside"),
        (dict(target_pixel=(math.nan, 10.0)), "target_pixel", "finite"),
        (dict(target_pixel=(1.0, 2.0, 3.0)), "target_pixel", "at most 2 items"),
        (dict(target_description="   "), "target_description", "non-empty"),
        (dict(mode="both"), "mode", "'same_object' or 'different_object'"),
        (dict(motion_type="screw"), "motion_type", "'mixed_rotational'"),
        (dict(image_size=(0, 480)), "image_size", "> 0"),
        (dict(trajectory_px=((10.0, 10.0), (700.0, 10.0))), "trajectory_px", "inside"),
    ],
)
def test_invalid_fields_raise_annotation_error_naming_the_field(update, field, words):
    with pytest.raises(AnnotationError) as info:
        make(**update)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: expected")
    assert words in str(info.value)


@pytest.mark.parametrize("motion_type", list(MotionType))
def test_vectors_required_exactly_as_the_motion_type_says(motion_type):
    needs_linear = motion_type is not MotionType.ROTATIONAL
    needs_angular = motion_type is not MotionType.LINEAR
    for missing, needed in (("d_cam_linear", needs_linear), ("d_cam_angular", needs_angular)):
        if needed:
            with pytest.raises(AnnotationError) as info:
                make(motion_type=motion_type, **{missing: None})
            assert info.value.field == missing
            assert motion_type.value in str(info.value)
        else:
            a = make(motion_type=motion_type, **{missing: None})
            assert getattr(a, missing) is None


def test_image_border_is_inclusive_of_the_pixel_extent():
    # Pixel centres are integers: the image extent is [-0.5, W - 0.5].
    make(target_pixel=(-0.5, -0.5))
    make(target_pixel=(639.5, 479.5))
    with pytest.raises(AnnotationError):
        make(target_pixel=(639.51, 0.0))


def test_model_validate_and_json_round_trip_raise_the_same_typed_error():
    a = make()
    assert Annotation.model_validate_json(a.model_dump_json()) == a
    assert Annotation.model_validate(a.model_dump()) == a
    bad = {**a.model_dump(mode="json"), "d_cam_angular": [0, 0, 0]}
    with pytest.raises(AnnotationError) as info:
        Annotation.model_validate(bad)
    assert info.value.field == "d_cam_angular"
    missing = {k: v for k, v in a.model_dump().items() if k != "mode"}
    with pytest.raises(AnnotationError) as info:
        Annotation.model_validate(missing)
    assert info.value.field == "mode" and "required" in str(info.value)


def test_annotation_error_is_a_value_error_and_a_join_error_and_pickles():
    with pytest.raises(ValueError) as info:
        make(d_cam_linear=(0, 0, 0))
    err = info.value
    assert isinstance(err, AnnotationError) and isinstance(err, JoinError)
    again = pickle.loads(pickle.dumps(err))
    assert again.field == "d_cam_linear" and str(again) == str(err)


def test_several_invalid_fields_are_all_mentioned():
    with pytest.raises(AnnotationError) as info:
        make(mode="x", d_cam_linear=(0, 0, 0))
    assert "also invalid" in str(info.value)


def test_positional_construction_names_the_keyword_fields_in_order():
    with pytest.raises(TypeError, match=r"keyword arguments only \(image_size=\.\.\., mode=\.\.\., target_pixel=.*got 5 positional"):
        Annotation(*[BASE[k] for k in ("image_size", "mode", "target_pixel", "target_description", "motion_type")])
    assert make() == Annotation(**BASE)  # keywords as before


def test_annotation_is_immutable():
    a = make()
    with pytest.raises(Exception):
        a.target_pixel = (0.0, 0.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    "motion_type, beta",
    [
        ("linear", (1.0, 0.0)),
        ("mixed_linear", (0.7, 0.3)),
        ("balanced", (0.5, 0.5)),
        ("mixed_rotational", (0.3, 0.7)),
        ("rotational", (0.0, 1.0)),
    ],
)
def test_beta_table_matches_the_paper(motion_type, beta):
    assert beta_for_motion_type(motion_type) == beta
    assert beta_for_motion_type(MotionType(motion_type)) == beta
    assert make(motion_type=motion_type).beta == beta


def test_beta_of_unknown_motion_type_names_the_field():
    with pytest.raises(AnnotationError) as info:
        beta_for_motion_type("twist")
    assert info.value.field == "motion_type"


def test_replay_and_gemini_annotators_satisfy_the_protocol():
    from joinjax.vlm import GeminiAnnotator, ReplayAnnotator

    assert isinstance(ReplayAnnotator([]), Annotator)
    assert isinstance(GeminiAnnotator(transport=lambda *a: None), Annotator)


@pytest.mark.parametrize("size", [(10**400, 480), (640, 10**400), (16385, 480)])
def test_an_image_size_beyond_any_camera_is_an_annotation_error_naming_image_size(size):
    # a replay file carries image_size: 1e400 digits used to escape as an OverflowError
    with pytest.raises(AnnotationError, match="image_size") as info:
        make(image_size=size)
    assert info.value.field == "image_size"
    assert make(image_size=(16384, 480)).image_size == (16384, 480)  # the largest side accepted
