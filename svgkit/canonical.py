"""DeepSVG's canonical order of a drawing's geometry: the same shape, the same command sequence.

Two fonts (or icon sets) draw an ``H`` with identical outlines that start at different
corners and run in opposite directions; a sequence model then sees two unrelated command
lists. DeepSVG (Carlier et al. 2020, ``SVG.canonicalize``) removes that freedom before
encoding, and so does :func:`canonicalize`:

1. every **closed** subpath starts at its top-left-most segment start point (smallest y,
   then smallest x; SVG y-down user space), its implied closing line made explicit first;
2. every closed subpath runs **clockwise on screen** (positive shoelace area of its segment
   end points in y-down coordinates); open subpaths keep their direction, which means
   something for them (a lane centerline's travel direction, a stroke's start);
3. the subpaths of each path, and then the paths, are sorted by their start point (y, then x).

The geometry (the set of points drawn) is unchanged, but fill semantics are not: a hole
drawn counter-clockwise under the ``nonzero`` rule stops being a hole once every contour is
clockwise, and sorting paths changes their painting order. Use it for model inputs, not for
rendering.

>>> import svgkit
>>> d = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
...                 '<path d="M10 10 L0 10 L0 0 L10 0 Z"/></svg>')
>>> sp = canonicalize(d).paths[0].subpaths[0]
>>> sp.points[:, 0].tolist()   # starts top-left (0, 0), then clockwise on screen: right first
[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .drawing import Drawing, Path, Subpath
from .pathdata import LINE

_CLOSE_EPS = 1e-9  # relative to the subpath's size: an end this close to the start is closed


def _explicit_close(sp: Subpath) -> Subpath:
    """A closed subpath whose last segment ends exactly at its start (the closing line made real)."""
    start, end = sp.points[0, 0], sp.points[-1, 3]
    size = float(np.ptp(sp.points.reshape(-1, 2), axis=0).max()) or 1.0
    if np.abs(end - start).max() <= _CLOSE_EPS * size:
        pts = sp.points.copy()
        pts[-1, 3] = start
        return Subpath(sp.kinds.copy(), pts, True)
    line = np.array([[end, end, start, start]], dtype=np.float64)
    return Subpath(np.append(sp.kinds, np.uint8(LINE)).astype(sp.kinds.dtype), np.concatenate([sp.points, line]), True)


def _reversed(sp: Subpath) -> Subpath:
    """The same closed curve traversed backwards: segments in reverse order, each reversed."""
    return Subpath(sp.kinds[::-1].copy(), sp.points[::-1, ::-1].copy(), sp.closed)


def _signed_area(sp: Subpath) -> float:
    """Shoelace area of the segment end points (control points included, a close enough
    polygon for the sign): positive = clockwise on screen in y-down coordinates."""
    p = sp.points.reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def canonical_subpath(sp: Subpath) -> Subpath:
    """One subpath in canonical order (closed: clockwise from its top-left point; open: as is)."""
    if not sp.closed or len(sp) == 0:
        return sp
    sp = _explicit_close(sp)
    if _signed_area(sp) < 0:
        sp = _reversed(sp)
    starts = sp.points[:, 0]
    k = int(np.lexsort((starts[:, 0], starts[:, 1]))[0])  # smallest y, then smallest x
    if k:
        sp = Subpath(np.roll(sp.kinds, -k), np.roll(sp.points, -k, axis=0), True)
    return sp


def _key(start: np.ndarray) -> tuple[float, float]:
    return float(start[1]), float(start[0])


def canonicalize(d: Drawing) -> Drawing:
    """``d`` in DeepSVG's canonical order (see the module docstring); styles kept per path."""
    paths: list[Path] = []
    for p in d.paths:
        subs = sorted((canonical_subpath(sp) for sp in p.subpaths), key=lambda s: _key(s.points[0, 0]))
        paths.append(replace(p, subpaths=subs))
    paths.sort(key=lambda p: _key(p.subpaths[0].points[0, 0]) if p.subpaths else (np.inf, np.inf))
    return replace(d, paths=paths)
