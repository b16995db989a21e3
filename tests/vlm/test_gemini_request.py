"""The Gemini request is built from the SDK's own types and checked without being sent."""

from __future__ import annotations

import base64
import json
from io import BytesIO

import numpy as np
import pytest
from google.genai import types
from PIL import Image

from joinjax.vlm import AnnotationError, GeminiAnnotator, GeminiConfig, MotionType
from joinjax.vlm.gemini import GeminiConfigError
from joinjax.vlm.prompts import FRAME_CONVENTION, PROMPT_VERSION

from .fakes import GOOD_REPLY, TASK, ScriptedTransport


def image(width: int, height: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=(height, width, 3), dtype=np.uint8)


def decode(part: types.Part) -> np.ndarray:
    return np.asarray(Image.open(BytesIO(part.inline_data.data)).convert("RGB"))


def test_request_uses_sdk_types_model_schema_image_and_prompt():
    cfg = GeminiConfig(temperature=0.2, thinking_budget=256, timeout_s=12.5, max_side=None)
    rgb = image(320, 240)
    req = GeminiAnnotator(cfg, transport=ScriptedTransport([GOOD_REPLY])).build_request(rgb, TASK)

    assert req.model == "gemini-robotics-er-1.6-preview"
    assert isinstance(req.config, types.GenerateContentConfig)
    assert len(req.contents) == 1 and isinstance(req.contents[0], types.Content)
    assert req.contents[0].role == "user"
    image_part, text_part = req.contents[0].parts
    assert isinstance(image_part, types.Part) and image_part.inline_data.mime_type == "image/png"
    np.testing.assert_array_equal(decode(image_part), rgb)  # the exact pixels, losslessly

    prompt = text_part.text
    assert TASK in prompt and FRAME_CONVENTION in prompt
    for words in ("OpenCV optical frame", "+x points to the right", "+y points down", "+z points forward"):
        assert words in prompt
    assert "[y, x]" in prompt and "0-1000" in prompt
    for motion in MotionType:
        assert motion.value in prompt

    c = req.config
    assert c.temperature == 0.2
    assert c.thinking_config.thinking_budget == 256
    assert c.response_mime_type == "application/json"
    schema = c.response_schema
    assert isinstance(schema, types.Schema) and schema.type == types.Type.OBJECT
    assert set(schema.required) == {"mode", "point", "label", "motion_type", "d_cam_linear", "d_cam_angular"}
    assert schema.properties["motion_type"].enum == [m.value for m in MotionType]
    assert schema.properties["point"].items.maximum == 1000
    assert schema.properties["d_cam_linear"].nullable is True
    assert c.http_options.timeout == 12500  # milliseconds
    assert c.http_options.retry_options.attempts == 1  # the SDK does not retry on its own

    # The SDK's own validation accepts the whole request.
    types.GenerateContentConfig.model_validate(c.model_dump())
    for content in req.contents:
        types.Content.model_validate(content.model_dump())
    assert req.summary.model == req.model and req.summary.prompt_version == PROMPT_VERSION
    assert "data=" not in repr(req)  # no image bytes in the repr


def test_options_left_out_when_not_configured():
    cfg = GeminiConfig(structured_output=False, thinking_budget=None)
    req = GeminiAnnotator(cfg, transport=ScriptedTransport([])).build_request(image(64, 48), TASK)
    assert req.config.thinking_config is None
    assert req.config.response_schema is None and req.config.response_mime_type is None


def test_config_model_id_is_sent_and_other_ids_are_configurable():
    transport = ScriptedTransport([GOOD_REPLY])
    GeminiAnnotator(GeminiConfig(model="gemini-robotics-er-2-preview"), transport=transport).annotate(
        image(64, 48), TASK
    )
    model, contents, config = transport.calls[0]
    assert model == "gemini-robotics-er-2-preview"
    assert isinstance(config, types.GenerateContentConfig)


