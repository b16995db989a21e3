"""experiments/report.py on a tiny synthetic results table with known answers."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from joinjax.evaluation.cli import simplex_weights
from joinjax.evaluation.results import RowStore

REPORT = Path(__file__).resolve().parents[2] / "experiments" / "report.py"


@pytest.fixture(scope="module")
def report():
    spec = importlib.util.spec_from_file_location("report", REPORT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(i, method, scene, success, **kw):
    row = {"key": f"k{i:04d}", "sweep": "synthetic", "seed": i, "git_rev": "0123456789abcdef", "git_dirty": False,
           "joinjax_version": "0", "jax_version": "0", "mujoco_version": "0", "hostname": "h", "finished_at": "now",
           "config": "{}", "method": method, "scene": scene, "success": success, "stage": "" if success else "motion",
           "reason": "", "completion": 1.0 if success else 0.5, "task_kind": "unscrew" if scene == "open_bottle" else "lift",
           "regrasps": 2 if success else 1, "adjust_rotation_deg": 0.0 if success else 30.0, "adjust_translation": 0.0,
           "t_phase2": 1.0, "t_phase3": 0.5, "t_plan": 2.0, "compiled": False, "w_d": 0.3, "w_oee": 0.35, "w_obase": 0.35,
           "simplex_index": None, "grid_spacing": 0.1, "n_headings": 12, "n_directions": 64, "n_rolls": 4,
           "noise_angle_deg": 0.0, "noise_pixel_std": 0.0, "noise_depth_std": 0.0, "noise_hole_fraction": 0.0}  # fmt: skip
    row.update(kw)
    return row


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    store = RowStore(d)
    i = 0

    def add(*a, **kw):
        nonlocal i
        store.write(f"k{i:04d}", _row(i, *a, **kw))
        i += 1

    # nominal: join 3/4 and baseline 1/4 on box_lift; join 2/2 on open_bottle
    for s in (True, True, True, False):
        add("join", "box_lift", s)
    for s in (True, False, False, False):
        add("anygrasp_standin", "box_lift", s)
    add("join", "open_bottle", True, regrasps=2)
    add("join", "open_bottle", True, regrasps=4)
    add("join", "box_lift", True, t_plan=100.0, compiled=True)  # compilation: left out of the times
    # a noise axis: success falls with the angle
    for angle, ok in ((10.0, True), (10.0, False), (20.0, False), (20.0, False)):
        add("join", "box_lift", ok, noise_angle_deg=angle)
    # a weight-simplex sweep (every third point)
    for idx in range(0, 21, 3):
        w = simplex_weights(idx, 0.2)
        add("join", "pour", idx % 2 == 0, simplex_index=idx, w_d=w[0], w_oee=w[1], w_obase=w[2])
    # a density axis
    for spacing, ok in ((0.05, True), (0.2, False)):
        add("join", "box_lift", ok, grid_spacing=spacing, t_phase2=spacing * 10)
    return d


def test_paper_table_counts_and_means(report, results_dir, tmp_path):
    path = report.report([results_dir], tmp_path, command="joinjax eval -m experiment=synthetic")
    text = path.read_text()
    assert "joinjax eval -m experiment=synthetic" in text
    lines = {tuple(c.strip() for c in line.strip("|").split("|")[:3]): line for line in text.splitlines() if line.startswith("| ")}
    assert ("box_lift", "join", "4/5") in lines  # 3/4 nominal + the compiled trial
    assert ("box_lift", "anygrasp_standin", "1/4") in lines
    bottle = lines[("open_bottle", "join", "2/2")]
    assert "3.00 ± 1.41" in bottle  # regrasps over successful rotation trials: mean 3, std sqrt(2)
    join_box = lines[("box_lift", "join", "4/5")]
    assert "2.00 ± 0.00" in join_box and "100" not in join_box  # the compiled trial's time is left out
    assert "**6/7**" in text and "**1/4**" in text  # overall rows
    # where trials failed: join 6 successes and 1 motion failure, the baseline 1 and 3
    assert "| Method | success | motion |" in text
    assert "| anygrasp_standin | 1 | 3 |" in text and "| join | 6 | 1 |" in text


def test_plots_are_written_for_the_sweeps(report, results_dir, tmp_path):
    report.report([results_dir], tmp_path)
    names = {p.name for p in tmp_path.glob("*.png")}
    assert {"simplex_pour.png", "simplex_all.png", "noise_noise_angle_deg.png", "density_grid_spacing.png"} <= names
    assert all((tmp_path / n).stat().st_size > 5000 for n in names)


def test_nominal_subset_drops_noise_and_simplex_trials(report, results_dir):
    rows = report.Rows.load([results_dir])
    sub = report.nominal(rows)
    assert np.all(sub["noise_angle_deg"] == 0.0)
    assert not np.isfinite(sub["simplex_index"]).any()
    assert np.all(sub["grid_spacing"] == 0.1)
    assert sub.n == 11 and not math.isnan(sub["completion"].mean())
