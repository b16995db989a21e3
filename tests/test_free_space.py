"""The floor's free space (`joinjax.free_space`) against closed forms, its connectivity and paths,
and Phase 2's ``drive`` filter that reads it."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from joinjax import free_space as fs
from joinjax.base_pose import NoFeasibleBasePose, footprint_sweep, make_problem
from joinjax.collision import CollisionWorld

I3 = np.eye(3)
#: one robot: a low wide base (rho 0.30 m up to 0.2 m) and a narrow tall mast (rho 0.10 m to 1.3 m)
SWEEP = np.array([[0.30, 0.0, 0.2], [0.10, 0.0, 1.3]])
CFG = fs.FreeSpaceConfig(size=128, resolution=0.05, margin=0.02, padding=0.5)


def box(center, half, group="environment"):
    return (np.asarray(center, float), I3, np.asarray(half, float), group)


def square_distance(p, half):
    """Signed planar distance to the axis-aligned square [-h, h]^2 at the origin (closed form)."""
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def test_clearance_of_one_box_is_the_closed_form_distance_minus_the_sweep_radius():
    world = CollisionWorld.build([box([0, 0, 0.35], [0.5, 0.5, 0.35])])
    p = np.random.default_rng(0).uniform(-1.5, 1.5, (500, 2))
    # the box reaches the floor: every sphere meets it, R = 0.30 + margin
    expected = square_distance(p, np.array([0.5, 0.5])) - (0.30 + 0.02)
    np.testing.assert_allclose(fs.clearance_slack(p, world, SWEEP, 0.02), expected, atol=1e-9)


def test_a_table_top_keeps_only_the_mast_away_and_a_leg_keeps_the_whole_base_away():
    top = box([0, 0, 0.735], [0.6, 0.4, 0.015])  # 0.72 .. 0.75 m: only the mast's heights
    leg = box([0.55, 0.35, 0.36], [0.025, 0.025, 0.36])  # floor .. 0.72 m: the base's too
    p_top = np.array([[0.0, -0.4 - 0.15]])  # 0.15 m off the top's long edge, far from the leg
    p_leg = np.array([[0.55 + 0.025 + 0.15, 0.35]])  # 0.15 m from the leg (and from the top)
    slack_top = fs.clearance_slack(p_top, CollisionWorld.build([top]), SWEEP, 0.02)
    np.testing.assert_allclose(slack_top, 0.15 - 0.12, atol=1e-9)
    slack_leg = fs.clearance_slack(p_leg, CollisionWorld.build([top, leg]), SWEEP, 0.02)
    np.testing.assert_allclose(slack_leg, 0.15 - 0.32, atol=1e-9)
    # an obstacle above every sphere (a shelf at 2 m) is ignored
    shelf = CollisionWorld.build([box([0, 0, 2.0], [1.0, 1.0, 0.01])])
    assert np.all(np.isinf(fs.clearance_slack(p_top, shelf, SWEEP, 0.02)))


def test_capsule_and_rotated_box_distances():
    cap = CollisionWorld.build(capsules=[(np.array([0.0, 0.0, 0.1]), np.array([1.0, 0.0, 0.1]), 0.05, "user")])
    p = np.array([[0.5, 1.0], [2.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(fs.clearance_slack(p, cap, SWEEP, 0.0), np.array([1.0, 1.0, 1.0]) - 0.05 - 0.30)
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    diamond = CollisionWorld.build([(np.array([0, 0, 0.1]), R, np.array([0.5, 0.5, 0.1]), "environment")])
    # the square turned by 45 deg: its corner lies at x = 0.5 sqrt(2) on the x axis
    np.testing.assert_allclose(fs.clearance_slack(np.array([[1.0, 0.0]]), diamond, SWEEP, 0.0), 1.0 - 0.5 * np.sqrt(2) - 0.30)


def room_with_wall(gap: float):
    """A 4 x 4 m room split at x = 0 by a wall with a door of width ``gap`` centred at y = 0."""
    walls = [box([0, 2.05, 1], [2.1, 0.05, 1]), box([0, -2.05, 1], [2.1, 0.05, 1]),
             box([2.05, 0, 1], [0.05, 2.1, 1]), box([-2.05, 0, 1], [0.05, 2.1, 1])]  # fmt: skip
    h = (4.0 - gap) / 4  # two wall pieces from the room's walls to the door
    walls += [box([0, 2.0 - h, 1], [0.05, h, 1]), box([0, -2.0 + h, 1], [0.05, h, 1])]
    return CollisionWorld.build(walls)


def test_the_far_side_of_a_wall_is_undrivable_until_the_door_is_wide_enough():
    start, goal = np.array([-1.2, 0.0]), np.array([1.2, 0.0])
    narrow = fs.build_free_space(room_with_wall(0.5), SWEEP, start, CFG)  # needs 2 x 0.32 m
    wide = fs.build_free_space(room_with_wall(1.2), SWEEP, start, CFG)
    at = lambda free, p: bool(fs.drivable_at(free, jnp.asarray(p, jnp.float32)))  # noqa: E731
    assert at(narrow, start) and not at(narrow, goal)
    assert at(wide, start) and at(wide, goal)
    with pytest.raises(fs.NoDrivePath, match="goal"):
        fs.shortest_path(narrow, start, goal)


def test_shortest_path_goes_through_the_door_and_stays_in_drivable_cells():
    start, goal = np.array([-1.2, 1.2]), np.array([1.2, 1.2])
    free = fs.build_free_space(room_with_wall(1.2), SWEEP, start, CFG)
    waypoints = fs.shortest_path(free, start, goal)
    np.testing.assert_allclose(waypoints[-1], goal)
    legs = np.vstack([start, waypoints])
    for a, b in zip(legs[:-1], legs[1:]):
        for t in np.linspace(0, 1, 50):
            assert bool(fs.drivable_at(free, jnp.asarray(a + t * (b - a)))), (a, b, t)
    # the wall is crossed at the door (|y| < 0.6 - 0.32 at x = 0)
    crossings = [a + (b - a) * (-a[0] / (b[0] - a[0])) for a, b in zip(legs[:-1], legs[1:]) if a[0] < 0 <= b[0]]
    assert len(crossings) == 1 and abs(crossings[0][1]) < 0.3
    length = np.sum(np.linalg.norm(np.diff(legs, axis=0), axis=1))
    assert length < 1.1 * (np.linalg.norm([1.2, 1.2]) * 2)  # shortcuts, not a staircase


def test_drivable_at_matches_the_map_and_is_false_outside_it():
    free = fs.build_free_space(room_with_wall(1.2), SWEEP, [-1.2, 0.0], CFG)
    rng = np.random.default_rng(1)
    ij = rng.integers(0, CFG.size, (300, 2))
    p = free.cell_center(ij[:, 0], ij[:, 1])
    got = np.array([bool(fs.drivable_at(free, jnp.asarray(x))) for x in p])
    np.testing.assert_array_equal(got, np.asarray(free.drivable)[ij[:, 0], ij[:, 1]])
    far = np.asarray(free.origin) - 1.0
    assert not bool(fs.drivable_at(free, jnp.asarray(far)))
    assert bool(fs.drivable_at(fs.unrestricted(), jnp.asarray(far)))


def test_a_start_inside_an_obstacle_drives_nowhere_and_bad_input_is_refused():
    world = CollisionWorld.build([box([0, 0, 0.35], [0.5, 0.5, 0.35])])
    free = fs.build_free_space(world, SWEEP, [0.0, 0.0], CFG)
    assert not np.any(np.asarray(free.drivable))
    with pytest.raises(ValueError, match="finite"):
        fs.build_free_space(world, SWEEP, [np.nan, 0.0], CFG)
    with pytest.raises(ValueError, match="size"):
        fs.FreeSpaceConfig(size=2)


def test_phase2_drive_filter_removes_exactly_the_poses_off_the_start_component(join_planner):
    """On the session planner's Phase 2 (its coarse grid, its compiled program: the world padded
    to its buckets)."""
    stretch, c = join_planner.complement, join_planner.config
    buckets = ((c.n_boxes, c.n_capsules), (c.n_body_boxes, c.n_body_capsules))
    # a table at the origin inside a room whose +x half is walled off from the start (x < 0)
    room = room_with_wall(0.0)
    boxes = [box([0.9, 0, 0.725], [0.3, 0.3, 0.025]), box([0.9, 0, 0.35], [0.05, 0.05, 0.35])]
    world = CollisionWorld.build(boxes).concat(room).padded(16, 4)
    sweep = footprint_sweep(stretch)
    free = fs.build_free_space(world, sweep, [-1.5, 0.0], fs.FreeSpaceConfig(resolution=0.05, size=c.free_space.size))
    p_target, p_anchor = np.array([0.9, 0.0, 0.85]), np.array([1.3, 0.3, 0.85])
    T_a = np.eye(4)
    T_a[:3, 3] = [1.5, 0.5, 0.7]
    planner = join_planner.phase2
    problem = lambda **kw: make_problem(p_target, p_anchor, T_a, world, stretch.home, buckets=buckets, **kw)  # noqa: E731
    off = planner.solve(problem())
    on = planner.solve(problem(free_space=free))
    r_off, r_on = np.asarray(off.removed_by), np.asarray(on.removed_by)
    assert r_off.tolist() == np.where(r_on == 5, 0, r_on).tolist()  # only "drive" verdicts change
    assert np.sum(r_off == 0) > 0 and on.counts()["drive"] == np.sum(r_off == 0)  # all behind the wall
    with pytest.raises(NoFeasibleBasePose, match="drive"):
        planner.plan(problem(free_space=free))


def test_the_memoized_shortest_path_tree_gives_the_fresh_paths_and_follows_the_map():
    """Paths from one start to several goals are those computed with an empty memo; a map with
    the door closed (another drivable array) is never served the open map's tree."""
    start = np.array([-1.2, 1.2])
    goals = [np.array([1.2, 1.2]), np.array([1.2, -1.0]), np.array([-1.0, -1.2])]
    free = fs.build_free_space(room_with_wall(1.2), SWEEP, start, CFG)
    fs._TREES.clear()
    fresh = []
    for g in goals:
        fresh.append(fs.shortest_path(free, start, g))
        fs._TREES.clear()
    fs.shortest_path(free, start, goals[0])
    for g, ref in zip(goals, fresh):
        np.testing.assert_array_equal(fs.shortest_path(free, start, g), ref)
    closed = fs.build_free_space(room_with_wall(0.5), SWEEP, start, CFG)
    with pytest.raises(fs.NoDrivePath, match="goal"):
        fs.shortest_path(closed, start, goals[0])
    # the same cells drivable but one more blocked near the straight line: a different tree
    d = np.array(free.drivable, bool)
    i, j = fs._cell(free, [-1.0, -0.4])
    assert d[i, j]
    d[i - 3 : i + 4, j - 3 : j + 4] = False
    blocked = fs.FreeSpace(d, free.origin, free.resolution)
    fs._TREES.clear()
    ref = fs.shortest_path(blocked, start, goals[2])
    fs.shortest_path(free, start, goals[2])
    np.testing.assert_array_equal(fs.shortest_path(blocked, start, goals[2]), ref)
    assert not np.array_equal(ref, fresh[2]), "the block moves the path"
