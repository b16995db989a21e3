"""The command line's plumbing: data folders, one-line errors, progress, optional extras.

The end-to-end runs from an installed wheel are in test_packaging.py; here every piece is
checked against what it must produce, in process.
"""

from __future__ import annotations

import io
import json
import os
import re
import sys
from pathlib import Path

import pytest
import yaml

from joinjax import cli, resources
from joinjax._optional import require
from joinjax.errors import JoinError, MissingDependency
from joinjax.evaluation.cli import EvalConfigError, _RowWatcher, sweep_size
from joinjax.progress import TrialProgress, expected_duration, outcome, progress_enabled, record_duration

REPO = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------- data folders
def test_data_folders_of_a_checkout_are_its_top_level_folders(monkeypatch):
    for env, _ in resources.FOLDERS.values():
        monkeypatch.delenv(env, raising=False)
    monkeypatch.setattr(resources, "package_data_dir", lambda: REPO / "no_such_folder")
    assert resources.configs_dir() == REPO / "configs"
    assert resources.assets_dir() == REPO / "assets"
    assert resources.experiments_dir() == REPO / "experiments"


def test_package_data_wins_over_the_checkout_and_the_override_over_both(monkeypatch, tmp_path):
    data = tmp_path / "_data"
    (data / "configs").mkdir(parents=True)
    (data / "configs" / "plan.yaml").write_text("{}\n")
    monkeypatch.delenv("JOINJAX_CONFIGS", raising=False)
    monkeypatch.setattr(resources, "package_data_dir", lambda: data)
    assert resources.configs_dir() == data / "configs"
    other = tmp_path / "mine"
    other.mkdir()
    (other / "plan.yaml").write_text("{}\n")
    monkeypatch.setenv("JOINJAX_CONFIGS", str(other))
    assert resources.configs_dir() == other


def test_an_override_without_the_marker_is_an_error_naming_the_variable(monkeypatch, tmp_path):
    monkeypatch.setenv("JOINJAX_ASSETS", str(tmp_path))  # no robots/stretch3.xml in it
    with pytest.raises(resources.ResourceNotFound, match="JOINJAX_ASSETS") as info:
        resources.assets_dir()
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, JoinError)
    # the robot loader reports the same error
    from joinjax.robots import assets_dir

    with pytest.raises(resources.ResourceNotFound, match="robots/stretch3.xml"):
        assets_dir()


def test_a_stray_configs_folder_beside_the_package_is_not_taken_for_ours(monkeypatch, tmp_path):
    """The issue's 'Primary config directory not found ... site-packages/configs': a folder named
    configs/ without plan.yaml is skipped, and the error names where it looked."""
    (tmp_path / "configs").mkdir()
    monkeypatch.delenv("JOINJAX_CONFIGS", raising=False)
    monkeypatch.setattr(resources, "package_data_dir", lambda: tmp_path / "_data")
    monkeypatch.setattr(resources, "_checkout_dir", lambda: tmp_path)
    with pytest.raises(resources.ResourceNotFound, match="JOINJAX_CONFIGS"):
        resources.configs_dir()


def test_scene_folder_follows_the_configs_override(monkeypatch, tmp_path):
    from joinjax.scene import scene_names, scenes_dir

    (tmp_path / "scene").mkdir()
    (tmp_path / "plan.yaml").write_text("{}\n")
    (tmp_path / "scene" / "only_this.yaml").write_text("name: only_this\n")
    monkeypatch.delenv("JOINJAX_SCENES", raising=False)
    monkeypatch.setenv("JOINJAX_CONFIGS", str(tmp_path))
    assert scenes_dir() == tmp_path / "scene"
    assert scene_names() == ("only_this",)


# ---------------------------------------------------------------------- errors and commands
# `cli_run(argv)` -> (exit status, stdout, stderr) of ``joinjax <argv>`` in a process of its own,
# forked from a freshly imported interpreter (tests/conftest.py: one for the session)


