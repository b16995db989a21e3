"""Loading a scene: `load_scene` (a name, a YAML path, a dict or a Hydra ``DictConfig`` to a
validated `joinjax.scene.schema.SceneConfig`), the bounds on untrusted scene input, the plausibility
checks, and pydantic's validation errors turned into `SceneError` messages that name the field and
say what would be valid (``objects[1].parts[0].geoms[0].sizee: unknown field ...; did you mean size``).
"""

from __future__ import annotations

import functools
import os
import re
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ValidationError

from joinjax import untrusted
from joinjax.scene.errors import SceneError
from joinjax.scene.schema import SceneConfig, _did_you_mean, _Placed, _short, _TaskSegment

__all__ = ["load_scene", "check_plausible", "scenes_dir", "scene_names", "MAX_SCENE_BYTES", "MAX_SCENE_MAGNITUDE"]


# ---------------------------------------------------------------------------- loading
def scenes_dir() -> Path:
    """The folder of the scene YAML files (``configs/scene`` of `joinjax.resources.configs_dir`;
    override with JOINJAX_SCENES, or JOINJAX_CONFIGS for the whole config folder)."""
    from joinjax.resources import configs_dir

    env = os.environ.get("JOINJAX_SCENES")
    return Path(env) if env else configs_dir() / "scene"


def scene_names() -> tuple[str, ...]:
    """Names of the scenes in `scenes_dir` (file stems), sorted."""
    return tuple(sorted(p.stem for p in scenes_dir().glob("*.yaml")))


def load_scene(scene: SceneConfig | Mapping | str | os.PathLike) -> SceneConfig:
    """A validated `SceneConfig` from a scene name, a YAML path, a dict or a Hydra DictConfig.

    The input is bounded before it is validated (`joinjax.untrusted`): a file of at most
    ``MAX_SCENE_BYTES`` of UTF-8, nesting, size after YAML alias expansion and duplicate keys
    checked; every number finite; and the layout plausible (`check_plausible`: the wheelchair,
    the table and the summon pose on the floor). See ``docs/inputs.md``.

    Raises:
        SceneError: unknown name, unreadable / binary / oversized / malformed YAML, or a field
            that does not validate (the message names the field and says what would be valid).
    """
    if isinstance(scene, SceneConfig):
        return scene
    source: str | None = None
    if isinstance(scene, (str, os.PathLike)):
        path = Path(scene)
        if path.suffix not in (".yaml", ".yml"):
            _check_scene_name(str(scene))
            path = scenes_dir() / f"{scene}.yaml"
            if not path.is_file():
                raise SceneError(
                    f"unknown scene {_short(str(scene))}; scenes in {scenes_dir()}: {', '.join(scene_names())}",
                    scene=_label(str(scene)),
                )
        source = str(path)
        try:
            text = untrusted.read_text(path, what="scene file", max_bytes=MAX_SCENE_BYTES)
        except untrusted.InputError as err:
            raise SceneError(f"cannot read {err}", field=err.field, scene=source) from None
        return _scene_from_text(text, source)
    else:
        data = _to_plain(scene)
        try:
            untrusted.check_tree(data, source="scene")
        except untrusted.InputError as err:
            raise SceneError(str(err), scene=None) from None
    return _validated(data, source)


@functools.lru_cache(maxsize=32)
def _scene_from_text(text: str, source: str) -> SceneConfig:
    """The validated scene of a file's ``text`` (kept: a sweep loads the same few files for every
    trial, and a `SceneConfig` is frozen). Errors are raised, never cached."""
    try:
        data = untrusted.load_yaml(text, source=source)
    except untrusted.InputError as err:
        raise SceneError(f"cannot read {err}", field=err.field, scene=source) from None
    return _validated(data, source)


def _validated(data, source: str | None) -> SceneConfig:
    if not isinstance(data, Mapping):
        raise SceneError(f"a scene must be a mapping of fields, got {type(data).__name__}", scene=source)
    label = source or _label(data.get("name", "<dict>"))
    try:
        config = SceneConfig.model_validate(dict(data))
    except ValidationError as err:
        raise _to_scene_error(err, label) from None
    except (OverflowError, RecursionError, TypeError, ValueError) as err:  # numbers too large for a float, ...
        raise SceneError(f"a value cannot be read: {untrusted.cut(str(err), 200)}", scene=label) from None
    check_plausible(config, label)
    return config


