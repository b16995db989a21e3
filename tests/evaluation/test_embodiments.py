"""The evaluation with any registered anchor x complement pair (issue 16): the kinematic
simulation reads every robot fact from the `RobotSpec`, rows record the pair, the stand-in
baseline refuses a complement its base rule cannot serve."""

from __future__ import annotations

import ast
from pathlib import Path

import mujoco
import numpy as np
import pytest

import joinjax
from joinjax.evaluation import cli
from joinjax.evaluation.execution import ExecutionConfig, _follow, _interpolate, _track, _unfold, _via_sequences, execute
from joinjax.evaluation.methods import METHODS, UnsupportedRobotError, check_method_robot
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.task_joints import offset_pose, pregrasp, task_joints
from joinjax.robots import REGISTRY, stretch3, tiago
from joinjax.scene.labels import COMPLEMENT_PREFIX
from joinjax.task_motion import Translate

from .test_results import SETTINGS

EVALUATION = Path(joinjax.__file__).parent / "evaluation"


@pytest.fixture(scope="module")
def tiago_world():
    from joinjax.scene import build_world

    return build_world("stir_pot", seed=0, anchor="jaco2", complement="tiago")


def test_no_evaluation_module_names_a_joint_frame_or_geom_of_any_robot():
    """String constants of joinjax/evaluation/ (docstrings are prose) are never a robot's joint,
    site or geom name: they come from the RobotSpec (robot-specific hooks live in robots/)."""
    names = set()
    for name in REGISTRY:  # every joint, site and geom of every robot, less the generic planar base
        robot = joinjax.load_robot(name)
        names |= set(robot.joint_names) | set(robot.frames) | {robot.mj_model.geom(g).name for g in range(robot.mj_model.ngeom)}
    names -= {"base_x", "base_y", "base_yaw", "base", ""}
    hits = []
    for path in sorted(EVALUATION.glob("*.py")):
        tree = ast.parse(path.read_text())
        hits += [(path.name, n.lineno, n.value) for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in names]
    assert not hits, f"evaluation/ names robot model parts {hits}; read them from the robot's spec"
    assert {"joint_lift", "link_grasp_center", "torso_lift_joint", "col_palm"} <= names  # the check can fail


@pytest.mark.parametrize("complement", ["stretch3", "tiago"])
def test_each_named_joint_moves_the_body_the_mjcf_hangs_on_it(complement, tiago_world, get_world):
    """`KinematicSim` looks joints up by name (`RobotSpec` roles); moving q at each role's index
    must move exactly the MJCF body of that joint (`jnt_bodyid`) by the joint's own motion: a
    slide translates it by delta along the joint axis, a hinge turns it by delta; bodies outside
    that body's subtree stay. A wrong index (an off-by-one, another robot's table) fails here."""
    world = tiago_world if complement == "tiago" else get_world("box_lift", 0)
    sim = KinematicSim(world)
    m, d = sim.model, sim.data
    spec = world.complement.spec
    roles = {"base": spec.base_joints, "arm": spec.arm_joints, "head": spec.head_joints}
    assert (sim.base_x, sim.base_y, sim.base_yaw) == tuple(world.complement.joint_index(j) for j in spec.base_joints)
    q0 = np.clip(world.q_complement.astype(np.float64), sim.lower + 0.2, sim.upper - 0.2)
    delta = 0.05
    for role, joints in roles.items():
        for name in joints:
            sim.set_q(q0)
            xpos0, xmat0 = d.xpos.copy(), d.xmat.copy()
            j = m.joint(COMPLEMENT_PREFIX + name).id
            body = int(m.jnt_bodyid[j])
            axis_world = d.xaxis[j].copy()  # MuJoCo's joint axis in the world at q0
            q = q0.copy()
            q[sim.index(name)] += delta
            sim.set_q(q)
            if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_SLIDE):
                np.testing.assert_allclose(d.xpos[body] - xpos0[body], delta * axis_world, atol=1e-9, err_msg=f"{role} {name}")
            else:
                R_rel = d.xmat[body].reshape(3, 3) @ xmat0[body].reshape(3, 3).T
                angle = np.arccos(np.clip((np.trace(R_rel) - 1) / 2, -1, 1))
                assert angle == pytest.approx(delta, abs=1e-9), (role, name)
            subtree = {b for b in range(m.nbody) if _under(m, b, body)}
            still = [b for b in range(m.nbody) if b not in subtree]
            np.testing.assert_allclose(d.xpos[still], xpos0[still], atol=1e-12, err_msg=f"{role} {name} moved another body")


