"""Scenes per second: parsing scene SVGs on the fly vs reading the memory-mapped cache.

The scenes are the real Argoverse 1 sample sequences converted by ``svgkit.datasets.convert.run``,
copied to ``--files`` scene files (default 1,000). Three figures:

- on the fly: ``svgnet.trajectories.scenes.load_sample`` per file (svgkit parses the XML every time), in
  one process, then ``SceneFiles`` (no cache) through a DataLoader with ``--workers``
  processes (what ``svgnet train --no-cache`` does);
- cache build: ``svgnet.cache.build_cache`` with ``--workers`` processes, then the
  up-to-date check of a second build (stats only);
- from the cache: a torch DataLoader over ``CachedSamples`` of ``SCENES`` (batch 64, shuffled,
  ``num_workers=0``), whole epochs, pages warm after the first.

    .venv/bin/python benchmarks/data_speed.py [--files 1000] [--workers N] [--epochs 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from svgkit.datasets import convert  # noqa: E402
from svgnet.cache import CachedSamples, build_cache  # noqa: E402
from svgnet.config import DataConfig  # noqa: E402
from svgnet.engine.loop import collate  # noqa: E402
from svgnet.trajectories.scenes import SCENES, SceneFiles, load_sample  # noqa: E402

AV1 = ROOT.parent / "shared" / "data" / "argoverse1"


def make_scenes(tmp: Path, n: int) -> list[Path]:
    src = tmp / "converted"
    report = convert.run(AV1 / "forecasting_sample" / "data", src, maps=AV1 / "derived_city_centerlines")
    base = sorted(src.glob("*.svg"))
    if not base or report.failed:
        raise SystemExit(f"conversion failed: {report.summary()}")
    out = tmp / "scenes"
    out.mkdir()
    files = []
    for i in range(n):
        b = base[i % len(base)]
        dst = out / f"{i:06d}-{b.stem}.svg"
        shutil.copyfile(b, dst)
        files.append(dst)
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=1000, help="scene files to make (copies of the 5 real ones)")
    ap.add_argument("--on-the-fly", type=int, default=200, help="files parsed for the on-the-fly figure")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes building the cache")
    ap.add_argument("--epochs", type=int, default=3, help="epochs read from the cache")
    ap.add_argument("--batch-size", type=int, default=64)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = DataConfig()
    with tempfile.TemporaryDirectory() as tmp:
        files = make_scenes(Path(tmp), args.files)
        n = min(args.on_the_fly, len(files))
        t = time.perf_counter()
        for p in files[:n]:
            load_sample(p, cfg)
        fly = n / (time.perf_counter() - t)
        print(f"on the fly (load_sample, 1 process): {fly:8,.0f} scenes/s  ({n} files)")
        files_dl = torch.utils.data.DataLoader(SceneFiles(files, cfg), batch_size=args.batch_size, shuffle=True,
                                               collate_fn=collate, num_workers=args.workers,
                                               persistent_workers=args.workers > 0)
        for epoch in range(2):  # the first epoch pays the workers' start
            t = time.perf_counter()
            seen = sum(b["hist"].shape[0] for b in files_dl)
            direct = seen / (time.perf_counter() - t)
        print(f"on the fly (SceneFiles, DataLoader, {args.workers} workers, epoch 2): {direct:8,.0f} scenes/s; "
              f"goal >= 2,000 on 2 workers: {'met' if direct >= 2000 else 'NOT met'}")

        t = time.perf_counter()
        index = build_cache(files, SCENES, cfg, workers=args.workers)
        dt = time.perf_counter() - t
        print(f"cache build ({args.workers} workers):        {len(index) / dt:8,.0f} scenes/s  "
              f"({len(index)} samples, {dt:.2f} s, {len(index.failures)} failed)")
        t = time.perf_counter()
        build_cache(files, SCENES, cfg)
        print(f"up-to-date check:                    {len(files) / (time.perf_counter() - t):8,.0f} files/s")
        size = sum(f.stat().st_size for f in index.folder.rglob("*.npy"))
        print(f"cache size: {size / 2**20:,.0f} MiB ({size / len(index) / 1024:,.1f} KiB per scene)")

        ds = CachedSamples(files, SCENES, cfg)
        dl = torch.utils.data.DataLoader(ds, batch_size=args.batch_size, shuffle=True, collate_fn=collate,
                                         num_workers=0)
        for epoch in range(args.epochs):
            t = time.perf_counter()
            seen = 0
            for batch in dl:
                seen += batch["hist"].shape[0]
            rate = seen / (time.perf_counter() - t)
            print(f"from the cache, epoch {epoch + 1} (DataLoader, batch {args.batch_size}, 0 workers): "
                  f"{rate:8,.0f} scenes/s")
        print(f"speed-up over on the fly: {rate / fly:,.0f}x; goal >= 2,000 scenes/s from the cache: "
              f"{'met' if rate >= 2000 else 'NOT met'}")


if __name__ == "__main__":
    main()
