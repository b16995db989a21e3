"""What the two Hydra entry points share (`joinjax.cli` and `joinjax.evaluation.cli`): the config
nodes made from the settings dataclasses (`register_configs`), running a task under Hydra with
one-line configuration errors, the JAX compilation cache, and the planner's warm-up behind a
progress bar. Private: imported by those two modules and by the package root (which stores the
config nodes on import, so Hydra's compose API works in any program that imports joinjax).
"""

from __future__ import annotations

import logging
import os
import re
import sys
import time
from pathlib import Path

from joinjax.errors import JoinError
from joinjax.resources import configs_dir

log = logging.getLogger("joinjax.cli")


# ---------------------------------------------------------------------- config nodes
def register_configs() -> None:
    """Store ``planner/default`` in Hydra's ConfigStore: every field of
    `joinjax.planner.PlannerConfig` at its default, generated from the dataclass, so the
    defaults are written once (there is no configs/planner/default.yaml to drift from them).
    `joinjax.evaluation` stores its own nodes likewise when it is imported (``noise/default``,
    ``joinjax/method/defaults``).

    The node is the plain data of ``PlannerConfig()`` (`joinjax.settings.to_plain`), not the
    dataclass as an OmegaConf structured config: OmegaConf 2.3 has no node type for a tuple of
    tuples (``grasp.virtual_limits``) nor for a tuple of mixed kinds (``base_pose.camera``).
    Types and ranges are checked where the config is built (`PlannerConfig.from_dict`); Hydra's
    struct mode still refuses an override of a key the node lacks (``planner.grasp.n_rollz=8``),
    naming it, and a ``+`` key reaches ``from_dict``, whose `ConfigError` names it too.
    Idempotent; `run_hydra` calls it, and the ConfigStore travels to sweep workers with Hydra's
    singleton state (joblib, submitit)."""
    from hydra.core.config_store import ConfigStore

    from joinjax.planner import PlannerConfig
    from joinjax.settings import to_plain

    ConfigStore.instance().store(group="planner", name="default", node=to_plain(PlannerConfig()), provider="joinjax")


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
    import yaml
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    # yaml.YAMLError: a config file (a scene of --config-dir) that is not YAML, or gives a key twice
    return JoinError, HydraException, OmegaConfBaseException, yaml.YAMLError


def enable_compilation_cache(path: str | None = None) -> Path:
    """JAX's persistent compilation cache (default ``~/.cache/joinjax/jax``, or JOINJAX_JAX_CACHE):
    the second start of the planner loads its compiled phases instead of compiling them."""
    import jax

    cache = Path(path or os.environ.get("JOINJAX_JAX_CACHE") or Path.home() / ".cache" / "joinjax" / "jax")
    cache.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    return cache


def compile_planner(planner, cache: Path | None, *, what: str = "the planner", progress: bool | None = None) -> float:
    """``planner.warmup()`` behind a "compiling ..." line and a bar whose ETA is the last
    compile time recorded in ``cache``; returns the seconds it took (compile or cache load)."""
    import hashlib

    import jax

    from joinjax.progress import expected_duration, record_duration, timed_stage

    robots = tuple(getattr(getattr(planner, r, None), "name", None) for r in ("anchor", "complement"))
    digest = hashlib.sha1(repr((planner.config, robots)).encode()).hexdigest()[:12]  # str hashes vary per process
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


def _own_scene_hint(err: BaseException) -> str:
    """For an unknown ``scene=<name>``: how a scene file outside configs/scene is given (its
    folder joins Hydra's search path; the file is then one more option of the ``scene`` group)."""
    from hydra.errors import MissingConfigException

    found = re.search(r"Could not find 'scene/([^']*)'", str(err)) if isinstance(err, MissingConfigException) else None
    if found is None:
        return ""
    stem = Path(found.group(1)).stem or "NAME"
    return (f"; a scene file of your own: save it as DIR/scene/{stem}.yaml and add --config-dir DIR "
            f"(scene={stem}; Python: joinjax.scene.build_world('path/to/{stem}.yaml'))")


