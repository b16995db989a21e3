"""Hostile and careless inputs at every public boundary (issue 12), one test group per class.

Each class is parametrised over several inputs; each input is something a user or an attacker
could hand the project. A test passes only when the boundary refuses it with a typed
`JoinError` naming the field or the file (or, for the accepted ones, returns what an
independent computation says). Class 6 (one-line CLI errors) is the CLI's, tested there.
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import math
import os
import signal
import traceback
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from joinjax import camera, untrusted
from joinjax.config_checks import MAX_GRID_CANDIDATES, ConfigError
from joinjax.errors import JoinError
from joinjax.evaluation import results
from joinjax.evaluation.results import ResultsError, RowStore, collect, load_table
from joinjax.plan import Plan, PlanFileError
from joinjax.planner import PlannerConfig
from joinjax.scene.errors import SceneError
from joinjax.scene.loading import load_scene, scenes_dir
from joinjax.vlm.errors import AnnotationError, ReplayError, VLMRequestError
from joinjax.vlm.parse import parse_reply

SCENE_TEXT = (scenes_dir() / "box_lift.yaml").read_text()
IMAGE = (640, 360)
GOOD_REPLY = {"mode": "same_object", "point": [500, 250], "label": "the left wall", "motion_type": "linear",
              "d_cam_linear": [0.0, -1.0, 0.0], "d_cam_angular": None}  # fmt: skip


@contextlib.contextmanager
def watchdog(seconds: int = 60):
    """Fail (instead of hanging the suite) if the body does not return: a hang guard, not a timing."""

    def boom(signum, frame):
        raise AssertionError(f"did not return within {seconds} s: the input is not bounded")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def write(tmp_path: Path, name: str, data: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


def plan_dict() -> dict:
    T = np.eye(4)
    T[:3, 3] = [1.0, 0.2, 0.8]
    return {
        "task": "lift", "mode": "same_object", "motion_type": "linear", "target_description": "left side",
        "p_world_target": [1.0, 0.2, 0.8], "p_world_target_refined": [1.0, 0.2, 0.8], "d_world_linear": [0, 0, 1.0],
        "d_world_angular": None, "base_pose_world": [0.5, 0.0, 0.1], "q_view": [0.0] * 10, "T_world_grasp": T.tolist(),
        "T_base_grasp": T.tolist(), "q_grasp": [0.1] * 10, "approach_world": [1.0, 0, 0], "scores": {"S": 0.5},
        "counts": {"phase2": {"reach": 3}}, "timings": {"total": 0.1}, "joint_names": [f"j{i}" for i in range(10)],
    }  # fmt: skip


def billion_laughs(levels: int = 9) -> str:
    text = 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for i in range(1, levels + 1):
        text += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]\n"
    return text + f"name: *a{levels}\n"


# ================================================================ 1. hang / resource exhaustion
HUGE = [
    ("billion_laughs.yaml", billion_laughs(), "expands to more than"),
    ("deep_list.yaml", "name: " + "[" * 5000 + "]" * 5000 + "\n", "nested deeper"),
    ("deep_map.yaml", "".join("  " * i + f"k{i}:\n" for i in range(200)) + "  " * 200 + "v: 1\n", "nested deeper"),
    ("recursive.yaml", "name: &x [*x]\n", "recursive"),
    ("big.yaml", "name: x\n" + "# pad\n" * 300_000, "limit"),
]  # fmt: skip


@pytest.mark.parametrize("name,text,why", HUGE, ids=[h[0] for h in HUGE])
def test_scene_files_that_expand_nest_or_grow_without_bound_are_refused(tmp_path, name, text, why):
    path = write(tmp_path, name, text)
    with watchdog(), pytest.raises(SceneError, match=why) as info:
        load_scene(path)
    assert str(path) in str(info.value)
    assert len(str(info.value)) < 1000  # the message never renders the expanded input


@pytest.mark.parametrize("text", ["[" * 100_000, '{"a":' * 100_000 + "1" + "}" * 100_000, "x" * 200_000,
                                  "{" * 3000 + " prose " * 10_000])  # fmt: skip
def test_replies_that_nest_deeply_or_are_huge_give_annotation_errors(text):
    with watchdog(), pytest.raises(AnnotationError) as info:
        parse_reply(text, image_size=IMAGE)
    assert info.value.field == "reply" and len(str(info.value)) < 1000


def test_a_scene_dict_with_shared_references_is_bounded_too():
    leaf = ["x"] * 9
    for _ in range(9):
        leaf = [leaf] * 9  # 9**10 values when expanded, a few hundred objects in memory
    with watchdog(), pytest.raises(SceneError, match="more than"):
        load_scene({"name": leaf})


def test_bounded_repr_of_an_expanded_structure_is_short_and_immediate():
    leaf = ["x"] * 9
    for _ in range(30):
        leaf = [leaf] * 9
    with watchdog():
        text = untrusted.short_repr(leaf, 80)
    assert len(text) <= 80 and text.startswith("[[")


# ================================================================ 2. untyped errors escaping
def _scene_with(old: str, new: str) -> str:
    assert old in SCENE_TEXT
    return SCENE_TEXT.replace(old, new, 1)


UNREADABLE_SCENES = [
    ("binary.yaml", b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not UTF-8"),
    ("latin1.yaml", SCENE_TEXT.replace("box_lift", "bo\xeete").encode("latin-1"), "not UTF-8"),
    ("overflow_int.yaml", _scene_with("height: 0.75", "height: 1" + "0" * 400), "height"),
    ("overflow_float.yaml", _scene_with("height: 0.75", "height: 1.0e400"), "height"),
    ("not_a_mapping.yaml", "- just\n- a list\n", "mapping"),
    ("python_tag.yaml", "name: !!python/object/apply:os.system ['echo pwned']\n", "not valid YAML"),
]  # fmt: skip


@pytest.mark.parametrize("name,data,why", UNREADABLE_SCENES, ids=[u[0] for u in UNREADABLE_SCENES])
def test_unreadable_scene_files_raise_scene_errors_naming_the_file(tmp_path, name, data, why):
    path = write(tmp_path, name, data)
    with pytest.raises(SceneError, match=why) as info:
        load_scene(path)
    assert str(path) in str(info.value)


BROKEN_PLANS = [
    ("truncated", json.dumps(plan_dict())[:-40], "truncated"),
    ("empty", "", "not valid JSON"),
    ("binary", "\udcff", "not UTF-8"),
    ("a list", "[1, 2, 3]", "JSON object"),
]  # fmt: skip


@pytest.mark.parametrize("what,text,why", BROKEN_PLANS, ids=[b[0] for b in BROKEN_PLANS])
def test_broken_plan_files_raise_plan_file_errors_naming_the_file(tmp_path, what, text, why):
    path = tmp_path / "plan.json"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    with pytest.raises(PlanFileError, match=why) as info:
        Plan.load(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("content", ['{"key": "abc", "seed"', "\x00\x01\x02", "[]", "NaN"])
def test_a_corrupt_row_read_or_collected_raises_a_results_error_naming_the_file(tmp_path, content):
    store = RowStore(tmp_path)
    store.rows_dir.mkdir(parents=True)
    store.path("abc").write_text(content)
    for call in (lambda: store.read("abc") if content != "[]" else store.rows(), lambda: collect(tmp_path, progress=False)):
        with pytest.raises(ResultsError) as info:
            call()
        assert "abc.json" in str(info.value)


@pytest.mark.parametrize("name,content", [("trials.parquet", b"PAR1 this is not parquet"),
                                          ("trials.parquet", b""), ("trials.csv", b"a,b\n1,2,3\n4\n")])  # fmt: skip
def test_a_corrupt_results_table_raises_a_results_error_naming_the_file(tmp_path, name, content):
    path = write(tmp_path, name, content)
    with pytest.raises(ResultsError) as info:
        load_table(path)
    assert name in str(info.value)


class _Raises:
    def __init__(self, exc):
        self.exc = exc

    def __call__(self, model, contents, config):
        raise self.exc


@pytest.mark.parametrize("exc", [json.JSONDecodeError("Expecting value", "<html>oops</html>", 0),
                                 ValueError("response has no candidates"), KeyError("candidates"),
                                 UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte")])  # fmt: skip
def test_a_200_whose_body_cannot_be_read_is_a_vlm_request_error(exc):
    from joinjax.vlm.gemini import GeminiAnnotator

    annotator = GeminiAnnotator(transport=_Raises(exc), sleep=lambda s: None)
    with pytest.raises(VLMRequestError, match="could not be read") as info:
        annotator.annotate(np.zeros((36, 64, 3), np.uint8), "lift the box")
    assert info.value.attempts == 1  # not retried


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=12), children, max_size=5),
    max_leaves=30,
)


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=300), json_values.map(lambda v: json.dumps(v)),
                 st.dictionaries(st.sampled_from(list(GOOD_REPLY) + ["x"]), json_values, max_size=8).map(json.dumps)))
def test_any_reply_text_gives_an_annotation_or_an_annotation_error(text):
    try:
        annotation = parse_reply(text, image_size=IMAGE)
    except AnnotationError:
        return
    assert 0 <= annotation.target_pixel[0] <= IMAGE[0] and 0 <= annotation.target_pixel[1] <= IMAGE[1]


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300))
def test_any_scene_text_gives_a_scene_or_a_scene_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "scene.yaml"
    path.write_bytes(text.encode("utf-8", "replace"))
    with pytest.raises(SceneError):
        load_scene(path)  # no random text is a complete scene


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=200), json_values.map(lambda v: json.dumps(v).encode()),
                 st.dictionaries(st.sampled_from(list(plan_dict())), json_values, max_size=19)
                 .map(lambda d: json.dumps(plan_dict() | d).encode())))  # fmt: skip
def test_any_plan_file_gives_a_plan_or_a_plan_file_error_and_any_row_a_verdict(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "plan.json").write_bytes(data)
    try:
        plan = Plan.load(folder / "plan.json")
    except PlanFileError:
        pass
    else:  # what loads is finite and rigid
        assert np.all(np.isfinite(plan.q_grasp)) and camera.check_rigid(plan.T_world_grasp) is not None
    store = RowStore(folder)
    store.rows_dir.mkdir()
    store.path("k1").write_bytes(data)
    assert store.has("k1") is False  # none of these is a complete row


@pytest.mark.parametrize("removed_by", [[1, 2, 2, 4, 3], [], [3]])
def test_a_phase2_target_nothing_can_reach_is_no_feasible_base_pose_with_counts(removed_by):
    from joinjax.base_pose import FILTERS, NoFeasibleBasePose
    from joinjax.evaluation.baseline import proximity_index

    candidates = np.zeros((len(removed_by), 3))
    with pytest.raises(NoFeasibleBasePose) as info:
        proximity_index(candidates, np.asarray(removed_by, int), np.array([1.0, 0.0, 0.8]))
    assert info.value.counts == {name: removed_by.count(i) for i, name in enumerate(FILTERS)}


# ================================================================ 3. silent acceptance of nonsense
NONSENSE_SCENES = [
    ("nan position", "center: [0.0, 0.0]", "center: [.nan, 0.0]", "table.center"),
    ("inf pose", "pose: {xy: [0.0, -0.72], yaw_deg: 90}", "pose: {xy: [0.0, -0.72], yaw_deg: .inf}", "wheelchair.pose"),
    ("nan size", "top_size: [1.2, 0.8]", "top_size: [.nan, 0.8]", "table.top_size"),
    ("duplicate key", "  height: 0.75\n", "  height: 0.75\n  height: 0.5\n", "duplicate key 'height'"),
    ("wheelchair outside the room", "xy: [0.0, -0.72]", "xy: [0.0, -40.0]", "wheelchair.pose.xy"),
    ("a table 1e300 m high", "height: 0.75", "height: 1.0e300", "table.height"),
    ("a number that is text", "height: 0.75", "height: 0.75.1", "table.height"),
]  # fmt: skip


@pytest.mark.parametrize("what,old,new,field", NONSENSE_SCENES, ids=[n[0] for n in NONSENSE_SCENES])
def test_scenes_with_non_finite_numbers_duplicate_keys_or_impossible_layouts_are_refused(tmp_path, what, old, new, field):
    path = write(tmp_path, "scene.yaml", _scene_with(old, new))
    with pytest.raises(SceneError, match=field.replace("[", r"\[")):
        load_scene(path)


def test_a_summon_pose_outside_the_room_is_refused():
    scene = load_scene("box_lift").model_dump(mode="json")
    hx = scene["room"]["floor_size"][0] / 2
    scene["summon"]["base"]["xy"] = [hx + 0.5, 0.0]
    with pytest.raises(SceneError, match=r"summon\.base\.xy.*outside the room"):
        load_scene(scene)
    scene["summon"]["base"]["xy"] = [hx - 0.5, 0.0]  # just inside: accepted
    assert load_scene(scene).summon.base.xy == (hx - 0.5, 0.0)


BAD_PLANNER = [
    ({"base_pose": {"weights": [float("nan"), 0.5, 0.5]}}, "base_pose.weights[0]"),
    ({"base_pose": {"weights": [0.0, 0.0, 0.0]}}, "base_pose.weights"),
    ({"base_pose": {"weights": [0.5, float("inf"), 0.5]}}, "base_pose.weights[1]"),
    ({"base_pose": {"n_headings": 2.5}}, "base_pose.n_headings"),
    ({"base_pose": {"n_headings": True}}, "base_pose.n_headings"),
    ({"grasp": {"n_directions": "64"}}, "grasp.n_directions"),
    ({"base_pose": {"spacing": 1e-4}}, "base_pose.spacing"),
    ({"base_pose": {"reach_tol": float("nan")}}, "base_pose.reach_tol"),
]  # fmt: skip


@pytest.mark.parametrize("settings,field", BAD_PLANNER, ids=[b[1] + str(i) for i, b in enumerate(BAD_PLANNER)])
def test_nonsense_planner_settings_are_refused_naming_the_field(settings, field):
    with pytest.raises(ConfigError, match=field.replace("[", r"\[")) as info:
        PlannerConfig.from_dict(settings)
    assert info.value.field.endswith(field.split("[")[0].split(".")[-1]) or "[" in field


def test_the_grid_budget_is_the_documented_one():
    # spacing s over extent e with h headings: (2e/s + 1)^2 h candidates
    e, h = 1.0, 12
    s_ok = 2 * e / (math.sqrt(MAX_GRID_CANDIDATES / h) - 1) * 1.01
    assert PlannerConfig.from_dict({"base_pose": {"spacing": s_ok, "extent": e, "n_headings": h}})
    with pytest.raises(ConfigError, match="budget"):
        PlannerConfig.from_dict({"base_pose": {"spacing": s_ok / 1.1, "extent": e, "n_headings": h}})


@pytest.mark.parametrize("weights", [(1.0, 1.0, 0.0), (3.0, 1.0, 1.0), (0.0, 0.35, 0.35)])
def test_weights_that_do_not_sum_to_one_are_normalised_with_a_note(weights, caplog):
    with caplog.at_level(logging.INFO, logger="joinjax.config_checks"):
        config = PlannerConfig.from_dict({"base_pose": {"weights": list(weights)}})
    total = sum(weights)
    np.testing.assert_allclose(config.base_pose.weights, [w / total for w in weights], rtol=1e-12)
    assert "normalised" in caplog.text


@pytest.mark.parametrize("point,why", [([0.5, 0.25], "normalised to 0..1"), ([0.1, 0.9], "normalised to 0..1"),
                                       ([1200, 300], "out of range"), (["500", "250"], "point")])  # fmt: skip
def test_target_points_in_another_convention_are_detected(point, why):
    with pytest.raises(AnnotationError, match=why):
        parse_reply(json.dumps({**GOOD_REPLY, "point": point}), image_size=IMAGE)


def test_a_point_given_by_name_is_read_by_its_keys_not_its_order():
    by_list = parse_reply(json.dumps(GOOD_REPLY), image_size=IMAGE)
    by_name = parse_reply(json.dumps({**GOOD_REPLY, "point": {"x": 250, "y": 500}}), image_size=IMAGE)
    assert by_name.target_pixel == by_list.target_pixel
    # [y, x] on 0..1000 -> u = x / 1000 * W - 0.5, v = y / 1000 * H - 0.5 (pixel centres), independently
    assert by_list.target_pixel == pytest.approx((250 / 1000 * 640 - 0.5, 500 / 1000 * 360 - 0.5), abs=0.51)


@pytest.mark.parametrize("value", ["0.5", b"0.5", True, None, [0.5]])
def test_robot_command_targets_that_are_not_numbers_are_refused(stretch_safety, value):
    from joinjax.hardware.errors import SafetyError

    with pytest.raises(SafetyError, match="joint_lift"):
        stretch_safety.check_joint("joint_lift", value)


@pytest.mark.parametrize("pose", [("1", 0, 0), "abc", (True, 0.0, 0.0)])
def test_base_poses_that_are_not_numbers_are_refused(stretch_safety, pose):
    from joinjax.hardware.errors import SafetyError

    with pytest.raises(SafetyError, match="base pose"):
        stretch_safety.check_base_pose(pose)


# ================================================================ 4. secrets
FAKE_KEY = "AIzaSyD" + "k3yV4lu3-th4t_must_n3v3r_l3ak0"  # 39 characters, the Google key shape


def _api_error(message: str, code: int = 403):
    from google.genai import errors as genai_errors

    status = {400: "INVALID_ARGUMENT", 403: "PERMISSION_DENIED", 503: "UNAVAILABLE"}[code]
    return genai_errors.APIError(code, {"error": {"code": code, "message": message, "status": status}})


ECHOES = [
    ("env key echoed", lambda k: f"API key {k} not valid. Please pass a valid API key.", 403, True),
    ("key= in a url", lambda k: f"GET https://x.googleapis.com/v1?key={k}&alt=json failed", 400, True),
    ("google key shape, not from env", lambda k: "invalid key AIzaSyB" + "x" * 32, 403, False),
    ("echo on a retried 503", lambda k: f"backend for {k} unavailable", 503, True),
]  # fmt: skip


@pytest.mark.parametrize("what,message,code,from_env", ECHOES, ids=[e[0] for e in ECHOES])
def test_an_api_key_echoed_by_the_server_never_reaches_a_message_traceback_or_log(
        monkeypatch, caplog, what, message, code, from_env):  # fmt: skip
    from joinjax.vlm.gemini import GeminiAnnotator, GeminiConfig

    if from_env:
        monkeypatch.setenv("GEMINI_API_KEY", FAKE_KEY)
    err = _api_error(message(FAKE_KEY), code)
    secret = FAKE_KEY if from_env else "AIzaSyB" + "x" * 32
    annotator = GeminiAnnotator(GeminiConfig(max_retries=1), transport=_Raises(err), sleep=lambda s: None)
    with caplog.at_level(logging.DEBUG), pytest.raises(VLMRequestError) as info:
        annotator.annotate(np.zeros((36, 64, 3), np.uint8), "lift the box")
    rendered = "".join(traceback.format_exception(info.value))  # the whole chain, as a traceback prints it
    assert secret not in rendered and secret not in repr(info.value) and secret not in caplog.text
    assert "[REDACTED]" in rendered


def test_a_reply_that_holds_the_key_is_saved_redacted(monkeypatch, tmp_path):
    from joinjax.vlm.gemini import GeminiAnnotator, GeminiConfig

    monkeypatch.setenv("GOOGLE_API_KEY", FAKE_KEY)
    reply = json.dumps({**GOOD_REPLY, "label": f"the left wall (key {FAKE_KEY})"})
    annotator = GeminiAnnotator(GeminiConfig(record_dir=str(tmp_path)),
                                transport=lambda m, c, k: SimpleNamespace(text=reply), sleep=lambda s: None)  # fmt: skip
    annotation = annotator.annotate(np.zeros((36, 64, 3), np.uint8), "lift the box")
    saved = [p.read_text() for p in tmp_path.glob("*.json")]
    assert len(saved) == 1 and FAKE_KEY not in saved[0] and "[REDACTED]" in saved[0]
    assert FAKE_KEY not in annotation.target_description


# ================================================================ 5. data integrity
def test_a_nan_score_is_written_as_null_and_read_back_as_nan(tmp_path):
    plan = Plan.from_dict(plan_dict())
    plan = Plan(**{**plan.__dict__, "scores": {"S": float("nan"), "w_task": float("inf"), "S_d": 0.25}})
    path = plan.save(tmp_path / "plan.json")
    strict = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} written"))
    assert strict["scores"] == {"S": None, "w_task": None, "S_d": 0.25}
    back = Plan.load(path)
    assert math.isnan(back.scores["S"]) and back.scores["S_d"] == 0.25


@pytest.mark.parametrize("row", [{"score": {"nested": float("nan")}}, {"xs": [1.0, float("-inf")]},
                                 {"a": np.float32("nan")}])  # fmt: skip
def test_rows_never_hold_a_bare_nan_token(tmp_path, row):
    path = RowStore(tmp_path).write("k1", row)
    json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} written"))


def _row(key: str) -> dict:
    return {c: "x" for c in results.REQUIRED_COLUMNS} | {"key": key, "sweep": "s", "seed": 0, "success": True}


@pytest.mark.parametrize("corruption", ["truncated", "empty", "not an object", "another key", "missing columns", "binary"])
def test_a_corrupt_row_is_not_finished_and_is_moved_aside_on_resume(tmp_path, corruption):
    store = RowStore(tmp_path)
    store.write("k1", _row("k1"))
    assert store.has("k1")
    text = store.path("k1").read_text()
    broken = {"truncated": text[: len(text) // 2], "empty": "", "not an object": "[1]",
              "another key": json.dumps(_row("k2")), "missing columns": json.dumps({"key": "k1"}),
              "binary": "\x00\xff"}[corruption]  # fmt: skip
    store.path("k1").write_bytes(broken.encode("utf-8", "surrogateescape"))
    assert not store.has("k1")  # the trial is redone
    assert not store.path("k1").exists() and store.path("k1").with_name("k1.json.corrupt").exists()


def test_rows_made_by_other_code_are_not_reused():
    settings = {"scene": "box_lift", "method": {"name": "join"}}
    assert results.trial_key(settings, 0, code="rev-a") != results.trial_key(settings, 0, code="rev-b")
    assert results.trial_key(settings, 0) == results.trial_key(settings, 0, code=results.code_revision())


@pytest.mark.parametrize("breaker", ["unserialisable score", "folder is a file"])
def test_plan_save_leaves_no_temporary_file_on_failure(tmp_path, breaker):
    plan = Plan.from_dict(plan_dict())
    if breaker == "unserialisable score":
        plan = Plan(**{**plan.__dict__, "scores": {"S": object()}})
        target = tmp_path / "plan.json"
    else:
        (tmp_path / "run").write_text("a file, not a folder")
        target = tmp_path / "run" / "plan.json"
    with pytest.raises((PlanFileError, TypeError)):
        plan.save(target)
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name] and not (tmp_path / "plan.json").exists()


# ================================================================ 7. physical plausibility
class Recorder:
    """A ComplementRobot that records motion calls and serves scripted joint readings."""

    def __init__(self, readings):
        self.readings = list(readings)
        self.calls: list[str] = []
        self.stopped = False

    def joint_state(self):
        return np.array(self.readings.pop(0) if len(self.readings) > 1 else self.readings[0], float)

    def move_base_to(self, *a, **k):
        self.calls.append("move_base")

    def move_arm(self, *a, **k):
        self.calls.append("move_arm")

    def point_head(self, *a, **k):
        self.calls.append("point_head")

    def open_gripper(self, **k):
        self.calls.append("open_gripper")

    def close_gripper(self, **k):
        self.calls.append("close_gripper")

    def hand_back(self):
        self.calls.append("hand_back")

    def stop(self):
        self.stopped = True


@pytest.fixture(scope="module")
def stretch():
    from joinjax.robots import load_robot

    return load_robot("stretch3")


@pytest.fixture(scope="module")
def stretch_safety(stretch):
    from joinjax.hardware import SafetyLimits

    return SafetyLimits.from_robot(stretch)


def _bad(q, index, value):
    q = np.array(q, float)
    q[index] = value
    return q


@pytest.mark.parametrize("index,value", [(3, np.nan), (4, np.inf), (3, 7.5), (0, 50.0), (9, -np.inf)],
                         ids=["nan lift", "inf arm", "lift 7.5 m", "base 50 m away", "-inf tilt"])  # fmt: skip
def test_an_implausible_reading_at_the_start_sends_nothing(stretch, stretch_safety, index, value):
    from hardware.plans import Q_START, make_plan

    from joinjax.hardware import execute_plan
    from joinjax.hardware.errors import RobotStateError

    robot = Recorder([_bad(Q_START, index, value)])
    with pytest.raises(RobotStateError, match="reading"):
        execute_plan(make_plan(stretch), robot, safety=stretch_safety, dry_run=False, log=lambda s: None)
    assert robot.calls == []


@pytest.mark.parametrize("after", [1, 3, 6])
def test_a_reading_that_turns_non_finite_mid_execution_stops_before_the_next_command(stretch, stretch_safety, after):
    from hardware.plans import Q_START, make_plan

    from joinjax.hardware import execute_plan
    from joinjax.hardware.errors import RobotStateError

    # reading 0 builds the commands; readings 1..after precede the first `after` commands
    robot = Recorder([Q_START] * (after + 1) + [_bad(Q_START, 3, np.nan)])
    with pytest.raises(RobotStateError, match="joint_lift"):
        execute_plan(make_plan(stretch), robot, safety=stretch_safety, dry_run=False, log=lambda s: None)
    assert len(robot.calls) == after and robot.stopped


def _rigid(seed=0):
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = [0.3, -1.2, 1.1]
    return T


NOT_RIGID = {
    "scaled": lambda T: T @ np.diag([1.05, 1.05, 1.05, 1.0]),
    "reflected": lambda T: T @ np.diag([1.0, -1.0, 1.0, 1.0]),
    "sheared": lambda T: T @ np.array([[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
    "bad bottom row": lambda T: T + np.array([[0, 0, 0, 0]] * 3 + [[0, 0.1, 0, 0]]),
    "nan": lambda T: T * np.where(np.eye(4) == 1, np.nan, 1.0),
}


@pytest.mark.parametrize("kind", NOT_RIGID)
def test_camera_and_base_transforms_that_are_not_rigid_are_refused(kind):
    T = NOT_RIGID[kind](_rigid())
    for call in (lambda: camera.transform_points(T, [0.1, 0.2, 0.3]), lambda: camera.invert_transform(T),
                 lambda: camera.check_rigid(T, "T_world_cam"), lambda: _observation(T_world_cam=T),
                 lambda: _observation(T_world_anchor_base=T)):  # fmt: skip
        with pytest.raises(JoinError):
            call()
    # a rigid one passes and inverts exactly: T^-1 T = I (an independent inverse: numpy's)
    np.testing.assert_allclose(camera.invert_transform(_rigid(1)), np.linalg.inv(_rigid(1)), atol=1e-12)


def _observation(**changes):
    from joinjax.observation import Observation

    K = camera.Intrinsics(100.0, 100.0, 31.5, 17.5, 64, 36)
    fields = dict(q_anchor=np.zeros(7), T_world_anchor_base=np.eye(4), q_complement=np.zeros(10),
                  rgb=np.zeros((36, 64, 3), np.uint8), depth=np.full((36, 64), 1.5, np.float32), intrinsics=K,
                  T_world_cam=_rigid(), task="lift")  # fmt: skip
    return Observation(**{**fields, **changes})


@pytest.mark.parametrize("field,value", [("q_anchor", ["a"] * 7), ("q_complement", [[0.0, 0.0], [0.0]]),
                                         ("T_world_anchor_base", "eye"), ("T_world_cam", {"R": 1}),
                                         ("q_anchor", [10**400] * 7), ("intrinsics", {"fx": 100.0})])  # fmt: skip
def test_observation_fields_that_are_not_numbers_are_input_errors_naming_the_field(field, value):
    # used to escape as numpy's bare ValueError / OverflowError, or a TypeError, naming no field
    with pytest.raises(JoinError, match=f"Observation.{field}") as info:
        _observation(**{field: value})
    assert getattr(info.value, "field", field) == field


@pytest.mark.parametrize("depth", [np.full((36, 64), 1500, np.uint16), np.full((36, 64), 1500.0, np.float32),
                                   np.full((36, 64), 2, np.int32)], ids=["uint16 mm", "float mm", "int32"])  # fmt: skip
def test_depth_in_millimetres_is_refused_not_read_as_metres(depth):
    with pytest.raises(camera.CameraError, match="millimetres|float metres"):
        _observation(depth=depth)


def test_robust_depth_reads_uint16_millimetres_only_with_a_scale():
    depth = np.full((9, 9), 1234, np.uint16)
    with pytest.raises(camera.CameraError, match="depth_scale=0.001"):
        camera.robust_depth(depth, (4, 4))
    assert camera.robust_depth(depth, (4, 4), depth_scale=0.001) == pytest.approx(1.234)


def test_the_cloud_is_every_valid_pixel_deprojected_like_a_loop_over_pixels():
    """`cloud_world(obs)` against a loop written from its docstring: a pixel is kept when its depth
    is in (0, MAX_CLOUD_DEPTH] (NaN, +-inf, 0, negative and farther depths are not), and its point
    is T_world_cam (z (u - cx) / fx, z (v - cy) / fy, z), in row-major pixel order."""
    from joinjax.planner import MAX_CLOUD_DEPTH, cloud_world

    rng = np.random.default_rng(3)
    depth = rng.uniform(0.2, 3.0, (36, 64)).astype(np.float32)
    bad = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.5, MAX_CLOUD_DEPTH + 1.0], size=300)
    depth.reshape(-1)[rng.choice(depth.size, 300, replace=False)] = bad
    depth[5, 7] = MAX_CLOUD_DEPTH  # the limit itself is kept
    obs = _observation(depth=depth, T_world_cam=_rigid(4))
    K, T = obs.intrinsics, obs.T_world_cam
    want = []
    for v in range(36):
        for u in range(64):
            z = float(depth[v, u])
            if np.isfinite(z) and 0.0 < z <= MAX_CLOUD_DEPTH:
                want.append(T[:3, :3] @ [z * (u - K.cx) / K.fx, z * (v - K.cy) / K.fy, z] + T[:3, 3])
    got = cloud_world(obs)
    assert len(want) == 36 * 64 - 300 and got.shape == (len(want), 3)
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-12)
    for bucket in (7, len(want)):  # and max_points is that loop's even stride
        idx = np.linspace(0, len(want) - 1, bucket).round().astype(int)
        np.testing.assert_allclose(cloud_world(obs, max_points=bucket), np.array(want)[idx], rtol=0, atol=1e-12)


def test_points_kilometres_away_stay_out_of_the_phase3_cloud():
    from joinjax.planner import MAX_CLOUD_DEPTH, cloud_world

    depth = np.full((36, 64), 1.5, np.float32)
    depth[:4, :5] = 3000.0  # 20 outliers, 3 km away
    depth[10, 10] = MAX_CLOUD_DEPTH  # the limit itself is kept
    cloud = cloud_world(_observation(depth=depth))
    assert len(cloud) == 36 * 64 - 20
    assert np.max(np.linalg.norm(cloud - _rigid()[:3, 3], axis=1)) <= MAX_CLOUD_DEPTH * np.sqrt(3) + 1e-6


@pytest.mark.parametrize("fx,fy,cx,cy", [(1e-9, 100, 31.5, 17.5), (100, 1e9, 31.5, 17.5), (100, 100, 5000, 17.5),
                                         (100, 100, 31.5, float("nan")), (float("inf"), 100, 31.5, 17.5)])  # fmt: skip
def test_implausible_intrinsics_are_refused(fx, fy, cx, cy):
    with pytest.raises(camera.CameraError):
        camera.Intrinsics(fx, fy, cx, cy, 64, 36)


@pytest.mark.parametrize("v", [(1e200, 1e200, 0.0), (-1e300, 0.0, 1e300), (1e308, 1e308, 1e308)])
def test_directions_whose_norm_overflows_stay_directions(v):
    from joinjax.vlm.schema import Annotation

    expected = np.sign(v) * (np.abs(v) == np.max(np.abs(v)))  # the components of largest magnitude
    expected = expected / np.linalg.norm(expected)
    a = Annotation(image_size=IMAGE, mode="same_object", target_pixel=(10.0, 10.0), target_description="x",
                   motion_type="linear", d_cam_linear=v)  # fmt: skip
    np.testing.assert_allclose(a.d_cam_linear, expected, atol=1e-12)
    np.testing.assert_allclose(camera.transform_directions(np.eye(3), v), expected, atol=1e-12)


@pytest.mark.parametrize("size", [(1280, 720), (64, 36), (360, 640)])
def test_an_annotation_made_for_another_image_size_is_refused(size):
    from joinjax.planner import JoinPlanner
    from joinjax.vlm.schema import Annotation

    obs = _observation()  # 64 x 36
    ann = Annotation(image_size=size, mode="same_object", target_pixel=(10.0, 10.0), target_description="x",
                     motion_type="linear", d_cam_linear=(0.0, 0.0, 1.0))  # fmt: skip
    host = SimpleNamespace(config=PlannerConfig())
    if tuple(size) == obs.image_size:
        p, _, _ = JoinPlanner.locate(host, obs, ann)
        # p_cam = z ((u - cx) / fx, (v - cy) / fy, 1) at z = 1.5, then T_world_cam (independently)
        p_cam = 1.5 * np.array([(10 - 31.5) / 100, (10 - 17.5) / 100, 1.0])
        np.testing.assert_allclose(p, _rigid()[:3, :3] @ p_cam + _rigid()[:3, 3], atol=1e-9)
    else:
        with pytest.raises(AnnotationError, match="image_size"):
            JoinPlanner.locate(host, obs, ann)


@pytest.mark.parametrize("annotation", [None, dict(GOOD_REPLY), SimpleNamespace(uv=(10.0, 10.0))])
def test_an_annotator_that_returns_no_annotation_is_an_annotation_error(annotation):
    # None / a dict skipped the image-size check (getattr default) and failed as an AttributeError
    from joinjax.planner import JoinPlanner

    host = SimpleNamespace(config=PlannerConfig())
    with pytest.raises(AnnotationError, match="annotation: expected a joinjax.vlm.Annotation") as info:
        JoinPlanner.locate(host, _observation(), annotation)
    assert info.value.field == "annotation"


@pytest.mark.parametrize("obs", [None, {"q_anchor": np.zeros(7)}, "obs"])
def test_a_planner_given_something_other_than_an_observation_says_so(obs):
    from joinjax.planner import JoinPlanner
    from joinjax.untrusted import InputError

    host = SimpleNamespace(anchor=SimpleNamespace(nq=7), complement=SimpleNamespace(nq=10))
    with pytest.raises(InputError, match="joinjax.Observation") as info:
        JoinPlanner.check_observation(host, obs)
    assert info.value.field == "obs"


# ================================================================ 8. paths stay inside their folders
@pytest.mark.parametrize("out", ["../x/plan.json", "../../plan.json", "a/../../plan.json", "/tmp/elsewhere/plan.json"])
def test_plan_paths_cannot_leave_the_run_folder(tmp_path, out):
    run = tmp_path / "run"
    run.mkdir()
    plan = Plan.from_dict(plan_dict())
    with pytest.raises(PlanFileError, match="plan path|leaves"):
        plan.save(out, inside=run)
    if not out.startswith("/"):
        with pytest.raises(PlanFileError, match=r"'\.\.'"):
            plan.save(run / out)  # joined by a caller: '..' refused
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["run"]


@pytest.mark.parametrize("key", ["../evil", "/etc/passwd", "a/b", "..", "", "k" * 65, "a\x00b"])
def test_row_keys_cannot_leave_the_rows_folder(tmp_path, key):
    with pytest.raises(ResultsError, match="key"):
        RowStore(tmp_path / "res").write(key, {"x": 1})
    assert not list(tmp_path.rglob("*.json"))


@pytest.mark.parametrize("sweep", ["../../x", "a/b", "..", "/abs"])
def test_sweep_names_cannot_leave_the_results_root(tmp_path, sweep):
    with pytest.raises(ResultsError, match="sweep"):
        results.provenance(sweep)
    with pytest.raises(ResultsError, match="sweep"):
        RowStore(tmp_path / "res").write("k1", {"sweep": sweep})
    if sweep != "a/b":  # a folder inside the root is allowed there (but not as a sweep name)
        with pytest.raises(ResultsError, match="leaves|relative"):
            RowStore(sweep, root=tmp_path)
    assert not list(tmp_path.rglob("*.json"))


def test_rows_and_tables_are_never_written_through_links_that_leave_the_folder(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    res = tmp_path / "res"
    RowStore(res).write("k1", _row("k1"))
    (outside / "victim.csv").write_text("precious\n")
    (res / "trials.csv").symlink_to(outside / "victim.csv")
    collect(res, progress=False)
    assert (outside / "victim.csv").read_text() == "precious\n"
    assert not (res / "trials.csv").is_symlink() and "k1" in (res / "trials.csv").read_text()
    # a rows folder that is a link out of the results folder
    res2 = tmp_path / "res2"
    res2.mkdir()
    (res2 / "rows").symlink_to(outside, target_is_directory=True)
    with pytest.raises(ResultsError, match="leaves"):
        RowStore(res2).write("k1", _row("k1"))
    assert not list(outside.glob("*.json"))


@pytest.mark.parametrize("name", ["../escape", "a/b", ".."])
def test_exchange_names_stay_inside_record_dir(tmp_path, name):
    from joinjax.vlm.gemini import GeminiAnnotator, GeminiConfig

    annotator = GeminiAnnotator(GeminiConfig(record_dir=str(tmp_path / "rec")),
                                transport=lambda m, c, k: SimpleNamespace(text=json.dumps(GOOD_REPLY)))  # fmt: skip
    request = annotator.build_request(np.zeros((36, 64, 3), np.uint8), "lift")
    with pytest.raises(ReplayError, match="exchange name"):
        annotator._record(annotator.send(request, name=name))
    assert not list(tmp_path.rglob("*.json"))


@pytest.mark.parametrize("blocker", ["file", "file_parent"])
def test_output_folders_that_are_files_give_one_line_naming_the_path(tmp_path, blocker):
    (tmp_path / "x").write_text("I am a file")
    target = tmp_path / "x" / "plan.json" if blocker == "file" else tmp_path / "x" / "deeper" / "plan.json"
    with pytest.raises(PlanFileError) as info:
        Plan.from_dict(plan_dict()).save(target)
    assert str(tmp_path / "x") in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ResultsError) as info:
        RowStore(tmp_path / "x").write("k1", {"a": 1})
    assert str(tmp_path / "x") in str(info.value) and "\n" not in str(info.value)


# ================================================================ 9. atomic writes, validated plan files
def test_a_failed_collect_leaves_the_previous_tables_and_no_temporaries(tmp_path, monkeypatch):
    import pyarrow.csv as pcsv

    store = RowStore(tmp_path)
    store.write("k1", _row("k1"))
    collect(tmp_path, progress=False)
    before = {p.name: p.read_bytes() for p in tmp_path.glob("trials.*")}
    store.write("k2", _row("k2"))

    def full_disk(table, where, *a, **k):
        Path(where).write_text("half a tab")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pcsv, "write_csv", full_disk)
    with pytest.raises(ResultsError, match="No space left"):
        collect(tmp_path, progress=False)
    assert {p.name: p.read_bytes() for p in tmp_path.glob("trials.*")} == before  # parquet and CSV still agree
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_temporary_names_are_per_process_and_per_call(tmp_path):
    names = {untrusted._tmp_name(tmp_path / "trials.csv").name for _ in range(50)}
    assert len(names) == 50 and all(f".{os.getpid()}." in n for n in names)


BAD_PLAN_FIELDS = [
    ("unknown field", lambda d: d | {"q_graps": d["q_grasp"]}, "q_graps"),
    ("missing field", lambda d: {k: v for k, v in d.items() if k != "T_world_grasp"}, "T_world_grasp"),
    ("string numbers", lambda d: d | {"q_grasp": ["0.1"] * 10}, "q_grasp"),
    ("wrong-shaped transform", lambda d: d | {"T_world_grasp": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "T_world_grasp"),
    ("non-rigid transform", lambda d: d | {"T_base_grasp": (2 * np.eye(4)).tolist()}, "T_base_grasp"),
    ("joint count mismatch", lambda d: d | {"q_view": [0.0] * 9}, "q_view"),
    ("boolean number", lambda d: d | {"base_pose_world": [True, 0.0, 0.0]}, "base_pose_world"),
    ("string count", lambda d: d | {"counts": {"phase2": {"reach": "3"}}}, "counts.phase2.reach"),
    ("null position", lambda d: d | {"p_world_target": None}, "p_world_target"),
    ("integer beyond float", lambda d: d | {"q_grasp": [10**400] * 10}, "q_grasp"),
    ("nested list as a number", lambda d: d | {"approach_world": [[1.0], 0.0, 0.0]}, "approach_world"),
]  # fmt: skip


@pytest.mark.parametrize("what,change,field", BAD_PLAN_FIELDS, ids=[b[0] for b in BAD_PLAN_FIELDS])
def test_plan_files_with_bad_fields_fail_at_load_naming_the_field(tmp_path, what, change, field):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(change(plan_dict())))
    with pytest.raises(PlanFileError, match=field) as info:
        Plan.load(path)
    assert info.value.field == field and str(path) in str(info.value)


def test_a_valid_plan_file_round_trips_exactly(tmp_path):
    plan = Plan.from_dict(plan_dict())
    back = Plan.load(plan.save(tmp_path / "plan.json"))
    assert back.to_dict() == plan.to_dict() == {**plan_dict(), "q_view": [0.0] * 10}


# ================================================================ 10. config ranges
BAD_RANGES = [
    ({"base_pose": {"ik_iterations": -1}}, "planner.base_pose.ik_iterations"),
    ({"grasp": {"ik_iterations": -3}}, "planner.grasp.ik_iterations"),
    ({"grasp": {"pos_tol": -1e-3}}, "planner.grasp.pos_tol"),
    ({"grasp": {"rot_tol": 0.0}}, "planner.grasp.rot_tol"),
    ({"grasp": {"ik_damping": -0.01}}, "planner.grasp.ik_damping"),
    ({"base_pose": {"ik_damping_floor": -1e-5}}, "planner.base_pose.ik_damping_floor"),
    ({"base_pose": {"min_depth": 4.0, "max_depth": 3.0}}, "planner.base_pose.min_depth"),
    ({"grasp": {"n_seeds": 0}}, "planner.grasp.n_seeds"),
    ({"grasp": {"n_seeds": -2}}, "planner.grasp.n_seeds"),
    ({"depth_window": 4}, "planner.depth_window"),
    ({"base_pose": {"refine_steps": -1}}, "planner.base_pose.refine_steps"),
    ({"base_pose": {"margin": -0.1}}, "planner.base_pose.margin"),
    # NaN slipped past the phase configs' own `x < 0` checks (NaN compares false), and these
    # fields had no range rule: the runway step divides, the tolerances gate the rollout
    ({"grasp": {"base_margin": float("nan")}}, "planner.grasp.base_margin"),
    ({"grasp": {"base_runway_step": float("nan")}}, "planner.grasp.base_runway_step"),
    ({"grasp": {"base_runway_step": -1.0}}, "planner.grasp.base_runway_step"),
    ({"grasp": {"arm_margin": float("nan")}}, "planner.grasp.arm_margin"),
    ({"grasp": {"rollout_damping": float("nan")}}, "planner.grasp.rollout_damping"),
    ({"grasp": {"rollout_pos_tol": float("nan")}}, "planner.grasp.rollout_pos_tol"),
    ({"grasp": {"rollout_rot_tol": float("inf")}}, "planner.grasp.rollout_rot_tol"),
    ({"grasp": {"rollout_regrasp_span": -1.0}}, "planner.grasp.rollout_regrasp_span"),
    ({"grasp": {"arm_check_lifts": [0.0, float("nan")]}}, "planner.grasp.arm_check_lifts[1]"),
    ({"grasp": {"rollout_joint_cost": [1.0, float("nan")]}}, "planner.grasp.rollout_joint_cost[1]"),
    ({"grasp": {"rollout_virtual_limits": [[float("nan"), 0.3]]}}, "planner.grasp.rollout_virtual_limits[0][0]"),
    # the drive filter's floor map had no rule at all: a NaN cell size, a map that reaches nowhere
    ({"free_space": {"resolution": float("nan")}}, "planner.free_space.resolution"),
    ({"free_space": {"margin": float("nan")}}, "planner.free_space.margin"),
    ({"free_space": {"padding": float("inf")}}, "planner.free_space.padding"),
    ({"free_space": {"max_range": 0.0}}, "planner.free_space.max_range"),
    ({"free_space": {"max_range": float("nan")}}, "planner.free_space.max_range"),
    ({"free_space": {"size": 64.0}}, "planner.free_space.size"),
]  # fmt: skip


@pytest.mark.parametrize("settings,field", BAD_RANGES, ids=[b[1] for b in BAD_RANGES])
def test_out_of_range_settings_are_refused_at_construction_naming_the_field(settings, field):
    with pytest.raises(ConfigError) as info:
        PlannerConfig.from_dict(settings)
    assert info.value.field == field and str(info.value).startswith(field)


@pytest.mark.parametrize("changes", [{"timeout_s": float("nan")}, {"max_retries": -1}, {"backoff_multiplier": float("inf")},
                                     {"max_side": 10.5}, {"jpeg_quality": 0}, {"deadline_s": -1.0}])  # fmt: skip
def test_gemini_settings_out_of_range_are_refused_naming_them(changes):
    from joinjax.vlm.gemini import GeminiConfig, GeminiConfigError

    with pytest.raises(GeminiConfigError, match=next(iter(changes)).split("_")[0]):
        GeminiConfig(**changes)


def test_direct_construction_is_checked_too():
    from joinjax.base_pose import BasePoseConfig
    from joinjax.grasp import GraspConfig

    with pytest.raises(ConfigError, match="planner.grasp.ik_iterations"):
        PlannerConfig(grasp=GraspConfig(ik_iterations=-1))
    with pytest.raises(ConfigError, match="planner.base_pose.n_headings"):
        PlannerConfig(base_pose=BasePoseConfig(n_headings=2.5))
    assert PlannerConfig().base_pose.weights == pytest.approx((0.30, 0.35, 0.35))


@pytest.mark.parametrize("cls,changes,field", [
    ("grasp", {"runway_t": 0.0}, "planner.grasp.runway_t"),
    ("grasp", {"runway_t": -1.0}, "planner.grasp.runway_t"),
    ("grasp", {"rot_weight": float("nan")}, "planner.grasp.rot_weight"),
    ("grasp", {"n_rolls": True}, "planner.grasp.n_rolls"),
    ("base", {"sigma_d": 0.0}, "planner.base_pose.sigma_d"),
    ("base", {"delta_star": float("inf")}, "planner.base_pose.delta_star"),
    ("base", {"weights": (float("nan"), 0.5, 0.5)}, "planner.base_pose.weights[0]"),
    ("base", {"weights": (0.0, 0.0, 0.0)}, "planner.base_pose.weights"),
    ("base", {"weights": (1.0, 2.0)}, "planner.base_pose.weights"),
    ("base", {"min_depth": 3.0, "max_depth": 1.0}, "planner.base_pose.min_depth"),
    ("base", {"camera": (462.0, 462.0, 319.5, 179.5, 640.5, 360)}, "planner.base_pose.camera[4] (width)"),
])  # fmt: skip
def test_phase_configs_built_alone_refuse_what_the_planner_config_refuses(cls, changes, field):
    # a BasePoseConfig / GraspConfig built by hand (a script driving one phase) is held to the
    # same ranges as one read from Hydra, and its error names the field as the Hydra tree does
    from joinjax.base_pose import BasePoseConfig
    from joinjax.grasp import GraspConfig

    with pytest.raises(ConfigError) as info:
        (GraspConfig if cls == "grasp" else BasePoseConfig)(**changes)
    assert info.value.field == field


def test_base_pose_config_weights_are_normalised_and_a_tuple():
    from joinjax.base_pose import BasePoseConfig

    cfg = BasePoseConfig(weights=[1.0, 1.0, 2.0])
    assert cfg.weights == pytest.approx((0.25, 0.25, 0.5)) and isinstance(cfg.weights, tuple)
    hash(cfg)  # a static argument of the jitted Phase 2
    assert BasePoseConfig().weights == (0.30, 0.35, 0.35)


def _ball_cases(seed: int, hole):
    """(obs, its full cloud, [3 ball centres]) on random depths with holes (``hole``: 0 or NaN):
    centres in front of, around and behind the camera (z_cam 1.0, 0.25, -0.5 along a pixel's ray)."""
    from joinjax.planner import cloud_world

    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.2, 3.0, (36, 64)).astype(np.float32)
    depth[rng.random((36, 64)) < 0.1] = hole
    obs = _observation(depth=depth, T_world_cam=_rigid(seed))
    full = cloud_world(obs)
    T = obs.T_world_cam
    centres = []
    for z_cam in (1.0, 0.25, -0.5):
        centre = full[rng.integers(len(full))]
        centres.append(T[:3, 3] + (centre - T[:3, 3]) * z_cam / ((centre - T[:3, 3]) @ T[:3, 2]))
    return obs, full, centres


