"""The reply parser on every recorded reply, and the [y, x] / 1000 -> pixel conversion."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from joinjax.vlm import AnnotationError, ReplayAnnotator, load_exchange, normalized_to_pixel, parse_reply
from joinjax.vlm import pixel_to_normalized
from joinjax.vlm.image import encode_image, resize_image, resized_size
from joinjax.vlm.parse import extract_json

DATA = Path(__file__).resolve().parents[1] / "data" / "vlm"
FILES = sorted(DATA.glob("*.json"))
TASKS = {
    "Help lift the box onto the cutting board",
    "Help stir the pot with the whisk",
    "Help pour the bottle into the mug",
    "Help open the water bottle",
}


def test_recorded_set_is_large_and_covers_every_task_and_failure_kind():
    exchanges = [load_exchange(p) for p in FILES]
    assert len(exchanges) >= 20
    assert {e.request.task for e in exchanges} == TASKS
    errors = [e.expected["error"]["field"] for e in exchanges if "error" in e.expected]
    goods = [e for e in exchanges if "annotation" in e.expected]
    assert len(goods) >= 10
    assert {"reply", "target_pixel", "d_cam_linear", "d_cam_angular", "motion_type", "mode"} <= set(errors)
    texts = [e.reply_text or "" for e in exchanges]
    assert any(t.lstrip().startswith("```") for t in texts)  # fenced
    assert any("NaN" in t for t in texts)
    assert any(e.request.sent_size != e.request.image_size for e in exchanges)  # resized
    assert any(e.request.refine_description for e in exchanges)  # close-range calls


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_recorded_reply_parses_as_its_file_states(path):
    exchange = load_exchange(path)
    expected = exchange.expected
    width, height = exchange.request.image_size
    image = np.zeros((height, width, 3), np.uint8)
    replay = ReplayAnnotator([exchange])
    call = dict(refine_description=exchange.request.refine_description)
    if "error" in expected:
        with pytest.raises(AnnotationError) as info:
            replay.annotate(image, exchange.request.task, **call)
        assert info.value.field == expected["error"]["field"], str(info.value)
        assert expected["error"]["message_contains"] in str(info.value)
        return
    a = replay.annotate(image, exchange.request.task, **call)
    want = expected["annotation"]
    assert a.image_size == (width, height)
    assert a.mode.value == want["mode"]
    assert a.motion_type.value == want["motion_type"]
    assert a.target_description == want["target_description"]
    np.testing.assert_allclose(a.target_pixel, want["target_pixel"], atol=1e-6)
    for field in ("d_cam_linear", "d_cam_angular"):
        if want[field] is None:
            assert getattr(a, field) is None
        else:
            np.testing.assert_allclose(getattr(a, field), want[field], atol=1e-6)
            assert np.linalg.norm(getattr(a, field)) == pytest.approx(1.0, abs=1e-12)
    assert len(a.trajectory_px) == want["trajectory_len"]


# ---------------------------------------------------------------------------- conversion
@pytest.mark.parametrize(
    "point_yx, sent, original, uv",
    [
        ([0, 0], (640, 480), None, (-0.5, -0.5)),  # top-left corner of the image extent
        ([1000, 1000], (640, 480), None, (639.5, 479.5)),  # bottom-right corner
        ([500, 500], (640, 480), None, (319.5, 239.5)),  # centre, between 4 pixels
        ([500, 250], (640, 360), (1280, 720), (319.5, 359.5)),  # resized by 1/2
        ([612, 448], (1280, 720), (1920, 1080), (859.66, 660.46)),  # resized by 2/3
        ([100, 900], (100, 50), (1000, 250), (899.5, 24.5)),  # different x and y scales
    ],
)
def test_normalised_point_to_pixel_of_the_original_image(point_yx, sent, original, uv):
    np.testing.assert_allclose(normalized_to_pixel(point_yx, sent, original), uv, atol=1e-9)


def test_pixel_to_normalised_inverts_the_conversion():
    for uv in [(0.0, 0.0), (123.25, 77.5), (1279.0, 719.0)]:
        yx = pixel_to_normalized(uv, (1280, 720))
        np.testing.assert_allclose(normalized_to_pixel(yx, (1280, 720)), uv, atol=1e-9)


def test_resize_and_conversion_agree_on_real_image_content():
    """A dot drawn in the original, found in the image actually sent, maps back onto itself."""
    original = np.zeros((1080, 1920, 3), np.uint8)
    u0, v0 = 1337, 241
    original[v0 - 6 : v0 + 7, u0 - 6 : u0 + 7] = 255  # 13x13 dot centred on (u0, v0)
    sent_size = resized_size((1920, 1080), 800)
    assert sent_size == (800, 450)
    sent = resize_image(original, sent_size)
    weights = sent[..., 0].astype(np.float64)
    rows, cols = np.indices(weights.shape)
    u_sent = (weights * cols).sum() / weights.sum()
    v_sent = (weights * rows).sum() / weights.sum()
    # what a model that points exactly at the dot in the sent image would answer
    y, x = pixel_to_normalized((u_sent, v_sent), sent_size)
    u, v = normalized_to_pixel([round(y), round(x)], sent_size, (1920, 1080))
    assert abs(u - u0) < 2.0 and abs(v - v0) < 2.0  # within the 1/1000 quantisation


def test_parse_reply_uses_sent_size_and_image_size():
    text = json.dumps(
        {"mode": "same_object", "point": [250, 750], "label": "lid", "motion_type": "linear",
         "d_cam_linear": [0, -1, 0], "d_cam_angular": None}
    )
    a = parse_reply(text, image_size=(1920, 1080), sent_size=(960, 540))
    assert a.target_pixel == pytest.approx((0.75 * 1920 - 0.5, 0.25 * 1080 - 0.5))
    assert a.image_size == (1920, 1080)


def test_png_encoding_is_lossless():
    from io import BytesIO

    from PIL import Image

    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    data, mime = encode_image(image, "png")
    assert mime == "image/png"
    np.testing.assert_array_equal(np.asarray(Image.open(BytesIO(data))), image)
    data, mime = encode_image(image, "jpeg", 90)
    assert mime == "image/jpeg" and data[:2] == b"\xff\xd8"


# ---------------------------------------------------------------------------- extract_json
GOOD = {"mode": "same_object", "point": [1, 2]}


@pytest.mark.parametrize(
    "text",
    [
        json.dumps(GOOD),
        "```json\n" + json.dumps(GOOD) + "\n```",
        "```JSON\n" + json.dumps(GOOD) + "```",
        "Here you go:\n" + json.dumps(GOOD) + "\nHope this helps {really}.",
        "The answer is [" + json.dumps(GOOD) + "]",
        "```\n[" + json.dumps(GOOD, indent=2) + "]\n```",
    ],
)
def test_extract_json_finds_the_object_in_every_wrapping(text):
    assert extract_json(text) == GOOD


@pytest.mark.parametrize("text", [None, "", "   \n", "I cannot help with that.", '{"mode": "same_ob', "[1, 2, 3]"])
def test_extract_json_without_an_object_names_the_reply(text):
    with pytest.raises(AnnotationError) as info:
        extract_json(text)
    assert info.value.field == "reply"


def test_invalid_trajectory_is_dropped_with_a_warning(caplog):
    text = json.dumps(
        {"mode": "same_object", "point": [500, 500], "label": "lid", "motion_type": "linear",
         "d_cam_linear": [1, 0, 0], "d_cam_angular": None, "trajectory": [[1, 2], "oops"]}
    )
    with caplog.at_level(logging.WARNING, logger="joinjax.vlm.parse"):
        a = parse_reply(text, image_size=(100, 100))
    assert a.trajectory_px == ()
    assert "dropping the trajectory" in caplog.text


def test_zero_vector_is_absent_only_where_the_motion_type_does_not_use_it():
    def reply(motion_type, lin, ang):
        return json.dumps({"mode": "same_object", "point": [500, 500], "label": "lid",
                           "motion_type": motion_type, "d_cam_linear": lin, "d_cam_angular": ang})

    a = parse_reply(reply("linear", [0, 0, 1], [0, 0, 0]), image_size=(100, 100))
    assert a.d_cam_angular is None
    with pytest.raises(AnnotationError) as info:
        parse_reply(reply("balanced", [0, 0, 1], [0, 0, 0]), image_size=(100, 100))
    assert info.value.field == "d_cam_angular"


@pytest.mark.parametrize("key,value,field", [("point", [10**400, 250], "target_pixel"),
                                             ("point", [500, -(10**400)], "target_pixel"),
                                             ("d_cam_linear", [10**400, 0, 1], "d_cam_linear")])  # fmt: skip
def test_integers_too_large_for_a_float_are_annotation_errors_not_overflow(key, value, field):
    # JSON integers have no size limit: 1e400 as digits must not escape as an OverflowError
    reply = {"mode": "same_object", "point": [500, 250], "label": "the rim", "motion_type": "linear",
             "d_cam_linear": [0.0, 0.0, 1.0], key: value}  # fmt: skip
    with pytest.raises(AnnotationError, match=field) as info:
        parse_reply(json.dumps(reply), image_size=(640, 360))
    assert info.value.field == field


# ---------------------------------------------------------------------------- review s18
ANSWER = {"mode": "different_object", "point": [250, 750], "label": "the whisk handle", "motion_type": "rotational",
          "d_cam_linear": None, "d_cam_angular": [0.0, 0.0, 2.0]}  # fmt: skip
ANSWER_UV = (0.75 * 640 - 0.5, 0.25 * 480 - 0.5)  # x/1000*W - 0.5, y/1000*H - 0.5, by hand


def assert_is_the_answer(a):
    assert a.mode.value == "different_object" and a.motion_type.value == "rotational"
    assert a.target_description == "the whisk handle"
    assert a.target_pixel == pytest.approx(ANSWER_UV, abs=1e-12)
    assert a.d_cam_angular == pytest.approx((0.0, 0.0, 1.0))


DUPLICATE = '{"mode": "same_object", "mode": "different_object", ' + json.dumps(ANSWER)[1:].replace('"mode": "different_object", ', "")  # noqa: E501


@pytest.mark.parametrize("wrap", ["Answer: {}", "Here it is:\n{}\nDone.", "```\nnote\n``` then {}", "x [{}] y"])
def test_duplicate_key_in_prose_is_refused_like_a_bare_reply(wrap):
    # regression (review s18 A4): in prose the last 'mode' silently won
    assert DUPLICATE.count('"mode"') == 2 and json.loads(DUPLICATE)["mode"] == "different_object"
    for text in (DUPLICATE, wrap.replace("{}", DUPLICATE)):  # the bare reply is the reference verdict
        with pytest.raises(AnnotationError, match="duplicate key 'mode'") as info:
            parse_reply(text, image_size=(640, 480))
        assert info.value.field == "reply"


@pytest.mark.parametrize(
    "text",
    [
        'Step 1: I see {"observation": "a pot and a whisk"}. Final answer: ' + json.dumps(ANSWER),
        '```json\n{"observation": "a pot"}\n```\nThen:\n```json\n' + json.dumps(ANSWER) + "\n```",
        'Example of the format: {"mode": "...", "label": "x"}\n' + json.dumps(ANSWER),
        json.dumps([{"observation": "a pot"}, ANSWER]),
        '{"thinking": {"mode": "same_object"}} and the answer ' + json.dumps(ANSWER),
    ],
    ids=["prose", "two fences", "example first", "list", "nested partial"],
)
def test_a_later_object_holding_the_answer_is_read_not_the_first_object(text, caplog):
    # regression (review s18 A5): the first object won even without mode/motion_type/point
    with caplog.at_level(logging.WARNING, logger="joinjax.vlm.parse"):
        assert_is_the_answer(parse_reply(text, image_size=(640, 480)))
    assert "earlier JSON object" in caplog.text
    # without any complete object the first one is still read, and its gap named
    partial = 'First {"mode": "same_object", "point": [500, 500]} then {"motion_type": "linear"}'
    assert extract_json(partial) == {"mode": "same_object", "point": [500, 500]}
    with pytest.raises(AnnotationError) as info:
        parse_reply(partial, image_size=(640, 480))
    assert info.value.field == "motion_type"


@pytest.mark.parametrize("spelling", ["Motion Type", "motion-type", "MOTION TYPE", " Motion-Type ", "motionType"])
def test_key_spellings_with_case_spaces_and_hyphens_are_read(spelling):
    # regression (review s18 B): the docstring promised case/spaces, only strip() was done
    reply = {(spelling if k == "motion_type" else k): v for k, v in ANSWER.items()}
    reply["Target Pixel"] = reply.pop("point")
    assert_is_the_answer(parse_reply(json.dumps(reply), image_size=(640, 480)))


def test_two_spellings_of_one_key_with_different_values_stay_ambiguous():
    reply = {**ANSWER, "Motion Type": "linear"}
    with pytest.raises(AnnotationError, match="ambiguous") as info:
        parse_reply(json.dumps(reply), image_size=(640, 480))
    assert info.value.field == "motion_type"


@pytest.mark.parametrize("size", [(0, 0), (640, 0), (0.5, 480), (True, 480), (640,), None])
def test_pixel_to_normalized_refuses_a_size_that_is_not_an_image_size(size):
    # regression (review s18 B): size (0, 0) raised ZeroDivisionError
    from joinjax.errors import ShapeError

    with pytest.raises(ShapeError, match="size"):
        pixel_to_normalized((1.0, 1.0), size)
