"""Phase 3 (joinjax.grasp, joinjax.geometry): candidates, gripper collision, IK, ranking.

References independent of the code under test: Pinocchio on the official Stretch 3 URDF (frames,
finger pivots, the Jacobian the scores are computed from), the URDF's collision meshes
(trimesh), exact spherical Delaunay covering radii (scipy), and hand-built point clouds.
"""

from __future__ import annotations

import math
import os

import jax
import jax.numpy as jnp
import numpy as np
import pinocchio as pin
import pytest
import stretch_urdf
import trimesh
from scipy.spatial import ConvexHull

import joinjax
from joinjax import geometry, scores
from joinjax.grasp import (
    FILTERS,
    GraspConfig,
    GraspPlanner,
    NoFeasibleGrasp,
    gripper_collision,
    gripper_collision_counts,
)
from joinjax.robots.stretch3 import ARM_JOINTS, FINGER_PIVOTS
from joinjax.vlm.errors import AnnotationError

pytestmark = pytest.mark.x64  # Pinocchio on the official URDF and closed forms at float64 tolerances

URDF = os.path.join(os.path.dirname(stretch_urdf.__file__), "SE3", "stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf")
ARM_L = ("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0")
TARGET = np.array([0.0, -0.6, 0.9])  # in front of the arm (which extends along the base's -y)
BUCKET = GraspConfig().point_bucket  # the default planner's: every test here shares its one compiled solve


@pytest.fixture(scope="module")
def robot():
    return joinjax.load_robot("stretch3")


@pytest.fixture(scope="module")
def planner(robot):
    """The default `GraspPlanner` (64 x 4 candidates, 4 seeds, a 4096-point bucket)."""
    return GraspPlanner(robot)


@pytest.fixture(scope="module")
def gripper(planner):
    return planner.model.gripper


@pytest.fixture(scope="module")
def fk(robot):
    """``fk(q[..., nq], frame) -> (p, R)`` as numpy: `Robot.fk` compiled once per frame and batch
    shape (not dispatched op by op per call)."""
    kernel = jax.jit(robot.fk, static_argnums=1)
    return lambda q, frame: tuple(map(np.asarray, kernel(jnp.asarray(q), frame)))


@pytest.fixture(scope="module")
def collide(gripper):
    """`gripper_collision` of the module's gripper, ``collide(margin, R_B_grasp, p_B_grasp, points,
    valid)``: one compiled kernel per shape (not op by op per call)."""
    return jax.jit(lambda margin, R, p, points, valid: gripper_collision(gripper, margin, R, p, points, valid))


@pytest.fixture(scope="module")
def pin_fixed():
    model = pin.buildModelFromUrdf(URDF)
    return model, model.createData()


@pytest.fixture(scope="module")
def pin_px():
    """The URDF on a prismatic-x root joint: the virtual base translation along the heading."""
    model = pin.buildModelFromUrdf(URDF, pin.JointModelPX())
    return model, model.createData()


def solve(planner, d_v=(0.0, 0.0, 1.0), d_w=(0.0, 0.0, 1.0), motion_type="balanced", points=np.zeros((0, 3)),
          target=TARGET, **kw):  # fmt: skip
    problem = planner.make_problem(target, d_v, d_w, points, motion_type=motion_type, **kw)
    return problem, jax.device_get(planner.solve(problem))


def feasible(res):
    return np.asarray(res.removed_by) == 0


# ----------------------------------------------------------------------------- geometry


def _covering_radius(u):
    """Exact covering radius of unit vectors u: the largest circumradius of the spherical
    Delaunay triangles (the facets of their convex hull)."""
    worst = 0.0
    for s in ConvexHull(u).simplices:
        a, b, c = u[s]
        n = np.cross(b - a, c - a)
        n = n / np.linalg.norm(n) * np.sign(n @ a)
        worst = max(worst, math.acos(np.clip(n @ a, -1.0, 1.0)))
    return worst


def test_fibonacci_sphere_unit_distinct_and_balanced():
    u = np.asarray(geometry.fibonacci_sphere(64))
    assert u.shape == (64, 3)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    d = np.linalg.norm(u[:, None] - u[None], axis=-1) + np.eye(64)
    assert d.min() > 0.3  # well separated
    np.testing.assert_allclose(u.mean(axis=0), 0.0, atol=0.02)  # no hemisphere favoured