@pytest.mark.parametrize("seed", range(6))
def test_the_near_crop_keeps_every_point_of_the_ball_and_changes_nothing_after_the_exact_crop(seed):
    """`cloud_world(obs, near=(p, r))` is the full cloud's points within r of p (in pixel order;
    a superset by 1e-6 m of slack, no farther point), so Phase 3's exact crop (`pad_points`) is the same with and without it;
    centres in front of, around and behind the camera, on random depths with holes and outliers."""
    from joinjax.grasp import pad_points
    from joinjax.planner import cloud_world

    obs, full, centres = _ball_cases(seed, 0.0)
    T = obs.T_world_cam
    for z_cam, centre in zip((1.0, 0.25, -0.5), centres):
        for radius in (0.05, 0.3, 1.0):
            near = cloud_world(obs, near=(centre, radius))
            ball = full[np.linalg.norm(full - centre, axis=1) <= radius]
            assert len(near) <= len(full)
            # only the ball's points (and those within the 1e-6 m slack of its surface) are made
            assert np.all(np.linalg.norm(near - centre, axis=1) <= radius + 1e-5), (z_cam, radius)
            kept = {tuple(p) for p in near}
            assert all(tuple(p) in kept for p in ball), (z_cam, radius)
            for bucket in (16, 4096):
                a, b = pad_points(full, bucket, centre, radius), pad_points(near, bucket, centre, radius)
                assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    # and the crop is a real one: a small ball in front of the camera keeps a small part of the frame
    centre = T[:3, 3] + 1.5 * T[:3, 2]
    assert len(cloud_world(obs, near=(centre, 0.1))) < 0.2 * len(full)


