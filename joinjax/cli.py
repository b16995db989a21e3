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
import time
from pathlib import Path

import numpy as np

from joinjax.errors import JoinError
from joinjax.resources import configs_dir

__all__ = ["COMMANDS", "USAGE", "configs_dir", "enable_compilation_cache", "main", "one_line_error", "run_plan"]

USAGE = __doc__
COMMANDS = ("plan", "demo", "eval", "robots", "bench", "bench-kinematics", "report")

log = logging.getLogger("joinjax.cli")


# ---------------------------------------------------------------------- errors
def one_line_error(err: BaseException) -> str:
    """``err`` as one line: Hydra's multi-line composition errors (option lists, search paths)
    folded, the OmegaConf cause appended, the HYDRA_FULL_ERROR hint dropped."""
    lines, options = [], []
    for raw in str(err).splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("Config search path") or line.startswith("provider="):
            break
        if raw.startswith("\t"):  # Hydra lists the options of a group one per tab-indented line
            options.append(line)
            continue
        if options:
            lines[-1] += " " + ", ".join(options)
            options = []
        lines.append(line.rstrip(":") + (":" if line.endswith(":") else ""))
    if options:
        lines[-1] += " " + ", ".join(options)
    cause = err.__cause__
    if cause is not None and str(cause).strip():
        first = str(cause).strip().splitlines()[0]
        if not any(first in line for line in lines):
            lines.append(first)
    text = "; ".join(s.rstrip(".;") for s in lines) or type(err).__name__
    return f"{type(err).__name__}: {text}"


def _config_errors() -> tuple[type[BaseException], ...]:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return JoinError, HydraException, OmegaConfBaseException


# ---------------------------------------------------------------------- commands
def robots_summary() -> str:
    import joinjax

    lines = []
    for name in ("kinova_gen3", "stretch3"):
        robot = joinjax.load_robot(name)
        lines.append(f"{name}: {robot.nq} joints, tool frame {robot.tool_frame!r}")
        for j, lo, hi, h in zip(robot.joint_names, robot.lower, robot.upper, robot.home, strict=True):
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


def compile_planner(planner, cache: Path | None, *, what: str = "the planner", progress: bool | None = None) -> float:
    """``planner.warmup()`` behind a "compiling ..." line and a bar whose ETA is the last
    compile time recorded in ``cache``; returns the seconds it took (compile or cache load)."""
    import hashlib

    import jax

    from joinjax.progress import expected_duration, record_duration, timed_stage

    digest = hashlib.sha1(repr(planner.config).encode()).hexdigest()[:12]  # str hashes vary per process
    key = f"warmup:{jax.default_backend()}:{jax.config.jax_enable_x64}:{digest}"
    expected = expected_duration(cache, key)
    hint = f"~{expected:.0f} s last time" if expected else "first time: a minute or two on a CPU"
    print(f"compiling {what} ({hint}; cached in {cache}) ...", file=sys.stderr, flush=True)
    log.info("compiling %s (expected %s s, cache %s)", what, expected, cache)
    t0 = time.perf_counter()
    with timed_stage("compiling", expected, enabled=progress):
        planner.warmup()
    seconds = time.perf_counter() - t0
    record_duration(cache, key, seconds)
    log.info("compiled %s in %.1f s", what, seconds)
    return seconds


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
    cache = enable_compilation_cache()
    if cfg.x64:
        jax.config.update("jax_enable_x64", True)
    if header:
        print(robots_summary(), "\n", flush=True)
    try:
        print(f"building scene {cfg.scene.get('name')!r} (seed {cfg.seed}) and the planner ...", file=sys.stderr, flush=True)
        log.info("building scene %s seed %s", cfg.scene.get("name"), cfg.seed)
        world = build_world(OmegaConf.to_container(cfg.scene, resolve=True), seed=cfg.seed)
        planner = JoinPlanner(PlannerConfig.from_dict(OmegaConf.to_container(cfg.planner, resolve=True)))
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
    out = Path(HydraConfig.get().runtime.output_dir) / cfg.out
    plan.save(out)
    print(f"wrote {out}")
    if viz != "none":  # rerun: plan.rrd in the run directory, or a live viewer
        from joinjax.viz import log_plan

        rrd = Path(HydraConfig.get().runtime.output_dir) / "plan.rrd" if viz == "rrd" else None
        try:
            log_plan(plan, world, path=rrd, spawn=viz == "spawn")
        except JoinError as err:
            print(f"joinjax plan: {one_line_error(err)}", file=sys.stderr)
            return 2
        print(f"wrote {rrd}" if rrd else "sent the plan to the rerun viewer")
    return 0


class _StderrWithoutHydraJobLine:
    """stderr, less the "Error executing job with overrides: [...]" line Hydra writes before it
    re-raises a job's exception (the one-line error that follows says it all)."""

    PREFIX = "Error executing job with overrides: "

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        if text.startswith(self.PREFIX):
            log.debug("%s", text.rstrip())
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _hydra(config_name: str, fn, overrides: list[str], *, command: str | None = None) -> int:
    """Run ``fn(cfg)`` under Hydra on ``configs/<config_name>.yaml``; configuration errors (a bad
    override, an unknown option, a JoinError from the task) become one line on stderr and
    exit status 2. HYDRA_FULL_ERROR=1 keeps Hydra's own full traceback."""
    import hydra

    command = command or config_name
    status = {"rc": 0}

    @hydra.main(config_path=str(configs_dir()), config_name=config_name, version_base=None)
    def _main(cfg):
        status["rc"] = fn(cfg)

    full_error = bool(os.environ.get("HYDRA_FULL_ERROR"))
    argv = sys.argv
    sys.argv = [f"joinjax {command}", *overrides]
    os.environ["HYDRA_FULL_ERROR"] = "1"  # exceptions reach us instead of Hydra's trimmed traceback
    stderr = sys.stderr
    sys.stderr = _StderrWithoutHydraJobLine(stderr) if not full_error else stderr
    try:
        _main()
    except _config_errors() as err:
        if full_error:
            raise
        message = one_line_error(err)
        if "submitit" in message:  # hydra/launcher=slurm without the plugin
            message += "; the SLURM launcher is the `slurm` extra: pip install 'joinjax[slurm]'"
        print(f"joinjax {command}: {message}", file=sys.stderr)
        return 2
    except SystemExit as done:  # Hydra's --help, --cfg, --info end with sys.exit
        return done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
    finally:
        sys.argv = argv
        sys.stderr = stderr
        if not full_error:
            os.environ.pop("HYDRA_FULL_ERROR", None)
    return status["rc"]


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
        return _hydra("plan", run_plan, rest)
    if cmd == "demo":
        return _hydra("plan", lambda cfg: run_plan(cfg, header=True), rest, command="demo")
    if cmd == "eval":
        from joinjax.evaluation.cli import run_eval

        return _hydra("eval", run_eval, rest)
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
