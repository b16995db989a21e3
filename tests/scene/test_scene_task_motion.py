"""The scene's task_motion block: validation names the field; resolution against closed forms.

The programs the scenes declare are the ones `joinjax.evaluation.tasks` hard-coded per scene
before the block existed (checked pose for pose, 6 scenes x 3 seeds, when it was replaced);
here each is computed again from the world's MuJoCo state (geom positions, object axes), not
from the frames the resolver reads.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from joinjax.evaluation.tasks import build_task, task_kind
from joinjax.scene import SceneError, build_world, load_scene, resolve_task_motion, scenes_dir
from joinjax.task_motion import Circle, Rotate, Translate

from .conftest import SEEDS

Z = np.array([0.0, 0.0, 1.0])


def scene_dict(name: str) -> dict:
    return yaml.safe_load((scenes_dir() / f"{name}.yaml").read_text())


def error_of(data: dict) -> SceneError:
    with pytest.raises(SceneError) as info:
        load_scene(data)
    return info.value


def geom_centre(world, geoms) -> np.ndarray:
    return np.mean([world.data.geom_xpos[g] for g in geoms], axis=0)


# ------------------------------------------------------------------ validation
@pytest.fixture()
def box_lift() -> dict:
    return scene_dict("box_lift")


def with_segments(data: dict, *segments, **block) -> dict:
    data = copy.deepcopy(data)
    # a same-object scene's anchor holds what the task carries: it follows (unless the block says)
    follows = data["ground_truth"]["mode"] == "same_object"
    data["task_motion"] = {"name": "test", "segments": list(segments), "anchor_follows": follows, **block}
    return data


def test_every_scene_declares_a_task_motion(box_lift):
    data = copy.deepcopy(box_lift)
    del data["task_motion"]
    err = error_of(data)
    assert err.field == "task_motion" and "required" in str(err)


def test_exactly_one_main_segment(box_lift):
    up = {"kind": "translate", "along": "up", "distance": 0.1}
    err = error_of(with_segments(box_lift, up, up))
    assert err.field == "task_motion.segments" and "exactly one" in str(err) and "got 0" in str(err)
    err = error_of(with_segments(box_lift, {**up, "main": True}, {**up, "main": True}))
    assert err.field == "task_motion.segments" and "got 2" in str(err)


def test_regrasps_need_a_main_rotation(box_lift):
    err = error_of(with_segments(box_lift, {"kind": "translate", "along": "up", "distance": 0.1, "main": True}, regrasp=True))
    assert err.field == "task_motion.regrasp" and "translate" in str(err)


def test_segment_fields_are_named(box_lift):
    err = error_of(with_segments(box_lift, {"kind": "translate", "along": "up", "distnce": 0.1, "main": True}))
    assert err.field == "task_motion.segments[0].distnce" and "did you mean 'distance'" in str(err)
    err = error_of(with_segments(box_lift, {"kind": "slide", "along": "up", "main": True}))
    assert err.field == "task_motion.segments[0]" and "unknown segment kind 'slide'" in str(err) and "translate" in str(err)
    err = error_of(with_segments(box_lift, {"along": "up", "main": True}))
    assert err.field == "task_motion.segments[0]" and "needs a 'kind'" in str(err)
    err = error_of(with_segments(box_lift, {"kind": "translate", "along": "upp", "distance": 0.1, "main": True}))
    assert err.field == "task_motion.segments[0].along" and "did you mean 'up'" in str(err)
    err = error_of(with_segments(box_lift, {"kind": "circle", "about": [0, 0, 0], "radius": 0.1, "turns": 1, "main": True}))
    assert err.field == "task_motion.segments[0].about" and "nonzero" in str(err)
    err = error_of(with_segments(box_lift, {"kind": "translate", "along": "up", "distance": -0.1, "main": True}))
    assert err.field == "task_motion.segments[0].distance"
    err = error_of(with_segments(box_lift, {"kind": "rotate", "about": "up", "angle_deg": 0, "main": True}))
    assert err.field == "task_motion.segments[0].angle_deg"


def test_named_directions_must_be_given_by_the_ground_truth(box_lift):
    # box_lift's motion is linear: it has no angular direction
    err = error_of(with_segments(box_lift, {"kind": "rotate", "about": "angular", "angle_deg": 90, "main": True}))
    assert err.field == "task_motion.segments[0].about" and "ground_truth.angular" in str(err)


def test_named_points_must_exist(box_lift):
    rot = {"kind": "rotate", "about": "up", "angle_deg": 90, "main": True}
    err = error_of(with_segments(box_lift, {**rot, "through": "glas"}))
    assert err.field == "task_motion.segments[0].through" and "did you mean 'glass'" in str(err)
    err = error_of(with_segments(box_lift, {**rot, "through": "box/lid"}))
    assert err.field == "task_motion.segments[0].through" and "its parts" in str(err)
    err = error_of(with_segments(box_lift, {"kind": "transport", "point": "grasp", "over": "glass", "main": True}))
    assert err.field == "task_motion.segments[0].point"
    err = error_of(with_segments(box_lift, {"kind": "transport", "point": "box/bottom", "over": "target_part", "main": True}))
    assert err.field == "task_motion.segments[0].over"


@pytest.mark.parametrize("carried, point, ok", [
    ("object", "box", True), ("object", "box/bottom", True), ("object", "target_part", True),
    ("object", "glass", False), ("object", "cutting_board", False),
    ("part", "box/left_side", True), ("part", "target_part", True), ("part", "box/bottom", False), ("part", "box", False),
])  # fmt: skip
def test_a_transport_moves_a_point_of_what_is_carried(box_lift, carried, point, ok):
    # the glass was "brought over" the board as if held, while the world left it on the table
    data = with_segments(box_lift, {"kind": "translate", "along": "up", "distance": 0.1, "main": True},
                         {"kind": "transport", "point": point, "over": "cutting_board"}, carried=carried)  # fmt: skip
    if ok:
        load_scene(data)
        return
    err = error_of(data)
    assert err.field == "task_motion.segments[1].point" and "is not carried by the task" in str(err)
    assert f"task_motion.carried: '{carried}'" in str(err)


def test_anchor_follows_only_a_held_target():
    data = scene_dict("pour")
    data["task_motion"]["anchor_follows"] = True
    err = error_of(data)
    assert err.field == "task_motion.anchor_follows" and "same_object" in str(err)


# ------------------------------------------------------------------ the shipped programs
@pytest.mark.parametrize("name", ["box_lift", "tray_lift"])
@pytest.mark.parametrize("seed", SEEDS)
def test_lift_program(get_world, name, seed):
    world = get_world(name, seed)
    task = build_task(world)
    assert task_kind(world) == "lift" and task.anchor_follows and not task.regrasp
    (seg,) = task.segments
    assert isinstance(seg, Translate) and seg.main
    np.testing.assert_allclose(seg.vector, 0.15 * Z, atol=1e-15)
    assert set(task.carried_geoms) == set(world.target_object.all_geom_ids)
    assert (task.main_extent, task.main_unit) == (pytest.approx(0.15), "m")
    np.testing.assert_array_equal(world.task_motion.segments[0].vector, seg.vector)  # the World property


@pytest.mark.parametrize("seed", SEEDS)
def test_pour_program(get_world, seed):
    world = get_world("pour", seed)
    task = build_task(world)
    lift, tip = task.segments
    np.testing.assert_allclose(lift.vector, 0.05 * Z, atol=1e-15)
    assert not lift.main and isinstance(tip, Rotate) and tip.main and tip.point is None
    assert tip.angle == pytest.approx(math.radians(120))
    # the tipping axis: horizontal, z x (mug - bottle), from the objects' bodies as MuJoCo placed them
    u = world.data.xpos[world.objects["mug"].body_id] - world.data.xpos[world.objects["bottle"].body_id]
    u[2] = 0.0
    np.testing.assert_allclose(tip.axis, np.cross(Z, u / np.linalg.norm(u)), atol=1e-12)
    assert not task.anchor_follows and not task.regrasp and set(task.carried_geoms) == set(world.target_object.all_geom_ids)


@pytest.mark.parametrize("seed", SEEDS)
def test_stir_program(get_world, seed):
    world = get_world("stir_pot", seed)
    task = build_task(world)
    clear, transport, circles = task.segments
    np.testing.assert_allclose(clear.vector, 0.20 * Z, atol=1e-15)
    head = geom_centre(world, world.objects["whisk"].geom_ids["head"])
    pot = world.data.xpos[world.objects["pot"].body_id]
    np.testing.assert_allclose(transport.vector, [pot[0] - head[0], pot[1] - head[1], 0.0], atol=1e-12)
    assert isinstance(circles, Circle) and circles.main
    assert (circles.radius, circles.turns) == (pytest.approx(0.03), pytest.approx(3.0))
    np.testing.assert_allclose(circles.axis, Z, atol=1e-15)
    assert (task.main_extent, task.main_unit) == (pytest.approx(3 * 2 * math.pi * 0.03), "m")


@pytest.mark.parametrize("name,obj", [("open_bottle", "bottle"), ("open_jar", "jar")])
@pytest.mark.parametrize("seed", SEEDS)
def test_unscrew_program(get_world, name, obj, seed):
    world = get_world(name, seed)
    task = build_task(world)
    (seg,) = task.segments
    assert isinstance(seg, Rotate) and seg.main and task.regrasp and task_kind(world) == "unscrew"
    assert seg.angle == pytest.approx(math.radians(720))
    lid = world.objects[obj].geom_ids["lid"]
    np.testing.assert_allclose(seg.point, geom_centre(world, lid), atol=1e-12)  # the lid's one cylinder
    np.testing.assert_allclose(seg.axis, world.data.xmat[world.objects[obj].body_id].reshape(3, 3)[:, 2], atol=1e-12)
    assert set(task.carried_geoms) == set(lid)  # only the lid is carried


def test_a_new_mixed_program_needs_no_code():
    """A translate main followed by a rotation about a world vector through an object."""
    data = scene_dict("box_lift")
    data["task_motion"] = {
        "name": "lift_and_turn",
        "carried": "part",
        "segments": [
            {"kind": "translate", "along": [1, 0, 1], "distance": 0.1, "main": True},
            {"kind": "rotate", "about": [0, 0, 3], "through": "glass", "angle_deg": -90},
            {"kind": "transport", "point": "box/left_side", "over": "cutting_board"},
        ],
    }
    world = build_world(data, seed=1)
    task = build_task(world)
    assert task.kind == "lift_and_turn" and task.main_unit == "m" and task.main_extent == pytest.approx(0.1)
    assert set(task.carried_geoms) == set(world.target_object.geom_ids["left_side"])
    t, r, tr = task.segments
    np.testing.assert_allclose(t.vector, 0.1 * np.array([1, 0, 1]) / math.sqrt(2), atol=1e-15)
    glass = world.data.xpos[world.objects["glass"].body_id]
    np.testing.assert_allclose(r.point, glass, atol=1e-12)
    # the transport starts where the translate and the quarter turn (clockwise about z
    # through the glass) have carried the left side's frame origin
    side = world.objects["box"].T_world_part["left_side"][:3, 3] + t.vector
    side = glass + np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]) @ (side - glass)
    board = world.data.xpos[world.objects["cutting_board"].body_id]
    np.testing.assert_allclose(tr.vector, [board[0] - side[0], board[1] - side[1], 0.0], atol=1e-12)


@pytest.mark.parametrize("kind", ["transport", "rotate"])
def test_a_carried_point_after_a_pivot_about_the_grasp_needs_the_grasp(kind):
    """A transport of the cap, or a pivot about the cap, after pour's tip about the grasp centre:
    where the tip takes the cap depends on the grasp, so p_world_grasp must be given; with it
    the cap is lifted 5 cm and tipped about the raised grasp centre (the cap's position is
    MuJoCo's geom centre, not the frame the resolver reads)."""
    data = scene_dict("pour")
    seg = ({"kind": "transport", "point": "bottle/cap", "over": "mug"} if kind == "transport"
           else {"kind": "rotate", "about": "up", "through": "bottle/cap", "angle_deg": 20})  # fmt: skip
    data["task_motion"]["segments"].append(seg)
    world = build_world(data, seed=0)
    with pytest.raises(SceneError, match="pass p_world_grasp") as info:
        resolve_task_motion(world)
    assert info.value.field == "task_motion.segments[2]"
    p_grasp = world.truth.p_world_target
    motion = resolve_task_motion(world, p_grasp)
    cap = geom_centre(world, world.objects["bottle"].geom_ids["cap"]) + 0.05 * Z
    c = p_grasp + 0.05 * Z
    cap = c + motion.segments[1].motion(1.0, c)[:3, :3] @ (cap - c)
    if kind == "transport":
        mug = world.data.xpos[world.objects["mug"].body_id]
        np.testing.assert_allclose(motion.segments[2].vector, [mug[0] - cap[0], mug[1] - cap[1], 0.0], atol=1e-12)
    else:
        np.testing.assert_allclose(motion.segments[2].point, cap, atol=1e-12)


def _lift_then_two_pivots(scene, seed, lift, carried_point, other):
    """The scene's world with its task motion replaced by a lift, a main 90-degree turn about the
    task axis through ``carried_point`` and a turn about ``other`` = (axis, point); its segments."""
    data = scene_dict(scene)
    data["task_motion"]["regrasp"] = False
    data["task_motion"]["segments"] = [
        {"kind": "translate", "along": "up", "distance": lift},
        {"kind": "rotate", "about": "angular", "through": carried_point, "angle_deg": 90, "main": True},
        {"kind": "rotate", "about": other[0], "through": other[1], "angle_deg": 20},
    ]
    world = build_world(data, seed=seed)
    return world, resolve_task_motion(world).segments


def test_a_rotation_through_a_carried_point_pivots_where_the_segments_before_took_it():
    """A pivot about a point of what is carried (the bottle's cap, after a 5 cm lift) turns about
    the cap where the lift has taken it, so the cap stays put through the turn; a point of an
    object left standing (the mug) stays where it stands. The cap's and the mug's positions are
    MuJoCo's (geom and body positions), not the frames the resolver reads."""
    world, (_, tip, turn) = _lift_then_two_pivots("pour", 0, 0.05, "bottle/cap", ("up", "mug"))
    cap = geom_centre(world, world.objects["bottle"].geom_ids["cap"]) + 0.05 * Z  # the cap's one cylinder, lifted
    np.testing.assert_allclose(tip.point, cap, atol=1e-12)
    M = tip.motion(1.0, None)
    np.testing.assert_allclose(M[:3, :3] @ cap + M[:3, 3], cap, atol=1e-12)  # the pivot does not move
    np.testing.assert_allclose(turn.point, world.data.xpos[world.objects["mug"].body_id], atol=1e-12)


def test_a_carried_part_pivots_where_it_was_carried_and_the_rest_of_its_object_stays():
    """``carried: part``: a lid raised 1 cm turns about its raised centre; the jar's body, not
    carried, is a pivot where it stands."""
    world, (_, lid_turn, body_turn) = _lift_then_two_pivots("open_jar", 1, 0.01, "target_part", ("angular", "jar/body"))
    lid = geom_centre(world, world.objects["jar"].geom_ids["lid"]) + 0.01 * Z
    np.testing.assert_allclose(lid_turn.point, lid, atol=1e-12)
    body = geom_centre(world, world.objects["jar"].geom_ids["body"][:1])  # the part frame: its first geom's centre
    np.testing.assert_allclose(body_turn.point, body, atol=1e-12)


def test_a_main_transport_that_moves_nothing_is_a_scene_error():
    # the target part is already over itself: a 0 m main segment that every grasp "completes"
    data = with_segments(scene_dict("box_lift"), {"kind": "transport", "point": "target_part", "over": "box/left_side",
                                                 "main": True})  # fmt: skip
    # the build resolves the declared motion (at the target as the grasp centre), so such a scene
    # fails there, not in every trial of it
    with pytest.raises(SceneError, match=r"moves 0\.0 mm.*already over 'box/left_side'") as info:
        build_world(data, seed=None)
    assert info.value.field == "task_motion.segments[0].over"
    with pytest.raises(SceneError, match=r"moves 0\.0 mm"):
        build_world(data, seed=0)
    # after a lift first, too (a review's case: the main transport of a lifted box over its own bottom)
    data = with_segments(scene_dict("box_lift"), {"kind": "translate", "along": "up", "distance": 0.15},
                         {"kind": "transport", "point": "box", "over": "box/bottom", "main": True})  # fmt: skip
    with pytest.raises(SceneError, match=r"moves 0\.0 mm") as info:
        build_world(data, seed=0)
    assert info.value.field == "task_motion.segments[1].over"