@pytest.mark.parametrize("seed", range(4))
def test_max_points_makes_only_the_points_pad_points_would_keep(seed):
    """`cloud_world(obs, near=(p, r), max_points=b)` (what Phase 3 asks for) is the cloud's points
    that `pad_points(cloud_world(obs), b, p, r)` keeps, in its order: the even stride is taken over
    the ball's pixels before any point is made; without ``near``, over every valid pixel."""
    from joinjax.grasp import pad_points
    from joinjax.planner import cloud_world

    obs, full, centres = _ball_cases(100 + seed, np.nan)
    subsampled_in_a_window = 0
    for z_cam, centre in zip((1.0, 0.25, -0.5), centres):
        for radius in (0.3, 1.0, 5.0):
            n_ball = int(np.sum(np.linalg.norm(full - centre, axis=1) <= radius))
            for bucket in (1, 16, 97, n_ball, n_ball + 5):
                bucket = max(bucket, 1)
                want, ok = pad_points(full, bucket, centre, radius)
                got = cloud_world(obs, near=(centre, radius), max_points=bucket)
                assert len(got) == int(ok.sum()), (z_cam, radius, bucket)
                np.testing.assert_allclose(got, want[ok], rtol=0, atol=1e-12)
                subsampled_in_a_window += z_cam == 1.0 and radius == 0.3 and 1 < bucket < n_ball
    # not vacuous: in front of the camera (a cut window) a small ball holds more points than the buckets
    assert subsampled_in_a_window >= 2
    for bucket in (5, 500):
        want, ok = pad_points(full, bucket)
        np.testing.assert_allclose(cloud_world(obs, max_points=bucket), want[ok], rtol=0, atol=1e-12)
    for bad in (0, -3, 2.5, True, "4096"):
        with pytest.raises(ValueError, match="max_points must be an integer >= 1"):
            cloud_world(obs, max_points=bad)


