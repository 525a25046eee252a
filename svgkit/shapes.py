"""Basic shapes -> path data, with the spec's edge cases (SVG 2 chapter 10).

Each function takes already-resolved numbers in user units and returns
:class:`~svgkit.pathdata.PathData` (empty when the shape renders nothing):

    <rect width="0" height="10"/>     zero width or height: not rendered
    <rect rx="5" width="20" .../>     ry missing: ry = rx ("auto"); both clamped to half the size
    <circle r="-1"/>                  negative or zero radius: not rendered
    <polyline points="0 0 10"/>       odd coordinate count: the last one is dropped
"""

from __future__ import annotations

import math

from .curves import arc_to_cubics
from .pathdata import CUBIC, LINE, PathData

# Handle length of a quarter circle as one cubic (k = 4/3 tan(pi/8)).
_K = 4.0 / 3.0 * math.tan(math.pi / 8.0)


def _line(out: PathData, x0: float, y0: float, x1: float, y1: float) -> None:
    out.kinds.append(LINE)
    out.coords.extend((x0, y0, x0, y0, x1, y1, x1, y1))


def _arc(out: PathData, x0, y0, rx, ry, x1, y1) -> None:
    for seg in arc_to_cubics(x0, y0, rx, ry, 0.0, False, True, x1, y1) or ():
        out.kinds.append(CUBIC)
        out.coords.extend(seg)


def rect(x: float, y: float, width: float, height: float, rx: float | None, ry: float | None) -> PathData:
    """A rectangle, clockwise from the top-left (after the corner), optionally rounded."""
    out = PathData()
    if not (width > 0 and height > 0):
        return out
    if rx is None or rx < 0:
        rx = ry if ry is not None and ry >= 0 else 0.0
    if ry is None or ry < 0:
        ry = rx
    rx, ry = min(rx, width / 2), min(ry, height / 2)
    x1, y1 = x + width, y + height
    if rx <= 0 or ry <= 0:
        _line(out, x, y, x1, y)
        _line(out, x1, y, x1, y1)
        _line(out, x1, y1, x, y1)  # Z draws the fourth side
    else:
        # Sides of zero length (rx = width / 2) are left out: the corners meet.
        if x + rx < x1 - rx:
            _line(out, x + rx, y, x1 - rx, y)
        _arc(out, x1 - rx, y, rx, ry, x1, y + ry)
        if y + ry < y1 - ry:
            _line(out, x1, y + ry, x1, y1 - ry)
        _arc(out, x1, y1 - ry, rx, ry, x1 - rx, y1)
        if x + rx < x1 - rx:
            _line(out, x1 - rx, y1, x + rx, y1)
        _arc(out, x + rx, y1, rx, ry, x, y1 - ry)
        if y + ry < y1 - ry:
            _line(out, x, y1 - ry, x, y + ry)
        _arc(out, x, y + ry, rx, ry, x + rx, y)
    out.subpaths.append((0, True))
    return out


def ellipse(cx: float, cy: float, rx: float, ry: float) -> PathData:
    """An ellipse as four quarter cubics, starting at (cx + rx, cy) and going clockwise on screen."""
    out = PathData()
    if not (rx > 0 and ry > 0):
        return out
    kx, ky = _K * rx, _K * ry
    pts = [(cx + rx, cy), (cx, cy + ry), (cx - rx, cy), (cx, cy - ry), (cx + rx, cy)]
    # Tangent direction at each of the four points, clockwise in y-down space.
    tan = [(0.0, ky), (-kx, 0.0), (0.0, -ky), (kx, 0.0), (0.0, ky)]
    for i in range(4):
        (x0, y0), (x3, y3) = pts[i], pts[i + 1]
        (tx0, ty0), (tx3, ty3) = tan[i], tan[i + 1]
        out.kinds.append(CUBIC)
        out.coords.extend((x0, y0, x0 + tx0, y0 + ty0, x3 - tx3, y3 - ty3, x3, y3))
    out.subpaths.append((0, True))
    return out


def line(x1: float, y1: float, x2: float, y2: float) -> PathData:
    """One open line segment (a zero-length line is kept: round caps draw a dot)."""
    out = PathData()
    _line(out, x1, y1, x2, y2)
    out.subpaths.append((0, False))
    return out


def poly(points: list[float], closed: bool) -> PathData:
    """A polyline or polygon from a flat coordinate list; fewer than two points draw nothing."""
    out = PathData()
    n = len(points) // 2
    if n < 2:
        return out
    for i in range(n - 1):
        _line(out, points[2 * i], points[2 * i + 1], points[2 * i + 2], points[2 * i + 3])
    out.subpaths.append((0, closed))
    return out
