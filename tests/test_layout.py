"""The package's shape: a check id lives in its analyzer module only, and readkit/ has no import cycle.

Both are read from the source with ast and plain text, so a new module is covered without a list.
"""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

from readkit.analyzers import ITEM_MODULES, MODULES, all_analyzers, item_analyzers

from assets import ROOT

PACKAGES = ("readkit", "reference_shading")
SOURCE_SUFFIXES = {".py", ".j2", ".json", ".c", ".html", ".css"}


def package_files():
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*")):
            if p.is_file() and p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts:
                yield p


def test_a_check_id_is_named_only_by_its_own_analyzer_module():
    modules = MODULES + ITEM_MODULES             # the roster's checks and the items audit's
    owner = {a.id: Path(importlib.import_module(m).__file__).resolve()
             for m, a in zip(modules, [*all_analyzers().values(), *item_analyzers().values()])}
    assert len(owner) == len(modules) >= 11
    files = list(package_files())
    assert len(files) > 40
    registry = Path(importlib.import_module("readkit.analyzers").__file__).resolve()

    def text(p):        # the registration lines name the modules, which may be named like their ids
        t = p.read_text(encoding="utf-8")
        return _without(t, modules) if p.resolve() == registry else t

    stray = [(cid, p.relative_to(ROOT).as_posix()) for p in files for cid, home in owner.items()
             if p.resolve() != home and cid in text(p)]
    assert stray == []


def _without(text: str, names) -> str:
    for n in names:
        text = text.replace(f'"{n}"', '""')
    return text


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def import_graph(package: str) -> dict[str, set[str]]:
    """module -> the modules of `package` it imports (at any depth in the file, relative or absolute)."""
    files = {_module_name(p): p for p in sorted((ROOT / package).rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_pkg = path.name == "__init__.py"
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = name.split(".") if is_pkg else name.split(".")[:-1]
                    anchor = anchor[:len(anchor) - node.level + 1]
                    base = ".".join(anchor + ([node.module] if node.module else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            for t in (t for t in targets if t in files and t != name):
                deps.add(t)
                # importing a.b.c runs a/__init__ and a/b/__init__ first, unless `name` is inside them
                parents = t.split(".")
                for i in range(1, len(parents)):
                    p = ".".join(parents[:i])
                    if p in files and not (name == p or name.startswith(p + ".")):
                        deps.add(p)
        graph[name] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None (depth-first search, white/grey/black)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph[n]):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                found = visit(d)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_find_cycle_known_answers():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_no_import_cycle_in_readkit():
    graph = import_graph("readkit")
    assert len(graph) > 25 and "readkit.audit.run" in graph["readkit.audit"]
    assert "readkit.audit.accuracy" in graph["readkit.audit.run"]
    assert find_cycle(graph) is None


def test_bench_does_not_depend_on_the_pytest_helpers():
    graph = import_graph("readkit")
    reach, todo = set(), ["readkit.audit.bench"]
    while todo:
        for d in graph[todo.pop()] - reach:
            reach.add(d)
            todo.append(d)
    assert "readkit.inputs.roster" in reach and "readkit.testing" not in reach
