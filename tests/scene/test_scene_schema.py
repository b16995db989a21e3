"""The scene schema: every shipped scene validates; mistakes name the field that is wrong."""

from __future__ import annotations

import copy

import pytest
import yaml

from joinjax.errors import JoinError
from joinjax.scene import SceneConfig, SceneError, load_scene, scene_names, scenes_dir

from .conftest import SCENES, edit_path


@pytest.fixture(scope="module")
def box_lift() -> dict:
    return yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())


def error_of(data: dict) -> SceneError:
    with pytest.raises(SceneError) as info:
        load_scene(data)
    return info.value


def test_every_required_scene_ships_and_validates():
    assert set(SCENES) <= set(scene_names())
    for name in scene_names():
        cfg = load_scene(name)
        assert isinstance(cfg, SceneConfig) and cfg.name == name


def test_load_scene_takes_a_name_a_path_a_dict_and_a_dictconfig(box_lift):
    from omegaconf import OmegaConf

    by_name = load_scene("box_lift")
    assert load_scene(scenes_dir() / "box_lift.yaml") == by_name
    assert load_scene(box_lift) == by_name
    assert load_scene(OmegaConf.create(box_lift)) == by_name
    assert load_scene(by_name) is by_name


def test_scene_error_is_a_join_error_and_a_value_error():
    assert issubclass(SceneError, JoinError) and issubclass(SceneError, ValueError)


def test_unknown_scene_name_lists_the_scenes():
    with pytest.raises(SceneError, match="unknown scene 'no_such_scene'.*box_lift"):
        load_scene("no_such_scene")


def test_misspelt_field_is_named_with_a_suggestion(box_lift):
    data = copy.deepcopy(box_lift)
    geom = data["objects"][0]["parts"][3]["geoms"][0]
    geom["sizee"] = geom.pop("size")
    err = error_of(data)
    assert err.field == "objects[0].parts[3].geoms[0].sizee"
    assert "unknown field" in str(err) and "did you mean 'size'" in str(err)


def test_misspelt_top_level_field(box_lift):
    data = copy.deepcopy(box_lift)
    data["taks"] = data.pop("task")
    err = error_of(data)
    assert err.field == "taks" and "did you mean 'task'" in str(err)


def test_missing_required_field(box_lift):
    data = copy.deepcopy(box_lift)
    del data["ground_truth"]["description"]
    err = error_of(data)
    assert err.field == "ground_truth.description" and "missing" in str(err)


def test_missing_part_is_named_with_the_parts_that_exist(box_lift):
    data = copy.deepcopy(box_lift)
    data["anchor_grasp"]["part"] = "handle"
    err = error_of(data)
    assert err.field == "anchor_grasp.part"
    assert "no part 'handle'" in str(err) and "left_side" in str(err)
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["target"]["part"] = "left_sde"
    err = error_of(data)
    assert err.field == "ground_truth.target.part" and "did you mean 'left_side'" in str(err)


def test_unknown_object_is_named(box_lift):
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["target"]["object"] = "crate"
    err = error_of(data)
    assert err.field == "ground_truth.target.object"
    assert "unknown object 'crate'" in str(err) and "box" in str(err)
    data = copy.deepcopy(box_lift)
    data["anchor_grasp"]["object"] = "boxx"
    assert error_of(data).field == "anchor_grasp.object"
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["linear"] = {"toward": "cup"}
    assert error_of(data).field == "ground_truth.linear.toward"


def test_part_without_geoms_needs_a_frame(box_lift):
    data = copy.deepcopy(box_lift)
    data["objects"][0]["parts"].append({"name": "lid"})
    err = error_of(data)
    assert err.field == "objects[0].parts[5].frame"


def test_unknown_shape(box_lift):
    data = copy.deepcopy(box_lift)
    data["objects"][0]["parts"][0]["geoms"][0]["shape"] = "cube"
    err = error_of(data)
    assert err.field == "objects[0].parts[0].geoms[0]" and "unknown shape 'cube'" in str(err)


def test_mode_must_agree_with_the_anchor_object(box_lift):
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["mode"] = "different_object"
    err = error_of(data)
    assert err.field == "ground_truth.mode" and "is the one the anchor holds" in str(err)


