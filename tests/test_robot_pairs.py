"""Embodiment as configuration (issue 16): every robot fact of Phases 2 and 3 and the planner
comes from the robots' specs; any registered anchor / complement pair plans, or says with
counts why not."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import joinjax
from joinjax.errors import UnknownRobotError
from joinjax.grasp import GraspConfig, NoFeasibleGrasp
from joinjax.robots import REGISTRY, check_role, role_robots, stretch3, tiago

PHASE_MODULES = ("base_pose.py", "grasp.py", "planner.py")


def _model_names() -> set[str]:
    """Every joint, site and geom name of every registered robot, less the generic planar base."""
    names = set()
    for name in REGISTRY:
        robot = joinjax.load_robot(name)
        m = robot.mj_model
        names |= set(robot.joint_names) | set(robot.frames) | {m.geom(g).name for g in range(m.ngeom)}
    # the planar base joints are every complement's (the generic SE(2) base); "base" is the
    # JACO2's mount site and also the planner's word for Phase 2's result (a dict key)
    return names - {"base_x", "base_y", "base_yaw", "base", ""}


@pytest.mark.parametrize("module", PHASE_MODULES)
def test_no_phase_names_a_joint_frame_or_geom_of_any_robot(module):
    """String constants in the phases' code (docstrings are prose, never equal to a name) must not
    be a robot's joint, site or geom: those come from `RobotSpec`."""
    source = (Path(joinjax.__file__).parent / module).read_text()
    names = _model_names()
    hits = [(n.lineno, n.value) for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Constant) and n.value in names]
    assert not hits, f"{module} names robot model parts {hits}; read them from the robot's spec"
    # and the check can fail: a literal the Stretch's spec holds would be caught
    assert {stretch3.TOOL_FRAME, "joint_wrist_roll", "tcp", "col_base"} <= names


def test_roles_and_a_typed_error_naming_the_valid_robots():
    assert role_robots("anchor") == ("jaco2", "kinova_gen3")
    assert role_robots("complement") == ("stretch3", "tiago")
    with pytest.raises(UnknownRobotError, match="valid complement robots: stretch3, tiago"):
        check_role("stretch4", "complement")
    with pytest.raises(UnknownRobotError, match="cannot be the anchor.*jaco2, kinova_gen3"):
        check_role("tiago", "anchor")
    from joinjax.planner import JoinPlanner

    with pytest.raises(UnknownRobotError, match="robots.anchor.*jaco2, kinova_gen3"):
        JoinPlanner(anchor="jaco")


def test_virtual_joints_come_from_the_complement():
    """The Stretch grasps with its base's virtual translation; TIAGo's 7-DoF arm on the torso
    lift needs none; a config may still name them (checked against the robot's base joints)."""
    s = GraspConfig().for_robot(stretch3.SPEC)
    assert s.virtual_joints == ("base_x",) and s.virtual_limits == ((-0.3, 0.3),)
    t = GraspConfig().for_robot(tiago.SPEC)
    assert t.virtual_joints == () and t.virtual_limits == ()
    assert GraspConfig(virtual_joints=("base_x",), virtual_limits=((-0.1, 0.2),)).for_robot(tiago.SPEC).virtual_limits == ((-0.1, 0.2),)
    with pytest.raises(ValueError, match="no default limits"):
        GraspConfig(virtual_joints=("base_x",)).for_robot(tiago.SPEC)
    with pytest.raises(ValueError, match="base joints"):
        GraspConfig(virtual_joints=("joint_lift",), virtual_limits=((0.0, 1.0),)).for_robot(stretch3.SPEC)


def test_stow_reads_the_spec():
    """`RobotSpec.stowed` is the Stretch's `stretch3.stowed` for the Stretch, and TIAGo's tuck for TIAGo."""
    rng = np.random.default_rng(0)
    q = rng.normal(size=10)
    np.testing.assert_array_equal(stretch3.SPEC.stowed(q, stretch3.JOINTS), stretch3.stowed(q))
    qt = tiago.SPEC.stowed(np.zeros(13), tiago.JOINTS)
    np.testing.assert_array_equal(qt[4:11], list(tiago.STOW.values()))
    assert np.all(qt[[0, 1, 2, 3, 11, 12]] == 0.0)


