"""One definition per setting (issue 14 item 5): the typed builder `joinjax.settings.from_mapping`
over every settings dataclass, and the Hydra node ``planner/default`` generated from
`PlannerConfig` (`joinjax._hydra.register_configs`).

Property-style: every leaf field of every config dataclass is changed, one at a time, through the
builder and (for the planner) through a Hydra command-line override, and exactly that field must
change; the composed ``planner=default`` must equal ``PlannerConfig()`` field by field; an unknown
key at every nesting level must be a `ConfigError` naming its dotted path.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
import typing
from pathlib import Path

import pytest
import yaml

from joinjax.base_pose import BasePoseConfig
from joinjax.config_checks import ConfigError
from joinjax.evaluation.baseline import BaseRuleConfig, SamplerConfig
from joinjax.evaluation.execution import ExecutionConfig
from joinjax.evaluation.methods import MethodConfig
from joinjax.evaluation.noise import NoiseConfig
from joinjax.free_space import FreeSpaceConfig
from joinjax.grasp import GraspConfig
from joinjax.planner import PlannerConfig
from joinjax.settings import from_mapping, to_plain

REPO = Path(__file__).resolve().parents[1]

#: every dataclass built from plain data, with the path its errors start from
CONFIGS = {PlannerConfig: "planner", MethodConfig: "method", ExecutionConfig: "execution", NoiseConfig: "noise",
           BasePoseConfig: "planner.base_pose", GraspConfig: "planner.grasp", FreeSpaceConfig: "planner.free_space",
           SamplerConfig: "method.sampler", BaseRuleConfig: "method.base_rule"}  # fmt: skip

#: a valid non-default value, by field name, where the generic rule (`_changed`) cannot give one
SPECIAL = {
    "weights": [0.35, 0.35, 0.30],  # scaled weights would be normalised back to the defaults
    "virtual_joints": ["base_x"],
    "virtual_limits": [[-0.2, 0.25]],
    "rollout_joint_cost": [1.0, 2.0, 3.0],
    "joint_cost": [10.0, 1.0, 1.0, 0.5, 0.5, 0.25],  # ExecutionConfig: None means the complement spec's
    "rollout_virtual_limits": [[-1.0, 1.5]],
    "planner": {"grasp": {"rollout": True}},
    "name": "renamed",
    "base": "comfortable",
    "grasp": "isotropic",
}
#: fields that cannot change alone: what must change with them (GraspConfig: limits name their joints)
WITH = {"virtual_limits": {"virtual_joints": ["base_x"]}}


def _changed(value):
    """A different value of the same kind (int + 2 keeps an odd window odd; floats x 1.25)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 2
    if isinstance(value, float):
        return value * 1.25 if value else 0.5
    if isinstance(value, list):
        return [_changed(v) for v in value]
    raise AssertionError(f"no rule for {value!r}")


