"""Rotations and planar poses: joinjax.geometry and the library calls that replaced the hand-written
helpers (issue 14), against references they do not share.

* `so3_log` (jaxlie inside JAX) and the reference's `so3_log` (scipy on the host): exp(log R) = R
  (MuJoCo's own quaternion maths as the check), |log R| <= pi, finite, over batch shapes (vmap and
  jit) and near-singular rotations: angles near pi and tiny angles, float32 and float64;
* quaternion <-> matrix of the scene builder, the chain and the simulator: MuJoCo's
  ``mju_mat2Quat`` / ``mju_quat2Mat`` (wxyz) as the reference; scipy is xyzw unless scalar_first;
* URDF rpy: the explicit product Rz(yaw) Ry(pitch) Rx(roll) written out here;
* `wrap_angle`, `compose_planar`, `invert_planar`: 4x4 products of the planar transforms
  (`T_world_base_from_pose`) and jaxlie's SE2, host (float64 numpy) and JAX (dtype kept, jit).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import jaxlie
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax import geometry
from joinjax.reference.grasp import so3_log as so3_log_reference
from joinjax.robots.chain import quat_to_mat
from joinjax.robots.ik import so3_log
from joinjax.scene import _se3

BATCH_SHAPES = [(), (5,), (2, 3)]


def _mujoco_R(q_wxyz) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q_wxyz, np.float64) / np.linalg.norm(q_wxyz))
    return R.reshape(3, 3)


def _mujoco_exp(w) -> np.ndarray:
    """R = exp([w]x) by MuJoCo (axis-angle to quaternion to matrix)."""
    w = np.asarray(w, np.float64)
    angle = float(np.linalg.norm(w))
    if angle < 1e-300:
        return np.eye(3)
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, w / angle, angle)
    return _mujoco_R(q)


def _rotations(rng, n, kind):
    """n rotation matrices (float64): random, near pi (pi - 1e-7 .. pi), or tiny (1e-9 .. 1e-4 rad)."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    if kind == "random":
        angles = rng.uniform(0.0, np.pi, n)
    elif kind == "near_pi":
        angles = np.pi - 10.0 ** rng.uniform(-12, -3, n)
        angles[0] = np.pi
    else:
        angles = 10.0 ** rng.uniform(-9, -4, n)
        angles[0] = 0.0
    return np.stack([_mujoco_exp(a * k) for a, k in zip(angles, axes)]), angles


# ---------------------------------------------------------------------------- so3_log
@pytest.mark.parametrize("kind", ["random", "near_pi", "tiny"])
@pytest.mark.parametrize("x64", [False, pytest.param(True, marks=pytest.mark.x64)])
def test_so3_log_inverts_exp_near_singular_rotations(kind, x64):
    rng = np.random.default_rng({"random": 0, "near_pi": 1, "tiny": 2}[kind])
    R, angles = _rotations(rng, 64, kind)
    dtype = jnp.float64 if x64 else jnp.float32
    w_dev = jax.jit(jax.vmap(so3_log))(jnp.asarray(R, dtype))
    assert w_dev.dtype == dtype
    w = np.asarray(w_dev, np.float64)
    assert w.dtype == np.float64 and np.all(np.isfinite(w))
    tol = 1e-9 if x64 else 2e-6
    norms = np.linalg.norm(w, axis=1)
    assert np.all(norms <= np.pi + tol)
    np.testing.assert_allclose(norms, angles, atol=tol if kind != "near_pi" or x64 else 1e-3)
    for wk, Rk in zip(w, R):
        np.testing.assert_allclose(_mujoco_exp(wk), Rk, atol=10 * tol)
    # the reference's (scipy, float64) agrees with the same check
    for Rk, ak in zip(R, angles):
        wr = so3_log_reference(Rk)
        np.testing.assert_allclose(_mujoco_exp(wr), Rk, atol=1e-12)
        assert abs(np.linalg.norm(wr) - ak) < 1e-9


def test_so3_log_tiny_angle_is_exact_to_first_order_in_float32():
    """A 1e-6 rad rotation: arccos-based logs lose it entirely in float32 (cos = 1 exactly);
    the rotation vector must still be 1e-6 along the axis (to 1 %)."""
    axis = np.array([0.0, 0.6, 0.8])
    R = _mujoco_exp(1e-6 * axis)
    w = np.asarray(so3_log(jnp.asarray(R, jnp.float32)), np.float64)
    np.testing.assert_allclose(w, 1e-6 * axis, rtol=1e-2, atol=1e-9)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_so3_log_batches_like_one_rotation(shape):
    rng = np.random.default_rng(3)
    n = int(np.prod(shape)) if shape else 1
    R, _ = _rotations(rng, n, "random")
    R = R.reshape(shape + (3, 3))
    f = so3_log
    for _ in shape:
        f = jax.vmap(f)
    w = np.asarray(jax.jit(f)(jnp.asarray(R, jnp.float32)))
    assert w.shape == shape + (3,)
    one = np.stack([np.asarray(so3_log(jnp.asarray(Rk, jnp.float32))) for Rk in R.reshape(-1, 3, 3)])
    np.testing.assert_allclose(w.reshape(-1, 3), one, atol=1e-6)


