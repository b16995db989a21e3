"""The layering of docs/architecture.md holds: no import cycle inside joinjax/, and no module
imports what the doc's ``rules`` block forbids it.

Imports are read from the source (ast), module level and inside functions alike (a lazy import is
still a dependency: the two circles issue 14 broke, cli <-> evaluation.cli and scene.depth <->
scene.world, were lazy); only ``if TYPE_CHECKING:`` blocks are skipped. ``from package import
name`` counts as an import of the submodule that the package's ``__init__`` takes ``name`` from.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "joinjax"
DOC = ROOT / "docs" / "architecture.md"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return name in MODULES and MODULES[name].name == "__init__.py"


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return out


def _raw_imports(name: str) -> list[tuple[str, str | None, int]]:
    """(module, imported name or None, line) of every import of module ``name``."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_nodes(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out += [(mod, a.name, node.lineno) for a in node.names]
    return out


def _reexport_source(package: str, attr: str, seen=()) -> str:
    """The module that ``package/__init__`` takes ``attr`` from (the package itself if it defines it)."""
    for mod, name, _ in _raw_imports(package):
        if name == attr and mod in MODULES and (package, attr) not in seen:
            if _is_package(mod) and f"{mod}.{attr}" not in MODULES:
                return _reexport_source(mod, attr, seen + ((package, attr),))
            return f"{mod}.{attr}" if f"{mod}.{attr}" in MODULES else mod
    return package


def imports(name: str) -> dict[str, int]:
    """{imported name (joinjax module or third-party top-level package): first line}."""
    out: dict[str, int] = {}
    for mod, attr, line in _raw_imports(name):
        if mod.split(".")[0] != "joinjax":
            out.setdefault(mod.split(".")[0], line)
            continue
        if attr is not None and f"{mod}.{attr}" in MODULES:
            target = f"{mod}.{attr}"
        elif attr is not None and _is_package(mod):
            target = _reexport_source(mod, attr)
        else:
            target = mod
        if target != name:
            out.setdefault(target, line)
    return out


GRAPH = {name: imports(name) for name in MODULES}


def _internal_edges(name: str) -> list[str]:
    # a package's own __init__ is imported before any of its submodules anyway: an edge from a
    # submodule to an ancestor package that only re-exports is not a cycle of its own making
    return [t for t in GRAPH[name] if t in MODULES and not (name.startswith(t + ".") and _is_package(t))]


def _cycles() -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in _internal_edges(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in MODULES:
        if v not in index:
            visit(v)
    return out


def _rules() -> list[tuple[str, tuple[str, ...]]]:
    text = DOC.read_text()
    block = re.search(r"```rules\n(.*?)```", text, re.S)
    assert block, f"{DOC} has no ```rules block"
    rules = []
    for line in block.group(1).splitlines():
        if not line.strip():
            continue
        who, _, banned = line.partition("!")
        rules.append((who.strip(), tuple(b.strip() for b in banned.split(",") if b.strip())))
    return rules


def _covers(prefix: str, name: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_the_graph_sees_the_imports():
    """The parser finds what is there: a module-level, a lazy and a re-exported import."""
    assert "joinjax.scene.labels" in GRAPH["joinjax.scene.depth"]  # module level
    assert "joinjax._hydra" in GRAPH["joinjax.evaluation.cli"]  # inside a function
    assert "joinjax.scene.build" in GRAPH["joinjax.evaluation.trial"]  # build_world via joinjax.scene
    assert "jaxlie" in GRAPH["joinjax.robots.ik"]
    assert "joinjax.scene.world" not in GRAPH["joinjax.scene.depth"]  # TYPE_CHECKING only


def test_no_import_cycles():
    cycles = _cycles()
    lines = [" <-> ".join(c) + ": " + "; ".join(f"{a} -> {b} (line {GRAPH[a][b]})" for a in c for b in _internal_edges(a) if b in c)
             for c in cycles]  # fmt: skip
    assert not cycles, "import cycles:\n" + "\n".join(lines)


def test_a_cycle_would_be_found(monkeypatch):
    """The check can fail: an edge back from scene.labels to scene.depth makes a cycle."""
    monkeypatch.setitem(GRAPH, "joinjax.scene.labels", {**GRAPH["joinjax.scene.labels"], "joinjax.scene.depth": 1})
    assert ["joinjax.scene.depth", "joinjax.scene.labels"] in _cycles()


RULES = _rules()


def test_rules_name_real_modules():
    assert len(RULES) >= 10
    for who, banned in RULES:
        assert who in MODULES, f"docs/architecture.md rules: no module {who}"
        for b in banned:
            if b.startswith("joinjax"):
                assert any(_covers(b, m) for m in MODULES), f"docs/architecture.md rules: no module {b}"


@pytest.mark.parametrize("who,banned", RULES, ids=[r[0] for r in RULES])
def test_layering_rule(who, banned):
    broken = []
    for name in MODULES:
        if not _covers(who, name):
            continue
        for target, line in GRAPH[name].items():
            if any(_covers(b, target) for b in banned) and not _covers(who, target):
                broken.append(f"{MODULES[name].relative_to(ROOT)}:{line} imports {target}")
    assert not broken, f"{who} must not import {', '.join(banned)} (docs/architecture.md):\n" + "\n".join(broken)


def test_modules_stay_small():
    """No module of joinjax/ over ~500 lines but the ones that are one idea (issue 14)."""
    one_idea = {
        "joinjax.grasp": "Phase 3 (the lead's; to be split with its issue)",
        "joinjax.scene.schema": "the scene YAML schema: one pydantic model tree and its validators (loading: scene.loading)",
        "joinjax.hardware.stretch": "the Stretch adapter: one class over stretch_body",
    }
    big = {n: len(p.read_text().splitlines()) for n, p in MODULES.items() if len(p.read_text().splitlines()) > 520}
    assert set(big) <= set(one_idea), {n: big[n] for n in set(big) - set(one_idea)}