@pytest.mark.parametrize("n", [16, 64, 256, 1024])
def test_fibonacci_sphere_covers_the_sphere(n):
    u = np.asarray(geometry.fibonacci_sphere(n))
    bound = geometry.fibonacci_covering_bound(n)
    rho_min = math.acos(1 - 2 / n)  # no n points can do better
    exact = _covering_radius(u)
    assert rho_min <= exact <= bound
    assert bound < 1.45 * rho_min  # the bound is tight, not vacuous
    # and by sampling: no random direction is farther than the bound from its nearest direction
    v = np.random.default_rng(n).normal(size=(20000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    worst = np.arccos(np.clip((v @ u.T).max(axis=1), -1, 1)).max()
    assert worst <= exact + 1e-9
    if n == 64:
        assert exact == pytest.approx(0.3414, abs=1e-3) and bound == pytest.approx(0.3510, abs=1e-3)


def test_covering_test_has_teeth():
    # the same z bands without the golden-angle twist (all points on one meridian) fail the bound
    n = 64
    z = 1 - (2 * np.arange(n) + 1) / n
    bad = np.stack([np.sqrt(1 - z**2), np.zeros(n), z], axis=1)
    v = np.random.default_rng(0).normal(size=(5000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    assert np.arccos(np.clip((v @ bad.T).max(axis=1), -1, 1)).max() > geometry.fibonacci_covering_bound(n)


@pytest.mark.parametrize("batch", [(), (5,), (2, 3)])
def test_rotation_from_approach_roll(batch):
    rng = np.random.default_rng(len(batch))
    a = rng.normal(size=batch + (3,))
    phi = rng.uniform(-np.pi, np.pi, size=batch)
    R = np.asarray(geometry.rotation_from_approach_roll(a, phi))
    R0 = np.asarray(geometry.rotation_from_approach_roll(a, np.zeros(batch)))
    assert R.shape == batch + (3, 3)
    I = np.broadcast_to(np.eye(3), batch + (3, 3))
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, I, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R[..., 0], a / np.linalg.norm(a, axis=-1, keepdims=True), atol=1e-12)
    # phi = 0: finger-plane normal z as far up as possible, closing axis y horizontal
    np.testing.assert_allclose(R0[..., 2, 1], 0.0, atol=1e-12)
    assert np.all(R0[..., 2, 2] > 0)
    # roll = right-handed rotation about the approach axis: R = R0 Rx(phi)
    c, s = np.cos(phi), np.sin(phi)
    Rx = np.zeros(batch + (3, 3))
    Rx[..., 0, 0] = 1
    Rx[..., 1, 1], Rx[..., 1, 2], Rx[..., 2, 1], Rx[..., 2, 2] = c, -s, s, c
    np.testing.assert_allclose(R, R0 @ Rx, atol=1e-12)


def test_rotation_from_approach_roll_fallback_when_parallel_to_reference():
    for a in ([0.0, 0.0, 1.0], [0.0, 0.0, -2.0]):
        R = np.asarray(geometry.rotation_from_approach_roll(jnp.asarray(a), 0.0))
        assert np.all(np.isfinite(R))
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R[:, 2], [1.0, 0.0, 0.0], atol=1e-12)  # the fallback axis, projected


def test_grasp_frame_axes_and_roll_convention(robot):
    """link_grasp_center: x = approach (wrist -> fingertips) = the wrist-roll axis, y = right ->
    left fingertip; and at wrist yaw atan2(a_x, -a_y), pitch asin(a_z), roll phi the grasp frame
    is rotation_from_approach_roll(a, phi) (what the IK seeds rely on)."""
    rng = np.random.default_rng(3)
    lo, hi = robot.lower.copy(), robot.upper.copy()
    lo[:3], hi[:3] = -1.0, 1.0
    frames = ("link_grasp_center", "link_wrist_roll", "link_gripper_fingertip_left", "link_gripper_fingertip_right")
    fk = jax.jit(lambda q: {f: robot.fk(q, f) for f in frames})  # the four frames in one compiled kernel
    q = rng.uniform(lo, hi, size=(16, robot.nq))
    poses = jax.tree.map(np.asarray, fk(q))
    (p, R), (p_roll, R_roll) = poses["link_grasp_center"], poses["link_wrist_roll"]
    p_l, p_r = poses["link_gripper_fingertip_left"][0], poses["link_gripper_fingertip_right"][0]
    np.testing.assert_allclose(R[..., 0], R_roll[..., 2], atol=1e-5)  # roll joint axis: z of link_wrist_roll
    to_gc = (p - p_roll) / np.linalg.norm(p - p_roll, axis=-1, keepdims=True)
    np.testing.assert_allclose(to_gc, R[..., 0], atol=1e-5)
    lr = np.asarray(p_l - p_r)
    assert np.all(np.einsum("ki,ki->k", lr, R[..., 1]) > 0.99 * np.linalg.norm(lr, axis=-1))
    a = np.asarray(geometry.fibonacci_sphere(64))[8:56:3]
    phi = rng.uniform(0, np.pi, size=len(a))
    q = np.tile(np.asarray(robot.home), (len(a), 1))
    q[:, :3] = 0
    q[:, 5], q[:, 6], q[:, 7] = np.arctan2(a[:, 0], -a[:, 1]), np.arcsin(a[:, 2]), phi
    assert q.shape == (16, robot.nq)  # the kernel's batch: no second compilation
    _, R = fk(q)["link_grasp_center"]
    R_expected = np.asarray(geometry.rotation_from_approach_roll(a, phi))
    assert max(np.linalg.norm(pin.log3(Re.T @ Ri)) for Re, Ri in zip(R_expected, np.asarray(R))) < 1e-4


# ----------------------------------------------------------------------------- gripper model


def _pin_frame(model, data, name, q=None):
    q = pin.neutral(model) if q is None else q
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(name)]


def test_finger_pivots_are_the_urdf_finger_joints(pin_fixed):
    model, data = pin_fixed
    T_gc = _pin_frame(model, data, "link_grasp_center")
    for pivot, joint in zip(FINGER_PIVOTS, ("joint_gripper_finger_left", "joint_gripper_finger_right")):
        M = T_gc.inverse() * data.oMi[model.getJointId(joint)]
        np.testing.assert_allclose(M.translation, pivot, atol=1e-6)
        assert abs(abs(M.rotation[2, 2]) - 1.0) < 1e-9  # joint axis (local z) along the grasp frame's z


def _collision_vertices(link):
    import xml.etree.ElementTree as ET

    root = ET.parse(URDF).getroot()
    el = next(e for e in root.findall("link") if e.get("name") == link)
    mesh = el.find("collision").find("geometry").find("mesh").get("filename")
    return np.asarray(trimesh.load(os.path.join(os.path.dirname(URDF), mesh), force="mesh").vertices, float)


def test_open_finger_boxes_enclose_the_urdf_fingers(pin_fixed, gripper):
    """Each finger (finger + fingertip collision meshes of the URDF, turned about its pivot by the
    model's opening angle) lies inside its box; the inner faces cross x = 0 at +-open_width / 2."""
    model, data = pin_fixed
    T_gc = _pin_frame(model, data, "link_grasp_center")
    for f, side in ((1, "left"), (2, "right")):
        pts = []
        for link in (f"link_gripper_finger_{side}", f"link_gripper_fingertip_{side}"):
            M = T_gc.inverse() * data.oMf[model.getFrameId(link)]
            pts.append(_collision_vertices(link) @ M.rotation.T + M.translation)
        pts = np.concatenate(pts)
        pivot = FINGER_PIVOTS[f - 1]
        Rz = np.asarray(geometry.rot_z(gripper.open_angle[f - 1]))
        opened = (pts - pivot) @ Rz.T + pivot
        local = (opened - gripper.center[f]) @ gripper.rot[f]
        assert np.all(np.abs(local) <= gripper.half[f] + 1e-3), side
        n, o = gripper.inner_normal[f - 1], gripper.inner_offset[f - 1]
        assert o / n[1] == pytest.approx((0.05 if side == "left" else -0.05), abs=1e-6)
    assert gripper.open_angle[0] > 0 > gripper.open_angle[1]
    assert 0.2 < gripper.radius < 0.3


def _random_pose(seed):
    rng = np.random.default_rng(seed)
    R = np.asarray(geometry.rotation_from_approach_roll(rng.normal(size=3), rng.uniform(0, 2 * np.pi)))
    return R, rng.normal(size=3)


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_gripper_collision_constructed_points(gripper, collide, seed):
    cases = {  # grasp-frame point -> colliding?
        "inside left finger": (gripper.center[1], True),
        "inside right finger": (gripper.center[2], True),
        "inside palm": (gripper.center[0], True),
        "between fingers, at the grasp centre": ([0.0, 0.0, 0.0], False),
        "between fingers, near the palm": ([-0.11, 0.0, 0.01], False),
        "between fingers, off centre": ([-0.03, 0.035, -0.015], False),
        "beyond the fingertips": ([0.05, 0.0, 0.0], False),
        "above the fingers": ([-0.05, 0.0, 0.06], False),
        "far away": ([1.0, 1.0, 1.0], False),
        "just outside the left finger's outer face": (None, True),
    }
    # 3 mm beyond the outer face of the left finger (inside the 5 mm margin only)
    c, R, h = gripper.center[1], gripper.rot[1], gripper.half[1]
    outward = -gripper.inner_normal[0]
    k = int(np.argmax(np.abs(R.T @ outward)))
    cases["just outside the left finger's outer face"] = (c + R[:, k] * np.sign(R[:, k] @ outward) * (h[k] + 0.003), True)
    R_B_g, p_B_g = (np.eye(3), np.zeros(3)) if seed is None else _random_pose(seed)
    for name, (p_g, expected) in cases.items():
        p_B = R_B_g @ np.asarray(p_g, float) + p_B_g
        n = collide(0.005, jnp.asarray(R_B_g), jnp.asarray(p_B_g), jnp.asarray(p_B[None]), jnp.asarray([True]))
        assert bool(n > 0) == expected, name
    # the margin decides the near-miss; the valid mask removes points
    p_B = R_B_g @ cases["just outside the left finger's outer face"][0] + p_B_g
    args = (jnp.asarray(R_B_g), jnp.asarray(p_B_g), jnp.asarray(p_B[None]))
    assert int(collide(0.0, *args, jnp.asarray([True]))) == 0
    inside = np.stack([R_B_g @ gripper.center[f] + p_B_g for f in range(3)])
    assert int(collide(0.005, jnp.asarray(R_B_g), jnp.asarray(p_B_g), jnp.asarray(inside), jnp.asarray([True, False, True]))) == 2


@pytest.mark.parametrize("k, chunk", [(13, 8), (16, 8), (5, 1), (3, 8)])
def test_chunked_collision_counts_are_the_one_candidate_kernel(gripper, collide, k, chunk):
    """`gripper_collision_counts` (chunks of candidates, padding dropped) gives each candidate the
    count of `gripper_collision` on its own: points scattered over and around the fingers and
    palm of random poses, some invalid, so the counts vary and a wrong row order or a padding
    row left in would show."""
    rng = np.random.default_rng(k)
    poses = [_random_pose(s) for s in range(k)]
    R = np.stack([p[0] for p in poses])
    p = np.stack([p[1] for p in poses])
    near = np.concatenate([R[i] @ (gripper.center[f] + rng.normal(0, 0.02, (40, 3))).T for i in range(k) for f in range(3)], axis=1).T
    points = near + np.repeat(p, 120, axis=0)
    valid = rng.random(len(points)) > 0.2
    args = (jnp.asarray(points), jnp.asarray(valid))
    one = [int(collide(0.005, jnp.asarray(R[i]), jnp.asarray(p[i]), *args)) for i in range(k)]
    counts = np.asarray(gripper_collision_counts(gripper, 0.005, jnp.asarray(R), jnp.asarray(p), *args, chunk=chunk))
    assert counts.shape == (k,) and counts.dtype == np.int32
    np.testing.assert_array_equal(counts, one)
    assert len(set(one)) > 2  # the case discriminates


def test_collision_filter_on_a_table(planner, gripper):
    """An object 4 cm above a table (a 1.5 cm grid of points). Independently of the point test,
    a candidate's boxes dip below the table plane by their lowest corner: every colliding
    candidate must dip below it (within the margin), every one dipping 2 cm or more must collide;
    grasps from below always collide, top-down ones with the fingers closing horizontally never."""
    z_table = TARGET[2] - 0.04
    xs = np.arange(-0.4, 0.4001, 0.015)
    gx, gy = np.meshgrid(xs + TARGET[0], xs + TARGET[1])
    table = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z_table)], axis=1)
    _, res = solve(planner, points=table)
    T = np.asarray(res.T_base_grasp)
    R_box = np.einsum("kij,bjl->kbil", T[:, :3, :3], gripper.rot)  # [K, 3 boxes, 3, 3]
    c_box = np.einsum("kij,bj->kbi", T[:, :3, :3], gripper.center) + T[:, None, :3, 3]
    depth = np.einsum("kbj,bj->kb", np.abs(R_box[:, :, 2, :]), gripper.half)  # half extent along z
    lowest = (c_box[..., 2] - depth).min(axis=1)
    col = np.asarray(res.collision)
    assert 20 < col.sum() < 236
    assert np.all(lowest[col] < z_table + 0.005 * math.sqrt(3) + 1e-9)
    assert np.all(col[lowest < z_table - 0.02])
    a, roll = np.asarray(res.approach), np.asarray(res.roll)
    assert np.all(col[a[:, 2] > 0.5])
    assert not np.any(col[(a[:, 2] < -0.9) & (roll == 0.0)])
    assert np.all(np.asarray(res.removed_by)[col] == FILTERS.index("gripper_collision"))
    assert np.all(np.asarray(res.n_colliding)[~col] == 0)


