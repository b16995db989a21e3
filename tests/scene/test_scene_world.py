"""World building: every scene builds for several seeds with a solved anchor, resting objects,
a reachable-looking target, and is deterministic per seed."""

from __future__ import annotations


import mujoco
import numpy as np
import pytest
import yaml

from joinjax.collision import GROUPS
from joinjax.robots import stretch3
from joinjax.scene import SceneError, World, build_world, load_scene, scenes_dir

from .conftest import SCENES, SEEDS

CASES = [(s, seed) for s in SCENES for seed in SEEDS]


@pytest.mark.parametrize("name,seed", CASES)
def test_anchor_tcp_holds_its_grasp(get_world, name, seed):
    w: World = get_world(name, seed)
    assert isinstance(w, World)
    robot = w.anchor
    assert np.all(robot.within_limits(w.q_anchor))
    # independent of the world model: the Gen3 model's own FK, moved by T_world_anchor_base
    p_base, R_base = (np.asarray(a) for a in robot.fk(w.q_anchor, "tcp"))
    p_world = w.T_world_anchor_base[:3, :3] @ p_base + w.T_world_anchor_base[:3, 3]
    R_world = w.T_world_anchor_base[:3, :3] @ R_base
    assert np.linalg.norm(p_world - w.T_world_anchor_grasp[:3, 3]) < 5e-3
    assert np.allclose(R_world, w.T_world_anchor_grasp[:3, :3], atol=2e-2)
    np.testing.assert_allclose(w.T_world_anchor_tcp[:3, 3], p_world, atol=1e-6)
    # the grasp point is the named part's point, moved by at most the seed's jitter
    g = w.scene.anchor_grasp
    T_part = w.objects[g.object].T_world_part[g.part]
    nominal = T_part[:3, :3] @ np.asarray(g.point) + T_part[:3, 3]
    jitter = w.scene.variation.anchor_grasp.point * np.sqrt(3)
    assert np.linalg.norm(p_world - nominal) <= jitter + 5e-3
    # the tool approaches along the asked direction (within the tilt jitter)
    R_axes = T_part[:3, :3] if g.axes == "part" else np.eye(3)
    approach = R_axes @ np.asarray(g.approach) / np.linalg.norm(g.approach)
    tilt = np.degrees(np.arccos(np.clip(R_world[:, 2] @ approach, -1, 1)))
    assert tilt <= w.scene.variation.anchor_grasp.tilt_deg + 1.0


@pytest.mark.parametrize("name,seed", CASES)
def test_objects_rest_on_the_table(get_world, name, seed):
    w: World = get_world(name, seed)
    m, d = w.model, w.data
    top = m.geom("table/top").id
    z_top = w.T_world_table[2, 3]
    T_table_world = np.linalg.inv(w.T_world_table)
    half = w.table_size / 2
    for obj in w.objects.values():
        ids = obj.all_geom_ids
        # nothing sinks into the table top, and the object touches it
        dist = [mujoco.mj_geomDistance(m, d, g, top, 0.05, None) for g in ids]
        assert min(dist) > -1e-6, f"{obj.name} penetrates the table top by {-min(dist)}"
        assert min(dist) < 1e-4, f"{obj.name} floats {min(dist)} m above the table top"
        # within the top's extent: corners of each geom's (MuJoCo) bounding box, table frame
        for g in ids:
            c_local, h_local = m.geom_aabb[g][:3], m.geom_aabb[g][3:]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h_local + c_local
            R, p = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
            in_table = (corners @ R.T + p) @ T_table_world[:3, :3].T + T_table_world[:3, 3]
            assert np.all(np.abs(in_table[:, :2]) <= half + 1e-6), f"{obj.name} leaves the table top"
            assert np.all(in_table[:, 2] >= -1e-6)
        assert obj.T_world_object[2, 3] >= z_top - 1e-9


@pytest.mark.parametrize("name", SCENES)
def test_objects_do_not_overlap(get_world, name):
    w: World = get_world(name, 1)
    m, d = w.model, w.data
    objs = list(w.objects.values())
    for i, a in enumerate(objs):
        for b in objs[i + 1 :]:
            for ga in a.all_geom_ids:
                for gb in b.all_geom_ids:
                    assert mujoco.mj_geomDistance(m, d, ga, gb, 0.01, None) > -1e-6, (a.name, b.name)


@pytest.mark.parametrize("name", SCENES)
def test_deterministic_per_seed_and_different_across_seeds(get_world, name):
    a, b = get_world(name, 0), build_world(name, 0)
    np.testing.assert_array_equal(a.q_anchor, b.q_anchor)
    np.testing.assert_array_equal(a.q_complement, b.q_complement)
    np.testing.assert_array_equal(a.truth.p_world_target, b.truth.p_world_target)
    for o in a.objects:
        np.testing.assert_array_equal(a.objects[o].T_world_object, b.objects[o].T_world_object)
    c = get_world(name, 1)
    assert not np.allclose(a.truth.p_world_target, c.truth.p_world_target)
    assert not np.allclose(a.q_complement, c.q_complement)
    assert not np.allclose(a.T_world_anchor_grasp, c.T_world_anchor_grasp)


