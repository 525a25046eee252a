"""Clipping paths to a convex polygon (a viewport: nested ``svg``, used ``symbol``/``svg``).

A viewport with ``overflow: hidden`` (the default) clips what it holds. Where content
reaches outside, each path is cut against the viewport's edges one half-plane at a time
(Sutherland-Hodgman, on curves):

- every segment is split where it crosses the edge line (roots of a cubic in t);
- pieces inside are kept as they are;
- for the fill, a piece outside is replaced by a straight line between its end points
  projected onto the edge. For every point strictly inside, the winding number is
  unchanged (the outside excursion is moved onto the edge without crossing the point),
  so the clipped fill is exact under both fill rules;
- for the stroke, pieces outside are dropped and the subpath is broken there. This is
  exact except within half a stroke width of the edge, where the original's stroke is
  cut by the edge and this one ends in its caps.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .drawing import Path, Subpath
from .pathdata import LINE

_EPS = 1e-12


def _crossings(d: np.ndarray, kind: int) -> list[float]:
    """Parameters in (0, 1) where the signed distances ``d`` [4] of a segment's points change sign."""
    if kind == LINE:
        a, b = d[0], d[3]
        if (a < 0) != (b < 0) and a != b:
            t = a / (a - b)
            return [t] if _EPS < t < 1 - _EPS else []
        return []
    # Bernstein -> power basis of the cubic s(t) = n . B(t) - c.
    p0, p1, p2, p3 = d
    coef = [-p0 + 3 * p1 - 3 * p2 + p3, 3 * p0 - 6 * p1 + 3 * p2, -3 * p0 + 3 * p1, p0]
    if max(abs(v) for v in coef[:3]) < _EPS * max(1.0, abs(p0)):
        return []
    roots = np.roots(coef)
    out = sorted(float(r.real) for r in roots if abs(r.imag) < 1e-9 and _EPS < r.real < 1 - _EPS)
    return out


def _split(pts: np.ndarray, kind: int, ts: list[float]) -> list[np.ndarray]:
    """Split a segment [4, 2] at increasing parameters ts (de Casteljau for cubics)."""
    pieces = []
    rest = pts
    prev = 0.0
    for t in ts:
        u = (t - prev) / (1 - prev)
        if kind == LINE:
            m = rest[0] + u * (rest[3] - rest[0])
            pieces.append(np.array([rest[0], rest[0], m, m]))
            rest = np.array([m, m, rest[3], rest[3]])
        else:
            a, b, c, d = rest
            ab, bc, cd = a + u * (b - a), b + u * (c - b), c + u * (d - c)
            abc, bcd = ab + u * (bc - ab), bc + u * (cd - bc)
            m = abc + u * (bcd - abc)
            pieces.append(np.array([a, ab, abc, m]))
            rest = np.array([m, bcd, cd, d])
        prev = t
    pieces.append(rest)
    return pieces


def _project(p: np.ndarray, n: np.ndarray, c: float, nn: float) -> np.ndarray:
    """p if it is inside n . p >= c, else its projection onto the edge (exact for axis-aligned edges)."""
    d = float(p @ n - c)
    if d >= 0:
        return p
    if n[1] == 0:
        return np.array([c / n[0], p[1]])
    if n[0] == 0:
        return np.array([p[0], c / n[1]])
    return p - d * n / nn


def _line(a: np.ndarray, b: np.ndarray) -> tuple[int, np.ndarray]:
    return LINE, np.array([a, a, b, b])


