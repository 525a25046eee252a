#!/usr/bin/env python3
"""svgkit's compiled core against its pure-Python reference, over whole corpora.

For every file: ``svgkit.load(data)`` and ``to_tensors`` once with the compiled core and
once inside ``svgkit.accel.reference()``, then a comparison of everything the contract
(svgkit/accel.py) covers: the same paths with the same tags, ids, classes, data, styles
and warnings, the same subpaths (kinds, closed flags) and points within 1e-9 of the
drawing's size; tensors with identical commands, masks, indices and dropped counts, args
within the same bound. The tensors are taken at (64, 128) and at (4, 8), which splits
nearly every path into continuation rows.

Corpora (each skipped with a note when absent):

* ``icons``: the pinned npm icon sets (``scripts/fetch_corpora.py``; installed on first use
  unless ``--no-fetch``), every file;
* ``resvg``: resvg's ``shapes/`` and ``structure/`` cases (``../shared/data/resvg-tests``);
* ``glyphs``: 0-9a-zA-Z of every font under ``--fonts`` (default: the system's
  ``/usr/share/fonts`` and ``.cache/fonts``) through ``svgkit.datasets.fonts.extract_fonts``;
* ``scenes``: the real Argoverse 1 fixture sequences converted by ``svgkit.datasets.convert.run``;
* ``--corpus DIR``: any folder of ``*.svg`` files, as one more corpus.

Files that the reference itself refuses must be refused by the core with the same
exception type and message. Prints one line per corpus and the first differences; exit
status 1 when any file differs.

    .venv/bin/python benchmarks/core_agreement.py
    .venv/bin/python benchmarks/core_agreement.py --only icons --limit 2000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import svgkit  # noqa: E402
from svgkit import accel  # noqa: E402

SHAPES = ((64, 128), (4, 8))


def _load(data: bytes, name: str):
    try:
        d = svgkit.loads(data, name)
        return d, [d.to_tensors(P, S) for P, S in SHAPES]
    except svgkit.SvgkitError as e:
        return e, None


def compare(data: bytes, name: str) -> str | None:
    """None when both implementations agree on ``data``; else what differs first."""
    fast, ft = _load(data, name)
    with accel.reference():
        ref, rt = _load(data, name)
    if isinstance(ref, Exception) or isinstance(fast, Exception):
        if type(ref) is not type(fast) or str(ref) != str(fast):
            return f"outcome: core {type(fast).__name__} vs reference {type(ref).__name__}: {ref}"
        return None
    bb = ref.bbox()
    tol = 1e-9 * max(1.0, *(abs(v) for v in bb)) if bb else 1e-9
    if len(fast.paths) != len(ref.paths):
        return f"{len(fast.paths)} paths vs {len(ref.paths)}"
    if [str(w) for w in fast.warnings] != [str(w) for w in ref.warnings]:
        return "warnings differ"
    for i, (p, q) in enumerate(zip(fast.paths, ref.paths)):
        if (p.tag, p.id, p.classes, p.data, p.style, p.clip_path) != (q.tag, q.id, q.classes, q.data, q.style,
                                                                        q.clip_path):
            return f"path {i}: attributes or style differ"
        if [(len(a), a.closed) for a in p.subpaths] != [(len(b), b.closed) for b in q.subpaths]:
            return f"path {i}: subpaths differ"
        for a, b in zip(p.subpaths, q.subpaths):
            if not np.array_equal(a.kinds, b.kinds):
                return f"path {i}: segment kinds differ"
            if a.points.shape != b.points.shape or not np.allclose(a.points, b.points, rtol=0, atol=tol):
                return f"path {i}: points differ by {np.abs(a.points - b.points).max():.3g}"
    for (P, S), t1, t2 in zip(SHAPES, ft, rt):
        for k, v in t1.as_dict().items():
            w = t2.as_dict()[k]
            same = (np.allclose(v, w, rtol=0, atol=max(tol, 1e-6 * np.abs(w).max(initial=0)))
                    if k == "args" else np.array_equal(v, w))
            if not same or np.asarray(v).dtype != np.asarray(w).dtype:
                return f"tensors ({P}, {S}): {k} differs"
    return None


# --- corpora ---------------------------------------------------------------------------


def icons(args) -> list[tuple[str, bytes]] | str:
    import _corpus

    return _corpus.all_icons(fetch=not args.no_fetch)


def resvg(args) -> list[tuple[str, bytes]] | str:
    import _corpus

    return _corpus.resvg_cases()


def glyphs(args) -> list[tuple[str, bytes]] | str:
    from svgkit.datasets.fonts import extract_fonts

    roots = [Path(f) for f in args.fonts if Path(f).exists()]
    if not roots:
        return "no font folder present"
    out = Path(tempfile.mkdtemp(prefix="svgkit-glyphs-"))
    extract_fonts(roots, out)
    return [(str(p), p.read_bytes()) for p in sorted(out.rglob("*.svg"))]


def scenes(args) -> list[tuple[str, bytes]] | str:
    from svgkit.datasets import convert

    av1 = ROOT / "tests" / "fixtures" / "argoverse1"
    if not av1.is_dir():
        return f"{av1} not present"
    out = Path(tempfile.mkdtemp(prefix="svgkit-scenes-"))
    maps = av1 / "derived_city_centerlines"
    for folder in sorted(p for p in av1.rglob("*") if p.is_dir() and any(p.glob("*.csv"))):
        convert.run(folder, out / folder.name, maps=maps)
    return [(str(p), p.read_bytes()) for p in sorted(out.rglob("*.svg"))]


CORPORA = {"icons": icons, "resvg": resvg, "glyphs": glyphs, "scenes": scenes}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted(CORPORA), default=list(CORPORA))
    ap.add_argument("--corpus", type=Path, action="append", default=[], help="another folder of SVGs")
    ap.add_argument("--fonts", nargs="+", default=["/usr/share/fonts", str(ROOT / ".cache" / "fonts")])
    ap.add_argument("--limit", type=int, default=0, help="at most this many files per corpus (0: all)")
    ap.add_argument("--no-fetch", action="store_true", help="do not install the icon corpora")
    ap.add_argument("--show", type=int, default=5, help="differences listed per corpus")
    args = ap.parse_args()
    if not accel.ACCELERATED:
        print(f"svgkit runs {accel.DESCRIPTION}: nothing to compare", file=sys.stderr)
        return 2
    sources = {name: CORPORA[name] for name in args.only}
    for folder in args.corpus:
        sources[str(folder)] = lambda a, f=folder: [(str(p), p.read_bytes()) for p in sorted(f.rglob("*.svg"))]
    total_diff = 0
    print(f"{'corpus':<10} {'files':>7} {'refused':>8} {'differ':>7} {'seconds':>8}")
    for name, get in sources.items():
        files = get(args)
        if isinstance(files, str):
            print(f"{name:<10} skipped: {files}")
            continue
        if args.limit:
            files = files[: args.limit]
        diffs, refused = [], 0
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for fname, data in files:
                why = compare(data, fname)
                if why is not None:
                    diffs.append((fname, why))
                try:
                    svgkit.loads(data, fname)
                except svgkit.SvgkitError:
                    refused += 1
        seconds = time.perf_counter() - start
        total_diff += len(diffs)
        print(f"{name:<10} {len(files):>7} {refused:>8} {len(diffs):>7} {seconds:>8.1f}")
        for fname, why in diffs[: args.show]:
            print(f"    {fname}: {why}")
    print("agree" if total_diff == 0 else f"{total_diff} files differ")
    return 1 if total_diff else 0


if __name__ == "__main__":
    sys.exit(main())