def test_pad_points_drops_non_finite_rows_crops_subsamples_evenly_and_pads():
    """`grasp.pad_points` against a loop written from its docstring: non-finite rows never kept, the
    crop is |p - c| <= r, more than ``bucket`` survivors are subsampled at even strides (first and
    last kept), fewer are zero-padded with valid = False."""
    from joinjax.grasp import pad_points

    rng = np.random.default_rng(7)
    pts = rng.uniform(-1.0, 1.0, (500, 3))
    pts[::17, 1] = np.nan
    pts[5::23, 2] = np.inf
    pts[9::31, 0] = -np.inf
    centre, radius = np.array([0.1, -0.2, 0.05]), 0.8

    def by_hand(points, bucket, c, r):
        kept = [p for p in points if all(np.isfinite(p)) and (c is None or np.sqrt(sum((p - c) ** 2)) <= r)]
        if len(kept) > bucket:
            kept = [kept[int(round(i * (len(kept) - 1) / (bucket - 1)))] for i in range(bucket)]
        out, ok = np.zeros((bucket, 3)), np.zeros(bucket, bool)
        for i, p in enumerate(kept):
            out[i], ok[i] = p, True
        return out, ok

    for c, r in ((centre, radius), (None, None), (centre, 0.0)):
        n_kept = int(by_hand(pts, 10_000, c, r)[1].sum())
        for bucket in (16, 97, n_kept, n_kept + 50):
            bucket = max(bucket, 2)
            got, want = pad_points(pts, bucket, c, r), by_hand(pts, bucket, c, r)
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12, err_msg=f"bucket {bucket}")
            assert np.array_equal(got[1], want[1]) and got[0].shape == (bucket, 3)
            assert np.all(np.isfinite(got[0])) and not np.any(got[0][~got[1]])