def test_large_image_is_resized_and_the_pixel_mapped_back_to_the_original():
    transport = ScriptedTransport([GOOD_REPLY])  # point [468, 371]
    annotator = GeminiAnnotator(GeminiConfig(max_side=640), transport=transport)
    rgb = image(1280, 720)
    a = annotator.annotate(rgb, TASK)
    sent = decode(transport.calls[0][1][0].parts[0])
    assert sent.shape == (360, 640, 3)
    assert a.image_size == (1280, 720)
    np.testing.assert_allclose(a.target_pixel, (371 / 1000 * 1280 - 0.5, 468 / 1000 * 720 - 0.5))
    req = annotator.build_request(rgb, TASK)
    assert req.summary.image_size == (1280, 720) and req.summary.sent_size == (640, 360)


def test_jpeg_option_sends_jpeg_bytes():
    cfg = GeminiConfig(image_format="jpeg", jpeg_quality=80)
    req = GeminiAnnotator(cfg, transport=ScriptedTransport([])).build_request(image(64, 48), TASK)
    part = req.contents[0].parts[0]
    assert part.inline_data.mime_type == "image/jpeg" and part.inline_data.data[:2] == b"\xff\xd8"
    assert req.summary.mime_type == "image/jpeg"


def test_close_range_call_carries_the_first_description():
    description = "the right side wall of the cardboard box, near its top edge"
    req = GeminiAnnotator(transport=ScriptedTransport([])).build_request(
        image(64, 48), TASK, refine_description=description
    )
    prompt = req.contents[0].parts[1].text
    assert description in prompt and "close-range" in prompt
    assert req.summary.refine_description == description
    wide = GeminiAnnotator(transport=ScriptedTransport([])).build_request(image(64, 48), TASK)
    assert "close-range" not in wide.contents[0].parts[1].text


@pytest.mark.parametrize(
    "bad", [np.zeros((48, 64), np.uint8), np.zeros((48, 64, 4), np.uint8), np.zeros((48, 64, 3), np.float32)]
)
def test_bad_images_are_rejected_before_anything_is_sent(bad):
    transport = ScriptedTransport([GOOD_REPLY])
    with pytest.raises(ValueError, match=r"\[H, W, 3\] uint8"):
        GeminiAnnotator(transport=transport).annotate(bad, TASK)
    assert transport.calls == []


def test_invalid_config_is_rejected_with_every_problem_named():
    with pytest.raises(ValueError) as info:
        GeminiConfig(temperature=3.0, max_retries=-1, image_format="gif")
    message = str(info.value)
    assert "temperature" in message and "max_retries" in message and "image_format" in message


def test_http_request_body_through_the_real_sdk_client(monkeypatch):
    """The SDK serialises our request; an in-process HTTP mock captures it (nothing leaves)."""
    httpx2 = pytest.importorskip("httpx2")
    from joinjax.vlm.gemini import client_from_env, sdk_transport

    seen = []

    def handler(request):
        seen.append(request)
        body = {"candidates": [{"content": {"role": "model", "parts": [{"text": GOOD_REPLY}]},
                                "finishReason": "STOP"}]}
        return httpx2.Response(200, json=body)

    monkeypatch.setenv("GEMINI_API_KEY", "test-key-not-secret")
    monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
    client = client_from_env(
        http_options=types.HttpOptions(httpx_client=httpx2.Client(transport=httpx2.MockTransport(handler)))
    )
    cfg = GeminiConfig(thinking_budget=0, timeout_s=30, max_side=None)
    annotator = GeminiAnnotator(cfg, transport=sdk_transport(client))
    rgb = image(96, 64)
    a = annotator.annotate(rgb, TASK)
    assert a.motion_type is MotionType.LINEAR

    (request,) = seen
    assert request.url.path.endswith("/models/gemini-robotics-er-1.6-preview:generateContent")
    body = json.loads(request.content)
    parts = body["contents"][0]["parts"]
    inline = parts[0]["inlineData"]
    assert inline.get("mimeType", inline.get("mime_type")) == "image/png"
    sent = np.asarray(Image.open(BytesIO(base64.urlsafe_b64decode(inline["data"]))).convert("RGB"))
    np.testing.assert_array_equal(sent, rgb)
    assert "+z points forward" in parts[1]["text"]
    generation = body["generationConfig"]
    assert generation["responseMimeType"] == "application/json"
    assert generation["responseSchema"]["properties"]["motion_type"]["enum"] == [m.value for m in MotionType]
    assert request.extensions["timeout"]["read"] == 30.0


