#!/usr/bin/env python3
"""Scene SVG files -> the model's sample tensors: scenes per second on one core.

The scenes are real Argoverse 1 sequences converted with ``svgkit.datasets.convert.run``: the 48 of
``../shared/data/argoverse1`` with the full city maps when present (about 110 KB and 230
map paths each), else the 9 fixture sequences with their cropped maps. Rows, each a
best-of-``--repeat`` pass over every scene, in one process, round-robin:

* ``lxml parse``: ``etree.fromstring`` of the file's bytes (the ceiling of any lxml reader);
* ``usvg parse``: resvg's Rust normalizer on the same text (``pip install '.[bench]'``);
* ``svgkit.load``: the Drawing, with the compiled core and with the reference;
* ``svgkit.ingest.flatten``: the compiled walker's flat product (geometry, ids, classes,
  data-*, the tracks' number lists; no styles, no Path objects), what read_sample reads;
* ``read_sample``: ``svgnet.data.read_sample`` (the scene's tracks + the nearest map rows
  as command tensors): through flatten (the default), through ``svgkit.load`` as before
  (``svgnet.data.FLAT = False``), and with the pure-Python reference.

Files are read from disk in every pass but stay in the page cache after the first.
The goal of issue 9 is >= 1,000 scenes/s per core for read_sample.

    .venv/bin/python benchmarks/scene_speed.py [--repeat 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

import svgkit  # noqa: E402
from svgkit import accel  # noqa: E402
from svgkit.datasets import convert  # noqa: E402
from svgkit import ingest  # noqa: E402
from svgkit.scenes import scene  # noqa: E402
from svgnet.trajectories import scenes as sdata  # noqa: E402
from svgnet.config import DataConfig  # noqa: E402
from svgnet.trajectories.scenes import read_sample  # noqa: E402

SHARED_AV1 = ROOT.parent / "shared" / "data" / "argoverse1"
FIXTURE_AV1 = ROOT / "tests" / "fixtures" / "argoverse1"


def make_scenes(out: Path) -> tuple[list[Path], str]:
    av1 = SHARED_AV1 if SHARED_AV1.is_dir() else FIXTURE_AV1
    maps = av1 / "derived_city_centerlines"
    for folder in ("forecasting_sample/data", "extra_sequences"):
        if (av1 / folder).is_dir():
            convert.run(av1 / folder, out, maps=maps)
    files = sorted(out.glob("*.svg"))
    return files, f"{len(files)} real AV1 scenes from {av1} ({sum(f.stat().st_size for f in files) / len(files) / 1e3:.0f} KB each)"


def rows(cfg: DataConfig) -> dict:
    from lxml import etree

    out = {"lxml parse": lambda p: etree.fromstring(p.read_bytes())}
    try:
        from resvg import usvg

        opts = usvg.Options.default()
        out["usvg parse"] = lambda p: usvg.Tree.from_str(p.read_text(), opts)
    except ImportError:
        print("usvg row skipped: pip install '.[bench]'", file=sys.stderr)
    out["svgkit.load, core"] = lambda p: svgkit.load(p)
    out["svgkit.load, reference"] = ("reference", lambda p: svgkit.load(p))
    out["svgkit.ingest.flatten"] = lambda p: ingest.flatten(p, numeric=scene.TRACK_NUMBERS)
    out["read_sample, core"] = lambda p: read_sample(p, cfg)
    out["read_sample, load"] = ("load", lambda p: read_sample(p, cfg))
    out["read_sample, reference"] = ("reference", lambda p: read_sample(p, cfg))
    return out


def one_pass(work, files: list[Path], mode: str | None) -> float:
    """One pass; mode "reference": the pure-Python reference, "load": read_sample without flatten."""
    gc.collect()
    t = time.perf_counter()
    if mode == "reference":
        with accel.reference():
            for f in files:
                work(f)
    elif mode == "load":
        sdata.FLAT = False
        try:
            for f in files:
                work(f)
        finally:
            sdata.FLAT = True
    else:
        for f in files:
            work(f)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="cProfile one read_sample pass (core)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if not accel.ACCELERATED:
        print(f"note: svgkit runs {accel.DESCRIPTION}; the core rows are the reference too", file=sys.stderr)
    cfg = DataConfig()
    with tempfile.TemporaryDirectory() as tmp:
        files, what = make_scenes(Path(tmp))
        table = rows(cfg)
        best: dict[str, float] = {}
        for _ in range(args.repeat):
            for name, work in table.items():
                mode, fn = work if isinstance(work, tuple) else (None, work)
                s = one_pass(fn, files, mode)
                best[name] = min(best.get(name, s), s)
        print(f"{what}; best of {args.repeat}; one process, {os.cpu_count()} CPUs on the machine\n")
        print(f"{'':<24} {'scenes/s':>9} {'ms/scene':>9}")
        for name, s in best.items():
            print(f"{name:<24} {len(files) / s:>9,.0f} {1e3 * s / len(files):>9.2f}")
        ingest.stats.clear()
        for f in files:
            read_sample(f, cfg)
        rs = len(files) / best["read_sample, core"]
        print(f"\nread_sample through flatten on {ingest.stats['flat']} of {len(files)} scenes; "
              f"core / load: {best['read_sample, load'] / best['read_sample, core']:.2f}x, "
              f"core / reference: {best['read_sample, reference'] / best['read_sample, core']:.2f}x; "
              f"goal >= 1,000 scenes/s: {'met' if rs >= 1000 else 'NOT met'} ({rs:,.0f})")
        if args.profile:
            prof = cProfile.Profile()
            prof.enable()
            for f in files:
                read_sample(f, cfg)
            prof.disable()
            pstats.Stats(prof).strip_dirs().sort_stats("tottime").print_stats(20)


if __name__ == "__main__":
    main()
