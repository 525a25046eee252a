#!/usr/bin/env python3
"""How fast svgkit parses and tensorizes real icons, next to lxml, svgpathtools and svgelements.

What it measures: throughput (files/s and MB/s of SVG input, MB = 10**6 bytes) of
turning in-memory SVG bytes into geometry, over a few thousand real icons from
the pinned npm icon sets (see ``scripts/fetch_corpora.py``), in one process:

* ``lxml``: ``etree.fromstring(data)`` alone. Pure XML parsing in C, no geometry:
  the ceiling that any lxml-based SVG library can approach but not pass.
* ``svgkit``: ``svgkit.load(data).to_tensors(max_paths=64, max_commands=128)``.
* ``svgkit reference``: the same on the pure-Python reference (``svgkit.accel.reference()``),
  i.e. svgkit without its compiled core.
* ``usvg``: resvg's Rust normalizer, ``usvg.Tree.from_str`` (PyPI ``resvg``; ``pip install
  '.[bench]'``): paths, transforms, CSS and ``use`` resolved, no tensors.
* ``svgkit tensorize``: ``svgkit.tensorize(data, 64, 128)``, the same tensors by the
  compiled whole-document fast path where it applies (``svgkit/ingest.py``), else by
  the reference; the notes line says how many files each took.
* ``svgpathtools``: ``Document(io.BytesIO(data)).paths()`` (every shape converted
  to a transformed ``Path``), walking each path's segments. ``Document`` wants a
  path or a file object; a ``BytesIO`` keeps disk I/O out of the timing.
* ``svgelements``: ``SVG.parse(io.BytesIO(data))`` (which applies transforms,
  ``reify=True``), then every ``Shape`` converted to a ``Path`` and its segments
  walked: the work comparable to building svgkit's tensors.

All files are read into memory first, so no pass includes disk I/O. Each library
makes ``--repeat`` passes over the same files, round-robin with the others (so
slow drift on a shared machine hits every library alike); the best pass is
reported. Exceptions are counted per library and type, never fatal; a failing
file's time up to its exception stays in the total. Warnings are silenced during
the passes (printing them would be timed too). The garbage collector stays on,
as in real use, after a ``gc.collect()`` before each pass.

Run it from the repository root with the project's virtual environment::

    .venv/bin/python benchmarks/parse_speed.py                 # 3000 icons, best of 3
    .venv/bin/python benchmarks/parse_speed.py --limit 0       # every icon (~19k)
    .venv/bin/python benchmarks/parse_speed.py --only lxml svgkit --repeat 5
    .venv/bin/python benchmarks/parse_speed.py --profile       # cProfile the svgkit pass
    .venv/bin/python benchmarks/parse_speed.py --stages        # us per file per stage, core and reference
    .venv/bin/python benchmarks/parse_speed.py --json > speed.json

The corpora are installed on first use (needs npm) unless ``--no-fetch``; or run
``python scripts/fetch_corpora.py`` beforehand. ``--corpus DIR`` may also name
any folder of ``*.svg`` files, which is then used as one set. A library that
cannot be imported (svgkit, before it exists) is skipped with a note.
"""

from __future__ import annotations

import argparse
import cProfile
import contextlib
import gc
import io
import json
import os
import platform
import pstats
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _corpus  # after the sys.path line above: benchmarks/ is not a package

REPO_ROOT = _corpus.REPO_ROOT
# svgkit lives at the repository root; make it importable when run from anywhere.
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(1, str(REPO_ROOT))

LIBRARIES: tuple[str, ...] = ("lxml", "usvg", "svgkit tensorize", "svgkit", "svgkit reference", "svgpathtools",
                               "svgelements")
MAX_PATHS = 64
MAX_COMMANDS = 128


class Skip(Exception):
    """A library cannot be benchmarked here (not installed, or lacks the API)."""


