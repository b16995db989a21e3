"""The ablations' re-ranking and the numpy kinematics they use, against independent references."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from joinjax.evaluation.kinematics import RobotKinematics, ik_columns
from joinjax.evaluation.methods import METHODS, MethodConfig, rerank
from joinjax.grasp import NoFeasibleGrasp


@pytest.fixture(scope="module")
def kin():
    from joinjax.robots import load_robot

    return RobotKinematics(load_robot("stretch3"))


def _grasps(n=6):
    rng = np.random.default_rng(0)
    q = np.zeros((n, 10))
    q[:, 0] = np.linspace(0.1, 0.6, n)  # the fake Yoshikawa measure reads base_x
    return SimpleNamespace(
        removed_by=np.array([0, 0, 1, 0, 2, 0]),
        w_task=np.array([0.2, 0.5, 9.0, 0.4, 9.0, 0.1]),
        w_cmb=np.array([0.9, 0.5, 9.0, 0.4, 9.0, 0.1]),
        sigma=np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
        q_star_base=q,
        counts=lambda: {"feasible": 4},
        rng=rng,
    )


class _FakeKin:
    roll_idx = 7  # the tie-break joint

    @staticmethod
    def yoshikawa(q):
        return float(q[0])


def test_rerank_picks_each_ablations_argmax_among_feasible_candidates():
    g = _grasps()
    assert rerank("join", g, _FakeKin)[0] == 1  # max w_task among feasible (2 and 4 are infeasible)
    assert rerank("no_runway", g, _FakeKin)[0] == 0  # max w_cmb
    assert rerank("isotropic", g, _FakeKin)[0] == 5  # max base_x * sigma
    picks = {rerank("random", g, _FakeKin, np.random.default_rng(s))[0] for s in range(60)}
    assert picks == {0, 1, 3, 5}
    g.removed_by = np.ones(6, int)
    with pytest.raises(NoFeasibleGrasp):
        rerank("join", g, _FakeKin)


def test_ties_go_to_the_roll_nearest_mid_range():
    g = _grasps()
    g.w_task = np.array([0.5, 0.5, 0.0, 0.5, 0.0, 0.0])
    g.q_star_base[:, 7] = [2.0, -1.0, 0.0, 0.3, 0.0, 0.0]
    assert rerank("join", g, _FakeKin)[0] == 3


def test_method_table_matches_the_configs():
    import yaml
    from pathlib import Path

    d = Path(__file__).resolve().parents[2] / "configs" / "method"
    for path in d.glob("*.yaml"):
        data = yaml.safe_load(path.read_text())
        # Hydra's defaults list: every MethodConfig field at its default first (joinjax.evaluation)
        assert data.pop("defaults") == [{"/joinjax/method@_here_": "defaults"}, "_self_"], path.name
        cfg = MethodConfig.from_dict(data)
        assert cfg.name == path.stem
        ref = METHODS[cfg.name]
        assert cfg == ref, path.name  # every field, sampler and base rule included
    assert set(METHODS) == {p.stem for p in d.glob("*.yaml")}
    with pytest.raises(ValueError, match="grasp"):
        MethodConfig(grasp="anygrasp")


@pytest.mark.x64  # a float64 numpy oracle at float64 tolerance
def test_numpy_jacobian_matches_the_jax_robot(kin):
    rng = np.random.default_rng(3)
    r = kin.robot
    cols = [r.joint_index(j) for j in ik_columns(r.spec)]
    for _ in range(3):
        q = rng.uniform(np.where(np.isfinite(r.lower), r.lower, -1), np.where(np.isfinite(r.upper), r.upper, 1))
        p, R, J = kin.fk_jacobian(q)
        p_ref, R_ref, J_ref = (np.asarray(a) for a in r.fk_jacobian(q, "link_grasp_center"))
        np.testing.assert_allclose(p, p_ref, atol=1e-9)
        np.testing.assert_allclose(R, R_ref, atol=1e-9)
        np.testing.assert_allclose(J, J_ref[:, cols], atol=1e-8)
        assert kin.yoshikawa(q) == pytest.approx(math.sqrt(max(np.linalg.det(J_ref[:, cols] @ J_ref[:, cols].T), 0)), rel=1e-6)


def test_ik_recovers_a_reachable_grasp(kin):
    r = kin.robot
    q_true = np.asarray(r.home, float).copy()
    q_true[[0, 3, 4, 5, 6, 7]] = [0.05, 0.8, 0.3, 0.4, -0.5, 0.7]
    p, R, _ = kin.fk_jacobian(q_true)
    q0 = kin.seed(p, R, r.home)
    q, ok, pos_err, rot_err = kin.ik(p, R, q0)
    assert ok and pos_err < 5e-3 and rot_err < 5e-2