def test_version_prints_the_package_version():
    """``python -m joinjax.cli`` itself, in a fresh interpreter (its ``__main__`` block)."""
    import subprocess

    import joinjax

    out = subprocess.run([sys.executable, "-m", "joinjax.cli", "--version"], cwd=REPO, capture_output=True, text=True,
                         timeout=600, env={**os.environ, "JOINJAX_PROGRESS": "0"})  # fmt: skip
    assert out.returncode == 0 and out.stdout == f"joinjax {joinjax.__version__}\n"


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "scene=no_such_scene"], "no_such_scene"),
        (["eval", "scene=no_such_scene"], "no_such_scene"),
        (["plan", "planner.base_pose.spacingx=1"], "spacingx"),
        (["eval", "planner.base_pose.spacingx=1"], "spacingx"),
        (["eval", "seed=-1"], "seed must be a non-negative integer"),
        (["eval", "simplex_index=999"], "simplex_index 999 out of range"),
        (["eval", "noise.angle_deg=abc"], "noise.angle_deg: expected a number"),
        (["eval", "method.weights=[1,2]"], "method.weights: expected 3 values, got 2"),
        (["eval", "method=anygrasp_standin", "robots.complement=tiago"], "RobotSpec.arm_axis"),
        (["eval", "robots.complement=jaco2"], "robots.complement"),
        (["eval", "robots.complement=tiago", "+execution.joint_cost=[10,1,1,0.5,0.5,0.5]"], "execution.joint_cost: tiago has 9"),
        (["plan", "viz=x"], "viz must be one of none, rrd, spawn"),
        (["plan", "seed=abc"], "seed must be an integer"),
    ],
)
def test_bad_overrides_are_one_line_on_stderr_with_status_2(cli_run, tmp_path, argv, needle):
    """Issue 12 item 6: `joinjax eval` with a bad override prints one line, as `joinjax plan` does."""
    rc, out, err = cli_run([*argv, f"hydra.run.dir={tmp_path}", f"results_root={tmp_path}"]
                           if argv[0] == "eval" else [*argv, f"hydra.run.dir={tmp_path}"])  # fmt: skip
    lines = err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, err
    assert lines[0].startswith(f"joinjax {argv[0]}: ") and needle in lines[0], lines[0]
    assert "Traceback" not in err and "HYDRA_FULL_ERROR" not in err and "Error executing job" not in err
    assert out == ""


@pytest.mark.parametrize("command", ["plan", "eval"])
@pytest.mark.parametrize("blocker", ["file", "file_parent"])
def test_a_run_folder_that_is_a_file_is_one_line_naming_it(cli_run, tmp_path, command, blocker):
    # Hydra's own mkdir of hydra.run.dir used to end in a FileExistsError traceback (status 1)
    (tmp_path / "x").write_text("I am a file")
    run_dir = tmp_path / "x" if blocker == "file" else tmp_path / "x" / "deeper"
    rc, out, err = cli_run([command, f"hydra.run.dir={run_dir}", f"results_root={tmp_path / 'res'}"]
                           if command == "eval" else [command, f"hydra.run.dir={run_dir}"])  # fmt: skip
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"joinjax {command}: ") and str(tmp_path / "x") in lines[0], lines[0]
    assert "hydra.run.dir" in lines[0] and "Traceback" not in err and out == ""
    assert (tmp_path / "x").read_text() == "I am a file"


@pytest.mark.parametrize("out", ["{elsewhere}/plan.json", "../plan.json", ".", "a" * 300 + ".json"])
def test_a_plan_out_outside_the_run_folder_is_refused_before_planning(cli_run, tmp_path, out):
    # an absolute out was written wherever it pointed (the run folder joined to it is dropped),
    # and any bad out was found only after compiling and planning (a name too long for the file
    # system: a traceback after planning)
    elsewhere, run = tmp_path / "elsewhere", tmp_path / "run"
    rc, stdout, err = cli_run(["plan", f"out={out.format(elsewhere=elsewhere)}", f"hydra.run.dir={run}"])
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("joinjax plan: ") and "out" in lines[0] and "Traceback" not in err, lines[0]
    assert "building scene" not in err and stdout == ""  # refused before the scene and the planner
    assert not elsewhere.exists() and not (tmp_path / "plan.json").exists()


