"""Benchmark: the JAX planner against its numpy + Pinocchio reference (`joinjax.reference`), side by side.

    python experiments/benchmark.py [--max-phase2 1e6] [--chunk 16384] [--repeats 5] [--x64]
                                    [--only phase2,phase3,end_to_end,weight_sweep,cold_start,recompiles,ablations]
                                    [--scene pour --seed 0] [--out-dir DIR] [--out FILE] [--docs FILE]

Measured in one run, on one simulated scene (`joinjax.scene.build_world`), with the problems the
`joinjax.planner.JoinPlanner` builds for it (captured on a first plan):

* phase2: Phase-2 throughput (candidates / s) for grids of 1e3 .. ``--max-phase2`` candidates
  (extent 1 m, spacing / headings swept). Grids above ``--chunk`` candidates are evaluated in
  fixed-size chunks with `lax.map` (the planner's own jitted call below). The reference runs
  the whole grid up to ``--ref-full`` candidates and an even-strided sample of ``--ref-sample``
  above, its per-candidate cost extrapolated (marked ``extrapolated``);
* phase3: Phase-3 latency for N x M = 256, 1024, 4096 candidates (M = 4 rolls);
* end_to_end: `JoinPlanner.plan` at the default densities, warm, with the annotations and
  the close view replayed (so it times the planner, not the oracle or the renderer);
* cold_start: a fresh interpreter: import + build + first plan, without and with JAX's
  persistent compilation cache (a first run fills a new cache, a second one is timed);
* recompiles: compilations across 10 scenes of the same buckets (the planner's jitted phases
  by ``_cache_size()``, every XLA compilation by JAX's compile log);
* weight_sweep: the best Phase-2 pose of ``--sweep-divisions`` simplex weight vectors (1035 at
  44) and of ``--sweep-densities`` sub-grid densities in one jitted call (`joinjax.weight_sweep`),
  against Phase 2 planned once per weight vector (``--sweep-sample`` of them timed, the rest
  extrapolated; their choices checked against the sweep's);
* ablations: Phase 2 / Phase 3 at the default densities with parts switched off (by config
  where possible, else by substituting a kernel for this run), to show what bounds them.

Every time is a median over repeats (``block_until_ready``); the load average is recorded,
since other work on the machine moves the numbers. Writes JSON (machine, device, versions,
rows, ratios, targets) and the markdown tables of the run into the run's folder,
``outputs/bench/<date>_<time>/`` (``--out-dir``), leaving the committed results alone;
``--out experiments/results/benchmark_<platform>.json --docs docs/benchmarks.md`` updates those
(the docs' generated part is rewritten from every benchmark JSON in the folder of ``--out``).
Pure CLI, no display; for a GPU run e.g. ``--max-phase2 1e8 --chunk 262144``. ``main(argv)``
is the entry point (``joinjax bench`` calls it).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import pickle
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SECTIONS = ("phase2", "phase3", "end_to_end", "roofline", "weight_sweep", "cold_start", "recompiles", "ablations")
#: grid shapes per decade: (spacing m, headings) at extent 1 m -> n_xy^2 * headings candidates
GRIDS = {3: (0.2, 8), 4: (0.1, 24), 5: (0.05, 60), 6: (0.02, 98), 7: (0.01, 248), 8: (0.004, 398)}
TARGETS = {
    "cpu": {
        "phase2_speedup": (">=", 50.0, "JAX Phase 2 vs reference (min over grids >= 1e4)"),
        "phase3_speedup": (">=", 20.0, "JAX Phase 3 vs reference (256 candidates)"),
        "end_to_end_ms": ("<=", 50.0, "end-to-end plan, warm, default densities (ms)"),
        "host_share": ("<=", 0.10, "host work outside the two compiled phase calls, share of the warm plan"),
        "cold_start_s": ("<=", 10.0, "cold start: import + first plan (s)"),
        "cold_start_cached_s": ("<=", 3.0, "cold start with the persistent compilation cache (s)"),
        "cold_start_cache_ratio": ("<=", 1 / 3, "cold start with the cache / without it"),
        "recompiles_after_first": ("<=", 0, "phase recompiles over 10 scenes after the first"),
        "weight_sweep_speedup": (">=", 100.0, "weight sweep (>= 1000 weights) in one call vs Phase-2 plans one by one"),
    },
    "gpu": {
        "phase2_throughput": (">=", 1e8, "Phase-2 candidates / s (max over grids)"),
        "phase3_256_ms": ("<=", 3.0, "Phase 3, 256 candidates (ms)"),
        "recompiles_after_first": ("<=", 0, "phase recompiles over 10 scenes after the first"),
    },
}


# ============================================================================ helpers
def median_time(fn, repeats: int, budget_s: float = 60.0) -> tuple[float, list[float]]:
    """Median wall time of ``fn()`` over ``repeats`` calls (fewer if they exceed ``budget_s``)."""
    import jax

    times = []
    start = time.perf_counter()
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget_s:
            break
    return statistics.median(times), times


def first_call(fn) -> float:
    import jax

    t0 = time.perf_counter()
    jax.block_until_ready(fn())
    return time.perf_counter() - t0


def grid_config(n: float, base=None):
    """A `BasePoseConfig` of about ``n`` candidates (extent 1 m; decades from ``GRIDS``)."""
    from joinjax.base_pose import BasePoseConfig

    decade = int(round(math.log10(n)))
    if decade in GRIDS and abs(math.log10(n) - decade) < 1e-9:
        spacing, headings = GRIDS[decade]
    else:  # anything else: ~n^(1/3) headings, an odd n_xy
        headings = max(4, int(round(n ** (1 / 3))))
        n_xy = 2 * int(round((math.sqrt(n / headings) - 1) / 2)) + 1
        spacing = 2.0 / (n_xy - 1)
    return replace(base or BasePoseConfig(), extent=1.0, spacing=spacing, n_headings=headings)


def _revision() -> dict:
    """The code that made the numbers (`joinjax.evaluation.results.git_state`)."""
    from joinjax.evaluation.results import git_state

    rev, dirty = git_state(REPO)
    return {"git_rev": rev, "git_dirty": dirty}


def environment(args) -> dict:
    import jax
    import mujoco

    import joinjax

    dev = jax.devices()[0]
    try:
        import pinocchio

        pin_version = pinocchio.__version__
    except ImportError:
        pin_version = None
    return {
        "machine": platform.node(), "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(), "platform": dev.platform, "device": f"{dev.platform}:{dev.device_kind}",
        "n_devices": len(jax.devices()), "python": platform.python_version(), "jax": jax.__version__,
        "jaxlib": getattr(jax.lib, "__version__", jax.__version__), "mujoco": mujoco.__version__,
        "pinocchio": pin_version, "numpy": __import__("numpy").__version__, "joinjax": joinjax.__version__,
        "x64": bool(jax.config.jax_enable_x64), "precision": "float64" if jax.config.jax_enable_x64 else "float32",
        "reference_precision": "float64", "date": time.strftime("%Y-%m-%d %H:%M:%S"), **_revision(),
        "loadavg_start": os.getloadavg(), "argv": sys.argv[1:],
    }  # fmt: skip


def has_pinocchio() -> bool:
    try:
        import pinocchio  # noqa: F401

        return True
    except ImportError:
        return False


class Replay:
    """An annotator that answers with recorded annotations: the wide view's, then the close view's."""

    def __init__(self, wide, refined):
        self.wide, self.refined = wide, refined

    def annotate(self, image_rgb, task, *, refine_description=None):
        return self.refined if refine_description is not None else self.wide


# ============================================================================ the scene
class Context:
    """A scene planned once by a default `JoinPlanner`, with what it built on the way captured:
    the Phase-2 and Phase-3 problems, the observations and the annotations (for replay)."""

    def __init__(self, scene: str, seed: int):
        from joinjax.planner import JoinPlanner
        from joinjax.scene import OracleAnnotator, build_world

        self.scene, self.seed = scene, seed
        self.world = build_world(scene, seed=seed)
        self.planner = JoinPlanner()
        self.captured = {}
        _spy(self.planner, self.captured)
        oracle = OracleAnnotator(self.world)
        views = {}

        def close_view(q):
            views["close"] = self.world.observe(q)
            return views["close"]

        self.obs = self.world.observe()
        self.obstacles = self.world.collision_world(include_target=True)
        t0 = time.perf_counter()
        self.plan = self.planner.plan(self.obs, obstacles=self.obstacles, close_view=close_view, annotator=oracle)
        self.first_plan_s = time.perf_counter() - t0
        self.close_obs = views["close"]
        self.wide_annotation = self.plan.extras["annotation"]
        self.refined_annotation = self.plan.extras["refined_annotation"]
        self.phase2_problem = self.captured["phase2"]
        self.phase3_problem = self.captured["phase3"]

    def replay(self) -> Replay:
        return Replay(self.wide_annotation, self.refined_annotation)

    def plan_again(self, planner=None):
        planner = planner or self.planner
        return planner.plan(self.obs, obstacles=self.obstacles, close_view=lambda q: self.close_obs,
                            annotator=self.replay())  # fmt: skip

    def dump(self, path: Path) -> None:
        """What a fresh process needs to plan this scene without building it (cold start)."""
        with open(path, "wb") as f:
            pickle.dump({"obs": self.obs, "obstacles": self.obstacles, "close_obs": self.close_obs,
                         "wide": self.wide_annotation, "refined": self.refined_annotation}, f)  # fmt: skip


def _spy(planner, captured: dict) -> None:
    """Record the problem each phase is asked to plan and how long its compiled call took inside
    the plan, result read included (``captured["in_plan_s"][phase]``, the last call's; instance
    attributes shadow the methods)."""
    for phase, key in ((planner.phase2, "phase2"), (planner.phase3, "phase3")):
        def plan(problem, _plan=phase.plan, _key=key):
            captured[_key] = problem
            t0 = time.perf_counter()
            out = _plan(problem)  # it reads the result (best index, counts): the kernel has finished
            captured.setdefault("in_plan_s", {})[_key] = time.perf_counter() - t0
            return out

        phase.plan = plan


# ============================================================================ Phase 2
def chunked_phase2(stretch, cfg, chunk: int):
    """Phase 2 over the whole grid in fixed chunks (`lax.map` of the vmapped kernel), returning
    what `solve_base_pose` returns (every candidate's arrays, the argmax, the count)."""
    import jax
    import jax.numpy as jnp

    from joinjax import base_pose

    n = cfg.n_candidates
    n_chunks = -(-n // chunk)

    def solve(problem):
        grid = base_pose.candidate_grid(problem.p_world_target, problem.T_world_anchor, cfg)
        pad = n_chunks * chunk - n
        padded = jnp.concatenate([grid, jnp.repeat(grid[-1:], pad, axis=0)]) if pad else grid
        ev = jax.lax.map(lambda c: jax.vmap(lambda pose: base_pose._evaluate_candidate(stretch, cfg, problem, pose))(c),
                         padded.reshape(n_chunks, chunk, 3))  # fmt: skip
        ev = jax.tree.map(lambda a: a.reshape((n_chunks * chunk,) + a.shape[2:])[:n], ev)
        feasible = ev.removed_by == 0
        score = jnp.where(feasible, ev.score, -jnp.inf)
        return base_pose.BasePoseResult(
            candidates=grid, score=score, s_d=ev.s_d, s_oee=ev.s_oee, s_obase=ev.s_obase, removed_by=ev.removed_by,
            q_reach=ev.q_view, reach_err=ev.reach_err, d_footprint=ev.d_footprint, d_arm=ev.d_arm,
            best=jnp.argmax(score), feasible_count=jnp.sum(feasible),
        )  # fmt: skip

    return jax.jit(solve)


def reference_sample(n: int, ref_full: int, ref_sample: int):
    """Candidate indices the reference times: all up to ``ref_full``, else an even stride."""
    import numpy as np

    return np.arange(n) if n <= ref_full else np.unique(np.linspace(0, n - 1, ref_sample).round().astype(int))


def reference_phase2_cost(cfg, problem, idx, ref_repeats: int, ref_robot):
    """(seconds per candidate, reference result) of the reference on the grid rows ``idx``."""
    import numpy as np

    from joinjax.reference import ReferenceBasePose, candidate_grid

    ref = ReferenceBasePose(cfg, ref_robot, diagnostics=False)
    poses = candidate_grid(np.asarray(problem.p_world_target, np.float64), np.asarray(problem.T_world_anchor, np.float64),
                           cfg, idx)  # fmt: skip
    per, out = [], None
    for _ in range(ref_repeats):
        t0 = time.perf_counter()
        out = ref(problem, poses)
        per.append((time.perf_counter() - t0) / len(idx))
    return statistics.median(per), out


def bench_phase2(ctx: Context, args, ref_robot) -> list[dict]:
    import jax
    import numpy as np

    from joinjax.base_pose import BasePosePlanner, complement_model

    robot = ctx.planner.complement
    problem = ctx.phase2_problem
    stretch = complement_model(robot)
    rows = []
    sizes = [float(s) for s in args.sizes.split(",")] if args.sizes else \
        [10.0**d for d in range(3, int(round(math.log10(args.max_phase2))) + 1)]  # fmt: skip
    for size in sizes:
        jax.clear_caches()  # drop the previous grid's executables (memory on large grids)
        cfg = grid_config(size, ctx.planner.config.base_pose)
        n = cfg.n_candidates
        chunked = n > args.chunk
        if chunked:
            fn = chunked_phase2(stretch, cfg, args.chunk)
        else:
            planner = BasePosePlanner(robot, cfg)
            fn = planner.solve
        compile_s = first_call(lambda: fn(problem))
        warm, times = median_time(lambda: fn(problem), args.repeats, args.budget_s)
        result = fn(problem)
        row = {
            "target_size": size, "n_candidates": n, "spacing": cfg.spacing, "n_headings": cfg.n_headings,
            "n_xy": cfg.n_xy, "chunked": chunked, "chunk": args.chunk if chunked else None,
            "jax_compile_s": compile_s, "jax_s": warm, "jax_times_s": times, "jax_throughput": n / warm,
            "jax_us_per_candidate": warm / n * 1e6, "feasible": int(result.feasible_count), "best": int(result.best),
        }  # fmt: skip
        if ref_robot is not None and n <= args.ref_max:
            idx = reference_sample(n, args.ref_full, args.ref_sample)
            per, ref = reference_phase2_cost(cfg, problem, idx, args.ref_repeats, ref_robot)
            agree = float(np.mean(np.asarray(result.removed_by[jax.numpy.asarray(idx)]) == ref.removed_by))
            row.update({
                "ref_us_per_candidate": per * 1e6, "ref_candidates_timed": len(idx), "ref_extrapolated": len(idx) < n,
                "ref_s": per * n, "ref_throughput": 1.0 / per, "speedup": per * n / warm,
                "verdict_agreement": agree,  # JAX (its precision) vs the float64 reference, timed candidates
            })  # fmt: skip
        rows.append(row)
        print(_fmt_p2(row), flush=True)
    return rows


def _fmt_p2(r):
    s = (f"phase2 n={r['n_candidates']:>10d} ({r['n_xy']}^2 x {r['n_headings']}{', chunked' if r['chunked'] else ''}) "
         f"compile {r['jax_compile_s']:6.1f} s  jax {r['jax_s'] * 1e3:10.1f} ms  {r['jax_throughput']:12.0f} cand/s")
    if "speedup" in r:
        s += (f"  ref {r['ref_us_per_candidate']:7.0f} us/cand{' (extrapolated)' if r['ref_extrapolated'] else ''}"
              f"  x{r['speedup']:.1f}")
    return s


# ============================================================================ Phase 3
def bench_phase3(ctx: Context, args, use_ref: bool) -> list[dict]:
    import numpy as np

    from joinjax.grasp import GraspPlanner

    robot = ctx.planner.complement
    problem = ctx.phase3_problem
    base = ctx.planner.config.grasp
    rows = []
    for K in (int(k) for k in args.phase3_sizes.split(",")):
        cfg = replace(base, n_directions=K // base.n_rolls)
        planner = GraspPlanner(robot, cfg)
        compile_s = first_call(lambda: planner.solve(problem))
        warm, times = median_time(lambda: planner.solve(problem), max(args.repeats, 10), args.budget_s)
        row = {"n_candidates": cfg.n_candidates, "n_directions": cfg.n_directions, "n_rolls": cfg.n_rolls,
               "n_seeds": cfg.n_seeds, "point_bucket": cfg.point_bucket, "jax_compile_s": compile_s,
               "jax_ms": warm * 1e3, "jax_times_ms": [t * 1e3 for t in times]}  # fmt: skip
        if use_ref:
            from joinjax.reference import ReferenceGrasp, ReferenceGraspModel

            ref = ReferenceGrasp(cfg, ReferenceGraspModel(cfg), diagnostics=False)
            idx = None if K <= args.ref_grasp_full else np.unique(np.linspace(0, K - 1, args.ref_grasp_full).round().astype(int))
            timed = K if idx is None else len(idx)
            per = []
            for _ in range(args.ref_repeats):
                t0 = time.perf_counter()
                ref(problem, idx)
                per.append((time.perf_counter() - t0) / timed)
            per = statistics.median(per)
            row.update({"ref_ms": per * K * 1e3, "ref_us_per_candidate": per * 1e6, "ref_candidates_timed": timed,
                        "ref_extrapolated": idx is not None, "speedup": per * K / warm})  # fmt: skip
        rows.append(row)
        print(f"phase3 K={K:5d}  compile {compile_s:6.1f} s  jax {warm * 1e3:8.2f} ms"
              + (f"  ref {row['ref_ms']:9.1f} ms{' (extrapolated)' if row['ref_extrapolated'] else ''}  x{row['speedup']:.1f}"
                 if use_ref else ""), flush=True)  # fmt: skip
    return rows


# ============================================================================ end to end
def bench_end_to_end(ctx: Context, args, phase2_rows, phase3_rows) -> dict:
    ctx.plan_again()  # warm
    totals, parts, hosts, in_plan = [], [], [], []
    for _ in range(max(args.repeats, 10)):
        t0 = time.perf_counter()
        plan = ctx.plan_again()
        totals.append(time.perf_counter() - t0)
        parts.append(plan.timings)
        calls = dict(ctx.captured["in_plan_s"])
        in_plan.append(calls)
        hosts.append(totals[-1] - sum(calls.values()))  # this plan's time outside the two compiled calls
    keys = parts[0].keys()
    # the two jitted kernels alone on this plan's own problems: what is left of the plan is host work
    import jax

    planner = ctx.planner
    kernels = {name: median_time(lambda ph=phase, pb=problem: jax.block_until_ready(ph.solve(pb)), max(args.repeats, 10),
                                 args.budget_s)[0] * 1e3
               for name, phase, problem in (("phase2", planner.phase2, ctx.phase2_problem),
                                            ("phase3", planner.phase3, ctx.phase3_problem))}  # fmt: skip
    row = {
        "scene": ctx.scene, "seed": ctx.seed, "n_phase2": ctx.planner.config.base_pose.n_candidates,
        "n_phase3": ctx.planner.config.grasp.n_candidates, "ms": statistics.median(totals) * 1e3,
        "times_ms": [t * 1e3 for t in totals],
        "timings_ms": {k: statistics.median(p[k] for p in parts) * 1e3 for k in keys},
        "first_plan_s": ctx.first_plan_s, "kernels_ms": kernels,
        "in_plan_kernels_ms": {k: statistics.median(c[k] for c in in_plan) * 1e3 for k in in_plan[0]},
    }  # fmt: skip
    # host work: each plan's wall time minus the two phases' compiled calls timed inside that plan
    # (dispatch and result reads count as the call's), the median over the plans; the kernels
    # alone (``kernels_ms``, run back to back) are faster than inside a plan, so subtracting them
    # from the median plan overstates the host work or, on a noisy machine, gives a negative one
    row["host_ms"] = statistics.median(hosts) * 1e3
    row["host_share"] = statistics.median(h / t for h, t in zip(hosts, totals, strict=True))
    # the reference's end to end: its per-candidate costs at the default densities (Phase 1,
    # deprojection and the cloud transform are the planner's own numpy, shared)
    n2 = row["n_phase2"]
    p2 = min((r for r in phase2_rows if "ref_us_per_candidate" in r), key=lambda r: abs(r["n_candidates"] - n2), default=None)
    p3 = next((r for r in phase3_rows if r["n_candidates"] == row["n_phase3"] and "ref_ms" in r), None)
    if p2 and p3:
        shared = row["ms"] - row["timings_ms"].get("phase2", 0) - row["timings_ms"].get("phase3", 0)
        row["ref_ms_estimated"] = p2["ref_us_per_candidate"] * 1e-3 * n2 + p3["ref_ms"] + shared
        row["speedup_estimated"] = row["ref_ms_estimated"] / row["ms"]
    print(f"end to end ({ctx.scene}): {row['ms']:.1f} ms warm median; "
          + ", ".join(f"{k} {v:.1f}" for k, v in row["timings_ms"].items())
          + f"; kernels alone {' + '.join(f'{v:.1f}' for v in kernels.values())} ms, inside the plan "
          + f"{' + '.join(f'{v:.1f}' for v in row['in_plan_kernels_ms'].values())} ms, host {row['host_ms']:.1f} ms "
          + f"({row['host_share']:.0%})", flush=True)
    return row


# ============================================================================ weight sweep
def _flops(fn, *args) -> float:
    """XLA's FLOP count of ``jit(fn)(*args)`` (its cost model; exact for a loop-free program)."""
    import jax

    cost = jax.jit(fn).lower(*args).compile().cost_analysis()
    return float((cost[0] if isinstance(cost, (list, tuple)) else cost).get("flops", math.nan))


def bench_roofline(ctx: Context, end_to_end=None) -> dict:
    """The work of the two kernels per candidate at the default densities, counted from the model:
    the signed distances (spheres x the bucket's primitives, every one evaluated: the padding
    too) at XLA's FLOP count of one sphere-box / sphere-capsule pair, and Phase 3's point test at
    XLA's count of one candidate's `gripper_collision` (the arm distances of both phases scaled by
    the fraction of the candidates that reach them: they run on the survivors of the earlier
    filters only, `joinjax.batching.map_where`); with XLA's cost model of each whole
    compiled kernel (it counts a loop body once: the IK iterations and chunk loops are not
    multiplied, so it is a lower bound) and the achieved rate of the counted work at the
    end-to-end section's kernel times."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from joinjax.collision import CollisionWorld, robot_world_distance
    from joinjax.grasp import gripper_collision

    planner = ctx.planner
    f = jnp.result_type(float)
    cast = lambda w: jax.tree.map(lambda a: jnp.asarray(a, f) if np.issubdtype(np.asarray(a).dtype, np.floating) else jnp.asarray(a), w)  # noqa: E731
    pair = {}
    for kind, w in (("box", CollisionWorld.build(boxes=[(np.zeros(3), np.eye(3), np.ones(3), 0)])),
                    ("capsule", CollisionWorld.build(capsules=[(np.zeros(3), np.ones(3), 0.1, 0)]))):  # fmt: skip
        pair[kind] = _flops(lambda c, r, w: robot_world_distance(c, r, w)[0], jnp.zeros((1, 3), f), jnp.ones(1, f), cast(w))

    def prim_flops(world) -> float:  # one sphere against every primitive of a (padded) world
        return world.n_boxes * pair["box"] + world.n_capsules * pair["capsule"]

    p2, p3 = ctx.phase2_problem, ctx.phase3_problem
    m2, m3, g = planner.phase2.model, planner.phase3.model, planner.config.grasp
    n_foot, n_arm2, n_arm3 = len(m2.footprint.radius), len(m2.arm.radius), len(m3.arm.radius)
    # filter 4's configurations: q* (and raised by each lift offset), plus the pre-grasp
    arm_configs = (len(g.arm_check_lifts) if m3.lift_idx is not None else 1) + (g.arm_check_standoff > 0)
    gripper = _flops(lambda R, p, pts, ok: gripper_collision(m3.gripper, g.collision_margin, R, p, pts, ok),
                     jnp.eye(3, dtype=f), jnp.zeros(3, f), jnp.asarray(p3.points), jnp.asarray(p3.valid))  # fmt: skip
    # the arm stages run on the survivors of the earlier filters only (`joinjax.batching.map_where`):
    # their work per candidate of the grid is scaled by the fraction that reaches them
    removed2 = np.asarray(planner.phase2.solve(p2).removed_by)
    removed3 = np.asarray(planner.phase3.solve(p3).removed_by)
    viewed2 = float(np.mean(~np.isin(removed2, (1, 2))))
    armed3 = float(np.mean(~np.isin(removed3, (1, 2, 3))))
    staged3 = float(np.mean(removed3 != 1))  # filters 2-5 (`grasp.grasp_stage`) where filter 1 passes
    # Phase 2's footprint is culled (`collision.robot_world_distance_culled`): the clusters' bounds
    # against every primitive, the spheres against the k nearest boxes and capsules, and the whole
    # world on the candidates whose result the bound does not certify (`footprint_uncertified`)
    from joinjax import base_pose

    cfg2, k = planner.phase2.cfg, planner.phase2.cfg.footprint_cull
    if k:
        reach = jax.jit(lambda pr: jax.vmap(lambda pose: base_pose._reach_stage(m2, cfg2, pr, pose, cull=True))(
            base_pose.candidate_grid(pr.p_world_target, pr.T_world_anchor, cfg2)))(p2)  # fmt: skip
        unsure2 = float(np.mean(~np.asarray(reach.foot_sure)))
        nb, nc = min(k, p2.obstacles.n_boxes), min(k, p2.obstacles.n_capsules)
        footprint = {f"footprint bounds ({len(m2.footprint_clusters)} clusters)": len(m2.footprint_clusters) * prim_flops(p2.obstacles),
                     f"footprint vs the {k} nearest boxes and capsules": n_foot * (nb * pair["box"] + nc * pair["capsule"]),
                     f"footprint vs the whole world ({unsure2:.1%} not certified)": unsure2 * n_foot * prim_flops(p2.obstacles)}  # fmt: skip
    else:
        footprint = {"footprint distances": n_foot * prim_flops(p2.obstacles)}
    counted = {
        "phase2": {**footprint,
                   f"arm distances ({viewed2:.1%} reach them)": viewed2 * n_arm2 * prim_flops(p2.obstacles)},
        "phase3": {"gripper vs cloud": gripper,
                   f"arm distances ({armed3:.1%} reach them)": armed3 * n_arm3 * arm_configs * prim_flops(p3.world),
                   f"base at q* ({staged3:.1%} reach it)": staged3 * n_foot * prim_flops(p3.obstacles)},
    }  # fmt: skip
    out = {"pair_flops": pair, "survivor_fraction": {"phase2": viewed2, "phase3": armed3, "phase3_ik": staged3}}
    for name, phase, problem, n in (("phase2", planner.phase2, p2, planner.config.base_pose.n_candidates),
                                    ("phase3", planner.phase3, p3, g.n_candidates)):  # fmt: skip
        cost = phase._solve.lower(phase.model, phase.cfg, problem).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, (list, tuple)) else cost
        per = sum(counted[name].values())
        row = {"n_candidates": n, "counted_flops_per_candidate": per, "counted": counted[name],
               "xla_flops_per_candidate": float(cost.get("flops", math.nan)) / n,
               "xla_bytes_per_candidate": float(cost.get("bytes accessed", math.nan)) / n}  # fmt: skip
        ms = ((end_to_end or {}).get("kernels_ms") or {}).get(name)
        if ms:
            row.update({"warm_ms": ms, "achieved_gflop_s": per * n / ms / 1e6})
        out[name] = row
        print(f"roofline {name}: {per:.3g} FLOP per candidate counted ("
              + ", ".join(f"{k} {v:.3g}" for k, v in counted[name].items())
              + f"); XLA's model {row['xla_flops_per_candidate']:.3g} FLOP, {row['xla_bytes_per_candidate']:.3g} bytes"
              + (f"; {row['achieved_gflop_s']:.1f} GFLOP/s achieved" if ms else ""), flush=True)  # fmt: skip
    return out


def sweep_strides(cfg, n: int) -> list[tuple[int, int]]:
    """Up to ``n`` (k_xy, k_heading) sub-grid strides of ``cfg``'s grid, finest first."""
    ks_xy = [k for k in range(1, cfg.n_xy) if (cfg.n_xy - 1) % k == 0 and (cfg.n_xy - 1) // k >= 2]
    ks_h = [k for k in range(1, cfg.n_headings + 1) if cfg.n_headings % k == 0]
    pairs = sorted(((a, b) for a in ks_xy for b in ks_h), key=lambda p: (p[0] * p[0] * p[1], p))
    return pairs[:n]


def bench_weight_sweep(ctx: Context, args, end_to_end=None) -> dict:
    """The sweep in one call vs Phase 2 planned per weight vector at the full density only (the
    sweep's coarser densities come on top: the ratio is conservative)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from joinjax.weight_sweep import WeightSweeper, density_masks, simplex_weights

    phase2 = ctx.planner.phase2
    problem = ctx.phase2_problem
    weights = simplex_weights(args.sweep_divisions)
    strides = sweep_strides(phase2.cfg, args.sweep_densities)
    masks = density_masks(phase2.cfg, strides)
    sweeper = WeightSweeper(phase2)
    compile_s = first_call(lambda: sweeper(problem, weights, masks))
    warm, times = median_time(lambda: sweeper(problem, weights, masks), args.repeats, args.budget_s)
    result, sweep = sweeper(problem, weights, masks)
    best = np.asarray(sweep.best)  # [D, W]; row 0 is the full grid (stride (1, 1))
    # Phase 2 planned once per weight vector, on a sample of the weights (the rest extrapolated)
    sample = np.unique(np.linspace(0, len(weights) - 1, min(args.sweep_sample, len(weights))).round().astype(int))
    phase2.plan(replace(problem, weights=jnp.asarray(weights[0], problem.weights.dtype)))  # warm
    per, agree = [], []
    for k in sample:
        wk = replace(problem, weights=jnp.asarray(weights[k], problem.weights.dtype))
        t0 = time.perf_counter()
        planned = jax.device_get(phase2.plan(wk))
        per.append(time.perf_counter() - t0)
        agree.append(int(planned.best) == int(best[0, k]))
    one_by_one_s = statistics.median(per) * len(weights)
    row = {
        "n_weights": len(weights), "n_densities": len(strides), "strides": strides,
        "n_candidates": phase2.cfg.n_candidates, "candidates_per_density": masks.sum(axis=1).tolist(),
        "compile_s": compile_s, "sweep_ms": warm * 1e3, "sweep_times_ms": [t * 1e3 for t in times],
        "plan_ms": statistics.median(per) * 1e3, "plans_timed": len(sample),
        "one_by_one_s_extrapolated": one_by_one_s, "speedup": one_by_one_s / warm,
        "agreement_sampled": float(np.mean(agree)), "distinct_choices": int(len(np.unique(best[0]))),
    }  # fmt: skip
    if end_to_end:
        row["end_to_end_one_by_one_s"] = end_to_end["ms"] * 1e-3 * len(weights)
        row["speedup_vs_end_to_end"] = row["end_to_end_one_by_one_s"] / warm
    print(f"weight sweep: {len(weights)} weights x {len(strides)} densities in one call {warm * 1e3:.1f} ms "
          f"(compile {compile_s:.1f} s); Phase 2 one by one {row['plan_ms']:.1f} ms each -> "
          f"{one_by_one_s:.1f} s (extrapolated from {len(sample)}), x{row['speedup']:.0f}; "
          f"same choice on {np.mean(agree):.0%} of the timed weights", flush=True)  # fmt: skip
    return row


# ============================================================================ cold start
def cold_child(args) -> None:
    """In a fresh interpreter: import, build the planner, plan once (compiling), plan again."""
    t_start = time.perf_counter()
    import jax

    if args.x64:
        jax.config.update("jax_enable_x64", True)
    if args.cache:
        jax.config.update("jax_compilation_cache_dir", args.cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    from joinjax.planner import JoinPlanner

    t_import = time.perf_counter()
    with open(args.cold_child, "rb") as f:
        d = pickle.load(f)
    t_load = time.perf_counter()
    planner = JoinPlanner()
    t_build = time.perf_counter()
    replay = Replay(d["wide"], d["refined"])
    planner.plan(d["obs"], obstacles=d["obstacles"], close_view=lambda q: d["close_obs"], annotator=replay)
    t_first = time.perf_counter()
    planner.plan(d["obs"], obstacles=d["obstacles"], close_view=lambda q: d["close_obs"], annotator=replay)
    t_second = time.perf_counter()
    print("COLD " + json.dumps({
        "import_s": t_import - t_start, "build_s": t_build - t_load, "first_plan_s": t_first - t_build,
        "second_plan_s": t_second - t_first,
        "total_s": (t_import - t_start) + (t_build - t_load) + (t_first - t_build),
    }))  # fmt: skip


def bench_cold_start(ctx: Context, args) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = Path(tmp) / "inputs.pkl"
        ctx.dump(inputs)
        cache = Path(tmp) / "jax_cache"
        runs = [("no_cache", None), ("cache_fill", cache), ("cache", cache)]
        for name, cache_dir in runs:
            cmd = [sys.executable, str(Path(__file__).resolve()), "--cold-child", str(inputs)]
            cmd += ["--x64"] if args.x64 else []
            cmd += ["--cache", str(cache_dir)] if cache_dir else []
            env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(REPO))
            wall = time.perf_counter() - t0
            line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("COLD ")), None)
            if proc.returncode != 0 or line is None:
                out[name] = {"error": (proc.stderr or proc.stdout)[-2000:]}
                print(f"cold start {name}: FAILED\n{out[name]['error']}", flush=True)
                continue
            out[name] = {**json.loads(line[5:]), "process_wall_s": wall}
            if cache_dir:
                out[name]["cache_files"] = sum(1 for _ in Path(cache_dir).rglob("*") if _.is_file())
            r = out[name]
            print(f"cold start {name:10s}: import {r['import_s']:5.1f} s  build {r['build_s']:5.1f} s  "
                  f"first plan {r['first_plan_s']:5.1f} s  -> {r['total_s']:5.1f} s (process {wall:5.1f} s); "
                  f"second plan {r['second_plan_s'] * 1e3:.0f} ms", flush=True)  # fmt: skip
    return out


# ============================================================================ recompiles
class CompileLog(logging.Handler):
    """Counts JAX's "Finished XLA compilation of <name>" log records (jax_log_compiles)."""

    def __init__(self):
        super().__init__(logging.DEBUG)
        self.names = []

    def emit(self, record):
        msg = record.getMessage()
        if msg.startswith("Finished XLA compilation of "):
            self.names.append(msg[len("Finished XLA compilation of "):].split(" in ")[0])


def bench_recompiles(ctx: Context, args) -> dict:
    import jax

    from joinjax.planner import JoinPlanner
    from joinjax.scene import OracleAnnotator, build_world, scene_names

    planner = JoinPlanner()
    log = CompileLog()
    jax_logger = logging.getLogger("jax")
    old_level, old_flag = jax_logger.level, jax.config.jax_log_compiles
    rows = []
    candidates = [(name, seed) for seed in range(3) for name in scene_names()]
    try:
        for name, seed in candidates:
            if len(rows) >= args.n_scenes:
                break
            try:
                world = build_world(name, seed=seed)
                obs = world.observe()
                obstacles = world.collision_world(include_target=True)
            except Exception as err:  # noqa: BLE001 (a scene that does not build is skipped, and said so)
                print(f"recompiles: {name} seed {seed} skipped ({type(err).__name__}: {err})", flush=True)
                continue
            before, n_log = planner.compile_count, len(log.names)
            jax_logger.addHandler(log)
            jax_logger.setLevel(logging.DEBUG)
            jax.config.update("jax_log_compiles", True)
            t0 = time.perf_counter()
            status = "ok"
            try:
                planner.plan(obs, obstacles=obstacles, close_view=world.observe, annotator=OracleAnnotator(world))
            except Exception as err:  # noqa: BLE001 (a planning failure still compiled the phases)
                status = f"{type(err).__name__}: {str(err)[:120]}"
            finally:
                jax.config.update("jax_log_compiles", old_flag)
                jax_logger.removeHandler(log)
                jax_logger.setLevel(old_level)
            rows.append({"scene": name, "seed": seed, "status": status, "plan_s": time.perf_counter() - t0,
                         "phase_compiles": planner.compile_count - before,
                         "xla_compiles": len(log.names) - n_log, "compiled": log.names[n_log:]})  # fmt: skip
            print(f"recompiles: {name:12s} seed {seed}: phases +{rows[-1]['phase_compiles']}, "
                  f"XLA +{rows[-1]['xla_compiles']} ({status})", flush=True)
    finally:
        jax.config.update("jax_log_compiles", old_flag)
    after = rows[1:]
    return {"scenes": rows, "phase_compiles_first": rows[0]["phase_compiles"] if rows else None,
            "phase_compiles_after_first": sum(r["phase_compiles"] for r in after),
            "xla_compiles_after_first": sum(r["xla_compiles"] for r in after),
            "xla_compiled_after_first": sorted({n for r in after for n in r["compiled"]})}  # fmt: skip


# ============================================================================ ablations
def _vmapped_robot_world_distance(centres, radii, world):
    """The earlier formulation (vmapped 3-vector kernels), kept as an ablation row."""
    import jax
    import jax.numpy as jnp

    from joinjax.collision import sphere_world_distance

    d, g = jax.vmap(sphere_world_distance, in_axes=(0, 0, None))(centres, radii, world)
    i = jnp.argmin(d)
    return d[i], g[i]


def bench_ablations(ctx: Context, args) -> dict:
    import jax.numpy as jnp
    import numpy as np

    from joinjax import base_pose
    from joinjax.base_pose import BasePosePlanner
    from joinjax.collision import GROUPS
    from joinjax.grasp import GraspPlanner, pad_points

    robot = ctx.planner.complement
    cfg = ctx.planner.config.base_pose
    problem = ctx.phase2_problem
    exact = replace(problem, obstacles=problem.obstacles.select(*GROUPS), world=problem.world.select(*GROUPS))
    no_distance = lambda c, r, w: (jnp.ones((), c.dtype), jnp.zeros((), jnp.int32))  # noqa: E731
    # the culled footprint distance (the default path) too: patching the whole-world one alone
    # left the footprint's culled distances on (the row measured the baseline, 49.0 vs 48.8 ms)
    no_culled = lambda c, r, w, *a, **k: (jnp.ones((), c.dtype), jnp.zeros((), jnp.int32), jnp.ones((), bool))  # noqa: E731
    off = {"robot_world_distance": no_distance, "robot_world_distance_culled": no_culled}
    no_sight = lambda p0, p1, w, margin=0.0: jnp.zeros((), bool)  # noqa: E731
    variants = [
        ("baseline", {}, {}, problem),
        ("reach IK off (ik_iterations=0)", {"ik_iterations": 0}, {}, problem),
        ("look-at off (head_iterations=0)", {"head_iterations": 0}, {}, problem),
        ("analytic seeds off", {"analytic_seed": False}, {}, problem),
        ("footprint + arm distance off", {}, off, problem),
        ("line of sight off", {}, {"segment_world_hit": no_sight}, problem),
        ("all collision off", {}, {**off, "segment_world_hit": no_sight}, problem),
        ("vmapped 3-vector sphere distances (before)", {}, {"robot_world_distance": _vmapped_robot_world_distance}, problem),
        ("unpadded worlds (exact sizes)", {}, {}, exact),
    ]
    out = {"phase2": [], "phase3": []}
    n = cfg.n_candidates
    for name, overrides, patches, prob in variants:
        saved = {k: getattr(base_pose, k) for k in patches}
        try:
            for k, v in patches.items():
                setattr(base_pose, k, v)
            planner = BasePosePlanner(robot, replace(cfg, **overrides))
            compile_s = first_call(lambda: planner.solve(prob))
            warm, _ = median_time(lambda: planner.solve(prob), args.repeats, args.budget_s)
        finally:
            for k, v in saved.items():
                setattr(base_pose, k, v)
        out["phase2"].append({"variant": name, "n_candidates": n, "jax_compile_s": compile_s, "jax_ms": warm * 1e3,
                              "us_per_candidate": warm / n * 1e6})  # fmt: skip
        print(f"ablation phase2 {name:34s} compile {compile_s:5.1f} s  {warm * 1e3:8.1f} ms", flush=True)
    gcfg = ctx.planner.config.grasp
    g_problem = ctx.phase3_problem
    g_variants = [("baseline", {}), ("1 IK seed", {"n_seeds": 1}), ("6 IK iterations", {"ik_iterations": 6}),
                  ("IK off (0 iterations)", {"ik_iterations": 0})]  # fmt: skip
    for name, overrides in g_variants:
        planner = GraspPlanner(robot, replace(gcfg, **overrides))
        compile_s = first_call(lambda: planner.solve(g_problem))
        warm, _ = median_time(lambda: planner.solve(g_problem), max(args.repeats, 10), args.budget_s)
        out["phase3"].append({"variant": name, "n_candidates": gcfg.n_candidates, "jax_compile_s": compile_s,
                              "jax_ms": warm * 1e3})  # fmt: skip
        print(f"ablation phase3 {name:34s} compile {compile_s:5.1f} s  {warm * 1e3:8.2f} ms", flush=True)
    # the point-cloud bucket is a GraspProblem shape: a smaller one needs its own problem
    small = replace(gcfg, point_bucket=1024)
    planner = GraspPlanner(robot, small)
    pts, ok = pad_points(np.asarray(g_problem.points)[np.asarray(g_problem.valid)], 1024)
    sp = replace(g_problem, points=jnp.asarray(pts, g_problem.points.dtype), valid=jnp.asarray(ok))
    compile_s = first_call(lambda: planner.solve(sp))
    warm, _ = median_time(lambda: planner.solve(sp), max(args.repeats, 10), args.budget_s)
    out["phase3"].append({"variant": "point bucket 1024", "n_candidates": gcfg.n_candidates, "jax_compile_s": compile_s,
                          "jax_ms": warm * 1e3})  # fmt: skip
    print(f"ablation phase3 {'point bucket 1024':34s} compile {compile_s:5.1f} s  {warm * 1e3:8.2f} ms", flush=True)
    if args.trace_dir:
        import jax

        planner = BasePosePlanner(robot, cfg)
        grasp = GraspPlanner(robot, gcfg)
        jax.block_until_ready(planner.solve(problem))
        jax.block_until_ready(grasp.solve(g_problem))
        with jax.profiler.trace(args.trace_dir):  # one Phase-2 and one Phase-3 call, warm
            jax.block_until_ready(planner.solve(problem))
            jax.block_until_ready(grasp.solve(g_problem))
        out["trace_dir"] = args.trace_dir
    return out


# ============================================================================ targets, table, docs
def targets(result: dict) -> dict:
    tag = result["environment"]["platform"]
    tag = "gpu" if tag in ("gpu", "cuda", "rocm") else tag
    spec = TARGETS.get(tag, {})
    values = {}
    p2 = result.get("phase2") or []
    ratios = [r["speedup"] for r in p2 if "speedup" in r and r["n_candidates"] >= 1e4]
    if ratios:
        values["phase2_speedup"] = min(ratios)
    if p2:
        values["phase2_throughput"] = max(r["jax_throughput"] for r in p2)
    p3 = {r["n_candidates"]: r for r in result.get("phase3") or []}
    if 256 in p3:
        values["phase3_256_ms"] = p3[256]["jax_ms"]
        if "speedup" in p3[256]:
            values["phase3_speedup"] = p3[256]["speedup"]
    if result.get("end_to_end"):
        values["end_to_end_ms"] = result["end_to_end"]["ms"]
        if "host_share" in result["end_to_end"]:
            values["host_share"] = result["end_to_end"]["host_share"]
    cold = result.get("cold_start") or {}
    if "total_s" in cold.get("no_cache", {}):
        values["cold_start_s"] = cold["no_cache"]["total_s"]
    if "total_s" in cold.get("cache", {}):
        values["cold_start_cached_s"] = cold["cache"]["total_s"]
        if "total_s" in cold.get("no_cache", {}):
            values["cold_start_cache_ratio"] = cold["cache"]["total_s"] / cold["no_cache"]["total_s"]
    if result.get("recompiles"):
        values["recompiles_after_first"] = result["recompiles"]["phase_compiles_after_first"]
    ws = result.get("weight_sweep")
    if ws and ws["n_weights"] >= 1000:
        values["weight_sweep_speedup"] = ws["speedup"]
    out = {}
    for key, (op, bound, what) in spec.items():
        v = values.get(key)
        met = None if v is None else (v >= bound if op == ">=" else v <= bound)
        out[key] = {"what": what, "target": f"{op} {bound:g}", "value": v, "met": met}
    return out


#: issue 13's side-by-side targets: (what, wanted op, bound, the baseline's value / this run's) per key
COMPARED = {
    "end_to_end": ("warm end-to-end plan, default densities", ">=", 4.0,
                   lambda r: (r.get("end_to_end") or {}).get("ms")),
    "cold_start": ("cold start, import + build + first plan, no cache", ">=", 2.0,
                   lambda r: ((r.get("cold_start") or {}).get("no_cache") or {}).get("total_s")),
    "cold_start_cached": ("cold start with the persistent cache", None, None,
                          lambda r: ((r.get("cold_start") or {}).get("cache") or {}).get("total_s")),
    "phase2_1e4": ("Phase 2 warm, ~1e4 candidates", None, None,
                   lambda r: next((x["jax_s"] for x in r.get("phase2") or [] if 5e3 <= x["n_candidates"] < 5e4), None)),
    "phase3_256": ("Phase 3 warm, 256 candidates", None, None,
                   lambda r: next((x["jax_ms"] for x in r.get("phase3") or [] if x["n_candidates"] == 256), None)),
}  # fmt: skip


def compare(result: dict, baseline: dict, baseline_name: str, baseline_rev: str | None) -> dict:
    """This run against ``baseline`` (another revision's benchmark JSON, same machine, same
    session): per `COMPARED` key the two values and baseline / this (a speed-up: > 1 is faster)."""
    rows = {}
    for key, (what, op, bound, get) in COMPARED.items():
        mine, theirs = get(result), get(baseline)
        ratio = theirs / mine if mine and theirs else None
        met = None if ratio is None or op is None else ratio >= bound
        rows[key] = {"what": what, "this": mine, "baseline": theirs, "speedup": ratio,
                     "target": f"{op} {bound:g}" if op else "-", "met": met}  # fmt: skip
    env = baseline.get("environment", {})
    return {"baseline_file": baseline_name, "baseline_rev": baseline_rev or env.get("git_rev"),
            "baseline_date": env.get("date"), "baseline_loadavg_start": env.get("loadavg_start"), "rows": rows}  # fmt: skip


def _g(x, digits=3):
    if x is None:
        return "-"
    if isinstance(x, float) and (abs(x) >= 1e5 or (0 < abs(x) < 1e-2)):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def tables(result: dict) -> str:
    """Markdown tables of one benchmark result."""
    env = result["environment"]
    la = env.get("loadavg_start")
    lines = [f"### {env['device']} ({env['cpu_count']} CPUs, {env['processor']}), {env['date']}", "",
             f"jax {env['jax']}, {env['precision']} (reference float64, numpy + Pinocchio {env.get('pinocchio')}), "
             f"scene `{result.get('scene')}` seed {result.get('seed')}; load average at start "
             f"{', '.join(f'{x:.1f}' for x in la) if la else '?'} (medians over repeats; a loaded machine moves them).", ""]  # fmt: skip
    t = result.get("targets") or {}
    if t:
        lines += ["| target | wanted | measured | |", "|---|---:|---:|---|"]
        for k, v in t.items():
            mark = "met" if v["met"] else ("**missed**" if v["met"] is False else "not measured")
            lines.append(f"| {v['what']} | {v['target']} | {_g(v['value'])} | {mark} |")
        lines.append("")
    cmp = result.get("comparison")
    if cmp:
        la_b = cmp.get("baseline_loadavg_start")
        lines += [f"Against `{cmp['baseline_rev']}` ([{cmp['baseline_file']}]({cmp['baseline_file']}), its own benchmark "
                  f"script run on this machine in the same session, {cmp['baseline_date']}, load average at start "
                  f"{', '.join(f'{x:.1f}' for x in la_b) if la_b else '?'}):", "",
                  "| measure | baseline | this run | speed-up | wanted | |", "|---|---:|---:|---:|---:|---|"]  # fmt: skip
        for v in cmp["rows"].values():
            mark = "met" if v["met"] else ("**missed**" if v["met"] is False else "")
            lines.append(f"| {v['what']} | {_g(v['baseline'])} | {_g(v['this'])} | {_g(v['speedup'])} | {v['target']} | {mark} |")
        lines.append("")
    if result.get("phase2"):
        lines += ["Phase 2 (base pose) throughput:", "",
                  "| candidates | grid | JAX first call (s) | JAX warm (ms) | JAX cand/s | ref us/cand | ref cand/s | speed-up |",
                  "|---:|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        # "first call" = compile + one run (on the 1e6 grid mostly the run)
        for r in result["phase2"]:
            ext = " (extrap.)" if r.get("ref_extrapolated") else ""
            lines.append(f"| {r['n_candidates']} | {r['n_xy']}² x {r['n_headings']}{' chunked' if r['chunked'] else ''} "
                         f"| {r['jax_compile_s']:.1f} | {r['jax_s'] * 1e3:.1f} | {_g(r['jax_throughput'])} "
                         f"| {_g(r.get('ref_us_per_candidate'))}{ext} | {_g(r.get('ref_throughput'))} "
                         f"| {_g(r.get('speedup'))} |")  # fmt: skip
        lines.append("")
    if result.get("phase3"):
        lines += ["Phase 3 (grasp) latency:", "",
                  "| N x M | seeds | points | JAX first call (s) | JAX warm (ms) | reference (ms) | speed-up |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for r in result["phase3"]:
            ext = " (extrap.)" if r.get("ref_extrapolated") else ""
            lines.append(f"| {r['n_directions']} x {r['n_rolls']} = {r['n_candidates']} | {r['n_seeds']} | {r['point_bucket']} "
                         f"| {r['jax_compile_s']:.1f} | {r['jax_ms']:.2f} | {_g(r.get('ref_ms'))}{ext} | {_g(r.get('speedup'))} |")  # fmt: skip
        lines.append("")
    e = result.get("end_to_end")
    if e:
        parts = ", ".join(f"{k} {v:.1f}" for k, v in e["timings_ms"].items())
        est = f"; reference (estimated from its per-candidate costs) {e['ref_ms_estimated'] / 1e3:.1f} s, x{e['speedup_estimated']:.0f}" \
            if "ref_ms_estimated" in e else ""  # fmt: skip
        if "in_plan_kernels_ms" in e:
            host = (f"; the two phases' compiled calls take {' + '.join(f'{v:.1f}' for v in e['in_plan_kernels_ms'].values())} ms "
                    f"inside the plan (alone, back to back: {' + '.join(f'{v:.1f}' for v in e['kernels_ms'].values())} ms), "
                    f"so host work is {e['host_ms']:.1f} ms ({e['host_share']:.0%}, the median over the plans)")  # fmt: skip
        else:  # runs before the in-plan timing: the kernels alone subtracted from the median plan
            host = (f"; the two kernels alone {' + '.join(f'{v:.1f}' for v in e['kernels_ms'].values())} ms, so host work "
                    f"is {e['host_ms']:.1f} ms ({e['host_share']:.0%})") if "kernels_ms" in e else ""  # fmt: skip
        lines += [f"End to end (`JoinPlanner.plan`, {e['n_phase2']} + {e['n_phase3']} candidates, warm, annotations "
                  f"and close view replayed): **{e['ms']:.1f} ms** median ({parts} ms){est}{host}.", ""]  # fmt: skip
    c = result.get("cold_start")
    if c:
        lines += ["Cold start (fresh interpreter; import + build + first plan):", "",
                  "| run | import (s) | build (s) | first plan (s) | total (s) | process wall (s) | second plan (ms) |",
                  "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for k, r in c.items():
            if "error" in r:
                lines.append(f"| {k} | failed | | | | | |")
            else:
                lines.append(f"| {k} | {r['import_s']:.1f} | {r['build_s']:.2f} | {r['first_plan_s']:.1f} | {r['total_s']:.1f} "
                             f"| {r['process_wall_s']:.1f} | {r['second_plan_s'] * 1e3:.0f} |")  # fmt: skip
        lines.append("")
    rf = result.get("roofline")
    if rf:
        pf = rf.get("pair_flops", {})
        lines += ["Work per candidate at the default densities (`roofline` section): the distances and point tests "
                  f"counted from the model (sphere-box pair {_g(pf.get('box'))} FLOP, sphere-capsule "
                  f"{_g(pf.get('capsule'))}, XLA's count), XLA's cost model of the whole compiled kernel (loop bodies "
                  "once: a lower bound), and the counted work's rate at the end-to-end kernel times:", "",
                  "| kernel | candidates | counted FLOP / candidate | of it | XLA FLOP / candidate | XLA bytes / candidate "
                  "| warm (ms) | counted GFLOP/s |", "|---|---:|---:|---|---:|---:|---:|---:|"]  # fmt: skip
        for k in ("phase2", "phase3"):
            r = rf.get(k)
            if r:
                parts = ", ".join(f"{n} {_g(v)}" for n, v in r["counted"].items())
                lines.append(f"| {k} | {r['n_candidates']} | {_g(r['counted_flops_per_candidate'])} | {parts} "
                             f"| {_g(r['xla_flops_per_candidate'])} | {_g(r['xla_bytes_per_candidate'])} "
                             f"| {_g(r.get('warm_ms'))} | {_g(r.get('achieved_gflop_s'))} |")  # fmt: skip
        lines.append("")
    ws = result.get("weight_sweep")
    if ws:
        lines += [f"Weight sweep (`joinjax.weight_sweep`): the best of {ws['n_candidates']} Phase-2 candidates for "
                  f"{ws['n_weights']} simplex weight vectors x {ws['n_densities']} grid densities "
                  f"({min(ws['candidates_per_density'])}..{max(ws['candidates_per_density'])} candidates each) in one "
                  f"jitted call: **{ws['sweep_ms']:.1f} ms** (compile {ws['compile_s']:.1f} s); Phase 2 planned one by "
                  f"one {ws['plan_ms']:.1f} ms each, {ws['one_by_one_s_extrapolated']:.0f} s for all (extrapolated from "
                  f"{ws['plans_timed']}), **x{ws['speedup']:.0f}**"
                  + (f" (x{ws['speedup_vs_end_to_end']:.0f} vs whole plans)" if "speedup_vs_end_to_end" in ws else "")
                  + f"; same choice as the plan on {ws['agreement_sampled']:.0%} of the timed weights.", ""]  # fmt: skip
    rc = result.get("recompiles")
    if rc:
        lines += [f"Recompiles over {len(rc['scenes'])} scenes of the same buckets: phases {rc['phase_compiles_first']} "
                  f"on the first, **{rc['phase_compiles_after_first']} after**; every XLA compilation (eager ops "
                  f"included) after the first: {rc['xla_compiles_after_first']}"
                  + (f" ({', '.join(rc['xla_compiled_after_first'][:8])})" if rc["xla_compiled_after_first"] else "") + ".", ""]  # fmt: skip
    ab = result.get("ablations")
    if ab:
        base2 = ab["phase2"][0]["jax_ms"]
        lines += ["Ablations at the default densities (what bounds the time):", "",
                  "| Phase 2 variant | JAX (ms) | vs baseline |", "|---|---:|---:|"]  # fmt: skip
        for r in ab["phase2"]:
            lines.append(f"| {r['variant']} | {r['jax_ms']:.1f} | {r['jax_ms'] / base2:.2f} |")
        base3 = ab["phase3"][0]["jax_ms"]
        lines += ["", "| Phase 3 variant | JAX (ms) | vs baseline |", "|---|---:|---:|"]
        for r in ab["phase3"]:
            lines.append(f"| {r['variant']} | {r['jax_ms']:.2f} | {r['jax_ms'] / base3:.2f} |")
        lines.append("")
    return "\n".join(lines)


def kinematics_tables(results_dir: Path, rel: Path = Path("../experiments/results")) -> str:
    lines = []
    for path in sorted(results_dir.glob("bench_kinematics_*.json")):
        d = json.loads(path.read_text())
        env = d["environment"]
        lines += [f"Kinematics (FK + Jacobian), {env['device']}, {env['date']} ([{path.name}]({(rel / path.name).as_posix()})):", ""]
        lines += ["| robot | implementation | batch | per config (us) | vs Pinocchio |", "|---|---|---:|---:|---:|"]
        for r in d["rows"]:
            lines.append(f"| {r['robot']} | {r['impl']} | {r['batch']} | {r['per_config_us']:.3f} "
                         f"| {r.get('speedup_vs_pinocchio', float('nan')):.1f}x |")  # fmt: skip
        lines.append("")
    return "\n".join(lines) if lines else ("Kinematics: run `python experiments/bench_kinematics.py` "
                                           "(results land in experiments/results/bench_kinematics_<platform>.json).\n")


BEGIN, END = "<!-- BEGIN GENERATED by experiments/benchmark.py -->", "<!-- END GENERATED -->"
DOC_HEAD = """# Benchmarks

`experiments/benchmark.py` measures the JAX planner against `joinjax.reference` (numpy + Pinocchio,
one candidate at a time, the same formulas, filters and tolerances; its agreement is a test:
tests/reference/test_reference_agreement.py) on a simulated scene. Targets (issue 8):

* CPU (2 cores): Phase 2 >= 50x and Phase 3 >= 20x the reference on the same work; end-to-end
  plan <= 50 ms warm at the default densities; cold start <= 10 s, <= 3 s with the persistent
  compilation cache; no recompiles across scenes of the same buckets.
* NVIDIA H100: >= 1e8 Phase-2 candidates / s; Phase 3 for 256 candidates <= 3 ms.

Run `python experiments/benchmark.py --help`. The section between the markers below is
rewritten by every run from all `experiments/results/benchmark_*.json`; the notes after it are not.

"""


def write_docs(docs: Path, results_dir: Path) -> None:
    parts = [BEGIN, ""]
    rel = Path(os.path.relpath(results_dir.resolve(), docs.parent.resolve()))
    for path in sorted(results_dir.glob("benchmark_*.json")):
        parts += [tables(json.loads(path.read_text())), f"(raw: [{path.name}]({(rel / path.name).as_posix()}))", ""]
    parts += [kinematics_tables(results_dir, rel), END]
    block = "\n".join(parts)
    if docs.exists() and BEGIN in docs.read_text() and END in docs.read_text():
        text = docs.read_text()
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        docs.write_text(head + block + tail)
    else:
        docs.parent.mkdir(parents=True, exist_ok=True)
        docs.write_text(DOC_HEAD + block + "\n\n## Notes\n\n(what bounds each missed target: see the ablations)\n")


# ============================================================================ main
def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:]))  # fmt: skip
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated sections of {SECTIONS}")
    ap.add_argument("--scene", default="pour")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--x64", action="store_true", help="float64 JAX (default: JAX's float32, the planner's default)")
    ap.add_argument("--max-phase2", type=float, default=1e6, help="largest Phase-2 grid (decades from 1e3); 1e8 on a GPU")
    ap.add_argument("--sizes", default=None, help="explicit Phase-2 grid sizes, e.g. 1e3,1e4 (overrides --max-phase2)")
    ap.add_argument("--chunk", type=int, default=16384, help="grids above this many candidates run in lax.map chunks of it")
    ap.add_argument("--phase3-sizes", default="256,1024,4096")
    ap.add_argument("--repeats", type=int, default=5, help="warm calls per measurement (median)")
    ap.add_argument("--budget-s", type=float, default=60.0, help="stop repeating a measurement after this long")
    ap.add_argument("--ref-full", type=int, default=1000, help="reference runs whole Phase-2 grids up to this size")
    ap.add_argument("--ref-sample", type=int, default=400, help="reference candidates timed on larger grids (extrapolated)")
    ap.add_argument("--ref-max", type=float, default=1e9, help="no reference above this grid size")
    ap.add_argument("--ref-grasp-full", type=int, default=256, help="reference Phase 3 candidates timed (extrapolated above)")
    ap.add_argument("--ref-repeats", type=int, default=3)
    ap.add_argument("--n-scenes", type=int, default=10, help="scenes for the recompile count")
    ap.add_argument("--trace-dir", default=None, help="also write a jax.profiler trace of one Phase-2 and one Phase-3 call here")
    ap.add_argument("--no-reference", action="store_true", help="skip the reference (e.g. where Pinocchio is absent)")
    ap.add_argument("--sweep-divisions", type=int, default=44, help="weight simplex step 1/n: (n+1)(n+2)/2 weights")
    ap.add_argument("--sweep-densities", type=int, default=10, help="sub-grid densities of the weight sweep")
    ap.add_argument("--sweep-sample", type=int, default=10, help="weight vectors planned one by one (timed, checked)")
    ap.add_argument("--out-dir", default=None, help="the run's folder (default outputs/bench/<date>_<time>)")
    ap.add_argument("--out", default=None, help="JSON path (default <out-dir>/benchmark_<platform>.json); "
                    "experiments/results/benchmark_<platform>.json updates the committed one")
    ap.add_argument("--docs", default=None, help="markdown whose generated part is rewritten from the benchmark JSONs "
                    "next to --out (default <out-dir>/benchmarks.md; docs/benchmarks.md updates the committed one; "
                    "'' to skip)")
    ap.add_argument("--compare", default=None, help="another revision's benchmark JSON, run on this machine in this "
                    "session (e.g. by that revision's own script in a worktree): the side-by-side table")
    ap.add_argument("--compare-rev", default=None, help="that revision (when its JSON does not record it)")
    ap.add_argument("--cold-child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cache", default=None, help=argparse.SUPPRESS)
    return ap.parse_args(argv)


def main(argv=None) -> dict:
    args = parse(argv)
    if args.cold_child:
        cold_child(args)
        return {}
    import jax

    if args.x64:
        jax.config.update("jax_enable_x64", True)
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = sorted(set(only) - set(SECTIONS))
    if unknown:
        raise SystemExit(f"--only: unknown section(s) {unknown}; choose from {SECTIONS}")
    env = environment(args)
    print(f"{env['device']} ({env['cpu_count']} cpus), jax {env['jax']}, {env['precision']}; "
          f"load average {env['loadavg_start']}", flush=True)  # fmt: skip
    ref_robot = None
    if not args.no_reference and has_pinocchio():
        from joinjax.reference import ReferenceStretch

        ref_robot = ReferenceStretch()
    ctx = Context(args.scene, args.seed)
    print(f"scene {args.scene} seed {args.seed}: first plan {ctx.first_plan_s:.1f} s (compiles), "
          f"counts {ctx.plan.counts}", flush=True)  # fmt: skip
    result = {"benchmark": "planner", "environment": env, "scene": args.scene, "seed": args.seed,
              "planner_config": ctx.planner.config.to_dict()}  # fmt: skip
    if "phase2" in only:
        result["phase2"] = bench_phase2(ctx, args, ref_robot)
    if "phase3" in only:
        result["phase3"] = bench_phase3(ctx, args, use_ref=ref_robot is not None)
    if "end_to_end" in only:
        result["end_to_end"] = bench_end_to_end(ctx, args, result.get("phase2", []), result.get("phase3", []))
    if "roofline" in only:
        result["roofline"] = bench_roofline(ctx, result.get("end_to_end"))
    if "weight_sweep" in only:
        result["weight_sweep"] = bench_weight_sweep(ctx, args, result.get("end_to_end"))
    if "cold_start" in only:
        result["cold_start"] = bench_cold_start(ctx, args)
    if "recompiles" in only:
        result["recompiles"] = bench_recompiles(ctx, args)
    if "ablations" in only:
        result["ablations"] = bench_ablations(ctx, args)
    result["environment"]["loadavg_end"] = os.getloadavg()
    result["targets"] = targets(result)
    if args.compare:
        result["comparison"] = compare(result, json.loads(Path(args.compare).read_text()), Path(args.compare).name,
                                       args.compare_rev)  # fmt: skip

    tag = env["platform"]
    run_dir = Path(args.out_dir) if args.out_dir else REPO / "outputs" / "bench" / time.strftime("%Y-%m-%d_%H-%M-%S")
    out = Path(args.out) if args.out else run_dir / f"benchmark_{tag}.json"
    docs = run_dir / "benchmarks.md" if args.docs is None else (Path(args.docs) if args.docs else None)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, default=_json_default) + "\n")
    print(f"\nwrote {out}\n")
    print(tables(result))
    if docs is not None:
        write_docs(docs, out.parent)
        print(f"updated {docs}")
    return result


def _json_default(x):
    import numpy as np

    if isinstance(x, (np.integer, np.floating, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    return str(x)


if __name__ == "__main__":
    main()