# ----------------------------------------------------------------------------- IK


def test_ik_survivors_reproduce_the_pose_within_limits(planner, robot, fk):
    base_pose = np.array([1.2, -0.4, 0.7])
    _, res = solve(planner, base_pose=base_pose)
    conv = np.asarray(res.ik_converged)
    assert 60 < conv.sum() < 256  # some reachable, some not (pitch / arm / base limits)
    q_b = np.asarray(res.q_star_base)[conv]
    T = np.asarray(res.T_base_grasp)[conv]
    p, R = (a[conv] for a in fk(res.q_star_base, "link_grasp_center"))  # FK of every candidate, the converged kept
    assert np.max(np.linalg.norm(p - T[:, :3, 3], axis=1)) <= 5e-3
    rot = [np.linalg.norm(pin.log3(Ri.T @ Ti[:3, :3])) for Ri, Ti in zip(R, T)]
    assert max(rot) <= 0.05
    # most are exact (analytic seed); the rest sit on a joint limit within the tolerance
    assert np.mean(np.linalg.norm(p - T[:, :3, 3], axis=1) < 1e-9) > 0.9
    # within joint limits, the virtual base translation within +-0.3 m, base_y / yaw untouched
    arm = [robot.joint_index(j) for j in ARM_JOINTS]
    assert np.all(q_b[:, arm] >= robot.lower[arm] - 1e-12) and np.all(q_b[:, arm] <= robot.upper[arm] + 1e-12)
    assert np.all(np.abs(q_b[:, 0]) <= 0.3 + 1e-12) and np.all(q_b[:, 1:3] == 0.0)
    # the world configuration puts the grasp frame at T_world_base times its base-frame pose
    T_wb = np.asarray(geometry.T_world_base_from_pose(base_pose))
    p_w, R_w = (a[conv] for a in fk(res.q_star, "link_grasp_center"))
    np.testing.assert_allclose(p_w, p @ T_wb[:3, :3].T + T_wb[:3, 3], atol=1e-9)
    np.testing.assert_allclose(R_w, T_wb[:3, :3] @ R, atol=1e-9)
    # the failures are real: their residual errors exceed the tolerances
    bad = ~conv
    assert np.all((np.asarray(res.pos_err)[bad] > 5e-3) | (np.asarray(res.rot_err)[bad] > 0.05))


