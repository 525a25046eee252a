#!/usr/bin/env python3
"""svgkit.tensorize (the whole-document fast path) against load().to_tensors(), file by file.

For every file and every (max_paths, max_commands) in ``--shapes`` (default 64x128 and
4x8, which splits nearly every path into continuation rows): ``svgkit.tensorize(data)``
and ``svgkit.loads(data).to_tensors()``; every CommandTensors field must be
``np.array_equal`` (NaNs equal) with the same dtype and shape, and ``dropped_paths`` the
same; a file the reference refuses must raise the same exception type and message; where the
fast path answers, its float64 coordinates before rounding must be the reference drawing's
bit for bit.
Then each is timed alone over the corpus at the first shape.

Corpora (each skipped with a note when absent):

* ``icons``: the pinned npm icon sets (``scripts/fetch_corpora.py``), every file;
* ``resvg``: every case of the resvg test suite (``../shared/data/resvg-tests``);
* ``--corpus DIR``: any folder of ``*.svg`` files, as one more corpus.

Prints, per corpus: files, the fast path's share, mismatches (with the first few file
names) and files/s of each. Exit status 1 when any file differs.

    .venv/bin/python benchmarks/fast_agreement.py
    .venv/bin/python benchmarks/fast_agreement.py --only resvg --corpus ~/my-icons
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(1, str(ROOT))

import svgkit  # noqa: E402
from svgkit import accel, ingest  # noqa: E402
from svgkit.tensors import CommandTensors  # noqa: E402


def _reference(data: bytes, P: int, S: int):
    try:
        return svgkit.loads(data).to_tensors(P, S)
    except Exception as e:  # noqa: BLE001 - the exception itself is compared
        return e


def _fast(data: bytes, P: int, S: int):
    try:
        return svgkit.tensorize(data, P, S)
    except Exception as e:  # noqa: BLE001
        return e


def difference(a, b) -> str | None:
    """None when the two results (CommandTensors or exceptions) are the same."""
    if isinstance(a, BaseException) or isinstance(b, BaseException):
        if type(a) is not type(b) or str(a) != str(b):
            return f"{a!r} != {b!r}"
        return None
    assert isinstance(a, CommandTensors) and isinstance(b, CommandTensors)
    for f in fields(CommandTensors):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "dropped_paths":
            if x != y:
                return f"dropped_paths {x} != {y}"
            continue
        x, y = np.asarray(x), np.asarray(y)
        if x.dtype != y.dtype or x.shape != y.shape:
            return f"{f.name}: {x.dtype}{x.shape} != {y.dtype}{y.shape}"
        if not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return f"{f.name} differs"
    return None


def double_difference(data: bytes, P: int, S: int) -> str | None:
    """Where the fast path answers: its coordinates before the float32 rounding against the
    reference drawing's, bit for bit (float32 equality hides most last-bit differences)."""
    from svgkit.tensors import _pack_compiled

    out = [np.empty((P, S), np.uint8), np.empty((P, S, 4, 2), np.float64), np.empty((P, S, 4), bool),
           np.empty((P, S), bool), np.empty(P, np.int32), np.empty(P, bool), np.empty(P, bool),
           np.empty(6), np.empty(4), np.empty(2)]
    limits = svgkit.DEFAULT_LIMITS
    if accel.core.tensorize(data, P, S, *out, limits.max_depth, limits.max_elements) is None:
        return None
    ref = _pack_compiled(svgkit.loads(data), P, S, 2)  # float64 args, not normalized
    for name, got, want in (("commands", out[0], ref[0]), ("args", out[1], ref[1]), ("arg_mask", out[2], ref[2]),
                            ("path_index", out[4], ref[3]), ("continues", out[6], ref[4])):
        if got.dtype != want.dtype or not np.array_equal(got.view(np.uint8), want.view(np.uint8)):
            return f"float64 {name} differs"
    return None


def icons(args) -> list[tuple[str, bytes]] | str:
    import _corpus

    return _corpus.all_icons(fetch=not args.no_fetch)


def resvg(args) -> list[tuple[str, bytes]] | str:
    import _corpus

    return _corpus.resvg_cases()


CORPORA = {"icons": icons, "resvg": resvg}


def _rate(fn, files, P, S) -> float:
    t0 = time.perf_counter()
    for _, data in files:
        try:
            fn(data, P, S)
        except Exception:  # noqa: BLE001 - failing files count in the time
            pass
    dt = time.perf_counter() - t0
    return len(files) / dt if dt > 0 else float("inf")


def run(name: str, files: list[tuple[str, bytes]], shapes: list[tuple[int, int]], show: int) -> bool:
    before = dict(ingest.stats)
    bad: list[tuple[str, str]] = []
    for fname, data in files:
        for P, S in shapes:
            why = difference(_fast(data, P, S), _reference(data, P, S)) or double_difference(data, P, S)
            if why is not None:
                bad.append((fname, f"({P}, {S}) {why}"))
                break
    calls = {k: ingest.stats[k] - before.get(k, 0) for k in ("fast", "fallback")}
    total = calls["fast"] + calls["fallback"]
    share = calls["fast"] / total if total else 0.0
    P, S = shapes[0]
    ref_rate = _rate(lambda d, p, s: svgkit.loads(d).to_tensors(p, s), files, P, S)
    fast_rate = _rate(lambda d, p, s: svgkit.tensorize(d, p, s), files, P, S)
    print(f"{name}: {len(files)} files, fast path {share:.1%} ({calls['fast']} of {total} calls), "
          f"{len(bad)} mismatches; files/s at ({P}, {S}): tensorize {fast_rate:,.0f}, "
          f"load+to_tensors {ref_rate:,.0f} ({fast_rate / ref_rate:.1f}x)")
    for fname, why in bad[:show]:
        print(f"  MISMATCH {fname}: {why}")
    return not bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted(CORPORA), help="only these corpora")
    ap.add_argument("--corpus", type=Path, action="append", default=[], help="a folder of *.svg (repeatable)")
    ap.add_argument("--limit", type=int, default=0, help="at most this many files per corpus (0: all)")
    ap.add_argument("--shapes", default="64x128,4x8", help="max_paths x max_commands list (default 64x128,4x8)")
    ap.add_argument("--show", type=int, default=10, help="mismatches listed per corpus")
    ap.add_argument("--no-fetch", action="store_true", help="do not install a missing icon corpus")
    args = ap.parse_args()
    shapes = [tuple(int(v) for v in s.split("x")) for s in args.shapes.split(",")]
    if accel.core is None or not hasattr(accel.core, "tensorize"):
        print(f"svgkit runs {accel.DESCRIPTION}: no fast path to check", file=sys.stderr)
        return 2
    warnings.simplefilter("ignore")
    ok = True
    todo = [(n, CORPORA[n]) for n in sorted(CORPORA) if args.only is None or n in args.only]
    todo += [(str(d), (lambda _a, d=d: [(str(p), p.read_bytes()) for p in sorted(d.rglob("*.svg"))]))
             for d in args.corpus]
    for name, get in todo:
        files = get(args)
        if isinstance(files, str):
            print(f"{name}: skipped: {files}")
            continue
        if args.limit:
            files = files[: args.limit]
        ok &= run(name, files, shapes, args.show)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