def test_unknown_scene_error_lists_the_scenes_of_the_config_folder(cli_run, tmp_path):
    _, _, err = cli_run(["plan", "scene=nope", f"hydra.run.dir={tmp_path}"])
    names = sorted(p.stem for p in (REPO / "configs" / "scene").glob("*.yaml"))
    assert ", ".join(names) in err


def test_hydra_full_error_keeps_the_exception(monkeypatch, tmp_path):
    from hydra.errors import MissingConfigException

    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    with pytest.raises(MissingConfigException):
        cli.main(["plan", "scene=nope", f"hydra.run.dir={tmp_path}"])


def test_one_line_error_folds_hydra_option_lists_and_appends_the_cause():
    from hydra.errors import ConfigCompositionException

    try:
        try:
            raise KeyError("Key 'x' is not in struct")
        except KeyError as cause:
            raise ConfigCompositionException("Could not override 'a.x'.\nTo append use +a.x=1") from cause
    except ConfigCompositionException as err:
        line = cli.one_line_error(err)
    assert line == "ConfigCompositionException: Could not override 'a.x'; To append use +a.x=1; \"Key 'x' is not in struct\""
    err = ValueError("In 'plan': Could not find 'scene/q'\n\nAvailable options in 'scene':\n\ta\n\tb\nConfig search path:\n\tx")
    assert cli.one_line_error(err) == "ValueError: In 'plan': Could not find 'scene/q'; Available options in 'scene': a, b"


def test_plan_help_leads_with_usage_and_common_overrides(cli_run):
    rc, out, _ = cli_run(["plan", "--help"])
    assert rc == 0 and out.startswith("usage: joinjax plan")
    assert out.index("Common overrides") < out.index("== Config groups") < out.index("== Config ==")
    assert "seed: 0" in out  # then the whole config


def test_timing_lines_label_warm_and_compile_times_apart():
    summary = "task: x\ntime: phase2=5.0 ms, total=6.0 ms"
    text = cli._timing_lines(summary, 12.5, compiled_during_plan=False)
    assert text.splitlines() == ["task: x", "time (warm): phase2=5.0 ms, total=6.0 ms",
                                 "compile: 12500 ms (planner warm-up before planning: compilation or JAX cache load)"]  # fmt: skip
    assert "includes compiling" in cli._timing_lines(summary, 1.0, compiled_during_plan=True)


#: run by one fresh interpreter for the two import tests: the package's modules in steps, what
#: each step left imported written to the file argv[1] (stdout must stay empty)
_IMPORTS = """
import json, sys
steps = {}
import joinjax, joinjax.cli, joinjax.scene, joinjax.evaluation.cli
steps['mjx_after_joinjax'] = 'mujoco.mjx' in sys.modules
import joinjax.evaluation.trial, joinjax.viz, joinjax.planner, joinjax.experiments
steps['extras'] = sorted({m.split('.')[0] for m in sys.modules} & {'pinocchio', 'matplotlib', 'stretch_urdf', 'submitit'})
import joinjax.robots.mjx_backend
steps['mjx_after_backend'] = 'mujoco.mjx' in sys.modules
with open(sys.argv[1], 'w') as f:
    json.dump(steps, f)
"""


@pytest.fixture(scope="module")
def fresh_imports(tmp_path_factory):
    """(the process, its steps): `_IMPORTS` in a fresh interpreter (this one has every module loaded)."""
    import subprocess

    path = tmp_path_factory.mktemp("imports") / "steps.json"
    out = subprocess.run([sys.executable, "-c", _IMPORTS, str(path)], capture_output=True, text=True, timeout=300)
    return out, json.loads(path.read_text()) if out.returncode == 0 else None


