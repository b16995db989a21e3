"""`joinjax eval`: the Hydra entry point of the simulated evaluation (configs/eval.yaml).

    joinjax eval scene=pour method=join seed=0 n_seeds=5
    joinjax eval -m method=join,anygrasp_standin scene=box_lift,pour seed='range(0,10)'
    joinjax eval -m experiment=paper_table              # configs/experiment/*.yaml
    joinjax eval -m experiment=weight_simplex hydra/launcher=slurm hydra.launcher.partition=cpu
    joinjax eval robots.anchor=jaco2 robots.complement=tiago scene=pour method=join
    joinjax eval -m experiment=embodiment                   # every anchor x complement pair

One Hydra job runs the trials of seeds ``seed .. seed + n_seeds - 1`` of one configuration;
a multirun spreads jobs over processes (hydra-joblib-launcher, ``hydra.launcher.n_jobs``) or a
SLURM cluster (``hydra/launcher=slurm``, hydra-submitit-launcher). Each process keeps one
`JoinPlanner` per planner configuration and reuses it for every trial it runs (the planner
compiles once per shape bucket; weights and noise are traced values or host-side, so a weight
or noise sweep never recompiles); the pair of robots (``robots.anchor``, ``robots.complement``,
configs/robots/) is part of every trial and of its key. Each finished trial is one row file under
``results_dir/rows`` (`joinjax.evaluation.results`); trials already there are skipped
(``resume=true``). At the end of a multirun the callback `CollectResults` merges them into
``results_dir/trials.parquet``.

Only this module reads configs; `run_trials` takes plain objects.
"""

from __future__ import annotations

import logging
import sys
import time
from collections import OrderedDict
from pathlib import Path

from joinjax.errors import JoinError
from joinjax.scores import DEFAULT_WEIGHTS

__all__ = ["EvalConfigError", "SweepProgress", "run_eval", "run_trials", "trial_settings", "simplex_weights",
           "simplex_size", "sweep_size", "get_planner", "main"]  # fmt: skip

log = logging.getLogger("joinjax.eval")


class EvalConfigError(JoinError, ValueError):
    """An eval setting (seed, weights, planner, method, noise, execution) that cannot be used;
    the message names the field and the override to fix."""


#: draw bars in this process (run_eval sets it: on in a single run on a terminal, off in sweep workers)
_PROGRESS = {"enabled": False}

#: part of every trial key: bump it when what a trial measures changes (execution, tasks,
#: metrics), so that resumed sweeps re-run the trials instead of reusing stale rows
EVAL_VERSION = 2

_PLANNERS: OrderedDict = OrderedDict()
_MAX_PLANNERS = 3


def simplex_size(step: float) -> int:
    n = int(round(1.0 / step))
    return (n + 1) * (n + 2) // 2


def simplex_weights(index: int, step: float = 0.05) -> tuple[float, float, float]:
    """The ``index``-th point (w_d, w_oee, w_obase) of the weight simplex at ``step``: all
    (i, j, n - i - j) / n, n = 1 / step, ordered by i then j (index 0 = (0, 0, 1))."""
    n = int(round(1.0 / step))
    if abs(n * step - 1.0) > 1e-9:
        raise ValueError(f"simplex_step must divide 1, got {step}")
    k = 0
    for i in range(n + 1):
        for j in range(n + 1 - i):
            if k == index:
                return (round(i / n, 10), round(j / n, 10), round((n - i - j) / n, 10))
            k += 1
    raise ValueError(f"simplex_index {index} out of range: the simplex at step {step} has {simplex_size(step)} points (0..{simplex_size(step) - 1})")