# ================================================================ review of the hostile inputs (12 defects)
# Each test is named after the defect it pins; each input once escaped untyped, hung, or was
# silently read as something else.
def _parsed_corner(point_yx, size=(64, 36)):
    return parse_reply(json.dumps({**GOOD_REPLY, "point": list(point_yx)}), image_size=size)


@pytest.mark.parametrize("point_yx", [(0, 0), (0, 1000), (1000, 0), (1000, 1000)])
def test_every_corner_of_a_parsed_reply_reads_the_corner_pixel_not_outside_the_image(point_yx):
    # Gemini's 1000 is the far edge of the image (u = W - 0.5), which Annotation accepts, but
    # floor(u + 0.5) == W: planning raised DepthError "outside the image"
    from joinjax.planner import JoinPlanner

    W, H = 64, 36
    depth = (1.0 + 0.01 * np.arange(W)[None, :] + 0.1 * np.arange(H)[:, None]).astype(np.float32)
    ann = _parsed_corner(point_yx, (W, H))
    col, row = (W - 1 if point_yx[1] == 1000 else 0), (H - 1 if point_yx[0] == 1000 else 0)
    assert camera.robust_depth(depth, ann.uv, window=1) == pytest.approx(float(depth[row, col]))
    host = SimpleNamespace(config=PlannerConfig())  # and the planner's deprojection of it
    p_world, _, _ = JoinPlanner.locate(host, _observation(depth=depth, T_world_cam=np.eye(4)), ann)
    assert np.all(np.isfinite(p_world))


