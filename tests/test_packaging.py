"""The built wheel works outside the checkout (issue 15).

Builds the wheel from a copy of the checkout's tracked files, installs it without dependencies
into a temporary folder that is layered over this environment's site-packages (PYTHONPATH), and
from a folder outside the checkout, with no JOINJAX_* overrides and the checkout off sys.path:

* ``joinjax.load_robot`` finds the robot models in the wheel's package data;
* the installed ``joinjax`` console script runs ``demo`` on a coarse planner, prints the plan of
  the checkout's ``pour`` scene, and writes plan.json and a non-empty plan.log;
* ``--version``, ``plan --help`` and a bad override print what they should (one line for the
  error), and no "Failed to import warp" line reaches stdout.

It would fail if configs/ or assets/ were missing from the wheel (the errors "Primary config
directory not found" and "joinjax assets not found" of the issue), or if the package still
looked them up next to itself in site-packages.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def _overrides(prefix: str, settings: dict) -> list[str]:
    """``{"a": {"b": 1}}`` -> ``["<prefix>.a.b=1"]``: Hydra overrides of nested settings."""
    out = []
    for key, value in settings.items():
        if isinstance(value, dict):
            out += _overrides(f"{prefix}.{key}", value)
        else:
            out.append(f"{prefix}.{key}={value}")
    return out


#: the planner of the demo run: the session planner's test densities (tests/conftest.py, the
#: `smoke` experiment's), float32, so the demo loads it from the session's compilation cache
#: (JOINJAX_JAX_CACHE) instead of compiling one of its own; the full demo is the same code path
COARSE = _overrides("planner", yaml.safe_load((REPO / "configs" / "experiment" / "smoke.yaml").read_text())["planner"])


def _tracked_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                         capture_output=True, text=True)  # fmt: skip
    if out.returncode != 0:
        pytest.skip(f"not a git checkout: {out.stderr.strip()}")
    keep = ("joinjax/", "configs/", "assets/", "experiments/")
    return [f for f in out.stdout.splitlines()
            if (f.startswith(keep) and not f.startswith("experiments/results/")) or "/" not in f]  # fmt: skip


def _setuptools_builds_here() -> bool:
    try:
        import setuptools
    except ImportError:
        return False
    return int(setuptools.__version__.split(".")[0]) >= 77


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(target folder, wheel path): the wheel built from the checkout, installed with --no-deps."""
    root = tmp_path_factory.mktemp("wheel")
    src, dist, target = root / "src", root / "dist", root / "target"
    for rel in _tracked_files():
        if (REPO / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, src / rel)
    # without build isolation when this environment's setuptools is new enough (no download);
    # else pip's isolated build environment fetches setuptools from the configured index
    isolation = ["--no-build-isolation"] if _setuptools_builds_here() else []
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", *isolation, "-w", str(dist), str(src)],
                           capture_output=True, text=True, timeout=300)  # fmt: skip
    if build.returncode != 0:
        pytest.fail(f"pip wheel failed:\n{build.stdout[-3000:]}\n{build.stderr[-3000:]}")
    (wheel,) = dist.glob("joinjax-*.whl")
    inst = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    if inst.returncode != 0:
        pytest.fail(f"pip install --target failed:\n{inst.stderr[-3000:]}")
    return target, wheel


