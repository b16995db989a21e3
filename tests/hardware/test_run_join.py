"""scripts/run_join.py with the adapters over TEST DOUBLES of the SDKs (tests/hardware/fakes.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from joinjax.camera import Intrinsics
from joinjax.hardware import KortexAnchorAdapter, SafetyLimits, StretchBodyAdapter

from .fakes import FakeBaseCyclic, FakeClock, FakeStretchRobot
from .plans import Q_GRASP, Q_START, make_plan

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "run_join.py"


@pytest.fixture(scope="module")
def run_join(load_script):
    return load_script(SCRIPT, "run_join")


def robots_over_fakes(fake):
    clock = fake.clock
    safety = SafetyLimits.for_stretch()
    return {
        "complement": StretchBodyAdapter(fake, safety=safety, clock=clock, sleep=clock.sleep),
        "anchor": KortexAnchorAdapter(base_cyclic=FakeBaseCyclic([0.0, 15.0, 180.0, 230.0, 0.0, 55.0, 90.0])),
        "world": None, "T_world_anchor_base": np.eye(4), "safety": safety,
    }  # fmt: skip


def saved_plan(tmp_path, stretch, q=Q_GRASP) -> str:
    return str(make_plan(stretch, q).save(tmp_path / "plan.json"))


def test_dry_run_by_default_moves_nothing(run_join, stretch, tmp_path):
    fake, lines = FakeStretchRobot(Q_START, clock=FakeClock()), []
    status = run_join.main(["--plan", saved_plan(tmp_path, stretch)], robots=robots_over_fakes(fake), log=lines.append)
    assert status == 0 and fake.motion_calls() == []
    assert any(line.startswith("DRY RUN") for line in lines) and "nothing moved" in lines[-1]
    assert lines[0] == "anchor joints (deg): +0.0, +15.0, -180.0, -130.0, +0.0, +55.0, +90.0"


def test_execute_asks_first_and_no_means_nothing_moves(run_join, stretch, tmp_path):
    fake, asked = FakeStretchRobot(Q_START, clock=FakeClock()), []
    status = run_join.main(["--plan", saved_plan(tmp_path, stretch), "--execute"], robots=robots_over_fakes(fake),
                           confirm=lambda prompt: asked.append(prompt) or "n", log=lambda s: None)  # fmt: skip
    assert status == 1 and asked and fake.motion_calls() == []


def test_execute_yes_drives_grasps_and_hands_back(run_join, stretch, tmp_path):
    fake, lines = FakeStretchRobot(Q_START, clock=FakeClock()), []
    status = run_join.main(["--plan", saved_plan(tmp_path, stretch), "--execute", "--yes"],
                           robots=robots_over_fakes(fake), log=lines.append,
                           confirm=lambda prompt: pytest.fail("--yes must not ask"))  # fmt: skip
    assert status == 0
    p, _ = stretch.fk(fake.q(), "link_grasp_center")
    assert np.linalg.norm(np.asarray(p) - make_plan(stretch).T_world_grasp[:3, 3]) < 0.01
    assert "handed back to the operator" in lines[-1]
    assert fake.calls[-1].name != "stop"  # the robot keeps holding for the operator


def test_out_of_limit_plan_is_refused_and_nothing_moves(run_join, stretch, tmp_path):
    q = Q_GRASP.copy()
    q[3] = 1.3  # lift above its 1.1 m
    fake, lines = FakeStretchRobot(Q_START, clock=FakeClock()), []
    status = run_join.main(["--plan", saved_plan(tmp_path, stretch, q), "--execute", "--yes"],
                           robots=robots_over_fakes(fake), log=lines.append)  # fmt: skip
    assert status == 1 and fake.motion_calls() == []
    assert lines[-1].startswith("REFUSED") and "joint_lift" in lines[-1]


class FakePlanner:
    """Stands in for JoinPlanner's drive / grasp (Phases 1-2, then Phase 3 on the close view)."""

    def __init__(self, plan):
        self.plan, self.calls = plan, []

    def drive(self, obs, *, obstacles, annotator):
        self.calls.append(("drive", obs, annotator))
        return types.SimpleNamespace(base_pose_world=self.plan.base_pose_world, q_view=self.plan.q_view)

    def grasp(self, close_obs, drive, *, annotator):
        self.calls.append(("grasp", close_obs, annotator))
        return self.plan


def robots_with_camera(fake):
    robots = robots_over_fakes(fake)
    intr = Intrinsics(300.0, 300.0, 15.5, 11.5, 32, 24)
    robots["complement"].camera = lambda: (np.zeros((24, 32, 3), np.uint8), np.full((24, 32), 1.5), intr)
    return robots