#: (anchor, complement, scene): the pairs beyond the paper's, each on a scene (seed 0), with a
#: coarse planner (the verdict, not the paper's numbers)
PAIRS = [("jaco2", "stretch3", "stir_pot"), ("kinova_gen3", "tiago", "stir_pot"), ("jaco2", "tiago", "stir_pot")]


@pytest.fixture(scope="module")
def pair_planner(get_planner):
    """``pair_planner(anchor, complement)``: the session's warmed-up coarse `JoinPlanner` of the
    pair (tests/conftest.py: the test densities; the plan test and the recompile test of a pair
    share it, and the JACO2 + Stretch pair's phases are the session planner's Stretch programs,
    loaded from the compilation cache)."""
    return get_planner


@pytest.mark.parametrize("anchor,complement,scene", PAIRS, ids=["-".join(p) for p in PAIRS])
def test_each_pair_plans_or_says_why_with_counts(anchor, complement, scene, pair_planner):
    from joinjax.base_pose import NoFeasibleBasePose
    from joinjax.planner import plan_scene
    from joinjax.scene import build_world

    planner = pair_planner(anchor, complement)
    cfg = planner.config
    world = build_world(scene, seed=0, anchor=anchor, complement=complement)
    assert (world.anchor.name, world.complement.name) == (anchor, complement)
    assert world.q_anchor.shape == (planner.anchor.nq,) and world.q_complement.shape == (planner.complement.nq,)
    try:
        plan = plan_scene(world, planner)
    except NoFeasibleBasePose as err:
        assert err.counts["feasible"] == 0 and sum(err.counts.values()) == cfg.base_pose.n_candidates, err.counts
        return
    except NoFeasibleGrasp as err:
        assert err.counts["feasible"] == 0 and sum(err.counts.values()) == cfg.grasp.n_candidates, err.counts
        return
    robot = planner.complement
    assert plan.joint_names == robot.joint_names and plan.q_grasp.shape == (robot.nq,)
    # q* puts the complement's own tool frame on the planned grasp (FK of the robot, world frame)
    p, R = map(np.asarray, robot.fk(plan.q_grasp, robot.tool_frame))
    np.testing.assert_allclose(p, plan.T_world_grasp[:3, 3], atol=cfg.grasp.pos_tol + 1e-4)
    # the base at q* is the Phase-2 pose moved only along the virtual joints (none for TIAGo)
    q_base = plan.q_grasp[list(robot.base_idx)]
    travel = max((hi for _, hi in planner.phase3.cfg.virtual_limits), default=0.0)
    assert np.linalg.norm(q_base[:2] - plan.base_pose_world[:2]) <= travel + 1e-5
    assert abs(q_base[2] - plan.base_pose_world[2]) <= 1e-5
    assert robot.within_limits(plan.q_grasp, 1e-6)


@pytest.mark.parametrize("anchor,complement", [p[:2] for p in PAIRS], ids=["-".join(p[:2]) for p in PAIRS])
def test_a_pair_never_recompiles_across_scenes(anchor, complement, pair_planner):
    """The 0-recompile property per pair: after the warm-up, scenes of the same buckets (other
    objects, furniture, seeds) plan, or say why, with no new compilation."""
    from joinjax.base_pose import NoFeasibleBasePose
    from joinjax.planner import plan_scene
    from joinjax.scene import build_world

    planner = pair_planner(anchor, complement)
    compiled = planner.compile_count
    outcomes = []
    for scene, seed in (("box_lift", 1), ("laundry_basket", 2)):
        try:
            outcomes.append(plan_scene(build_world(scene, seed=seed, anchor=anchor, complement=complement), planner).mode)
        except (NoFeasibleBasePose, NoFeasibleGrasp) as err:
            outcomes.append(type(err).__name__)
    assert planner.compile_count == compiled, outcomes


