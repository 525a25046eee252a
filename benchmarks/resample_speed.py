"""Glyph resampling speed: what `svgnet classify train` pays to redraw each training glyph.

A training glyph is redrawn once per smoothing level (five with the default
``--resample-smooth-jitter``; :class:`svgnet.glyphs.resample.Resampled`). This times, on the
same glyphs in the same process, round for round interleaved (a busy machine slows all alike):

- ``levels at once``: this tree's :func:`~svgnet.glyphs.resample.resample_levels`, the five
  levels from one contour extraction (what training does now);
- ``one by one``: this tree's :func:`~svgnet.glyphs.resample.resample`, once per level;
- ``from the store``: the levels read back from a :class:`~svgnet.glyphs.stored.ResampleStore`
  (the digest of the item, then the mapped rows), what every run after the first pays;
- ``baseline``: another checkout's ``resample``, once per level (``--baseline-tree DIR``), and
  whether its tensors equal this tree's.

Each figure is ms per glyph for all the levels, best and median of ``--repeat`` rounds::

    svgkit fonts .cache/fonts -o .cache/glyphs-all       # glyph SVGs (README, "Font glyphs")
    git worktree add --detach /tmp/old HEAD~1
    .venv/bin/python benchmarks/resample_speed.py .cache/glyphs-all --glyphs 600 --baseline-tree /tmp/old
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _corpus import glyph_sample  # noqa: E402
from _trees import other_svgnet  # noqa: E402
from svgnet.glyphs import resample as ours  # noqa: E402
from svgnet.glyphs import stored  # noqa: E402
from svgnet.glyphs.data import Framed, LabelledRows, em_maps, model_keys  # noqa: E402


def glyph_items(folder: str, n: int, cache_dir: str | None) -> list[dict[str, torch.Tensor]]:
    """``n`` glyphs of ``folder`` spread over its fonts, in the em frame, as training reads them."""
    g = glyph_sample(folder, n, 0, cache_dir)
    pos = np.arange(min(n, len(g)))
    items = Framed(LabelledRows(g.dataset, g.index[pos], g.labels[pos], model_keys("svgnet")), em_maps(g, pos))
    return [items[i] for i in range(len(items))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("glyphs", help="a folder of glyph SVGs (svgkit fonts), or of such folders")
    ap.add_argument("--glyphs", type=int, default=600, dest="n", help="glyphs timed")
    ap.add_argument("--segments", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline-tree", metavar="DIR", help="also time the resample of this checkout")
    ap.add_argument("--cache-dir", help="the tensor cache's folder (default: beside the glyphs)")
    args = ap.parse_args()

    torch.set_num_threads(1)
    items = glyph_items(args.glyphs, args.n, args.cache_dir)
    smooths = (ours.SMOOTH * (1 + ours.SMOOTH_JITTER * ours.LEVELS)).tolist()
    seg = args.segments
    runs = {
        "levels at once": lambda x: ours.resample_levels(x, seg, "top-left", smooths),
        "one by one": lambda x: [ours.resample(x, seg, "top-left", s) for s in smooths],
    }
    store_dir = tempfile.TemporaryDirectory()
    store = stored.ResampleStore(store_dir.name, len(smooths))
    for x in items:
        store.add(stored.item_key(x), [ours._pack(out)[1] for out in runs["levels at once"](x)])
    store.flush()
    runs["from the store"] = lambda x: store.get(stored.item_key(x))
    kept = all(torch.equal(ours._unpack(len(x["path_mask"]), {**x, **a})[k], b[k]) for x in items
               for a, b in zip(runs["from the store"](x), runs["levels at once"](x)) for k in ours._ROWS)
    if args.baseline_tree:
        with other_svgnet(args.baseline_tree):
            old = importlib.import_module("svgnet.glyphs.resample")
        runs["baseline"] = lambda x: [old.resample(x, seg, "top-left", s) for s in smooths]
        same = all(torch.equal(a[k], b[k]) for x in items
                   for a, b in zip(runs["levels at once"](x), runs["baseline"](x)) for k in ours._ROWS)
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(args.repeat):
        for name, fn in runs.items():
            t = time.perf_counter()
            for x in items:
                fn(x)
            times[name].append((time.perf_counter() - t) / len(items) * 1e3)

    print(f"{len(items)} glyphs of {args.glyphs}, {len(smooths)} smoothing levels {smooths}, {seg} segments; "
          f"1 thread, load average {os.getloadavg()[0]:.2f}")
    print(f"{'code':<16} {'ms per glyph (all levels)':>26}")
    print(f"{'':<16} {'best':>12} {'median':>12}")
    for name, ts in times.items():
        print(f"{name:<16} {min(ts):>12.2f} {statistics.median(ts):>12.2f}")
    print(f"stored tensors equal to the resampled ones: {'yes, to the bit' if kept else 'NO'}")
    store_dir.cleanup()
    if args.baseline_tree:
        print(f"tensors equal to the baseline's: {'yes, to the bit' if same else 'NO'}")


if __name__ == "__main__":
    main()