def test_config_is_a_valid_hydra_structured_config():
    from omegaconf import OmegaConf

    merged = OmegaConf.merge(
        OmegaConf.structured(GeminiConfig),
        {"model": "gemini-robotics-er-2-preview", "thinking_budget": 0, "max_side": None},
    )
    config = OmegaConf.to_object(merged)
    assert config == GeminiConfig(model="gemini-robotics-er-2-preview", thinking_budget=0, max_side=None)


@pytest.mark.parametrize("refine", [5, b"the rim", ["the rim"]])
def test_a_refine_description_that_is_not_text_is_an_annotation_error(refine):
    # regression (review s18 B): refine_description=5 raised AttributeError (a non-str task was typed)
    transport = ScriptedTransport([GOOD_REPLY])
    with pytest.raises(AnnotationError) as info:
        GeminiAnnotator(transport=transport).annotate(image(64, 48), TASK, refine_description=refine)
    assert info.value.field == "refine_description" and transport.calls == []


def test_an_image_side_above_the_camera_limit_is_refused_before_sending():
    # regression (review s18 B): a 16385 px wide image was sent, and refused only once the reply came
    from joinjax.camera import MAX_IMAGE_SIDE
    from joinjax.errors import ShapeError

    transport = ScriptedTransport([GOOD_REPLY])
    wide = np.zeros((2, MAX_IMAGE_SIDE + 1, 3), np.uint8)
    with pytest.raises(ShapeError, match=f"image_rgb size .*{MAX_IMAGE_SIDE}"):
        GeminiAnnotator(transport=transport).annotate(wide, TASK)
    assert transport.calls == []


@pytest.mark.parametrize("timeout_s", [1e-4, 4.9e-4, 1e306])
def test_a_timeout_the_sdk_cannot_take_is_refused_not_sent_as_zero(timeout_s):
    # regression (review s18 B): 1e-4 s became HttpOptions.timeout=0 ms; 1e306 s overflowed the int
    with pytest.raises(GeminiConfigError, match="timeout_s"):
        GeminiConfig(timeout_s=timeout_s)


def test_the_shortest_timeout_is_sent_as_one_millisecond():
    req = GeminiAnnotator(GeminiConfig(timeout_s=1e-3, max_side=None), transport=ScriptedTransport([])).build_request(
        image(64, 48), TASK
    )
    assert req.config.http_options.timeout == 1
    with pytest.raises(GeminiConfigError):
        GeminiConfig(timeout_s=9.99e-4)


def test_numpy_scalars_are_accepted_as_the_numbers_they_hold_but_numpy_bools_are_not():
    # regression (review s18 B): np.float32(0.5) / np.int64(3) were refused
    cfg = GeminiConfig(temperature=np.float32(0.25), max_retries=np.int64(3), timeout_s=np.float64(12.5),
                       max_side=np.int32(640), thinking_budget=np.int16(0), deadline_s=np.float32(60))  # fmt: skip
    assert cfg == GeminiConfig(temperature=0.25, max_retries=3, timeout_s=12.5, max_side=640, thinking_budget=0,
                               deadline_s=60.0)  # fmt: skip
    assert type(cfg.max_retries) is int and type(cfg.temperature) is float
    req = GeminiAnnotator(cfg, transport=ScriptedTransport([])).build_request(image(1280, 720), TASK)
    assert req.config.temperature == 0.25 and req.config.http_options.timeout == 12500
    assert req.summary.sent_size == (640, 360)
    for field in ("max_retries", "temperature", "timeout_s"):
        with pytest.raises(GeminiConfigError, match=field):
            GeminiConfig(**{field: np.bool_(True)})
    with pytest.raises(GeminiConfigError, match="max_retries"):
        GeminiConfig(max_retries=np.float64(3.0))  # a float is not a count, numpy or not