@pytest.mark.parametrize("uv", [(-0.5 - 5e-7, 3.0), (63.5 + 5e-7, 35.5 + 5e-7), (2.0, -0.5 - 5e-7)])
def test_pixels_within_the_annotation_slack_of_the_border_read_the_border_pixel(uv):
    depth = np.arange(36 * 64, dtype=np.float32).reshape(36, 64) / 1000 + 1.0
    col, row = (int(min(max(round(c), 0), n - 1)) for c, n in zip(uv, (64, 36)))
    assert camera.robust_depth(depth, uv, window=1) == pytest.approx(float(depth[row, col]))
    with pytest.raises(camera.DepthError, match="outside"):  # beyond the slack it is still off the image
        camera.robust_depth(depth, (64.0, 3.0), window=1)


@pytest.mark.parametrize("weights, want", [([1e308] * 3, (1 / 3,) * 3), ([1e200, 1e200, 0.0], (0.5, 0.5, 0.0)),
                                           ([1e308, 0.0, 0.0], (1.0, 0.0, 0.0))])  # fmt: skip
def test_config_weights_whose_sum_overflows_are_normalised_not_zeroed(weights, want):
    # their sum overflowed to inf and w / inf normalised them to (0, 0, 0)
    got = PlannerConfig.from_dict({"base_pose": {"weights": weights}}).base_pose.weights
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("weights", [[1e39, 0.0, 0.0], [3e38, 3e38, 0.0], [1e30, 1e30, 1e30], [1e-300, 0.0, 0.0]])
def test_per_call_weights_beyond_float32_are_config_errors_before_planning(weights):
    # [1e39, 0, 0] was a bare ValueError (inf in float32); [3e38, 3e38, 0] overflowed S and gave
    # another base pose than [0.5, 0.5, 0]; [1e-300, 0, 0] flushed to all zero weights
    from joinjax.config_checks import check_weights
    from joinjax.planner import JoinPlanner

    with pytest.raises(ConfigError, match="weights: the weights sum to .*float32") as info:
        check_weights(weights)
    assert info.value.field == "weights"
    with pytest.raises(ConfigError) as info:  # what plan(weights=...) runs first
        JoinPlanner.drive(SimpleNamespace(), _observation(), obstacles=None, annotator=None, weights=weights)
    assert info.value.field == "weights"
    check_weights([100.0, 50.0, 1.0])  # any sane scale still passes, unnormalised
    check_weights(np.array([1.0, 0.0, 0.0], np.float32))


