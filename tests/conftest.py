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
* XLA's backend at -O0 for the session (``--xla_backend_optimization_level=0``, see below).
* One planner for the session at test densities (`join_planner`, the `smoke` experiment's coarse
  grid) for every test that needs "a planner", and every (scene, seed) world built once
  (`get_world`). Tests that mutate a world (execution moves ``world.data``) build their own.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# The suite is bound by XLA compilation (hundreds of distinct programs, each run a few times):
# LLVM's -O0 compiles them ~40 % faster and runs them slower, a net gain here. Only the test
# session (and the processes it starts) is built this way: IEEE semantics are the same (XLA's
# fast-math stays off), the numbers a test compares are computed under one setting, and no
# timing is asserted. JOINJAX_TEST_XLA_FLAGS replaces it ("" = XLA's defaults).
_flags = os.environ.get("JOINJAX_TEST_XLA_FLAGS", "--xla_backend_optimization_level=0")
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
# what `joinjax.cli.enable_compilation_cache` sets, for every compilation of the session
jax.config.update("jax_compilation_cache_dir", os.environ["JOINJAX_JAX_CACHE"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


@pytest.fixture(scope="session")
def join_planner():
    """The session's `JoinPlanner` at `TEST_PLANNER` densities, float32, compiled once."""
    if jax.config.jax_enable_x64:
        raise RuntimeError("join_planner is float32: a test marked x64 must build its own planner")
    from joinjax.cli import enable_compilation_cache
    from joinjax.planner import JoinPlanner, PlannerConfig

    enable_compilation_cache()
    return JoinPlanner(PlannerConfig.from_dict(TEST_PLANNER)).warmup()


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
