"""Phase-2 scores (paper eqs. 1-4) against values computed by hand on constructed geometry."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax import scores

pytestmark = pytest.mark.x64  # closed-form scores at float64 tolerances


def yaw_T(yaw, t=(0.0, 0.0, 0.0)):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


# ---------------------------------------------------------------- S_d
@pytest.mark.parametrize(
    "delta, expected",
    [(0.6, 1.0), (0.8, np.exp(-1.0)), (0.4, np.exp(-1.0)), (1.0, np.exp(-4.0)), (0.0, np.exp(-9.0))],
)
def test_distance_score_is_the_papers_gaussian(delta, expected):
    # base at the origin, target at distance delta along a diagonal; z must not matter
    p_target = np.array([delta / np.sqrt(2), delta / np.sqrt(2), 0.9])
    assert float(scores.distance_score(np.array([0.0, 0.0, 0.0]), p_target)) == pytest.approx(expected, rel=1e-12)


def test_distance_score_parameters():
    assert float(scores.distance_score(np.zeros(3), np.array([0.5, 0, 0]), delta_star=0.5)) == pytest.approx(1.0)
    assert float(scores.distance_score(np.zeros(3), np.array([0.7, 0, 0]), sigma_d=0.1)) == pytest.approx(np.exp(-1.0))


# ---------------------------------------------------------------- S_o,ee
def test_ee_opposition_exactly_opposite_is_one_and_same_side_is_zero():
    p_target = np.array([1.0, 0.0, 0.8])
    p_anchor_ee = np.array([1.3, 0.0, 0.8])  # anchor holds from +x
    assert float(scores.ee_opposition_score(p_target, p_anchor_ee, np.array([0.6, 0.0, 0.5]))) == pytest.approx(1.0)
    assert float(scores.ee_opposition_score(p_target, p_anchor_ee, np.array([1.5, 0.0, 0.9]))) == pytest.approx(0.0)
    # perpendicular: cos = 0 -> 1/2
    assert float(scores.ee_opposition_score(p_target, p_anchor_ee, np.array([1.0, 0.7, 0.8]))) == pytest.approx(0.5)
    # 60 degrees off opposite: 1/2 (1 + cos 60)
    p_ee = p_target + 0.4 * np.array([-np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0])
    assert float(scores.ee_opposition_score(p_target, p_anchor_ee, p_ee)) == pytest.approx(0.75)


def test_ee_opposition_ignores_height():
    p_target = np.array([1.0, 0.0, 0.8])
    a = scores.ee_opposition_score(p_target, np.array([1.3, 0.1, 0.2]), np.array([0.5, -0.2, 1.5]))
    b = scores.ee_opposition_score(p_target, np.array([1.3, 0.1, 0.8]), np.array([0.5, -0.2, 0.8]))
    assert float(a) == pytest.approx(float(b))


def test_ee_opposition_target_at_the_anchor_tool_point_is_neutral():
    p = np.array([1.0, 0.0, 0.8])
    assert float(scores.ee_opposition_score(p, p, np.array([0.5, 0.0, 0.8]))) == pytest.approx(0.5)
    g = jax.grad(lambda x: scores.ee_opposition_score(p, x, jnp.array([0.5, 0.0, 0.8])))(jnp.asarray(p))
    assert np.all(np.isfinite(np.asarray(g)))


# ---------------------------------------------------------------- S_o,base
def test_mirrored_vector_by_hand():
    # anchor at (1, 2) facing +y (yaw 90 deg); target 0.5 ahead and 0.3 to its left
    T = yaw_T(np.pi / 2, (1.0, 2.0, 0.7))
    p_target = np.array([1.0 - 0.3, 2.0 + 0.5, 0.8])  # left of a +y-facing frame is -x
    v = np.asarray(scores.mirrored_anchor_vector(p_target, T))
    # in the anchor frame p* = (0.5, 0.3, 0.1); mirrored (0.5, -0.3, 0.1); back to world axes
    np.testing.assert_allclose(v, [0.3, 0.5, 0.1], atol=1e-12)


def test_base_opposition_exactly_mirrored_is_one():
    T = yaw_T(0.3, (0.2, -0.4, 0.7))
    p_target = np.array([0.9, 0.1, 0.85])
    v = np.asarray(scores.mirrored_anchor_vector(p_target, T))
    p_base = p_target - 0.7 * v  # base placed so that (p* - p_base) is along v~
    assert float(scores.base_opposition_score(p_target, p_base, T)) == pytest.approx(1.0)
    assert float(scores.base_opposition_score(p_target, p_target + 0.7 * v, T)) == pytest.approx(0.0)


def test_base_opposition_target_straight_ahead_of_anchor():
    # a target on the anchor's forward axis mirrors onto itself: the best base is the anchor's own
    # side line, i.e. a base behind the target along the anchor's +x direction
    T = yaw_T(0.0, (0.0, 0.0, 0.7))
    p_target = np.array([0.8, 0.0, 0.8])
    assert float(scores.base_opposition_score(p_target, np.array([0.1, 0.0, 0.0]), T)) == pytest.approx(1.0)
    assert float(scores.base_opposition_score(p_target, np.array([0.8, -0.5, 0.0]), T)) == pytest.approx(0.5)


def test_weighted_sum():
    assert float(scores.base_pose_score(1.0, 0.5, 0.0, jnp.array(scores.DEFAULT_WEIGHTS))) == pytest.approx(0.3 + 0.175)


# ---------------------------------------------------------------- properties
finite = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


@settings(max_examples=200, deadline=None)
@given(vec3, vec3, vec3, vec3, st.floats(-np.pi, np.pi))
def test_all_phase2_scores_lie_in_unit_interval(p_target, p_a, p_ee, p_base, yaw):
    T = yaw_T(yaw, (p_a[0], p_a[1], 0.7))
    for value in (
        scores.distance_score(p_base, p_target),
        scores.ee_opposition_score(p_target, p_a, p_ee),
        scores.base_opposition_score(p_target, p_base, T),
    ):
        v = float(value)
        assert 0.0 <= v <= 1.0 and np.isfinite(v)


# ---------------------------------------------------------------- degenerate geometry
@pytest.mark.parametrize(
    "case",
    ["complement_ee_at_target", "anchor_ee_above_target", "candidate_at_target", "target_above_anchor_base"],
)
def test_degenerate_opposition_geometry_is_neutral_with_finite_gradients(case):
    # a zero XY vector has no direction: cos := 0, the score 1/2 (module docstring), never NaN
    T = yaw_T(0.4, (0.2, -0.5, 0.7))
    p_target, p_a, p_ee, p_base = np.array([1.0, 0.0, 0.8]), np.array([1.3, 0.0, 0.8]), np.array([0.6, 0.1, 0.5]), np.array([0.4, 0.3, 0.0])
    if case == "complement_ee_at_target":
        p_ee = p_target + [0.0, 0.0, 0.2]  # above p*: the same XY
    elif case == "anchor_ee_above_target":
        p_a = p_target + [0.0, 0.0, 0.3]
    elif case == "candidate_at_target":
        p_base = np.r_[p_target[:2], 0.0]
    else:
        p_target = np.r_[T[:2, 3], 0.9]  # v~ has no XY part
    if case.startswith(("complement", "anchor")):  # S_o,ee, as a function of (p_A_ee, p_ee)
        f = lambda x: scores.ee_opposition_score(jnp.asarray(p_target), x[0], x[1])  # noqa: E731
        x = jnp.asarray(np.stack([p_a, p_ee]))
    else:  # S_o,base, as a function of (p*, p_base)
        f = lambda x: scores.base_opposition_score(x[0], x[1], jnp.asarray(T))  # noqa: E731
        x = jnp.asarray(np.stack([p_target, p_base]))
    assert float(f(x)) == 0.5
    assert np.all(np.isfinite(np.asarray(jax.grad(f)(x))))
    # S_d of a candidate on the target: delta = 0, exp(-0.6^2 / 0.2^2) = exp(-9), finite gradient
    g = jax.grad(lambda b: scores.distance_score(b, jnp.asarray(p_target)))(jnp.asarray(np.r_[p_target[:2], 0.0]))
    assert np.all(np.isfinite(np.asarray(g)))


def test_base_opposition_with_the_anchor_turned_a_quarter_turn():
    # anchor at (1, 2) facing +y; p* 0.5 ahead, 0.3 left: p*_A = (0.5, 0.3), mirrored (0.5, -0.3),
    # world v~ = (0.3, 0.5). A base 0.5 m along -x of p* sees p* - p_base = (0.5, 0):
    # cos = 0.3 / sqrt(0.34), S = 1/2 (1 + 0.3 / sqrt(0.34))
    T = yaw_T(np.pi / 2, (1.0, 2.0, 0.7))
    p_target = np.array([0.7, 2.5, 0.8])
    s = float(scores.base_opposition_score(p_target, np.array([0.2, 2.5, 0.0]), T))
    assert s == pytest.approx(0.5 * (1.0 + 0.3 / np.sqrt(0.34)), rel=1e-12)


# ---------------------------------------------------------------- batches (gufunc broadcasting)
def test_phase2_scores_broadcast_over_candidates_like_a_loop():
    # the scores are written for one candidate; on [N, 3] inputs they must give N scores (a bare
    # jnp.dot would give an N x N matrix product, and R.T @ p a transposed one), equal to a loop
    from joinjax.reference import scores as ref

    rng = np.random.default_rng(7)
    n = 5
    p_bases = rng.uniform(-1.0, 1.0, (n, 3))
    p_target = np.array([0.4, -0.2, 0.8])
    p_anchor_ee = rng.uniform(-1.0, 1.0, (n, 3))
    p_ees = rng.uniform(-1.0, 1.0, (n, 3))
    T = yaw_T(np.radians(90.0), (1.0, 2.0, 0.7))  # anchor at (1, 2), facing +y
    s_d = np.asarray(scores.distance_score(p_bases, p_target))
    s_oee = np.asarray(scores.ee_opposition_score(p_target, p_anchor_ee, p_ees))
    s_ob = np.asarray(scores.base_opposition_score(p_target, p_bases, T))
    assert s_d.shape == s_oee.shape == s_ob.shape == (n,)
    for i in range(n):
        assert s_d[i] == pytest.approx(ref.distance_score(p_bases[i], p_target, scores.DELTA_STAR, scores.SIGMA_D), abs=1e-12)
        assert s_oee[i] == pytest.approx(ref.ee_opposition_score(p_target, p_anchor_ee[i], p_ees[i]), abs=1e-12)
        assert s_ob[i] == pytest.approx(ref.base_opposition_score(p_target, p_bases[i], T), abs=1e-12)
    # the mirrored vector by hand: target (0.7, 2.5) is 0.5 ahead and 0.3 to the right of the
    # anchor facing +y; mirrored: 0.3 to its left = world +x ... for every row of a batch
    v = np.asarray(scores.mirrored_anchor_vector(np.array([[0.7, 2.5, 0.8]] * 3), T))
    np.testing.assert_allclose(v, [[0.3, 0.5, 0.1]] * 3, atol=1e-12)
    # a batch of anchors too, and broadcasting between batch shapes ([2, 1] x [3] -> [2, 3])
    Ts = np.stack([T, yaw_T(0.0)])
    both = np.asarray(scores.base_opposition_score(p_target, p_bases[:3][None], Ts[:, None]))
    assert both.shape == (2, 3)
    assert both[1, 2] == pytest.approx(ref.base_opposition_score(p_target, p_bases[2], yaw_T(0.0)), abs=1e-12)


def test_phase2_scores_of_one_candidate_trace_as_written():
    # the broadcasting wrapper adds nothing to a single candidate's program (the planner vmaps it)
    f = lambda b, t: scores.distance_score(b, t, 0.6, 0.2)  # noqa: E731
    g = lambda b, t: scores.distance_score.__wrapped__(b, t, 0.6, 0.2)  # noqa: E731
    args = (jnp.zeros(3), jnp.ones(3))
    assert str(jax.make_jaxpr(f)(*args)) == str(jax.make_jaxpr(g)(*args))