def test_hardware_dry_run_plans_the_drive_and_moves_nothing(run_join, stretch, monkeypatch):
    monkeypatch.setattr(run_join, "configure_jax_cache", lambda path: None)
    fake, lines = FakeStretchRobot(Q_START, clock=FakeClock()), []
    planner = FakePlanner(make_plan(stretch))
    status = run_join.main(["--task", "help lift the box"], robots=robots_with_camera(fake), planner=planner,
                           annotator="annotator", log=lines.append)  # fmt: skip
    assert status == 0 and fake.motion_calls() == []
    assert [c[0] for c in planner.calls] == ["drive"]
    obs = planner.calls[0][1]
    assert obs.task == "help lift the box" and obs.q_complement == pytest.approx(Q_START)
    assert obs.q_anchor[3] == pytest.approx(np.radians(-130.0))  # the Kortex reading, in rad
    assert "Phase 3 needs the close-range view" in lines[-1]


def test_hardware_execute_drives_looks_plans_and_grasps(run_join, stretch, tmp_path, monkeypatch):
    caches = []
    monkeypatch.setattr(run_join, "configure_jax_cache", caches.append)  # the real one: next test, in a subprocess
    fake, lines, asked = FakeStretchRobot(Q_START, clock=FakeClock()), [], []
    plan = make_plan(stretch)
    planner = FakePlanner(plan)
    status = run_join.main(["--task", "help lift the box", "--execute", "--cache-dir", str(tmp_path / "c"),
                            "--save-plan", str(tmp_path / "out.json")], robots=robots_with_camera(fake),
                           planner=planner, annotator="annotator", log=lines.append,
                           confirm=lambda q: asked.append(q) or "y")  # fmt: skip
    assert status == 0, lines[-1]
    assert len(asked) == 2  # before driving, and before reaching and grasping
    assert [c[0] for c in planner.calls] == ["drive", "grasp"]
    close = planner.calls[1][1]
    np.testing.assert_allclose(close.q_complement[:3], plan.base_pose_world, atol=1e-9)  # looked from the Phase-2 pose
    p, _ = stretch.fk(fake.q(), "link_grasp_center")
    assert np.linalg.norm(np.asarray(p) - plan.T_world_grasp[:3, 3]) < 0.01
    assert caches == [tmp_path / "c"] and (tmp_path / "out.json").exists()
    assert "handed back to the operator" in lines[-1]


def test_hardware_execute_not_confirmed_stops_before_driving(run_join, stretch, monkeypatch):
    monkeypatch.setattr(run_join, "configure_jax_cache", lambda path: None)
    fake = FakeStretchRobot(Q_START, clock=FakeClock())
    status = run_join.main(["--task", "t", "--execute"], robots=robots_with_camera(fake),
                           planner=FakePlanner(make_plan(stretch)), annotator="a", log=lambda s: None,
                           confirm=lambda q: "")  # fmt: skip
    assert status == 1 and fake.motion_calls() == []


def test_persistent_compilation_cache_is_written(tmp_path):
    code = (
        "import importlib.util, sys, jax, jax.numpy as jnp\n"
        f"spec = importlib.util.spec_from_file_location('run_join', {str(SCRIPT)!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        f"m.configure_jax_cache({str(tmp_path / 'cache')!r})\n"
        "jax.config.update('jax_persistent_cache_min_compile_time_secs', 0.0)\n"
        "jax.jit(lambda x: jnp.sin(x) * 2.0)(jnp.ones(3)).block_until_ready()\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120,
                   env={**os.environ, "JAX_PLATFORMS": "cpu"})  # fmt: skip
    assert any((tmp_path / "cache").iterdir())


def test_help_runs_without_any_robot_sdk():
    out = subprocess.run([sys.executable, str(SCRIPT), "--help"], check=True, capture_output=True, text=True, timeout=120)
    assert "--execute" in out.stdout and "--sim" in out.stdout


def test_sim_executes_a_saved_plan_on_a_scene(run_join, stretch, tmp_path):
    lines = []
    robots = run_join.make_robots(run_join.build_parser().parse_args(["--sim", "pour"]), lines.append)
    world = robots["world"]
    fx, fy = world.scene.room.floor_size
    assert robots["safety"].workspace == (-fx / 2, -fy / 2, fx / 2, fy / 2)  # the scene's floor
    q = world.q_complement.copy()  # a grasp configuration 0.4 m ahead of the summon pose
    q[0] += 0.4 * np.cos(q[2])
    q[1] += 0.4 * np.sin(q[2])
    q[3:8] = [0.8, 0.3, 0.1, -0.3, 0.2]
    path = make_plan(stretch, q).save(tmp_path / "plan.json")
    status = run_join.main(["--sim", "pour", "--plan", str(path), "--execute", "--yes"], robots=robots, log=lines.append)
    assert status == 0, lines[-1]
    grasp = next(line for line in lines if line.startswith("simulated grasp frame"))
    assert float(grasp.split()[3]) < 10.0  # mm
    np.testing.assert_allclose(world.data.qpos[world.complement_qpos_adr], q, atol=1e-6)
