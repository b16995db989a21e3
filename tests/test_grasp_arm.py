"""Phase 3's arm-collision filter (`joinjax.grasp.arm_clearance`, filter 4) against MuJoCo's own
geoms: a small probe box is put where the arm is; the filter's verdicts are compared with the
exact distance from the probe to the MJCF's lift, arm and wrist geoms
(`joinjax.scene.oracle.point_geom_distance`), which knows nothing of the fitted spheres."""

from __future__ import annotations

from dataclasses import replace

import jax
import mujoco
import numpy as np
import pytest

import joinjax
from joinjax.collision import CollisionWorld
from joinjax.grasp import FILTERS, GraspConfig, GraspPlanner, arm_clearance, pregrasp_q
from joinjax.robots import stretch3
from joinjax.scene.oracle import point_geom_distance

pytestmark = pytest.mark.x64

TARGET = np.array([0.0, -0.6, 0.9])  # base frame (= world: the base pose is the origin)
PROBE = 0.004  # half size of the probe box (m)
#: how far the fitted spheres may stick out of the geoms they cover (m); measured below
SPHERE_SLACK = 0.02
#: the geoms filter 4 reads off the Stretch's spec (tests/reference checks them against the MJCF's tree)
ARM_GEOMS = stretch3.SPEC.geoms("grasp_arm")
FAR = CollisionWorld.build([(np.array([5.0, 5.0, 0.3]), np.eye(3), np.full(3, 0.1), "environment")])
#: m: the pre-grasp standoff of `test_a_neighbour_the_pregrasp_meets_removes_the_grasp` (beyond the default's)
STANDOFF_ON = 0.06


@pytest.fixture(scope="module")
def robot():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def planner(robot):
    return GraspPlanner(robot, GraspConfig(point_bucket=64, n_directions=16))


@pytest.fixture(scope="module")
def pregrasps(planner):
    """``q_star_base[K, nq] -> (pre-grasps at the planner's standoff, at STANDOFF_ON)``:
    `joinjax.grasp.pregrasp_q` of every candidate, both standoffs in one compiled kernel."""
    cfgs = (planner.cfg, replace(planner.cfg, arm_check_standoff=STANDOFF_ON))
    kernel = jax.jit(lambda q_b: tuple(jax.vmap(lambda q, cfg=cfg: pregrasp_q(planner.model, cfg, q))(q_b) for cfg in cfgs))
    return lambda q_b: tuple(map(np.asarray, kernel(jax.numpy.asarray(q_b))))


def _probe(p) -> CollisionWorld:
    return CollisionWorld.build([(np.asarray(p, float), np.eye(3), np.full(3, PROBE), "object")])


def solve(planner, world, obstacles=FAR):
    problem = planner.make_problem(TARGET, (0.0, 0.0, 1.0), None, np.zeros((0, 3)), motion_type="linear",
                                   obstacles=obstacles, world=world)  # fmt: skip
    return jax.device_get(planner.solve(problem))