def test_nominal_scene_has_no_jitter():
    w = build_world("pour", seed=None)
    cfg = load_scene("pour")
    for obj in cfg.objects:
        T = w.objects[obj.name].T_world_object
        np.testing.assert_allclose(T[:2, 3], np.asarray(obj.xy) + w.T_world_table[:2, 3], atol=1e-12)
        np.testing.assert_allclose(np.degrees(np.arctan2(T[1, 0], T[0, 0])) % 360, obj.yaw_deg % 360, atol=1e-9)
    np.testing.assert_allclose(w.q_complement[:2], cfg.summon.base.xy)


def test_whisk_orientation_varies_with_the_seed(get_world):
    yaws = []
    for seed in SEEDS:
        T = get_world("stir_pot", seed).objects["whisk"].T_world_object
        yaws.append(np.degrees(np.arctan2(T[1, 0], T[0, 0])))
    spread = max(abs((a - b + 180) % 360 - 180) for a in yaws for b in yaws)
    assert spread > 30.0, yaws


@pytest.mark.parametrize("name", SCENES)
def test_ground_truth_is_consistent(get_world, name):
    w = get_world(name, 0)
    t = w.truth
    cfg = w.scene
    assert t.task == cfg.task and t.motion_type == cfg.ground_truth.motion_type
    assert (t.mode.value == "same_object") == (t.target_object == t.anchor_object)
    for d in (t.d_world_linear, t.d_world_angular):
        if d is not None:
            assert abs(np.linalg.norm(d) - 1) < 1e-12
    assert (t.d_world_linear is None) == (t.motion_type.value == "rotational")
    assert (t.d_world_angular is None) == (t.motion_type.value == "linear")
    # the target lies on (or in) its part: within the part geoms' reach of a site
    site = w.model.site(f"object/{t.target_object}/{t.target_part}").id
    assert np.linalg.norm(w.data.site_xpos[site] - t.p_world_target) < 0.15
    np.testing.assert_allclose(w.data.site_xpos[w.model.site("truth/target").id], t.p_world_target)


def test_task_directions_point_the_right_way(get_world):
    lift = get_world("box_lift", 0).truth
    np.testing.assert_allclose(lift.d_world_linear, [0, 0, 1])
    pour = get_world("pour", 0)
    to_mug = pour.objects["mug"].T_world_object[:3, 3] - pour.objects["bottle"].T_world_object[:3, 3]
    to_mug[2] = 0
    to_mug /= np.linalg.norm(to_mug)
    np.testing.assert_allclose(pour.truth.d_world_linear, to_mug, atol=1e-12)
    # tipping about the axis: the bottle's top moves toward the mug
    assert np.cross(pour.truth.d_world_angular, [0, 0, 1]) @ to_mug > 0.99
    bottle = get_world("open_bottle", 2)
    np.testing.assert_allclose(bottle.truth.d_world_angular, bottle.objects["bottle"].T_world_object[:3, 2])


@pytest.mark.parametrize("name,seed", CASES)
def test_summon_pose_and_camera(get_world, name, seed):
    w = get_world(name, seed)
    q = w.q_complement
    assert q.shape == (10,) and np.all(w.complement.within_limits(q))
    # the complement's base in the world is q[:3]; the camera pose is the Stretch FK
    p, R = (np.asarray(a) for a in w.complement.fk(q, "camera_color_optical_frame"))
    T = w.T_world_camera(q)
    np.testing.assert_allclose(T[:3, 3], p, atol=1e-6)
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-6)
    base = w.data.xpos[w.model.body("complement/base_link").id]
    np.testing.assert_allclose(base[:2], q[:2], atol=1e-12)
    # the head looks at the table (its centre projects near the principal point)
    p_cam = T[:3, :3].T @ (w.T_world_table[:3, 3] - T[:3, 3])
    assert p_cam[2] > 0 and np.hypot(p_cam[0], p_cam[1]) / p_cam[2] < 1e-3


@pytest.mark.parametrize("name", SCENES)
def test_target_plausibly_reachable_by_the_stretch(get_world, name):
    """Height within the lift's span, and free floor within the arm's reach of the target."""
    w = get_world(name, 0)
    p = w.truth.p_world_target
    assert 0.2 < p[2] < 1.15
    ids, _ = w.collision_geoms(include_target=True)
    m, d = w.model, w.data
    # some floor point 0.45-0.9 m away where a 0.36 m-wide base column is free
    probe_spec = mujoco.MjSpec()
    probe_spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.7], pos=[0, 0, 0.7])
    free = 0
    for r in (0.55, 0.7, 0.85):
        for a in np.linspace(0, 2 * np.pi, 24, endpoint=False):
            c = p[:2] + r * np.array([np.cos(a), np.sin(a)])
            lo, hi = c - 0.2, c + 0.2
            blocked = False
            for g in ids:
                xy = d.geom_xpos[g][:2]
                ext = np.abs(d.geom_xmat[g].reshape(3, 3)[:2]) @ m.geom_aabb[g][3:]
                z_lo = d.geom_xpos[g][2] - np.abs(d.geom_xmat[g].reshape(3, 3)[2]) @ m.geom_aabb[g][3:]
                if z_lo < 1.4 and np.all(xy + ext > lo) and np.all(xy - ext < hi):
                    blocked = True
                    break
            free += not blocked
    assert free >= 3, f"no free floor within reach of the target of {name}"


