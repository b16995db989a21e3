"""Entry points of the ``experiments/`` scripts: ``joinjax bench`` / ``joinjax-bench``,
``joinjax bench-kinematics`` and ``joinjax report``.

The scripts stay in the repository's ``experiments/`` folder (a wheel carries copies, see
`joinjax.resources`); each entry point loads one by path and calls its ``main(argv)``, so the
scripts keep running as ``python experiments/<script>.py`` too.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from joinjax.resources import experiments_dir

__all__ = ["SCRIPTS", "bench", "bench_kinematics", "load_script", "report", "run_script"]

#: command -> script file in experiments/
SCRIPTS = {"bench": "benchmark.py", "bench-kinematics": "bench_kinematics.py", "report": "report.py"}


def load_script(command: str) -> ModuleType:
    """The module of the script behind ``command`` (a key of `SCRIPTS`), imported from its file."""
    path = experiments_dir() / SCRIPTS[command]
    name = f"joinjax_experiments_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look the module up by name
    spec.loader.exec_module(module)
    return module


def run_script(command: str, argv: list[str] | None = None) -> int:
    """Run ``main(argv)`` of the script behind ``command``; its return value is not an exit status
    unless it is an int (the benchmark returns its result dict)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if command == "report":
        from joinjax._optional import require

        require("matplotlib", needed_for="joinjax report (the figures)")  # the `report` extra
    saved = sys.argv
    sys.argv = [f"joinjax {command}", *argv]  # argparse's prog, and scripts that read sys.argv
    try:
        rc = load_script(command).main(argv)
    finally:
        sys.argv = saved
    return rc if isinstance(rc, int) else 0


def bench(argv: list[str] | None = None) -> int:
    """``joinjax-bench``: experiments/benchmark.py (the planner against the reference)."""
    return run_script("bench", argv)


def bench_kinematics(argv: list[str] | None = None) -> int:
    """``joinjax-bench-kinematics``: experiments/bench_kinematics.py."""
    return run_script("bench-kinematics", argv)


def report(argv: list[str] | None = None) -> int:
    """``joinjax-report``: experiments/report.py (tables and figures of a results folder)."""
    return run_script("report", argv)
