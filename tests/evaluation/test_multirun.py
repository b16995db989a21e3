"""`joinjax eval -m` end to end: a 2-scene x 2-seed multirun through the joblib launcher.

The worker processes load the planner the session fixture compiled (same coarse config, float32,
the session's persistent compilation cache, JOINJAX_JAX_CACHE: tests/conftest.py), so this stays fast.
"""

import re
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

from joinjax.evaluation.results import REQUIRED_COLUMNS

REPO = Path(__file__).resolve().parents[2]


def test_smoke_multirun_through_joblib_yields_the_table(tmp_path, planner):
    cmd = [sys.executable, "-m", "joinjax.evaluation.cli", "-m", "experiment=smoke", f"results_root={tmp_path}",
           f"hydra.sweep.dir={tmp_path / 'hydra'}", "adjustment=false", "hydra.launcher.n_jobs=2"]  # fmt: skip
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    table = pq.read_table(tmp_path / "smoke" / "trials.parquet")
    assert table.num_rows == 4
    rows = table.to_pylist()
    assert sorted((r["scene"], r["seed"]) for r in rows) == [("box_lift", 0), ("box_lift", 1), ("pour", 0), ("pour", 1)]
    for col in REQUIRED_COLUMNS:
        assert all(r[col] is not None for r in rows), col
    assert re.search(r"Done\s+4 out of\s+4", out.stdout + out.stderr)  # joblib's progress
    # run again: every trial is found finished and skipped
    again = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and again.stdout.count("finished before: skipped") == 4