@dataclass(frozen=True)
class Library:
    """A library's per-file work: ``work(data)`` turns one file's bytes into geometry."""

    name: str
    version: str
    work: Callable[[bytes], object]
    note: str = ""
    #: Called after the first pass (given that pass's file count); its text is added to the note.
    summary: Callable[[int], str] | None = None


# --- the per-file work of each library -------------------------------------------
# Each factory imports lazily, so a missing library only skips its own row.


def _lxml() -> Library:
    try:
        from lxml import etree
    except ImportError as exc:
        raise Skip(f"lxml not importable: {exc}") from exc

    return Library("lxml", etree.__version__, etree.fromstring, "XML parse only (ceiling)")


def _svgkit() -> Library:
    try:
        import svgkit
    except Exception as exc:  # svgkit is being written: any import error skips it
        raise Skip(f"svgkit not importable yet: {type(exc).__name__}: {exc}") from exc
    load: Callable[[bytes], Any] | None = getattr(svgkit, "load", None)
    if not callable(load):
        raise Skip("svgkit has no load() yet")

    def work(data: bytes) -> object:
        return load(data).to_tensors(max_paths=MAX_PATHS, max_commands=MAX_COMMANDS)

    return Library(
        "svgkit",
        str(getattr(svgkit, "__version__", "?")),
        work,
        f"load + to_tensors(max_paths={MAX_PATHS}, max_commands={MAX_COMMANDS})",
    )


def _svgkit_reference() -> Library:
    """The same work as the svgkit row on the pure-Python reference (the state before the core)."""
    base = _svgkit()
    from svgkit import accel

    def work(data: bytes) -> object:
        with accel.reference():
            return base.work(data)

    return Library("svgkit reference", base.version, work, base.note + ", pure-Python reference")


def _svgkit_tensorize() -> Library:
    try:
        import svgkit
        from svgkit import ingest
    except Exception as exc:  # noqa: BLE001 - any import error skips the row
        raise Skip(f"svgkit not importable: {type(exc).__name__}: {exc}") from exc
    tensorize: Callable[..., Any] | None = getattr(svgkit, "tensorize", None)
    if not callable(tensorize):
        raise Skip("svgkit has no tensorize() yet")
    start = dict(ingest.stats)

    def work(data: bytes) -> object:
        return tensorize(data, MAX_PATHS, MAX_COMMANDS)

    def summary(files: int) -> str:
        fast = ingest.stats["fast"] - start.get("fast", 0)
        fallback = ingest.stats["fallback"] - start.get("fallback", 0)
        start.update(ingest.stats)
        return f"; fast path {fast}, fallback {fallback} of {files} files"

    from svgkit import accel

    how = "compiled fast path" if getattr(accel.core, "tensorize", None) else f"no fast path: {accel.DESCRIPTION}"
    return Library(
        "svgkit tensorize",
        str(getattr(svgkit, "__version__", "?")),
        work,
        f"tensorize(max_paths={MAX_PATHS}, max_commands={MAX_COMMANDS}), {how}",
        summary,
    )


def _usvg() -> Library:
    try:
        import resvg
        from resvg import usvg
    except ImportError as exc:
        raise Skip(f"usvg (PyPI resvg) not importable: {exc}; pip install 'svgnet[bench]'") from exc
    options = usvg.Options.default()

    def work(data: bytes) -> object:
        # from_str wants str: the decode is part of its cost, as a user would pay it.
        return usvg.Tree.from_str(data.decode("utf-8"), options)

    return Library("usvg", f"resvg-py {resvg.__version__}", work,
                   "Tree.from_str: Rust normalizer (paths, transforms, CSS, use), no tensors")


