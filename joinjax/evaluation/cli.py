"""`joinjax eval`: the Hydra entry point of the simulated evaluation (configs/eval.yaml).

    joinjax eval scene=pour method=join seed=0 n_seeds=5
    joinjax eval -m method=join,anygrasp_standin scene=box_lift,pour seed='range(0,10)'
    joinjax eval -m experiment=paper_table              # configs/experiment/*.yaml
    joinjax eval -m experiment=weight_simplex hydra/launcher=slurm hydra.launcher.partition=cpu

One Hydra job runs the trials of seeds ``seed .. seed + n_seeds - 1`` of one configuration;
a multirun spreads jobs over processes (hydra-joblib-launcher, ``hydra.launcher.n_jobs``) or a
SLURM cluster (``hydra/launcher=slurm``, hydra-submitit-launcher). Each process keeps one
`JoinPlanner` per planner configuration and reuses it for every trial it runs (the planner
compiles once per shape bucket; weights and noise are traced values or host-side, so a weight
or noise sweep never recompiles). Each finished trial is one row file under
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

__all__ = ["run_eval", "run_trials", "trial_settings", "simplex_weights", "simplex_size", "get_planner", "main"]

log = logging.getLogger("joinjax.eval")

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


def get_planner(planner_config):
    """The process's `JoinPlanner` for ``planner_config`` (built once, kept for reuse)."""
    from joinjax.evaluation.kinematics import StretchKinematics
    from joinjax.planner import JoinPlanner

    if planner_config in _PLANNERS:
        _PLANNERS.move_to_end(planner_config)
        return _PLANNERS[planner_config]
    planner = JoinPlanner(planner_config)
    if hasattr(planner, "warmup"):
        planner.warmup()  # compile now, so no trial's planner times include compilation
    _PLANNERS[planner_config] = (planner, StretchKinematics(planner.complement))
    while len(_PLANNERS) > _MAX_PLANNERS:
        _PLANNERS.popitem(last=False)
    return _PLANNERS[planner_config]


