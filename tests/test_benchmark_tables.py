"""experiments/benchmark.py's bookkeeping (no timing): the targets it derives from a result and the
side-by-side comparison against another revision's JSON, on hand-made results."""

from __future__ import annotations

from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "experiments" / "benchmark.py"


@pytest.fixture(scope="module")
def bench(load_script):
    return load_script(SCRIPT, "_benchmark_script")


def _result(plan_ms, cold_s, cached_s, kernels=(40.0, 20.0), p3_ms=30.0):
    return {
        "environment": {"platform": "cpu", "device": "cpu:cpu", "cpu_count": 2, "processor": "x86_64", "date": "d",
                        "jax": "0", "precision": "float32", "loadavg_start": [1.0, 1.0, 1.0], "git_rev": "abc"},
        "end_to_end": {"ms": plan_ms, "n_phase2": 1, "n_phase3": 1, "timings_ms": {"phase2": 1.0},
                       "kernels_ms": {"phase2": kernels[0], "phase3": kernels[1]},
                       "host_ms": plan_ms - sum(kernels), "host_share": (plan_ms - sum(kernels)) / plan_ms},
        "cold_start": {"no_cache": {"total_s": cold_s}, "cache": {"total_s": cached_s}},
        "phase3": [{"n_candidates": 256, "jax_ms": p3_ms}],
    }  # fmt: skip


def test_host_share_and_cache_ratio_targets(bench):
    t = bench.targets(_result(plan_ms=100.0, cold_s=9.0, cached_s=2.0))
    assert t["host_share"]["value"] == pytest.approx(0.4) and t["host_share"]["met"] is False
    assert t["cold_start_cache_ratio"]["value"] == pytest.approx(2 / 9) and t["cold_start_cache_ratio"]["met"] is True
    t = bench.targets(_result(plan_ms=65.0, cold_s=9.0, cached_s=4.0))
    assert t["host_share"]["met"] is True and t["cold_start_cache_ratio"]["met"] is False


def test_comparison_is_baseline_over_this_run_and_marks_the_targets(bench):
    new, old = _result(plan_ms=50.0, cold_s=6.0, cached_s=2.0, p3_ms=10.0), _result(plan_ms=250.0, cold_s=10.0, cached_s=5.0)
    rows = bench.compare(new, old, "benchmark_old.json", "68ec960")["rows"]
    assert rows["end_to_end"]["speedup"] == pytest.approx(5.0) and rows["end_to_end"]["met"] is True
    assert rows["cold_start"]["speedup"] == pytest.approx(10 / 6) and rows["cold_start"]["met"] is False
    assert rows["phase3_256"]["speedup"] == pytest.approx(3.0) and rows["phase3_256"]["met"] is None  # no target
    assert rows["phase2_1e4"]["speedup"] is None  # neither run measured it
    table = bench.tables({**new, "phase3": [], "cold_start": {}, "comparison": bench.compare(new, old, "benchmark_old.json", "68ec960")})
    assert "Against `68ec960`" in table and "| warm end-to-end plan, default densities | 250 | 50 | 5 | >= 4 | met |" in table


def test_roofline_rows_are_the_counted_work_per_candidate_and_its_rate(bench):
    rf = {"pair_flops": {"box": 41.0, "capsule": 37.0},
          "phase2": {"n_candidates": 1000, "counted_flops_per_candidate": 2.0e6, "counted": {"distances": 2.0e6},
                     "xla_flops_per_candidate": 2.5e6, "xla_bytes_per_candidate": 4.0e5, "warm_ms": 100.0,
                     "achieved_gflop_s": 20.0},
          "phase3": {"n_candidates": 256, "counted_flops_per_candidate": 3.0e5, "counted": {"a": 1.0e5, "b": 2.0e5},
                     "xla_flops_per_candidate": 2.0e5, "xla_bytes_per_candidate": 1.0e5}}  # fmt: skip
    table = bench.tables({**_result(plan_ms=50.0, cold_s=6.0, cached_s=2.0), "phase3": [], "cold_start": {}, "roofline": rf})
    assert "| phase2 | 1000 | 2.00e+06 | distances 2.00e+06 | 2.50e+06 | 4.00e+05 | 100 | 20 |" in table, table
    assert "| phase3 | 256 | 3.00e+05 | a 1.00e+05, b 2.00e+05 | 2.00e+05 | 1.00e+05 | - | - |" in table, table
    assert "sphere-box pair 41 FLOP, sphere-capsule 37" in table
