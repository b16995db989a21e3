"""usage: joinjax <command> [overrides | args]

    joinjax plan [overrides]     plan a simulated scene end to end, print it, write plan.json
                                 (viz=rrd also writes plan.rrd, viz=spawn opens the rerun viewer)
    joinjax demo [overrides]     the same on the default scene, with the robots' summary first
    joinjax eval [overrides]     simulated evaluation trials; -m for sweeps (joinjax/evaluation)
    joinjax robots               the two robot models: joints, limits, tool poses at home
    joinjax bench [args]         the planner benchmark vs the reference (experiments/benchmark.py)
    joinjax bench-kinematics     the kinematics benchmark (experiments/bench_kinematics.py)
    joinjax report <results>     tables and figures of a results folder (experiments/report.py)
    joinjax --version            the installed version

Examples: ``joinjax plan scene=stir_pot seed=2``, ``joinjax plan planner.base_pose.spacing=0.05``,
``joinjax plan -m planner.base_pose.weights=[1,0,0],[0,1,0],[0,0,1]`` (a Hydra multirun);
``joinjax plan --help`` lists the common overrides and the whole config.
Hydra reads the configs of `joinjax.resources.configs_dir` (override with JOINJAX_CONFIGS).
Results go to stdout; progress bars and one-line errors to stderr; the run's log to
``<run dir>/<command>.log``. Only this module and scripts/ read configs; everything else takes
plain dataclasses.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import numpy as np

from joinjax import untrusted
from joinjax._hydra import compile_planner, enable_compilation_cache, one_line_error, run_hydra
from joinjax.errors import JoinError
from joinjax.resources import configs_dir

__all__ = ["COMMANDS", "USAGE", "configs_dir", "enable_compilation_cache", "main", "one_line_error", "run_plan"]

USAGE = __doc__
COMMANDS = ("plan", "demo", "eval", "robots", "bench", "bench-kinematics", "report")

log = logging.getLogger("joinjax.cli")


# ---------------------------------------------------------------------- commands
def robots_summary() -> str:
    import joinjax

    lines = []
    for name in (joinjax.robots.DEFAULT_ANCHOR, joinjax.robots.DEFAULT_COMPLEMENT):
        robot = joinjax.load_robot(name)
        lines.append(f"{name}: {robot.nq} joints, tool frame {robot.tool_frame!r}")
        for j, lo, hi, h in zip(robot.joint_names, robot.lower, robot.upper, robot.home, strict=True):
            lines.append(f"  {j:18s} [{lo:+8.3f}, {hi:+8.3f}]  home {h:+.3f}")
        for frame in (robot.tool_frame,) + ((robot.camera_frame,) if robot.camera_frame else ("flange",)):
            p, R = robot.fk(robot.home, frame)
            lines.append(f"  {frame} at home: p = {np.array2string(np.asarray(p), precision=4)}, "
                         f"z axis = {np.array2string(np.asarray(R)[:, 2], precision=3)}")  # fmt: skip
    return "\n".join(lines)


def robot_pair(cfg) -> dict[str, str]:
    """``{"anchor": ..., "complement": ...}`` of the config's ``robots`` group (defaults: the
    paper's pair), each checked for its role (`joinjax.robots.check_role`: an
    `UnknownRobotError` naming the valid robots)."""
    from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT, check_role

    robots = cfg.get("robots") or {}
    unknown = sorted(set(robots) - {"anchor", "complement"})
    if unknown:
        from joinjax.config_checks import ConfigError

        raise ConfigError(f"unknown setting(s) {unknown}; valid: ['anchor', 'complement']", field="robots")
    out = {"anchor": robots.get("anchor") or DEFAULT_ANCHOR, "complement": robots.get("complement") or DEFAULT_COMPLEMENT}
    for role, name in out.items():
        check_role(str(name), role)
    return {k: str(v) for k, v in out.items()}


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


def _timing_lines(summary: str, compile_s: float, compiled_during_plan: bool) -> str:
    """``plan.summary()`` with its time line labelled warm (or as including compilation), and
    the compile time on a line of its own."""
    out = []
    for line in summary.splitlines():
        if line.startswith("time: "):
            label = "time (includes compiling a new shape bucket): " if compiled_during_plan else "time (warm): "
            line = label + line[len("time: "):]
        out.append(line)
    out.append(f"compile: {compile_s * 1e3:.0f} ms (planner warm-up before planning: compilation or JAX cache load)")
    return "\n".join(out)


def run_plan(cfg, *, header: bool = False) -> int:
    import jax
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene
    from joinjax.scene import build_world

    viz = str(cfg.get("viz") or "none")
    if viz not in ("none", "rrd", "spawn"):
        print(f"joinjax plan: viz must be one of none, rrd, spawn; got {viz!r}", file=sys.stderr)
        return 2
    if not isinstance(cfg.seed, int) or isinstance(cfg.seed, bool):
        print(f"joinjax plan: seed must be an integer; got {cfg.seed!r}", file=sys.stderr)
        return 2
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:  # before the scene and the planner: a bad out is found in a second, not after planning
        out = untrusted.resolve_inside(run_dir, str(cfg.out), what="out")
        untrusted.check_path(out, what="out", field="out")  # a name the file system refuses (too long)
        if out == Path(os.path.realpath(run_dir)):
            raise untrusted.InputError(f"out {str(cfg.out)!r} is the run folder itself; name a file in it (out=plan.json)",
                                       field="out")  # fmt: skip
    except untrusted.InputError as err:
        print(f"joinjax plan: {err} (out is written into hydra.run.dir)", file=sys.stderr)
        return 2
    cache = enable_compilation_cache()
    if cfg.x64:
        jax.config.update("jax_enable_x64", True)
    if header:
        print(robots_summary(), "\n", flush=True)
    try:
        robots = robot_pair(cfg)  # before any output: a bad name is the one line on stderr
        config = PlannerConfig.from_dict(OmegaConf.to_container(cfg.planner, resolve=True))  # so is a bad setting
        print(f"building scene {cfg.scene.get('name')!r} (seed {cfg.seed}) and the planner ...", file=sys.stderr, flush=True)
        log.info("building scene %s seed %s with anchor %s, complement %s", cfg.scene.get("name"), cfg.seed,
                 robots["anchor"], robots["complement"])  # fmt: skip
        world = build_world(OmegaConf.to_container(cfg.scene, resolve=False), seed=cfg.seed, **robots)
        planner = JoinPlanner(config, **robots)
        compile_s = compile_planner(planner, cache)
        compiles = planner.compile_count
        log.info("planning scene %s", world.name)
        plan = plan_scene(world, planner, make_annotator(cfg, world))
    except (JoinError, ValueError) as err:
        print(f"joinjax plan: {one_line_error(err)}", file=sys.stderr)
        return 2
    print(f"scene {world.name!r} seed {cfg.seed}")
    print(_timing_lines(plan.summary(), compile_s, planner.compile_count != compiles))
    log.info("plan: %s", plan.summary().replace("\n", " | "))
    try:
        out = plan.save(str(cfg.out), inside=run_dir)
    except JoinError as err:  # no permission, the disk full: still one line
        print(f"joinjax plan: {one_line_error(err)}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    if viz != "none":  # rerun: plan.rrd in the run directory, or a live viewer
        from joinjax.viz import log_plan

        rrd = run_dir / "plan.rrd" if viz == "rrd" else None
        try:
            log_plan(plan, world, path=rrd, spawn=viz == "spawn")
        except JoinError as err:
            print(f"joinjax plan: {one_line_error(err)}", file=sys.stderr)
            return 2
        print(f"wrote {rrd}" if rrd else "sent the plan to the rerun viewer")
    return 0


def version() -> str:
    import joinjax

    return f"joinjax {joinjax.__version__}"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    if argv[0] in ("-V", "--version", "version"):
        print(version())
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd == "plan":
        return run_hydra("plan", run_plan, rest)
    if cmd == "demo":
        return run_hydra("plan", lambda cfg: run_plan(cfg, header=True), rest, command="demo")
    if cmd == "eval":
        from joinjax.evaluation.cli import run_eval

        return run_hydra("eval", run_eval, rest)
    if cmd == "robots":
        print(robots_summary())
        return 0
    if cmd in ("bench", "bench-kinematics", "report"):
        from joinjax.experiments import run_script

        try:
            return run_script(cmd, rest)
        except JoinError as err:
            print(f"joinjax {cmd}: {one_line_error(err)}", file=sys.stderr)
            return 2
    print(f"joinjax: unknown command {cmd!r}; commands: {', '.join(COMMANDS)}\n\n{USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