def test_importing_joinjax_prints_nothing_on_stdout(fresh_imports):
    """mujoco.mjx.warp prints 'Failed to import warp' twice without NVIDIA Warp; not any more.
    Importing joinjax does not import mujoco.mjx at all (lazy: only the "mjx" kinematics backend
    needs it); importing that backend then imports it, still silently."""
    out, steps = fresh_imports
    assert out.returncode == 0, out.stderr
    assert not steps["mjx_after_joinjax"], "mujoco.mjx imported by importing joinjax"
    assert steps["mjx_after_backend"]
    assert out.stdout == ""


# ---------------------------------------------------------------------- progress
def test_progress_is_off_without_a_terminal_and_follows_the_variable(monkeypatch):
    monkeypatch.delenv("JOINJAX_PROGRESS", raising=False)
    assert progress_enabled(io.StringIO()) is False
    monkeypatch.setenv("JOINJAX_PROGRESS", "1")
    assert progress_enabled(io.StringIO()) is True
    monkeypatch.setenv("JOINJAX_PROGRESS", "0")

    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert progress_enabled(Tty()) is False


def test_outcome_counts_successes_first():
    bar = TrialProgress(4, enabled=False)
    for row in ({"success": True}, {"success": False, "stage": "grasp"}, {"skipped": True}, {"success": True}):
        bar.update(row)
    assert bar.postfix() == "success=2 failed@grasp=1 skipped=1"
    assert outcome({"success": False}) == "failed@?"


def test_durations_round_trip_and_tolerate_missing_files(tmp_path):
    assert expected_duration(tmp_path, "k") is None
    record_duration(tmp_path, "k", 12.3456)
    record_duration(tmp_path, "j", 1.0)
    assert expected_duration(tmp_path, "k") == pytest.approx(12.346)
    assert expected_duration(None, "k") is None
    (tmp_path / "joinjax_durations.json").write_text("not json")
    assert expected_duration(tmp_path, "k") is None


@pytest.mark.parametrize(
    "task, params, n",
    [
        (["experiment=smoke"], {"scene": "box_lift,pour", "seed": "0,1"}, 4),
        (["scene=a,b", "seed=range(0,10)", "method=join,x,y"], {"scene": "p,q,r"}, 60),  # the command line wins
        (["seed=1"], None, 1),
        (["seed=range(0,100,10)", "noise.angle_deg=0,10,20"], {}, 30),
    ],
)
def test_sweep_size_is_the_product_of_the_sweep_value_counts(task, params, n):
    assert sweep_size(task, params) == n


def test_row_watcher_counts_new_row_files_by_outcome(tmp_path):
    rows = tmp_path / "rows"
    rows.mkdir()
    (rows / "old.json").write_text(json.dumps({"success": True}))
    watcher = _RowWatcher(rows, total=5)
    assert watcher.bar.counts == {}  # rows there before are not counted
    (rows / "a.json").write_text(json.dumps({"success": True}))
    (rows / "b.json").write_text(json.dumps({"success": False, "stage": "drive"}))
    assert watcher.poll() == 2 and watcher.poll() == 0
    assert watcher.bar.postfix() == "success=1 failed@drive=1"


def test_eval_config_error_is_a_join_error():
    assert issubclass(EvalConfigError, JoinError) and issubclass(EvalConfigError, ValueError)


# ---------------------------------------------------------------------- extras
def test_a_missing_optional_dependency_names_its_extra():
    with pytest.raises(MissingDependency, match=r"hello-robot-stretch-urdf .*pip install 'joinjax\[viz\]'") as info:
        _require_missing("stretch_urdf")
    assert isinstance(info.value, ImportError)


def _require_missing(module: str):
    """`require` with ``module`` made unimportable for the call."""
    saved = sys.modules.get(module)
    sys.modules[module] = None  # import of a None entry raises ImportError
    try:
        return require(module, needed_for="the Stretch's meshes")
    finally:
        if saved is None:
            del sys.modules[module]
        else:
            sys.modules[module] = saved