@pytest.mark.parametrize("override, needle", [
    ("robots.anchor=jaco", "robots.anchor: unknown robot 'jaco'; valid anchor robots: jaco2, kinova_gen3"),
    ("robots.complement=kinova_gen3", "valid complement robots: stretch3, tiago"),
])  # fmt: skip
def test_joinjax_plan_refuses_an_unknown_robot_in_one_line(cli_run, tmp_path, override, needle):
    # `joinjax plan` in a process of its own (tests/conftest.py's `cli_run`: forked from a freshly
    # imported interpreter, its stderr and exit status as ``python -m joinjax.cli`` gives them)
    rc, _, err = cli_run(["plan", override, f"hydra.run.dir={tmp_path}"])
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("joinjax plan: UnknownRobotError: ") and needle in lines[0], lines[0]


@pytest.fixture(scope="module")
def tiago_grasp(pair_planner):
    """(TIAGo's coarse Phase-3 planner, no obstacles): the Gen3 + TIAGo pair planner's Phase 3
    (compiled by its warm-up) and ``obstacles`` / ``world`` with nothing to collide with, padded
    to that planner's buckets (the shapes it was compiled for)."""
    from joinjax.collision import CollisionWorld

    planner = pair_planner("kinova_gen3", "tiago")
    c = planner.config
    empty = {"obstacles": CollisionWorld.empty().padded(c.n_body_boxes, c.n_body_capsules),
             "world": CollisionWorld.empty().padded(c.n_boxes, c.n_capsules)}  # fmt: skip
    return planner.phase3, empty


def test_tiago_phase3_ik_moves_its_own_joints_and_not_its_base(tiago_grasp):
    """TIAGo has no virtual base-x: Phase 3's IK is over the torso lift and the 7-DoF arm from
    generic seeds around the Phase-2 reach configuration; q* puts hand_grasping_frame on each
    feasible candidate's pose (FK, independent of the IK's own error) and leaves the base where
    Phase 2 put it."""
    planner, empty = tiago_grasp
    robot = planner.robot
    assert planner.cfg.virtual_joints == () and planner.model.seed is None
    assert sorted(planner.model.active) == sorted(robot.arm_idx)
    q_reach = robot.home.copy()
    q_reach[list(robot.joint_indices(tiago.ARM_JOINTS))] = [1.2, 0.3, -1.0, 1.4, 0.5, -0.6, 0.2]
    p_target = np.asarray(robot.fk(q_reach, robot.tool_frame)[0])  # reachable by construction (base at 0)
    base_pose = np.array([0.4, -0.3, 0.7])
    problem = planner.make_problem(p_target, [0.0, 0.0, 1.0], None, np.zeros((0, 3)), motion_type="linear",
                                   base_pose=base_pose, q_nominal=q_reach, **empty)  # fmt: skip
    res = planner.solve(problem)
    ok = np.asarray(res.removed_by) == 0
    assert ok.sum() >= 4, res.counts()
    q_b = np.asarray(res.q_star_base)[ok]
    np.testing.assert_array_equal(q_b[:, list(robot.base_idx)], 0.0)  # no virtual base motion
    np.testing.assert_allclose(np.asarray(res.q_star)[ok][:, list(robot.base_idx)], np.broadcast_to(base_pose, (ok.sum(), 3)), atol=1e-6)
    p, R = map(np.asarray, robot.fk(q_b, robot.tool_frame))
    T = np.asarray(res.T_base_grasp)[ok]
    assert np.max(np.linalg.norm(p - T[:, :3, 3], axis=-1)) <= planner.cfg.pos_tol + 1e-5
    cos = (np.einsum("kij,kij->k", R, T[:, :3, :3]) - 1.0) / 2.0
    assert np.max(np.arccos(np.clip(cos, -1.0, 1.0))) <= planner.cfg.rot_tol + 1e-4


