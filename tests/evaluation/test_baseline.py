"""The baseline's geometric grasp sampler on constructed point clouds with known answers."""

import math

import numpy as np
import pytest

from joinjax.evaluation.baseline import SamplerConfig, estimate_normals, proximity_index, sample_grasps


@pytest.fixture(scope="module")
def gripper():
    from joinjax.grasp import GripperModel
    from joinjax.robots import load_robot

    return GripperModel.from_model(load_robot("stretch3").mj_model, 0.10)


def _cylinder(radius, height, centre, n_around=72, n_up=30, arc=(0.0, 2 * math.pi)):
    a = np.linspace(*arc, n_around, endpoint=False)
    z = np.linspace(-height / 2, height / 2, n_up)
    A, Z = np.meshgrid(a, z)
    return np.stack([radius * np.cos(A).ravel(), radius * np.sin(A).ravel(), Z.ravel()], -1) + centre


def test_normals_of_a_plane_face_the_camera():
    g = np.linspace(-0.05, 0.05, 15)
    X, Y = np.meshgrid(g, g)
    pts = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], -1)
    for view, sign in (([0.0, 0.0, 1.0], 1.0), ([0.1, 0.0, -1.0], -1.0)):
        n = estimate_normals(pts, np.array(view), k=8)
        np.testing.assert_allclose(n[:, 2], sign, atol=1e-9)


def test_normals_of_a_cylinder_are_radial():
    c = np.array([0.5, 0.0, 0.8])
    pts = _cylinder(0.03, 0.12, c)
    n = estimate_normals(pts, c, k=10)  # a viewpoint on the axis: normals point inward
    radial = (pts - c) * [1, 1, 0]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.min(np.abs(np.sum(n * radial, axis=1))) > 0.98


def test_best_grasp_of_an_upright_bottle_closes_horizontally_across_it(gripper):
    centre = np.array([0.0, -0.6, 0.85])
    bottle = _cylinder(0.03, 0.16, centre, arc=(-math.pi, 0.0))  # the half the camera sees (y < axis)
    camera = np.array([0.0, -1.2, 1.0])
    cfg = SamplerConfig(n_samples=80, seed=1)
    gs = sample_grasps(bottle, bottle, camera, gripper, cfg)
    assert gs.valid.any()
    k = int(np.argmax(np.where(gs.valid, gs.quality, -1.0)))
    y = gs.R[k][:, 1]
    assert abs(y[2]) < 0.3, "the fingers close horizontally, across the bottle"
    a = gs.R[k][:, 0]
    assert abs(a[2]) < 0.5, "approached from the side the normals face"
    # frames are rotations; a vertical finger axis scores lower than the best horizontal one
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", gs.R, gs.R), np.broadcast_to(np.eye(3), gs.R.shape), atol=1e-9)
    vertical = gs.valid & (np.abs(gs.R[:, 2, 1]) > 0.9)
    if vertical.any():
        assert gs.quality[vertical].max() < gs.quality[k]


def test_an_object_wider_than_the_opening_never_fits(gripper):
    # a 0.20 m cube face-on: nothing fits between fingers 0.10 m apart
    g = np.linspace(-0.1, 0.1, 25)
    Y, Z = np.meshgrid(g, g)
    face = np.stack([np.full(Y.size, 0.5), Y.ravel(), 0.8 + Z.ravel()], -1)
    gs = sample_grasps(face, face, np.array([0.0, 0.0, 0.8]), gripper, SamplerConfig(n_samples=40))
    centre_hits = np.abs(gs.p[:, 1]) < 0.03
    assert not (gs.fits & centre_hits & (np.abs(gs.R[:, 1, 1]) > 0.9)).any()


def test_a_wall_behind_the_grasp_is_a_collision(gripper):
    centre = np.array([0.0, -0.6, 0.85])
    bottle = _cylinder(0.03, 0.16, centre, arc=(-math.pi, 0.0))
    camera = np.array([0.0, -1.2, 1.0])
    free = sample_grasps(bottle, bottle, camera, gripper, SamplerConfig(n_samples=60, seed=2))
    # a wall of points right where the palm must go (in front of the bottle, toward the camera)
    g = np.linspace(-0.15, 0.15, 40)
    X, Z = np.meshgrid(g, g)
    wall = np.stack([X.ravel(), np.full(X.size, -0.66), 0.85 + Z.ravel()], -1)
    blocked = sample_grasps(bottle, np.concatenate([bottle, wall]), camera, gripper, SamplerConfig(n_samples=60, seed=2))
    front = np.abs(free.R[:, 1, 0]) > 0.8  # approaching along +y (from the camera side)
    assert (~free.collision & front).any()
    assert blocked.collision[front].all()


def test_proximity_picks_the_nearest_feasible_candidate():
    cands = np.array([[0.0, 0.0, 0.0], [0.9, 0.0, 1.0], [0.5, 0.5, 0.0], [0.3, 0.0, 2.0]])
    removed = np.array([0, 0, 0, 1])  # the nearest one (0.3) is infeasible
    assert proximity_index(cands, removed, np.array([0.0, 0.05, 0.8])) == 0
    assert proximity_index(cands, removed, np.array([0.6, 0.4, 0.8])) == 2
    with pytest.raises(ValueError):
        proximity_index(cands, np.ones(4), np.zeros(3))