def test_unreachable_target_raises_with_counts(planner):
    problem = planner.make_problem([0.0, -2.0, 0.9], [0, 0, 1.0], None, np.zeros((0, 3)), motion_type="linear")
    with pytest.raises(NoFeasibleGrasp) as err:
        planner.plan(problem)
    assert err.value.counts == {"feasible": 0, "gripper_collision": 0, "ik": 256, "base_collision": 0,
                                 "arm_collision": 0, "rollout": 0}
    assert "ik: 256" in str(err.value) and "64 approach directions x 4 rolls" in str(err.value)
    res = planner.solve(problem)  # the result itself: nothing feasible, nothing chosen
    assert int(res.feasible_count) == 0 and int(res.best) == 0 and np.all(np.isneginf(np.asarray(res.score)))


# ----------------------------------------------------------------------------- ranking


def _pin_q(model, q_b):
    """Pinocchio q (PX root = the virtual base translation) for our base-frame q."""
    qp = pin.neutral(model)
    qp[model.joints[model.getJointId("root_joint")].idx_q] = q_b[0]
    for name, v in zip(ARM_JOINTS, q_b[3:8]):
        if name == "joint_arm":
            for a in ARM_L:
                qp[model.joints[model.getJointId(a)].idx_q] = v / 4
        else:
            qp[model.joints[model.getJointId(name)].idx_q] = v
    return qp