@pytest.mark.parametrize("module, extra", [("pinocchio", "reference"), ("matplotlib", "report"),
                                           ("hydra_plugins.hydra_submitit_launcher", "slurm")])  # fmt: skip
def test_each_extra_is_named_for_its_module(module, extra):
    with pytest.raises(MissingDependency, match=rf"joinjax\[{extra}\]"):
        _require_missing(module)


def test_the_extras_in_pyproject_match_the_modules_that_need_them():
    import tomllib

    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    core = {re.split(r"[<>=\[;! ]", d)[0] for d in meta["dependencies"]}
    extras = meta["optional-dependencies"]
    for dist, extra in (("pin", "reference"), ("matplotlib", "report"), ("hydra-submitit-launcher", "slurm"),
                        ("hello-robot-stretch-urdf", "viz"), ("example-robot-data", "robots")):  # fmt: skip
        assert dist not in core, dist
        assert any(d.startswith(dist + ">") for d in extras[extra]), (dist, extra)
    assert "joinjax[reference,report,viz,slurm,robots]" in extras["test"]  # make test installs what the tests check against


def test_the_core_commands_import_no_extra(fresh_imports):
    """`plan`, `demo` and `eval` must run on the core install: importing their modules (joinjax,
    its cli, evaluation.cli, evaluation.trial, viz, scene, planner, experiments; in a fresh
    interpreter) pulls in none of the extras' modules (pinocchio, matplotlib, stretch_urdf, submitit)."""
    out, steps = fresh_imports
    assert out.returncode == 0, out.stderr
    assert steps["extras"] == []


def test_script_entry_points_call_main_with_argv(monkeypatch, tmp_path, capsys):
    """`joinjax bench ...` / `joinjax-report ...` load the script from the experiments folder and
    call its ``main(argv)``; a dict result (the benchmark's) is exit status 0, an int is kept."""
    from joinjax import experiments

    (tmp_path / "benchmark.py").write_text("import sys\ndef main(argv=None):\n    print('bench', argv, sys.argv[0])\n    return {'x': 1}\n")
    (tmp_path / "report.py").write_text("def main(argv=None):\n    print('report', argv)\n    return 3\n")
    monkeypatch.setenv("JOINJAX_EXPERIMENTS", str(tmp_path))
    assert cli.main(["bench", "--only", "phase2"]) == 0
    assert capsys.readouterr().out == "bench ['--only', 'phase2'] joinjax bench\n"
    pytest.importorskip("matplotlib")
    assert experiments.report(["results/x"]) == 3
    assert capsys.readouterr().out == "report ['results/x']\n"


def test_console_log_handler_writes_to_the_current_stderr_not_a_closed_one():
    """Regression: Hydra's console handler kept the sys.stderr of the job that configured it; a
    later command (a later test's capture) then logged into a closed stream and the process lost
    stderr. `StderrHandler` resolves sys.stderr at every record."""
    import io
    import logging
    import sys

    from joinjax._quiet import StderrHandler

    handler = StderrHandler(logging.WARNING)
    logger = logging.getLogger("joinjax.test_stderr_handler")
    logger.addHandler(handler)
    logger.propagate = False
    first, second = io.StringIO(), io.StringIO()
    saved = sys.stderr
    try:
        sys.stderr = first
        logger.warning("one")
        first.close()
        sys.stderr = second
        logger.warning("two")
        logger.info("quiet")  # below the handler's level
    finally:
        sys.stderr = saved
        logger.removeHandler(handler)
    assert second.getvalue() == "two\n"
    for name in ("job_logging", "hydra_logging"):
        text = (REPO / "configs" / "hydra" / name / "joinjax.yaml").read_text()
        assert "joinjax._quiet.StderrHandler" in text and "ext://sys.stderr" not in text


