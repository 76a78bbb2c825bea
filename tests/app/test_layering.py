"""The import structure of the packages, read from the source with ``ast`` (nothing imported).

- no import cycles among the modules of ``app/``, ``diagnostics/`` and ``simulator/`` (imports
  inside functions count: they close a cycle as surely as top-level ones);
- layers one way: ``simulator`` imports neither ``diagnostics`` nor ``app``, ``diagnostics``
  does not import ``app``;
- ``app/`` reaches ``diagnostics``/``simulator`` only through the adapter modules and the CLI's
  numerics commands (``app/cli/commands/``); ``simulator.errors``, the project's exception
  family that every layer raises and the API maps to status codes, may be imported anywhere;
- ``app/crud`` (storage) does not import ``app/services``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("app", "diagnostics", "simulator")
# the app's typed seam to the numerics: the service adapter, the reference library's store
# (diagnostics.library objects to rows and back) and an asset's model (simulator.params)
ADAPTER = {"app.services.analysis", "app.services.library_store", "app.core.asset_model"}
SHARED = {"simulator.errors"}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts.pop()
            if "migrations" in parts:  # Alembic scripts, loaded by file path
                continue
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> Iterator[tuple[str, int]]:
    """The project modules ``name`` imports, with line numbers (``from pkg import mod`` names
    the module ``pkg.mod`` when that is a module)."""
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                yield (sub if sub in MODULES else mod), node.lineno


def _graph() -> dict[str, dict[str, int]]:
    g: dict[str, dict[str, int]] = {}
    for name, path in MODULES.items():
        g[name] = {}
        for mod, line in _imports(name, path):
            # the deepest project module the import names (``import a.b.c`` -> a.b.c)
            parts = mod.split(".")
            while parts and ".".join(parts) not in MODULES:
                parts.pop()
            target = ".".join(parts)
            if target and target != name and parts[0] in PACKAGES:
                g[name].setdefault(target, line)
    return g


GRAPH = _graph()


def _cycles(g: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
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

    for v in g:
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_known_imports() -> None:
    # guards the parser itself: a graph that saw nothing would pass every check below
    assert "app.db.session" in GRAPH["app.crud.jobs"] or "app.db.models" in GRAPH["app.crud.jobs"]
    assert "simulator.params" in GRAPH["diagnostics.library"]
    assert len(MODULES) > 60


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycles(package: str) -> None:
    assert [c for c in _cycles(GRAPH) if c[0].split(".")[0] == package] == []


def test_layers_point_one_way() -> None:
    bad = [f"{m} imports {t} (line {ln})" for m, deps in GRAPH.items() for t, ln in deps.items()
           if (m.startswith("simulator") and not t.startswith("simulator"))
           or (m.startswith("diagnostics") and t.startswith("app"))]
    assert bad == []


def test_app_reaches_the_numerics_only_through_the_adapter() -> None:
    bad = [f"{m} imports {t} (line {ln})" for m, deps in GRAPH.items() if m.startswith("app.")
           and m not in ADAPTER and not m.startswith("app.cli.commands.")
           for t, ln in deps.items()
           if t.split(".")[0] in ("diagnostics", "simulator") and t not in SHARED]
    assert bad == []


def test_storage_does_not_import_services() -> None:
    bad = [f"{m} imports {t} (line {ln})" for m, deps in GRAPH.items()
           if m.startswith("app.crud") for t, ln in deps.items()
           if t.startswith("app.services")]
    assert bad == []


OPTIONAL = {"distributed"}  # optional heavy dependencies, imported only where used
# the CLI's numerics commands load the numerics when they run: importing them takes seconds,
# which every other command (and `gearwatch --help`) would pay at start
DEFERRED_IN_CLI = ("app.services", "diagnostics", "simulator")


def _reason(lines: list[str], lineno: int) -> bool:
    """A comment on the import's line, or on the line above its block of imports."""
    i = lineno - 1
    if "#" in lines[i]:
        return True
    while i > 0 and lines[i - 1].lstrip().startswith(("from ", "import ")):
        i -= 1
    return lines[i - 1].lstrip().startswith("#")


def test_app_imports_at_module_top() -> None:
    """In-function imports in app/ only for optional heavy dependencies (and, in the CLI's
    commands, the numerics), each with its reason in a comment."""
    bad = []
    for name, path in MODULES.items():
        if not name.startswith("app."):
            continue
        lines = path.read_text().splitlines()
        allowed = tuple(OPTIONAL) + (DEFERRED_IN_CLI if name.startswith("app.cli.commands.")
                                     else ())
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for sub in ast.walk(node):
                if isinstance(sub, ast.Import | ast.ImportFrom):
                    mod = (sub.module if isinstance(sub, ast.ImportFrom)
                           else sub.names[0].name) or ""
                    if not any(mod == a or mod.startswith(a + ".") for a in allowed) \
                            or not _reason(lines, sub.lineno):
                        bad.append(f"{name} line {sub.lineno}: {mod}")
    assert bad == []

