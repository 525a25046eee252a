"""Glyph training loader speed: what `svgnet classify train` pays per epoch to hand the model its batches.

Times the training DataLoader of :func:`svgnet.glyphs.data.loader` (resampled outlines kept
after the first epoch, each glyph through its random affine map, the em frame) for the
``svgnet`` model's keys and for ``resnet18``'s rasters, on the same glyphs in the same process,
round for round interleaved with another checkout's loader (``--baseline-tree DIR``; a busy
machine slows both alike). The first epoch (the resampling, the raster cache) is not timed.
With the baseline, the batches of the two trees are compared, drawn from the same seed: the
largest difference of the outline coordinates (box units) and of the raster (0-255 ink).

Each figure is thousands of glyphs per second over one epoch, best and median of ``--repeat``::

    svgkit fonts .cache/fonts -o .cache/glyphs-all       # glyph SVGs (README, "Font glyphs")
    git worktree add --detach /tmp/old HEAD~1
    .venv/bin/python benchmarks/glyph_loader_speed.py .cache/glyphs-all --glyphs 4000 --baseline-tree /tmp/old
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _corpus import glyph_sample  # noqa: E402
from _trees import other_svgnet  # noqa: E402
from svgnet.glyphs import data as ours  # noqa: E402
from svgnet.glyphs.resample import SMOOTH, Resampling  # noqa: E402


def epoch(load, seed: int) -> tuple[list[dict[str, torch.Tensor]], float]:
    """One pass over ``load`` from ``seed``: its batches and the seconds it took."""
    torch.manual_seed(seed)
    t = time.perf_counter()
    batches = list(load)
    return batches, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("glyphs", help="a folder of glyph SVGs (svgkit fonts), or of such folders")
    ap.add_argument("--glyphs", type=int, default=4000, dest="n", help="glyphs per epoch")
    ap.add_argument("--batch-size", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline-tree", metavar="DIR", help="also time the loader of this checkout")
    ap.add_argument("--cache-dir", help="the tensor cache's folder (default: beside the glyphs)")
    args = ap.parse_args()

    torch.set_num_threads(1)
    modules = {"this tree": ours}
    if args.baseline_tree:
        with other_svgnet(args.baseline_tree):
            modules["baseline"] = importlib.import_module("svgnet.glyphs.data")
    rule = Resampling(32, "top-left", SMOOTH)
    print(f"1 thread, batch {args.batch_size}, load average {os.getloadavg()[0]:.2f}")
    print(f"{'model keys':<10} {'code':<10} {'thousand glyphs/s':>18}   {'largest difference from this tree':<34}")
    print(f"{'':<10} {'':<10} {'best':>8} {'median':>9}")
    for model, raster in (("svgnet", 0), ("resnet18", 64)):
        g = glyph_sample(args.glyphs, args.n, raster, args.cache_dir)
        pos = np.arange(min(args.n, len(g)))
        keys = ours.model_keys(model)
        loads = {name: m.loader(g, pos, keys, args.batch_size, shuffle=True,
                                gen=torch.Generator().manual_seed(0), augment=m.AffineJitter(),
                                resample=rule if model == "svgnet" else None, remember=True, frame="em")
                 for name, m in modules.items()}
        first = {name: epoch(load, 0)[0] for name, load in loads.items()}  # resampled and kept; not timed
        times: dict[str, list[float]] = {name: [] for name in loads}
        for r in range(args.repeat):
            for name, load in loads.items():
                times[name].append(epoch(load, r + 1)[1])
        for name, ts in times.items():
            diff = ""
            if name != "this tree":
                a, b = first["this tree"], first[name]
                k = "path_args" if model == "svgnet" else "raster"
                d = max(float((x[k].float() - y[k].float()).abs().max()) for x, y in zip(a, b))
                same = all(torch.equal(x[j], y[j]) for x, y in zip(a, b) for j in x if j != k)
                diff = f"{k} {d:.2g}; the other keys {'equal' if same else 'NOT equal'}"
            print(f"{model:<10} {name:<10} {len(pos) / min(ts) / 1e3:>8.2f} "
                  f"{len(pos) / statistics.median(ts) / 1e3:>9.2f}   {diff}")


if __name__ == "__main__":
    main()