def test_motion_type_needs_its_directions(box_lift):
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["motion_type"] = "balanced"
    assert error_of(data).field == "ground_truth.angular"
    data["ground_truth"]["motion_type"] = "rotational"
    data["ground_truth"]["linear"] = None
    assert error_of(data).field == "ground_truth.angular"


def test_direction_checks(box_lift):
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["linear"] = {"vector": [0, 0, 0]}
    assert error_of(data).field == "ground_truth.linear.vector"
    data["ground_truth"]["linear"] = {"vector": [0, 0, 1], "toward": "glass"}
    assert "exactly one" in str(error_of(data))
    data["ground_truth"]["linear"] = {"toward": "box"}
    assert "other than the target" in str(error_of(data))


def test_names_are_checked(box_lift):
    data = copy.deepcopy(box_lift)
    data["objects"][1]["name"] = "box"
    err = error_of(data)
    assert err.field == "objects[1].name" and "duplicate" in str(err)
    data["objects"][1]["name"] = "table"
    assert "reserved" in str(error_of(data))
    data["objects"][1]["name"] = "a/b"
    assert error_of(data).field == "objects[1].name"


def test_summon_joints_are_stretch_joints(box_lift):
    data = copy.deepcopy(box_lift)
    data["summon"]["joints"] = {"joint_lfit": 0.3}
    err = error_of(data)
    assert err.field == "summon.joints.joint_lfit" and "did you mean 'joint_lift'" in str(err)
    data["summon"]["joints"] = {"joint_head_tilt": -0.5}
    assert error_of(data).field == "summon.look_at"  # head joints and look_at exclude each other
    data["summon"]["look_at"] = None
    load_scene(data)


def test_tube_thickness_below_radius(box_lift):
    data = copy.deepcopy(box_lift)
    data["objects"][0]["parts"][0]["geoms"].append({"shape": "tube", "radius": 0.1, "thickness": 0.2, "height": 0.1})
    assert error_of(data).field == "objects[0].parts[0].geoms[1].thickness"


def test_yaml_file_errors_name_the_file(tmp_path, box_lift):
    data = copy.deepcopy(box_lift)
    data["table"]["hieght"] = 0.7
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError, match=r"mine\.yaml.*table\.hieght: unknown field \(did you mean 'height'\?\)"):
        load_scene(path)
    path.write_text("name: [unclosed")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(path)


def test_dict_and_name_errors_name_the_scene_once(box_lift):
    """A scene given as a dict (the Hydra path of ``joinjax plan`` / ``eval``) or by an unknown
    name is named plainly, as a file is: ``scene 'box_lift': ...``, never ``scene "'box_lift'"``."""
    data = copy.deepcopy(box_lift)
    data["table"]["height"] = "tall"
    err = error_of(data)
    assert err.scene == "box_lift" and str(err).startswith("scene 'box_lift': table.height: ")
    with pytest.raises(SceneError) as info:
        load_scene("no_such_scene")
    assert info.value.scene == "no_such_scene" and str(info.value).startswith("scene 'no_such_scene': unknown scene")


@pytest.mark.parametrize("value", ["objetcs", [1.0, 2.0], 5])
def test_a_union_field_is_named_without_pydantic_member_tags(box_lift, value):
    """``summon.look_at`` (table | objects | [x, y, z] | null) is a union: pydantic reports each
    member under a tag (``literal['table','objects']``, ``tuple[float, float, float]``) that is no
    field of the scene; the error names the field and both forms that were tried."""
    data = copy.deepcopy(box_lift)
    data["summon"]["look_at"] = value
    err = error_of(data)
    assert err.field == "summon.look_at", err.field
    assert "literal[" not in str(err) and "'table' or 'objects'" in str(err) and "tuple" in str(err)


def test_an_unknown_direction_frame_lists_the_named_frames_too(box_lift):
    """``frame: tabel`` is a misspelt named frame, not only an unknown object: the error suggests
    'table' and lists world, table, wheelchair, anchor_base besides the objects."""
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["linear"] = {"vector": [1, 0, 0], "frame": "tabel"}
    err = error_of(data)
    assert err.field == "ground_truth.linear.frame"
    assert "did you mean 'table'" in str(err) and "world, table, wheelchair, anchor_base" in str(err) and "box" in str(err)


