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

    .venv/bin/python benchmarks/scene_speed.py [--repeat 3] [--stages] [--profile]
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
    out["flatten, tracks skipped"] = lambda p: ingest.flatten(p, numeric=scene.TRACK_NUMBERS, skip=sdata._NO_GEOMETRY)
    out["read_sample, core"] = lambda p: read_sample(p, cfg)
    out["read_sample, load"] = ("load", lambda p: read_sample(p, cfg))
    out["read_sample, reference"] = ("reference", lambda p: read_sample(p, cfg))
    return out


def stages(files: list[Path], cfg: DataConfig, repeat: int) -> dict[str, float]:
    """read_sample's steps one at a time, as it runs them: microseconds per scene, best of ``repeat``."""
    import svgkit.scenes

    flip = sdata._FLIP
    steps = {
        "read the file + flatten (C walk)": lambda p, st: st.update(
            d=ingest.flatten(p, numeric=scene.TRACK_NUMBERS, skip=sdata._NO_GEOMETRY)),
        "scene metadata (from_drawing)": lambda p, st: st.update(
            sc=svgkit.scenes.from_drawing(st["d"], future=True, maps=False, tracks=False)),
        "track table": lambda p, st: st.update(t=svgkit.scenes.track_table(st["d"], True)),
        "track windows (history, future, agents)": lambda p, st: svgkit.scenes.track_windows(
            st["t"], st["sc"].frame_timestamps, flip @ st["sc"].city_to_svg, st["t"].roles.index("focal"),
            st["sc"].observed_frames, cfg.t_obs, cfg.t_pred, cfg.max_agents),
        "nearest map rows -> tensors": lambda p, st: sdata._map_rows(st["d"], cfg),
    }
    best = {k: float("inf") for k in steps}
    for _ in range(repeat):
        spent = dict.fromkeys(steps, 0.0)
        gc.collect()
        for f in files:
            st: dict = {}
            for name, step in steps.items():
                t = time.perf_counter()
                step(f, st)
                spent[name] += time.perf_counter() - t
        for k in steps:
            best[k] = min(best[k], 1e6 * spent[k] / len(files))
    return best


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
    ap.add_argument("--stages", action="store_true", help="time read_sample's steps one by one")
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
        if args.stages:
            parts = stages(files, cfg, args.repeat)
            total = 1e6 * best["read_sample, core"] / len(files)
            print(f"\nwhere read_sample's {total:.0f} us go (each step timed alone, best of {args.repeat}):")
            for name, us in parts.items():
                print(f"  {name:<42} {us:6.0f} us")
            print(f"  {'the rest (sample assembly, checks, metadata)':<42} {total - sum(parts.values()):6.0f} us")
        if args.profile:
            prof = cProfile.Profile()
            prof.enable()
            for f in files:
                read_sample(f, cfg)
            prof.disable()
            pstats.Stats(prof).strip_dirs().sort_stats("tottime").print_stats(20)


if __name__ == "__main__":
    main()
