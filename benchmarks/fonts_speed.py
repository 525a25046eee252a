"""How fast `svgkit fonts` extracts (and decorates) faces with 1 worker and with more.

The same font files are extracted into a fresh folder per run (so every glyph file is written),
for each ``--workers`` count, rounds interleaved so a busy machine slows all alike, and the
written trees are compared byte for byte with the single process's (they must be equal).
Figures are faces per second (the decorated faces counted) and glyph files per second, best
and median of ``--repeat`` rounds::

    python scripts/fetch_fonts.py                 # Debian font packages -> .cache/fonts (README)
    .venv/bin/python benchmarks/fonts_speed.py .cache/fonts --files 40 --workers 1 2 [--decorate outline,inline,shadow]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from svgkit.datasets.fonts import extract_fonts, find_fonts  # noqa: E402


def tree_digest(out: Path) -> str:
    """One digest of every glyph file's relative path and bytes."""
    h = hashlib.sha256()
    for f in sorted(out.rglob("*.svg")):
        h.update(str(f.relative_to(out)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("fonts", nargs="+", help="font files or folders (svgkit fonts FONT...)")
    ap.add_argument("--files", type=int, default=40, help="font files timed, drawn with seed 0")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    ap.add_argument("--decorate", default="", help="decorations, as svgkit fonts --decorate takes them")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()

    files = find_fonts(args.fonts)
    random.Random(0).shuffle(files)
    files = sorted(files[:args.files])
    decorate = tuple(k for k in args.decorate.split(",") if k)
    times: dict[int, list[float]] = {w: [] for w in args.workers}
    digests: dict[int, set[str]] = {w: set() for w in args.workers}
    counts = None
    for _ in range(args.repeat):
        for w in args.workers:
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                report = extract_fonts(files, Path(tmp) / "out", decorate=decorate, workers=w)
                times[w].append(time.perf_counter() - t)
                digests[w].add(tree_digest(Path(tmp) / "out"))
                counts = (len(report.done), report.glyphs_written)
    faces, glyphs = counts
    print(f"{len(files)} font files of {', '.join(args.fonts)}; decorate: {', '.join(decorate) or 'none'}; "
          f"{faces} faces, {glyphs:,} glyph files; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"{'workers':>8} {'seconds':>18} {'faces/s':>10} {'glyphs/s':>10}  same files as 1 worker")
    print(f"{'':>8} {'best':>8} {'median':>9}")
    base = digests[args.workers[0]]
    for w, ts in times.items():
        best = min(ts)
        same = "yes" if digests[w] == base and len(base) == 1 else "NO"
        print(f"{w:>8} {best:>8.2f} {statistics.median(ts):>9.2f} {faces / best:>10.1f} {glyphs / best:>10,.0f}  {same}")


if __name__ == "__main__":
    main()
