"""The package's structure as the architecture page states it: no import circle among its modules (imports
inside functions included, ``TYPE_CHECKING`` ones not), no module above 600 lines, and no module importing an
underscored name of another module of the package (public seams)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("structures", "fmu", "masmpc", "scenarios")
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _imports(name: str, path: Path):
    """``(target module, imported names)`` of every import of ``name`` outside ``if TYPE_CHECKING:`` blocks."""
    is_pkg = path.name == "__init__.py"
    out: list[tuple[str, tuple[str, ...]]] = []

    class Visitor(ast.NodeVisitor):
        def visit_If(self, node):
            if "TYPE_CHECKING" in ast.unparse(node.test):
                for child in node.orelse:
                    self.visit(child)
                return
            self.generic_visit(node)

        def visit_Import(self, node):
            out.extend((a.name, ()) for a in node.names)

        def visit_ImportFrom(self, node):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            out.append((target, tuple(a.name for a in node.names)))

    Visitor().visit(ast.parse(path.read_text()))
    return out


def _graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for m, path in modules.items():
        for target, names in _imports(m, path):
            subs = {f"{target}.{n}" for n in names} & modules.keys()
            if subs:
                graph[m] |= subs  # `from pkg import module`
            elif target in modules:
                graph[m].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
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
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_scan_sees_every_package():
    assert {m.split(".")[0] for m in MODULES} == set(PACKAGES)
    assert len(MODULES) > 100  # the scan read the tree, not an empty folder


def test_no_import_circle_among_the_modules():
    assert _cycles(_graph(MODULES)) == []


def test_the_circle_check_finds_a_circle(tmp_path):
    # control: a circle made only of function-level imports is found (what scenarios.training and
    # scenarios.controllers.predictive had before the quality gate became its own module)
    (tmp_path / "a.py").write_text("def f():\n    from .b import g\n")
    (tmp_path / "b.py").write_text("from .a import f\n")
    (tmp_path / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import f\n")
    mods = {f"pkg.{n}": tmp_path / f"{n}.py" for n in "abc"}
    assert _cycles(_graph(mods)) == [["pkg.a", "pkg.b"]]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_length(module):
    n = len(MODULES[module].read_text().splitlines())
    assert n <= MAX_LINES, f"{module}: {n} lines; split it along its jobs or give the reason in docs/architecture.md"


def test_no_private_name_is_imported_from_another_module():
    offenders = []
    for m, path in MODULES.items():
        for target, names in _imports(m, path):
            if target.split(".")[0] not in PACKAGES or target == m:
                continue
            offenders += [f"{m} imports {target}.{n}" for n in names if n.startswith("_") and not (n.startswith("__") and n.endswith("__"))]
    assert offenders == []
