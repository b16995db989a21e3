"""Scenes that validate field by field but cannot be a task: refused when loaded or built, naming
the field (an independent review's findings: the anchor holding air, a target far from its part,
the anchor's own part as the target, a same-object carry the static anchor would not follow,
generated MuJoCo names that collide, more segments than the planner's rollout samples)."""

from __future__ import annotations

import copy
import types

import numpy as np
import pytest
import yaml

from joinjax.config_checks import ConfigError
from joinjax.scene import SceneError, build_world, load_scene, scenes_dir

from .conftest import edit_path


@pytest.fixture(scope="module")
def box_lift() -> dict:
    return yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())


def _refused(data: dict, *, build: bool) -> SceneError:
    with pytest.raises(SceneError) as info:
        build_world(data, seed=None) if build else load_scene(data)
    return info.value


@pytest.mark.parametrize("field,path,value", [
    ("ground_truth.target.point", ("ground_truth", "target", "point"), [0.3, 0.0, 0.0]),
    ("anchor_grasp.point", ("anchor_grasp", "point"), [0.0, 0.0, 0.25]),
])  # fmt: skip
def test_a_point_far_from_its_part_is_refused_at_build(box_lift, field, path, value):
    err = _refused(edit_path(copy.deepcopy(box_lift), path, value), build=True)
    assert err.field == field and "cm from the geoms of box/" in str(err), err


def test_a_point_on_or_just_off_its_part_builds(box_lift):
    # 2 cm off the face (within the 5 cm tolerance): the same scene, the target moved with it
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["target"]["point"] = [-0.0275, 0.0, 0.04]
    world = build_world(data, seed=None)
    nominal = build_world(box_lift, seed=None)
    T_part = nominal.objects["box"].T_world_part["left_side"]
    expected = T_part[:3, :3] @ np.array([-0.0275, 0.0, 0.04]) + T_part[:3, 3]
    np.testing.assert_allclose(world.truth.p_world_target, expected, atol=1e-9)


def test_the_anchors_own_part_is_not_a_target(box_lift):
    data = copy.deepcopy(box_lift)
    data["ground_truth"]["target"]["part"] = data["anchor_grasp"]["part"]
    assert _refused(data, build=False).field == "ground_truth.target.part"


def test_a_same_object_carry_needs_the_anchor_to_follow(box_lift):
    data = copy.deepcopy(box_lift)
    data["task_motion"]["anchor_follows"] = False
    err = _refused(data, build=False)
    assert err.field == "task_motion.anchor_follows" and "anchor_follows: true" in str(err)
    data["task_motion"]["carried"] = "part"  # only the target part moves: the anchor may stay
    load_scene(data)


def test_colliding_generated_geom_names_are_a_scene_error(box_lift):
    data = copy.deepcopy(box_lift)
    box = {"shape": "box", "size": [0.1, 0.1, 0.1], "pos": [0.0, 0.0, 0.2]}
    data["wheelchair"]["body"] = [dict(box), {**box, "name": "0", "pos": [0.0, 0.0, 0.5]}]
    err = _refused(data, build=True)
    assert err.field == "wheelchair.body" and "wheelchair/0" in str(err)


def test_at_most_64_segments(box_lift):
    data = copy.deepcopy(box_lift)
    step = {"kind": "translate", "along": "up", "distance": 0.001}
    data["task_motion"]["segments"] = [dict(step) for _ in range(64)] + data["task_motion"]["segments"]
    assert _refused(data, build=False).field.startswith("task_motion.segments")


def test_more_segments_than_rollout_waypoints_names_the_setting():
    from joinjax.grasp import GraspConfig
    from joinjax.planner import JoinPlanner, PlannerConfig
    from joinjax.task_motion import TaskMotion, Translate

    motion = TaskMotion(tuple(Translate([0.0, 0.0, 0.01]) for _ in range(4)) + (Translate([0.0, 0.0, 0.1], main=True),))
    fake = types.SimpleNamespace(config=PlannerConfig(grasp=GraspConfig(rollout=True, rollout_steps=4)))
    with pytest.raises(ConfigError) as info:
        JoinPlanner._task_waypoints(fake, motion, "linear", None, np.zeros(3), np.eye(4))
    assert info.value.field == "planner.grasp.rollout_steps" and ">= 5" in str(info.value)
    fake = types.SimpleNamespace(config=PlannerConfig(grasp=GraspConfig(rollout=True, rollout_steps=5)))
    M, main = JoinPlanner._task_waypoints(fake, motion, "linear", None, np.zeros(3), np.eye(4))
    assert M.shape == (5, 4, 4) and main.tolist() == [False] * 4 + [True]


