"""The end-to-end planner on every simulated scene: feasible, deterministic, compiled once."""

from __future__ import annotations

import numpy as np
import pytest

import joinjax
from joinjax.grasp import NoFeasibleGrasp
from joinjax.planner import PlannerConfig, plan_scene
from joinjax.scene import build_world, scene_names

SEEDS = (0, 1, 2)
#: next-best Phase-2 poses tried when Phase 3 finds no grasp (`JoinPlanner.plan`): at the test
#: densities tray_lift's seeds 0 and 1 find theirs at the fifth pose (rank 4), its seed 2 at none
#: of the first eleven, the other scenes at the first
FALLBACKS = 5


@pytest.fixture(scope="module")
def planner(join_planner):
    """The session's planner (tests/conftest.py: test densities, compiled once)."""
    return join_planner


@pytest.fixture(scope="module")
def plans(planner, get_world):
    compiled = planner.compile_count
    # where Phase 3 finds no grasp at the best pose, the planner tries the next-best ones; a
    # (scene, seed) where none of them has a grasp at the test densities is kept as its typed error
    out = {}
    for name in scene_names():
        for seed in SEEDS:
            try:
                out[(name, seed)] = plan_scene(get_world(name, seed), planner, base_fallbacks=FALLBACKS)
            except NoFeasibleGrasp as err:
                out[(name, seed)] = err
    return out, compiled


def test_every_scene_and_seed_plans_and_never_recompiles(plans, planner, get_world):
    out, compiled_after_warmup = plans
    assert len(out) == len(scene_names()) * len(SEEDS) >= 18
    assert planner.compile_count == compiled_after_warmup  # 18 scenes, 0 new compilations
    # at the coarse test grid (spacing 0.2 m, 6 headings) one (scene, seed) of 24 may have no
    # grasp at any of its drivable poses (tray_lift's handle: the gripper meets the cloud at all
    # 256 approaches); it must say so with the counts of every candidate
    failed = {k: v for k, v in out.items() if isinstance(v, NoFeasibleGrasp)}
    assert len(failed) <= 1, sorted(failed)
    for err in failed.values():
        assert sum(err.counts.values()) == planner.config.grasp.n_candidates and err.counts["feasible"] == 0
    for (name, seed), plan in out.items():
        if (name, seed) in failed:
            continue
        assert plan.counts["phase2"]["feasible"] > 0 and plan.counts["phase3"]["feasible"] > 0, (name, seed)
        world = get_world(name, seed)
        # the grasp is on the target: within the oracle's deprojection error of the true point
        assert np.linalg.norm(plan.T_world_grasp[:3, 3] - world.truth.p_world_target) < 0.06, (name, seed)
        # q* puts the complement's grasp frame exactly on the selected pose
        robot = planner.complement
        p, R = robot.fk(plan.q_grasp, "link_grasp_center")
        np.testing.assert_allclose(p, plan.T_world_grasp[:3, 3], atol=6e-3)
        assert np.degrees(np.arccos(np.clip((np.trace(np.asarray(R).T @ plan.T_world_grasp[:3, :3]) - 1) / 2, -1, 1))) < 3.5
        assert np.all(plan.q_grasp[3:] >= robot.lower[3:] - 1e-5) and np.all(plan.q_grasp[3:] <= robot.upper[3:] + 1e-5)
        assert 0.0 <= plan.scores["S"] <= 1.0 and plan.scores["w_task"] > 0.0
        assert plan.mode == world.truth.mode.value and plan.motion_type == world.truth.motion_type.value


def test_ranked_drive_results_follow_the_phase2_score(planner, get_world):
    from joinjax.scene import OracleAnnotator

    world = get_world("pour", 0)
    drive = planner.drive(world.observe(), obstacles=world.collision_world(include_target=True),
                          annotator=OracleAnnotator(world))  # fmt: skip
    score = np.asarray(drive.base.score)
    n = int(np.isfinite(score).sum())
    picks = [drive.ranked(r) for r in range(min(n, 5))]
    assert int(picks[0].base.best) == int(drive.base.best)
    s = [float(score[int(p.base.best)]) for p in picks]
    assert s == sorted(s, reverse=True) and len({int(p.base.best) for p in picks}) == len(picks)
    for p in picks:  # each pick is self-consistent: pose and view configuration of its candidate
        i = int(p.base.best)
        np.testing.assert_array_equal(p.base_pose_world, np.asarray(drive.base.candidates[i], np.float64))
        np.testing.assert_array_equal(p.q_view, np.asarray(drive.base.q_reach[i], np.float64))
    assert drive.ranked(n) is None


def test_the_same_seed_gives_the_same_plan(plans, planner):
    out, _ = plans
    again = plan_scene(build_world("stir_pot", seed=1), planner, base_fallbacks=FALLBACKS)
    first = out[("stir_pot", 1)]
    np.testing.assert_array_equal(again.base_pose_world, first.base_pose_world)
    np.testing.assert_array_equal(again.T_world_grasp, first.T_world_grasp)
    np.testing.assert_array_equal(again.q_grasp, first.q_grasp)