def _pin_jacobian(model, data, q_b):
    """[6, 6] columns (virtual base x, lift, arm, wrist yaw, pitch, roll), LOCAL_WORLD_ALIGNED at
    link_grasp_center; the arm column is d p / d q_arm = the mean of the four telescoping
    columns (each moves q_arm / 4)."""
    qp = _pin_q(model, q_b)
    J = pin.computeFrameJacobian(model, data, qp, model.getFrameId("link_grasp_center"), pin.LOCAL_WORLD_ALIGNED)
    col = lambda j: J[:, model.joints[model.getJointId(j)].idx_v]  # noqa: E731
    arm = np.mean([col(a) for a in ARM_L], axis=0)
    return np.stack([col("root_joint"), col("joint_lift"), arm, col("joint_wrist_yaw"), col("joint_wrist_pitch"),
                     col("joint_wrist_roll")], axis=1), qp  # fmt: skip


def test_scores_match_pinocchio_jacobian_of_the_urdf(planner, pin_px, robot, fk):
    model, data = pin_px
    d_v = np.array([0.3, -0.8, 0.52])
    d_w = np.array([-0.6, 0.2, 0.77])
    d_v, d_w = d_v / np.linalg.norm(d_v), d_w / np.linalg.norm(d_w)
    problem, res = solve(planner, d_v, d_w, motion_type="mixed_linear", base_pose=np.array([0.5, 2.0, -2.0]))
    bv, bw = scores.MOTION_BETAS["mixed_linear"]
    idx = np.where(feasible(res))[0]
    assert len(idx) > 60
    # the virtual base-x's runway: its free travel (base_runway), here with no obstacle anywhere
    # the whole virtual range; the arm joints' limits
    (v_lo, v_hi), = planner.cfg.virtual_limits
    lower = np.r_[v_lo, [robot.lower[robot.joint_index(j)] for j in ARM_JOINTS]]
    upper = np.r_[v_hi, [robot.upper[robot.joint_index(j)] for j in ARM_JOINTS]]
    p_ours, R_ours = fk(res.q_star_base, "link_grasp_center")
    for k in idx:
        q_b = np.asarray(res.q_star_base[k])
        J, qp = _pin_jacobian(model, data, q_b)
        # the URDF puts the grasp frame where our model does, on the target (IK tolerance)
        T = _pin_frame(model, data, "link_grasp_center", qp)
        np.testing.assert_allclose(T.translation, p_ours[k], atol=1e-5)
        np.testing.assert_allclose(T.rotation, R_ours[k], atol=1e-5)
        assert np.linalg.norm(T.translation - np.asarray(res.T_base_grasp[k, :3, 3])) <= 5e-3
        w_v = math.sqrt(d_v @ J[:3] @ J[:3].T @ d_v)
        w_w = math.sqrt(d_w @ J[3:] @ J[3:].T @ d_w)
        assert float(res.w_dir_v[k]) == pytest.approx(w_v, rel=1e-6)
        assert float(res.w_dir_w[k]) == pytest.approx(w_w, rel=1e-6)
        assert float(res.w_cmb[k]) == pytest.approx(bv * w_v + bw * w_w, rel=1e-6)
        # runway with the same J: damped pseudo-inverse of the task twist, first limit hit
        xi = np.r_[bv * d_v, bw * d_w]
        qdot = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), xi)
        qa = q_b[[0, 3, 4, 5, 6, 7]]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(qdot > 1e-12, (upper - qa) / qdot, np.where(qdot < -1e-12, (lower - qa) / qdot, np.inf))
        assert float(res.sigma[k]) == pytest.approx(math.tanh(max(np.min(t), 0.0)), rel=1e-5, abs=1e-9)
        assert float(res.w_task[k]) == pytest.approx(float(res.w_cmb[k]) * float(res.sigma[k]), rel=1e-12)
    # the choice is the feasible argmax of w_task; among ties (rolls of one direction) the wrist
    # roll nearest mid-range
    w = np.where(feasible(res), np.asarray(res.w_task), -np.inf)
    b = int(res.best)
    assert np.isfinite(w[b]) and w[b] >= w.max() - 1e-6 * max(1.0, w.max())
    ties = w >= w.max() - 1e-6 * max(1.0, w.max())
    roll = np.abs(np.asarray(res.q_star_base)[:, robot.joint_index("joint_wrist_roll")])
    assert roll[b] == roll[ties].min()


