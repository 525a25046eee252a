"""svgkit.canonical: DeepSVG's canonical start point, orientation and order."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import svgkit
from svgkit.canonical import canonical_subpath, canonicalize


def _svg(d: str) -> svgkit.Drawing:
    return svgkit.load(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><path d="{d}"/></svg>')


def _segments(sp) -> set:
    """Undirected segments (rounded), the geometry whatever the order and direction."""
    out = set()
    for pts in np.round(sp.points, 6).tolist():
        a, b = tuple(map(tuple, pts)), tuple(map(tuple, pts[::-1]))
        out.add(min(a, b))
    return out


def test_every_start_and_direction_of_a_polygon_gives_one_sequence():
    pts = [(20, 10), (80, 15), (90, 70), (40, 90), (10, 50)]
    variants = []
    for k in range(len(pts)):
        for order in (pts[k:] + pts[:k], (pts[k:] + pts[:k])[::-1]):
            d = "M" + " L".join(f"{x} {y}" for x, y in order) + " Z"
            variants.append(canonicalize(_svg(d)).paths[0].subpaths[0])
    first = variants[0]
    assert first.points[0, 0].tolist() == [20.0, 10.0]  # the top-most point
    assert first.points[0, 3].tolist() == [80.0, 15.0]  # then clockwise on screen
    for v in variants[1:]:
        assert np.allclose(v.points, first.points) and v.kinds.tolist() == first.kinds.tolist()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 100), st.integers(0, 100)), min_size=3, max_size=9, unique=True),
       st.integers(0, 8), st.booleans())
def test_canonical_order_keeps_the_geometry_and_is_idempotent(pts, k, flip):
    k %= len(pts)
    order = pts[k:] + pts[:k]
    if flip:
        order = order[::-1]
    sp = _svg("M" + " L".join(f"{x} {y}" for x, y in order) + " Z").paths[0].subpaths[0]
    c = canonical_subpath(sp)
    closing = [[order[-1], order[-1], order[0], order[0]]]
    explicit = svgkit.Subpath(np.append(sp.kinds, 1).astype(np.uint8), np.concatenate([sp.points, closing]), True)
    zero = {s for s in _segments(explicit) if s[0] == s[3]}
    assert _segments(c) | zero == _segments(explicit) | zero
    assert np.array_equal(canonical_subpath(c).points, c.points)
    assert np.allclose(c.points[-1, 3], c.points[0, 0])  # closed explicitly


def test_curves_are_reversed_with_their_control_points():
    d = canonicalize(_svg("M50 90 C90 90 90 10 50 10 C10 10 10 90 50 90 Z"))
    sp = d.paths[0].subpaths[0]
    assert sp.points[0, 0].tolist() == [50.0, 10.0]
    # Clockwise on screen from the top: the first curve heads right (x grows).
    assert sp.points[0, 1, 0] > 50 and sp.points[0, 3].tolist() == [50.0, 90.0]


def test_open_subpaths_keep_their_direction_and_subpaths_are_sorted():
    d = canonicalize(_svg("M90 90 L80 80 M10 50 L30 50 Z M5 5 L1 1"))
    subs = d.paths[0].subpaths
    assert [s.points[0, 0].tolist() for s in subs] == [[5.0, 5.0], [10.0, 50.0], [90.0, 90.0]]
    assert subs[0].points[0, 3].tolist() == [1.0, 1.0] and not subs[0].closed  # open: as drawn


def test_glyph_outlines_of_two_orders_tensorize_alike():
    a = _svg("M10 90 L10 10 L30 10 L30 90 Z")       # counter-clockwise on screen from bottom-left
    b = _svg("M30 10 L30 90 L10 90 L10 10 Z")       # clockwise from top-right
    ta, tb = canonicalize(a).to_tensors(4, 16), canonicalize(b).to_tensors(4, 16)
    assert np.array_equal(ta.commands, tb.commands) and np.allclose(ta.args, tb.args)