def test_q_init_is_one_value_per_anchor_joint_within_its_limits(box_lift):
    from joinjax.robots import load_robot

    gen3, jaco2 = load_robot("kinova_gen3"), load_robot("jaco2")
    data = copy.deepcopy(box_lift)
    data["anchor_grasp"]["q_init"] = [float(v) for v in gen3.home]
    data["anchor_grasp"]["q_init"][1] = 3.0  # joint_2 is limited to +-2.24 rad
    err = _refused(data, build=True)
    assert err.field == "anchor_grasp.q_init[1]" and "limits" in str(err)
    data["anchor_grasp"]["q_init"] = [float(v) for v in jaco2.home]  # six values: a JACO2 scene
    with pytest.raises(SceneError) as info:
        build_world(data, seed=None)  # the Gen3 has seven joints
    assert info.value.field == "anchor_grasp.q_init" and "6 values" in str(info.value)
    world = build_world(data, seed=None, anchor="jaco2")
    assert world.q_anchor.shape == (6,) and world.anchor_ik_error[0] < 1e-3


@pytest.mark.parametrize("segment,field", [
    ({"kind": "translate", "along": "up", "distance": 1e-9}, "task_motion.segments[0].distance"),
    ({"kind": "rotate", "about": "up", "angle_deg": 1e-9}, "task_motion.segments[0].angle_deg"),
    ({"kind": "circle", "about": "up", "radius": 1e-9, "turns": 1e-9}, "task_motion.segments[0].radius"),
])  # fmt: skip
def test_a_main_segment_must_move(box_lift, segment, field):
    data = copy.deepcopy(box_lift)
    data["task_motion"]["segments"] = [{**segment, "main": True}]
    err = _refused(data, build=False)
    assert err.field == field and "must move at least" in str(err)


@pytest.mark.parametrize("value", ["yes", "off", 1])
def test_the_task_motion_switches_are_booleans_only(box_lift, value):
    data = copy.deepcopy(box_lift)
    data["task_motion"]["anchor_follows"] = value
    assert _refused(data, build=False).field == "task_motion.anchor_follows"


def test_a_wall_through_the_table_is_refused(box_lift):
    data = copy.deepcopy(box_lift)
    east = next(o for o in data["room"]["obstacles"] if o["name"] == "wall_east")
    east["geoms"][0]["pos"][0] = 0.6  # the table top reaches x = 0.6: 5 cm into the wall
    err = _refused(data, build=True)
    assert err.field == "table.center" and "penetrates a wall by 50.0 mm" in str(err), err


def test_an_object_through_a_piece_of_furniture_is_refused(box_lift):
    # a hanging shelf through the crate on the table: the objects were checked against each other only
    data = copy.deepcopy(box_lift)
    data["room"]["obstacles"].append({"name": "shelf", "kind": "furniture", "variation": {"xy": 0, "yaw_deg": 0},
                                      "geoms": [{"shape": "box", "size": [0.6, 0.3, 0.03], "pos": [0.0, -0.12, 0.80]}]})  # fmt: skip
    err = _refused(data, build=True)
    assert err.field == "objects[0].xy" and "penetrates a wall, a piece of furniture" in str(err), err


def test_min_distance_is_the_same_with_its_bounding_box_filter():
    # the pairs it skips are farther than its cap; the near ones give MuJoCo's distance
    import mujoco

    from joinjax.scene.primitives import DISTANCE_CAP, Atom, min_distance

    box = mujoco.mjtGeom.mjGEOM_BOX
    unit = Atom(box, (0.05, 0.05, 0.05), np.eye(4), None, "b")

    def at(x, y=0.0, z=0.0):
        T = np.eye(4)
        T[:3, 3] = (x, y, z)
        return T

    far = [(at(3.0 + i, 2.0), unit) for i in range(50)]
    assert min_distance([(at(0.0), unit)], far) == DISTANCE_CAP
    assert min_distance([(at(0.0), unit)], [*far, (at(0.104), unit)]) == pytest.approx(0.004, abs=1e-9)
    assert min_distance([(at(0.0), unit)], [*far, (at(0.07), unit)]) == pytest.approx(-0.03, abs=1e-9)
    assert min_distance([], far) == float("inf")