def _under(m, b: int, root: int) -> bool:
    while b > 0:
        if b == root:
            return True
        b = int(m.body_parentid[b])
    return root == 0


def test_tiago_sim_uses_its_own_hand_and_task_joints(tiago_world):
    """TIAGo's Hey5 is a fixed open hand (no finger model: open and closed alike); its task joints
    are base forward then torso + arm 1-7, priced by its spec; a wrong-length joint_cost names the field."""
    sim = KinematicSim(tiago_world)
    names = [sim.names[g] for g in sim.gripper_geoms]
    assert names == [COMPLEMENT_PREFIX + g for g in tiago.GRIPPER.geoms] and sim.gripper_kind == "fixed_hand"
    pos = sim.model.geom_pos[sim.finger_geoms].copy()
    sim.set_gripper(False)
    np.testing.assert_array_equal(sim.model.geom_pos[sim.finger_geoms], pos)
    active, cost = task_joints(sim)
    assert [tiago_world.complement.joint_names[i] for i in active] == list(tiago.REACH_JOINTS)
    np.testing.assert_array_equal(cost, [tiago.TASK_JOINT_COST[j] for j in ("base_x", *tiago.REACH_JOINTS)])
    with pytest.raises(ValueError, match="execution.joint_cost"):
        task_joints(sim, (1.0,) * 6)


def _tiago_reaching(sim: KinematicSim, world) -> np.ndarray:
    """TIAGo at its summon pose, torso 0.25 m, the arm reaching out in front (free air: no contact)."""
    q = world.q_complement.astype(np.float64).copy()
    q[sim.arm_idx[0]] = 0.25
    q[list(sim.arm_idx[1:])] = [1.2, 0.3, -1.0, 1.4, 0.5, -0.6, 0.2]
    sim.set_q(q)
    assert sim.contacts() == []
    return q


def test_a_tiago_execution_runs_every_stage_to_the_grasp_check(tiago_world):
    """End to end with TIAGo (and the JACO2 on the wheelchair): drive (its own footprint's map),
    reach (no lift: the arm raises q_pre to the travel height), approach, then the grasp rule:
    a q* in free air holds nothing, so the trial stops at "grasp" with the nearest part named,
    every stage before it collision-free; the world itself is untouched."""
    sim = KinematicSim(tiago_world)
    q = _tiago_reaching(sim, tiago_world)
    a = sim.T_world_grasp()[:3, 0]
    r = execute(tiago_world, q[list(sim.world.complement.base_idx)], tiago_world.q_complement, q, a, sim=sim)
    assert r.stage == "grasp" and "nothing between the fingers" in r.reason, r
    assert r.approach_collision_free and r.standoff == pytest.approx(0.10, abs=1e-3) and r.drive_kind == "path"
    assert r.grasp_distance > ExecutionConfig().contact_tol and r.steps > 0
    np.testing.assert_array_equal(tiago_world.data.qpos[tiago_world.complement_qpos_adr], tiago_world.q_complement)


