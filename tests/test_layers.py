"""The import rule (parashock._layers), read from every module's source with ast.

Every import counts, at the top of a module or inside a function: an import of a
higher floor, an import circle between modules, or a private name taken from
another module fails, and the failure names the module, the line and the import.
"""

import ast
from pathlib import Path

import pytest

from parashock._layers import ENTRY_POINTS, LAYERS

SOURCE = Path(__file__).resolve().parents[1] / "src" / "parashock"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(SOURCE.rglob("*.py")):
        parts = list(path.relative_to(SOURCE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path):
    """``(line, imported module, imported name or None)`` of every parashock import."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "parashock":
                    yield node.lineno, alias.name, None
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "parashock":
                continue
            for alias in node.names:
                child = f"{module}.{alias.name}"
                if child in MODULES:  # `from parashock.io import tables`
                    yield node.lineno, child, None
                else:
                    yield node.lineno, module, alias.name


def _floor(module: str) -> int | None:
    if module in ENTRY_POINTS:
        return None
    part = module.split(".")[1]
    for k, (_, parts, _) in enumerate(LAYERS):
        if part in parts:
            return k
    raise AssertionError(f"{module}: in no floor of parashock._layers.LAYERS")


def _target(module: str) -> str:
    """The module an import loads (a name of a package resolves to the package)."""
    while module not in MODULES:
        module = module.rpartition(".")[0]
    return module


EDGES = {
    name: [(line, _target(mod), imported) for line, mod, imported in _imports(name, path)]
    for name, path in MODULES.items()
}


def test_every_module_sits_on_a_floor():
    parts = [p for _, group, _ in LAYERS for p in group]
    assert len(parts) == len(set(parts)), "a part on two floors"
    for name in MODULES:
        _floor(name)  # raises for a module in no floor


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_run_downward(name):
    here = _floor(name)
    wrong = []
    for line, target, imported in EDGES[name]:
        if target in ENTRY_POINTS and not (imported or "").startswith("__"):
            wrong.append(f"{name}:{line} imports the entry point {target}")
            continue
        if here is None or target in ENTRY_POINTS:
            continue
        there = _floor(target)
        if there > here:
            wrong.append(
                f"{name}:{line} ({LAYERS[here][0]}) imports {target} ({LAYERS[there][0]})"
            )
    assert not wrong, "\n".join(wrong)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_private_name_is_imported_from_another_module(name):
    wrong = [
        f"{name}:{line} imports {imported} from {target}"
        for line, target, imported in EDGES[name]
        if imported
        and imported.startswith("_")
        and not imported.startswith("__")
        and target != name
    ]
    assert not wrong, "\n".join(wrong)


def test_the_version_comes_from_the_bottom():
    wrong = [
        f"{name}:{line}"
        for name, edges in EDGES.items()
        for line, target, imported in edges
        if imported == "__version__" and target != "parashock._version"
    ]
    assert not wrong, "__version__ imported from elsewhere than parashock._version: " + (
        ", ".join(wrong)
    )


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


def test_no_import_circle():
    # a package's __init__ re-exports its modules: the edge from a module to its own
    # package (or a package to its children) is not a dependency between rooms
    graph = {
        name: {
            t
            for _, t, _ in EDGES[name]
            if t != name and not name.startswith(t + ".") and not t.startswith(name + ".")
        }
        for name in MODULES
    }
    circles = _circles(graph)
    assert not circles, "import circles: " + "; ".join(" <-> ".join(c) for c in circles)


def test_the_rule_catches_what_it_forbids(tmp_path):
    # the checks above fail on the imports they forbid (a check that cannot fail
    # holds nothing): an upward import, a private name, a circle
    up = tmp_path / "up.py"
    up.write_text(
        "def f():\n    from parashock.validation import validate\n    from .x import _y\n"
    )
    found = list(_imports("parashock.units", up))
    assert (2, "parashock.validation", "validate") in found
    assert _floor("parashock.validation") > _floor("parashock.units")
    assert (3, "parashock.x", "_y") in found
    ring = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _circles(ring) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set()}) == []


def test_the_architecture_page_draws_the_floors():
    # the drawing: one line a floor, top first, its name then its parts
    page = (SOURCE.parents[1] / "docs" / "architecture.rst").read_text()
    drawn = []
    for line in page.splitlines():
        for name, _, _ in LAYERS:
            if line.strip().startswith(name + "  "):
                drawn.append((name, tuple(line.strip()[len(name) :].split())))
    assert drawn == [(name, parts) for name, parts, _ in reversed(LAYERS)]
