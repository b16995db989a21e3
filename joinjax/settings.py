"""Settings dataclasses from plain data (YAML, Hydra, JSON): one typed builder for every config.

    PlannerConfig.from_dict({"base_pose": {"weights": [0.5, 0.25, 0.25]}, "grasp": {"n_rolls": 8}})
    # == from_mapping(PlannerConfig, {...}, "planner")

Each setting is defined once, as a field of its frozen dataclass (with its ``#:`` comment);
`from_mapping` walks the dataclass by its type hints, so no config repeats a field by hand:

* a key that is not a field is a `ConfigError` naming the dotted path (``planner.grasp``), the
  unknown key(s), the closest valid name and every valid one;
* a nested dataclass field takes a mapping (recursed, its path extended); ``None`` there means
  its defaults (a YAML group left empty), unless the field is ``Optional``;
* ``None`` is kept where the type is ``Optional`` (``X | None``);
* a list becomes a tuple where the field is a tuple (``tuple[float, ...]``, ``tuple[float, float,
  float]``, ``tuple[tuple[float, float], ...]``), element by element; a fixed-length tuple given
  another number of values is an error;
* an ``int`` where the field is ``float`` becomes a float (YAML ``1`` for ``1.0``); a value of
  another kind than its scalar field (``bool``, ``int``, ``float``, ``str``) is an error; ranges
  are the classes' own checks (``__post_init__``, `joinjax.config_checks`).

`to_plain` is the inverse for the values (tuples as lists, what YAML / OmegaConf hold):
``from_mapping(cls, to_plain(c), where) == c`` for every config ``c``.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

from joinjax.config_checks import ConfigError

__all__ = ["from_mapping", "to_plain"]

T = TypeVar("T")


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, where: str) -> T:
    """``cls(**data)`` with every field converted by its type hint (module docstring).

    ``where`` is the dotted path of ``data`` in the errors (``"planner"``, ``"method"``).

    Raises:
        ConfigError: an unknown key, a mapping that is not one, a value of the wrong kind or a
            tuple of the wrong length, naming its dotted field.
        ValueError / TypeError: what ``cls``'s own checks raise (callers make them typed).
    """
    if data is None:
        data = {}
    if isinstance(data, cls):
        return data
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping of settings, got {type(data).__name__} {data!r:.60}", field=where)
    hints = _hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = sorted((k for k in data if k not in names), key=str)
    if unknown:
        close = [m for k in unknown for m in difflib.get_close_matches(str(k), names, n=1)]
        hint = f" (did you mean {', '.join(repr(m) for m in close)}?)" if close else ""
        raise ConfigError(f"unknown setting(s) {unknown}{hint}; valid: {sorted(names)}", field=where)
    return cls(**{k: _convert(hints[k], v, f"{where}.{k}") for k, v in data.items()})


def to_plain(config: Any) -> Any:
    """A settings dataclass as plain data: dictionaries of its fields, tuples as lists, recursively."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return {f.name: to_plain(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, Mapping):
        return {k: to_plain(v) for k, v in config.items()}
    if isinstance(config, Sequence) and not isinstance(config, (str, bytes)):
        return [to_plain(v) for v in config]
    return config


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(hint: Any) -> tuple[bool, Any]:
    """(whether ``hint`` admits None, ``hint`` without the None)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        rest = args[0] if len(args) == 1 else typing.Union[tuple(args)]
        return len(args) < len(typing.get_args(hint)), rest
    return False, hint


_KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def _convert(hint: Any, value: Any, where: str) -> Any:
    optional, hint = _optional(hint)
    if value is None and (optional or hint is Any):
        return None
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, where)  # None: the nested group's defaults
    origin = typing.get_origin(hint)
    if origin is tuple:
        return _tuple(typing.get_args(hint), value, where)
    if hint in _KINDS:
        return _scalar(hint, value, where)
    if hint is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"expected a mapping, got {value!r:.60}", field=where)
        return to_plain(dict(value))
    return value  # Any, object, a union of several kinds: the class checks it


def _tuple(args: tuple, value: Any, where: str) -> tuple:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):  # a list, tuple, OmegaConf ListConfig
        raise ConfigError(f"expected a list, got {value!r:.60}", field=where)
    if len(args) == 2 and args[1] is Ellipsis:
        element = [args[0]] * len(value)
    elif args:
        if len(value) != len(args):
            raise ConfigError(f"expected {len(args)} values, got {len(value)}: {list(value)!r:.80}", field=where)
        element = list(args)
    else:  # bare ``tuple``
        element = [Any] * len(value)
    return tuple(_convert(h, v, f"{where}[{i}]") for i, (h, v) in enumerate(zip(element, value)))


def _scalar(kind: type, value: Any, where: str) -> Any:
    is_bool = isinstance(value, bool)
    if kind is float and isinstance(value, int) and not is_bool:
        return float(value)
    if (kind is bool and is_bool) or (kind is not bool and isinstance(value, kind) and not is_bool):
        return value
    if value is None:
        raise ConfigError(f"expected {_KINDS[kind]}, got null (this setting cannot be left empty)", field=where)
    raise ConfigError(f"expected {_KINDS[kind]}, got {value!r:.60} ({type(value).__name__})", field=where)
