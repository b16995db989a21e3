"""The results table: keys, resume, schema and provenance of every row."""

import json
import math

import numpy as np
import pyarrow as pa
import pytest

from joinjax.evaluation import cli, results
from joinjax.evaluation.results import REQUIRED_COLUMNS, RowStore, collect, trial_key

SETTINGS = {
    "scene": {"name": "box_lift"},
    "method": {"name": "join", "base": "join", "grasp": "join", "weights": [0.3, 0.35, 0.35]},
    "noise": {"angle_deg": 0.0},
    "planner": {"base_pose": {"spacing": 0.2}},
    "execution": {},
    "adjustment": False,
    "max_adjust_candidates": 64,
    "simplex_index": None,
    "x64": False,
}


def test_trial_key_depends_on_config_and_seed_only():
    k = trial_key(SETTINGS, 3)
    assert k == trial_key(json.loads(json.dumps(SETTINGS, sort_keys=False)), 3)  # order-free
    reordered = dict(reversed(list(SETTINGS.items())))
    assert trial_key(reordered, 3) == k
    assert trial_key(SETTINGS, 4) != k
    changed = {**SETTINGS, "noise": {"angle_deg": 5.0}}
    assert trial_key(changed, 3) != k
    assert len(k) == 16 and int(k, 16) >= 0


def test_simplex_points():
    assert cli.simplex_size(0.05) == 231
    pts = [cli.simplex_weights(i, 0.05) for i in range(231)]
    assert len(set(pts)) == 231
    np.testing.assert_allclose([sum(p) for p in pts], 1.0, atol=1e-9)
    assert pts[0] == (0.0, 0.0, 1.0) and pts[-1] == (1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="out of range"):
        cli.simplex_weights(231, 0.05)


@pytest.fixture
def fake_trials(monkeypatch):
    """run_trials with a fake planner and trial: counts the trials actually run."""
    calls = []

    class FakePlanner:
        compile_count = 0

    def fake_run_trial(trial, planner, kin=None):
        calls.append(trial.seed)
        ok = trial.seed % 2 == 0
        return {"seed": trial.seed, "method": trial.method.name, "scene": "box_lift", "success": ok,
                "stage": "" if ok else "motion", "reason": "" if ok else "a joint ran out", "completion": 1.0 if ok else 0.4,
                "regrasps": 0, "adjust_rotation_deg": float("nan"), "t_phase2": 0.5}

    monkeypatch.setattr(cli, "get_planner", lambda cfg, **robots: (FakePlanner(), None))
    monkeypatch.setattr("joinjax.evaluation.trial.run_trial", fake_run_trial)
    return calls


def test_run_trials_resumes_without_redoing_finished_trials(tmp_path, fake_trials):
    out = cli.run_trials(SETTINGS, range(4), tmp_path, sweep="t", echo=lambda s: None)
    assert fake_trials == [0, 1, 2, 3] and len(out) == 4
    assert len(RowStore(tmp_path).keys()) == 4
    # a second run of an overlapping sweep only runs the new seeds
    out = cli.run_trials(SETTINGS, range(6), tmp_path, sweep="t", echo=lambda s: None)
    assert fake_trials == [0, 1, 2, 3, 4, 5] and [r["seed"] for r in out] == [4, 5]
    # resume=False reruns (and overwrites) them
    cli.run_trials(SETTINGS, [0], tmp_path, sweep="t", resume=False, echo=lambda s: None)
    assert fake_trials[-1] == 0 and len(RowStore(tmp_path).keys()) == 6
    # a different config is a different trial
    cli.run_trials({**SETTINGS, "noise": {"angle_deg": 10.0}}, [0], tmp_path, sweep="t", echo=lambda s: None)
    assert len(RowStore(tmp_path).keys()) == 7


def test_collected_table_has_provenance_on_every_row(tmp_path, fake_trials):
    cli.run_trials(SETTINGS, range(3), tmp_path, sweep="schema", echo=lambda s: None)
    table = collect(tmp_path, progress=False)
    assert (tmp_path / "trials.parquet").is_file() and (tmp_path / "trials.csv").is_file()
    for col in REQUIRED_COLUMNS:
        assert col in table.column_names, col
        assert table.column(col).null_count == 0, col
    assert table.schema.field("success").type == pa.bool_()
    assert table.schema.field("completion").type == pa.float64()
    assert table.schema.field("seed").type == pa.int64()
    assert table.column("adjust_rotation_deg").null_count == 3  # NaN is stored as null
    rows = table.to_pylist()
    assert {r["sweep"] for r in rows} == {"schema"}
    assert all(r["git_rev"] and r["finished_at"] and r["hostname"] for r in rows)
    for r in rows:
        assert json.loads(r["config"]) == SETTINGS
        assert r["key"] == trial_key(SETTINGS, r["seed"])
        assert r["w_d"] == pytest.approx(0.3) and r["grid_spacing"] == pytest.approx(0.2)
    assert results.load_table(tmp_path).num_rows == 3


def test_rows_are_written_atomically_and_read_back(tmp_path):
    store = RowStore(tmp_path)
    store.write("abc", {"x": np.float64(1.5), "y": float("inf"), "ok": np.bool_(True)})
    assert store.read("abc") == {"x": 1.5, "y": None, "ok": True}
    assert not list((tmp_path / "rows").glob("*.tmp"))
    assert math.isnan(float("nan"))