def _clip_half(segs: list[tuple[int, np.ndarray]], n: np.ndarray, c: float, closed: bool, fill: bool):
    """Clip one subpath (list of (kind, [4, 2])) to the half-plane n . p >= c.

    Returns a list of subpaths (each a (segments, closed) pair): one for the fill, or the
    inside runs for the stroke.
    """
    nn = float(n @ n)
    inside: list[tuple[int, np.ndarray, bool]] = []
    for kind, pts in segs:
        d = pts @ n - c
        ts = _crossings(d, kind)
        for piece in _split(pts, kind, ts) if ts else [pts]:
            mid = 0.125 * piece[0] + 0.375 * piece[1] + 0.375 * piece[2] + 0.125 * piece[3]
            inside.append((kind, piece, float(mid @ n - c) >= 0.0))
    if all(k for _, _, k in inside):
        return [(segs, closed)]
    if not any(k for _, _, k in inside):
        return []
    if fill:
        out = []
        for kind, piece, keep in inside:
            if keep:
                out.append((kind, piece))
            else:
                out.append(_line(_project(piece[0], n, c, nn), _project(piece[3], n, c, nn)))
        # Projected ends meet their neighbours up to rounding; make the chain exactly continuous.
        chain = [out[0]]
        for kind, pts in out[1:]:
            prev_end = chain[-1][1][3]
            if not np.array_equal(prev_end, pts[0]):
                pts = pts.copy()
                pts[0] = prev_end
                if kind == LINE:
                    pts[1] = prev_end
            chain.append((kind, pts))
        chain = [(k, p) for k, p in chain if not (k == LINE and np.array_equal(p[0], p[3]))]
        return [(chain, True)] if chain else []
    runs, cur = [], []
    for kind, piece, keep in inside:
        if keep:
            cur.append((kind, piece))
        elif cur:
            runs.append((cur, False))
            cur = []
    if cur:
        if closed and runs and inside[0][2]:
            runs[0] = (cur + runs[0][0], False)  # the run through the start point is one run
        else:
            runs.append((cur, False))
    return runs


def _to_subpath(segs, closed: bool) -> Subpath:
    kinds = np.array([k for k, _ in segs], dtype=np.uint8)
    pts = np.array([p for _, p in segs], dtype=np.float64).reshape(-1, 4, 2)
    return Subpath(kinds, pts, closed)


def clip_to_polygon(path: Path, polygon: np.ndarray) -> list[Path] | None:
    """Clip a path to a convex polygon ([k, 2], either orientation, user units).

    Returns None when the path lies inside (every control point is, so the curves are),
    else zero, one or two paths: the clipped fill and, for a stroked path, the clipped
    stroke as a separate path (their clipped geometries differ; see the module docstring).
    """
    poly = np.asarray(polygon, dtype=np.float64)
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if area == 0:
        return []
    edges = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        e = b - a
        n = np.array([-e[1], e[0]]) if area > 0 else np.array([e[1], -e[0]])
        edges.append((n, float(n @ a)))
    allp = np.concatenate([sp.points.reshape(-1, 2) for sp in path.subpaths])
    scale = max(1.0, float(np.abs(allp).max()))
    if all(float((allp @ n - c).min()) >= -1e-12 * scale * float(np.sqrt(n @ n)) for n, c in edges):
        return None
    st = path.style
    out = []
    for fill in (True, False):
        if fill and st.fill == "none":
            continue
        if not fill and (st.stroke == "none" or st.stroke_width <= 0):
            continue
        subs: list[tuple[list, bool]] = []
        for sp in path.subpaths:
            segs = [(int(k), p) for k, p in zip(sp.kinds, sp.points)]
            closed = sp.closed or fill  # a fill closes every subpath
            start, end = sp.points[0, 0], sp.points[-1, 3]
            if closed and not np.array_equal(start, end):
                segs.append(_line(end, start))  # the closing side is clipped like any other
            subs.append((segs, closed))
        for n, c in edges:
            subs = [r for segs, closed in subs for r in _clip_half(segs, n, c, closed, fill)]
        subpaths = [_to_subpath(segs, closed) for segs, closed in subs if segs]
        if not subpaths:
            continue
        if fill:
            style = replace(st, stroke="none") if st.stroke != "none" else st
        else:
            style = replace(st, fill="none")
        out.append(replace(path, subpaths=subpaths, style=style))
    return out
