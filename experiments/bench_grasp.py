"""Benchmark: one Phase-3 solve (`joinjax.grasp.GraspPlanner.solve`), compile once, then warm calls.

    python experiments/bench_grasp.py [--x64] [--repeats 20] [--points 4096] [--seeds 4]

Defaults are the planner's: 64 x 4 candidates, 4 IK seeds, a 4096-point bucket (filled with a
synthetic cloud around the target so every point is valid). Prints the compile time and the
median / min of the warm calls (``block_until_ready``). A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import jax
import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--x64", action="store_true", help="float64 (default: JAX's float32)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--points", type=int, default=4096)
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args()
    if args.x64:
        jax.config.update("jax_enable_x64", True)

    import joinjax
    from joinjax.grasp import GraspConfig, GraspPlanner

    robot = joinjax.load_robot("stretch3")
    planner = GraspPlanner(robot, GraspConfig(point_bucket=args.points, n_seeds=args.seeds))
    target = np.array([0.0, -0.6, 0.9])
    cloud = target + np.random.default_rng(0).normal(scale=0.1, size=(5 * args.points, 3))
    problem = planner.make_problem(target, [0, 0, 1.0], [1.0, 0, 0], cloud, motion_type="balanced")
    t = time.perf_counter()
    jax.block_until_ready(planner.solve(problem))
    compile_s = time.perf_counter() - t
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        jax.block_until_ready(planner.solve(problem))
        times.append(time.perf_counter() - t)
    print(
        f"{platform.processor() or platform.machine()} ({jax.devices()[0].platform}, {len(jax.devices())} dev), "
        f"{'float64' if args.x64 else 'float32'}: {planner.cfg.n_candidates} candidates x {args.seeds} seeds, "
        f"{int(np.sum(np.asarray(problem.valid)))} points; compile {compile_s:.2f} s, warm median "
        f"{1e3 * statistics.median(times):.1f} ms, min {1e3 * min(times):.1f} ms"
    )


if __name__ == "__main__":
    main()