BOOLS_AS_NUMBERS = [
    (("table", "height"), True, "table.height"),  # YAML's `height: yes` read as 1.0 m
    (("table", "top_size"), [True, 0.8], "table.top_size[0]"),
    (("wheelchair", "pose", "yaw_deg"), False, "wheelchair.pose.yaw_deg"),
    (("variation", "max_tries"), True, "variation.max_tries"),
    (("summon", "joints"), {"joint_lift": True}, "summon.joints.joint_lift"),
    (("task_motion", "segments", 0, "distance"), True, "task_motion.segments[0].distance"),
]  # fmt: skip


@pytest.mark.parametrize("path,value,field", BOOLS_AS_NUMBERS, ids=[b[2] for b in BOOLS_AS_NUMBERS])
def test_true_and_false_are_not_numbers(box_lift, path, value, field):
    err = error_of(edit_path(copy.deepcopy(box_lift), path, value))
    assert err.field == field and "true / false" in str(err), str(err)


@pytest.mark.parametrize("key", ["name", "task"])
def test_an_empty_name_or_task_is_refused(box_lift, key):
    # an empty task reached Phase 1 and failed there as Observation.task, far from the scene file
    err = error_of({**box_lift, key: "  "})
    assert err.field == key and "must not be empty" in str(err), str(err)


@pytest.mark.parametrize("name", ["world", "anchor_base", "grasp", "target_part"])
def test_an_object_named_like_a_frame_or_a_task_point_is_refused(box_lift, name):
    # `frame: world` / `through: grasp` always meant the frame / point, so such an object could
    # never be named there: a direction or a pivot meant for it silently used something else
    data = copy.deepcopy(box_lift)
    data["objects"][1]["name"] = name
    err = error_of(data)
    assert err.field == "objects[1].name" and "reserved" in str(err) and name in str(err), str(err)


@pytest.mark.parametrize("name", ["a/../../escaped", "../up", "my scene", ".hidden", "a\\b"])
def test_the_scene_name_is_a_file_name_stem(box_lift, name):
    # it names run folders and result rows: a path in it escaped the run folder
    data = copy.deepcopy(box_lift)
    data["name"] = name
    err = error_of(data)
    assert err.field == "name" and "scene name" in str(err)


def test_a_scene_name_may_hold_dots_and_dashes(box_lift):
    data = copy.deepcopy(box_lift)
    data["name"] = "kitchen-v2.1"
    assert load_scene(data).name == "kitchen-v2.1"


def test_the_target_part_needs_geoms(box_lift):
    # a geom-less part is a named point: a trial judges the grasp by the geom the fingers touch,
    # so such a target could never succeed
    data = copy.deepcopy(box_lift)
    box = next(o for o in data["objects"] if o["name"] == "box")
    box["parts"].append({"name": "left_grip", "frame": {"pos": [-0.17, 0.0, 0.115]}})
    data["ground_truth"]["target"] = {"object": "box", "part": "left_grip"}
    err = error_of(data)
    assert err.field == "ground_truth.target.part" and "no geoms" in str(err)


@pytest.mark.parametrize("value", [[True, 0, 0], ["1", "0", "0"], [1, 0], "sideways"])
def test_task_motion_vectors_are_numbers(box_lift, value):
    data = copy.deepcopy(box_lift)
    data["task_motion"]["segments"][0]["along"] = value
    assert error_of(data).field == "task_motion.segments[0].along"


def test_task_motion_main_is_a_boolean(box_lift):
    data = copy.deepcopy(box_lift)
    data["task_motion"]["segments"][0]["main"] = "yes"
    assert error_of(data).field == "task_motion.segments[0].main"


def test_colours_are_within_zero_and_one(box_lift):
    data = copy.deepcopy(box_lift)
    data["objects"][0]["rgba"] = [2.0, 0.0, 0.0, 1.0]
    assert error_of(data).field == "objects[0].rgba[0]"
