"""Shared helpers for the benchmarks: find the icon corpora and pick a reproducible sample.

The corpora and their pinned versions are defined once, in
``scripts/fetch_corpora.py``; this module imports that script by path (``scripts/``
is not a package) and re-exports what the benchmarks need.
"""

from __future__ import annotations

import importlib.util
import random
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

REPO_ROOT = Path(__file__).resolve().parent.parent
_FETCH_SCRIPT = REPO_ROOT / "scripts" / "fetch_corpora.py"


def _load_fetch_module() -> ModuleType:
    name = "fetch_corpora"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, _FETCH_SCRIPT)
    if spec is None or spec.loader is None:  # pragma: no cover - only if the file vanished
        raise ImportError(f"cannot load {_FETCH_SCRIPT}")
    module = importlib.util.module_from_spec(spec)
    # Registered before exec so the dataclasses in it can resolve their module.
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


fetch_corpora = _load_fetch_module()

DEFAULT_DEST: Path = fetch_corpora.DEFAULT_DEST
PINNED: dict[str, str] = fetch_corpora.PINNED
CorpusError: type[Exception] = fetch_corpora.CorpusError
icon_sets = fetch_corpora.icon_sets
install = fetch_corpora.install
is_installed = fetch_corpora.is_installed


@dataclass(frozen=True)
class Icon:
    """One corpus file, read into memory."""

    set: str
    path: Path
    data: bytes


def balanced_sample(sets: dict[str, list[Path]], limit: int, seed: int = 0) -> list[tuple[str, Path]]:
    """Pick ``limit`` files spread as evenly as possible over the sets, reproducibly.

    Each set gets an equal share; a set smaller than its share gives all its files
    and the rest of its share goes to the others (so feather's 287 icons do not cap
    the sample). Within a set the files are a seeded random sample, and the result
    is shuffled with the same seed so no library sees one set's files in a block.
    ``limit <= 0`` or a limit above the corpus size takes every file.
    """
    rng = random.Random(seed)
    total = sum(len(files) for files in sets.values())
    if limit <= 0 or limit >= total:
        quotas = {name: len(files) for name, files in sets.items()}
    else:
        quotas = dict.fromkeys(sets, 0)
        remaining = limit
        open_sets = sorted(sets, key=lambda n: len(sets[n]))  # smallest first
        while remaining and open_sets:
            share, extra = divmod(remaining, len(open_sets))
            still_open = []
            for i, name in enumerate(open_sets):
                want = share + (1 if i < extra else 0)
                room = len(sets[name]) - quotas[name]
                take = min(want, room)
                quotas[name] += take
                remaining -= take
                if room > take:
                    still_open.append(name)
            open_sets = still_open
    chosen: list[tuple[str, Path]] = []
    for name in sorted(sets):  # fixed order, so the RNG stream is reproducible
        files = sorted(sets[name])
        chosen.extend((name, path) for path in rng.sample(files, quotas[name]))
    rng.shuffle(chosen)
    return chosen


def read_icons(chosen: list[tuple[str, Path]]) -> list[Icon]:
    """Read the chosen files into memory (so timing excludes disk I/O)."""
    return [Icon(name, path, path.read_bytes()) for name, path in chosen]


def glyph_sample(folder: str, n: int, raster: int, cache_dir: str | None):
    """A :class:`svgnet.glyphs.data.Glyphs` of about ``n`` glyphs of ``folder`` (svgkit fonts'
    output), every few fonts' glyphs so that the sample spreads over the corpus; ``raster``
    pixels (0: no raster), the tensor cache in ``cache_dir`` (None: beside the glyphs)."""
    from svgnet.config import SvgConfig
    from svgnet.glyphs.data import CLASS_SETS, load_glyphs

    dc = SvgConfig(fit="viewbox", raster=raster, canonical=True)
    # Hidden folders are not fonts: the tensor cache lives beside the glyphs by default.
    faces = sorted(p for p in Path(folder).iterdir() if p.is_dir() and not p.name.startswith(".")) or [Path(folder)]
    step = max(1, len(faces) // max(1, n // 62))
    return load_glyphs([str(f) for f in faces[::step]], dc, CLASS_SETS["all"], cache_dir)


def all_icons(fetch: bool = True) -> list[tuple[str, bytes]] | str:
    """Every file of the pinned icon sets as (name, bytes), installing them unless ``fetch``
    is False; or a note saying why there are none (the agreement scripts' corpus)."""
    if not is_installed(DEFAULT_DEST):
        if not fetch:
            return "not installed (run scripts/fetch_corpora.py)"
        install(DEFAULT_DEST, quiet=True)
    files = sorted(p for paths in icon_sets(DEFAULT_DEST).values() for p in paths)
    return [(str(p), p.read_bytes()) for p in files]


def resvg_cases() -> list[tuple[str, bytes]] | str:
    """resvg's test SVGs in ``../shared/data/resvg-tests`` as (name, bytes), or a note."""
    base = REPO_ROOT.parent / "shared" / "data" / "resvg-tests"
    if not base.is_dir():
        return f"{base} not present"
    return [(str(p), p.read_bytes()) for p in sorted(base.rglob("*.svg"))]