def _svgpathtools() -> Library:
    try:
        import svgpathtools
        from svgpathtools import Document
    except ImportError as exc:
        raise Skip(f"svgpathtools not importable: {exc}") from exc

    def work(data: bytes) -> int:
        # Document.from_svg_string wants str, so it would add a decode that the
        # other libraries do not pay; a BytesIO is the in-memory file path.
        segments = 0
        for path in Document(io.BytesIO(data)).paths():
            for _segment in path:
                segments += 1
        return segments

    version = _dist_version("svgpathtools") or str(getattr(svgpathtools, "__version__", "?"))
    return Library("svgpathtools", version, work, "Document(BytesIO).paths() + segments")


def _svgelements() -> Library:
    try:
        import svgelements
        from svgelements import SVG, Shape
        from svgelements import Path as SEPath
    except ImportError as exc:
        raise Skip(f"svgelements not importable: {exc}") from exc

    def work(data: bytes) -> int:
        segments = 0
        for element in SVG.parse(io.BytesIO(data)).elements():
            if isinstance(element, Shape):
                # A <path> already is a Path; copying it would charge
                # svgelements for work no user would do.
                path = element if isinstance(element, SEPath) else SEPath(element)
                for _segment in path:
                    segments += 1
        return segments

    version = str(getattr(svgelements, "SVGELEMENTS_VERSION", None) or _dist_version("svgelements"))
    return Library("svgelements", version, work, "SVG.parse(BytesIO) + Shape->Path + segments")


FACTORIES: dict[str, Callable[[], Library]] = {
    "lxml": _lxml,
    "usvg": _usvg,
    "svgkit": _svgkit,
    "svgkit tensorize": _svgkit_tensorize,
    "svgkit reference": _svgkit_reference,
    "svgpathtools": _svgpathtools,
    "svgelements": _svgelements,
}


def _dist_version(dist: str) -> str | None:
    try:
        from importlib.metadata import PackageNotFoundError, version
    except ImportError:  # pragma: no cover - Python < 3.8
        return None
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


# --- measuring --------------------------------------------------------------------


@dataclass
class Result:
    """One library's figures; ``seconds`` is the best pass."""

    name: str
    version: str = ""
    note: str = ""
    skipped: str | None = None
    files: int = 0
    nbytes: int = 0
    failed: int = 0
    runs: list[float] = field(default_factory=list)
    failures: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        return min(self.runs) if self.runs else float("nan")

    @property
    def files_per_s(self) -> float:
        return self.files / self.seconds if self.runs else float("nan")

    @property
    def mb_per_s(self) -> float:
        return self.nbytes / 1e6 / self.seconds if self.runs else float("nan")

    def as_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"version": self.version, "note": self.note, "skipped": self.skipped}
        if self.skipped is None:
            data.update(
                files=self.files,
                failed=self.failed,
                seconds=self.seconds,
                runs=self.runs,
                files_per_s=self.files_per_s,
                mb_per_s=self.mb_per_s,
                failures=dict(self.failures),
                examples=self.examples,
            )
        return data


def one_pass(
    work: Callable[[bytes], object], icons: Sequence[_corpus.Icon]
) -> tuple[float, Counter[str], dict[str, str]]:
    """Time ``work`` over every icon; return seconds, failures by type, one example per type."""
    failures: Counter[str] = Counter()
    examples: dict[str, str] = {}
    gc.collect()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.perf_counter()
        for icon in icons:
            try:
                work(icon.data)
            except Exception as exc:  # counting failures is the point
                kind = type(exc).__name__
                failures[kind] += 1
                if kind not in examples:
                    examples[kind] = f"{icon.set}/{icon.path.name}: {str(exc)[:200]}"
        seconds = time.perf_counter() - start
    return seconds, failures, examples