def _leaves(plain: dict, prefix: str = ""):
    """(dotted path, value) of every leaf of nested plain settings."""
    for key, value in plain.items():
        if isinstance(value, dict) and key != "planner":  # MethodConfig.planner is a leaf (a dict)
            yield from _leaves(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _nested(path: str, value) -> dict:
    head, _, rest = path.partition(".")
    return {head: _nested(rest, value) if rest else value}


def _merge(a: dict, b: dict) -> dict:
    return {**a, **{k: _merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v for k, v in b.items()}}


def _change(path: str, value) -> dict[str, object]:
    """The dotted fields (and their values) that change when ``path`` is set to ``value``."""
    parent, _, name = path.rpartition(".")
    extra = {f"{parent}.{k}" if parent else k: v for k, v in WITH.get(name, {}).items()}
    return {path: value, **extra}


def _cases():
    for cls in CONFIGS:
        for path, value in _leaves(to_plain(cls())):
            name = path.split(".")[-1]
            yield pytest.param(cls, path, SPECIAL[name] if name in SPECIAL else _changed(value), id=f"{cls.__name__}.{path}")


def _flat(cls, config) -> dict:
    return dict(_leaves(to_plain(config)))


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_the_defaults_round_trip_through_the_builder(cls):
    default = cls()
    assert from_mapping(cls, to_plain(default), CONFIGS[cls]) == default
    assert from_mapping(cls, {}, CONFIGS[cls]) == default
    assert from_mapping(cls, None, CONFIGS[cls]) == default


@pytest.mark.parametrize("cls,path,value", list(_cases()))
def test_every_field_changes_alone_and_round_trips(cls, path, value):
    change = _change(path, value)
    data = {}
    for k, v in change.items():
        data = _merge(data, _nested(k, v))
    config = from_mapping(cls, data, CONFIGS[cls])
    before, after = _flat(cls, cls()), _flat(cls, config)
    assert set(before) == set(after)
    assert {k: after[k] for k in before if before[k] != after[k]} == change
    assert type(after[path]) is type(value)
    assert from_mapping(cls, to_plain(config), CONFIGS[cls]) == config
    if cls is PlannerConfig:
        assert PlannerConfig.from_dict(config.to_dict()) == config


def test_tuples_are_tuples_all_the_way_down():
    c = PlannerConfig.from_dict({"grasp": {"virtual_joints": ["base_x", "base_y"], "virtual_limits": [[-0.2, 0.2], [0, 1]],
                                           "arm_check_lifts": [0, 0.1]},
                                 "base_pose": {"camera": [400, 400, 320, 240, 640, 480]}})  # fmt: skip
    assert c.grasp.virtual_limits == ((-0.2, 0.2), (0.0, 1.0)) and all(type(x) is tuple for x in c.grasp.virtual_limits)
    assert type(c.grasp.virtual_limits[1][0]) is float  # an int for a float becomes a float
    assert c.grasp.arm_check_lifts == (0.0, 0.1)
    assert c.base_pose.camera == (400.0, 400.0, 320.0, 240.0, 640, 480) and type(c.base_pose.camera[4]) is int
    assert hash(c)  # frozen and hashable: the eval CLI caches planners by config


def test_an_omegaconf_config_builds_as_its_plain_data():
    from omegaconf import OmegaConf

    data = {"grasp": {"virtual_joints": ["base_x"], "virtual_limits": [[-0.1, 0.1]]}, "base_pose": {"weights": [1, 1, 2]}}
    config = from_mapping(PlannerConfig, OmegaConf.create(data), "planner")  # DictConfig / ListConfig nodes
    assert config == PlannerConfig.from_dict(data)
    assert config.grasp.virtual_limits == ((-0.1, 0.1),) and config.base_pose.weights == (0.25, 0.25, 0.5)


def test_null_is_kept_where_optional_and_means_the_defaults_for_a_block():
    c = PlannerConfig.from_dict({"grasp": {"virtual_joints": None, "rollout_joint_cost": None}, "free_space": None})
    assert c.grasp.virtual_joints is None and c.free_space == FreeSpaceConfig()
    assert MethodConfig.from_dict({"sampler": None, "planner": None}) == MethodConfig()
    with pytest.raises(ConfigError, match=r"planner\.free_space\.size: expected an integer, got null") as info:
        PlannerConfig.from_dict({"free_space": {"size": None}})
    assert info.value.field == "planner.free_space.size"


BAD_VALUES = [
    (ExecutionConfig, {"standoffs": 0.1}, "execution.standoffs", "expected a list"),
    (ExecutionConfig, {"free_space": [1, 2]}, "execution.free_space", "expected a mapping"),
    (ExecutionConfig, {"max_regrasps": 2.5}, "execution.max_regrasps", "expected an integer"),
    (NoiseConfig, {"angle_deg": "abc"}, "noise.angle_deg", "expected a number"),
    (NoiseConfig, {"hole_size": True}, "noise.hole_size", "expected an integer"),
    (FreeSpaceConfig, {"enabled": "yes"}, "x.enabled", "expected true or false"),
    (MethodConfig, {"name": 3}, "method.name", "expected a string"),
    (MethodConfig, {"weights": [1, 2]}, "method.weights", "expected 3 values, got 2"),
    (MethodConfig, {"sampler": {"depths": [0.0, "deep"]}}, "method.sampler.depths[1]", "expected a number"),
    (MethodConfig, {"planner": [1]}, "method.planner", "expected a mapping"),
    (PlannerConfig, {"base_pose": {"camera": [1, 2, 3]}}, "planner.base_pose.camera", "expected 6 values"),
    (PlannerConfig, {"grasp": {"virtual_limits": [[0, 1], 2]}}, "planner.grasp.virtual_limits[1]", "expected a list"),
    (PlannerConfig, {"free_space": {"margin": "wide"}}, "planner.free_space.margin", "expected a number"),
    (PlannerConfig, ["n_boxes"], "planner", "expected a mapping"),
]  # fmt: skip


@pytest.mark.parametrize("cls,data,field,message", BAD_VALUES, ids=[b[2] for b in BAD_VALUES])
def test_a_value_of_the_wrong_kind_is_a_config_error_naming_its_field(cls, data, field, message):
    where = CONFIGS[cls] if not field.startswith("x.") else "x"
    with pytest.raises(ConfigError, match=message) as info:
        from_mapping(cls, data, where) if cls is not PlannerConfig else PlannerConfig.from_dict(data)
    assert info.value.field == field and str(info.value).startswith(f"{field}: ")


def _blocks(cls, where: str):
    """(dotted path, dataclass) of ``cls`` and of every nested settings dataclass in it."""
    yield where, cls
    for f in dataclasses.fields(cls):
        hint = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(hint):
            yield from _blocks(hint, f"{where}.{f.name}")


@pytest.mark.parametrize("cls", [PlannerConfig, MethodConfig, ExecutionConfig, NoiseConfig], ids=lambda c: c.__name__)
def test_an_unknown_key_at_every_level_names_its_dotted_path(cls):
    root = CONFIGS[cls]
    build = PlannerConfig.from_dict if cls is PlannerConfig else (lambda d: from_mapping(cls, d, root))
    for where, block in _blocks(cls, root):
        names = sorted(f.name for f in dataclasses.fields(block))
        typo = names[0] + "x"
        inner = where[len(root) + 1:]
        data = _nested(inner, {typo: 1}) if inner else {typo: 1}
        with pytest.raises(ConfigError) as info:
            build(data)
        assert info.value.field == where
        assert f"unknown setting(s) ['{typo}'] (did you mean '{names[0]}'?); valid: {names}" in str(info.value)


def test_a_key_like_nothing_gets_no_suggestion():
    with pytest.raises(ConfigError, match=r"^planner\.base_pose: unknown setting\(s\) \['zzz'\]; valid: \[") as info:
        PlannerConfig.from_dict({"base_pose": {"zzz": 1}})
    assert "did you mean" not in str(info.value)


# ------------------------------------------------------------------------------------ Hydra
@pytest.fixture(scope="module")
def compose():
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from joinjax._hydra import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(REPO / "configs"), version_base=None):
        yield lambda name, overrides=(): hydra_compose(name, overrides=list(overrides), return_hydra_config=False)


