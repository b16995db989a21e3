"""Benchmark: FK + Jacobian per configuration, both robots, each backend, against a Pinocchio loop.

    python experiments/bench_kinematics.py [--batches 1,16,256,4096,65536] [--mjx-max 1024]
                                           [--out experiments/results/bench_kinematics_<device>.json]

For each robot (Gen3 ``tcp``, Stretch 3 ``link_grasp_center``) and backend ("chain", "mjx") it
jits ``robot.fk_jacobian`` over a batch, reports the compile time once and the median of
repeated warm calls (``block_until_ready``), per call and per configuration. The Pinocchio peer
runs ``forwardKinematics`` + ``computeFrameJacobian(LOCAL_WORLD_ALIGNED)`` from a Python loop
(the paper's way), on Pinocchio models of the same robots: the official Stretch URDF, and our
Gen3 MJCF read by Pinocchio's MJCF parser. Writes JSON (machine, device, versions, rows) and
prints a table. This is a benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import joinjax
from joinjax.robots import assets_dir, stretch3

FRAMES = {"kinova_gen3": "tcp", "stretch3": "link_grasp_center"}
PIN_FRAMES = {"kinova_gen3": "tcp", "stretch3": "link_grasp_center"}


def _random_q(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi, size=(n, robot.nq))


def _time(fn, *args, repeats: int, min_seconds: float = 0.2) -> float:
    """Median wall time of ``fn(*args)`` (seconds), at least ``repeats`` calls or ``min_seconds``."""
    times = []
    start = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - start < min_seconds and len(times) < 1000):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_jax(robot, backend: str, batch: int, repeats: int) -> dict:
    frame = FRAMES[robot.name]
    q = jnp.asarray(_random_q(robot, batch), dtype=jnp.result_type(float))
    fn = jax.jit(lambda x: robot.fk_jacobian(x, frame, backend=backend))
    t0 = time.perf_counter()
    jax.block_until_ready(fn(q))
    compile_s = time.perf_counter() - t0
    per_call = _time(fn, q, repeats=repeats)
    return {
        "robot": robot.name, "impl": f"jax-{backend}", "batch": batch, "compile_s": compile_s,
        "call_s": per_call, "per_config_us": per_call / batch * 1e6,
    }  # fmt: skip


def _pinocchio_model(name: str):
    import pinocchio as pin

    if name == "stretch3":
        import stretch_urdf

        urdf = Path(stretch_urdf.__file__).parent / stretch3.URDF
        return pin.buildModelFromUrdf(str(urdf))
    return pin.buildModelFromMJCF(str(assets_dir() / "robots" / "kinova_gen3.xml"))


def bench_pinocchio(name: str, n: int) -> dict:
    import pinocchio as pin

    model = _pinocchio_model(name)
    data = model.createData()
    fid = model.getFrameId(PIN_FRAMES[name])
    rng = np.random.default_rng(0)
    qs = [pin.randomConfiguration(model) if np.all(np.isfinite(model.upperPositionLimit))
          else pin.neutral(model) + 0.1 * rng.standard_normal(model.nq) for _ in range(n)]  # fmt: skip
    t0 = time.perf_counter()
    for q in qs:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    elapsed = time.perf_counter() - t0
    return {
        "robot": name, "impl": "pinocchio-loop", "batch": n, "compile_s": 0.0, "call_s": elapsed,
        "per_config_us": elapsed / n * 1e6,
    }  # fmt: skip


def _revision() -> dict:
    """The code that made the numbers (`joinjax.evaluation.results.git_state`)."""
    from joinjax.evaluation.results import git_state

    rev, dirty = git_state(Path(__file__).resolve().parents[1])
    return {"git_rev": rev, "git_dirty": dirty}


def environment() -> dict:
    import mujoco

    dev = jax.devices()[0]
    return {
        "machine": platform.node(), "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(), "device": f"{dev.platform}:{dev.device_kind}",
        "python": platform.python_version(), "jax": jax.__version__, "mujoco": mujoco.__version__,
        "joinjax": joinjax.__version__, "x64": bool(jax.config.jax_enable_x64),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), **_revision(),
    }  # fmt: skip


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", default="1,16,256,4096,65536")
    ap.add_argument("--mjx-max", type=int, default=1024, help="largest batch for the MJX backend")
    ap.add_argument("--pinocchio-n", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)

    env = environment()
    rows = []
    for name in FRAMES:
        robot = joinjax.load_robot(name)
        for batch in (int(b) for b in args.batches.split(",")):
            for backend in ("chain", "mjx"):
                if backend == "mjx" and batch > args.mjx_max:
                    continue
                rows.append(bench_jax(robot, backend, batch, args.repeats))
                print(_fmt(rows[-1]), flush=True)
        try:
            rows.append(bench_pinocchio(name, args.pinocchio_n))
            print(_fmt(rows[-1]), flush=True)
        except ImportError as err:  # e.g. a GPU image without Pinocchio or the Stretch URDF
            print(f"{name}: Pinocchio peer skipped ({err})", flush=True)

    for name in FRAMES:  # speed-up of every row against the Pinocchio loop, per configuration
        pin_us = [r["per_config_us"] for r in rows if r["robot"] == name and r["impl"] == "pinocchio-loop"]
        for r in rows:
            if r["robot"] == name and pin_us:
                r["speedup_vs_pinocchio"] = pin_us[0] / r["per_config_us"]

    result = {"benchmark": "kinematics", "environment": env, "rows": rows}
    tag = env["device"].split(":")[0]
    out = Path(args.out or Path(__file__).parent / "results" / f"bench_kinematics_{tag}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\n{env['device']} ({env['cpu_count']} cpus), jax {env['jax']}; wrote {out}")
    print(table(rows))
    return result


def _fmt(r: dict) -> str:
    return (f"{r['robot']:12s} {r['impl']:15s} batch {r['batch']:>7d}  compile {r['compile_s']:6.2f} s"
            f"  call {r['call_s'] * 1e3:10.3f} ms  {r['per_config_us']:10.3f} us/config")  # fmt: skip


def table(rows) -> str:
    """Markdown table of the rows (per-configuration microseconds)."""
    lines = ["| robot | implementation | batch | compile (s) | per call (ms) | per config (us) | vs Pinocchio |",
             "|---|---|---:|---:|---:|---:|---:|"]  # fmt: skip
    for r in rows:
        lines.append(
            f"| {r['robot']} | {r['impl']} | {r['batch']} | {r['compile_s']:.2f} | {r['call_s'] * 1e3:.3f} "
            f"| {r['per_config_us']:.3f} | {r.get('speedup_vs_pinocchio', float('nan')):.1f}x |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