def measure(names: Sequence[str], icons: Sequence[_corpus.Icon], repeat: int, log: TextIO) -> dict[str, Result]:
    """Benchmark each named library; passes go round-robin so drift is shared."""
    nbytes = sum(len(icon.data) for icon in icons)
    results: dict[str, Result] = {}
    libraries: dict[str, Library] = {}
    for name in names:
        try:
            library = FACTORIES[name]()
        except Skip as exc:
            results[name] = Result(name, skipped=str(exc))
            print(f"skipping {name}: {exc}", file=log)
            continue
        libraries[name] = library
        results[name] = Result(name, library.version, library.note, files=len(icons), nbytes=nbytes)
    for run in range(repeat):
        for name, library in libraries.items():
            seconds, failures, examples = one_pass(library.work, icons)
            result = results[name]
            result.runs.append(seconds)
            if run == 0:  # the same files fail on every pass; report the first
                result.failures = failures
                result.failed = sum(failures.values())
                result.examples = examples
                if library.summary is not None:
                    result.note += library.summary(len(icons))
            print(f"  pass {run + 1}/{repeat} {name:<16} {seconds:8.3f} s", file=log)
    return results


def ratios(results: dict[str, Result]) -> dict[str, float]:
    """Speed ratios (files/s over files/s) for the pairs that both ran."""
    pairs = [("svgkit", "usvg"), ("svgkit", "svgpathtools"), ("svgkit", "svgelements"), ("lxml", "svgkit"),
             ("svgkit tensorize", "usvg"), ("svgkit tensorize", "svgkit")]
    out: dict[str, float] = {}
    for a, b in pairs:
        ra, rb = results.get(a), results.get(b)
        if ra and rb and ra.runs and rb.runs:
            out[f"{a}/{b}"] = ra.files_per_s / rb.files_per_s
    return out


def profile_svgkit(icons: Sequence[_corpus.Icon], out: TextIO, top: int = 25) -> None:
    """cProfile one svgkit pass; print the top functions by cumulative and by own time."""
    try:
        library = _svgkit()
    except Skip as exc:
        print(f"\n--profile: {exc}", file=out)
        return
    profiler = cProfile.Profile()
    profiler.enable()
    one_pass(library.work, icons)
    profiler.disable()
    for key in ("cumulative", "tottime"):
        print(f"\n=== svgkit profile: top {top} by {key} ===", file=out)
        pstats.Stats(profiler, stream=out).strip_dirs().sort_stats(key).print_stats(top)