def test_plan_round_trips_through_json(plans, tmp_path):
    plan = plans[0][("pour", 0)]
    path = plan.save(tmp_path / "plan.json")
    loaded = joinjax.Plan.load(path)
    np.testing.assert_allclose(loaded.T_world_grasp, plan.T_world_grasp)
    assert loaded.scores == plan.scores and loaded.counts == plan.counts
    assert not list(tmp_path.glob("*.tmp"))


def test_weights_reach_phase_two_without_recompiling(planner, get_world):
    world = get_world("pour", 0)
    before = planner.compile_count
    plan = plan_scene(world, planner, weights=(1.0, 0.0, 0.0))
    assert planner.compile_count == before
    base = plan.extras["base"]
    feasible = np.asarray(base.removed_by) == 0
    assert plan.scores["S_d"] == pytest.approx(float(np.max(np.asarray(base.s_d)[feasible])))


def test_planner_config_rejects_unknown_keys():
    with pytest.raises(ValueError, match="planner.base_pose: unknown setting"):
        PlannerConfig.from_dict({"base_pose": {"spacingg": 0.1}})
    cfg = PlannerConfig.from_dict({"base_pose": {"weights": [0.2, 0.4, 0.4]}, "grasp": {"n_rolls": 2}})
    assert cfg.base_pose.weights == (0.2, 0.4, 0.4) and cfg.grasp.n_rolls == 2


def test_a_direction_the_motion_type_needs_must_be_there():
    from joinjax.grasp import GraspPlanner

    grasp = GraspPlanner(joinjax.load_robot("stretch3"), joinjax.GraspConfig(n_directions=4, n_rolls=1, point_bucket=8))
    with pytest.raises(joinjax.AnnotationError, match="d_angular"):
        grasp.make_problem([0.0, -0.6, 0.8], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], np.zeros((0, 3)), motion_type="balanced")
    with pytest.raises(joinjax.AnnotationError, match="d_linear"):
        grasp.make_problem([0.0, -0.6, 0.8], [np.nan, 0.0, 1.0], None, np.zeros((0, 3)), motion_type="linear")


@pytest.mark.parametrize("base_fallbacks", [-1, 2.5, True, "3"])
def test_plan_refuses_a_base_fallbacks_that_is_not_a_count(base_fallbacks):
    # -1 ran Phase 2, tried no pose and ended in `raise None` (TypeError); 2.5 failed in range()
    from types import SimpleNamespace

    from joinjax.config_checks import ConfigError
    from joinjax.planner import JoinPlanner

    drives = []
    host = SimpleNamespace(drive=lambda *a, **k: drives.append(1) or SimpleNamespace(ranked=lambda rank: None))
    with pytest.raises(ConfigError, match="base_fallbacks") as info:
        JoinPlanner.plan(host, None, obstacles=None, close_view=None, annotator=None, base_fallbacks=base_fallbacks)
    assert info.value.field == "base_fallbacks" and not drives  # refused before Phase 2 runs


@pytest.mark.parametrize("config", [{}, {"grasp": {"n_seeds": 8}}, "default"])
def test_a_planner_config_that_is_not_a_planner_config_is_refused_with_the_fix(config):
    # {} was read as "no config" (the defaults, silently); a mapping failed as an AttributeError
    from joinjax.config_checks import ConfigError
    from joinjax.planner import JoinPlanner

    with pytest.raises(ConfigError, match=r"PlannerConfig\.from_dict") as info:
        JoinPlanner(config)
    assert info.value.field == "planner"


@pytest.mark.parametrize("weights,why", [([float("nan"), 0.5, 0.5], "finite"), ([-0.2, 0.6, 0.6], ">= 0"),
                                         ([0.0, 0.0, 0.0], "all three"), ([0.5, 0.5], "three"), ("abc", "three")])  # fmt: skip
def test_weights_given_to_a_plan_are_checked_like_the_configs(weights, why):
    # they bypassed PlannerConfig's checks: NaN made every S NaN (argmax: candidate 0, silently)
    from types import SimpleNamespace

    from joinjax.config_checks import ConfigError
    from joinjax.planner import JoinPlanner

    calls = []
    host = SimpleNamespace(check_observation=lambda obs: calls.append("obs"))
    annotator = SimpleNamespace(annotate=lambda *a, **k: calls.append("annotate"))
    with pytest.raises(ConfigError, match=why) as info:
        JoinPlanner.drive(host, None, obstacles=None, annotator=annotator, weights=weights)
    assert info.value.field.startswith("weights") and "annotate" not in calls


@pytest.mark.parametrize("name", ["box_lift", "pour"])
def test_the_anchor_tcp_is_where_mujoco_puts_it(planner, get_world, name):
    # the planner's own FK of the anchor (the chain, numpy float64) against C MuJoCo's site pose in the scene
    from dataclasses import replace

    from joinjax.errors import ShapeError

    world = get_world(name, 0)
    obs = world.observe()
    np.testing.assert_allclose(planner.anchor_tool_point(obs), world.p_world_anchor_ee, atol=1e-10)
    with pytest.raises(ShapeError, match=f"Observation.q_anchor has shape \\(6,\\); the planner's anchor {planner.anchor.name} takes 7"):
        planner.anchor_tool_point(replace(obs, q_anchor=obs.q_anchor[:6]))