def test_tiago_unfolds_through_its_via_where_the_direct_move_hits_the_table(tiago_world):
    """stir_pot seed 0's Phase-2 stance (base at (-0.953, -0.010), heading 1.601 rad, the table's
    edge beside the tucked arm) and its pre-grasp over the table top: the joint-space line from
    the tuck straight to q_pre (or to q_pre raised to the travel height) dips the arm into the
    table top; the reach takes the via prefix
    (torso up, arm swung out, upper arm raised) instead, and every step of that path is clear."""
    sim = KinematicSim(tiago_world)
    cfg = ExecutionConfig()
    q_stow = tiago_world.q_complement.astype(np.float64).copy()
    q_stow[list(sim.world.complement.base_idx)] = [-0.9529655, -0.01049031, 1.60124803]
    q_pre = q_stow.copy()
    q_pre[list(sim.arm_idx)] = [0.21, 0.83, 0.24, 1.02, 1.01, -1.93, 1.40, 1.85]
    for q in (q_stow, q_pre):
        sim.set_q(q)
        assert sim.contacts() == []
        assert sim.T_world_grasp()[2, 3] > tiago_world.T_world_table[2, 3]
    sim.set_q(q_stow)
    direct_ok, _, contact = _follow(sim, _interpolate(sim, q_stow, q_pre, cfg))
    assert not direct_ok and "table/top" in contact
    sim.set_q(q_pre)  # q_pre raised to the travel height, as the executor does
    raise_by = tiago_world.T_world_table[2, 3] + cfg.travel_clearance - sim.T_world_grasp()[2, 3]
    q_high = offset_pose(sim, q_pre, (0.0, 0.0, raise_by), joint_cost=cfg.joint_cost, damping=cfg.damping)
    sim.set_q(q_stow)
    direct_ok, _, _ = _follow(sim, _interpolate(sim, q_stow, q_high, cfg))
    assert not direct_ok
    ok, _, _, k = _unfold(sim, q_stow, q_high, q_pre, tiago.SPEC.reach_via, cfg)
    assert ok and k >= 1
    vias = _via_sequences(sim, q_stow, tiago.SPEC.reach_via)[k]
    knots = [q_stow, *vias, q_high, q_pre]
    path = [q for a, b in zip(knots[:-1], knots[1:]) for q in _interpolate(sim, a, b, cfg)]
    for v, spec in zip(vias, tiago.UNFOLD):  # the path passes through each via, as spec'd
        assert any(np.allclose(q, v, rtol=0, atol=1e-12) for q in path)
        assert all(v[sim.index(j)] == value for j, value in spec.items())
    for q in path:
        sim.set_q(q)
        assert sim.contacts() == []


def test_tiago_tracks_a_task_motion_with_its_arm_and_drives_forward_when_it_must(tiago_world):
    """The resolved rate over TIAGo's task joints: 10 cm up is the arm and torso's (the base,
    cost 10, barely moves); 30 cm straight ahead along the heading needs the base's forward
    motion (its travel recorded) until the hand meets the table, reported as a collision."""
    sim = KinematicSim(tiago_world)
    q = _tiago_reaching(sim, tiago_world)
    T0 = sim.T_world_grasp()
    sim.base_travel = 0.0
    frac, status, _, _ = _track(sim, Translate(np.array([0.0, 0.0, 0.10])), ExecutionConfig())
    assert (frac, status) == (1.0, "done")
    np.testing.assert_allclose(sim.T_world_grasp()[:3, 3] - T0[:3, 3], [0.0, 0.0, 0.10], atol=1e-3)
    np.testing.assert_allclose(sim.T_world_grasp()[:3, :3], T0[:3, :3], atol=1e-3)
    assert sim.base_travel < 0.005
    sim.set_q(q)
    sim.base_travel = 0.0
    th = q[sim.base_yaw]
    frac, status, contact, _ = _track(sim, Translate(0.3 * np.array([np.cos(th), np.sin(th), 0.0])), ExecutionConfig())
    assert sim.base_travel > 0.05  # the arm alone does not reach that far out
    assert status == "done" or (status == "collision" and "table" in contact), (status, contact)


def test_tiago_pregrasp_backs_off_along_the_approach_with_the_orientation_held(tiago_world):
    """Without prismatic motions spanning 3-D, q_pre comes from the resolved rate: the tool frame
    (MuJoCo FK) s back along -a, the same orientation, s = the standoff asked for."""
    sim = KinematicSim(tiago_world)
    q = tiago_world.q_complement.astype(np.float64).copy()
    q[sim.arm_idx[0]] = 0.25
    q[list(sim.arm_idx[1:])] = [1.2, 0.3, -1.0, 1.4, 0.5, -0.6, 0.2]
    sim.set_q(q)
    T_grasp = sim.T_world_grasp()
    a = T_grasp[:3, 0]
    q_pre, s = pregrasp(sim, q, a, 0.05)
    sim.set_q(q_pre)
    T_pre = sim.T_world_grasp()
    assert s == pytest.approx(0.05, abs=5e-4)
    np.testing.assert_allclose(T_pre[:3, 3], T_grasp[:3, 3] - s * a, atol=1e-3)
    np.testing.assert_allclose(T_pre[:3, :3], T_grasp[:3, :3], atol=5e-3)


