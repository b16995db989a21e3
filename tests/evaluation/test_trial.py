"""The protocol's searches (teleop oracle, base adjustment) and each method's base ranking.

The search logic is tested with stub proposals and a stub executor whose outcomes are known
(what must be executed, in which order, what is recorded); the wiring on a real scene with the
session planner (conftest.py).
"""

import dataclasses
import math

import numpy as np
import pytest

from joinjax.evaluation import trial as trial_mod
from joinjax.evaluation.execution import ExecutionConfig, ExecutionResult
from joinjax.evaluation.methods import METHODS, BaseSearch, MethodConfig, Proposal

from .conftest import SCENE, SEED


def _proposal(base, n, base_index):
    T = np.repeat(np.eye(4)[None], n, 0)
    T[:, 0, 3] = np.arange(n) * 0.01  # grasp k sits k cm along x
    q = np.zeros((n, 10))
    q[:, 0] = base_index  # the stub executor reads which base a grasp belongs to ...
    q[:, 1] = np.arange(n)  # ... and which grasp it is
    a = np.tile([1.0, 0.0, 0.0], (n, 1))
    return Proposal(base_pose_world=np.asarray(base, float), q_view=np.zeros(10), q_grasp=q[0], T_world_grasp=T[0],
                    approach_world=a[0], p_world_target=np.zeros(3), candidates=(T, q, a), chosen=0, scores={},
                    counts={}, timings={}, order=np.arange(n), base_index=base_index)  # fmt: skip


class _Stubs:
    """propose_at / execute stand-ins: ``bases[i]`` is base i's pose, ``outcome(i, k)`` the
    stage ("" = success) of grasp k at base i; every execution is logged."""

    def __init__(self, bases, n_grasps, outcome):
        self.bases, self.n, self.outcome, self.log = bases, n_grasps, outcome, []

    def propose_at(self, search, i, rng):
        return _proposal(self.bases[i], self.n, i)

    def execute(self, world, base, q_view, q_grasp, approach, cfg, sim):
        i, k = int(q_grasp[0]), int(q_grasp[1])
        self.log.append((i, k))
        stage = self.outcome(i, k)
        return ExecutionResult(success=stage == "", stage=stage, completion=1.0 if stage == "" else 0.1 * k / self.n)


def _search(method, n_bases):
    return BaseSearch(method, None, None, None, None, None, None, np.arange(n_bases), {})


@pytest.fixture
def stubs(monkeypatch):
    def make(bases, n_grasps, outcome):
        s = _Stubs(bases, n_grasps, outcome)
        monkeypatch.setattr(trial_mod, "propose_at", s.propose_at)
        monkeypatch.setattr(trial_mod, "execute", s.execute)
        return s

    return make


BASES = [(0.0, 0.0, 0.0), (0.3, 0.4, 0.5), (-1.0, 0.0, 0.0), (0.0, -1.0, 1.0)]


