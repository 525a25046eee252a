"""The compiled core (svgkit._core) against the pure-Python reference, input by input.

The contract (svgkit/accel.py): identical command streams, coordinates within 1e-9 of
the drawing's size. Run on hand-picked edge cases, every SVG the repository ships, and
property-generated path data, transforms and drawings. CI runs the whole suite a second
time with SVGKIT_PURE_PYTHON=1, so the reference also passes every other test.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import svgkit
from svgkit import accel
from svgkit.pathdata import parse_path
from svgkit.tensors import _pack, _pack_compiled
from svgkit.transform import Affine

from conftest import FIXTURES, svg

ROOT = Path(__file__).resolve().parents[1]
SVG_FILES = sorted({*FIXTURES.rglob("*.svg"), *(ROOT / "examples").rglob("*.svg")})

needs_core = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")


def test_the_core_is_built_unless_the_reference_is_asked_for():
    # pip install -e . compiles it; a silent fallback would hide a broken build.
    if os.environ.get("SVGKIT_PURE_PYTHON", "") in ("", "0"):
        assert accel.ACCELERATED, accel.DESCRIPTION
    else:
        assert not accel.ACCELERATED


def _both(d: str, ctm: Affine = Affine()):
    ref = parse_path(d)
    pts = np.array(ref.coords, dtype=np.float64).reshape(-1, 4, 2)
    if not ctm.is_identity:
        pts = ctm.apply(pts)
    fast = accel.core.parse_path(d, None if ctm.is_identity else tuple(ctm))
    return ref, pts, fast


def _assert_same_path(d: str, ctm: Affine = Affine()) -> None:
    ref, pts, fast = _both(d, ctm)
    assert fast is not None, d
    kinds, coords, subpaths, error = fast
    assert list(kinds) == ref.kinds, d
    assert subpaths == ref.subpaths, d
    assert error == ref.error, d
    got = np.frombuffer(coords, np.float64).reshape(-1, 4, 2)
    scale = max(1.0, float(np.abs(pts[np.isfinite(pts)]).max(initial=0.0)))
    np.testing.assert_allclose(got, pts, rtol=0, atol=1e-9 * scale, err_msg=d)


EDGE_CASES = [
    "", "M", "z", "L10 10", "M0 0", "M0 0 10 10 20 0", "m1 1 2 2 3 3z m4 4 l1 1",
    "M0 0h10v10h-10z", "M0 0H10V10H0Z", "M 10 10 L 20 20 L 30 x 40", "M0 0 L10 0 L 5",
    "M0 0 L10 L5 5", "M0 0 Z 5 5", "M0 0 Z L5 5", "M0 0 zz", "M0 0 L5 5 # 7",
    "M-384.57-515.8.5.5 13.1e-1", "M1e2 1E-2l1e+1-1e1", "M1e 2", "M.5.5.5.5", "M--1 2", "M+.5-.5",
    "M0 0 C0 10 10 10 10 0 S20 -10 20 0 s10 10 20 0", "M0 0 L5 0 S20 -10 20 0",
    "M0 0 Q10 10 20 0 T40 0 t20 0", "M0 0 T10 10", "M0 0 q5 5 10 0 t10 0 T40 0",
    "M0 0 A10 10 0 0 1 20 0", "M0 0 a10 10 0 110-20", "M0 0 a10 10 0 1 1 0 -20",
    "M0 0 A0 5 0 0 1 10 0 A5 5 0 0 1 10 0", "M0 0 A1 1 0 0 1 10 0", "M0 0 A5 5 -30 1 0 10 10",
    "M0 0 A5 5 390 1 0 10 10", "M0 0 A5 5 0 2 0 10 10", "M0 0 A5 5 0 1.5 0 10 10",
    "M0 0 A5 5 0 11", "M0 0 A5 5 0 1 1 10", "M0 0 A5 5 0 1 1", "M0 0 a5 5 0 11.5.5",
    "M0 0 A1e300 1e300 0 0 1 1 1", "M0 0 A1e-200 1e-200 0 0 1 1 1", "M0 0 A5 5 0 0 1 0 0",
    "M0 0 A-5 5 0 0 1 10 0", "M1e999 0 L0 0", "M0 0 L 1e309 -1e309",
    "M0,0,L,10,10", "M0 0\tL\n10\r10\x0b\x0c20 20", "M0 0 L10 10 M20 20 M30 30 L40 40",
    "M0 0 M10 10 L20 20", "M0 0 L10 10 z M 5 5", "M 0 0 m 10 10 z l 5 5",
    "M" + " 1 2" * 300,
]


@needs_core
@pytest.mark.parametrize("d", EDGE_CASES)
def test_edge_cases_match_the_reference(d):
    _assert_same_path(d)
    _assert_same_path(d, Affine(0.5, 0.2, -1.5, 2.0, 3.0, -7.0))


@needs_core
def test_non_ascii_path_data_is_left_to_the_reference():
    # Python's \s and \d are Unicode-aware; the core does not guess.
    assert accel.core.parse_path("M0\u00a00 L1 1", None) is None
    d = svgkit.load(svg('<path d="M0\u00a00 L10\u20030"/>'))
    with accel.reference():
        r = svgkit.load(svg('<path d="M0\u00a00 L10\u20030"/>'))
    assert np.array_equal(d.paths[0].subpaths[0].points, r.paths[0].subpaths[0].points)


_TOKENS = st.one_of(
    st.sampled_from(list("MmZzLlHhVvCcSsQqTtAa")),
    st.sampled_from(["0", "1", "10", "-5", ".5", "1.", "-.25", "1e2", "2E-1", "110", "101", "011",
                     "1e", "x", "#", ",", "  ", "+", "-", ".", "3.5.5", "1e400"]),
    st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: f"{v:.6g}"),
)
_SEPS = st.sampled_from(["", " ", ",", " , ", "\n"])


@st.composite
def path_data(draw):
    parts = [draw(st.sampled_from(["M", "m", "M0 0", "m5 5"]))]
    for _ in range(draw(st.integers(0, 40))):
        parts.append(draw(_SEPS))
        parts.append(draw(_TOKENS))
    return "".join(parts)


_AFFINES = st.builds(Affine, *[st.floats(-100, 100, allow_nan=False)] * 6)


@needs_core
@settings(max_examples=400, deadline=None)
@given(path_data(), _AFFINES)
def test_generated_path_data_matches_the_reference(d, ctm):
    _assert_same_path(d)
    _assert_same_path(d, ctm)


def _assert_same_tensors(t1, t2, size: float) -> None:
    for k, v in t1.as_dict().items():
        w = t2.as_dict()[k]
        if k == "args" and v.dtype.kind == "f":
            np.testing.assert_allclose(v, w, rtol=0, atol=1e-9 * max(size, 1.0), err_msg=k)
        else:
            assert np.array_equal(v, w), k


def _size(d: svgkit.Drawing) -> float:
    bb = d.bbox()
    return max(abs(v) for v in bb) if bb else 1.0


@needs_core
@pytest.mark.parametrize("path", SVG_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_svg_loads_and_tensorizes_the_same(path):
    fast = svgkit.load(path)
    with accel.reference():
        ref = svgkit.load(path)
    assert [p.tag for p in fast.paths] == [p.tag for p in ref.paths]
    assert [str(w) for w in fast.warnings] == [str(w) for w in ref.warnings]
    size = _size(ref)
    for p, q in zip(fast.paths, ref.paths):
        assert p.style == q.style and p.id == q.id and p.classes == q.classes and p.data == q.data
        assert [(len(a), a.closed) for a in p.subpaths] == [(len(b), b.closed) for b in q.subpaths]
        for a, b in zip(p.subpaths, q.subpaths):
            assert np.array_equal(a.kinds, b.kinds)
            np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-9 * size)
    for P, S, quantize in ((64, 64, None), (3, 5, None), (1, 2, None), (8, 16, 256)):
        t1 = fast.to_tensors(P, S, quantize=quantize)
        with accel.reference():
            t2 = ref.to_tensors(P, S, quantize=quantize)
        _assert_same_tensors(t1, t2, size)


@st.composite
def drawings(draw):
    paths = []
    for _ in range(draw(st.integers(0, 6))):
        subs = []
        for _ in range(draw(st.integers(1, 4))):
            n = draw(st.integers(1, 7))
            kinds = np.array(draw(st.lists(st.sampled_from([svgkit.LINE, svgkit.CUBIC]), min_size=n, max_size=n)),
                             dtype=np.uint8)
            pts = np.array(draw(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=8 * n, max_size=8 * n)),
                           dtype=np.float64).reshape(n, 4, 2)
            pts[1:, 0] = pts[:-1, 3]
            lines = kinds == svgkit.LINE
            pts[lines, 1], pts[lines, 2] = pts[lines, 0], pts[lines, 3]
            subs.append(svgkit.Subpath(kinds, pts, draw(st.booleans())))
        paths.append(svgkit.Path(subs))
    return svgkit.Drawing(paths, (0.0, 0.0, 100.0, 100.0), 100.0, 100.0)


@needs_core
@settings(max_examples=300, deadline=None)
@given(drawings(), st.integers(1, 6), st.integers(2, 9), st.sampled_from([None, None, 16]))
def test_packing_generated_drawings_matches_the_reference(d, P, S, quantize):
    if quantize is not None:
        d = d.normalized(box=float(quantize - 1))
    fast = _pack_compiled(d, P, S, quantize)
    ref = _pack(d, P, S, quantize)
    assert fast is not None
    for a, b in zip(fast[:5], ref[:5]):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b)
    assert fast[5] == ref[5]


@needs_core
def test_packing_leaves_subpaths_it_cannot_read_to_the_reference():
    odd = svgkit.Subpath(np.array([1], dtype=np.int64), np.zeros((1, 4, 2)))  # int64 kinds
    d = svgkit.Drawing([svgkit.Path([odd])], (0.0, 0.0, 1.0, 1.0), 1.0, 1.0)
    assert _pack_compiled(d, 2, 4, None) is None
    assert d.to_tensors(2, 4).commands[0].tolist() == [0, 1, 4, 4]


SIMPLE_SHEET = """
path { stroke: red }  .a { fill: blue }  .a.b { fill: green }  #x { stroke-width: 3 }
path.b#x { opacity: 0.5 }  * { stroke-linecap: round }  .b, rect { fill: yellow !important }
circle.a { stroke: none }  .c{fill:#123}
"""
ELEMENTS = ('<path class="a" d="M0 0H1"/><path class="a b" d="M0 0H2"/><path id="x" class="b" d="M0 0H3"/>'
            '<rect class="c a" width="1" height="1"/><circle class="a" r="1"/><path class="  b\ta " d="M0 0H4"/>'
            '<g class="a"><path d="M0 0H5"/></g><path id="y" d="M0 0H6"/>')


def test_the_simple_selector_index_matches_cssselect2():
    fast = svgkit.load(svg(f"<style>{SIMPLE_SHEET}</style>{ELEMENTS}"))
    # A rule that can match nothing but is not simple sends the whole sheet to cssselect2.
    slow = svgkit.load(svg(f"<style>{SIMPLE_SHEET} g > nothing {{ fill: red }}</style>{ELEMENTS}"))
    assert [p.style for p in fast.paths] == [p.style for p in slow.paths]
    assert len(fast.paths) == 8
