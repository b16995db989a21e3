"""Seeded variation of the layout: table, wheelchair and furniture placement.

Checked on the built MuJoCo model (geom poses and MuJoCo's own distances), not on the
builder's intermediate transforms.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
import yaml

from joinjax.scene import SceneError, build_world, load_scene, scene_names, scenes_dir

from .conftest import SCENES

LAYOUT_KEYS = ("table", "wheelchair", "furniture")


def scene_dict(name: str) -> dict:
    return yaml.safe_load((scenes_dir() / f"{name}.yaml").read_text())


def without_layout_variation(data: dict) -> dict:
    data = copy.deepcopy(data)
    for key in LAYOUT_KEYS:
        data["variation"].pop(key, None)
    for o in data["room"]["obstacles"]:
        o.pop("variation", None)
    return data


def geom_pose(world, name: str) -> np.ndarray:
    g = world.model.geom(name).id
    T = np.eye(4)
    T[:3, :3] = world.data.geom_xmat[g].reshape(3, 3)
    T[:3, 3] = world.data.geom_xpos[g]
    return T


def yaw_of(R: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(R[1, 0], R[0, 0])))


@pytest.mark.parametrize("name", scene_names())
def test_every_scene_varies_objects_table_wheelchair_and_furniture(name):
    v = load_scene(name).variation
    assert v.objects.xy > 0 and v.table.xy > 0 and v.wheelchair.xy > 0 and v.furniture.xy > 0


@pytest.mark.parametrize("name", SCENES)
def test_layout_moves_within_its_ranges(get_world, name):
    cfg = load_scene(name)
    nominal = build_world(name, None)
    v = cfg.variation
    moved = {"table": 0.0, "wheelchair": 0.0}
    for seed in range(3):
        w = get_world(name, seed)
        for key, T, T0 in (("table", w.T_world_table, nominal.T_world_table), ("wheelchair", w.T_world_wheelchair, nominal.T_world_wheelchair)):
            d = T[:3, 3] - T0[:3, 3]
            lim = getattr(v, key)
            assert np.all(np.abs(d[:2]) <= lim.xy + 1e-12) and abs(d[2]) < 1e-12
            assert abs(yaw_of(T[:3, :3] @ T0[:3, :3].T)) <= lim.yaw_deg + 1e-9
            moved[key] = max(moved[key], float(np.abs(d[:2]).max()))
        # the model agrees: the table top and the wheelchair body sit where the transforms say
        top = geom_pose(w, "table/top")
        np.testing.assert_allclose(top[:2, 3], w.T_world_table[:2, 3], atol=1e-12)
        np.testing.assert_allclose(w.data.xpos[w.model.body("wheelchair").id], w.T_world_wheelchair[:3, 3], atol=1e-12)
    assert moved["table"] > 0 and moved["wheelchair"] > 0


@pytest.mark.parametrize("name", SCENES)
def test_furniture_moves_but_penetrates_no_wall_table_or_wheelchair(get_world, name):
    nominal = build_world(name, None)
    labels = nominal.geom_labels
    furniture = [o.name for o in nominal.scene.room.obstacles if o.kind == "furniture"]
    walls = [i for i, lab in enumerate(labels) if lab.startswith("room/wall")]
    fixed = walls + [i for i, lab in enumerate(labels) if lab.split("/")[0] in ("table", "wheelchair", "user")]
    shift = 0.0
    for seed in range(3):
        w = get_world(name, seed)
        for piece in furniture:
            ids = [i for i, lab in enumerate(labels) if lab == f"room/{piece}"]
            shift = max(shift, float(np.abs(w.data.geom_xpos[ids] - nominal.data.geom_xpos[ids]).max()))
            others = fixed + [i for i, lab in enumerate(labels) if lab.startswith("room/") and lab != f"room/{piece}" and i not in walls]
            for g in ids:
                for h in others:
                    assert mujoco.mj_geomDistance(w.model, w.data, g, h, 0.01, None) > -1.5e-3, (seed, piece, w.model.geom(h).name)
            # pieces against a wall (variation yaw 0) slide but never turn
            if next(o for o in w.scene.room.obstacles if o.name == piece).variation is not None:
                R = w.data.geom_xmat[ids[0]].reshape(3, 3) @ nominal.data.geom_xmat[ids[0]].reshape(3, 3).T
                assert abs(yaw_of(R)) < 1e-9
    assert shift > 0.01


def test_layout_draws_leave_the_other_draws_unchanged():
    """Objects (in the table frame), the summon pose and the anchor grasp's jitter draw the same
    numbers with and without the layout variation."""
    data = scene_dict("pour")
    for seed in (0, 4):
        a = build_world(data, seed)
        b = build_world(without_layout_variation(data), seed)
        for o in a.objects:
            T_a = np.linalg.inv(a.T_world_table) @ a.objects[o].T_world_object
            T_b = np.linalg.inv(b.T_world_table) @ b.objects[o].T_world_object
            np.testing.assert_allclose(T_a, T_b, atol=1e-12)
        np.testing.assert_allclose(a.q_complement[:3], b.q_complement[:3], atol=0)
        # the grasp target relative to its part: the same point offset, tilt and roll
        g = a.scene.anchor_grasp
        rel_a = np.linalg.inv(a.objects[g.object].T_world_part[g.part]) @ a.T_world_anchor_grasp
        rel_b = np.linalg.inv(b.objects[g.object].T_world_part[g.part]) @ b.T_world_anchor_grasp
        np.testing.assert_allclose(rel_a[:3, 3], rel_b[:3, 3], atol=1e-9)
        assert not np.allclose(a.T_world_table, b.T_world_table)


def test_nominal_scene_ignores_the_layout_variation():
    data = scene_dict("box_lift")
    a, b = build_world(data, None), build_world(without_layout_variation(data), None)
    np.testing.assert_array_equal(a.data.geom_xpos, b.data.geom_xpos)


def test_walls_do_not_move():
    data = scene_dict("box_lift")
    data["room"]["obstacles"][0]["variation"] = {"xy": 0.1}
    with pytest.raises(SceneError) as info:
        load_scene(data)
    assert info.value.field == "room.obstacles[0].variation" and "walls do not move" in str(info.value)


def test_furniture_that_cannot_be_placed_names_its_obstacle():
    data = scene_dict("box_lift")
    # a wardrobe filling the gap between the west wall and a second wall 1 mm away cannot move
    data["room"]["obstacles"].append({"name": "wall_inner", "kind": "wall", "geoms": [{"shape": "box", "size": [0.1, 1.0, 2.0], "pos": [-1.949, -1.5, 1.0]}]})
    data["room"]["obstacles"].append({"name": "wardrobe", "kind": "furniture", "variation": {"xy": 0.2, "yaw_deg": 0},
                                      "geoms": [{"shape": "box", "size": [0.6, 0.5, 1.8], "pos": [-2.3, -1.5, 0.9]}]})
    data["variation"]["max_tries"] = 5
    with pytest.raises(SceneError) as info:
        build_world(data, 0)
    n = len(data["room"]["obstacles"]) - 1
    assert info.value.field == f"room.obstacles[{n}].variation" and "wardrobe" in str(info.value)


def test_a_seed_whose_own_draw_cannot_hold_the_anchor_grasp_is_redrawn():
    """open_jar seed 27: every layout of the seed's own object / grasp draws leaves the anchor's
    wrist in the table top (rejected); the build draws the whole variation again, once, the
    same way every time, and the world it returns holds the anchor grasp."""
    a, b = build_world("open_jar", 27), build_world("open_jar", 27)
    assert a.redraws == b.redraws == 1
    for name in a.objects:
        np.testing.assert_array_equal(a.objects[name].T_world_object, b.objects[name].T_world_object)
    np.testing.assert_array_equal(a.q_anchor, b.q_anchor)
    pos_err, rot_err = a.anchor_ik_error
    assert pos_err < 1e-3 and rot_err < 1e-2
    assert build_world("open_jar", 0).redraws == 0  # a seed whose own draw works is not redrawn


def test_an_impossible_anchor_grasp_still_fails_after_the_redraws():
    """No draw can make an anchor 1.3 m from its grasp reach it: the error says the redraws
    were tried (only the object / grasp draws vary here, so each redraw is one build)."""
    data = without_layout_variation(scene_dict("box_lift"))
    data["wheelchair"]["pose"]["xy"] = [0.0, -1.7]
    with pytest.raises(SceneError, match=r"anchor IK failed.*redraws of the variation of seed 3") as info:
        build_world(data, 3)
    assert info.value.field == "anchor_grasp"


@pytest.mark.parametrize("seed", [None, 0])
def test_a_layout_that_penetrates_as_written_is_refused(seed):
    # without a variation (or the nominal scene) nothing was checked: a legless (solid) table
    # through the wheelchair, or a pillar through its user, built
    data = scene_dict("box_lift")
    data.pop("variation")
    solid = copy.deepcopy(data)
    solid["table"]["legs"] = None
    with pytest.raises(SceneError) as info:
        build_world(solid, seed)
    assert info.value.field == "wheelchair.pose" and "as written" in str(info.value)
    pillar = copy.deepcopy(data)
    pillar["room"]["obstacles"].append({"name": "pillar", "kind": "furniture",
                                        "geoms": [{"shape": "box", "size": [0.3, 0.3, 1.0], "pos": [0.0, -0.72, 0.5]}]})  # fmt: skip
    with pytest.raises(SceneError) as info:
        build_world(pillar, seed)
    n = len(pillar["room"]["obstacles"]) - 1
    assert info.value.field == f"room.obstacles[{n}].geoms" and "pillar" in str(info.value) and "as written" in str(info.value)


def test_furniture_that_penetrates_as_written_is_blamed_on_its_geoms_not_its_variation():
    data = scene_dict("box_lift")
    data["room"]["obstacles"].append({"name": "pillar", "kind": "furniture", "variation": {"xy": 0.01, "yaw_deg": 0},
                                      "geoms": [{"shape": "box", "size": [0.3, 0.3, 1.0], "pos": [0.0, -0.72, 0.5]}]})  # fmt: skip
    data["variation"]["max_tries"] = 3
    with pytest.raises(SceneError) as info:
        build_world(data, 0)
    n = len(data["room"]["obstacles"]) - 1
    assert info.value.field in (f"room.obstacles[{n}].geoms", "wheelchair.pose")
    assert "as written" in str(info.value)