def test_oracle_executes_in_order_and_stops_at_the_first_success(stubs):
    s = stubs(BASES, 6, lambda i, k: "" if (i, k) == (1, 1) else "motion")
    m = MethodConfig("teleop_oracle", base="oracle", grasp="oracle", max_bases=3, max_grasps=4, adjust_bases=0)
    prop, res, info = trial_mod.oracle_search(_search(m, 4), ExecutionConfig(), None, np.random.default_rng(0))
    assert s.log == [(0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (1, 1)]  # max_grasps at base 0, then base 1
    assert info == {"oracle_executions": 6, "oracle_bases_tried": 2, "oracle_found": True}
    assert res.success and prop.base_index == 1 and int(prop.q_grasp[1]) == 1 and prop.chosen == 1


def test_oracle_cost_is_bounded_and_a_failed_drive_skips_the_rest_of_that_base(stubs):
    s = stubs(BASES, 6, lambda i, k: "drive" if i == 0 else "motion")
    m = MethodConfig("teleop_oracle", base="oracle", grasp="oracle", max_bases=3, max_grasps=4, adjust_bases=0)
    prop, res, info = trial_mod.oracle_search(_search(m, 4), ExecutionConfig(), None, np.random.default_rng(0))
    assert s.log == [(0, 0)] + [(i, k) for i in (1, 2) for k in range(4)]
    assert info["oracle_executions"] == 9 and info["oracle_bases_tried"] == 3 and not info["oracle_found"]
    assert not res.success and (prop.base_index, int(prop.q_grasp[1])) == (1, 3)  # the one that got furthest


def test_base_adjustment_moves_the_base_after_a_failed_drive(stubs):
    s = stubs(BASES, 3, lambda i, k: "drive" if i in (0, 2) else ("" if k == 2 else "grasp"))
    # base 2 is ranked second: its drive fails too; base 1 (third) has a succeeding grasp
    m = MethodConfig("join", adjust_bases=2)
    search = dataclasses.replace(_search(m, 4), order=np.array([0, 2, 1, 3]))
    first_prop = _proposal(BASES[0], 3, 0)
    first = s.execute(None, None, None, first_prop.q_grasp, None, None, None)
    out = trial_mod.base_adjustment(search, first_prop, ExecutionConfig(), None, first, np.random.default_rng(0))
    assert out["adjust_found"] and out["adjust_bases_tried"] == 3
    assert out["adjust_base_distance"] == pytest.approx(0.5)  # |(0.3, 0.4)|
    assert out["adjust_base_rotation_deg"] == pytest.approx(math.degrees(0.5))
    assert out["adjust_translation"] == pytest.approx(0.02)  # grasp 2 is 2 cm from that base's proposal
    # base 1's grasps were tried nearest first: 0 (proposal), 1, 2
    assert s.log[-3:] == [(1, 0), (1, 1), (1, 2)]
    # without base moves the failed drive is the end of it
    s.log.clear()
    out = trial_mod.base_adjustment(dataclasses.replace(search, method=MethodConfig("join", adjust_bases=0)), first_prop,
                                    ExecutionConfig(), None, first, np.random.default_rng(0))  # fmt: skip
    assert not out["adjust_found"] and math.isnan(out["adjust_base_distance"]) and s.log == []


def test_a_grasp_failure_is_adjusted_at_the_same_base(stubs):
    s = stubs(BASES, 4, lambda i, k: "" if k == 3 else "approach")
    prop = _proposal(BASES[0], 4, 0)
    first = s.execute(None, None, None, prop.q_grasp, None, None, None)
    out = trial_mod.base_adjustment(_search(MethodConfig("join"), 4), prop, ExecutionConfig(), None, first, np.random.default_rng(0))
    assert out["adjust_found"] and out["adjust_base_distance"] == 0.0 and out["adjust_bases_tried"] == 1
    assert out["adjust_translation"] == pytest.approx(0.03)


def test_method_config_errors_name_the_field():
    with pytest.raises(ValueError, match="oracle"):
        MethodConfig(base="oracle", grasp="join")
    with pytest.raises(ValueError, match="adjust_bases"):
        MethodConfig(max_bases=2, adjust_bases=2)
    with pytest.raises(ValueError, match="unknown setting"):
        MethodConfig.from_dict({"name": "join", "max_base": 3})


# ----------------------------------------------------------------------------- on a real scene
@pytest.fixture(scope="module")
def searches(planner):
    from joinjax.evaluation.methods import start
    from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver
    from joinjax.scene import OracleAnnotator, build_world

    p, kin = planner
    world = build_world(SCENE, SEED)
    out = {}
    for name in ("join", "anygrasp_standin"):
        rng = np.random.default_rng(0)
        ann = NoisyAnnotator(OracleAnnotator(world), NoiseConfig(), rng)
        out[name] = start(METHODS[name], world, p, ann, NoisyObserver(world, NoiseConfig(), rng), kin)
    return world, out


def test_join_ranks_its_argmax_first_and_only_feasible_poses(searches):
    _, s = searches
    b = s["join"].drive.base
    order = s["join"].order
    assert order[0] == int(b.best) and len(order) >= 2
    assert np.all(np.asarray(b.removed_by)[order] == 0)
    score = np.asarray(b.score)[order]
    assert np.all(np.diff(score[1:]) <= 1e-12) and score[0] >= score[1:].max()


def test_the_stand_in_parks_at_arms_length_facing_the_target(searches, planner):
    from joinjax.robots import stretch3

    world, s = searches
    search = s["anygrasp_standin"]
    b = search.drive.base
    i = int(search.order[0])
    assert int(np.asarray(b.removed_by)[i]) == 0
    x, y, th = np.asarray(b.candidates, float)[i]
    # the target in that base frame, by an independent planar inverse
    d = np.asarray(search.drive.p_world_target)[:2] - [x, y]
    t = np.array([math.cos(th) * d[0] + math.sin(th) * d[1], -math.sin(th) * d[0] + math.cos(th) * d[1]])
    g = stretch3.reach_geometry(planner[0].complement)
    o = (g.c + g.r0)[:2]
    along, across = (t - o) @ [0.0, -1.0], (t - o) @ [1.0, 0.0]
    assert along > 0.1, "the target lies out along the arm, not behind it"
    assert abs(math.atan2(abs(across), along)) < math.radians(25), "facing the target"
    assert np.linalg.norm(t) > 0.5, "not tucked in next to the target"


def test_run_trial_teleop_oracle_row_records_its_search(planner):
    p, kin = planner
    m = dataclasses.replace(METHODS["teleop_oracle"], max_bases=2, max_grasps=3)
    row = trial_mod.run_trial(trial_mod.TrialConfig(SCENE, SEED, m), p, kin)
    assert 1 <= row["oracle_executions"] <= 6 and 1 <= row["oracle_bases_tried"] <= 2
    assert row["success_adjusted"] == row["success"] == row["oracle_found"]
    assert "adjust_found" not in row  # undefined for teleop, as in the paper