def exact_arm_distance(robot, q, p, lifts, also=()) -> float:
    """min over ``lifts`` (and the configurations ``also``) and the MJCF's ARM_GEOMS of the
    signed distance from point ``p`` (MuJoCo FK)."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    lift = robot.joint_index("joint_lift")
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in ARM_GEOMS]
    best = np.inf
    configs = []
    for dz in lifts:
        qk = np.array(q, np.float64)
        qk[lift] = min(qk[lift] + dz, robot.upper[lift])
        configs.append(qk)
    for qk in [*configs, *(np.asarray(x, np.float64) for x in also)]:
        d.qpos[:] = qk
        mujoco.mj_kinematics(m, d)
        best = min(best, *(point_geom_distance(m, d, g, p) for g in ids))
    return best


def test_nothing_near_the_arm_removes_nothing(planner):
    res = solve(planner, FAR)
    assert res.counts()["arm_collision"] == 0
    # checked where filters 1-3 pass (NaN where one of them removed the candidate)
    checked = ~np.isin(np.asarray(res.removed_by), (1, 2, 3))
    assert checked.sum() > 5 and np.array_equal(np.isnan(np.asarray(res.arm_clearance)), ~checked)
    assert np.all(np.asarray(res.arm_clearance)[checked] > 1.0)


def test_a_probe_at_the_wrist_removes_that_grasp_and_agrees_with_the_geoms(planner, robot, pregrasps):
    free = solve(planner, FAR)
    ok = np.flatnonzero(np.asarray(free.removed_by) == 0)
    assert len(ok) > 5
    k = int(ok[0])
    m = robot.mj_model
    data = mujoco.MjData(m)
    data.qpos[:] = np.asarray(free.q_star[k], np.float64)
    mujoco.mj_kinematics(m, data)
    p = data.geom_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "col_wrist_pitch")].copy()
    res = solve(planner, _probe(p))
    removed = np.asarray(res.removed_by)
    assert removed[k] == FILTERS.index("arm_collision")
    # every candidate that passed the earlier filters: the exact distance from the probe to the
    # arm's geoms decides, up to the spheres' slack
    earlier = np.asarray(res.collision) | ~np.asarray(res.ik_converged) | (removed == FILTERS.index("base_collision"))
    lifts = planner.cfg.arm_check_lifts
    q_pre = pregrasp_world(pregrasps, res)  # checked against MuJoCo's FK below
    exact = np.array([exact_arm_distance(robot, res.q_star[i], p, lifts, [q_pre[i]]) - PROBE for i in range(len(removed))])
    hit = removed == FILTERS.index("arm_collision")
    assert np.all(hit[~earlier & (exact < -1e-3)])  # the probe inside a geom: always removed
    assert not np.any(hit[~earlier & (exact > SPHERE_SLACK)])  # clear by more than the slack: never
    assert hit.sum() >= 1 and (~earlier & ~hit).sum() >= 1
    # outside the geoms the spheres (which enclose them) and the probe box (which encloses a ball
    # of radius PROBE) can only make the filter's clearance smaller, by at most the slack
    c, e = np.asarray(res.arm_clearance)[~earlier], exact[~earlier]
    out = e > 0
    assert out.sum() > 5
    assert np.all(c[out] <= e[out] + 1e-6) and np.all(c[out] >= e[out] - SPHERE_SLACK - PROBE)


def pregrasp_world(pregrasps, res) -> np.ndarray:
    """[K, nq] the planner's pre-grasp (`joinjax.grasp.pregrasp_q`) of every candidate, in the
    world (the base pose of these problems is the origin, so base frame = world)."""
    return pregrasps(res.q_star_base)[0]


def _grasp_frame(robot, q):
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(q, np.float64)
    mujoco.mj_kinematics(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, stretch3.TOOL_FRAME)
    return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()


def test_the_pregrasp_is_the_grasp_frame_moved_back_along_its_approach(planner, robot, pregrasps):
    """MuJoCo's FK at the planner's pre-grasp: the grasp frame ``arm_check_standoff`` back along
    its own x axis (the approach), the orientation unchanged."""
    free = solve(planner, FAR)
    ok = np.flatnonzero(np.asarray(free.removed_by) == 0)
    s = planner.cfg.arm_check_standoff
    assert s == 0.02 and len(ok) > 5
    q_pre = pregrasp_world(pregrasps, free)
    for k in ok:
        p0, R0 = _grasp_frame(robot, free.q_star[k])
        p1, R1 = _grasp_frame(robot, q_pre[k])
        np.testing.assert_allclose(p1, p0 - s * R0[:, 0], atol=2e-4)
        np.testing.assert_allclose(R1, R0, atol=1e-3)


def test_a_neighbour_the_pregrasp_meets_removes_the_grasp(planner, robot, pregrasps):
    """A probe behind the wrist along the approach, outside every arm geom at q* and on the
    lift's way down by more than the spheres' slack, inside one at the pre-grasp: kept with
    ``arm_check_standoff`` = 0, removed with it on (6 cm here: the default 2 cm is within the
    fitted spheres' slack of q*, so no probe tells the two apart there)."""
    on, off = (replace(planner.cfg, arm_check_standoff=s) for s in (STANDOFF_ON, 0.0))
    # filter 4 with the standoff off and on, in one compiled kernel
    both = jax.jit(lambda problem, q: {cfg.arm_check_standoff: arm_clearance(planner.model, cfg, problem, q) for cfg in (on, off)})
    free = solve(planner, FAR)
    lifts = planner.cfg.arm_check_lifts
    q_pre = pregrasps(free.q_star_base)[1]  # at STANDOFF_ON
    m = robot.mj_model
    data = mujoco.MjData(m)
    tried = 0
    for k in np.flatnonzero(np.asarray(free.removed_by) == 0)[:8]:
        _, R0 = _grasp_frame(robot, free.q_star[k])
        data.qpos[:] = q_pre[k]
        mujoco.mj_kinematics(m, data)
        for geom in ("col_wrist_pitch", "col_wrist_yaw", "col_wrist_roll"):
            c = data.geom_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, geom)].copy()
            for t in np.linspace(0.0, 0.08, 33):
                p = c - t * R0[:, 0]
                if exact_arm_distance(robot, q_pre[k], p, (0.0,)) < -2 * PROBE and \
                        exact_arm_distance(robot, free.q_star[k], p, lifts) > SPHERE_SLACK + PROBE:  # fmt: skip
                    tried += 1
                    problem = planner.make_problem(TARGET, (0.0, 0.0, 1.0), None, np.zeros((0, 3)), motion_type="linear",
                                                   obstacles=FAR, world=_probe(p))  # fmt: skip
                    q = jax.numpy.asarray(free.q_star_base[k])
                    clearance = both(problem, q)
                    if float(clearance[0.0]) > planner.cfg.arm_margin:  # the spheres at q* clear it too
                        assert float(clearance[STANDOFF_ON]) <= planner.cfg.arm_margin
                        return
                    break
    pytest.fail(f"no point behind the wrist that only the pre-grasp meets ({tried} tried)")