def _planner_of(cfg) -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(cfg.planner, resolve=True)


@pytest.mark.parametrize("entry", ["plan", "eval"])
def test_planner_default_is_the_dataclass_field_by_field(compose, entry):
    composed = _planner_of(compose(entry))
    expected = dict(_leaves(to_plain(PlannerConfig())))
    assert dict(_leaves(composed)) == expected  # same keys, same values: no YAML to drift
    assert PlannerConfig.from_dict(composed) == PlannerConfig()
    assert not (REPO / "configs" / "planner" / "default.yaml").exists()  # the ConfigStore node is the only one


def _override(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(_override(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


@pytest.mark.parametrize("cls,path,value", [c for c in _cases() if c.values[0] is PlannerConfig])
def test_a_command_line_override_changes_exactly_that_field(compose, cls, path, value):
    change = _change(path, value)
    cfg = compose("plan", [f"planner.{k}={_override(v)}" for k, v in change.items()])
    before, after = _flat(cls, PlannerConfig()), _flat(cls, PlannerConfig.from_dict(_planner_of(cfg)))
    assert {k: after[k] for k in before if before[k] != after[k]} == change


def test_the_readme_overrides_work(compose):
    c = PlannerConfig.from_dict(_planner_of(compose("plan", ["scene=pour", "planner.grasp.n_rolls=8",
                                                             "planner.base_pose.weights=[0.5,0.25,0.25]"])))  # fmt: skip
    assert c.grasp.n_rolls == 8 and c.base_pose.weights == (0.5, 0.25, 0.25)
    assert c == PlannerConfig(grasp=GraspConfig(n_rolls=8), base_pose=BasePoseConfig(weights=(0.5, 0.25, 0.25)))


def test_a_misspelt_override_is_refused_naming_it(compose):
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException, match=r"planner\.grasp\.n_rollz"):
        compose("plan", ["planner.grasp.n_rollz=8"])
    with pytest.raises(ConfigError, match=r"planner\.grasp: unknown setting\(s\) \['n_rollz'\] \(did you mean 'n_rolls'\?\)"):
        PlannerConfig.from_dict(_planner_of(compose("plan", ["+planner.grasp.n_rollz=8"])))


def _sweeps():
    for path in sorted((REPO / "configs" / "experiment").glob("*.yaml")):
        params = (yaml.safe_load(path.read_text()).get("hydra") or {}).get("sweeper", {}).get("params", {})
        for key, values in params.items():
            if key.startswith("planner."):
                for v in str(values).split(","):
                    yield pytest.param(path.stem, key, v, id=f"{path.stem}:{key}={v}")


@pytest.mark.parametrize("experiment,key,value", list(_sweeps()))
def test_every_planner_sweep_of_the_experiments_builds(compose, experiment, key, value):
    cfg = compose("eval", [f"experiment={experiment}", f"{key}={value}"])
    config = PlannerConfig.from_dict(_planner_of(cfg))
    got = config
    for part in key.split(".")[1:]:
        got = getattr(got, part)
    assert got == yaml.safe_load(value)


def test_the_sweep_list_is_not_empty():
    # density_grid and density_grasp sweep the planner; if the walk found none, the test above tested nothing
    assert {c.values[0] for c in _sweeps()} >= {"density_grid", "density_grasp"}


@pytest.mark.parametrize("experiment", sorted(p.stem for p in (REPO / "configs" / "experiment").glob("*.yaml")))
def test_every_experiment_composes_to_a_valid_planner(compose, experiment):
    from joinjax.evaluation.cli import trial_settings

    settings = trial_settings(compose("eval", [f"experiment={experiment}"]))
    config = PlannerConfig.from_dict(settings["planner"])
    smoke = yaml.safe_load((REPO / "configs" / "experiment" / "smoke.yaml").read_text())["planner"]
    if experiment == "smoke":
        assert config == PlannerConfig.from_dict(smoke) != PlannerConfig()
    MethodConfig.from_dict(settings["method"])


@pytest.mark.parametrize("method", sorted(p.stem for p in (REPO / "configs" / "method").glob("*.yaml")))
def test_the_planner_keys_of_a_method_reach_the_planner(compose, method):
    from joinjax.evaluation.cli import trial_settings

    settings = trial_settings(compose("eval", [f"method={method}", "planner.grasp.n_rolls=2"]))
    config = PlannerConfig.from_dict(settings["planner"])
    expected = GraspConfig(n_rolls=2, rollout=method == "join_plus")  # join_plus: planner.grasp.rollout: true
    assert config == PlannerConfig(grasp=expected)
    assert MethodConfig.from_dict(settings["method"]).name == method


def test_a_scene_is_data_its_interpolation_like_text_is_kept(compose):
    # `${seed}` in a scene's text became "0" under the CLI (and `${oops}` an error), while the
    # Python API, reading the same file as YAML, kept the text: one file, two scenes
    from omegaconf import OmegaConf

    from joinjax.evaluation.cli import trial_settings
    from joinjax.scene import load_scene

    cfg = compose("eval", ["scene=pour", "weights=[0.2,0.3,0.5]"])
    OmegaConf.update(cfg, "scene.task", "Help ${seed} pour ${oops}")
    OmegaConf.update(cfg, "weights", "${method.weights}")  # outside the scene, Hydra's interpolation still works
    settings = trial_settings(cfg)
    assert settings["scene"]["task"] == "Help ${seed} pour ${oops}"
    assert load_scene(settings["scene"]).task == "Help ${seed} pour ${oops}"
    assert settings["method"]["weights"] == [float(w) for w in OmegaConf.to_container(cfg.method.weights)]


# ------------------------------------------------------------------------ field documentation
def _field_comments(cls) -> dict[str, str]:
    """Each field's ``#:`` comment in ``cls``'s source: the block of ``#:`` lines right above it,
    or the ``#:`` comment at the end of its line (the two forms Sphinx autodoc reads)."""
    source = textwrap.dedent(inspect.getsource(cls))
    lines = source.splitlines()
    out = {}
    for node in ast.parse(source).body[0].body:
        if isinstance(node, ast.AnnAssign):
            i, block = node.lineno - 2, []
            while i >= 0 and lines[i].strip().startswith("#:"):
                block.insert(0, lines[i].strip()[2:].strip())
                i -= 1
            _, trailing, after = lines[node.end_lineno - 1].partition("  #:")
            out[node.target.id] = " ".join(block + ([after.strip()] if trailing else []))
    return out


@pytest.mark.parametrize("cls", [PlannerConfig, BasePoseConfig, GraspConfig, FreeSpaceConfig], ids=lambda c: c.__name__)
def test_every_planner_setting_is_documented_next_to_its_field(cls):
    comments = _field_comments(cls)
    assert set(comments) == {f.name for f in dataclasses.fields(cls)}
    missing = sorted(name for name, text in comments.items() if len(text) < 8)
    assert not missing, f"{cls.__name__}: fields without a #: comment: {missing}"


def test_the_comment_reader_sees_a_missing_comment():
    @dataclasses.dataclass(frozen=True)
    class Three:
        #: documented, in metres
        a: float = 1.0
        b: int = 2  # a plain comment is not documentation
        c: int = 3  #: documented at the end of its line

    comments = _field_comments(Three)
    assert comments == {"a": "documented, in metres", "b": "", "c": "documented at the end of its line"}


def test_a_plain_import_is_enough_for_hydra_compose(tmp_path):
    """Hydra's compose API (notebooks, a user's own ``@hydra.main``) finds the generated nodes
    in a fresh interpreter: ``planner/default`` once joinjax is imported, ``noise/default`` and
    the method defaults once joinjax.evaluation is; a method composes to its `METHODS` entry."""
    import subprocess
    import sys

    code = textwrap.dedent(f"""
        import joinjax
        from hydra import compose, initialize_config_dir
        with initialize_config_dir(config_dir={str(REPO / "configs")!r}, version_base=None):
            cfg = compose("plan", overrides=["planner.grasp.n_rolls=8"])
            print(cfg.planner.grasp.n_rolls, cfg.planner.n_boxes)
            from joinjax.evaluation import METHODS, MethodConfig
            cfg = compose("eval", overrides=["method=anygrasp_standin", "noise.angle_deg=5"])
            print(cfg.noise.angle_deg, cfg.noise.hole_size, MethodConfig.from_dict(cfg.method) == METHODS["anygrasp_standin"])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["8", str(PlannerConfig().n_boxes), "5", str(NoiseConfig().hole_size), "True"]
