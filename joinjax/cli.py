"""The ``joinjax`` command. Hydra reads ``configs/`` (any value can be overridden on the line).

    joinjax plan [overrides]     plan a simulated scene end to end, print it, write plan.json
                                 (viz=rrd also writes plan.rrd, viz=spawn opens the rerun viewer)
    joinjax demo [overrides]     the same on the default scene, with the robots' summary first
    joinjax eval [overrides]     simulated evaluation trials; -m for sweeps (joinjax/evaluation)
    joinjax robots               the two robot models: joints, limits, tool poses at home
    joinjax bench [args]         the planner benchmark vs the reference (experiments/benchmark.py)
    joinjax bench-kinematics     the kinematics benchmark (experiments/bench_kinematics.py)

Examples: ``joinjax plan scene=stir_pot seed=2``, ``joinjax plan planner.base_pose.spacing=0.05``,
``joinjax plan -m planner.base_pose.weights=[1,0,0],[0,1,0],[0,0,1]`` (a Hydra multirun).
Only this module and scripts/ read configs; everything else takes plain dataclasses.
"""

from __future__ import annotations

import logging
import os
import runpy
import sys
from pathlib import Path

import numpy as np

USAGE = __doc__


def repo_dir() -> Path:
    return Path(__file__).resolve().parents[1]


def configs_dir() -> Path:
    """``configs/`` of the repository (override with JOINJAX_CONFIGS)."""
    return Path(os.environ.get("JOINJAX_CONFIGS") or repo_dir() / "configs")


# ---------------------------------------------------------------------- commands
def robots_summary() -> str:
    import joinjax

    lines = []
    for name in ("kinova_gen3", "stretch3"):
        robot = joinjax.load_robot(name)
        lines.append(f"{name}: {robot.nq} joints, tool frame {robot.tool_frame!r}")
        for j, lo, hi, h in zip(robot.joint_names, robot.lower, robot.upper, robot.home):
            lines.append(f"  {j:18s} [{lo:+8.3f}, {hi:+8.3f}]  home {h:+.3f}")
        for frame in (robot.tool_frame,) + (("camera_color_optical_frame",) if name == "stretch3" else ("flange",)):
            p, R = robot.fk(robot.home, frame)
            lines.append(f"  {frame} at home: p = {np.array2string(np.asarray(p), precision=4)}, "
                         f"z axis = {np.array2string(np.asarray(R)[:, 2], precision=3)}")  # fmt: skip
    return "\n".join(lines)


def enable_compilation_cache(path: str | None = None) -> Path:
    """JAX's persistent compilation cache (default ``~/.cache/joinjax/jax``, or JOINJAX_JAX_CACHE):
    the second start of the planner loads its compiled phases instead of compiling them."""
    import jax

    cache = Path(path or os.environ.get("JOINJAX_JAX_CACHE") or Path.home() / ".cache" / "joinjax" / "jax")
    cache.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    return cache


def make_annotator(cfg, world):
    """The Phase-1 annotation source named by ``cfg.annotator``."""
    if cfg.annotator == "oracle":
        from joinjax.scene import OracleAnnotator

        return OracleAnnotator(world)
    if cfg.annotator == "replay":
        from joinjax.vlm import ReplayAnnotator

        if not cfg.annotator_dir:
            raise ValueError("annotator=replay needs annotator_dir=<folder of recorded replies>")
        return ReplayAnnotator.from_dir(cfg.annotator_dir)
    if cfg.annotator == "gemini":
        from joinjax.vlm import GeminiAnnotator

        return GeminiAnnotator()
    raise ValueError(f"annotator must be one of oracle, replay, gemini; got {cfg.annotator!r}")


def run_plan(cfg, *, header: bool = False) -> int:
    import jax
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from joinjax.errors import JoinError
    from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene
    from joinjax.scene import build_world

    viz = str(cfg.get("viz") or "none")
    if viz not in ("none", "rrd", "spawn"):
        print(f"joinjax plan: viz must be one of none, rrd, spawn; got {viz!r}", file=sys.stderr)
        return 2
    logging.getLogger("jax").setLevel(logging.WARNING)  # Hydra's job logging is INFO
    enable_compilation_cache()
    if cfg.x64:
        jax.config.update("jax_enable_x64", True)
    if header:
        print(robots_summary(), "\n", flush=True)
    try:
        world = build_world(OmegaConf.to_container(cfg.scene, resolve=True), seed=cfg.seed)
        planner = JoinPlanner(PlannerConfig.from_dict(OmegaConf.to_container(cfg.planner, resolve=True)))
        plan = plan_scene(world, planner, make_annotator(cfg, world))
    except (JoinError, ValueError) as err:
        print(f"joinjax plan: {type(err).__name__}: {err}", file=sys.stderr)
        return 2
    print(f"scene {world.name!r} seed {cfg.seed}")
    print(plan.summary())
    out = Path(HydraConfig.get().runtime.output_dir) / cfg.out
    plan.save(out)
    print(f"wrote {out}")
    if viz != "none":  # rerun: plan.rrd in the run directory, or a live viewer
        from joinjax.viz import log_plan

        rrd = Path(HydraConfig.get().runtime.output_dir) / "plan.rrd" if viz == "rrd" else None
        try:
            log_plan(plan, world, path=rrd, spawn=viz == "spawn")
        except JoinError as err:
            print(f"joinjax plan: {type(err).__name__}: {err}", file=sys.stderr)
            return 2
        print(f"wrote {rrd}" if rrd else "sent the plan to the rerun viewer")
    return 0


def _hydra(config_name: str, fn, overrides: list[str]) -> int:
    import hydra

    status = {"rc": 0}

    @hydra.main(config_path=str(configs_dir()), config_name=config_name, version_base=None)
    def _main(cfg):
        status["rc"] = fn(cfg)

    argv = sys.argv
    sys.argv = [f"joinjax {config_name}", *overrides]
    try:
        _main()
    finally:
        sys.argv = argv
    return status["rc"]


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd == "plan":
        return _hydra("plan", run_plan, rest)
    if cmd == "demo":
        return _hydra("plan", lambda cfg: run_plan(cfg, header=True), rest)
    if cmd == "eval":
        from joinjax.evaluation.cli import run_eval

        return _hydra("eval", run_eval, rest)
    if cmd == "robots":
        print(robots_summary())
        return 0
    if cmd in ("bench", "bench-kinematics"):
        script = "benchmark.py" if cmd == "bench" else "bench_kinematics.py"
        sys.argv = [script, *rest]
        runpy.run_path(str(repo_dir() / "experiments" / script), run_name="__main__")
        return 0
    print(f"joinjax: unknown command {cmd!r}; commands: plan, demo, eval, robots, bench, bench-kinematics\n\n{USAGE}",
          file=sys.stderr)  # fmt: skip
    return 2


if __name__ == "__main__":
    sys.exit(main())
