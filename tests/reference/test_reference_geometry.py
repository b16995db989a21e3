"""The reference's own geometry (`joinjax.reference.collision`, `joinjax.reference.gripper`) against
closed forms, dense sampling and a second placement of the boxes (Pinocchio body frames + the
MJCF's geom poses), and the facts it shares with the planner by name."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from joinjax.reference.collision import CoalWorld, MjRobot, NumpyWorld
from joinjax.reference.gripper import ReferenceGripper
from joinjax.reference.kinematics import load_stretch
from joinjax.robots import assets_dir, stretch3

MJCF = assets_dir() / "robots" / "stretch3.xml"


@pytest.fixture(scope="module")
def mj_robot():
    return MjRobot(MJCF, stretch3.JOINTS)


def _world(caps=(), boxes=()) -> CoalWorld:
    """A `CoalWorld` of capsules (a, b, r) and boxes (center, R, half)."""
    f = lambda rows, k, shape: np.array([r[k] for r in rows], np.float64).reshape(shape)  # noqa: E731
    nb, nc = len(boxes), len(caps)
    return CoalWorld(NumpyWorld(f(boxes, 0, (nb, 3)), f(boxes, 1, (nb, 3, 3)), f(boxes, 2, (nb, 3)), np.zeros(nb, int),
                                f(caps, 0, (nc, 3)), f(caps, 1, (nc, 3)), f(caps, 2, (nc,)), np.zeros(nc, int)))  # fmt: skip


def _boxes_by_pinocchio(q, names):
    """(center[k, 3], R[k, 3, 3], half[k, 3]) of the MJCF boxes ``names`` at ``q``: Pinocchio's body
    frames composed with the geoms' pos / quat as written in the MJCF (not MuJoCo's kinematics)."""
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    pin_robot = load_stretch()
    out = []
    for n in names:
        g = m.geom(n)
        p_b, R_b = pin_robot.fk(q, pin_robot.frame_id(m.body(int(g.bodyid[0])).name, pin.BODY))
        R_g = np.zeros(9)
        mujoco.mju_quat2Mat(R_g, g.quat)
        out.append((p_b + R_b @ g.pos, R_b @ R_g.reshape(3, 3), g.size.copy()))
    return [np.array(x) for x in zip(*out)]


def _sdf_boxes(x, center, R, half) -> np.ndarray:
    """[..., k] signed distance of points x[..., 3] to each box (exact for a box)."""
    local = np.einsum("kji,...kj->...ki", R, x[..., None, :] - center)
    qd = np.abs(local) - half
    return np.linalg.norm(np.maximum(qd, 0.0), axis=-1) + np.minimum(qd.max(axis=-1), 0.0)


def test_filter_geoms_and_filter_names_are_the_planners(mj_robot):
    """Read off the MJCF's tree, the footprint and arm sets are the planner's name lists (the
    Stretch spec's collision geoms by role, which Phases 2 and 3 read); the filter codes the
    results are compared on are the planner's, name by name."""
    from joinjax import base_pose, grasp
    from joinjax.reference import base_pose as ref_base_pose
    from joinjax.reference import grasp as ref_grasp

    spec = stretch3.SPEC
    assert set(mj_robot.footprint_geoms) == set(spec.geoms("footprint"))
    assert set(mj_robot.arm_geoms) == set(spec.geoms("arm"))
    assert set(mj_robot.grasp_arm_geoms) == set(spec.geoms("grasp_arm"))
    assert ref_base_pose.FILTERS == base_pose.FILTERS and ref_grasp.FILTERS == grasp.FILTERS


@pytest.mark.parametrize("seed", [0, 1])
def test_exact_distances_against_sampling(mj_robot, seed):
    """At a random configuration, the footprint + arm geoms' exact distance to spheres (closed
    form) and capsules (the capsule's axis sampled every 0.1 mm: min_t sdf_box(a + t (b - a)) - r,
    exact up to the sampling) near the robot; the boxes placed by Pinocchio for the comparison."""
    rng = np.random.default_rng(seed)
    pin_robot = load_stretch()
    q = rng.uniform(np.maximum(pin_robot.lower, -1.0), np.minimum(pin_robot.upper, 1.0))
    names = mj_robot.footprint_geoms + mj_robot.arm_geoms
    geoms = mj_robot.geoms(names)
    center, R, half = _boxes_by_pinocchio(q, names)
    lo, hi = center.min(axis=0) - 0.3, center.max(axis=0) + 0.3
    for _ in range(20):
        c, r = rng.uniform(lo, hi), rng.uniform(0.01, 0.1)
        expected = _sdf_boxes(c, center, R, half).min() - r
        assert geoms.distance(q, _world(caps=[(c, c, r)])) == pytest.approx(expected, abs=1e-8)
        a = rng.uniform(lo, hi)
        b = a + rng.normal(size=3) * 0.3
        axis = a + np.linspace(0.0, 1.0, 1 + int(np.linalg.norm(b - a) / 1e-4))[:, None] * (b - a)
        sampled = _sdf_boxes(axis, center, R, half).min() - r
        got = geoms.distance(q, _world(caps=[(a, b, r)]))
        if sampled > 0:
            assert got == pytest.approx(sampled, abs=1e-4)  # the sampling's resolution
        else:
            assert got <= 1e-9  # overlapping: coal's penetration depth, negative


def test_box_distances_agree_with_mujoco_when_apart(mj_robot):
    """Box / box: coal (the reference) and MuJoCo's mj_geomDistance, two implementations, agree
    on separated pairs (MuJoCo is not used for capsules: see `joinjax.reference.collision`)."""
    rng = np.random.default_rng(3)
    q = np.zeros(len(stretch3.JOINTS))
    geoms = mj_robot.geoms(("col_base",))
    spec = mujoco.MjSpec.from_file(str(MJCF))
    for _ in range(30):
        c, half = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 0.6]), rng.uniform(0.02, 0.3, 3)
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        R *= np.linalg.det(R)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, R.ravel())
        spec_k = spec.copy()
        spec_k.worldbody.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=c, quat=quat)
        m = spec_k.compile()
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        expected = mujoco.mj_geomDistance(m, d, m.geom("col_base").id, m.geom("probe").id, 10.0, None)
        got = geoms.distance(q, _world(boxes=[(c, R, half)]))
        if expected > 1e-6:
            assert got == pytest.approx(expected, abs=1e-8)
        else:
            assert got <= 1e-6


