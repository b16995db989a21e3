"""Bounded, validated reading and writing of untrusted files (scenes, plans, rows, replies).

Every public entry point that reads a file or a reply goes through these helpers, so that no
input can hang the process, exhaust memory, escape its folder or fail with an untyped error:

* `read_text`: at most ``max_bytes`` bytes, strict UTF-8; an unreadable, binary or oversized
  file is an `InputError` naming the file.
* `load_yaml` / `load_json`: nesting at most ``max_depth`` levels, at most ``max_nodes``
  values after YAML aliases are expanded (the "billion laughs" file is refused before anything
  walks it), duplicate mapping keys refused (YAML and JSON would silently keep the last),
  ``NaN`` / ``Infinity`` JSON tokens refused (they are not JSON).
* `check_tree`: the same limits on data that arrived as Python objects (a dict, a Hydra config).
* `short_repr`: a rendering of any value in at most ``limit`` characters, for error messages
  (a plain ``repr`` of a shared-reference structure can take forever).
* `atomic_write_text` / `atomic_write`: a per-process temporary name in the target folder,
  then ``os.replace``; the temporary file is removed on any failure, and a symlink at the target
  is replaced, never written through.
* `resolve_inside`: a user-given name or relative path, resolved inside the folder it belongs
  to, or refused.

The limits (module constants) are documented in ``docs/inputs.md``.
"""

from __future__ import annotations

import json
import math
import os
import reprlib
import stat
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from joinjax.errors import JoinError

__all__ = [
    "InputError",
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "read_text",
    "load_yaml",
    "load_json",
    "check_tree",
    "short_repr",
    "cut",
    "atomic_write_text",
    "atomic_write",
    "resolve_inside",
    "check_name",
    "check_path",
    "MAX_NAME_BYTES",
    "MAX_PATH_BYTES",
]

#: largest file read by `read_text` (bytes); scenes are a few kB, plans and rows tens of kB
MAX_FILE_BYTES = 8 * 1024 * 1024
#: deepest nesting of mappings / lists accepted (scenes nest about 8 deep)
MAX_DEPTH = 64
#: most values (scalars, lists, mappings) after expanding YAML aliases
MAX_NODES = 200_000
#: longest file name (bytes) `atomic_write` writes: its temporary ``.<name>.<pid>.<hex>.tmp``
#: must stay within Linux's NAME_MAX of 255
MAX_NAME_BYTES = 200
#: longest path (bytes) `atomic_write` writes (Linux's PATH_MAX)
MAX_PATH_BYTES = 4096


class InputError(JoinError, ValueError):
    """An input that breaks a limit or does not parse; names the source and, if known, the field.

    Attributes: ``source`` (file path or a description such as ``"reply"``), ``field``.
    """

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.source = source
        self.field = field
        super().__init__(f"{source}: {message}" if source else message)

    def __reduce__(self):
        return (_rebuild_input_error, (self.args[0], self.source, self.field))


def _rebuild_input_error(message: str, source: str | None, field: str | None) -> InputError:
    err = InputError.__new__(InputError)
    err.source, err.field = source, field
    ValueError.__init__(err, message)
    return err