def _roll_axes(fk, q):
    """z axes of link_wrist_roll (the wrist-roll joint axis) for q[..., nq]."""
    _, R = fk(q, "link_wrist_roll")
    return R[..., :, 2]


def test_rotational_task_aligns_the_wrist_roll_axis_with_d_w(planner, fk):
    """Rotation about the vertical: the yaw axis is vertical too, so w_dir_w = sqrt(1 + cos^2
    angle(roll axis, z)) grows as the roll axis turns vertical: the chosen grasp comes from
    above. About the base x axis (horizontal) the chosen roll axis points along x."""
    for d_w, min_align in (([0.0, 0.0, 1.0], 0.95), ([1.0, 0.0, 0.0], 0.99)):
        d_w = np.asarray(d_w)
        _, res = solve(planner, None, d_w, motion_type="rotational")
        f = feasible(res)
        align = np.abs(_roll_axes(fk, res.q_star_base) @ d_w)
        b = int(res.best)
        assert align[b] >= min_align
        assert align[b] >= np.quantile(align[f], 0.9)  # among the top tenth of the feasible grasps
        assert float(res.w_dir_w[b]) >= 0.97 * np.max(np.asarray(res.w_dir_w)[f])
    # an unrelated linear task on the same scene does not pick the top-down grasp
    _, res = solve(planner, [0.0, -1.0, 0.0], None, motion_type="linear")
    assert abs(_roll_axes(fk, res.q_star_base)[int(res.best)][2]) < 0.5  # the chosen grasp's roll axis