def _translated(T, t):
    T = np.array(T, np.float64)
    T[:3, 3] += t
    return T


@pytest.mark.parametrize("field", ["T_world_anchor_base", "T_world_cam", "q_complement"])
@pytest.mark.parametrize("offset", [1e39, 1e300, 2e4])
def test_observation_positions_far_from_the_world_origin_are_refused_naming_the_field(field, offset):
    # 1e39 m passed the Observation and overflowed float32 in make_problem: a bare ValueError
    from joinjax.observation import MAX_WORLD_COORD
    from joinjax.untrusted import InputError

    ok = _observation()
    value = np.r_[offset, ok.q_complement[1:]] if field == "q_complement" else _translated(getattr(ok, field), [offset, 0, 0])
    with pytest.raises(InputError, match=f"Observation.{field} .* bound of {MAX_WORLD_COORD:g} m") as info:
        _observation(**{field: value})
    assert info.value.field == field
    near = np.r_[5e3, ok.q_complement[1:]] if field == "q_complement" else _translated(getattr(ok, field), [5e3, 0, 0])
    _observation(**{field: near})  # a big room is still an observation


@pytest.mark.parametrize("turns", [1, -3, 1e7, 1e9])
def test_a_base_yaw_of_many_turns_is_wrapped_to_the_same_heading(turns):
    # yaw + 2 pi * 1e7 reached the float32 kernels as 6.3e7 rad, where float32's spacing is 4 rad
    ok = _observation()
    q = np.array(ok.q_complement)
    q[2] += 2 * np.pi * turns
    given = q.copy()
    obs = _observation(q_complement=q)
    assert np.array_equal(q, given)  # the caller's array is not written
    assert -np.pi <= obs.q_complement[2] <= np.pi
    tol = 2 * np.spacing(abs(given[2])) + 1e-15  # float64's own rounding of the caller's yaw + 2 pi k
    assert abs(obs.q_complement[2] - ok.q_complement[2]) < tol
    assert abs(np.float32(obs.q_complement[2]) - ok.q_complement[2]) < tol + 1e-7  # what the kernels read
    assert np.allclose(obs.T_world_base, ok.T_world_base, rtol=0, atol=tol)
    assert np.array_equal(np.delete(obs.q_complement, 2), np.delete(ok.q_complement, 2))


def test_a_base_yaw_in_range_is_kept_bit_for_bit():
    ok = _observation()
    for yaw in (np.pi, -np.pi, 0.3):
        q = np.array(ok.q_complement)
        q[2] = yaw
        assert _observation(q_complement=q).q_complement[2] == yaw


@pytest.mark.parametrize("name", ["p_world_target", "p_world_anchor_ee"])
def test_make_problem_values_beyond_float32_are_input_errors_naming_them(name):
    import warnings

    from joinjax.base_pose import make_problem
    from joinjax.collision import CollisionWorld
    from joinjax.untrusted import InputError

    args = {"p_world_target": [1.0, 0.0, 0.8], "p_world_anchor_ee": [1.2, 0.2, 0.8], name: [1e39, 0.0, 0.0]}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the typed error says it; numpy's cast warning does not
        with pytest.raises(InputError, match=f"{name} has non-finite values in float32") as info:
            make_problem(args["p_world_target"], args["p_world_anchor_ee"], np.eye(4), CollisionWorld.empty(), np.zeros(10))
    assert info.value.field == name


@pytest.mark.parametrize("field, value", [("fx", np.array(np.nan)), ("fx", np.array(-5.0)), ("width", np.array(-5)),
                                          ("fy", __import__("decimal").Decimal("NaN")), ("cx", [31.5]),
                                          ("fx", (100.0,)), ("width", 64.5), ("height", np.array([36])),
                                          ("fx", True), ("cy", np.array(17.5 + 1j)), ("width", 10**400)])  # fmt: skip
def test_scalar_like_intrinsics_are_checked_not_waved_through(field, value):
    # 0-d numpy arrays, Decimal and lists skipped every check: NaN fx accepted, fx=-5 mirrored the target
    fields = dict(fx=100.0, fy=100.0, cx=31.5, cy=17.5, width=64, height=36)
    with pytest.raises(camera.CameraError, match=f"Intrinsics.{field}"):
        camera.Intrinsics(**{**fields, field: value})


def test_scalar_like_intrinsics_become_python_numbers():
    from decimal import Decimal
    from fractions import Fraction

    K = camera.Intrinsics(np.array(100.0), Decimal("100"), Fraction(63, 2), np.float64(17.5), 64.0, np.array(36))
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (100.0, 100.0, 31.5, 17.5, 64, 36)
    assert type(K.fx) is float and type(K.fy) is float and type(K.width) is int and type(K.height) is int
    assert _observation(intrinsics=K).image_size == (64, 36)
    assert all(type(s) is int for s in _observation(intrinsics=K).image_size)  # was (64.0, 36.0)


def test_jax_valued_intrinsics_are_checked_by_the_observation_and_still_differentiate():
    import jax
    import jax.numpy as jnp

    from joinjax.untrusted import InputError

    bad = camera.Intrinsics(jnp.asarray(float("nan")), 100.0, 31.5, 17.5, 64, 36)  # a pytree leaf: not checked here
    with pytest.raises(InputError, match="Observation.intrinsics.*fx") as info:
        _observation(intrinsics=bad)
    assert info.value.field == "intrinsics"
    # jax rebuilds Intrinsics with any leaves (a gradient's are negative): still allowed
    K = camera.Intrinsics(100.0, 100.0, 31.5, 17.5, 64, 36)
    grad = jax.grad(lambda k: -camera.project(jnp.array([0.1, 0.2, 1.0]), k)[0])(K)
    assert float(grad.fx) == pytest.approx(-0.1) and float(grad.cy) == 0.0


@pytest.mark.parametrize("call, needle", [(lambda: camera.Intrinsics.from_matrix("abc", 64, 36), "from_matrix: K"),
                                          (lambda: camera.Intrinsics.from_fov("64", 36, 60.0), "from_fov: width"),
                                          (lambda: camera.Intrinsics.from_fov(64, 36, None), "from_fov: fovy_deg"),
                                          (lambda: camera.Intrinsics.from_fov(64, 36, 60.0, "90"), "from_fov: fovx_deg")])  # fmt: skip
def test_intrinsics_constructors_given_text_are_camera_errors(call, needle):
    with pytest.raises(camera.CameraError, match=needle):
        call()


def test_a_fifo_is_refused_not_read_forever(tmp_path):
    # open() of a FIFO blocks until a writer comes: Plan.load and collect() hung
    fifo = tmp_path / "p.json"
    os.mkfifo(fifo)
    with watchdog(20):
        with pytest.raises(untrusted.InputError, match="not a regular file"):
            untrusted.read_text(fifo)
        with pytest.raises(PlanFileError, match="p.json: is not a regular file") as info:
            Plan.load(fifo)
        assert info.value.path == str(fifo)
    res = tmp_path / "res"
    (res / "rows").mkdir(parents=True)
    os.mkfifo(res / "rows" / "k.json")
    with watchdog(20):
        for call in (lambda: collect(res, progress=False), lambda: load_table(res)):
            with pytest.raises(ResultsError, match="k.json: is not a regular file"):
                call()
        assert RowStore(res).has("k") is False


@pytest.mark.parametrize("name", ["a" * 300 + ".json", "pl\x00an.json", "d" * 300 + "/plan.json"])
def test_plan_paths_the_file_system_refuses_are_plan_file_errors_and_write_nothing(tmp_path, name):
    # path.is_dir() was outside the try: a raw OSError (name too long) or ValueError (NUL byte)
    plan = Plan.from_dict(plan_dict())
    with pytest.raises(PlanFileError, match="path") as info:
        plan.save(str(tmp_path / name))
    assert info.value.field == "path"
    assert list(tmp_path.iterdir()) == []
    for bad in (None, 5):
        with pytest.raises(PlanFileError, match="must be a str"):
            plan.save(bad)
    plan.save(tmp_path / ("a" * 195 + ".json"))  # the longest name that fits, with its temporary