# ----------------------------------------------------------------------------- rendering
_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, in time bounded by the limit, not the input.

    `reprlib` renders at most 3 levels and 6 items per container, so a structure with shared
    references (an expanded YAML alias bomb) or a huge string renders instantly.
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def cut(text: str, limit: int = 200) -> str:
    """``text`` on one line, cut to ``limit`` characters (for messages that quote an input)."""
    flat = " ".join(str(text)[: 4 * limit].split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


# ----------------------------------------------------------------------------- reading
def read_text(path: str | os.PathLike, *, what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> str:
    """The text of ``path``: at most ``max_bytes`` bytes of strict UTF-8.

    Raises:
        InputError: missing / unreadable / a folder / too large / not UTF-8 (binary); the
            message names the file and what was expected.
    """
    path = _as_path(path, what)
    source = str(path)
    try:
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise InputError(f"is a folder, expected a {what}", source=source)
        if not stat.S_ISREG(info.st_mode):  # a FIFO would block open() / read() forever, a device never end
            raise InputError(f"is not a regular file (a FIFO, device or socket), expected a {what}", source=source)
        if info.st_size > max_bytes:
            raise InputError(f"{what} is {info.st_size} bytes, more than the {max_bytes}-byte limit", source=source)
        # non-blocking: a FIFO swapped in since the stat does not block the open; fstat refuses it
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with open(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise InputError(f"is not a regular file (a FIFO, device or socket), expected a {what}", source=source)
            data = fh.read(max_bytes + 1)
    except InputError:
        raise
    except OSError as err:
        raise InputError(f"cannot read the {what}: {err.strerror or type(err).__name__}", source=source) from None
    if len(data) > max_bytes:
        raise InputError(f"{what} is larger than the {max_bytes}-byte limit", source=source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(
            f"{what} is not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r}); "
            "is it a binary file?", source=source,
        ) from None


def _check_text(text: Any, source: str | None, max_bytes: int) -> str:
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as err:
            raise InputError(f"not UTF-8 text (byte {err.start})", source=source) from None
    if not isinstance(text, str):
        raise InputError(f"expected text, got {type(text).__name__}", source=source)
    if len(text) > max_bytes:
        raise InputError(f"{len(text)} characters, more than the {max_bytes} limit", source=source)
    return text


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader whose node graph is checked (size after alias expansion, depth, duplicates)
    before any Python object is built (but the scalar mapping keys, built to compare them)."""


def _yaml_limits(root: yaml.Node, source: str | None, max_depth: int, max_nodes: int,
                 key_value: Callable[[yaml.Node], Any]) -> None:  # fmt: skip
    # Expanded size and depth of a DAG (aliases share nodes), memoised, iteratively (no recursion).
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    on_path: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            kids = _children(node)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            depth[key] = 1 + max((depth[id(k)] for k in kids), default=0)
            if size[key] > max_nodes:
                raise InputError(
                    f"expands to more than {max_nodes} values (YAML anchors / aliases); refusing it",
                    source=source,
                )
            if depth[key] > max_depth:
                raise InputError(f"nested deeper than {max_depth} levels", source=source)
            continue
        if key in size:
            continue
        if key in on_path:
            raise InputError("holds a recursive YAML alias (a value that contains itself)", source=source)
        on_path.add(key)
        stack.append((node, True))
        if len(on_path) > max_depth:
            raise InputError(f"nested deeper than {max_depth} levels", source=source)
        for kid in _children(node):
            if id(kid) not in size:
                stack.append((kid, False))
        if isinstance(node, yaml.MappingNode):
            _no_duplicate_keys(node, source, key_value)


#: stands for every NaN key of one mapping (NaN != NaN, so a dict keeps several of them apart)
_NAN_KEY = object()


def _no_duplicate_keys(node: yaml.MappingNode, source: str | None, key_value: Callable[[yaml.Node], Any]) -> None:
    """Refuse two scalar keys of one mapping that construct to the same key of the Python dict.

    Keys are compared as built (``key_value``: the loader's own constructor), not as written:
    ``1``, ``0x1``, ``1.0`` and ``true`` are one dict key (``1 == 1.0 == True``), as are
    ``true`` and ``True`` or ``~`` and ``null``; the dict would silently keep the last value.
    Two NaN keys count as one (no lookup can tell them apart). The ``<<`` merge key is
    skipped (merged keys may be overridden), and so are non-scalar keys (the constructor
    refuses those as unhashable); a key value that cannot be hashed is compared by its text.
    """
    seen: dict[Any, yaml.Node] = {}
    for k, _ in node.value:
        if not isinstance(k, yaml.ScalarNode) or k.tag == "tag:yaml.org,2002:merge":
            continue
        value = key_value(k)
        ident = _NAN_KEY if isinstance(value, float) and math.isnan(value) else value
        try:
            first = seen.get(ident)
        except TypeError:  # not hashable: compare what was written
            ident = (k.tag, k.value)
            first = seen.get(ident)
        if first is not None:
            same = "" if first.value == k.value else f", the same key as {short_repr(first.value)} (line {_line(first)})"
            raise InputError(f"duplicate key {short_repr(k.value)} (line {_line(k)}){same}; a mapping may give each "
                             "key once", source=source, field=str(k.value))  # fmt: skip
        seen[ident] = k


def _line(node: yaml.Node) -> int | str:
    return node.start_mark.line + 1 if node.start_mark is not None else "?"


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def load_yaml(text: str | bytes, *, source: str | None = None, max_depth: int = MAX_DEPTH,
              max_nodes: int = MAX_NODES, max_bytes: int = MAX_FILE_BYTES) -> Any:  # fmt: skip
    """Parse one YAML document safely (SafeLoader tags only) within the limits.

    Raises:
        InputError: a YAML syntax error (with its line), a ``!!python`` or other unsafe tag,
            more than one document, nesting, size or alias expansion past the limits, a
            duplicate key.
    """
    text = _check_text(text, source, max_bytes)
    loader = None
    try:
        loader = _BoundedLoader(text)  # the reader refuses control characters here
        node = loader.get_single_node()
        if node is None:
            return None
        # a scalar key is built by the loader itself (cached: the document reuses it) to compare keys
        _yaml_limits(node, source, max_depth, max_nodes, loader.construct_object)
        return loader.construct_document(node)
    except InputError:
        raise
    except RecursionError:
        raise InputError(f"nested deeper than {max_depth} levels", source=source) from None
    except yaml.YAMLError as err:
        raise InputError(f"not valid YAML: {cut(str(err), 300)}", source=source) from None
    except (ValueError, OverflowError) as err:  # e.g. an integer with too many digits
        raise InputError(f"a value cannot be read: {cut(str(err), 200)}", source=source) from None
    finally:
        if loader is not None:
            loader.dispose()


def _no_duplicates(source: str | None) -> Callable[[list[tuple[str, Any]]], dict]:
    def hook(pairs: list[tuple[str, Any]]) -> dict:
        out: dict = {}
        for k, v in pairs:
            if k in out:
                raise InputError(f"duplicate key {short_repr(k)}; an object may give each key once",
                                 source=source, field=str(k))  # fmt: skip
            out[k] = v
        return out

    return hook


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON (write null for a missing number)")


def load_json(text: str | bytes, *, source: str | None = None, max_depth: int = MAX_DEPTH,
              max_nodes: int = MAX_NODES, max_bytes: int = MAX_FILE_BYTES, allow_nan: bool = False) -> Any:  # fmt: skip
    """Parse JSON within the limits; duplicate keys and (unless ``allow_nan``) NaN / Infinity
    tokens are refused.

    Raises:
        InputError: not JSON (with line and column; truncated files say so), limits, duplicates.
    """
    text = _check_text(text, source, max_bytes)
    kwargs: dict[str, Any] = {"object_pairs_hook": _no_duplicates(source)}
    if not allow_nan:
        kwargs["parse_constant"] = _no_constant
    try:
        value = json.loads(text, **kwargs)
    except InputError:
        raise
    except RecursionError:
        raise InputError(f"nested deeper than {max_depth} levels", source=source) from None
    except json.JSONDecodeError as err:
        ends_early = err.pos >= len(text.rstrip()) or err.msg.startswith("Unterminated string")
        hint = "; the text ends early: truncated?" if ends_early and text.strip() else ""
        raise InputError(f"not valid JSON: {err.msg} (line {err.lineno}, column {err.colno}){hint}",
                         source=source) from None  # fmt: skip
    except ValueError as err:  # NaN tokens, integers with too many digits
        raise InputError(f"not valid JSON: {cut(str(err), 200)}", source=source) from None
    check_tree(value, source=source, max_depth=max_depth, max_nodes=max_nodes)
    return value


def check_tree(value: Any, *, source: str | None = None, max_depth: int = MAX_DEPTH, max_nodes: int = MAX_NODES) -> None:
    """Refuse Python data nested deeper than ``max_depth`` or with more than ``max_nodes``
    values (shared references counted each time they are reached, as a validator would)."""
    count = 0
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, level = stack.pop()
        count += 1
        if count > max_nodes:
            raise InputError(f"holds more than {max_nodes} values (shared references expanded); refusing it",
                             source=source)  # fmt: skip
        if level > max_depth:
            raise InputError(f"nested deeper than {max_depth} levels", source=source)
        if isinstance(item, Mapping):
            stack.extend((v, level + 1) for v in item.values())
        elif isinstance(item, (list, tuple)):
            stack.extend((v, level + 1) for v in item)


# ----------------------------------------------------------------------------- writing
def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def atomic_write(path: str | os.PathLike, write: Callable[[Path], Any], *, what: str = "file") -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills a per-process temporary file in the same
    folder, which then replaces ``path`` (a symlink at ``path`` is replaced, not followed).
    The temporary file never outlives a failure (ENOSPC, Ctrl-C, an exception in ``write``).

    Raises:
        InputError: the folder cannot be created (or is a file), or the write fails; names the path.
    """
    path = check_path(path, what=what)
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InputError(f"cannot create the folder for the {what}: a file is in the way", source=str(folder)) from None
    except OSError as err:
        raise InputError(f"cannot create the folder for the {what}: {err.strerror or err}", source=str(folder)) from None
    try:
        is_folder = path.is_dir() and not path.is_symlink()
    except OSError as err:
        raise InputError(f"cannot write the {what}: {err.strerror or err}", source=str(path)) from None
    if is_folder:
        raise InputError(f"is a folder; cannot write the {what} there", source=str(path))
    tmp = _tmp_name(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        raise InputError(f"cannot write the {what}: {err.strerror or err}", source=str(path)) from None
    finally:
        if tmp.exists() or tmp.is_symlink():
            try:
                tmp.unlink()
            except OSError:  # pragma: no cover - best effort
                pass
    return path


def atomic_write_text(path: str | os.PathLike, text: str, *, what: str = "file") -> Path:
    """`atomic_write` of a UTF-8 text."""

    def write(tmp: Path) -> None:
        with open(tmp, "x", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write(path, write, what=what)


# ----------------------------------------------------------------------------- paths
def _as_path(path: Any, what: str, field: str = "path") -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"the {what} path must be a str or os.PathLike, got {type(path).__name__}", field=field)
    text = os.fspath(path)
    if not isinstance(text, str) or "\x00" in text:
        raise InputError(f"the {what} path {short_repr(text)} holds a NUL byte (or is not text); no file has that name",
                         field=field)  # fmt: skip
    return Path(text)


def check_path(path: Any, *, what: str = "file", field: str = "path") -> Path:
    """``path`` as a `Path` if a file can be written there: text without NUL bytes, a file name of
    at most `MAX_NAME_BYTES` bytes (the temporary name of `atomic_write` adds ~25), each folder
    name at most 255 bytes and the whole at most `MAX_PATH_BYTES` (Linux's NAME_MAX / PATH_MAX).

    Raises:
        InputError: naming the path and the limit (and ``field``).
    """
    path = _as_path(path, what, field)
    encoded = [os.fsencode(part) for part in path.parts]
    if len(os.fsencode(str(path))) > MAX_PATH_BYTES:
        raise InputError(f"the {what} path is longer than {MAX_PATH_BYTES} bytes", source=short_repr(str(path), 120),
                         field=field)  # fmt: skip
    if encoded and len(encoded[-1]) > MAX_NAME_BYTES or any(len(part) > 255 for part in encoded):
        raise InputError(f"the {what} path has a name longer than {MAX_NAME_BYTES} bytes (file) or 255 bytes (folder); "
                         "use a shorter name", source=short_repr(str(path), 120), field=field)  # fmt: skip
    return path


def check_name(name: Any, *, what: str, pattern_hint: str = "letters, digits, '_', '-' and '.'") -> str:
    """A single path component: non-empty, no separator, not ``.`` / ``..``, printable."""
    text = str(name)
    bad = (not text or text in (".", "..") or "/" in text or "\\" in text or "\x00" in text
           or len(text) > 200 or not text.isprintable() or os.path.isabs(text))  # fmt: skip
    if bad:
        raise InputError(f"{what} {short_repr(text)} is not a plain name ({pattern_hint}; no '/', no '..')",
                         field=what)  # fmt: skip
    return text


def resolve_inside(root: str | os.PathLike, name: str | os.PathLike, *, what: str) -> Path:
    """``root / name`` resolved (symlinks followed), refused unless it stays inside ``root``.

    Raises:
        InputError: an absolute path or a ``..`` / symlink that leaves ``root``.
    """
    name = _as_path(name, what, what)  # a NUL byte would be os.path's bare ValueError
    root_real = Path(os.path.realpath(root))
    if os.path.isabs(str(name)):
        raise InputError(f"{what} {short_repr(str(name))} must be a path relative to {root_real}", field=what)
    target = Path(os.path.realpath(root_real / name))
    if target != root_real and root_real not in target.parents:
        raise InputError(f"{what} {short_repr(str(name))} leaves its folder {root_real} (resolves to {target})",
                         field=what)  # fmt: skip
    return target


def finite(value: Any) -> bool:
    """True for a real number that is finite (bools excluded)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
