"""svgnet (and the svgnet commands) use only svgkit's public API: the names in ``svgkit.__all__``
and ``svgkit.scenes.__all__``. An AST scan of every import and every attribute read on an
imported svgkit module."""

from __future__ import annotations

import ast
from pathlib import Path

import svgkit
import svgkit.scenes

ROOT = Path(__file__).resolve().parents[1]
#: The public modules and their names.
PUBLIC = {"svgkit": set(svgkit.__all__) | {"__version__"}, "svgkit.scenes": set(svgkit.scenes.__all__)}
#: Public subpackages reached as attributes (``svgkit.scenes.read``).
SUBPACKAGES = {("svgkit", "scenes"): "svgkit.scenes"}


def sources() -> list[Path]:
    return sorted((ROOT / "svgnet").rglob("*.py")) + sorted((ROOT / "cli").glob("svgnet*.py"))


def _dotted(node: ast.AST) -> list[str] | None:
    """``a.b.c`` -> ["a", "b", "c"]; None for anything that is not a plain name chain."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def _resolve(module: str, attrs: list[str]) -> str | None:
    """The first private name on the path ``module.attrs...``, or None when it is public."""
    for a in attrs:
        if (module, a) in SUBPACKAGES:
            module = SUBPACKAGES[(module, a)]
            continue
        if module not in PUBLIC or a not in PUBLIC[module]:
            return f"{module}.{a}"
        return None
    return None if module in PUBLIC else module


def private_uses(text: str) -> list[tuple[int, str]]:
    """(line, dotted name) of every use of a non-public svgkit name in Python source ``text``."""
    tree = ast.parse(text)
    bound: dict[str, str] = {}  # local name -> the svgkit module it is
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] != "svgkit":
                    continue
                if a.asname:
                    bound[a.asname] = a.name
                    bad = _resolve("svgkit", a.name.split(".")[1:])
                    if bad:
                        out.append((node.lineno, bad))
                else:
                    bound["svgkit"] = "svgkit"
                    bad = _resolve("svgkit", a.name.split(".")[1:])
                    if bad:
                        out.append((node.lineno, bad))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] == "svgkit":
            for a in node.names:
                path = node.module.split(".")[1:] + [a.name]
                if _resolve("svgkit", path):
                    out.append((node.lineno, f"{node.module}.{a.name}"))
                elif node.module + "." + a.name in PUBLIC:
                    bound[a.asname or a.name] = node.module + "." + a.name
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):  # a.b.c and its a.b: one name each, deduplicated below
            chain = _dotted(node)
            if chain and chain[0] in bound:
                module = bound[chain[0]]
                bad = _resolve(module, chain[1:]) if module in PUBLIC else module
                if bad:
                    out.append((node.lineno, bad))
    return sorted(set(out))


def test_svgnet_uses_only_the_public_api():
    found = {}
    for p in sources():
        for line, name in private_uses(p.read_text()):
            found.setdefault(name, []).append(f"{p.relative_to(ROOT)}:{line}")
    assert not found, f"svgkit names outside svgkit.__all__ / svgkit.scenes.__all__: {found}"


def test_the_scan_catches_private_imports_and_attributes():
    text = "\n".join([
        "import svgkit",
        "import svgkit.scenes",
        "import svgkit.tree as tree",
        "from svgkit.files import write_atomic",
        "from svgkit import load, not_a_public_name",
        "from svgkit.scenes import read, scene",
        "from svgkit import scenes",
        "svgkit.load(x)",
        "svgkit.write_atomic(p, b)",
        "svgkit.scenes.read(p)",
        "svgkit.scenes.scene.TRACK_NUMBERS",
        "svgkit.accel.core.nearest_flat",
        "scenes.Track",
        "scenes.spatial",
        "from . import svgkit_like",
    ])
    got = [name for _, name in private_uses(text)]
    assert got == ["svgkit.tree", "svgkit.files.write_atomic", "svgkit.not_a_public_name", "svgkit.scenes.scene",
                   "svgkit.scenes.scene", "svgkit.accel", "svgkit.scenes.spatial"], got