def _unit(v):
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("scene", ["pour", "open_bottle", "tray_lift"])
def test_jaco2_anchor_grasp_not_turned_a_quarter_off_the_approach(scene):
    """Regression (issue 16): the scene IK asked the JACO2's j2s6s200_end_effector, whose +x is the
    approach, for the scenes' tcp axes (+z the approach), so it sought the hand a quarter turn
    off the grasp; every such arm went through the table and pour, open_bottle and tray_lift did
    not build. With `RobotSpec.R_tool_tcp` they build from the seed's own draw, and the hand's
    geometry (URDF sites only, not R_tool_tcp) points along the asked grasp: link_6 -> the tool
    point is the approach, the finger tips lie across it along the closing axis."""
    from joinjax.scene import build_world

    w = build_world(scene, seed=0, anchor="jaco2")
    assert w.redraws == 0 and w.anchor.name == "jaco2"
    T_wb, T_g = w.T_world_anchor_base, w.T_world_anchor_grasp
    p = {f: T_wb[:3, :3] @ np.asarray(w.anchor.fk(w.q_anchor, f)[0]) + T_wb[:3, 3]
         for f in ("j2s6s200_link_6", "j2s6s200_end_effector", "j2s6s200_link_finger_tip_1", "j2s6s200_link_finger_tip_2")}  # fmt: skip
    np.testing.assert_allclose(p["j2s6s200_end_effector"], T_g[:3, 3], atol=1e-3)
    approach, closing = T_g[:3, 2], T_g[:3, 1]
    assert _unit(p["j2s6s200_end_effector"] - p["j2s6s200_link_6"]) @ approach > np.cos(np.radians(1.0))
    across = _unit(p["j2s6s200_link_finger_tip_1"] - p["j2s6s200_link_finger_tip_2"])
    assert abs(across @ closing) > np.cos(np.radians(1.0)) and abs(across @ approach) < 0.02
    # the world's tcp pose carries the same axes (the tool frame's site composed with R_tool_tcp)
    np.testing.assert_allclose(w.T_world_anchor_tcp, T_g, atol=2e-2)


def test_r_tool_tcp_is_a_rotation_and_the_gen3_needs_none():
    from joinjax.robots import jaco2, kinova_gen3

    R = jaco2.R_TOOL_TCP
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    # tcp +z (approach) is the tool frame's +x, tcp +y (closing) its +y
    np.testing.assert_array_equal(R[:, 2], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(R[:, 1], [0.0, 1.0, 0.0])
    assert kinova_gen3.SPEC.R_tool_tcp is None


def test_anchor_reach_is_the_jaco2_link_lengths():
    """`arm_reach`'s sampled workspace radius about the shoulder is at most the sum of the link
    lengths shoulder -> tool (the URDF sites at home, by the chain FK) and within 1 cm of it."""
    from joinjax.scene.anchor import arm_reach

    robot = joinjax.load_robot("jaco2")
    joint, p_shoulder, reach = arm_reach("jaco2")
    chain = [f"j2s6s200_link_{i}" for i in range(2, 7)] + [robot.tool_frame]
    pts = [np.asarray(robot.fk(robot.home, f)[0]) for f in chain]
    np.testing.assert_allclose(p_shoulder, pts[0], atol=1e-9)  # link_2's origin is on joint 2's axis
    links = sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:]))
    assert joint == "j2s6s200_joint_2" and links - 0.01 <= reach <= links + 1e-9, (reach, links)


def test_an_anchor_out_of_reach_says_so_with_the_distance_and_what_to_change():
    """A mount 0.9 m behind the scene's puts the pour mug out of the JACO2's reach: the error names
    the anchor, the target's distance from the shoulder against the reach, and the mounts."""
    import re

    import yaml

    from joinjax.scene import SceneError, build_world, scenes_dir
    from joinjax.scene.anchor import arm_reach

    scene = yaml.safe_load((scenes_dir() / "pour.yaml").read_text())
    scene["wheelchair"]["anchor_mount"] = {"pos": [-0.7, -0.38, 0.6]}
    with pytest.raises(SceneError, match="out of the jaco2's reach") as info:
        build_world(scene, None, anchor="jaco2")
    msg = str(info.value)
    assert "wheelchair.anchor_mount" in msg and "RobotSpec.T_mount_base" in msg, msg
    p_base = np.array(ast.literal_eval(re.search(r"(\[[^\]]*\]) in the anchor base frame", msg).group(1)))
    distance, reach = map(float, re.search(r"the target is ([\d.]+) m from the shoulder .*the reach from it ([\d.]+) m", msg).groups())
    assert abs(distance - np.linalg.norm(p_base - arm_reach("jaco2")[1])) < 2e-3 and distance > reach
    assert abs(reach - arm_reach("jaco2")[2]) < 1e-3


