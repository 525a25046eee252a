"""How fast `svgkit convert argoverse` runs, and how much memory it holds.

Measures, on the real Argoverse 1 sequences in ../shared/data/argoverse1 with the full
city centerline maps (PIT 4,952 lanes, MIA 12,574), or on any dataset given with --src:

- scenes/s with 1 worker and with all cores (each in a fresh output folder);
- peak resident memory of the parent and of the workers, for two dataset sizes, to show
  it does not grow with the number of scenes;
- the spatial index: time per 150 m map query against a vectorized scan of the whole map.

The 48 real sequences are copied --copies times (distinct names) so the run is long
enough to time. Run:

    .venv/bin/python benchmarks/convert_speed.py [--copies 50] [--src DIR --maps DIR]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
AV1 = REPO.parent / "shared" / "data" / "argoverse1"


def make_copies(copies: int, dest: Path) -> Path:
    data = dest / "data"
    data.mkdir(parents=True)
    files = sorted(AV1.rglob("*.csv"))
    for k in range(copies):
        for f in files:
            shutil.copyfile(f, data / f"{f.stem}_{k}.csv")
    return dest


def timed_run(src: Path, maps: Path, workers: int) -> tuple[float, int, int, int]:
    """Run the CLI in a child process: (seconds, scenes converted, parent peak KiB, children peak KiB)."""
    out = Path(tempfile.mkdtemp(prefix="svgkit-bench-out-"))
    code = (
        "import resource, sys, time\n"
        "from svgkit.datasets.convert import run\n"
        "t = time.perf_counter()\n"
        f"r = run({str(src)!r}, {str(out)!r}, maps={str(maps)!r}, workers={workers})\n"
        "dt = time.perf_counter() - t\n"
        "print(dt, len(r.done), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,"
        " resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    shutil.rmtree(out)
    dt, n, rss, child = res.stdout.split()
    return float(dt), int(n), int(rss), int(child)


def index_timing(maps: Path) -> None:
    import numpy as np

    from svgkit.datasets.argoverse1 import find_maps, load_city_map

    for city, path in sorted(find_maps(maps).items()):
        m = load_city_map(path)
        pts = np.concatenate([lane.xy for lane in m.lanes])
        rng = np.random.default_rng(0)
        qs = pts[rng.integers(0, len(pts), 500)]
        t = time.perf_counter()
        for q in qs:
            m.index.query(q, 150.0)
        q_us = (time.perf_counter() - t) / len(qs) * 1e6
        a = np.concatenate([lane.xy[:-1] for lane in m.lanes])
        b = np.concatenate([lane.xy[1:] for lane in m.lanes])
        t = time.perf_counter()
        for q in qs[:100]:
            ab = b - a
            tt = np.clip(((q - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
            ((a + tt[:, None] * ab - q) ** 2).sum(1) <= 150.0 ** 2
        scan_us = (time.perf_counter() - t) / 100 * 1e6
        print(f"  {city}: {len(m.lanes):,} lanes, {len(a):,} segments: index query {q_us:,.0f} us, "
              f"vectorized full scan {scan_us:,.0f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=50, help="copies of the 48 real sequences (default 50: 2,400 scenes)")
    ap.add_argument("--src", type=Path, default=None, help="convert this dataset instead of copies of the real one")
    ap.add_argument("--maps", type=Path, default=AV1 / "derived_city_centerlines")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    print("spatial index (150 m queries at random lane points):")
    index_timing(args.maps)
    tmp = Path(tempfile.mkdtemp(prefix="svgkit-bench-src-"))
    try:
        sizes = [None] if args.src else [max(1, args.copies // 5), args.copies]
        for copies in sizes:
            src = args.src or make_copies(copies, tmp / f"c{copies}")
            for workers in sorted({1, args.workers}):
                dt, n, rss, child = timed_run(src, args.maps, workers)
                print(f"{n:7,} scenes, {workers} worker(s): {dt:7.2f} s, {n / dt:7.0f} scenes/s "
                      f"({n / dt / workers:5.0f} per worker); peak RSS parent {rss / 1024:5.0f} MiB, "
                      f"largest worker {child / 1024:5.0f} MiB")
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
