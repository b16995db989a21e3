"""Plan every scene of configs/scene/ x seeds with the default planner (`PlannerConfig()`, what
``planner=default`` composes to) and record what a plan chose: the Phase-2 base pose, the grasp
pose, its approach axis and q* (or the error raised).

    python experiments/check_plan_invariance.py record before.npz [--seeds 0 1 2] [--scenes pour ...]
    python experiments/check_plan_invariance.py compare before.npz after.npz

``compare`` exits 1 unless every scene x seed has the same outcome and bitwise-equal arrays
(a refactor that changes no plan). `joinjax.robots` options: ``--anchor`` / ``--complement``
(a pair other than the default only where this revision supports it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

FIELDS = ("base_pose_world", "T_world_grasp", "approach_world", "q_grasp", "q_view")


def record(out: Path, seeds, scenes, robots: dict) -> None:
    from joinjax.errors import JoinError
    from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene
    from joinjax.resources import configs_dir
    from joinjax.scene import build_world

    names = scenes or sorted(p.stem for p in (configs_dir() / "scene").glob("*.yaml"))
    planner = JoinPlanner(PlannerConfig(), **robots)  # `planner=default` of the CLI (tests/test_settings.py)
    rows = {}
    for name in names:
        for seed in seeds:
            key = f"{name}/{seed}"
            try:
                world = build_world(name, seed=seed, **robots) if robots else build_world(name, seed=seed)
                plan = plan_scene(world, planner)
            except JoinError as err:
                rows[key + "/error"] = np.array(f"{type(err).__name__}: {getattr(err, 'counts', '')}")
                print(key, type(err).__name__, getattr(err, "counts", ""), flush=True)
                continue
            for f in FIELDS:
                rows[f"{key}/{f}"] = np.asarray(getattr(plan, f), np.float64)
            print(key, "base", np.round(plan.base_pose_world, 4), "q*", np.round(plan.q_grasp, 4), flush=True)
    np.savez(out, **rows)
    print(f"wrote {out} ({len(rows)} arrays, compiles {planner.compile_count})")


def compare(a: Path, b: Path) -> int:
    A, B = np.load(a), np.load(b)
    keys = sorted(set(A.files) | set(B.files))
    bad = [k for k in keys if k not in A.files or k not in B.files or not np.array_equal(A[k], B[k])]
    cases = sorted({k.rsplit("/", 1)[0] for k in keys})
    for k in bad:
        detail = "missing on one side" if k not in A.files or k not in B.files else f"max |diff| {np.max(np.abs(A[k] - B[k])) if A[k].dtype.kind == 'f' else 'n/a'}"
        print("DIFFERS", k, detail)
    print(f"{len(cases)} scene x seed cases, {len(keys)} arrays: {len(bad)} differ")
    return 1 if bad else 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    r.add_argument("--scenes", nargs="+", default=None)
    r.add_argument("--anchor", default=None)
    r.add_argument("--complement", default=None)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = p.parse_args(argv)
    if args.cmd == "compare":
        return compare(args.a, args.b)
    robots = {k: v for k, v in (("anchor", args.anchor), ("complement", args.complement)) if v}
    record(args.out, args.seeds, args.scenes, robots)
    return 0


if __name__ == "__main__":
    sys.exit(main())
