"""Phase 3 scores (paper eqs. (5)-(8)) against closed forms: directional / combined manipulability,
the runway penalty on hand-made one- and two-joint chains, and their invariants (hypothesis)."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax import scores
from joinjax.grasp import rank_grasp

pytestmark = pytest.mark.x64  # closed-form scores at float64 tolerances

LAMBDA = 1e-3  # scores' default damping


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


# ----------------------------------------------------------------------------- manipulability


def test_directional_manipulability_is_ellipsoid_length():
    # J_p = diag(2, 0.5, 0) R^T: the ellipsoid J J^T has semi-axes 2, 0.5, 0 along R's columns
    R = _rot([1, 2, 3], 0.7)
    J = R @ np.diag([2.0, 0.5, 0.0])
    for k, expected in enumerate([2.0, 0.5, 0.0]):
        assert float(scores.directional_manipulability(jnp.asarray(J), jnp.asarray(R[:, k]))) == pytest.approx(expected, abs=1e-12)
    d = (R[:, 0] + R[:, 1]) / math.sqrt(2)
    assert float(scores.directional_manipulability(jnp.asarray(J), jnp.asarray(d))) == pytest.approx(math.sqrt((4 + 0.25) / 2))


def test_combined_manipulability_uses_linear_rows_for_dv_and_angular_rows_for_dw():
    # a 6 x 2 Jacobian: joint 1 translates along x, joint 2 rotates about z (no linear part)
    J = np.zeros((6, 2))
    J[0, 0] = 0.5
    J[5, 1] = 3.0
    x, z = np.eye(3)[0], np.eye(3)[2]
    w = lambda dv, dw, bv, bw: float(scores.combined_manipulability(jnp.asarray(J), jnp.asarray(dv), jnp.asarray(dw), bv, bw))  # noqa: E731
    assert w(x, z, 1.0, 0.0) == pytest.approx(0.5)
    assert w(x, z, 0.0, 1.0) == pytest.approx(3.0)
    assert w(x, z, 0.3, 0.7) == pytest.approx(0.3 * 0.5 + 0.7 * 3.0)
    assert w(z, x, 1.0, 1.0) == pytest.approx(0.0, abs=1e-12)  # swapped rows would give 3.5


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_manipulability_is_frame_invariant_and_matches_quadratic_form(seed):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(6, 6))
    dv, dw = rng.normal(size=3), rng.normal(size=3)
    dv, dw = dv / np.linalg.norm(dv), dw / np.linalg.norm(dw)
    R = _rot(rng.normal(size=3), rng.uniform(-np.pi, np.pi))
    J_rot = np.concatenate([R @ J[:3], R @ J[3:]])
    w = float(scores.combined_manipulability(jnp.asarray(J), jnp.asarray(dv), jnp.asarray(dw), 0.4, 0.6))
    w_rot = float(scores.combined_manipulability(jnp.asarray(J_rot), jnp.asarray(R @ dv), jnp.asarray(R @ dw), 0.4, 0.6))
    quad = 0.4 * math.sqrt(dv @ J[:3] @ J[:3].T @ dv) + 0.6 * math.sqrt(dw @ J[3:] @ J[3:].T @ dw)
    assert w == pytest.approx(quad, rel=1e-10)
    assert w_rot == pytest.approx(w, rel=1e-10)


# ----------------------------------------------------------------------------- runway


def _sigma(q, J, twist, lower, upper, damping=LAMBDA):
    return float(
        scores.runway_penalty(jnp.asarray(q, float), jnp.asarray(J, float), jnp.asarray(twist, float),
                              jnp.asarray(lower, float), jnp.asarray(upper, float), damping=damping)  # fmt: skip
    )


@pytest.mark.parametrize(
    "q, v, lower, upper",
    [
        (0.2, 0.5, 0.0, 1.1),  # moving up: (1.1 - 0.2) / qdot
        (0.2, -0.5, 0.0, 1.1),  # moving down: (0 - 0.2) / qdot
        (1.05, 1.0, 0.0, 1.1),  # near the upper limit: small sigma
        (0.0, -1.0, 0.0, 1.1),  # at the lower limit, driven into it: sigma = 0
        (0.0, 1.0, 0.0, 1.1),  # at the lower limit, driven away: not binding
    ],
)
def test_runway_one_prismatic_joint_closed_form(q, v, lower, upper):
    # a lift: one prismatic joint along z; task: translate along z at speed v
    j = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    twist = np.array([0.0, 0.0, v, 0.0, 0.0, 0.0])
    qdot = (j @ twist) / (j @ j + LAMBDA**2)  # J^T (J J^T + l^2 I)^-1 xi for a single column
    delta = (upper - q) / qdot if qdot > 0 else (lower - q) / qdot
    assert _sigma([q], j[:, None], twist, [lower], [upper]) == pytest.approx(math.tanh(delta), abs=1e-12)


def test_runway_one_revolute_joint_closed_form_and_unlimited():
    # a hinge about z at the origin, the frame 0.3 m out along x: column [w x r; w] = [0, 0.3, 0, 0, 0, 1]
    j = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 1.0])
    twist = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.8])  # rotate about z at 0.8 rad/s
    qdot = (j @ twist) / (j @ j + LAMBDA**2)
    q, lo, hi = 1.0, -1.75, 4.0
    assert _sigma([q], j[:, None], twist, [lo], [hi]) == pytest.approx(math.tanh((hi - q) / qdot), abs=1e-12)
    assert _sigma([q], j[:, None], twist, [-np.inf], [np.inf]) == 1.0  # no limits: never binds
    assert _sigma([q], j[:, None], np.zeros(6), [lo], [hi]) == 1.0  # no motion: never binds


def _planar_2r(q1, q2, l1, l2):
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


@pytest.mark.parametrize("which", ["joint1_binds", "joint2_binds", "no_limit_binds"])
def test_runway_two_joint_chain_closed_form(which):
    # planar 2R arm (l1 = 0.4, l2 = 0.3), tip velocity v; qdot = J^-1 v with the analytic inverse
    q1, q2, l1, l2 = 0.3, 1.1, 0.4, 0.3
    v = np.array([0.05, 0.1])
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
    det = l1 * l2 * math.sin(q2)
    qdot = np.array([l2 * c12 * v[0] + l2 * s12 * v[1], -(l1 * c1 + l2 * c12) * v[0] - (l1 * s1 + l2 * s12) * v[1]]) / det
    assert np.all(qdot != 0)
    limits = {
        "joint1_binds": ([q1 - 0.05, -3.0], [q1 + 0.05, 3.0]),
        "joint2_binds": ([-3.0, q2 - 0.05], [3.0, q2 + 0.05]),
        "no_limit_binds": ([-np.inf, -np.inf], [np.inf, np.inf]),
    }[which]
    lower, upper = map(np.asarray, limits)
    t = np.where(qdot > 0, (upper - [q1, q2]) / qdot, (lower - [q1, q2]) / qdot)
    expected = 1.0 if which == "no_limit_binds" else math.tanh(float(np.min(t)))
    J = _planar_2r(q1, q2, l1, l2)
    np.testing.assert_allclose(J @ qdot, v, atol=1e-12)  # the closed form is the inverse
    assert _sigma([q1, q2], J, v, lower, upper, damping=0.0) == pytest.approx(expected, abs=1e-10)
    # the default damping (1e-3) moves it by O(lambda^2) only
    assert _sigma([q1, q2], J, v, lower, upper) == pytest.approx(expected, abs=1e-5)
    if which != "no_limit_binds":
        binding = 0 if which == "joint1_binds" else 1
        assert int(np.argmin(t)) == binding


def test_runway_flips_the_choice_near_a_limit():
    # the same Jacobian twice: higher w_cmb at a configuration whose lift is 2 cm below its limit
    J_good = np.zeros((6, 2))
    J_good[2, 0] = 1.0  # lift along z
    J_good[2, 1] = 0.2  # a second joint helping a little
    J_good[4, 1] = 1.0
    J_better = J_good.copy()
    J_better[2, 1] = 0.4  # more z speed per joint speed: larger w_dir
    dv, dw, betas = jnp.asarray([0.0, 0.0, 1.0]), jnp.zeros(3), jnp.asarray([1.0, 0.0])
    lo, hi = jnp.asarray([0.0, -1.0]), jnp.asarray([1.1, 1.0])
    a = rank_grasp(jnp.asarray(J_good), jnp.asarray([0.5, 0.0]), dv, dw, betas, lo, hi)
    b = rank_grasp(jnp.asarray(J_better), jnp.asarray([1.08, 0.0]), dv, dw, betas, lo, hi)
    assert float(b[2]) > float(a[2])  # w_cmb prefers b ...
    assert float(b[4]) < float(a[4])  # ... w_task = w_cmb sigma prefers a (b's lift has 2 cm left)
    assert float(b[3]) < 0.1 < float(a[3])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_runway_in_unit_interval_and_monotone_toward_the_limit(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    J = rng.normal(size=(6, n))
    twist = rng.normal(size=6)
    lower = -rng.uniform(0.1, 2.0, n)
    upper = rng.uniform(0.1, 2.0, n)
    q = rng.uniform(lower, upper)
    s = _sigma(q, J, twist, lower, upper)
    assert 0.0 <= s <= 1.0 and np.isfinite(s)
    # moving q along the task's own joint velocity (toward where it runs out) never increases sigma
    qdot = np.asarray(scores.task_joint_velocity(jnp.asarray(J), jnp.asarray(twist)))
    delta = float(scores.time_to_limit(jnp.asarray(q), jnp.asarray(qdot), jnp.asarray(lower), jnp.asarray(upper)))
    q2 = q + 0.5 * min(delta, 10.0) * qdot
    assert _sigma(q2, J, twist, lower, upper) <= s + 1e-9
    w = rank_grasp(jnp.asarray(J), jnp.asarray(q), jnp.asarray(twist[:3] / np.linalg.norm(twist[:3])),
                   jnp.asarray(twist[3:] / np.linalg.norm(twist[3:])), jnp.asarray([0.5, 0.5]),
                   jnp.asarray(lower), jnp.asarray(upper))  # fmt: skip
    assert float(w[4]) == pytest.approx(float(w[2]) * float(w[3]))
    assert float(w[2]) >= 0.0


# ----------------------------------------------------------------------------- hand-made edge cases


def _three_joint_arm():
    """6 x 3: a lift along z, an arm along the base's -y turned 30 deg about z, a wrist yaw about z
    0.3 m out along the arm (column [w x r; w])."""
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    J = np.zeros((6, 3))
    J[2, 0] = 1.0
    J[:3, 1] = [-s, -c, 0.0]
    J[:, 2] = [0.3 * c, -0.3 * s, 0.0, 0.0, 0.0, 1.0]
    return J


@pytest.mark.x64(False)
def test_runway_of_an_arm_with_fewer_than_six_joints_at_float32():
    # the sweeps run at float32; a linear task (0.6, 0, 0.8) the 3-joint arm can follow only in part.
    # Per-joint speeds: the damped least squares (J^T J + lambda^2 I)^-1 J^T xi from the normal
    # equations in float64 (= J^T (J J^T + lambda^2 I)^-1 xi). The 6 x 6 form inverts a rank-3
    # J J^T + 1e-6 I, which at float32 put the arm's and the wrist's speeds 4 % and 9 % off.
    J = _three_joint_arm()
    xi = np.array([0.6, 0.0, 0.8, 0.0, 0.0, 0.0])
    qdot_ref = np.linalg.solve(J.T @ J + LAMBDA**2 * np.eye(3), J.T @ xi)
    np.testing.assert_allclose(qdot_ref, [0.8, -0.3, 0.143], atol=1e-3)  # lift, arm (retracts), wrist
    qdot = np.asarray(scores.task_joint_velocity(jnp.asarray(J, jnp.float32), jnp.asarray(xi, jnp.float32)))
    assert qdot.dtype == np.float32
    np.testing.assert_allclose(qdot, qdot_ref, rtol=1e-4, atol=1e-6)
    # the arm binds first: (0 - 0.1) / -0.3 = 1/3 s (lift (1.1 - 0.5) / 0.8, wrist (1.1 - 1.0) / 0.143)
    q, lo, hi = np.array([0.5, 0.1, 1.0]), np.array([0.0, 0.0, -1.75]), np.array([1.1, 0.52, 1.1])
    t = np.where(qdot_ref > 0, (hi - q) / qdot_ref, (lo - q) / qdot_ref)
    assert int(np.argmin(t)) == 1
    sigma = scores.runway_penalty(*(jnp.asarray(a, jnp.float32) for a in (q, J, xi, lo, hi)))
    assert float(sigma) == pytest.approx(math.tanh(float(np.min(t))), abs=2e-6)


def test_the_reference_manipulability_takes_the_unit_direction_too():
    # the numpy oracle reads eq. (5) as joinjax does: d of any length is d^, a zero d gives 0
    from joinjax.reference import scores as ref

    J = np.diag([1.0, 2.0, 3.0])
    assert ref.directional_manipulability(J, np.array([0.0, 5.0, 0.0])) == pytest.approx(2.0, abs=1e-12)
    assert ref.directional_manipulability(J, np.array([3.0, 4.0, 0.0])) == pytest.approx(math.sqrt(0.36 + 0.64 * 4), abs=1e-12)
    assert ref.directional_manipulability(J, np.zeros(3)) == 0.0
    rng = np.random.default_rng(3)
    for _ in range(20):
        Jr, d = rng.normal(size=(3, 7)), rng.normal(size=3) * rng.uniform(1e-3, 1e3)
        expected = float(np.linalg.norm(Jr.T @ (d / np.linalg.norm(d))))
        assert ref.directional_manipulability(Jr, d) == pytest.approx(expected, rel=1e-12)


def test_directional_manipulability_of_a_direction_given_at_another_length():
    # eq. (5) is for the unit direction d^: (0, 2, 0) is the direction y, (3, 4, 0) is (0.6, 0.8, 0)
    J = jnp.asarray(np.diag([1.0, 2.0, 3.0]))
    w = lambda d: float(scores.directional_manipulability(J, jnp.asarray(d, float)))  # noqa: E731
    assert w([0.0, 2.0, 0.0]) == pytest.approx(2.0)
    assert w([3.0, 4.0, 0.0]) == pytest.approx(math.sqrt(0.36 * 1 + 0.64 * 4))
    assert w([0.0, 0.0, 1e-3]) == pytest.approx(3.0)
    assert w([0.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)  # no direction: nothing along it
    J6 = np.zeros((6, 2))
    J6[0, 0], J6[5, 1] = 0.5, 3.0
    w_cmb = float(scores.combined_manipulability(jnp.asarray(J6), jnp.asarray([4.0, 0, 0]), jnp.asarray([0, 0, 0.5]), 0.3, 0.7))
    assert w_cmb == pytest.approx(0.3 * 0.5 + 0.7 * 3.0)
    # rank_grasp's runway twist [beta_v d_v; beta_w d_w] uses the same unit directions
    lo, hi = jnp.asarray([-1.0, -1.0]), jnp.asarray([1.0, 1.0])
    args = lambda dv, dw: (jnp.asarray(J6), jnp.asarray([0.2, 0.0]), jnp.asarray(dv), jnp.asarray(dw), jnp.asarray([0.5, 0.5]), lo, hi)  # noqa: E731
    unit = rank_grasp(*args([1.0, 0, 0], [0, 0, 1.0]))
    scaled = rank_grasp(*args([4.0, 0, 0], [0, 0, 0.5]))
    np.testing.assert_allclose([float(v) for v in scaled], [float(v) for v in unit], rtol=1e-12)
    # sigma by hand: qdot ~ (0.5 * 1 / 0.5, 0.5 * 1 / 3) = (1, 1/6): joint 1 has (1 - 0.2) / 1 s left
    assert float(unit[3]) == pytest.approx(math.tanh(0.8), rel=1e-5)


def test_combined_manipulability_with_one_direction_absent():
    # the paper's d_w in S^2 u {0}: a linear task has no rotation axis (and a rotational one no line)
    J = np.zeros((6, 2))
    J[0, 0], J[1, 1], J[5, 1] = 0.5, 0.2, 3.0
    x, z = jnp.asarray([1.0, 0.0, 0.0]), jnp.asarray([0.0, 0.0, 1.0])
    assert float(scores.combined_manipulability(jnp.asarray(J), x, None, 1.0, 0.0)) == pytest.approx(0.5)
    assert float(scores.combined_manipulability(jnp.asarray(J), None, z, 0.0, 1.0)) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="d_angular"):  # a weight on a direction that is not there
        scores.combined_manipulability(jnp.asarray(J), x, None, 0.7, 0.3)


# ----------------------------------------------------------------------------- float32, batches, gradients
def _rank5_jacobian():
    """A 6 x 6 Jacobian of rank 5 (up to its float32 rounding; a review's case) and its damped
    least-squares speeds for xi = e_x, computed in float64 from the float32 entries."""
    rng = np.random.default_rng(2)
    for _ in range(24):
        A, B = np.round(rng.normal(size=(6, 5)), 1), np.round(rng.normal(size=(5, 6)), 1)
    J = (A @ B).astype(np.float32).astype(np.float64)
    xi = np.eye(6)[0]
    qdot = np.linalg.solve(J.T @ J + LAMBDA**2 * np.eye(6), J.T @ xi)
    return J, xi, qdot


@pytest.mark.x64(False)
def test_runway_of_a_singular_jacobian_at_float32_is_the_float64_one():
    # at float32 the normal equations J J^T + 1e-6 I of a rank-deficient J lose the damping below
    # rounding: here they gave NaN speeds, and a NaN speed read as "this joint never moves" gave
    # sigma = 1, the best runway, to a singular candidate (the float64 answer: 0.172)
    J, xi, qdot_ref = _rank5_jacobian()
    np.testing.assert_allclose(qdot_ref, [1.81, 2.42, 0.83, 1.34, -5.76, 2.65], atol=0.01)
    qdot = np.asarray(scores.task_joint_velocity(jnp.asarray(J, jnp.float32), jnp.asarray(xi, jnp.float32)))
    np.testing.assert_allclose(qdot, qdot_ref, rtol=0, atol=2e-3 * np.abs(qdot_ref).max())
    lo, hi = -np.ones(6), np.ones(6)
    sigma = float(scores.runway_penalty(jnp.zeros(6, jnp.float32), jnp.asarray(J, jnp.float32), jnp.asarray(xi, jnp.float32),
                                        jnp.asarray(lo, jnp.float32), jnp.asarray(hi, jnp.float32)))  # fmt: skip
    assert sigma == pytest.approx(math.tanh(1.0 / np.abs(qdot_ref).max()), abs=2e-3)


@pytest.mark.x64(False)
def test_joint_speeds_of_full_rank_jacobians_at_float32():
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(60):
        J = rng.normal(size=(6, 6)).astype(np.float32).astype(np.float64)
        xi = rng.normal(size=6).astype(np.float32).astype(np.float64)
        ref = np.linalg.solve(J.T @ J + LAMBDA**2 * np.eye(6), J.T @ xi)
        got = np.asarray(scores.task_joint_velocity(jnp.asarray(J, jnp.float32), jnp.asarray(xi, jnp.float32)))
        worst = max(worst, float(np.abs(got - ref).max() / np.abs(ref).max()))
    assert worst < 1e-3


def test_a_nan_joint_speed_binds_at_once():
    q, lo, hi = jnp.zeros(3), -jnp.ones(3), jnp.ones(3)
    assert float(scores.time_to_limit(q, jnp.asarray([0.5, jnp.nan, 0.0]), lo, hi)) == 0.0
    assert float(scores.time_to_limit(jnp.asarray([0.0, jnp.nan, 0.0]), jnp.asarray([0.5, 0.0, 0.0]), lo, hi)) == 0.0
    assert float(scores.time_to_limit(q, jnp.asarray([0.5, 0.0, 0.0]), lo, hi)) == pytest.approx(2.0)


def test_phase3_scores_broadcast_over_candidates_like_a_loop():
    rng = np.random.default_rng(5)
    J = rng.normal(size=(4, 6, 7))
    d = rng.normal(size=(4, 6))
    q = rng.uniform(-0.5, 0.5, (4, 7))
    lo, hi = -np.ones(7), np.ones(7)
    w = np.asarray(scores.directional_manipulability(J[:, :3], d[:, :3]))
    qd = np.asarray(scores.task_joint_velocity(J, d))
    s = np.asarray(scores.runway_penalty(q, J, d, lo, hi))
    c = np.asarray(scores.combined_manipulability(J, d[:, :3], d[:, 3:], 0.3, 0.7))
    assert w.shape == s.shape == c.shape == (4,) and qd.shape == (4, 7)
    for i in range(4):
        assert w[i] == pytest.approx(np.linalg.norm(J[i, :3].T @ d[i, :3] / np.linalg.norm(d[i, :3])), rel=1e-12)
        np.testing.assert_allclose(qd[i], J[i].T @ np.linalg.solve(J[i] @ J[i].T + LAMBDA**2 * np.eye(6), d[i]), rtol=1e-7, atol=1e-9)
        assert s[i] == pytest.approx(float(scores.runway_penalty(q[i], J[i], d[i], lo, hi)), abs=1e-12)
        assert c[i] == pytest.approx(float(scores.combined_manipulability(J[i], d[i, :3], d[i, 3:], 0.3, 0.7)), abs=1e-12)


def test_gradients_are_finite_at_a_zero_direction():
    import jax

    g = jax.grad(lambda d: scores.directional_manipulability(jnp.eye(3), d))(jnp.zeros(3))
    assert np.all(np.isfinite(np.asarray(g)))
    assert np.all(np.isfinite(np.asarray(jax.jacobian(scores.unit_direction)(jnp.zeros(3)))))
    assert float(scores.directional_manipulability(jnp.eye(3), jnp.zeros(3))) == 0.0  # exactly, not 1e-15
    assert float(scores.directional_manipulability(jnp.zeros((3, 4)), jnp.ones(3))) == 0.0


def test_rank_grasp_takes_an_absent_direction_as_none():
    J = jnp.asarray(np.random.default_rng(1).normal(size=(6, 6)))
    lo, hi = -jnp.ones(6), jnp.ones(6)
    a = rank_grasp(J, jnp.zeros(6), jnp.asarray([1.0, 0.0, 0.0]), None, jnp.asarray([1.0, 0.0]), lo, hi)
    b = rank_grasp(J, jnp.zeros(6), jnp.asarray([1.0, 0.0, 0.0]), jnp.zeros(3), jnp.asarray([1.0, 0.0]), lo, hi)
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=0)
    assert float(a[1]) == 0.0
