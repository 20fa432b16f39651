"""The Python package's dependency structure: no import cycles, no private names across modules.

The graph is built from the source (every ``import``/``from ... import``, also those inside
functions, since they are dependencies too), so that a cycle hidden behind a late import fails
here as well. Edges go from a module to the modules it names; the implicit import of a parent
package is not an edge (every module would otherwise depend on ``dcmpc/__init__``), and neither
is an import under ``if TYPE_CHECKING:`` (annotations only, never executed: the figures name the
``Result`` type they draw, while ``Result.save`` calls the figures).
"""
from __future__ import annotations

import ast
import importlib.machinery
from pathlib import Path

import pytest

import dcmpc

PACKAGE = Path(dcmpc.__file__).parent
#: the compiled extension: the package's private core, used by its modules by design
ALLOWED_PRIVATE_MODULES = {"dcmpc._core"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict:
    """Module name -> source file (None for compiled extensions, which import nothing of ours)."""
    mods = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        for p in PACKAGE.rglob(f"*{suffix}"):
            mods[_module_name(p.with_name(p.name[: -len(suffix)] + ".py"))] = None
    return mods


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    base = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, *([target] if target else [])])


def _is_type_checking_block(node) -> bool:
    if not isinstance(node, ast.If):
        return False
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(module: str, path: Path, modules: dict):
    """(imported module, imported names, lineno) for every import in the module's source."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    typing_only = {id(n) for block in ast.walk(tree) if _is_type_checking_block(block)
                   for stmt in block.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], node.lineno, a.asname or a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, is_package, node.level, node.module) if node.level else node.module
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in modules:  # "from . import config": the submodule itself
                    yield sub, [], node.lineno, a.asname or a.name
                else:
                    yield target, [a.name], node.lineno, None


def _graph():
    modules = _modules()
    graph = {m: set() for m in modules}
    private = []
    for m, path in modules.items():
        if path is None:
            continue
        aliases = {}
        for target, names, line, alias in _imports(m, path, modules):
            if target not in modules or target == m:
                continue
            graph[m].add(target)
            if alias:
                aliases[alias] = target
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in ALLOWED_PRIVATE_MODULES:
                    private.append(f"{m}:{line} imports {target}.{n}")
        # attribute access to a private name of an imported module: alias._name
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")
                    and f"{aliases[node.value.id]}.{node.attr}" not in ALLOWED_PRIVATE_MODULES):
                private.append(f"{m}:{node.lineno} uses {aliases[node.value.id]}.{node.attr}")
    return graph, private


def _cycles(graph: dict) -> list:
    """Every strongly connected component with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_checker_sees_the_package():
    graph, _ = _graph()
    assert {"dcmpc.scenario", "dcmpc.cli.main", "dcmpc.controllers.registry"} <= set(graph)
    assert any(graph.values()), "no import edge found: the checker would pass vacuously"


def test_the_cycle_finder_finds_a_planted_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    graph, _ = _graph()
    cycles = _cycles(graph)
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_no_module_uses_a_private_name_of_another():
    _, private = _graph()
    assert not private, "\n".join(private)
