"""svgkit stands alone: no torch, no click; every CLI command answers --help; its modules
import each other without loops, in layers: the SVG core (svgkit/*.py) -> svgkit.scenes ->
svgkit.datasets."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner


def test_svgkit_imports_and_works_without_torch():
    code = ("import sys; sys.modules['torch'] = None; sys.modules['click'] = None\n"
            "import svgkit, svgkit.files, svgkit.render, svgkit.write\n"
            "d = svgkit.load('<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 1 1\"><rect width=\"1\" height=\"1\"/></svg>')\n"
            "d.to_tensors(); print(len(d.paths))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"


def _commands(group, prefix=()):
    import click

    for name, cmd in group.commands.items():
        yield prefix + (name,)
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))


@pytest.mark.parametrize("tool", ["svgkit", "svgnet"])
def test_every_command_has_help(tool):
    import importlib

    main = importlib.import_module(f"cli.{tool}").main
    runner = CliRunner()
    assert runner.invoke(main, ["--help"]).exit_code == 0
    for path in _commands(main):
        result = runner.invoke(main, [*path, "--help"])
        assert result.exit_code == 0, (path, result.output)


# -- the module graph ---------------------------------------------------------------------------

SVGKIT = Path(__file__).resolve().parent.parent / "svgkit"
#: Compiled modules (setup.py's ext_modules): leaves of the graph, with no .py file.
EXTENSIONS = {"svgkit._core"}
#: Loops that exist today, to be removed, not added to: each entry is one import (importer,
#: imported) that closes a loop, in a file that another change owns. The test below fails
#: once an entry no longer exists, so the list only shrinks. All three import ``load`` or
#: ``loads`` from the package (svgkit/__init__.py), which imports the importer: the cure is
#: the two functions in a module below ingest, render and scenes (svgkit/__init__.py re-exporting
#: them) and the three imports taking them from there.
KNOWN_LOOPS: set[tuple[str, str]] = set()  # none left: keep it that way


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SVGKIT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, name: str, modules: set[str]) -> list[tuple[str, bool]]:
    """What ``path`` imports anywhere (at the top, in functions, in try blocks), as (module,
    at module level) pairs, relative imports resolved: ``from . import accel`` in svgkit/x.py
    is ``svgkit.accel``, ``from .drawing import Path`` is ``svgkit.drawing``. Imports under
    ``if TYPE_CHECKING:`` never run and are left out."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, bool]] = []

    def visit(node: ast.AST, top: bool) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child, top)
            return
        if isinstance(node, ast.Import):
            found.extend((alias.name, top) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                found.append((sub if sub in modules else source, top))
        inner = top and not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(ast.parse(path.read_text(encoding="utf-8"), str(path)), True)
    return found


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(SVGKIT.rglob("*.py"))}


def _graph() -> dict[str, set[str]]:
    """svgkit module -> the svgkit modules it imports (svgkit.files.Report -> svgkit.files)."""
    files = _sources()
    modules = set(files) | EXTENSIONS
    graph = {}
    for name, path in files.items():
        deps = set()
        for target, _ in _imports(path, name, modules):
            while target not in modules and "." in target:
                target = target.rpartition(".")[0]
            if target in modules and target != name:
                deps.add(target)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One loop through each strongly connected part of the graph (Tarjan), as module names."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    parts: list[set[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = set()
            while True:
                w = stack.pop()
                part.add(w)
                if w == v:
                    break
            if len(part) > 1:
                parts.append(part)

    for v in sorted(graph):
        if v not in index:
            connect(v)
    loops = []
    for part in parts:  # a shortest path back to the start, inside the part
        start = min(part)
        paths = {start: [start]}
        frontier = [start]
        while frontier and start not in {w for v in frontier for w in graph[v]}:
            nxt = []
            for v in frontier:
                for w in sorted(graph[v] & part):
                    if w not in paths:
                        paths[w] = paths[v] + [w]
                        nxt.append(w)
            frontier = nxt
        end = next(v for v in frontier if start in graph[v])
        loops.append(paths[end] + [start])
    return loops


def test_import_graph_reads_function_level_imports():
    graph = _graph()
    assert "svgkit._core" in graph["svgkit.accel"]                 # from . import _core, in a function
    assert {"svgkit.drawing", "svgkit.tensors"} <= graph["svgkit"]
    assert "svgkit.scenes.scene" in graph["svgkit.datasets.convert"]  # from ..scenes.scene import ...
    assert "svgkit._core" in (Path(__file__).resolve().parent.parent / "setup.py").read_text()


def test_svgkit_has_no_import_loops():
    graph = _graph()
    for importer, imported in KNOWN_LOOPS:
        assert imported in graph[importer], (f"{importer} no longer imports {imported}: "
                                             "remove it from KNOWN_LOOPS")
        graph[importer] = graph[importer] - {imported}
    loops = [" -> ".join(loop) for loop in _cycles(graph)]
    assert not loops, "import loops inside svgkit:\n" + "\n".join(loops)


def test_drawing_imports_neither_tensors_nor_write():
    # The data model is below its conversions; svgkit/__init__.py binds Drawing.to_tensors/to_svg.
    assert not _graph()["svgkit.drawing"] & {"svgkit.tensors", "svgkit.write", "svgkit"}


@pytest.mark.parametrize("layer, forbidden", [
    ("core", ("svgkit.scenes", "svgkit.datasets")),   # svgkit/*.py: the SVG library
    ("svgkit.scenes", ("svgkit.datasets",)),
])
def test_layers_import_downwards(layer, forbidden):
    wrong = []
    for name, deps in _graph().items():
        inside = (name.count(".") <= 1 and not name.startswith(("svgkit.scenes", "svgkit.datasets"))
                  if layer == "core" else name == layer or name.startswith(layer + "."))
        if inside:
            wrong += [f"{name} imports {d}" for d in sorted(deps)
                      if any(d == f or d.startswith(f + ".") for f in forbidden)]
    assert not wrong, "\n".join(wrong)


#: Where each dependency outside the base install, or outside svgkit, may be imported. Each is
#: imported inside the functions that need it (never at module level), so every svgkit module
#: imports without it and only the call that needs it fails, naming its extra.
OPTIONAL = {
    "cairosvg": {"svgkit.render"},                                          # base, but slow to import
    "pyarrow": {"svgkit.datasets.argoverse1", "svgkit.datasets.argoverse2"},  # the datasets extra
    "fontTools": {"svgkit.datasets.fonts", "svgkit.datasets.decorate"},      # the fonts extra
    "sumo": {"svgkit.datasets.sumo"}, "sumolib": {"svgkit.datasets.sumo"},   # the sumo extra
    "torch": set(), "svgnet": set(), "click": set(), "cli": set(),          # never in svgkit
}


def test_optional_dependencies_stay_where_they_belong():
    files = _sources()
    wrong = []
    for name, path in files.items():
        for target, top in _imports(path, name, set(files) | EXTENSIONS):
            root = target.split(".")[0]
            if root not in OPTIONAL:
                continue
            if not any(name == m or name.startswith(m + ".") for m in OPTIONAL[root]):  # a module or a package
                wrong.append(f"{name} imports {target}")
            elif top:
                wrong.append(f"{name} imports {target} at module level")
    assert not wrong, "\n".join(wrong)