def test_an_unknown_scene_says_how_to_give_a_scene_file_of_ones_own_and_that_way_works(cli_run, tmp_path):
    """A scene outside configs/scene: DIR/scene/<name>.yaml with ``--config-dir DIR`` (Hydra's
    search path); the unknown-scene line says so, and the composed job holds that file's scene."""
    for command in ("plan", "eval"):
        rc, _, err = cli_run([command, "scene=nope", f"hydra.run.dir={tmp_path}"])
        assert rc == 2 and "--config-dir DIR" in err and "DIR/scene/nope.yaml" in err, err
    mine = tmp_path / "mine" / "scene"
    mine.mkdir(parents=True)
    data = yaml.safe_load((REPO / "configs" / "scene" / "box_lift.yaml").read_text())
    (mine / "my_scene.yaml").write_text(yaml.safe_dump({**data, "name": "my_scene"}))
    rc, out, err = cli_run(["plan", "--config-dir", str(tmp_path / "mine"), "--cfg", "job", "scene=my_scene",
                            f"hydra.run.dir={tmp_path}"])  # fmt: skip
    assert rc == 0, err
    assert yaml.safe_load(out)["scene"]["name"] == "my_scene"


def test_a_scene_file_that_is_not_yaml_or_repeats_a_key_is_one_line_and_exit_2(cli_run, tmp_path):
    mine = tmp_path / "mine" / "scene"
    mine.mkdir(parents=True)
    (mine / "broken.yaml").write_text("name: [unclosed\n")
    (mine / "twice.yaml").write_text("name: a\nname: b\n")
    for scene in ("broken", "twice"):
        rc, _, err = cli_run(["plan", "--config-dir", str(tmp_path / "mine"), f"scene={scene}", f"hydra.run.dir={tmp_path / scene}"])
        assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_a_config_dir_scene_is_read_as_untrusted_input_before_hydra_expands_it(cli_run, tmp_path):
    # a "billion laughs" scene (6 levels of 8 aliases: 262,144 values) of --config-dir: refused
    # by joinjax.untrusted's bounds, naming the file, before Hydra's own loader expands it
    # (which took minutes); a plain sweep list of scenes is checked file by file
    mine = tmp_path / "mine" / "scene"
    mine.mkdir(parents=True)
    lines = ["name: bomb", "l0: &l0 [x, x, x, x, x, x, x, x]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 8)}]" for i in range(1, 6)]
    lines.append(f"junk: [{', '.join(['*l5'] * 8)}]")
    (mine / "bomb.yaml").write_text("\n".join(lines) + "\n")
    data = yaml.safe_load((REPO / "configs" / "scene" / "box_lift.yaml").read_text())
    (mine / "fine.yaml").write_text(yaml.safe_dump({**data, "name": "fine"}))
    for scenes in ("bomb", "fine,bomb"):
        rc, _, err = cli_run(["plan", "--config-dir", str(tmp_path / "mine"), f"scene={scenes}", f"hydra.run.dir={tmp_path / 'run'}"])
        assert rc == 2 and str(mine / "bomb.yaml") in err and "Traceback" not in err, err


def test_eval_refuses_a_scene_that_does_not_validate_before_any_trial(cli_run, tmp_path):
    # a zero-length axis: a SceneError before the planner compiles, no row written
    mine = tmp_path / "mine" / "scene"
    mine.mkdir(parents=True)
    data = yaml.safe_load((REPO / "configs" / "scene" / "box_lift.yaml").read_text())
    data["name"] = "bad_axis"
    data["task_motion"]["segments"][0]["along"] = [0, 0, 0]
    (mine / "bad_axis.yaml").write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    rc, _, err = cli_run(["eval", "--config-dir", str(tmp_path / "mine"), "scene=bad_axis", "method=join", "n_seeds=2",
                          f"results_root={results}", f"hydra.run.dir={tmp_path / 'run'}"])  # fmt: skip
    assert rc == 2 and "task_motion.segments[0].along" in err, err
    assert not list(results.rglob("*.json")) and not list(results.rglob("*.parquet"))