def stages(icons: Sequence[_corpus.Icon], out: TextIO, repeat: int) -> None:
    """Where the microseconds of ``load + to_tensors`` go, stage by stage, with the compiled
    core and with the reference (best of ``repeat`` passes each)."""
    import numpy as np

    import svgkit
    from svgkit import accel, tree, xmlsafe

    def best(fn, items, keep: bool = False) -> tuple[float, list]:
        # Results are dropped as they come unless a later stage needs them: thousands of live
        # 330 KB tensors would time page faults, not svgkit.
        low, got = float("inf"), []
        for _ in range(repeat):
            got = []
            gc.collect()
            start = time.perf_counter()
            if keep:
                got = [fn(x) for x in items]
            else:
                for x in items:
                    fn(x)
            low = min(low, time.perf_counter() - start)
        return 1e6 * low / len(icons), got

    data = [icon.data for icon in icons]
    print(f"\nstages, us per file ({len(icons)} files, best of {repeat}):", file=out)
    print(f"  {'stage':<44} {'core':>8} {'reference':>10}", file=out)
    rows: dict[str, list[float]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for compiled in (True, False):
            with (contextlib.nullcontext() if compiled else accel.reference()):
                t_xml, roots = best(xmlsafe.parse_xml, data, keep=True)
                t_walk, drawings = best(tree.parse_tree, roots, keep=True)
                t_tensors, _ = best(lambda d: d.to_tensors(MAX_PATHS, MAX_COMMANDS), drawings)
                t_all, _ = best(lambda b: svgkit.loads(b).to_tensors(MAX_PATHS, MAX_COMMANDS), data)
                rows.setdefault("XML parse (lxml, safe settings)", []).append(t_xml)
                rows.setdefault("tree walk -> Drawing (CSS, styles, paths)", []).append(t_walk)
                rows.setdefault("to_tensors(64, 128)", []).append(t_tensors)
                rows.setdefault("load + to_tensors, whole", []).append(t_all)
    P, S = MAX_PATHS, MAX_COMMANDS
    t_alloc, _ = best(lambda _: (np.full((P, S), 4, np.uint8), np.zeros((P, S, 4, 2), np.float32),
                                 np.zeros((P, S, 4), bool)), data)
    t_fast, _ = best(lambda b: svgkit.tensorize(b, P, S), data)
    for name, (a, b) in rows.items():
        print(f"  {name:<44} {a:>8.1f} {b:>10.1f}", file=out)
    print(f"  {'  of to_tensors: allocating the 3 big arrays':<44} {t_alloc:>8.1f}", file=out)
    print(f"  {'svgkit.tensorize (whole-document fast path)':<44} {t_fast:>8.1f}", file=out)


# --- corpus -----------------------------------------------------------------------


def load_corpus(corpus: Path, limit: int, seed: int, fetch: bool, log: TextIO) -> list[_corpus.Icon]:
    """Find (installing if needed and allowed) the corpus, sample it, read it into memory."""
    loose: list[Path] = []
    if corpus.is_dir() and not (corpus / "npm").exists():
        # Skip node_modules trees (an npm install still in its staging folder).
        loose = sorted(p for p in corpus.rglob("*.svg") if "node_modules" not in p.parts)
    if loose:
        # Any folder of SVG files works too, as a single set.
        sets = {corpus.name or "corpus": loose}
    else:
        if not _corpus.is_installed(corpus):
            if not fetch:
                raise _corpus.CorpusError(
                    f"no corpus in {corpus}; run: python scripts/fetch_corpora.py --dest {corpus}"
                )
            print(f"corpus missing in {corpus}; installing it (scripts/fetch_corpora.py)", file=log)
            _corpus.install(corpus)
        sets = _corpus.icon_sets(corpus)
    return _corpus.read_icons(_corpus.balanced_sample(sets, limit, seed))


# --- output -----------------------------------------------------------------------


def print_table(results: dict[str, Result], out: TextIO) -> None:
    header = f"{'library':<16} {'files':>6} {'failed':>6} {'seconds':>8} {'files/s':>9} {'MB/s':>7}  version"
    print(header, file=out)
    print("-" * len(header), file=out)
    for r in results.values():
        if r.skipped is not None:
            print(f"{r.name:<16} {'skipped: ' + r.skipped}", file=out)
            continue
        print(
            f"{r.name:<16} {r.files:>6} {r.failed:>6} {r.seconds:>8.3f} "
            f"{r.files_per_s:>9.0f} {r.mb_per_s:>7.2f}  {r.version}",
            file=out,
        )


def print_report(
    results: dict[str, Result], icons: Sequence[_corpus.Icon], args: argparse.Namespace, out: TextIO
) -> None:
    per_set = Counter(icon.set for icon in icons)
    nbytes = sum(len(icon.data) for icon in icons)
    print(
        f"\n{len(icons)} files, {nbytes / 1e6:.2f} MB in memory "
        f"({', '.join(f'{k} {v}' for k, v in sorted(per_set.items()))}); "
        f"seed {args.seed}, best of {args.repeat}; no disk I/O in any pass",
        file=out,
    )
    print(
        f"Python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} CPUs\n",
        file=out,
    )
    print_table(results, out)
    r = ratios(results)
    if r:
        print("", file=out)
    if "svgkit/usvg" in r:
        print(f"svgkit / usvg:         {r['svgkit/usvg']:.2f}x (goal >= 1.0: svgkit with tensors faster than usvg's parse)",
              file=out)
    if "svgkit tensorize/usvg" in r:
        print(f"svgkit tensorize / usvg: {r['svgkit tensorize/usvg']:.2f}x (the same goal, by the compiled fast path)",
              file=out)
    if "svgkit tensorize/svgkit" in r:
        print(f"svgkit tensorize / svgkit: {r['svgkit tensorize/svgkit']:.2f}x (the same tensors)", file=out)
    if "svgkit/svgpathtools" in r:
        print(
            f"svgkit / svgpathtools: {r['svgkit/svgpathtools']:.2f}x (files/s over files/s; >1 means svgkit is faster)",
            file=out,
        )
    if "svgkit/svgelements" in r:
        print(f"svgkit / svgelements:  {r['svgkit/svgelements']:.2f}x", file=out)
    if "lxml/svgkit" in r:
        print(
            f"lxml / svgkit:         {r['lxml/svgkit']:.2f}x (how far svgkit is from bare XML parsing)",
            file=out,
        )
    failing = [res for res in results.values() if res.failures]
    if failing:
        print("\nfailures (exception type: count, first example):", file=out)
        for res in failing:
            for kind, count in res.failures.most_common(5):
                print(f"  {res.name}: {kind}: {count}, e.g. {res.examples[kind]}", file=out)
    for res in results.values():
        if res.note and res.skipped is None:
            print(f"  ({res.name}: {res.note})", file=out)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description="Parse + tensorize real icons with svgkit, lxml, svgpathtools and svgelements; print throughput.",
    )
    parser.add_argument(
        "--corpus",
        type=Path,
        default=_corpus.DEFAULT_DEST,
        help="corpus folder of scripts/fetch_corpora.py, or any folder of *.svg (default: .cache/corpora)",
    )
    parser.add_argument(
        "--limit",
        type=int,
        default=3000,
        help="files to sample, spread over the sets; 0 = all (default 3000)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    parser.add_argument("--repeat", type=int, default=3, help="passes per library; the best counts (default 3)")
    parser.add_argument(
        "--only",
        nargs="+",
        choices=LIBRARIES,
        metavar="NAME",
        help=f"only these of: {', '.join(LIBRARIES)}",
    )
    parser.add_argument(
        "--profile",
        action="store_true",
        help="cProfile one svgkit pass; print the top 25 by cumulative and own time",
    )
    parser.add_argument(
        "--stages",
        action="store_true",
        help="where the time goes: us per file for XML, walk, tensors, with the core and the reference",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print the figures as one JSON object on stdout (the rest goes to stderr)",
    )
    parser.add_argument("--no-fetch", dest="fetch", action="store_false", help="do not install a missing corpus")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    # With --json, stdout carries only the JSON; everything human goes to stderr.
    out: TextIO = sys.stderr if args.json else sys.stdout
    try:
        icons = load_corpus(args.corpus.resolve(), args.limit, args.seed, args.fetch, out)
    except _corpus.CorpusError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    names = [n for n in LIBRARIES if args.only is None or n in args.only]
    print(f"benchmarking {', '.join(names)} on {len(icons)} files, best of {args.repeat}", file=out)
    results = measure(names, icons, args.repeat, out)
    print_report(results, icons, args, out)
    if args.profile:
        profile_svgkit(icons, out)
    if args.stages:
        stages(icons, out, args.repeat)
    if args.json:
        per_set = Counter(icon.set for icon in icons)
        report = {
            "corpus": {
                "dir": str(args.corpus),
                "files": len(icons),
                "bytes": sum(len(icon.data) for icon in icons),
                "sets": dict(sorted(per_set.items())),
                "limit": args.limit,
                "seed": args.seed,
                # Pins only mean something for the npm corpora, not a loose folder.
                "pinned": _corpus.PINNED if (args.corpus / "npm").exists() else None,
            },
            "repeat": args.repeat,
            "max_paths": MAX_PATHS,
            "max_commands": MAX_COMMANDS,
            "environment": {
                "python": platform.python_version(),
                "machine": platform.machine(),
                "cpus": os.cpu_count(),
            },
            "libraries": {name: res.as_json() for name, res in results.items()},
            "ratios": ratios(results),
        }
        json.dump(report, sys.stdout, indent=2)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
