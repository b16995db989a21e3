"""experiments/report.py on a tiny synthetic results table with known answers."""

import math
from pathlib import Path

import numpy as np
import pytest

from joinjax.evaluation.cli import simplex_weights
from joinjax.evaluation.results import RowStore

REPORT = Path(__file__).resolve().parents[2] / "experiments" / "report.py"


@pytest.fixture(scope="module")
def report(load_script):
    return load_script(REPORT, "report")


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


def test_wilson_interval_matches_scipy(report):
    from scipy.stats import binomtest

    for k, n in ((0, 10), (1, 10), (5, 10), (19, 20), (30, 30), (3, 7)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert report.wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-9)


@pytest.fixture(scope="module")
def protocol_dir(tmp_path_factory):
    """join vs no_soee on the same seeds of two tasks, a stand-in with adjustments, a teleop
    oracle, and finish times 10 minutes apart."""
    d = tmp_path_factory.mktemp("protocol")
    store = RowStore(d)
    rows = []
    for seed in range(4):
        rows.append(_row(len(rows), "join", "box_lift", seed < 3, seed=seed, success_adjusted=True))
        rows.append(_row(len(rows), "join", "pour", seed < 1, seed=seed, success_adjusted=seed < 2))
        rows.append(_row(len(rows), "no_soee", "box_lift", True, seed=seed, success_adjusted=True))
        rows.append(_row(len(rows), "anygrasp_standin", "pour", False, seed=seed, stage="grasp", reason="wrong part: a/b (3.1 mm)",
                         success_adjusted=seed == 0, adjust_base_distance=0.5 if seed == 0 else None))  # fmt: skip
    rows.append(_row(len(rows), "join", "pour", True, seed=99, success_adjusted=True))  # no no_soee twin
    rows.append(_row(len(rows), "teleop_oracle", "pour", True, seed=0, success_adjusted=True, oracle_executions=5,
                     oracle_bases_tried=2))  # fmt: skip
    for i, r in enumerate(rows):
        r["finished_at"] = f"2026-12-15T08:{10 if i < len(rows) - 1 else 20}:00+00:00"
        r["t_trial"] = 60.0
        store.write(r["key"], r)
    return d


def _cells(text, first):
    for line in text.splitlines():
        c = [x.strip() for x in line.strip("|").split("|")]
        if c[: len(first)] == list(first):
            return c
    raise AssertionError(f"no row {first}")


def test_success_table_has_wilson_intervals_and_the_adjusted_success(report, protocol_dir, tmp_path):
    text = report.report([protocol_dir], tmp_path).read_text()
    c = _cells(text, ("pour", "join"))
    lo, hi = report.wilson(2, 5)
    assert c[2:6] == ["2/5", f"{100 * lo:.0f}–{100 * hi:.0f}%", "3/5", report._ci(3, 5)]
    c = _cells(text, ("pour", "anygrasp_standin"))
    assert c[2] == "0/4" and c[4] == "1/4" and c[10] == "50.00"  # base adjustment (cm) of the one it found
    assert "**1/4**" in _cells(text, ("**overall**", "anygrasp_standin"))[4]


def test_ablation_row_is_paired_with_join_on_the_same_trials(report, protocol_dir, tmp_path):
    text = report.report([protocol_dir], tmp_path).read_text()
    c = _cells(text, ("S_o,ee (end-effector opposition)", "no_soee"))
    # no_soee 4/4 on box_lift seeds 0-3; join on those same trials 3/4: +25 points
    assert c[2:6] == ["4/4", report._ci(4, 4), "3/4", "+25"]
    assert "does it support that end-effector opposition helps" in c[-1]


def test_every_method_gets_a_where_it_failed_table_and_the_oracle_its_cost(report, protocol_dir, tmp_path):
    text = report.report([protocol_dir], tmp_path).read_text()
    for method in ("join", "no_soee", "anygrasp_standin", "teleop_oracle"):
        assert f"**{method}**" in text
    assert "grasp: wrong part: a/b (4)" in text  # reasons grouped without their numbers
    assert _cells(text, ("pour", "1/1"))[2:4] == ["5.00", "2.00"]  # oracle executions, bases tried


def test_sweep_time_comes_from_the_rows(report, protocol_dir):
    rows = report.Rows.load([protocol_dir])
    # first start 08:09 (08:10 minus a 60 s trial), last finish 08:20: 11 minutes
    assert report.sweep_time(rows).startswith("11.0 min wall clock")
    assert f"{rows.n * 60.0 / 60:.1f} min of trials summed" in report.sweep_time(rows)


def test_the_committed_report_is_only_rewritten_when_asked(report, protocol_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(report, "REPO", tmp_path)
    (protocol_dir / "report.md").write_text("committed")
    assert report.main([str(protocol_dir)]) == 0
    assert (protocol_dir / "report.md").read_text() == "committed"
    made = tmp_path / "outputs" / "report" / protocol_dir.name
    assert (made / "report.md").exists() and (made / "success_by_task.png").exists()
    assert report.main([str(protocol_dir), "--out", str(protocol_dir)]) == 0
    assert (protocol_dir / "report.md").read_text().startswith("# joinjax simulated evaluation")


def test_main_plots_are_written(report, protocol_dir, tmp_path):
    report.report([protocol_dir], tmp_path)
    for name in ("success_by_task.png", "failures_by_stage.png", "planner_time.png"):
        assert (tmp_path / name).stat().st_size > 5000, name


def test_pair_table_splits_success_by_pair_of_robots(report, tmp_path_factory, tmp_path):
    """Rows of two pairs (the paper's pair without robot columns, as old rows are, and jaco2 +
    tiago): one row per pair x task with its own k/n and Wilson interval; one pair: no table."""
    d = tmp_path_factory.mktemp("pairs")
    store = RowStore(d)
    outcomes = [("", "", True), ("", "", True), ("", "", False),  # the paper's pair: 2/3
                ("jaco2", "tiago", True), ("jaco2", "tiago", False), ("jaco2", "tiago", False), ("jaco2", "tiago", False)]  # 1/4
    for i, (anchor, complement, ok) in enumerate(outcomes):
        kw = {"anchor": anchor, "complement": complement} if anchor else {}
        store.write(f"p{i:04d}", _row(i, "join", "pour", ok, **kw))
    text = report.report([d], tmp_path).read_text()
    assert "## Success per pair of robots" in text
    lines = {tuple(c.strip() for c in line.strip("|").split("|")[:4]): line for line in text.splitlines() if line.startswith("| ")}
    paper = lines[("kinova_gen3 + stretch3", "pour", "join", "2/3")]
    assert report._ci(2, 3) in paper and "motion: 1" in paper
    other = lines[("jaco2 + tiago", "pour", "join", "1/4")]
    lo, hi = report.wilson(1, 4)
    assert f"{100 * lo:.0f}–{100 * hi:.0f}%" in other and "motion: 3" in other
    assert "**1/4** (25%)" in text and "**2/3** (67%)" in text
    one = report.Rows.load([d])
    assert report.pair_table(one.where(report.robot_pairs(one) == "jaco2 + tiago")) == ""