def _env(target: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JOINJAX_") or k == "JOINJAX_JAX_CACHE"}
    env["PYTHONPATH"] = str(target)  # the wheel first, then this environment's site-packages
    env["JAX_PLATFORMS"] = "cpu"
    env.pop("HYDRA_FULL_ERROR", None)
    return env


#: run in the child first: no sys.path entry but the wheel's may hold a joinjax package, and the
#: editable-install finder of the test environment (if any) is removed
_OFF_CHECKOUT = (
    "import sys, pathlib; t = pathlib.Path(sys.argv[1]).resolve(); "
    "sys.path[:] = [p for p in sys.path if pathlib.Path(p or '.').resolve() == t "
    "or not (pathlib.Path(p or '.') / 'joinjax').is_dir()]; "
    "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in getattr(f, '__name__', type(f).__name__).lower()]; "
)


def test_wheel_carries_configs_assets_scripts_and_entry_points(installed):
    _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for rel in ("configs/plan.yaml", "configs/eval.yaml", "configs/scene/pour.yaml", "configs/hydra/launcher/local.yaml",
                "assets/robots/stretch3.xml", "assets/robots/kinova_gen3.xml", "experiments/benchmark.py",
                "experiments/report.py", "experiments/bench_kinematics.py"):  # fmt: skip
        assert f"joinjax/_data/{rel}" in names, rel
    assert "joinjax/py.typed" in names
    # every config and asset of the checkout is in the wheel, byte for byte
    with zipfile.ZipFile(wheel) as zf:
        for folder in ("configs", "assets"):
            for path in (REPO / folder).rglob("*"):
                if path.is_file() and path.suffix in (".yaml", ".md", ".xml"):
                    rel = path.relative_to(REPO).as_posix()
                    assert zf.read(f"joinjax/_data/{rel}") == path.read_bytes(), rel
        meta = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        entry_points = zf.read(meta).decode()
    for line in ("joinjax = joinjax.cli:main", "joinjax-bench = joinjax.experiments:bench",
                 "joinjax-bench-kinematics = joinjax.experiments:bench_kinematics",
                 "joinjax-report = joinjax.experiments:report"):  # fmt: skip
        assert line in entry_points


#: the probe, run in one child process: the package, its folders, a robot, and three commands
_PROBE = _OFF_CHECKOUT + """
import contextlib, io, json, pathlib
import joinjax, joinjax.cli
from joinjax.resources import assets_dir, configs_dir
r = joinjax.load_robot('stretch3')
p, _ = r.fk(r.home, 'link_grasp_center')
runs = {}
for argv in (['--version'], ['plan', '--help'], ['eval', 'scene=no_such_scene']):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = joinjax.cli.main(argv)
    runs[' '.join(argv)] = {'rc': rc, 'stdout': out.getvalue(), 'stderr': err.getvalue()}
print(json.dumps({'file': joinjax.__file__, 'assets': str(assets_dir()), 'configs': str(configs_dir()),
                  'nq': r.nq, 'p': [float(v) for v in p], 'runs': runs,
                  'path': [str(pathlib.Path(e or '.').resolve()) for e in sys.path]}))
"""


def test_load_robot_and_commands_from_the_wheel_outside_the_checkout(installed, tmp_path):
    target, _ = installed
    out = subprocess.run([sys.executable, "-c", _PROBE, str(target)], cwd=tmp_path, env=_env(target),
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Failed to import" not in out.stdout  # mujoco.mjx.warp's print is silenced at import
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(got["file"]).resolve().is_relative_to(target.resolve())
    assert Path(got["assets"]).resolve() == (target / "joinjax" / "_data" / "assets").resolve()
    assert Path(got["configs"]).resolve() == (target / "joinjax" / "_data" / "configs").resolve()
    assert str(REPO) not in got["path"] and str(target.resolve()) in got["path"]
    # the same model as the checkout's: the same tool position at home
    import numpy as np

    import joinjax

    r = joinjax.load_robot("stretch3")
    p_ref, _ = r.fk(r.home, "link_grasp_center")
    assert got["nq"] == r.nq
    np.testing.assert_allclose(got["p"], np.asarray(p_ref), atol=1e-6)

    runs = got["runs"]
    assert runs["--version"]["rc"] == 0 and runs["--version"]["stdout"].strip() == f"joinjax {joinjax.__version__}"
    help_ = runs["plan --help"]
    assert help_["rc"] == 0 and help_["stdout"].startswith("usage: joinjax plan"), help_
    assert help_["stdout"].index("Common overrides") < help_["stdout"].index("== Config ==")
    scenes = ", ".join(sorted(p.stem for p in (REPO / "configs" / "scene").glob("*.yaml")))
    assert f"scene: {scenes}" in help_["stdout"]  # the groups of the wheel's configs
    bad = runs["eval scene=no_such_scene"]
    lines = bad["stderr"].strip().splitlines()
    assert bad["rc"] == 2 and len(lines) == 1, bad
    assert lines[0].startswith("joinjax eval: ") and "no_such_scene" in lines[0] and "pour" in lines[0]


def _console_script(target: Path) -> Path:
    script = target / "bin" / "joinjax"
    assert script.is_file(), f"pip did not install the console script into {target / 'bin'}"
    return script


def _run_cli(target: Path, cwd: Path, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    # the console script's own module, run by this interpreter after taking the checkout off sys.path
    code = _OFF_CHECKOUT + f"import runpy; sys.argv = ['joinjax', *sys.argv[2:]]; runpy.run_path({str(_console_script(target))!r}, run_name='__main__')"
    return subprocess.run([sys.executable, "-c", code, str(target), *args], cwd=cwd, env=_env(target),
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


def test_demo_from_the_wheel_outside_the_checkout(installed, tmp_path, join_planner):
    # join_planner: the session's planner at these densities is compiled (and in the cache) first
    target, _ = installed
    run_dir = tmp_path / "run"
    out = _run_cli(target, tmp_path, "demo", *COARSE, f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Failed to import" not in out.stdout
    assert "stretch3: 10 joints" in out.stdout and "scene 'pour' seed 0" in out.stdout
    assert "compiling the planner" in out.stderr and "compile: " in out.stdout and "time (" in out.stdout
    assert (run_dir / "plan.log").stat().st_size > 0  # the library and CLI log into the run's log
    plan = json.loads((run_dir / "plan.json").read_text())
    scene = yaml.safe_load((REPO / "configs" / "scene" / "pour.yaml").read_text())
    assert plan["task"] == scene["task"]
    assert f"drive to  x={plan['base_pose_world'][0]:+.3f} m" in out.stdout  # what it printed is what it wrote