def _probe_above_the_arm(planner, robot):
    """(the result with no obstacle near, a candidate it keeps, a point 0.15 m above that
    candidate's telescoping arm at q*, by MuJoCo's FK of the MJCF)."""
    free = solve(planner, FAR)
    k = int(np.flatnonzero(np.asarray(free.removed_by) == 0)[0])
    m = robot.mj_model
    data = mujoco.MjData(m)
    data.qpos[:] = np.asarray(free.q_star[k], np.float64)
    mujoco.mj_kinematics(m, data)
    p = data.geom_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "col_arm_l0")] + np.array([0.0, 0.0, 0.15])
    return free, k, p


def test_the_arm_coming_down_from_above_is_checked(planner, robot):
    """A probe 0.15 m above the telescoping arm at q*: clear of q* itself, met when the lift
    comes down from above (``arm_check_lifts`` reaching 0.2 m), so the grasp is removed."""
    assert max(planner.cfg.arm_check_lifts) >= 0.2
    free, k, p = _probe_above_the_arm(planner, robot)
    assert exact_arm_distance(robot, free.q_star[k], p, (0.0,)) > 0.05
    assert exact_arm_distance(robot, free.q_star[k], p, planner.cfg.arm_check_lifts) < 0.0
    res = solve(planner, _probe(p))
    assert np.asarray(res.removed_by)[k] == FILTERS.index("arm_collision")


def test_a_robot_without_a_lift_joint_is_checked_at_q_star_alone(planner, robot):
    """`RobotSpec.lift_joint` None (TIAGo's): filter 4 checks q* only, so the probe above the arm
    that the lift's way down meets is clear; with the Stretch's lift it is not."""
    assert robot.spec.lift_joint == stretch3.LIFT_JOINT and planner.model.lift_idx == robot.joint_index("joint_lift")
    free, k, p = _probe_above_the_arm(planner, robot)
    problem = planner.make_problem(TARGET, (0.0, 0.0, 1.0), None, np.zeros((0, 3)), motion_type="linear",
                                   obstacles=FAR, world=_probe(p))  # fmt: skip
    q = jax.numpy.asarray(free.q_star_base[k])
    # the three filters in one compiled kernel (not op by op): no lift joint, q* alone, the lift raised
    cases = ((replace(planner.model, lift_idx=None), planner.cfg), (planner.model, replace(planner.cfg, arm_check_lifts=(0.0,))),
             (planner.model, planner.cfg))  # fmt: skip
    kernel = jax.jit(lambda problem, q: [arm_clearance(model, cfg, problem, q) for model, cfg in cases])
    no_lift, at_q, raised = map(float, kernel(problem, q))
    assert no_lift == at_q > 0.05 > 0.0 > raised


def test_bad_arm_settings_are_refused():
    with pytest.raises(ValueError, match="arm_check_lifts"):
        GraspConfig(arm_check_lifts=())
    with pytest.raises(ValueError, match="arm_check_lifts"):
        GraspConfig(arm_check_lifts=(0.0, -0.1))
    for bad in (-0.01, 0.5):
        with pytest.raises(ValueError, match="arm_check_standoff"):
            GraspConfig(arm_check_standoff=bad)
