"""Simulated evaluation of JOIN: kinematic execution in MuJoCo, metrics, baselines, ablations,
robustness to VLM and depth errors, and Hydra sweeps (`joinjax eval`).

    from joinjax.evaluation import TrialConfig, run_trial, METHODS
    row = run_trial(TrialConfig("pour", seed=0, method=METHODS["join"]), planner)

* `execute` / `KinematicSim` (`joinjax.evaluation.execution`, `.sim`): drive, reach, approach,
  grasp and the task motion, collision-checked; `joinjax.evaluation.tasks`: each task's extent
  and success rule;
* `METHODS`, `MethodConfig`, `propose` (`joinjax.evaluation.methods`): JOIN, its ablations and
  the AnyGrasp + SAM3 stand-in (`joinjax.evaluation.baseline`);
* `NoiseConfig`, `NoisyAnnotator`, `NoisyObserver` (`joinjax.evaluation.noise`);
* `run_trial`, `TrialConfig` (`joinjax.evaluation.trial`): one trial's metrics;
* `RowStore`, `collect`, `trial_key` (`joinjax.evaluation.results`): the results table;
* `run_eval` (`joinjax.evaluation.cli`): the Hydra task of ``joinjax eval``.
"""

from joinjax.evaluation.execution import ExecutionConfig, ExecutionResult, execute
from joinjax.evaluation.methods import METHODS, MethodConfig, Proposal, propose
from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver, noisy_depth, perturb_direction
from joinjax.evaluation.results import RowStore, collect, load_table, trial_key
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.tasks import TaskSpec, build_task, task_kind
from joinjax.evaluation.trial import TrialConfig, run_trial

__all__ = [
    "METHODS",
    "ExecutionConfig",
    "ExecutionResult",
    "KinematicSim",
    "MethodConfig",
    "NoiseConfig",
    "NoisyAnnotator",
    "NoisyObserver",
    "Proposal",
    "RowStore",
    "TaskSpec",
    "TrialConfig",
    "build_task",
    "collect",
    "execute",
    "load_table",
    "noisy_depth",
    "perturb_direction",
    "propose",
    "run_trial",
    "task_kind",
    "trial_key",
]


def _store_config_nodes() -> None:
    """Hydra's nodes of `joinjax eval`, generated from the dataclasses so that no YAML repeats a
    default: ``noise/default`` (`NoiseConfig`, eval.yaml's ``noise: default``) and
    ``joinjax/method/defaults`` (every `MethodConfig` field at its default: each
    configs/method/*.yaml lists it first and sets only what makes it that method). Stored when
    this package is imported (any ``joinjax.evaluation`` import), as `joinjax` stores
    ``planner/default``."""
    from hydra.core.config_store import ConfigStore

    from joinjax.settings import to_plain

    store = ConfigStore.instance()
    store.store(group="noise", name="default", node=to_plain(NoiseConfig()), provider="joinjax")
    store.store(group="joinjax/method", name="defaults", node=to_plain(MethodConfig()), provider="joinjax")


_store_config_nodes()

