"""Progress bars of the command line: on stderr, and only when stderr is a terminal.

    with timed_stage("compiling the planner", expected_s=40.0):   # a bar of elapsed / expected
        planner.warmup()
    bar = TrialProgress(total=10)                                 # trials, with outcome counts
    bar.update({"success": True}); bar.close()

Set JOINJAX_PROGRESS=0 to turn them off, =1 to force them on (e.g. under a pager). Nothing here
prints results: the bars go to stderr, results to stdout.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import threading
import time
from collections import Counter
from pathlib import Path

__all__ = ["TrialProgress", "expected_duration", "outcome", "progress_enabled", "record_duration", "timed_stage"]

log = logging.getLogger("joinjax.progress")


def progress_enabled(stream=None) -> bool:
    """Whether to draw bars on ``stream`` (stderr): JOINJAX_PROGRESS=0/1 decides, else a TTY."""
    flag = os.environ.get("JOINJAX_PROGRESS", "").strip().lower()
    if flag in ("0", "false", "no", "off"):
        return False
    if flag in ("1", "true", "yes", "on"):
        return True
    stream = stream or sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


# ---------------------------------------------------------------------- durations seen before
def _durations_file(folder: str | Path) -> Path:
    return Path(folder) / "joinjax_durations.json"


def expected_duration(folder: str | Path | None, key: str) -> float | None:
    """The last recorded duration (s) of ``key`` in ``folder`` (the JAX cache), None if none."""
    if folder is None:
        return None
    try:
        value = json.loads(_durations_file(folder).read_text()).get(key)
    except (OSError, ValueError):
        return None
    return float(value) if isinstance(value, (int, float)) and value > 0 else None


def record_duration(folder: str | Path | None, key: str, seconds: float) -> None:
    """Remember ``seconds`` for ``key`` (best effort: an unwritable folder is only logged)."""
    if folder is None:
        return
    path = _durations_file(folder)
    try:
        data = json.loads(path.read_text()) if path.is_file() else {}
        data[key] = round(float(seconds), 3)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
        os.replace(tmp, path)
    except (OSError, ValueError) as err:
        log.debug("could not record the duration of %s in %s: %s", key, path, err)


# ---------------------------------------------------------------------- bars
@contextlib.contextmanager
def timed_stage(desc: str, expected_s: float | None = None, *, enabled: bool | None = None):
    """A bar of elapsed seconds against ``expected_s`` (its ETA) while the block runs.

    Without an expectation the bar counts seconds only. The bar is redrawn by a daemon thread
    twice a second, since the block (a compilation) cannot report progress itself.
    """
    enabled = progress_enabled() if enabled is None else enabled
    if not enabled:
        yield
        return
    from tqdm import tqdm

    total = round(expected_s, 1) if expected_s else None
    bar = tqdm(total=total, desc=desc, unit="s", file=sys.stderr, leave=False, dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
               if total else "{desc}: {n:.0f} s")  # fmt: skip
    done = threading.Event()
    t0 = time.perf_counter()

    def tick():
        while not done.wait(0.5):
            elapsed = time.perf_counter() - t0
            bar.n = min(elapsed, total * 0.99) if total else elapsed  # never claims done before it is
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        bar.close()


def outcome(row: dict) -> str:
    """A trial row's outcome for the counts: ``success``, ``failed@<stage>`` or ``skipped``."""
    if row.get("skipped"):
        return "skipped"
    return "success" if row.get("success") else f"failed@{row.get('stage', '?')}"


class TrialProgress:
    """A bar over trials with an ETA and the outcome counts so far as its postfix."""

    def __init__(self, total: int, desc: str = "trials", *, enabled: bool | None = None):
        self.counts: Counter = Counter()
        self.enabled = progress_enabled() if enabled is None else enabled
        self._bar = None
        if self.enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit="trial", file=sys.stderr, dynamic_ncols=True)

    def update(self, row: dict) -> str:
        """Count one finished (or skipped) trial; returns its outcome."""
        what = outcome(row)
        self.counts[what] += 1
        if self._bar is not None:
            self._bar.set_postfix_str(self.postfix(), refresh=False)
            self._bar.update(1)
        return what

    def postfix(self) -> str:
        """``success=3 failed@grasp=1``: the counts, successes first."""
        keys = sorted(self.counts, key=lambda k: (k != "success", k))
        return " ".join(f"{k}={self.counts[k]}" for k in keys)

    def write(self, line: str) -> None:
        """Print ``line`` on stdout without breaking the bar."""
        if self._bar is not None:
            self._bar.clear()
            print(line, flush=True)
            self._bar.refresh()
        else:
            print(line, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