def test_vertical_lift_task_keeps_lift_travel_in_the_task_direction(planner, robot):
    """Lifting (d_v = +z) is the lift joint alone (qdot = J^+ [z; 0] = 1 m/s of lift), so
    sigma = tanh(1.1 m - lift): the grasp with the lowest lift wins and the high-lift ones near
    the 1.1 m limit lose; lowering (d_v = -z) picks the opposite end."""
    lift = robot.joint_index("joint_lift")
    _, up = solve(planner, [0.0, 0.0, 1.0], None, motion_type="linear")
    _, down = solve(planner, [0.0, 0.0, -1.0], None, motion_type="linear")
    f = feasible(up)
    np.testing.assert_array_equal(f, feasible(down))
    lifts = np.asarray(up.q_star_base)[:, lift]
    assert lifts[f].max() > 1.0  # there are feasible grasps near the lift's upper limit ...
    b_up, b_down = int(up.best), int(down.best)
    assert lifts[b_up] <= lifts[f].min() + 0.02  # ... and lifting picks the most room above
    assert lifts[b_down] >= lifts[f].max() - 0.02  # lowering the most room below
    high = f & (lifts > 1.0)
    assert np.all(np.asarray(up.w_task)[high] < float(up.w_task[b_up]))
    np.testing.assert_allclose(np.asarray(up.sigma)[f], np.tanh(1.1 - lifts[f]), rtol=1e-5)


def test_runway_term_flips_the_choice_near_the_arm_limit(planner, robot):
    """Pushing along the arm (d_v = base -y): the sideways grasps have the most directional
    manipulability (the wrist yaw adds its lever arm) but hold the telescoping arm 9 cm from its
    0.52 m limit; w_task picks a grasp with the arm 0.19 m out instead."""
    arm = robot.joint_index("joint_arm")
    _, res = solve(planner, [0.0, -1.0, 0.0], None, motion_type="linear")
    f = feasible(res)
    k_cmb = int(np.argmax(np.where(f, np.asarray(res.w_cmb), -np.inf)))
    b = int(res.best)
    q = np.asarray(res.q_star_base)
    assert k_cmb != b
    assert float(res.w_cmb[k_cmb]) > float(res.w_cmb[b])
    assert float(res.w_task[b]) > float(res.w_task[k_cmb])
    assert 0.52 - q[k_cmb, arm] < 0.1 and float(res.sigma[k_cmb]) < 0.1
    assert 0.52 - q[b, arm] > 0.3 and float(res.sigma[b]) > 0.3
    np.testing.assert_allclose(np.asarray(res.sigma)[f], np.tanh(0.52 - q[f, arm]), rtol=1e-5)


def test_base_pose_moves_only_the_world_configuration(planner, robot):
    """Phase 3 works in the base frame: the Phase-2 pose changes nothing but q_star's base joints."""
    args = ([0.2, -0.7, 0.3], [0.5, 0.1, 0.8], "balanced")
    _, r0 = solve(planner, *args)
    pose = np.array([-3.0, 1.5, 2.4])
    _, r1 = solve(planner, *args, base_pose=pose)
    for name in ("T_base_grasp", "q_star_base", "w_task", "removed_by", "best"):
        np.testing.assert_array_equal(np.asarray(getattr(r0, name)), np.asarray(getattr(r1, name)), err_msg=name)
    k = int(r1.best)
    expected = np.asarray(geometry.compose_planar(pose, np.asarray(r0.q_star_base[k, :3])))
    np.testing.assert_allclose(np.asarray(r1.q_star[k, :3]), expected, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(r1.q_star[k, 3:]), np.asarray(r0.q_star[k, 3:]))