def test_collision_world(get_world):
    w = get_world("pour", 0)
    cw = w.collision_world()
    boxes, caps = w.collision_names()
    assert cw.n_boxes == len(boxes) and cw.n_capsules == len(caps)
    groups = {GROUPS[g] for g in np.concatenate([np.asarray(cw.box_group), np.asarray(cw.cap_group)])}
    assert groups == {"environment", "wheelchair", "user", "anchor", "object"}
    names = boxes + caps
    assert not any(n.startswith(("object/bottle/", "complement/", "floor")) for n in names)
    assert any(n.startswith("object/mug/") for n in names)  # the held mug is an obstacle here
    # the anchor arm's capsules are where its FK puts them: the gripper capsule ends at the tcp
    k = caps.index("anchor/col_gripper")
    tcp = w.T_world_anchor_tcp[:3, 3]
    ends = np.stack([np.asarray(cw.cap_a)[k], np.asarray(cw.cap_b)[k]])
    assert np.min(np.linalg.norm(ends - tcp, axis=1)) < 0.021
    target = w.target_collision_world()
    assert target.n_boxes + target.n_capsules == len(w.objects["bottle"].all_geom_ids)
    assert set(np.asarray(target.box_group).tolist()) == {GROUPS.index("target")}
    full = w.collision_world(include_target=True)
    assert full.n_boxes + full.n_capsules == cw.n_boxes + cw.n_capsules + target.n_boxes + target.n_capsules


def test_same_object_target_is_not_an_obstacle(get_world):
    w = get_world("open_bottle", 0)
    boxes, caps = w.collision_names()
    assert not any(n.startswith("object/bottle/") for n in boxes + caps)


def test_unreachable_anchor_grasp_is_a_scene_error_with_residuals():
    data = yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())
    data["wheelchair"]["pose"]["xy"] = [0.0, -1.7]  # the anchor 1.3 m from the box
    with pytest.raises(SceneError, match=r"anchor IK failed.*residuals.*position [0-9.]+ mm") as info:
        build_world(data, seed=None)
    assert info.value.field == "anchor_grasp" and info.value.scene == "box_lift"


def test_object_off_the_table_is_a_scene_error():
    data = yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())
    data["objects"][2]["xy"] = [0.59, 0.0]
    with pytest.raises(SceneError, match=r"cannot place object 'glass'.*beyond the table top") as info:
        build_world(data, seed=None)
    assert info.value.field == "objects[2].xy"
    data["objects"][2]["xy"] = [0.0, -0.12]  # inside the box
    with pytest.raises(SceneError, match="overlaps 'box'"):
        build_world(data, seed=None)


def test_summon_pose_in_a_wall_is_a_scene_error():
    data = yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())
    data["summon"]["base"]["xy"] = [-2.6, 0.9]
    with pytest.raises(SceneError, match="summon pose.*collides") as info:
        build_world(data, seed=None)
    assert info.value.field == "summon.base"


def test_model_layout(get_world):
    w = get_world("box_lift", 0)
    m = w.model
    assert [m.joint(m.jnt_qposadr.tolist().index(a)).name for a in w.complement_qpos_adr] == [
        "complement/" + j for j in stretch3.JOINTS
    ]
    np.testing.assert_array_equal(w.data.qpos[w.anchor_qpos_adr], w.q_anchor)
    assert m.site("anchor/tcp") is not None and m.body("object/box") is not None
    labels = set(w.geom_labels)
    assert {"floor", "table", "wheelchair", "user", "anchor", "complement", "box/left_side"} <= labels


@pytest.mark.parametrize("joint,value", [("joint_lift", 5.0), ("joint_arm", -0.2), ("joint_wrist_pitch", 2.0)])
def test_summon_joints_beyond_the_complements_limits_are_a_scene_error_not_clipped(joint, value):
    # they were clipped to the nearest limit without a word: the scene ran another summon pose
    data = yaml.safe_load((scenes_dir() / "box_lift.yaml").read_text())
    data["summon"]["joints"] = {joint: value}
    with pytest.raises(SceneError, match=rf"summon\.joints\.{joint}: {value:g} is outside .*limits") as info:
        build_world(data, seed=None)
    assert info.value.field == f"summon.joints.{joint}"


@pytest.mark.parametrize("seed", [-1, 2.5, "3", True, float("nan")])
def test_a_seed_that_is_not_a_non_negative_integer_is_a_scene_error(seed):
    # -1 / 2.5 / "3" escaped as numpy's ValueError / TypeError; True was read as seed 1
    with pytest.raises(SceneError, match="seed") as info:
        build_world("box_lift", seed=seed)
    assert info.value.field == "seed"
