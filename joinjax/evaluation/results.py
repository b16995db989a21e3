"""The results table: one row per trial, provenance on every row, resumable sweeps.

Layout of a results folder (``results_dir``, one per sweep):

    rows/<key>.json     one finished trial (written atomically: a temporary file, then a rename)
    trials.parquet      every row in one tidy table (`collect`; the Hydra callback writes it at
                        the end of a multirun, `experiments/report.py` reads it)
    trials.csv          the same as CSV (the ``config`` column holds JSON)

A trial's KEY is the first 16 hex digits of the SHA-1 of the canonical JSON (sorted keys) of
everything that defines it: the scene, the seed, the method, the noise, the planner, the
execution settings and the metric settings; not where results go, not how many jobs run. A
sweep re-run with ``resume=true`` (the default) skips every trial whose row file exists, so an
interrupted sweep continues where it stopped, and overlapping sweeps never redo a trial.

Provenance columns on every row: ``key``, ``sweep``, ``git_rev`` (``git rev-parse HEAD`` of the
repository, "unknown" outside one), ``git_dirty`` (uncommitted changes to tracked files),
``joinjax_version``, ``jax_version``, ``mujoco_version``, ``hostname``, ``finished_at`` (UTC,
ISO 8601), ``config`` (the full trial-defining config as JSON) and the ``seed``.
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import math
import os
import socket
import subprocess
from pathlib import Path

import numpy as np

__all__ = [
    "trial_key",
    "RowStore",
    "provenance",
    "collect",
    "load_table",
    "PROVENANCE_COLUMNS",
    "REQUIRED_COLUMNS",
]

PROVENANCE_COLUMNS = ("key", "sweep", "seed", "git_rev", "git_dirty", "joinjax_version", "jax_version",
                      "mujoco_version", "hostname", "finished_at", "config")  # fmt: skip
#: columns every row has (failed trials included); the rest may be null
REQUIRED_COLUMNS = PROVENANCE_COLUMNS + ("method", "scene", "success", "stage", "reason", "completion")


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_jsonable)


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (tuple, set)):
        return list(x)
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def trial_key(trial_config: dict, seed: int) -> str:
    """Key of one trial: SHA-1 (16 hex digits) of its canonical config JSON and seed."""
    return hashlib.sha1(_canonical({"config": trial_config, "seed": int(seed)}).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=4)
def _git(repo: str) -> tuple[str, bool]:
    try:
        rev = subprocess.run(["git", "-C", repo, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return "unknown", False
        dirty = subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)  # fmt: skip
        return rev.stdout.strip(), bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return "unknown", False


@functools.lru_cache(maxsize=1)
def _versions() -> dict:
    import jax
    import mujoco

    import joinjax

    return {"joinjax_version": joinjax.__version__, "jax_version": jax.__version__, "mujoco_version": mujoco.__version__}


def provenance(sweep: str, repo: str | Path | None = None) -> dict:
    """The provenance columns other than key / seed / config."""
    repo = str(repo or Path(__file__).resolve().parents[2])
    rev, dirty = _git(repo)
    return {"sweep": sweep, "git_rev": rev, "git_dirty": dirty, **_versions(), "hostname": socket.gethostname(),
            "finished_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}  # fmt: skip


class RowStore:
    """The ``rows/`` folder of a results directory (safe with many writer processes)."""

    def __init__(self, results_dir: str | Path):
        self.dir = Path(results_dir)
        self.rows_dir = self.dir / "rows"

    def path(self, key: str) -> Path:
        return self.rows_dir / f"{key}.json"

    def has(self, key: str) -> bool:
        return self.path(key).is_file()

    def write(self, key: str, row: dict) -> Path:
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        path = self.path(key)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(_canonical(_clean(row)) + "\n")
        tmp.replace(path)
        return path

    def read(self, key: str) -> dict:
        return json.loads(self.path(key).read_text())

    def keys(self) -> list[str]:
        return sorted(p.stem for p in self.rows_dir.glob("*.json")) if self.rows_dir.is_dir() else []

    def rows(self, progress: bool = False) -> list[dict]:
        paths = sorted(self.rows_dir.glob("*.json")) if self.rows_dir.is_dir() else []
        if progress and len(paths) > 200:
            from tqdm import tqdm

            paths = tqdm(paths, desc="reading rows", unit="row")
        return [json.loads(p.read_text()) for p in paths]


def _clean(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None  # JSON has no NaN; null reads back as a missing value
        out[k] = v
    return out


def _table(rows: list[dict]):
    import pyarrow as pa

    columns: dict[str, list] = {}
    for r in rows:
        for k in r:
            columns.setdefault(k, None)
    data = {}
    for k in columns:
        values = [r.get(k) for r in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds and kinds <= {bool}:
            arr = pa.array(values, pa.bool_())
        elif kinds and kinds <= {int, bool}:
            arr = pa.array([None if v is None else int(v) for v in values], pa.int64())
        elif kinds and kinds <= {int, float, bool}:
            arr = pa.array([None if v is None else float(v) for v in values], pa.float64())
        else:
            arr = pa.array([None if v is None else (v if isinstance(v, str) else _canonical(v)) for v in values], pa.string())
        data[k] = arr
    first = [c for c in PROVENANCE_COLUMNS if c in data]
    order = first + [c for c in data if c not in first]
    return pa.table({k: data[k] for k in order})


def collect(results_dir: str | Path, *, csv: bool = True, progress: bool = True):
    """Merge ``rows/*.json`` into ``trials.parquet`` (and ``trials.csv``); returns the pyarrow Table."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    store = RowStore(results_dir)
    rows = store.rows(progress=progress)
    table = _table(rows)
    store.dir.mkdir(parents=True, exist_ok=True)
    tmp = store.dir / ".trials.parquet.tmp"
    pq.write_table(table, tmp)
    tmp.replace(store.dir / "trials.parquet")
    if csv and table.num_rows:
        pcsv.write_csv(table, store.dir / "trials.csv")
    return table


def load_table(path: str | Path):
    """A results table: a ``trials.parquet`` / ``.csv`` file, or a results folder (its rows are
    collected first when it has no ``trials.parquet`` newer than them)."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        pq_path = path / "trials.parquet"
        rows = RowStore(path).rows_dir
        newest = max((p.stat().st_mtime for p in rows.glob("*.json")), default=0.0) if rows.is_dir() else 0.0
        if not pq_path.is_file() or pq_path.stat().st_mtime < newest:
            return collect(path, csv=False)
        return pq.read_table(pq_path)
    if path.suffix == ".csv":
        return pcsv.read_csv(path)
    return pq.read_table(path)
