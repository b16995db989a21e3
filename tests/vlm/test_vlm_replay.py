"""ReplayAnnotator: order, names, request checks, and the errors it gives."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from joinjax.vlm import Exchange, ReplayAnnotator, ReplayError, RequestSummary, load_exchange

DATA = Path(__file__).resolve().parents[1] / "data" / "vlm"
LIFT = "Help lift the box onto the cutting board"
WIDE = np.zeros((720, 1280, 3), np.uint8)
CLOSE = np.zeros((480, 640, 3), np.uint8)


def test_phase1_wide_then_close_range_in_order():
    replay = ReplayAnnotator.from_dir(DATA, names=["lift_box_wide_good", "lift_box_close_good"])
    wide = replay.annotate(WIDE, LIFT)
    close = replay.annotate(CLOSE, LIFT, refine_description=wide.target_description)
    assert wide.image_size == (1280, 720) and close.image_size == (640, 480)
    assert close.motion_type.value == "mixed_linear"
    assert replay.remaining == 0
    with pytest.raises(ReplayError, match="exhausted"):
        replay.annotate(WIDE, LIFT)
    replay.reset()
    assert replay.annotate(WIDE, LIFT) == wide


def test_default_order_is_file_name_order():
    replay = ReplayAnnotator.from_dir(DATA)
    assert replay.names == sorted(p.stem for p in DATA.glob("*.json"))


def test_annotate_named_does_not_consume_the_order():
    replay = ReplayAnnotator.from_dir(DATA)
    a = replay.annotate_named("stir_pot_wide_good", WIDE, "Help stir the pot with the whisk")
    assert a.motion_type.value == "rotational" and replay.remaining == len(replay.names)


@pytest.mark.parametrize(
    "image, task, refine, words",
    [
        (WIDE, "Help open the water bottle", None, "task"),
        (CLOSE, LIFT, None, "image size"),
        (WIDE, LIFT, "the box", "refine_description"),
    ],
)
def test_a_call_that_does_not_match_the_record_is_refused(image, task, refine, words):
    replay = ReplayAnnotator.from_dir(DATA, names=["lift_box_wide_good"])
    with pytest.raises(ReplayError, match=words):
        replay.annotate(image, task, refine_description=refine)
    unchecked = ReplayAnnotator.from_dir(DATA, names=["lift_box_wide_good"], check_request=False)
    unchecked.annotate(WIDE, "anything")


def test_unknown_names_and_missing_directories_are_reported(tmp_path):
    with pytest.raises(ReplayError, match="no exchange named"):
        ReplayAnnotator.from_dir(DATA, names=["nope"])
    with pytest.raises(ReplayError, match="does not exist"):
        ReplayAnnotator.from_dir(tmp_path / "missing")
    with pytest.raises(ReplayError, match="no exchange named 'nope'"):
        ReplayAnnotator.from_dir(DATA).annotate_named("nope", WIDE, LIFT)


def test_malformed_file_names_the_file(tmp_path):
    (tmp_path / "broken.json").write_text(json.dumps({"name": "broken", "reply_text": "{}"}))
    with pytest.raises(ReplayError, match="broken.json"):
        ReplayAnnotator.from_dir(tmp_path)


def test_exchange_save_and_load_round_trip(tmp_path):
    exchange = Exchange(
        name="x",
        request=RequestSummary(model="m", task=LIFT, image_size=(64, 48), sent_size=(32, 24)),
        reply_text='```json\n{"a": NaN}\n```',
    )
    assert load_exchange(exchange.save(tmp_path / "x.json")) == exchange


def test_duplicate_names_are_refused():
    e = load_exchange(DATA / "lift_box_wide_good.json")
    with pytest.raises(ReplayError, match="duplicate"):
        ReplayAnnotator([e, e])


@pytest.mark.parametrize("label, saved_label", [('the lid marked key="A"', 'the lid marked key="[REDACTED]"'),
                                                ("turn the key=clockwise", "turn the key=[REDACTED]"),
                                                ('note: api_key: "abcdefgh"', 'note: api_key: "[REDACTED]"')])  # fmt: skip
def test_saved_exchange_stays_valid_json_and_replays_when_the_reply_holds_key_text(tmp_path, label, saved_label):
    # regression (review s18 A3): save() redacted the serialised dump; after `key=` the pattern ate
    # the backslash of an escaped quote and the file was no longer JSON
    reply = {"mode": "same_object", "point": [500, 250], "label": label, "motion_type": "linear",
             "d_cam_linear": [0.0, -1.0, 0.0], "d_cam_angular": None}  # fmt: skip
    exchange = Exchange(
        name="x", request=RequestSummary(model="m", task=LIFT, image_size=(64, 48), sent_size=(64, 48)),
        reply_text=json.dumps(reply),
    )
    path = exchange.save(tmp_path / "x.json")
    on_disk = json.loads(path.read_text())  # plain json: the file is valid JSON
    assert json.loads(on_disk["reply_text"])["mode"] == "same_object"  # and so is the reply inside it
    loaded = load_exchange(path)
    a = loaded.parse()
    assert a.target_pixel == pytest.approx((0.25 * 64 - 0.5, 0.5 * 48 - 0.5))
    assert a.target_description == saved_label  # what follows key= / api_key: is not kept on disk


def test_exchange_repr_is_redacted_though_it_holds_the_raw_reply():
    # an exchange now keeps the reply as it came (review s18 A3); its rendering must not show a key
    secret = "AIzaSy" + "Q" * 33
    exchange = Exchange(
        name="x", request=RequestSummary(model="m", task=LIFT, image_size=(64, 48), sent_size=(64, 48)),
        reply_text=f'{{"label": "key is {secret}"}}',
    )
    assert secret in exchange.reply_text
    assert secret not in repr(exchange) and secret not in str(exchange) and "[REDACTED]" in repr(exchange)
