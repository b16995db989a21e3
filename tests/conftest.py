"""Test-suite set-up, shared by every test directory.

* CPU only; JAX's float32 (the planner's own precision) by default. A test that compares against
  a float64 oracle (Pinocchio, the numpy reference, closed forms at tight tolerance) is marked
  ``@pytest.mark.x64`` (or its module sets ``pytestmark = pytest.mark.x64``; ``x64(False)``
  exempts one of its tests): float64 is on while its fixtures are set up and while it runs,
  and off again after it.
* JAX's persistent compilation cache in a temporary folder of this session (never the user's
  home), shared by pytest-xdist's workers (`make test` runs two) and the processes tests start:
  the multirun test's workers load what this process compiled. Set JOINJAX_TEST_JAX_CACHE to
  keep one across sessions.
* XLA's backend at -O0 with its loop emitters for the session (``--xla_backend_optimization_level=0
  --xla_cpu_use_fusion_emitters=false``, see below).
* One planner for the session at test densities (`join_planner`, the `smoke` experiment's coarse
  grid) for every test that needs "a planner", one per other pair of robots at the same densities
  (`get_planner`), and every (scene, seed) world built once (`get_world`). Tests that mutate a
  world (execution moves ``world.data``) build their own.
* `cli_run`: ``joinjax <argv>`` run in a child forked from one freshly imported interpreter of
  the session (the CLI tests' one-line errors without an interpreter start per command).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# The suite is bound by XLA compilation (hundreds of distinct programs, each run a few times):
# LLVM's -O0 compiles them ~40 % faster and runs them slower, a net gain here; XLA:CPU's older
# loop emitters instead of its MLIR fusion emitters (--xla_cpu_use_fusion_emitters=false) compile
# the two phases ~40 % faster again and run them ~1.6x slower (measured: the session's compilation
# 284 -> 154 s, `make test` 425 -> 346 s). Only the test session (and the processes it starts) is
# built this way: IEEE semantics are the same (XLA's fast-math stays off), the numbers a test
# compares are computed under one setting (two programs that fuse differently agree to float32
# rounding, not bit for bit), and no timing is asserted. JOINJAX_TEST_XLA_FLAGS replaces it
# ("" = XLA's defaults).
_flags = os.environ.get("JOINJAX_TEST_XLA_FLAGS", "--xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false")
os.environ["XLA_FLAGS"] = " ".join(f for f in (os.environ.get("XLA_FLAGS", ""), _flags) if f)
if os.environ.get("JOINJAX_TEST_JAX_CACHE"):
    os.environ["JOINJAX_JAX_CACHE"] = os.environ["JOINJAX_TEST_JAX_CACHE"]
elif os.environ.get("PYTEST_XDIST_WORKER") and os.environ.get("_JOINJAX_TEST_SESSION_CACHE"):
    # a pytest-xdist worker: the controller's session folder, so workers load each other's programs
    os.environ["JOINJAX_JAX_CACHE"] = os.environ["_JOINJAX_TEST_SESSION_CACHE"]
else:
    _cache = tempfile.mkdtemp(prefix="joinjax-test-jax-cache-")
    os.environ["JOINJAX_JAX_CACHE"] = os.environ["_JOINJAX_TEST_SESSION_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)

#: the environment the session started with (the cache folder and XLA flags above included)
_SESSION_ENV = dict(os.environ)

from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402

jax.config.update("jax_enable_x64", False)
# what `joinjax.cli.enable_compilation_cache` sets, for every compilation of the session
jax.config.update("jax_compilation_cache_dir", os.environ["JOINJAX_JAX_CACHE"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

#: the session planner's densities: the `smoke` experiment's, read from its config so that the
#: multirun test's workers (``experiment=smoke``) compile the same planner and load it from the cache
TEST_PLANNER = yaml.safe_load((Path(__file__).parents[1] / "configs" / "experiment" / "smoke.yaml").read_text())["planner"]


def pytest_configure(config):
    config.addinivalue_line("markers", "x64: run this test (and set up its fixtures) with JAX's float64 on")


#: the files pytest-xdist gives out first (`make test`: ``--dist loadfile --no-loadscope-reorder``,
#: so the work queue is the collection order), longest first as `--durations` measured them: they
#: start processes or compile planners of their own. xdist's own order (most tests first) left
#: the multirun (4 tests, ~70 s) and the wheel (3 tests, ~35 s) for the end, one worker running
#: them alone while the other idled. The second file needs no planner, so the two workers do not
#: both compile the session's at the start. A scheduling hint only: a stale or missing entry
#: changes the order, never a result; the other files keep pytest's order.
RUN_FIRST = (
    "tests/evaluation/test_multirun.py",
    "tests/robots/test_kinematics.py",
    "tests/test_robot_pairs.py",
    "tests/reference/test_reference_agreement.py",
    "tests/test_batching.py",
    "tests/test_packaging.py",
    "tests/test_settings.py",
    "tests/test_base_pose.py",
    "tests/test_cli.py",
    "tests/test_planner.py",
    "tests/test_grasp_rollout.py",
    "tests/test_grasp.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {path: i for i, path in enumerate(RUN_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(RUN_FIRST)))  # stable: files stay whole


def _x64(item) -> bool:
    """``@pytest.mark.x64`` (or ``x64(True)``) on the test, its class or module; the closest
    one wins, so ``x64(False)`` exempts a test of an x64 module."""
    mark = item.get_closest_marker("x64")
    return mark is not None and bool(mark.args[0] if mark.args else True)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    jax.config.update("jax_enable_x64", _x64(item))
    return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    jax.config.update("jax_enable_x64", _x64(item))
    return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    jax.config.update("jax_enable_x64", _x64(item))
    try:
        return (yield)
    finally:
        jax.config.update("jax_enable_x64", False)


@pytest.fixture(scope="session")
def get_planner():
    """``get_planner(anchor, complement)``: a `JoinPlanner` of that pair of robots at `TEST_PLANNER`
    densities, float32, warmed up once per pair for the session (`join_planner` is the default
    pair's). Phases 2 and 3 are the complement's alone (the anchor is only its TCP's FK): a pair
    whose complement another planner of the session compiled loads them from the compilation
    cache instead of compiling them."""
    from joinjax.cli import enable_compilation_cache
    from joinjax.planner import JoinPlanner, PlannerConfig
    from joinjax.robots import DEFAULT_ANCHOR, DEFAULT_COMPLEMENT

    cache = {}

    def get(anchor: str = DEFAULT_ANCHOR, complement: str = DEFAULT_COMPLEMENT):
        if jax.config.jax_enable_x64:
            raise RuntimeError("the session's planners are float32: a test marked x64 must build its own planner")
        if (anchor, complement) not in cache:
            enable_compilation_cache()
            planner = JoinPlanner(PlannerConfig.from_dict(TEST_PLANNER), anchor=anchor, complement=complement)
            cache[anchor, complement] = planner.warmup()
        return cache[anchor, complement]

    return get


@pytest.fixture(scope="session")
def join_planner(get_planner):
    """The session's `JoinPlanner` (the default anchor and complement) at `TEST_PLANNER` densities,
    float32, compiled once."""
    if jax.config.jax_enable_x64:
        raise RuntimeError("join_planner is float32: a test marked x64 must build its own planner")
    return get_planner()


@pytest.fixture(scope="session")
def get_world():
    """``get_world(name, seed=0)``: the scene's `World`, built once per session (and precision).
    Read-only by convention: a test that executes motion in a world builds its own."""
    from joinjax.scene import build_world

    cache = {}

    def get(name: str, seed=0):
        key = (name, seed, bool(jax.config.jax_enable_x64))
        if key not in cache:
            cache[key] = build_world(name, seed)
        return cache[key]

    return get


@pytest.fixture(scope="session")
def load_script():
    """``load_script(path, name)``: a repository script (experiments/, scripts/: not part of the
    package) imported as a module, once per path for the session."""
    import importlib.util

    cache = {}

    def load(path: Path, name: str):
        if path not in cache:
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            cache[path] = module
        return cache[path]

    return load


#: a fresh interpreter that imports joinjax.cli once, then forks one child per command read from
#: stdin (a JSON line: argv, stdout file, stderr file); the child runs ``joinjax <argv>`` with its
#: file descriptors 1 and 2 on those files and exits with the command's status, which the zygote
#: writes back. Every command starts from the same freshly imported state, as ``python -m
#: joinjax.cli`` does, without paying the ~4 s CPU import of jax and mujoco.mjx per command; the
#: modules every command imports next (Hydra, its plugins, `joinjax eval`'s) are imported once too.
_ZYGOTE = r"""
import json, os, sys
import joinjax.cli
import hydra.main, joinjax.evaluation.cli
from hydra.core.plugins import Plugins
Plugins.instance()  # Hydra's plugin discovery (imports the launchers and sweepers)
for line in sys.stdin:
    argv, out_path, err_path = json.loads(line)
    pid = os.fork()
    if pid == 0:
        os.dup2(os.open(out_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 1)
        os.dup2(os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
        try:
            rc = joinjax.cli.main(argv)
        except SystemExit as err:
            rc = err.code if isinstance(err.code, int) else 1
        except BaseException:
            import traceback
            traceback.print_exc()
            rc = 1
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc or 0)
    _, status = os.waitpid(pid, 0)
    print(os.waitstatus_to_exitcode(status), flush=True)
"""


@pytest.fixture(scope="session")
def cli_run(tmp_path_factory):
    """``cli_run(argv)`` -> (exit status, stdout, stderr) of ``joinjax <argv>`` in a process of
    its own (forked from `_ZYGOTE`, one for the session): a failing command's Hydra job configures
    logging and swaps sys.stderr, which must not reach the test process (in the whole suite that
    once cost pytest its stderr), nor the next command."""
    import json
    import subprocess
    import sys

    # the environment of the session's start (a test's monkeypatched variables never reach it)
    zygote = subprocess.Popen([sys.executable, "-c", _ZYGOTE], cwd=Path(__file__).parents[1], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={**_SESSION_ENV, "JOINJAX_PROGRESS": "0"})  # fmt: skip
    folder = tmp_path_factory.mktemp("cli_run")
    count = iter(range(10**6))

    def run(argv):
        i = next(count)
        out_path, err_path = folder / f"{i}.out", folder / f"{i}.err"
        zygote.stdin.write(json.dumps([list(argv), str(out_path), str(err_path)]) + "\n")
        zygote.stdin.flush()
        reply = zygote.stdout.readline()
        assert reply, f"the CLI zygote died (status {zygote.poll()})"
        return int(reply), out_path.read_text(), err_path.read_text()

    yield run
    zygote.stdin.close()
    zygote.wait(timeout=60)