def _label(name: Any) -> str:
    """A scene's name as `SceneError.scene` (which quotes it): a string as it is, cut to 80
    characters; anything else bounded by `_short` (a name may be any YAML value)."""
    return untrusted.cut(name, 80) if isinstance(name, str) else _short(name)


#: largest scene file read (bytes); the shipped scenes are under 10 kB
MAX_SCENE_BYTES = 1024 * 1024


def _check_scene_name(name: str) -> None:
    try:
        untrusted.check_name(name, what="scene name")
    except untrusted.InputError as err:
        raise SceneError(f"{err}; give a scene name from {scenes_dir()} or a .yaml path", scene=None) from None


#: largest magnitude of any number in a scene (m, degrees, counts): 10 km is no room
MAX_SCENE_MAGNITUDE = 1.0e4


def _numbers(value: Any, path: str):
    """(dotted path, number) of every number in a dumped scene, iteratively."""
    stack = [(path, value)]
    while stack:
        where, item = stack.pop()
        if isinstance(item, bool):
            continue
        if isinstance(item, (int, float)):
            yield where or "<scene>", float(item)
        elif isinstance(item, Mapping):
            stack.extend((f"{where}.{k}" if where else str(k), v) for k, v in item.items())
        elif isinstance(item, (list, tuple)):
            stack.extend((f"{where}[{i}]", v) for i, v in enumerate(item))


def check_plausible(config: SceneConfig, label: str | None = None) -> None:
    """Refuse a scene that validates field by field but cannot be a room: any number beyond
    ``MAX_SCENE_MAGNITUDE`` (1e4), and a wheelchair, table centre or summon pose off the floor,
    ``|x| > floor_size[0] / 2`` or ``|y| > floor_size[1] / 2`` (the floor is centred on the world
    origin).

    Raises:
        SceneError: naming the field and the floor's extent.
    """
    for field, value in _numbers(config.model_dump(mode="python"), ""):
        if abs(value) > MAX_SCENE_MAGNITUDE:
            raise SceneError(f"{field}: {value:g} is implausible (every length, angle and count of a scene is within "
                             f"+-{MAX_SCENE_MAGNITUDE:g})", field=field, scene=label)  # fmt: skip
    hx, hy = (0.5 * s for s in config.room.floor_size)
    for field, (x, y) in (
        ("wheelchair.pose.xy", config.wheelchair.pose.xy),
        ("table.center", config.table.center),
        ("summon.base.xy", config.summon.base.xy),
    ):
        if abs(x) > hx or abs(y) > hy:
            raise SceneError(
                f"{field}: ({x:g}, {y:g}) m is outside the room (the floor spans x in [{-hx:g}, {hx:g}], "
                f"y in [{-hy:g}, {hy:g}] m; see room.floor_size)", field=field, scene=label,
            )


def _to_plain(obj: Any) -> Any:
    try:  # Hydra / OmegaConf configs
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(obj, (DictConfig, ListConfig)):  # a scene is data: ``${...}`` in it stays text, as in its file
            return OmegaConf.to_container(obj, resolve=False)
    except ImportError:  # pragma: no cover
        pass
    return obj


# ---------------------------------------------------------------------------- error messages
_TAGS = {"box", "cylinder", "capsule", "sphere", "tube"}
_SEGMENT_TAGS = {"translate", "rotate", "circle", "transport"}


#: pydantic's tag of one member of a plain union (``literal['table','objects']``,
#: ``tuple[float, float, float]``): never a scene field (names have no brackets)
_MEMBER_TAG = re.compile(r"^[a-z][a-z-]*\[.*\]$")


def _is_member_tag(part) -> bool:
    return isinstance(part, str) and bool(_MEMBER_TAG.match(part))


