"""`joinjax eval -m` end to end: the same sweep code path through the joblib launcher (the
default) and hydra-submitit-launcher's ``submitit_local`` (the path a SLURM user takes:
pickled jobs run by submitit in their own processes), and the composition of
``experiment=paper_table``.

The worker processes of both launchers load the planner the session fixture compiled (same coarse
config, float32, the session's persistent compilation cache, JOINJAX_JAX_CACHE: tests/conftest.py),
so this stays fast; a worker in float64 (``x64=true``) would compile its own.
"""

import re
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

from joinjax.evaluation.results import REQUIRED_COLUMNS

REPO = Path(__file__).resolve().parents[2]


def test_smoke_multirun_through_joblib_yields_the_table(tmp_path, planner, cli_run):
    cmd = [sys.executable, "-m", "joinjax.evaluation.cli", "-m", "experiment=smoke", f"results_root={tmp_path}",
           f"hydra.sweep.dir={tmp_path / 'hydra'}", "adjustment=false"]  # fmt: skip
    out = subprocess.run([*cmd, "hydra.launcher.n_jobs=2"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    table = pq.read_table(tmp_path / "smoke" / "trials.parquet")
    assert table.num_rows == 4
    rows = table.to_pylist()
    assert sorted((r["scene"], r["seed"]) for r in rows) == [("box_lift", 0), ("box_lift", 1), ("pour", 0), ("pour", 1)]
    for col in REQUIRED_COLUMNS:
        assert all(r[col] is not None for r in rows), col
    assert re.search(r"Done\s+4 out of\s+4", out.stdout + out.stderr)  # joblib's progress
    assert "Failed to import" not in out.stdout  # no mujoco.mjx.warp print, from any worker either
    # each of the 2 workers builds the planner once and keeps it for its next job (the job function
    # is the package module's, pickled by reference, not a fresh copy of __main__'s globals per job)
    assert (out.stdout + out.stderr).count("compiling the planner") == 2, out.stderr[-3000:]
    # run again (the same jobs, in-process: resuming is the job's code, not the launcher's): every
    # trial is found finished and skipped; `joinjax eval -m` in a process of its own (tests/conftest.py's
    # `cli_run`: no job is pickled here, so the entry point's __main__ block plays no part)
    rc, stdout, stderr = cli_run(["eval", *cmd[3:], "hydra/launcher=basic"])
    assert rc == 0 and stdout.count("finished before: skipped") == 4, stdout[-3000:] + stderr[-3000:]


def test_the_same_sweep_runs_through_submitit_local(tmp_path, planner):
    cmd = [sys.executable, "-m", "joinjax.evaluation.cli", "-m", "experiment=smoke", "hydra/launcher=submitit_local",
           "scene=pour", "seed=1", f"results_root={tmp_path}", f"hydra.sweep.dir={tmp_path / 'hydra'}",
           "adjustment=false"]  # fmt: skip
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    rows = pq.read_table(tmp_path / "smoke" / "trials.parquet").to_pylist()
    assert [(r["scene"], r["seed"]) for r in rows] == [("pour", 1)]
    for col in REQUIRED_COLUMNS:
        assert all(r[col] is not None for r in rows), col
    # submitit ran the job in a process of its own and kept its log (one job: several jobs per
    # worker process are the joblib test's; each submitit job costs an interpreter and a planner load)
    logs = list((tmp_path / "hydra").rglob("*_log.out"))
    assert len(logs) == 1, [p.name for p in (tmp_path / "hydra").rglob("*")]
    assert "pour seed 1" in logs[0].read_text()


def _compose(overrides):
    from hydra import compose, initialize_config_dir

    from joinjax._hydra import register_configs

    register_configs()  # planner/default (what `joinjax eval` stores before composing)
    with initialize_config_dir(config_dir=str(REPO / "configs"), version_base=None):
        return compose("eval", overrides=overrides, return_hydra_config=True)


PAPER_MINIMUM = {"join": 30, "join_plus": 30, "anygrasp_standin": 30, "teleop_oracle": 10, "no_sd": 20, "no_soee": 20,
                 "no_sobase": 20, "isotropic": 20, "no_runway": 20, "random_grasp": 20}  # fmt: skip


def test_paper_table_sweeps_every_method_with_its_seed_count():
    cfg = _compose(["experiment=paper_table"])
    methods = str(cfg.hydra.sweeper.params.method).split(",")
    assert set(methods) == set(PAPER_MINIMUM)
    assert str(cfg.hydra.sweeper.params.scene) == "glob(*)"
    for m in methods:
        c = _compose(["experiment=paper_table", f"method={m}"])
        assert c.method.name == m and c.seed == 0 and int(c.n_seeds) >= PAPER_MINIMUM[m], m


def test_paper_table_jobs_cover_every_scene_file(tmp_path, cli_run):
    """The multirun's job list (n_seeds=0: no trials, Hydra's in-process basic launcher), of
    `joinjax eval -m` in a process of its own (tests/conftest.py's `cli_run`): one method swept
    with ``scene=glob(*)`` (the method list itself is the test above's)."""
    import yaml

    rc, stdout, stderr = cli_run(["eval", "-m", "experiment=paper_table", "method=join", "n_seeds=0",
                                  "hydra/launcher=basic", f"results_root={tmp_path}", f"hydra.sweep.dir={tmp_path / 'hydra'}"])  # fmt: skip
    assert rc == 0, stdout[-3000:] + stderr[-3000:]
    jobs = set()
    for f in (tmp_path / "hydra").glob("*/.hydra/overrides.yaml"):
        o = dict(x.split("=", 1) for x in yaml.safe_load(f.read_text()))
        jobs.add((o["method"], o["scene"]))
    scenes = {p.stem for p in (REPO / "configs" / "scene").glob("*.yaml")}
    assert len(scenes) >= 6
    assert jobs == {("join", s) for s in scenes}