def test_the_stand_in_refuses_a_complement_without_an_arm_axis(tmp_path, monkeypatch):
    """The OK-Robot base rule is the Stretch's telescope geometry (`RobotSpec.arm_axis`): with
    TIAGo it is a typed error naming the field and the fix, before any trial runs."""
    check_method_robot(METHODS["anygrasp_standin"], stretch3.SPEC)
    check_method_robot(METHODS["join"], tiago.SPEC)
    with pytest.raises(UnsupportedRobotError, match=r"RobotSpec\.arm_axis.*robots\.complement=stretch3"):
        check_method_robot(METHODS["anygrasp_standin"], REGISTRY["tiago"])
    from joinjax.evaluation.methods import MethodConfig

    with pytest.raises(UnsupportedRobotError, match=r"method.grasp='geometric'"):  # either half alone
        check_method_robot(MethodConfig("mixed", base="join", grasp="geometric"), tiago.SPEC)
    monkeypatch.setattr(cli, "get_planner", lambda *a, **kw: pytest.fail("no planner may be built"))
    settings = {**SETTINGS, "robots": {"anchor": "jaco2", "complement": "tiago"},
                "method": {"name": "anygrasp_standin", "base": "comfortable", "grasp": "geometric", "weights": [1.0, 0.0, 0.0]}}  # fmt: skip
    with pytest.raises(cli.EvalConfigError, match="arm_axis"):
        cli.run_trials(settings, [0], tmp_path, echo=lambda s: None)
    with pytest.raises(cli.EvalConfigError, match="robots.complement"):
        cli.run_trials({**settings, "robots": {"complement": "jaco2"}}, [0], tmp_path, echo=lambda s: None)


@pytest.fixture(scope="module")
def jaco2_planner(get_planner):
    """The session's JACO2 + Stretch planner at the session planner's densities (its Phase 2 / 3
    kernels are the complement's: the session's compilation cache serves them)."""
    from joinjax.evaluation.kinematics import RobotKinematics

    planner = get_planner("jaco2", "stretch3")
    return planner, RobotKinematics(planner.complement)


def test_a_jaco2_anchor_trial_runs_end_to_end_and_its_row_records_the_pair(jaco2_planner, join_planner):
    """run_trial with the JACO2 on the wheelchair: the scene is built with it (its arm holds the
    box), the trial is planned and executed, and the row names both robots; a planner of
    another pair is refused (rows of different pairs are never mixed)."""
    from joinjax.evaluation.trial import TrialConfig, run_trial

    planner, kin = jaco2_planner
    trial = TrialConfig("box_lift", 0, METHODS["join"], adjustment=False, anchor="jaco2", complement="stretch3")
    row = run_trial(trial, planner, kin)
    assert (row["anchor"], row["complement"]) == ("jaco2", "stretch3")
    assert row["stage"] in ("", "drive", "reach", "approach", "grasp", "motion"), row  # planned and executed
    assert np.isfinite(row["base_x"]) and np.isfinite(row["grasp_z"])
    with pytest.raises(ValueError, match="robots"):
        run_trial(trial, join_planner, kin)


def test_rows_of_different_pairs_have_different_keys_and_say_their_pair(tmp_path, monkeypatch):
    """The pair is in the trial key: a sweep over pairs writes one row per pair and seed (never
    resumed from another pair's row), each with its `anchor` / `complement` columns."""
    from joinjax.evaluation.results import RowStore, trial_key

    class FakePlanner:
        compile_count = 0

    built = []
    monkeypatch.setattr(cli, "get_planner", lambda cfg, **robots: built.append(robots) or (FakePlanner(), None))
    monkeypatch.setattr("joinjax.evaluation.trial.run_trial", lambda trial, planner, kin=None: {
        "seed": trial.seed, "method": "join", "scene": "box_lift", "success": True, "stage": "", "reason": "",
        "completion": 1.0, "anchor": trial.anchor, "complement": trial.complement})  # fmt: skip
    pairs = [{"anchor": a, "complement": c} for a in ("kinova_gen3", "jaco2") for c in ("stretch3", "tiago")]
    keys = {trial_key({**SETTINGS, "robots": p}, 0) for p in pairs}
    assert len(keys) == 4
    for p in pairs:
        cli.run_trials({**SETTINGS, "robots": p}, [0], tmp_path, echo=lambda s: None)
    rows = RowStore(tmp_path).rows()
    assert len(rows) == 4 and built == pairs
    assert sorted((r["anchor"], r["complement"]) for r in rows) == sorted((p["anchor"], p["complement"]) for p in pairs)