def test_reference_gripper_opens_to_the_width_about_the_urdf_joints():
    """The opened fingers' inner faces cross the grasp frame's y axis at +-open_width / 2, each
    finger box turned rigidly about its joint (its distance to the pivot kept), the palm untouched."""
    from joinjax.reference.gripper import _finger_joints, stretch_urdf_path

    closed, opened = ReferenceGripper.build(MJCF, 0.02), ReferenceGripper.build(MJCF, 0.10)
    pivots, axes = _finger_joints(stretch_urdf_path())
    np.testing.assert_allclose(np.abs(axes[:, 2]), 1.0, atol=1e-9)  # about the grasp frame's z
    for g, w in ((closed, 0.02), (opened, 0.10)):
        y = g.inner_offset / g.inner_normal[:, 1]
        np.testing.assert_allclose(y, [w / 2, -w / 2], atol=1e-12)
    for f in (1, 2):
        for g in (closed, opened):
            np.testing.assert_allclose(np.linalg.norm(g.center[f] - pivots[f - 1]),
                                       np.linalg.norm(opened.center[f] - pivots[f - 1]), atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(closed.center[0], opened.center[0], atol=0)
    assert abs(opened.open_angle[0]) > abs(closed.open_angle[0])
    # the point between the fingers at the grasp centre is no collision; one in the palm is
    pts = np.array([[0.0, 0.0, 0.0], opened.center[0], opened.center[1]])
    n, _ = opened.collisions(np.eye(3), np.zeros(3), pts, np.ones(3, bool), 0.005)
    assert n == 2