def get_planner(planner_config, anchor: str | None = None, complement: str | None = None):
    """The process's (`JoinPlanner`, `RobotKinematics`) for ``planner_config`` and the pair of
    robots (default: the paper's), built once, kept for reuse."""
    from joinjax.evaluation.kinematics import RobotKinematics
    from joinjax.planner import JoinPlanner
    from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT

    robots = {"anchor": anchor or DEFAULT_ANCHOR, "complement": complement or DEFAULT_COMPLEMENT}
    key = (planner_config, robots["anchor"], robots["complement"])
    if key in _PLANNERS:
        _PLANNERS.move_to_end(key)
        return _PLANNERS[key]
    planner = JoinPlanner(planner_config, **robots)
    if hasattr(planner, "warmup"):  # compile now, so no trial's planner times include compilation
        from jax import config as jax_config

        from joinjax._hydra import compile_planner

        cache = jax_config.jax_compilation_cache_dir
        compile_planner(planner, Path(cache) if cache else None, progress=_PROGRESS["enabled"])
    _PLANNERS[key] = (planner, RobotKinematics(planner.complement))
    while len(_PLANNERS) > _MAX_PLANNERS:
        _PLANNERS.popitem(last=False)
    return _PLANNERS[key]


def _deep_merge(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s values, nested dictionaries merged key by key."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out.get(k) or {}, v) if isinstance(v, dict) and isinstance(out.get(k, {}), dict) else v
    return out


def trial_settings(cfg) -> dict:
    """The trial-defining part of a composed eval config, as plain data (the key's input)."""
    from omegaconf import Container, OmegaConf

    # interpolations resolved in the whole config, except the scene's: a scene block is data (from
    # Python, `joinjax.scene.load_scene` reads a scene file as YAML), so a ``${...}`` in its text
    # stays that text instead of becoming a Hydra lookup
    plain = lambda v, resolve=True: OmegaConf.to_container(v, resolve=resolve) if isinstance(v, Container) else v  # noqa: E731
    c = {k: plain(v) for k, v in cfg.items() if k != "scene"}
    c["scene"] = plain(cfg.scene, resolve=False)
    method = dict(c["method"])
    # a method may set planner settings (join_plus: planner.grasp.rollout); they join the planner's
    planner = _deep_merge(dict(c.get("planner") or {}), method.pop("planner", None) or {})
    weights = method.get("weights", list(DEFAULT_WEIGHTS))
    if c.get("weights") is not None:
        weights = list(c["weights"])
    if c.get("simplex_index") is not None:
        weights = list(simplex_weights(int(c["simplex_index"]), float(c.get("simplex_step", 0.05))))
    method["weights"] = [float(w) for w in weights]
    return {
        "scene": c["scene"],
        "robots": _robot_pair(c.get("robots")),
        "method": method,
        "noise": dict(c.get("noise") or {}),
        "planner": planner,
        "execution": dict(c.get("execution") or {}),
        "adjustment": bool(c.get("adjustment", True)),
        "max_adjust_candidates": int(c.get("max_adjust_candidates", 64)),
        "simplex_index": c.get("simplex_index"),
        "x64": bool(c.get("x64", False)),
        "eval_version": EVAL_VERSION,
    }


def _summary_columns(settings: dict, planner_config) -> dict:
    m, n = settings["method"], settings["noise"]
    b, g = planner_config.base_pose, planner_config.grasp
    robots = _robots(settings)
    return {
        "anchor": robots["anchor"], "complement": robots["complement"],
        "method": m.get("name", "join"), "method_base": m.get("base", "join"), "method_grasp": m.get("grasp", "join"),
        "w_d": m["weights"][0], "w_oee": m["weights"][1], "w_obase": m["weights"][2],
        "simplex_index": settings["simplex_index"],
        "grid_extent": b.extent, "grid_spacing": b.spacing, "n_headings": b.n_headings, "n_grid": b.n_candidates,
        "n_directions": g.n_directions, "n_rolls": g.n_rolls,
        "noise_angle_deg": float(n.get("angle_deg", 0.0)), "noise_pixel_std": float(n.get("pixel_std", 0.0)),
        "noise_depth_std": float(n.get("depth_std", 0.0)), "noise_hole_fraction": float(n.get("hole_fraction", 0.0)),
    }  # fmt: skip


def _robot_pair(robots) -> dict:
    """``{"anchor", "complement"}`` of the ``robots`` group (configs/robots/; defaults: the
    paper's pair), each checked for its role (`joinjax.robots.check_role`); an
    `EvalConfigError` naming the override otherwise."""
    from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT, check_role

    robots = dict(robots or {})
    unknown = sorted(set(robots) - {"anchor", "complement"})
    if unknown:
        raise EvalConfigError(f"robots: unknown setting(s) {unknown}; valid: ['anchor', 'complement']")
    out = {"anchor": str(robots.get("anchor") or DEFAULT_ANCHOR), "complement": str(robots.get("complement") or DEFAULT_COMPLEMENT)}
    for role, name in out.items():
        try:
            check_role(name, role)
        except JoinError as err:
            raise EvalConfigError(f"robots.{role}: {err}") from err
    return out


def _robots(settings: dict) -> dict:
    """``settings["robots"]`` with the defaults filled in (settings made before robots were a
    setting name none)."""
    from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT

    r = dict(settings.get("robots") or {})
    return {"anchor": r.get("anchor") or DEFAULT_ANCHOR, "complement": r.get("complement") or DEFAULT_COMPLEMENT}


def run_trials(settings: dict, seeds, results_dir, *, sweep: str = "default", resume: bool = True,
               echo=print, progress: bool | None = False) -> list[dict]:  # fmt: skip
    """Run (or skip, when finished and ``resume``) the trials of ``settings`` at ``seeds``.

    ``echo`` gets one line per trial; ``progress`` draws a bar with the outcome counts on stderr
    (None: when stderr is a terminal). Returns the rows written in this call (skipped trials
    excluded).

    Raises:
        EvalConfigError: a planner, method, noise or execution setting that its config rejects,
            or a method the complement cannot run (`joinjax.evaluation.methods.check_method_robot`).
    """
    import json

    from joinjax.evaluation.execution import ExecutionConfig
    from joinjax.evaluation.methods import MethodConfig
    from joinjax.evaluation.noise import NoiseConfig
    from joinjax.evaluation.results import RowStore, provenance, trial_key
    from joinjax.evaluation.trial import TrialConfig, run_trial
    from joinjax.planner import PlannerConfig
    from joinjax.progress import TrialProgress
    from joinjax.settings import from_mapping

    store = RowStore(results_dir)
    planner_config = _checked("planner", PlannerConfig.from_dict, settings["planner"])
    method = _checked("method", MethodConfig.from_dict, settings["method"])
    noise = _checked("noise", lambda d: from_mapping(NoiseConfig, d, "noise"), settings["noise"])
    execution = _checked("execution", ExecutionConfig.from_dict, settings["execution"])
    robots = _robots(settings)
    _check_pair(method, robots, execution)
    seeds = [int(s) for s in seeds]
    written = []
    bar = TrialProgress(len(seeds), desc=f"{method.name} on {_scene_name(settings['scene'])}", enabled=progress)
    say = bar.write if echo is print else echo  # lines printed above the bar, not through it
    for i, seed in enumerate(seeds, 1):
        key = trial_key(settings, seed)
        if resume and store.has(key):
            say(f"[{i}/{len(seeds)}] {key} finished before: skipped")
            bar.update({"skipped": True})
            continue
        planner, kin = get_planner(planner_config, **robots)
        compiles = planner.compile_count
        t0 = time.perf_counter()
        trial = TrialConfig(settings["scene"], seed, method, noise, execution, settings["adjustment"],
                            settings["max_adjust_candidates"], **robots)  # fmt: skip
        try:
            row = run_trial(trial, planner, kin)
        except Exception as err:  # noqa: BLE001 - a bug must not end a sweep; the row says what happened
            import traceback

            tb = traceback.extract_tb(err.__traceback__)[-1]
            row = {"seed": seed, "method": method.name, "scene": _scene_name(settings["scene"]), **robots, "success": False,
                   "stage": "error", "completion": 0.0,
                   "reason": f"{type(err).__name__}: {err} ({Path(tb.filename).name}:{tb.lineno})"[:500]}  # fmt: skip
            log.warning("trial %s raised %s", key, row["reason"])
        row.update(_summary_columns(settings, planner_config))
        row.update(provenance(sweep))
        row.update(key=key, seed=seed, config=json.dumps(settings, sort_keys=True), t_trial=time.perf_counter() - t0)
        row["compiled"] = planner.compile_count != compiles  # its planner times include compilation
        store.write(key, row)
        written.append(row)
        what = "success" if row.get("success") else f"failed at {row.get('stage')}: {row.get('reason', '')[:120]}"
        say(f"[{i}/{len(seeds)}] {row.get('scene', '?')} seed {seed} {method.name}: {what} "
            f"(completion {row.get('completion', 0.0):.2f}, {row['t_trial']:.1f} s)")  # fmt: skip
        log.info("trial %s: %s", key, what)
        bar.update(row)
    bar.close()
    if bar.counts:
        log.info("trials of %s: %s", method.name, bar.postfix())
    return written


def _check_pair(method, robots: dict, execution=None) -> None:
    """`EvalConfigError` for a robot name that cannot take its role, a method the complement
    cannot run, or an ``execution.joint_cost`` of the wrong length for it (before any trial: a
    sweep does not fill with failed rows)."""
    from joinjax.evaluation.methods import UnsupportedRobotError, check_method_robot
    from joinjax.robots import REGISTRY

    robots = _robot_pair(robots)
    spec = REGISTRY[robots["complement"]]
    try:
        check_method_robot(method, spec)
    except UnsupportedRobotError as err:
        raise EvalConfigError(str(err)) from err
    cost = getattr(execution, "joint_cost", None)
    if cost is not None and len(cost) != 1 + len(spec.arm_joints):
        raise EvalConfigError(f"execution.joint_cost: {spec.name} has {1 + len(spec.arm_joints)} task joints (base forward, "
                              f"{', '.join(spec.arm_joints)}); got {len(cost)} costs {tuple(cost)}")  # fmt: skip


def _checked(field: str, build, value):
    """``build(value)``, a bad value re-raised as a one-line `EvalConfigError` naming ``field``."""
    try:
        return build(value)
    except JoinError:
        raise
    except (TypeError, ValueError, KeyError) as err:
        raise EvalConfigError(f"{field}: {err} (got {value!r}); fix the {field}.* override") from err


def _scene_name(scene) -> str:
    if isinstance(scene, dict):
        return str(scene.get("name", "?"))
    return Path(str(scene)).stem


def run_eval(cfg) -> int:
    """The Hydra task: the trials of one composed config (``joinjax eval``)."""
    import jax

    from joinjax._hydra import enable_compilation_cache
    from joinjax.progress import progress_enabled

    logging.getLogger("jax").setLevel(logging.WARNING)
    for field in ("seed", "n_seeds"):
        value = cfg.get(field, 0)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise EvalConfigError(f"{field} must be a non-negative integer; got {value!r} (e.g. {field}=3)")
    enable_compilation_cache()
    if cfg.get("x64"):
        jax.config.update("jax_enable_x64", True)
    multirun = _in_multirun()
    _PROGRESS["enabled"] = not multirun and progress_enabled()  # sweep workers would draw over each other
    try:
        settings = trial_settings(cfg)
    except (TypeError, ValueError) as err:
        raise EvalConfigError(f"{err}") from err
    from joinjax.scene import load_scene

    load_scene(settings["scene"])  # a scene that does not validate: a SceneError (exit 2) before any trial or row
    seeds = range(int(cfg.seed), int(cfg.seed) + int(cfg.get("n_seeds", 1)))
    run_trials(settings, seeds, Path(str(cfg.results_dir)), sweep=str(cfg.sweep), resume=bool(cfg.resume),
               progress=_PROGRESS["enabled"])  # fmt: skip
    if not multirun:
        from joinjax.evaluation.results import collect

        table = collect(Path(str(cfg.results_dir)), progress=False)
        print(f"{table.num_rows} trials in {Path(str(cfg.results_dir)) / 'trials.parquet'}")
    return 0


def sweep_size(task_overrides, sweeper_params=None) -> int | None:
    """Jobs of a Hydra basic sweep: the product of the value counts of its sweep overrides
    (``scene=a,b seed=range(0,3)`` -> 6); the command line wins over ``hydra.sweeper.params``.
    None when an override cannot be counted (another sweeper's syntax)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    merged = {}
    for key, value in dict(sweeper_params or {}).items():
        merged[str(key)] = f"{key}={value}"
    parser = OverridesParser.create()
    try:
        for o in parser.parse_overrides(list(task_overrides)):
            merged[o.key_or_group] = o.input_line
        n = 1
        for o in parser.parse_overrides(list(merged.values())):
            if o.is_sweep_override():
                n *= len(list(o.sweep_string_iterator()))
        return n
    except Exception:  # noqa: BLE001 - a sweeper syntax we do not count
        return None


class _RowWatcher:
    """Polls ``rows/`` for the row files sweep workers write; feeds a `TrialProgress`."""

    def __init__(self, rows_dir: Path, total: int | None, interval_s: float = 1.0):
        import threading

        from joinjax.progress import TrialProgress

        self.rows_dir, self.interval_s = rows_dir, interval_s
        self.seen = set(rows_dir.glob("*.json")) if rows_dir.is_dir() else set()
        if total is not None:
            total = max(total - len(self.seen), 0) or None  # rows there before are skipped trials
        self.bar = TrialProgress(total or 0, desc="sweep")
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> _RowWatcher:
        self._thread.start()
        return self

    def poll(self) -> int:
        """Count the row files that appeared since the last poll; returns how many."""
        import json

        new = sorted(set(self.rows_dir.glob("*.json")) - self.seen) if self.rows_dir.is_dir() else []
        for path in new:
            try:
                row = json.loads(path.read_text())
            except (OSError, ValueError):
                continue  # being replaced right now: next poll
            self.seen.add(path)
            self.bar.update(row)
        return len(new)

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.poll()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()
        self.poll()
        self.bar.close()


try:
    from hydra.experimental.callback import Callback as _Callback
except ImportError:  # pragma: no cover - hydra is a core dependency
    _Callback = object


class SweepProgress(_Callback):
    """In the process that launches ``joinjax eval -m``: a bar over the sweep's trials with an ETA
    and outcome counts, fed by the row files the workers write (only when stderr is a terminal;
    configured in configs/eval.yaml under ``hydra.callbacks``)."""

    def __init__(self) -> None:
        self._watcher = None

    def on_multirun_start(self, config, **kwargs) -> None:
        from joinjax.progress import progress_enabled

        if not progress_enabled():
            return
        from omegaconf import OmegaConf

        jobs = sweep_size(OmegaConf.to_container(config.hydra.overrides.task),
                          OmegaConf.to_container(config.hydra.sweeper.get("params") or {}))  # fmt: skip
        total = jobs * int(config.get("n_seeds", 1)) if jobs else None
        self._watcher = _RowWatcher(Path(str(config.results_dir)) / "rows", total).start()

    def on_multirun_end(self, config, **kwargs) -> None:
        if self._watcher is not None:
            self._watcher.stop()
            self._watcher = None


def _in_multirun() -> bool:
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # noqa: BLE001 - outside Hydra
        return False


def main(argv: list[str] | None = None) -> int:
    """``python -m joinjax.evaluation.cli [overrides]``: the same as ``joinjax eval``."""
    from joinjax._hydra import run_hydra

    return run_hydra("eval", run_eval, list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    # `python -m joinjax.evaluation.cli`: run the importable module's `main`, not this __main__
    # copy. A launcher pickles the job function; one of __main__ travels by value with a fresh
    # copy of its globals per job (the process's planners, `get_planner`, rebuilt for every job
    # of a joblib worker), one of the package module by reference.
    from joinjax.evaluation.cli import main as _main

    sys.exit(_main())