def _format_loc(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in _TAGS | _SEGMENT_TAGS and i > 0 and isinstance(loc[i - 1], int):
            continue  # the discriminated-union tag pydantic inserts
        elif _is_member_tag(part):
            continue  # a plain union's member tag: the error is the union field's
        else:
            out += ("." if out else "") + str(part)
    return out or "<scene>"


def _unwrap(tp: Any) -> list[Any]:
    """The concrete candidate types of an annotation (Optional / Union / Annotated peeled)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (Union, getattr(__import__("types"), "UnionType", Union)):
        return [t for a in typing.get_args(tp) for t in _unwrap(a) if t is not type(None)]
    return [tp]


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The model class that the (pydantic) ``loc`` points into, best effort."""
    candidates: list[Any] = [SceneConfig]
    for part in loc:
        nxt: list[Any] = []
        for tp in candidates:
            for t in _unwrap(tp):
                origin = typing.get_origin(t)
                is_model = isinstance(t, type) and issubclass(t, BaseModel)
                if isinstance(part, int) and origin in (tuple, list):
                    args = typing.get_args(t)
                    if args and (len(args) == 2 and args[1] is Ellipsis or origin is list):
                        nxt.append(args[0])
                elif isinstance(part, str) and is_model and part in t.model_fields:
                    nxt.append(t.model_fields[part].annotation)
                elif isinstance(part, str) and part in _TAGS and is_model and issubclass(t, _Placed):
                    if t.model_fields["shape"].annotation == Literal[part]:
                        nxt.append(t)
                elif isinstance(part, str) and part in _SEGMENT_TAGS and is_model and issubclass(t, _TaskSegment):
                    if t.model_fields["kind"].annotation == Literal[part]:
                        nxt.append(t)
        candidates = nxt
    models = [t for tp in candidates for t in _unwrap(tp) if isinstance(t, type) and issubclass(t, BaseModel)]
    return models[0] if len(models) == 1 else None


def _message(error: dict) -> tuple[str, str]:
    loc = tuple(error.get("loc") or ())
    kind = error["type"]
    if kind == "scene":
        ctx = error["ctx"]
        field = ctx["field"]
        prefix = _format_loc(loc) if loc else ""
        if field and prefix and not field.startswith(prefix.split(".")[0] + ".") and field != prefix:
            field = f"{prefix}.{field}"
        elif not field:
            field = prefix or "<scene>"
        return field, ctx["message"]
    field = _format_loc(loc)
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        allowed = list(model.model_fields) if model is not None else []
        hint = _did_you_mean(str(loc[-1]), allowed)
        valid = f"; valid fields here: {', '.join(allowed)}" if allowed else ""
        return field, f"unknown field{hint}{valid}"
    if kind == "missing":
        return field, "required field is missing"
    if kind in ("union_tag_invalid", "union_tag_not_found") and "kind" in str(error.get("ctx", {}).get("discriminator")):
        tags = ", ".join(sorted(_SEGMENT_TAGS))
        got = f"unknown segment kind {error['ctx']['tag']!r}" if kind == "union_tag_invalid" else "a segment needs a 'kind'"
        return field, f"{got}; valid kinds: {tags}"
    if kind == "union_tag_invalid":
        return field, f"unknown shape {error['ctx']['tag']!r}; valid shapes: box, cylinder, capsule, sphere, tube"
    if kind == "union_tag_not_found":
        return field, "a primitive needs a 'shape' (box, cylinder, capsule, sphere or tube)"
    return field, f"{error['msg']} (got {_short(error.get('input'))})"


def _union_alternatives(errors: list[dict]) -> tuple[str, str, list[dict]] | None:
    """When the first error is one member of a plain union (``summon.look_at``): (the union's
    field, what each member wanted joined by "or", the errors of other fields); else None."""
    loc = tuple(errors[0].get("loc") or ())
    at = next((i for i, part in enumerate(loc) if _is_member_tag(part)), None)
    if at is None:
        return None
    prefix, forms, rest = loc[:at], [], []
    for e in errors:
        eloc = tuple(e.get("loc") or ())
        if not (eloc[:at] == prefix and len(eloc) > at and _is_member_tag(eloc[at])):
            rest.append(e)
            continue
        tag, inner = str(eloc[at]), _format_loc(eloc[at + 1 :])
        why = e["msg"] if inner == "<scene>" else f"{inner}: {e['msg']}"
        forms.append(why if tag.startswith("literal[") else f"a {tag} ({why})")  # a literal's message lists its values
    message = ", or ".join(dict.fromkeys(forms)) + f" (got {_short(errors[0].get('input'))})"
    return _format_loc(prefix), message, rest


def _to_scene_error(err: ValidationError, scene: str) -> SceneError:
    errors = err.errors(include_url=False)
    # A misspelt field also reports the real field as missing: lead with the unknown field.
    errors.sort(key=lambda e: 0 if e["type"] == "extra_forbidden" else 1)
    field, message = _message(errors[0])
    rest = errors[1:]
    union = _union_alternatives(errors)
    if union is not None:  # a plain union (summon.look_at): what each form wanted, under the union's field
        field, message, rest = union
    others = sorted({_message(e)[0] for e in rest} - {field})
    extra = f" (also invalid: {', '.join(others)})" if others else ""
    return SceneError(f"{field}: {message}{extra}", field=field, scene=scene)