def test_a_grasp_within_reach_that_fails_points_at_the_orientation_not_the_mount(monkeypatch):
    """The JACO2 without its tcp axes (the issue-16 bug) misses tray_lift's seed-0 grasp (the last
    redraw's) 0.4 m from its shoulder: the error says the target is within reach and names the
    orientation fields."""
    import dataclasses

    from joinjax.robots import jaco2
    from joinjax.scene import SceneError, build_world

    monkeypatch.setitem(REGISTRY, "jaco2", dataclasses.replace(jaco2.SPEC, R_tool_tcp=None))
    with pytest.raises(SceneError, match=r"the reach from it 0\.98\d m: within reach.*anchor_grasp\.approach.*R_tool_tcp"):
        build_world("tray_lift", 0, anchor="jaco2")


def _box_on_table(p_top, half=0.06, spacing=0.01):
    """Surface points (base frame) of a cube of half-size ``half`` whose top face is centred at
    ``p_top``, standing on a table plane (+-0.3 m around it), every ``spacing``."""
    g = np.arange(-half, half + 1e-9, spacing)
    u, v = np.meshgrid(g, g, indexing="ij")
    u, v = u.ravel(), v.ravel()
    top = np.stack([u, v, np.zeros_like(u)], -1)
    h = np.stack([u, np.full_like(u, half), (v - half)], -1)  # the four sides, 2 half tall
    sides = [h, h * [1, -1, 1], h[:, [1, 0, 2]], h[:, [1, 0, 2]] * [-1, 1, 1]]
    t = np.arange(-0.3, 0.3 + 1e-9, 2 * spacing)
    tu, tv = np.meshgrid(t, t, indexing="ij")
    table = np.stack([tu.ravel(), tv.ravel(), np.full(tu.size, -2 * half)], -1)
    table = table[np.max(np.abs(table[:, :2]), axis=1) > half]
    return np.asarray(p_top) + np.concatenate([top, *sides, table])


def test_tiago_phase3_grasps_a_box_on_a_table(tiago_grasp):
    """Regression (issue 16: every TIAGo candidate removed by gripper_collision, 256/256): on
    the close-range cloud of a 12 cm box on a table, the target the middle of its top face,
    Phase 3 keeps feasible candidates, with the open Hey5 clear of every point (TIAGo's tool
    frame is grasp_center, in front of the palm; the roll spans a full turn for a one-sided
    hand, so palm-down grasps are among the candidates)."""
    from joinjax.grasp import GraspPlanner, GripperModel, gripper_collision

    planner, empty = tiago_grasp
    robot = planner.robot
    assert planner.model.gripper.one_sided and not GraspPlanner(joinjax.load_robot("stretch3")).model.gripper.one_sided
    q_reach = robot.home.copy()
    q_reach[list(robot.joint_indices(tiago.ARM_JOINTS))] = [1.2, 0.3, -1.0, 1.4, 0.5, -0.6, 0.2]
    p_target = np.asarray(robot.fk(q_reach, robot.tool_frame)[0])
    points = _box_on_table(p_target)
    problem = planner.make_problem(p_target, [0.0, 0.0, 1.0], None, points, motion_type="linear", q_nominal=q_reach, **empty)
    res = planner.solve(problem)
    ok = np.asarray(res.removed_by) == 0
    assert ok.sum() >= 1, res.counts()
    assert np.all(np.asarray(res.n_colliding)[ok] == 0)
    np.testing.assert_allclose(np.asarray(res.roll)[:4], np.arange(4) * np.pi / 2)  # a full turn: palm down and up
    # with PAL's hand_grasping_frame (inside the palm box) as the grasp centre nothing passes
    # the gripper filter: the regression this pins

    inside = GripperModel.from_model(robot.mj_model, frame=tiago.GRASPING_FRAME, gripper=tiago.GRIPPER)

    T = np.asarray(res.T_base_grasp)
    pts, valid = np.asarray(problem.points), np.asarray(problem.valid)
    margin = planner.cfg.collision_margin
    counts = [int(gripper_collision(inside, margin, T[k, :3, :3], T[k, :3, 3], pts, valid)) for k in np.flatnonzero(ok)]
    assert min(counts) > 0