def test_so3_log_gradient_is_finite_at_identity():
    """The IK refinement differentiates the rotation error: at an exact solution (R = I) too."""
    g = jax.grad(lambda a: jnp.sum(so3_log(jaxlie.SO3.from_z_radians(a).as_matrix()) ** 2))(jnp.float32(0.0))
    assert np.isfinite(float(g))


# ---------------------------------------------------------------------------- quaternions
@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 1e-3))
def test_quaternion_matrix_round_trips_match_mujoco(q):
    q = np.asarray(q) / np.linalg.norm(q)
    np.testing.assert_allclose(quat_to_mat(q), _mujoco_R(q), atol=1e-12)
    R = _mujoco_R(q)
    q_ours = _se3.R_to_quat(R)
    q_mj = np.zeros(4)
    mujoco.mju_mat2Quat(q_mj, R.ravel())
    assert q_ours[0] >= 0.0  # MuJoCo order (w first), canonical sign
    assert min(np.abs(q_ours - q_mj).max(), np.abs(q_ours + q_mj).max()) < 1e-9  # q and -q: one rotation


def test_quaternion_near_pi_and_identity_match_mujoco():
    for angle in (0.0, 1e-9, np.pi - 1e-9, np.pi):
        for axis in np.eye(3).tolist() + [[0.0, 1.0, 1.0]]:
            R = _mujoco_exp(angle * np.asarray(axis) / np.linalg.norm(axis))
            np.testing.assert_allclose(_mujoco_R(_se3.R_to_quat(R)), R, atol=1e-12)


def test_urdf_rpy_is_rz_ry_rx():
    rng = np.random.default_rng(4)
    for r, p, y in rng.uniform(-180, 180, (20, 3)):
        a, b, c = np.radians([r, p, y])
        Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
        Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
        np.testing.assert_allclose(_se3.rpy_deg_to_R([r, p, y]), Rz @ Ry @ Rx, atol=1e-14)
        np.testing.assert_allclose(_se3.rot_z(c), Rz, atol=1e-15)
        np.testing.assert_allclose(_se3.axis_angle_R([0, 0, 2.0], c), Rz, atol=1e-15)


# ---------------------------------------------------------------------------- planar poses
@settings(max_examples=50, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_congruence(a):
    w = float(geometry.wrap_angle(a))
    assert -math.pi <= w < math.pi
    k = (a - w) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-9 * max(1.0, abs(a))


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_wrap_angle_keeps_the_kind_of_its_input(shape):
    a = np.linspace(-20, 20, int(np.prod(shape))).reshape(shape)
    host = geometry.wrap_angle(a)
    assert isinstance(host, (np.ndarray, np.floating)) and np.asarray(host).dtype == np.float64
    traced = jax.jit(geometry.wrap_angle)(jnp.asarray(a, jnp.float32))
    assert isinstance(traced, jax.Array) and traced.dtype == jnp.float32 and traced.shape == shape
    np.testing.assert_allclose(np.asarray(traced), host, atol=1e-5)
    # the exact boundary: pi maps to -pi, -pi stays
    assert float(geometry.wrap_angle(math.pi)) == -math.pi
    assert float(geometry.wrap_angle(-math.pi)) == -math.pi


def _planar_T(x, y, theta) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


pose = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-10, 10))


@settings(max_examples=40, deadline=None)
@given(pose, pose)
def test_compose_planar_is_the_product_of_planar_transforms(a, b):
    T = _planar_T(*a) @ _planar_T(*b)
    c = geometry.compose_planar(a, b)
    assert isinstance(c, np.ndarray) and c.dtype == np.float64
    np.testing.assert_allclose(c[:2], T[:2, 3], atol=1e-9)
    assert c[2] == a[2] + b[2]  # not wrapped
    cw = geometry.compose_planar(a, b, wrap=True)
    np.testing.assert_allclose([math.cos(cw[2]), math.sin(cw[2])], T[:2, 0], atol=1e-9)
    assert -math.pi <= cw[2] < math.pi
    # jaxlie's SE2, an independent implementation (it wraps the heading)
    se2 = jaxlie.SE2.from_xy_theta(*a) @ jaxlie.SE2.from_xy_theta(*b)
    np.testing.assert_allclose(np.asarray(se2.translation()), c[:2], atol=1e-4)
    inv = geometry.compose_planar(a, geometry.invert_planar(a), wrap=True)
    np.testing.assert_allclose(inv, [0.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_compose_planar_batches_and_traces(shape):
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-3, 3, shape + (3,)), rng.uniform(-3, 3, shape + (3,))
    host = geometry.compose_planar(a, b)
    traced = jax.jit(geometry.compose_planar)(jnp.asarray(a, jnp.float32), jnp.asarray(b, jnp.float32))
    assert traced.shape == shape + (3,) and traced.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(traced), host, atol=1e-5)
    one = np.stack([geometry.compose_planar(x, y) for x, y in zip(a.reshape(-1, 3), b.reshape(-1, 3))])
    np.testing.assert_allclose(host.reshape(-1, 3), one, atol=0)
