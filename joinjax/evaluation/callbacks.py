"""Hydra callbacks of `joinjax eval` (configured in configs/eval.yaml under ``hydra.callbacks``).

`CollectResults`: at the end of a multirun, merge the sweep's row files into
``results_dir/trials.parquet`` (and ``.csv``), in the launching process, once every job is
done: the joblib workers and SLURM tasks only ever write their own row files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

__all__ = ["CollectResults"]


class CollectResults(Callback):
    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from joinjax.evaluation.results import collect

        results_dir = Path(str(config.results_dir))
        if not (results_dir / "rows").is_dir():
            print(f"joinjax eval: no rows under {results_dir} to collect")
            return
        table = collect(results_dir)
        n_ok = sum(bool(v) for v in table.column("success").to_pylist()) if "success" in table.column_names else 0
        print(f"joinjax eval: {table.num_rows} trials ({n_ok} successful) in {results_dir / 'trials.parquet'}")