def trial_settings(cfg) -> dict:
    """The trial-defining part of a composed eval config, as plain data (the key's input)."""
    from omegaconf import OmegaConf

    c = OmegaConf.to_container(cfg, resolve=True)
    method = dict(c["method"])
    weights = method.get("weights", [0.30, 0.35, 0.35])
    if c.get("weights") is not None:
        weights = list(c["weights"])
    if c.get("simplex_index") is not None:
        weights = list(simplex_weights(int(c["simplex_index"]), float(c.get("simplex_step", 0.05))))
    method["weights"] = [float(w) for w in weights]
    return {
        "scene": c["scene"],
        "method": method,
        "noise": dict(c.get("noise") or {}),
        "planner": dict(c.get("planner") or {}),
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
    return {
        "method": m.get("name", "join"), "method_base": m.get("base", "join"), "method_grasp": m.get("grasp", "join"),
        "w_d": m["weights"][0], "w_oee": m["weights"][1], "w_obase": m["weights"][2],
        "simplex_index": settings["simplex_index"],
        "grid_extent": b.extent, "grid_spacing": b.spacing, "n_headings": b.n_headings, "n_grid": b.n_candidates,
        "n_directions": g.n_directions, "n_rolls": g.n_rolls,
        "noise_angle_deg": float(n.get("angle_deg", 0.0)), "noise_pixel_std": float(n.get("pixel_std", 0.0)),
        "noise_depth_std": float(n.get("depth_std", 0.0)), "noise_hole_fraction": float(n.get("hole_fraction", 0.0)),
    }  # fmt: skip


def run_trials(settings: dict, seeds, results_dir, *, sweep: str = "default", resume: bool = True,
               echo=print) -> list[dict]:  # fmt: skip
    """Run (or skip, when finished and ``resume``) the trials of ``settings`` at ``seeds``.

    Returns the rows written in this call (skipped trials excluded).
    """
    import json

    from joinjax.evaluation.execution import ExecutionConfig
    from joinjax.evaluation.methods import MethodConfig
    from joinjax.evaluation.noise import NoiseConfig
    from joinjax.evaluation.results import RowStore, provenance, trial_key
    from joinjax.evaluation.trial import TrialConfig, run_trial
    from joinjax.planner import PlannerConfig

    store = RowStore(results_dir)
    planner_config = PlannerConfig.from_dict(settings["planner"])
    method = MethodConfig.from_dict(settings["method"])
    noise = NoiseConfig(**settings["noise"])
    execution = ExecutionConfig.from_dict(settings["execution"])
    seeds = [int(s) for s in seeds]
    written = []
    for i, seed in enumerate(seeds, 1):
        key = trial_key(settings, seed)
        if resume and store.has(key):
            echo(f"[{i}/{len(seeds)}] {key} finished before: skipped")
            continue
        planner, kin = get_planner(planner_config)
        compiles = planner.compile_count
        t0 = time.perf_counter()
        trial = TrialConfig(settings["scene"], seed, method, noise, execution, settings["adjustment"], settings["max_adjust_candidates"])
        try:
            row = run_trial(trial, planner, kin)
        except Exception as err:  # noqa: BLE001 - a bug must not end a sweep; the row says what happened
            import traceback

            tb = traceback.extract_tb(err.__traceback__)[-1]
            row = {"seed": seed, "method": method.name, "scene": _scene_name(settings["scene"]), "success": False,
                   "stage": "error", "completion": 0.0,
                   "reason": f"{type(err).__name__}: {err} ({Path(tb.filename).name}:{tb.lineno})"[:500]}  # fmt: skip
        row.update(_summary_columns(settings, planner_config))
        row.update(provenance(sweep))
        row.update(key=key, seed=seed, config=json.dumps(settings, sort_keys=True), t_trial=time.perf_counter() - t0)
        row["compiled"] = planner.compile_count != compiles  # its planner times include compilation
        store.write(key, row)
        written.append(row)
        what = "success" if row.get("success") else f"failed at {row.get('stage')}: {row.get('reason', '')[:120]}"
        echo(f"[{i}/{len(seeds)}] {row.get('scene', '?')} seed {seed} {method.name}: {what} "
             f"(completion {row.get('completion', 0.0):.2f}, {row['t_trial']:.1f} s)")  # fmt: skip
    return written


def _scene_name(scene) -> str:
    if isinstance(scene, dict):
        return str(scene.get("name", "?"))
    return Path(str(scene)).stem


def run_eval(cfg) -> int:
    """The Hydra task: the trials of one composed config (``joinjax eval``)."""
    import jax

    from joinjax.cli import enable_compilation_cache

    logging.getLogger("jax").setLevel(logging.WARNING)
    enable_compilation_cache()
    if cfg.get("x64"):
        jax.config.update("jax_enable_x64", True)
    settings = trial_settings(cfg)
    seeds = range(int(cfg.seed), int(cfg.seed) + int(cfg.get("n_seeds", 1)))
    run_trials(settings, seeds, Path(str(cfg.results_dir)), sweep=str(cfg.sweep), resume=bool(cfg.resume),
               echo=lambda s: print(s, flush=True))  # fmt: skip
    if not _in_multirun():
        from joinjax.evaluation.results import collect

        table = collect(Path(str(cfg.results_dir)), progress=False)
        print(f"{table.num_rows} trials in {Path(str(cfg.results_dir)) / 'trials.parquet'}")
    return 0


def _in_multirun() -> bool:
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # noqa: BLE001 - outside Hydra
        return False


def main(argv: list[str] | None = None) -> int:
    """``python -m joinjax.evaluation.cli [overrides]``: the same as ``joinjax eval``."""
    from joinjax.cli import _hydra

    return _hydra("eval", run_eval, list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