@pytest.mark.parametrize("text", ['"S": ' + "9" * 400, '"S": 1e400', '"S": -1e400'])
def test_plan_scores_beyond_float64_are_refused_at_load(tmp_path, text):
    # 10**400 crashed with OverflowError; 1e400 was read as inf
    body = json.dumps(plan_dict()).replace('"S": 0.5', text)
    with pytest.raises(PlanFileError, match="scores.S: expected a finite number") as info:
        Plan.load(write(tmp_path, "plan.json", body))
    assert info.value.field == "scores.S"


def _trial_row(**extra):
    row = {c: "x" for c in results.REQUIRED_COLUMNS}
    row.update(seed=0, success=True, completion=0.5, key="a", **extra)
    return row


@pytest.mark.parametrize("extra, field", [({"n": 10**30}, "n"), ({"n": -(2**63) - 1}, "n"), ({"n": 10**400}, "n"),
                                          ({"d": {"x": [1, 2**64]}}, "d.x[1]")])  # fmt: skip
def test_rows_with_integers_outside_int64_are_refused_at_write(tmp_path, extra, field):
    # the write succeeded, then collect() raised OverflowError building the int64 column
    store = RowStore(tmp_path)
    with pytest.raises(ResultsError, match="outside int64") as info:
        store.write("a", _trial_row(**extra))
    assert info.value.field == field and store.keys() == []
    store.write("a", _trial_row(n=2**63 - 1))
    assert collect(tmp_path, progress=False, csv=False).column("n").to_pylist() == [2**63 - 1]


def test_rows_nested_deeper_than_read_accepts_are_refused_at_write(tmp_path):
    store = RowStore(tmp_path)
    with pytest.raises(ResultsError, match=f"nested deeper than {untrusted.MAX_DEPTH}"):
        store.write("a", _trial_row(d=json.loads("[" * 70 + "]" * 70)))
    assert store.keys() == []
    store.write("a", _trial_row(d=json.loads("[" * 60 + "]" * 60)))  # what is written reads back
    assert store.read("a")["key"] == "a"


@pytest.mark.parametrize("kw, field", [({"image_size": (0, 0)}, "image_size"), ({"sent_size": (0, 0)}, "sent_size"),
                                       ({"image_size": None}, "image_size"), ({"image_size": "640x360"}, "image_size"),
                                       ({"image_size": (640, 360, 3)}, "image_size"), ({"sent_size": (320.5, 180)}, "sent_size"),
                                       ({"sent_size": (True, 1)}, "sent_size")])  # fmt: skip
def test_image_sizes_that_are_not_sizes_are_annotation_errors(kw, field):
    # ZeroDivisionError / TypeError / ValueError from the 0..1000 conversion
    from joinjax.vlm.image import normalized_to_pixel

    kw = {"image_size": IMAGE, **kw}
    with pytest.raises(AnnotationError, match=field) as info:
        parse_reply(json.dumps(GOOD_REPLY), **kw)
    assert info.value.field == field
    with pytest.raises(JoinError, match="sent_size" if field == "sent_size" or "sent_size" not in kw else "original_size"):
        normalized_to_pixel((500, 250), kw.get("sent_size", kw["image_size"]), kw["image_size"])
    assert parse_reply(json.dumps(GOOD_REPLY), image_size=(640.0, np.int64(360))).image_size == IMAGE


@pytest.mark.parametrize("reply", ['{"point": [500, 250], "Point": [0, 0]', '{"point": [500, 250], "target_pixel": [0, 0]',
                                   '{"point": [500, 250], " POINT ": [1, 2]', '{"motion_type": "rotational"'])  # fmt: skip
def test_a_reply_giving_one_key_twice_with_different_values_is_ambiguous(reply):
    rest = {k: v for k, v in GOOD_REPLY.items() if k not in ("point", "motion_type")}
    if "motion_type" in reply:
        rest["point"] = [500, 250]
        reply += ', "Motion_Type": "linear"'
    else:
        rest["motion_type"] = "linear"
    text = reply + ", " + json.dumps(rest)[1:]
    with pytest.raises(AnnotationError, match="ambiguous") as info:
        parse_reply(text, image_size=IMAGE)
    assert info.value.field == ("motion_type" if "motion_type" in reply else "target_pixel")


def test_a_reply_repeating_one_value_or_adding_a_description_is_not_ambiguous():
    same = '{"point": [500, 250], "Point": [500, 250], ' + json.dumps({k: v for k, v in GOOD_REPLY.items() if k != "point"})[1:]
    assert parse_reply(same, image_size=IMAGE).target_pixel == (159.5, 179.5)
    prose = parse_reply(json.dumps({**GOOD_REPLY, "description": "a longer note"}), image_size=IMAGE)
    assert prose.target_description == "the left wall"  # 'label' is what the prompt asks for


def _planner_host(nq=10):
    from joinjax.planner import JoinPlanner

    robot = SimpleNamespace(nq=nq, name="stretch3", joint_names=tuple(f"j{i}" for i in range(nq)))
    host = SimpleNamespace(anchor=SimpleNamespace(nq=7, name="gen3", joint_names=tuple(f"a{i}" for i in range(7))),
                           complement=robot)  # fmt: skip
    host.check_observation = lambda obs, field="obs": JoinPlanner.check_observation(host, obs, field)
    return host


@pytest.mark.parametrize("close", [None, {"rgb": 1}, "view"])
def test_a_close_view_that_is_not_an_observation_is_an_input_error(close):
    # AttributeError 'rgb' deep in Phase 3
    from joinjax.planner import JoinPlanner
    from joinjax.untrusted import InputError

    with pytest.raises(InputError, match=r"close_view\(q\) must return a joinjax.Observation") as info:
        JoinPlanner.grasp(_planner_host(), close, None, annotator=None)
    assert info.value.field == "close_view"


def test_a_close_view_for_another_robot_is_refused_like_the_wide_view():
    from joinjax.errors import ShapeError
    from joinjax.planner import JoinPlanner

    short = _observation(q_complement=np.zeros(5))  # 5 values for a 10-joint complement: was accepted
    with pytest.raises(ShapeError, match=r"q_complement has shape \(5,\)"):
        JoinPlanner.grasp(_planner_host(), short, None, annotator=None)
    with pytest.raises(ShapeError, match=r"q_complement has shape \(5,\)"):  # the same check as the wide view's
        JoinPlanner.check_observation(_planner_host(), short)


@pytest.mark.parametrize("kw, field", [({"annotator": SimpleNamespace()}, "annotator"), ({"annotator": None}, "annotator"),
                                       ({"obstacles": None}, "obstacles"), ({"obstacles": []}, "obstacles")])  # fmt: skip
def test_an_annotator_or_obstacles_of_the_wrong_kind_are_input_errors_at_the_entry(kw, field):
    # AttributeError ('annotate', 'select') from inside Phase 1 / 2
    from joinjax.collision import CollisionWorld
    from joinjax.planner import JoinPlanner
    from joinjax.untrusted import InputError

    kw = {"annotator": SimpleNamespace(annotate=lambda *a, **k: None), "obstacles": CollisionWorld.empty(), **kw}
    with pytest.raises(InputError, match=field) as info:
        JoinPlanner.drive(_planner_host(), _observation(), **kw)
    assert info.value.field == field
    if field == "annotator":
        with pytest.raises(InputError, match="annotator"):
            JoinPlanner.grasp(_planner_host(), _observation(), None, annotator=kw["annotator"])


def test_a_close_view_that_is_not_a_function_is_an_input_error():
    from joinjax.planner import JoinPlanner
    from joinjax.untrusted import InputError

    with pytest.raises(InputError, match="close_view must be a function") as info:
        JoinPlanner.plan(_planner_host(), _observation(), obstacles=None, close_view=None, annotator=None)
    assert info.value.field == "close_view"


def test_unknown_virtual_joints_are_a_config_error_naming_the_robots_joints():
    # passed PlannerConfig, then JoinPlanner() raised GraspConfig.for_robot's bare ValueError
    from joinjax.planner import JoinPlanner
    from joinjax.robots import DEFAULT_COMPLEMENT, load_robot

    config = PlannerConfig.from_dict({"grasp": {"virtual_joints": ["nope"], "virtual_limits": [[-1.0, 1.0]]}})
    with pytest.raises(ConfigError, match="'nope'.* not base joints") as info:
        JoinPlanner(config)
    assert info.value.field == "planner.grasp.virtual_joints"
    assert all(j in str(info.value) for j in load_robot(DEFAULT_COMPLEMENT).spec.base_joints)


@pytest.mark.parametrize("size", [100_000, 2049])
def test_a_free_space_map_too_large_for_memory_is_a_config_error_saying_the_limit(size):
    # size=100000 was a numpy MemoryError (10^10 cells) when the map was built
    from joinjax.config_checks import MAX_FREE_SPACE_SIZE

    with pytest.raises(ConfigError, match=f"must be <= {MAX_FREE_SPACE_SIZE} cells per side") as info:
        PlannerConfig.from_dict({"free_space": {"size": size}})
    assert info.value.field == "planner.free_space.size"
    assert PlannerConfig.from_dict({"free_space": {"size": MAX_FREE_SPACE_SIZE}}).free_space.size == MAX_FREE_SPACE_SIZE


def test_a_ragged_depth_list_is_a_camera_error_naming_the_field():
    with pytest.raises(camera.CameraError, match="Observation.depth: expected an \\[H, W\\] float array"):
        _observation(depth=[[1.5] * 64] * 35 + [[1.5]])


@pytest.mark.parametrize("field", ["q_anchor", "q_complement", "T_world_cam"])
def test_complex_joint_states_and_poses_are_refused_not_truncated_to_real(field):
    from joinjax.untrusted import InputError

    value = np.asarray(getattr(_observation(), field), complex)
    with pytest.raises(InputError, match=f"Observation.{field} must be real numbers") as info:
        _observation(**{field: value})
    assert info.value.field == field
