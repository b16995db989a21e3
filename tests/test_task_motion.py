"""The resolved task motion (joinjax.task_motion) against closed forms and scipy's rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from joinjax.task_motion import Circle, Rotate, TaskMotion, Translate, perpendicular_basis


def pose(R=np.eye(3), p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


T0 = pose(Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix(), (0.2, -0.1, 0.9))


def test_quarter_turn_about_z_through_a_point():
    """90 deg about +z through (0.2, 0, 0.9): the grasp centre (0.2, -0.1, 0.9) goes to (0.3, 0, 0.9)."""
    motion = TaskMotion((Rotate([0.0, 0.0, 2.0], math.pi / 2, [0.2, 0.0, 0.9], main=True),))
    M, main = motion.world_motions(4, T0[:3, 3])
    T = M[-1] @ T0
    np.testing.assert_allclose(T[:3, 3], [0.3, 0.0, 0.9], atol=1e-12)
    Rz90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(T[:3, :3], Rz90 @ T0[:3, :3], atol=1e-12)
    # evenly spaced: step k turned (k + 1) * 22.5 deg about the fixed point
    for k in range(4):
        a = (k + 1) * math.pi / 8
        p = np.array([0.2 + 0.1 * math.sin(a), -0.1 * math.cos(a), 0.9])
        np.testing.assert_allclose((M[k] @ T0)[:3, 3], p, atol=1e-12)
    assert main.all()


def test_rotation_about_a_general_axis_matches_scipy():
    axis, angle, point = np.array([0.3, -0.5, 0.8]), 2.3, np.array([0.1, 0.4, -0.2])
    M, _ = TaskMotion((Rotate(axis, angle, point, main=True),)).world_motions(1, T0[:3, 3])
    R = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
    np.testing.assert_allclose(M[0][:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(M[0][:3, 3], point - R @ point, atol=1e-12)


def test_a_translate_moves_by_its_vector_in_equal_steps():
    v = np.array([0.0, 0.05, 0.15])
    M, main = TaskMotion((Translate(v, main=True),)).world_motions(5, T0[:3, 3])
    for k in range(5):
        np.testing.assert_allclose(M[k][:3, :3], np.eye(3), atol=0)
        np.testing.assert_allclose(M[k][:3, 3], (k + 1) / 5 * v, atol=1e-15)
    assert main.all()


def test_a_full_circle_returns_to_the_start_with_the_orientation_held():
    c = Circle([0.0, 0.0, 1.0], radius=0.03, turns=1.0, main=True)
    M, _ = TaskMotion((c,)).world_motions(8, T0[:3, 3])
    np.testing.assert_allclose(M[-1], np.eye(4), atol=1e-12)
    np.testing.assert_allclose(M[:, :3, :3], np.broadcast_to(np.eye(3), (8, 3, 3)), atol=0)
    # the centre is r e1 behind the start; every sample lies on the circle, half way is 2r away
    e1, _ = perpendicular_basis([0.0, 0.0, 1.0])
    centre = T0[:3, 3] - 0.03 * e1
    p = np.einsum("kij,j->ki", M[:, :3, :3], T0[:3, 3]) + M[:, :3, 3]
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), 0.03, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p[3] - T0[:3, 3]), 0.06, atol=1e-12)
    # counter-clockwise about +z: the first quarter turn goes from -e1 (relative) toward +e2
    assert np.cross(p[0] - centre, p[1] - centre)[2] > 0
    assert c.length == pytest.approx(2 * math.pi * 0.03)


def test_three_turns_close_on_themselves_and_half_a_turn_is_a_diameter():
    c = Circle([0.0, 0.0, 1.0], radius=0.03, turns=3.0, main=True)
    np.testing.assert_allclose(c.pose(1.0, T0), T0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c.pose(1 / 6, T0)[:3, 3] - T0[:3, 3]), 0.06, atol=1e-12)
    assert c.length == pytest.approx(3 * 2 * math.pi * 0.03)


def test_rotation_through_the_grasp_centre_pivots_where_the_earlier_segments_left_it():
    """A pour: up 0.05 m, then 120 deg about x through the grasp centre: the centre stays put."""
    prog = TaskMotion((Translate([0.0, 0.0, 0.05]), Rotate([1.0, 0.0, 0.0], math.radians(120), None, main=True)))
    M, main = prog.world_motions(20, T0[:3, 3])
    p_up = T0[:3, 3] + [0.0, 0.0, 0.05]
    n_lift = int((~main).sum())
    assert 1 <= n_lift < 20 and not main[:n_lift].any() and main[n_lift:].all()
    for k in range(n_lift, 20):
        np.testing.assert_allclose((M[k] @ T0)[:3, 3], p_up, atol=1e-12)
    R = Rotation.from_rotvec(math.radians(120) * np.array([1.0, 0.0, 0.0])).as_matrix()
    np.testing.assert_allclose((M[-1] @ T0)[:3, :3], R @ T0[:3, :3], atol=1e-12)
    # a grasp elsewhere pivots about its own centre
    M2, _ = prog.world_motions(20, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(M2[-1][:3, 3], [0.0, 0.0, 0.05], atol=1e-12)


def test_samples_are_spread_by_extent_with_at_least_one_per_segment():
    prog = TaskMotion((Translate([0.0, 0.0, 0.3]), Translate([0.0, 0.1, 0.0]), Translate([0.0, 0.0, 1e-6], main=True)))
    counts = prog.steps_per_segment(11)
    assert counts.tolist() == [7, 3, 1]  # 1 each, then the 8 spare split 0.3 : 0.1 : 0 (6 : 2 : 0)
    assert prog.steps_per_segment(3).tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="n_steps"):
        prog.steps_per_segment(2)
    # the end of every segment is sampled: M at a segment's last sample is its full motion
    M, _ = prog.world_motions(11, T0[:3, 3])
    np.testing.assert_allclose(M[6][:3, 3], [0.0, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(M[9][:3, 3], [0.0, 0.1, 0.3], atol=1e-15)


def test_exactly_one_segment_is_main():
    with pytest.raises(ValueError, match="exactly one"):
        TaskMotion((Translate([0.0, 0.0, 0.1]),))
    with pytest.raises(ValueError, match="exactly one"):
        TaskMotion((Translate([0.0, 0.0, 0.1], main=True), Rotate([0, 0, 1], 1.0, main=True)))
    with pytest.raises(ValueError, match="nonzero"):
        Rotate([0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="grasp centre"):
        Rotate([0.0, 0.0, 1.0], 1.0).motion(0.5, None)


def test_from_annotation_defaults():
    d_lin, d_ang = np.array([0.0, 2.0, 0.0]), np.array([0.0, 0.0, 1.0])
    lin = TaskMotion.from_annotation("linear", d_lin, None)
    assert len(lin.segments) == 1 and isinstance(lin.main_segment, Translate)
    np.testing.assert_allclose(lin.main_segment.vector, [0.0, 0.15, 0.0])
    rot = TaskMotion.from_annotation("rotational", None, d_ang, angle=math.pi)
    assert isinstance(rot.main_segment, Rotate) and rot.main_segment.point is None
    assert rot.main_extent == (pytest.approx(math.pi), "rad")
    for kind, main in (("mixed_linear", Translate), ("balanced", Rotate), ("mixed_rotational", Rotate)):
        both = TaskMotion.from_annotation(kind, d_lin, d_ang, distance=0.1)
        assert [type(s) for s in both.segments] == [Translate, Rotate] and isinstance(both.main_segment, main)
    with pytest.raises(ValueError, match="d_world_angular"):
        TaskMotion.from_annotation("balanced", d_lin, None)
    with pytest.raises(ValueError, match="unknown motion type"):
        TaskMotion.from_annotation("sideways", d_lin, d_ang)


def test_a_rotation_about_a_distant_pivot_weighs_by_its_arc():
    # a door 1 m from its hinge turned 90 degrees: the grasp centre travels pi/2 m, which the
    # sampling and the execution's step count see (through the grasp centre it travels nothing)
    hinge = Rotate([0.0, 0.0, 1.0], math.pi / 2, [1.0, 0.0, 0.9], main=True)
    p = np.array([0.0, 0.0, 0.9])
    assert hinge.path_length(p) == pytest.approx(math.pi / 2)
    assert hinge.path_length(p + [0.0, 0.0, 0.5]) == pytest.approx(math.pi / 2)  # along the axis: the same lever
    assert Rotate([0.0, 0.0, 1.0], math.pi / 2, None).path_length(p) == 0.0
    assert Translate([0.0, 0.0, 0.05]).path_length(p) == pytest.approx(0.05)
    prog = TaskMotion((Translate([0.0, 0.0, 0.05]), hinge))
    # by extent alone (ROTATION_RADIUS = 0.19 m for the rotation): 0.05 vs 0.30 of 30 spare samples
    assert prog.steps_per_segment(32).tolist() == [5, 27]
    # from the grasp centre: the arc is pi/2 m (the lift does not change the lever), 0.05 vs 1.571
    counts = prog.steps_per_segment(32, p)
    assert counts.tolist() == [2, 30]
    M, main = prog.world_motions(32, p)
    assert main.tolist() == [False] * 2 + [True] * 30
    np.testing.assert_allclose(M[-1][:3, :3] @ p + M[-1][:3, 3], [1.0, -1.0, 0.95], atol=1e-12)
