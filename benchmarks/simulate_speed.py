"""How long svgkit.datasets.sumo.simulate takes, and what the data looks like.

    .venv/bin/pip install eclipse-sumo          # or: pip install -e '.[sumo]'
    .venv/bin/python benchmarks/simulate_speed.py --scenes 1000 20000 --workers 2 [--network grid]

Each size is simulated into a fresh temporary folder (removed afterwards unless --keep DIR),
so nothing is skipped. Prints wall time, scenes per second, output size and the dataset
statistics from simulation.json (CV FDE at 3 s, share of turns / lane changes...).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from svgkit.datasets.sumo import NETWORKS, simulate


def folder_size(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, nargs="+", default=[1000])
    ap.add_argument("--network", choices=sorted(NETWORKS), default="grid")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--run-scenes", type=int, default=1000)
    ap.add_argument("--keep", type=Path, help="simulate into DIR/<scenes> and keep it")
    args = ap.parse_args()
    print(f"network={args.network} seed={args.seed} workers={args.workers} run_scenes={args.run_scenes} "
          f"cpus={os.cpu_count()}")
    for n in args.scenes:
        tmp = None
        if args.keep:
            out = args.keep / str(n)
        else:
            tmp = tempfile.mkdtemp(prefix="simulate-speed-")
            out = Path(tmp) / "out"
        try:
            t0 = time.perf_counter()
            report = simulate(out, n, args.network, args.seed, workers=args.workers, run_scenes=args.run_scenes)
            dt = time.perf_counter() - t0
            stats = json.loads((out / "simulation.json").read_text())["stats"]
            size = folder_size(out)
            print(f"{n:>7,} scenes: {dt:8.1f} s  {n / dt:7.1f} scenes/s  {size / 1e6:8.1f} MB  "
                  f"{report.summary()}")
            print("         " + ", ".join(f"{k}={v}" for k, v in stats.items() if k != "categories")
                  + f", categories={stats.get('categories')}")
        finally:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