def _config_dirs(args: list[str]) -> list[Path]:
    """The folders of ``--config-dir DIR`` / ``-cd DIR`` / ``--config-dir=DIR`` in ``args``."""
    dirs = []
    for i, arg in enumerate(args):
        if arg in ("--config-dir", "-cd") and i + 1 < len(args):
            dirs.append(Path(args[i + 1]))
        elif arg.startswith("--config-dir="):
            dirs.append(Path(arg.split("=", 1)[1]))
    return dirs


def check_config_dir_files(args: list[str]) -> None:
    """Read each file a ``--config-dir`` folder gives a group override (``scene=my_scene`` ->
    DIR/scene/my_scene.yaml; a sweep's ``scene=a,b`` -> both) through `joinjax.untrusted` before
    Hydra composes: Hydra expands YAML aliases unbounded, so a "billion laughs" file would take
    minutes and gigabytes before the scene's own checks saw it. The files are held to the scene
    files' limits (`joinjax.scene.MAX_SCENE_BYTES`, nesting, size after alias expansion, duplicate
    keys); their fields are validated later, where the composed config is built.

    Raises:
        InputError: naming the file (and, for a YAML problem, its line).
    """
    from joinjax import untrusted
    from joinjax.scene.loading import MAX_SCENE_BYTES

    dirs = _config_dirs(args)
    if not dirs:
        return
    for arg in args:
        key, sep, value = arg.partition("=")
        key = key.lstrip("+~").split("@", 1)[0]
        if not sep or not key or key.startswith("-") or "." in key or "(" in value:
            continue  # not a group's option (a field override, a flag, a sweep function)
        for name in value.split(","):
            name = name.strip()
            if not name or ".." in name or name.startswith(("/", "\\")):
                continue
            for folder in dirs:
                path = folder / key / f"{name}.yaml"
                if path.is_file():
                    text = untrusted.read_text(path, what=f"{key} file", max_bytes=MAX_SCENE_BYTES)
                    untrusted.load_yaml(text, source=str(path))


def run_hydra(config_name: str, fn, overrides: list[str], *, command: str | None = None) -> int:
    """Run ``fn(cfg)`` under Hydra on ``configs/<config_name>.yaml``; configuration errors (a bad
    override, an unknown option, a JoinError from the task) become one line on stderr and
    exit status 2. HYDRA_FULL_ERROR=1 keeps Hydra's own full traceback."""
    import hydra

    command = command or config_name
    status = {"rc": 0}
    register_configs()

    @hydra.main(config_path=str(configs_dir()), config_name=config_name, version_base=None)
    def _main(cfg):
        status["started"] = True
        status["rc"] = fn(cfg)

    full_error = bool(os.environ.get("HYDRA_FULL_ERROR"))
    argv = sys.argv
    sys.argv = [f"joinjax {command}", *overrides]
    os.environ["HYDRA_FULL_ERROR"] = "1"  # exceptions reach us instead of Hydra's trimmed traceback
    stderr = sys.stderr
    sys.stderr = _StderrWithoutHydraJobLine(stderr) if not full_error else stderr
    try:
        check_config_dir_files(overrides)
        _main()
    except _config_errors() as err:
        if full_error:
            raise
        message = one_line_error(err) + _own_scene_hint(err)
        if "submitit" in message:  # hydra/launcher=slurm without the plugin
            message += "; the SLURM launcher is the `slurm` extra: pip install 'joinjax[slurm]'"
        print(f"joinjax {command}: {message}", file=sys.stderr)
        return 2
    except (FileExistsError, NotADirectoryError) as err:
        if full_error or status.get("started"):
            raise
        # Hydra's own mkdir of the run (sweep) folder, before the task: a file stands on the path
        print(f"joinjax {command}: cannot create the run folder {err.filename}: {err.strerror} (a file stands on "
              "that path); give another hydra.run.dir (hydra.sweep.dir with -m) or move the file", file=sys.stderr)  # fmt: skip
        return 2
    except SystemExit as done:  # Hydra's --help, --cfg, --info end with sys.exit
        return done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
    finally:
        sys.argv = argv
        sys.stderr = stderr
        if not full_error:
            os.environ.pop("HYDRA_FULL_ERROR", None)
    return status["rc"]
