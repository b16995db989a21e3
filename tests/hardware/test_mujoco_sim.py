"""The MuJoCo adapters: plans executed end to end on a MuJoCo model of the robots.

Plans come from the Stretch model's own FK, executed on a model holding both robots (with name
prefixes, at an offset) and on a scene's World; once the planner lands, the last test plans
scenes and executes them.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from joinjax.hardware import (
    MotionTimeout,
    MujocoAnchor,
    MujocoComplement,
    RobotStateError,
    SafetyError,
    SafetyLimits,
    execute_plan,
)
from joinjax.robots import assets_dir, load_robot

from .plans import Q_START, make_plan

STRETCH_OFFSET = (0.5, -0.2, math.pi / 4)  # the Stretch's body placed at a planar offset in the world


def two_robot_model():
    """A world with the Stretch (prefix ``stretch/``, at `STRETCH_OFFSET`) and the Gen3 (``anchor/``)."""
    robots = assets_dir() / "robots"
    world = mujoco.MjSpec()
    x, y, th = STRETCH_OFFSET
    frame = world.worldbody.add_frame(pos=[x, y, 0.0], quat=[math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)])
    world.attach(mujoco.MjSpec.from_file(str(robots / "stretch3.xml")), prefix="stretch/", frame=frame)
    world.attach(mujoco.MjSpec.from_file(str(robots / "kinova_gen3.xml")), prefix="anchor/",
                 frame=world.worldbody.add_frame(pos=[2.0, 0.0, 0.6]))  # fmt: skip
    model = world.compile()
    return model, mujoco.MjData(model)


def grasp_error(sim: MujocoComplement, plan) -> float:
    return float(np.linalg.norm(sim.site_pose("link_grasp_center")[:3, 3] - plan.T_world_grasp[:3, 3]))


def test_executes_a_plan_to_the_grasp_pose(stretch):
    model, data = two_robot_model()
    sim = MujocoComplement(model, data)
    assert sim.prefix == "stretch/"
    start = Q_START.copy()
    start[:3] = STRETCH_OFFSET  # base joints at 0: the body's own pose
    np.testing.assert_allclose(sim.joint_state(), np.r_[STRETCH_OFFSET, np.zeros(7)], atol=1e-12)
    sim._set(start)
    plan = make_plan(stretch)
    steps = []
    sim.on_step = lambda m, d: steps.append(d.qpos.copy())
    commands = execute_plan(plan, sim, safety=SafetyLimits.for_stretch(), dry_run=False, log=lambda s: None)
    assert grasp_error(sim, plan) < 0.01
    np.testing.assert_allclose(sim.joint_state(), plan.q_grasp, atol=1e-6)
    assert sim.gripper_closed and sim.handed_back
    # simulated time = the commands' nominal durations; every step is within joint limits
    assert 10.0 < sim.sim_time < sum(c.timeout for c in commands)
    qadr = sim._qadr[3:8]
    lo, hi = stretch.lower[3:8], stretch.upper[3:8]
    assert all(np.all((q[qadr] >= lo - 1e-9) & (q[qadr] <= hi + 1e-9)) for q in steps)


def test_the_approach_follows_the_approach_direction(stretch):
    model = mujoco.MjModel.from_xml_path(str(assets_dir() / "robots" / "stretch3.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = Q_START
    sim = MujocoComplement(model, data)
    plan = make_plan(stretch)
    points = []
    commands = execute_plan(plan, sim, safety=SafetyLimits.for_stretch(), dry_run=False, log=lambda s: None,
                            stages=("prepare", "drive", "reach"))  # fmt: skip
    assert {c.stage for c in commands} == {"prepare", "drive", "reach"}
    p_pre = sim.site_pose("link_grasp_center")[:3, 3]
    a = plan.approach_world
    np.testing.assert_allclose(p_pre, plan.T_world_grasp[:3, 3] - 0.10 * a, atol=1e-6)  # 10 cm back along a
    sim.on_step = lambda m, d: points.append(sim.site_pose("link_grasp_center")[:3, 3])
    execute_plan(plan, sim, safety=SafetyLimits.for_stretch(), dry_run=False, log=lambda s: None, stages=("approach",))
    # every point of the approach is within one step (standoff / steps = 2.5 cm) of the line
    d = np.array(points) - plan.T_world_grasp[:3, 3]
    off_line = np.linalg.norm(d - (d @ a)[:, None] * a, axis=1)
    assert off_line.max() < 0.025
    assert grasp_error(sim, plan) < 1e-6


def test_motion_past_its_timeout_stops_part_way():
    model = mujoco.MjModel.from_xml_path(str(assets_dir() / "robots" / "stretch3.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = Q_START
    sim = MujocoComplement(model, data)
    with pytest.raises(MotionTimeout) as info:
        sim.move_arm({"joint_lift": 1.0}, timeout=2.0, velocity={"joint_lift": 0.1})  # 4 s needed
    assert info.value.errors["joint_lift"] == pytest.approx(-0.2)  # stopped at 0.8 m of 1.0 m
    assert sim.stopped and sim.joint_state()[3] == pytest.approx(0.8)
    with pytest.raises(RobotStateError, match="stopped"):
        sim.move_arm({"joint_lift": 0.5}, timeout=10.0)


def test_anchor_reads_the_gen3_joints():
    model, data = two_robot_model()
    anchor = MujocoAnchor(model, data)
    assert anchor.prefix == "anchor/"
    data.qpos[anchor._qadr] = [0.0, 0.3, 3.5, -2.0, 7.0, 1.0, -4.0]
    q = anchor.joint_angles()
    np.testing.assert_allclose(q, [0.0, 0.3, 3.5 - 2 * math.pi, -2.0, 7.0 - 2 * math.pi, 1.0, -4.0 + 2 * math.pi], atol=1e-12)


def test_ambiguous_prefix_is_an_error():
    robots = assets_dir() / "robots"
    world = mujoco.MjSpec()
    for prefix in ("a/", "b/"):
        world.attach(mujoco.MjSpec.from_file(str(robots / "stretch3.xml")), prefix=prefix, frame=world.worldbody.add_frame())
    model = world.compile()
    with pytest.raises(RobotStateError, match="pass prefix="):
        MujocoComplement(model, mujoco.MjData(model))
    assert MujocoComplement(model, mujoco.MjData(model), prefix="b/").prefix == "b/"


def stretch_sim() -> MujocoComplement:
    model = mujoco.MjModel.from_xml_path(str(assets_dir() / "robots" / "stretch3.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = Q_START
    return MujocoComplement(model, data)


@pytest.mark.parametrize("joints", [{"joint_lift": "0.5"}, {"joint_lift": True}, ["0.3", "0.1", "0", "0", "0"]])
def test_arm_targets_that_are_not_numbers_are_refused_in_simulation(joints):
    # review s18 A1: arm_targets parsed text and booleans before the safety check saw them
    sim = stretch_sim()
    with pytest.raises(SafetyError, match="joint_lift target .* is not a number"):
        sim.move_arm(joints, timeout=10.0)
    np.testing.assert_array_equal(sim.joint_state(), Q_START)


@pytest.mark.parametrize(("index", "name"), [(2, "base_yaw"), (3, "joint_lift")])
def test_a_nan_simulated_state_stops_and_raises_naming_the_joint(index, name):
    # review s18 A2: a NaN state made the interpolation a bare ValueError (math.ceil(nan))
    sim = stretch_sim()
    sim.data.qpos[sim._qadr[index]] = np.nan
    with pytest.raises(RobotStateError, match=rf"move_arm \(joint_lift\): the simulated {name} qpos is not finite"):
        sim.move_arm({"joint_lift": 0.5}, timeout=10.0)
    assert sim.stopped
    sim.resume()
    with pytest.raises(RobotStateError, match=f"move_base_to: the simulated {name} qpos is not finite"):
        sim.move_base_to((0.5, 0.0, 0.0), timeout=10.0)


# --------------------------------------------------------------------------- scene (+ planner)
@pytest.fixture(scope="module")
def box_lift():
    from joinjax.scene import build_world

    return build_world("box_lift", seed=0)


@pytest.mark.x64  # FK of the wrapped and the scene's angles compared at float64 tolerance
def test_executes_in_a_scene_world_and_sees_through_its_camera(stretch, box_lift):
    world = box_lift
    sim, anchor = MujocoComplement.from_world(world), MujocoAnchor.from_world(world)
    assert (sim.prefix, anchor.prefix) == ("complement/", "anchor/")
    np.testing.assert_allclose(sim.joint_state(), world.q_complement, atol=1e-12)
    q_a = anchor.joint_angles()  # wrapped into the Gen3 ranges, the same arm pose as the scene's
    for frame in ("tcp", "flange"):
        np.testing.assert_allclose(np.asarray(world.anchor.fk(q_a, frame)[0]),
                                   np.asarray(world.anchor.fk(world.q_anchor, frame)[0]), atol=1e-9)  # fmt: skip
    # a grasp configuration 0.4 m ahead of the summon pose (no planner needed to test execution)
    q = world.q_complement.copy()
    q[0] += 0.4 * math.cos(q[2])
    q[1] += 0.4 * math.sin(q[2])
    q[3:8] = [0.8, 0.3, 0.1, -0.3, 0.2]
    plan = make_plan(stretch, q)
    x, y = q[:2]
    safety = SafetyLimits.for_stretch(workspace=(x - 2.0, y - 2.0, x + 2.0, y + 2.0))
    execute_plan(plan, sim, safety=safety, dry_run=False, log=lambda s: None)
    assert grasp_error(sim, plan) < 0.01
    np.testing.assert_allclose(world.data.qpos[world.complement_qpos_adr], plan.q_grasp, atol=1e-6)
    frame = sim.head_rgbd()  # the scene's ray-cast camera at the executed configuration
    np.testing.assert_allclose(frame.T_world_cam, world.T_world_camera(plan.q_grasp), atol=1e-9)
    assert frame.rgb.shape == (frame.intrinsics.height, frame.intrinsics.width, 3) and np.isfinite(frame.depth).any()


def stowed_close_view(world):
    """The close-range view as the robot takes it: at the Phase-2 base pose with the head aimed as
    in q_view, the arm still as summoned (q_view's arm is reaching for the target and would hide it)."""

    def close_view(q_view):
        q = world.q_complement.copy()
        q[:3], q[8:] = q_view[:3], q_view[8:]
        return world.observe(q)

    return close_view


def test_planned_scene_executes_to_the_grasp(box_lift, join_planner):
    """A scene planned by JoinPlanner (oracle annotator) and executed: the grasp frame ends at the
    plan's T_world_grasp. Skipped (with the planner's reason) when the planner finds no plan: that
    is the planner's tests' business, not the adapter's."""
    from joinjax.errors import JoinError
    from joinjax.scene import OracleAnnotator

    world = box_lift
    world.set_state(world.data)  # back at the summon configuration
    try:
        plan = join_planner.plan(world.observe(), obstacles=world.collision_world(include_target=True),
                                  close_view=stowed_close_view(world), annotator=OracleAnnotator(world))  # fmt: skip
    except JoinError as exc:
        pytest.skip(f"JoinPlanner cannot plan {world.name!r} at present ({type(exc).__name__}: {str(exc)[:200]})")
    sim = MujocoComplement.from_world(world)
    fx, fy = world.scene.room.floor_size
    safety = SafetyLimits.for_stretch(workspace=(-fx / 2, -fy / 2, fx / 2, fy / 2))
    commands = execute_plan(plan, sim, safety=safety, dry_run=False, log=lambda s: None)
    assert grasp_error(sim, plan) < 0.01
    np.testing.assert_allclose(sim.joint_state(), plan.q_grasp, atol=1e-6)
    assert sim.gripper_closed and sim.handed_back
    assert [c.stage for c in commands][-1] == "handback"