# ----------------------------------------------------------------------------- planner


def test_default_config_compiles_once_and_is_deterministic(robot):
    # a planner of its own (its own jit cache: the count below is this planner's); the module's
    # planner has the same config, so the program it traces is a persistent-cache hit
    planner = GraspPlanner(robot)  # 64 x 4 candidates, 4 seeds, 4096 points
    rng = np.random.default_rng(0)
    results = []
    for i, mt in enumerate(("linear", "rotational", "balanced")):
        cloud = TARGET + rng.normal(scale=0.3, size=(6000, 3)) * [1, 1, 0.05] - [0, 0, 0.05]
        d = rng.normal(size=3)
        problem = planner.make_problem(TARGET + 0.01 * i, d, -d, cloud, motion_type=mt)
        results.append(jax.device_get(planner.plan(problem)))
    again = jax.device_get(planner.plan(problem))
    assert planner._solve._cache_size() == 1  # tasks, clouds and targets are traced
    for name in ("w_task", "q_star", "best", "removed_by"):
        np.testing.assert_array_equal(np.asarray(getattr(again, name)), np.asarray(getattr(results[-1], name)))
    assert results[0].T_base_grasp.shape == (256, 4, 4) and results[0].q_star.shape == (256, robot.nq)
    assert sum(results[-1].counts().values()) == 256


def test_make_problem_validates_the_task(planner):
    pts = np.zeros((0, 3))
    with pytest.raises(AnnotationError, match="d_angular"):
        planner.make_problem(TARGET, [0, 0, 1.0], [0, 0, 0], pts, motion_type="balanced")
    with pytest.raises(AnnotationError, match="d_linear"):
        planner.make_problem(TARGET, [np.nan, 0, 1.0], [0, 0, 1.0], pts, motion_type="mixed_rotational")
    with pytest.raises(AnnotationError, match="motion_type"):
        planner.make_problem(TARGET, [0, 0, 1.0], None, pts, motion_type="twist")
    # a direction the motion type does not use may be missing or NaN; used ones are normalised
    p = planner.make_problem(TARGET, [0, 0, 3.0], [np.nan] * 3, pts, motion_type="linear")
    np.testing.assert_array_equal(np.asarray(p.d_base_angular), 0.0)
    np.testing.assert_allclose(np.asarray(p.d_base_linear), [0, 0, 1.0])
    # points beyond the gripper's reach are cropped; the rest padded to the bucket
    cloud = np.array([TARGET + [0.1, 0, 0], TARGET + [1.0, 0, 0], [np.nan, 0, 0]])
    p = planner.make_problem(TARGET, [0, 0, 1.0], None, cloud, motion_type="linear")
    assert p.points.shape == (BUCKET, 3) and int(np.sum(np.asarray(p.valid))) == 1


def test_dls_converges_from_every_seed_not_just_the_analytic_one(planner, robot):
    """Seeds 1-3 (wrist yaw off by +-pi/4, +pi/2) reach the same solutions as the analytic seed 0
    within the 12 iterations: the damped least squares does the work, the seed only speeds it."""
    from joinjax.grasp import _ik_one, _seeds, grasp_candidates

    model, cfg = planner.model, planner.cfg
    target = jnp.asarray(TARGET)
    R, a, phi = grasp_candidates(target, cfg)
    q_base = jnp.asarray(robot.home).at[:3].set(0.0)

    def per_candidate(R_k, a_k, phi_k):
        seeds = _seeds(model, cfg, q_base, a_k, phi_k, target)
        q, pos_err, rot_err, _ = jax.vmap(lambda q0: _ik_one(model, cfg, q0, target, R_k))(seeds)
        return q, (pos_err <= cfg.pos_tol) & (rot_err <= cfg.rot_tol), seeds

    q, conv, seeds = map(np.asarray, jax.jit(jax.vmap(per_candidate))(R, a, phi))
    assert conv.shape == (256, 4) and conv[:, 0].sum() > 60
    for s in range(1, 4):
        np.testing.assert_array_equal(conv[:, s], conv[:, 0])
        np.testing.assert_allclose(q[conv[:, 0], s], q[conv[:, 0], 0], atol=1e-3)
    # the seeds really differ (by their wrist yaw)
    yaw = robot.joint_index("joint_wrist_yaw")
    assert np.min(np.abs(seeds[:, 1, yaw] - seeds[:, 0, yaw])[conv[:, 0]]) > 0.1
