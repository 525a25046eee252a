"""Coordinate frames of a scene and the maps between them.

- **city frame**: the dataset's map frame, metres, x east-ish, y north-ish (right-handed).
- **focal frame**: origin at the focal agent's last observed position, +x along its
  heading, +y to its left, metres (the frame the model works in).
- **SVG user space** of a scene file: the focal frame with y flipped (SVG is y-down), so
  the agent drives to the right and its left is up on screen; 1 user unit = 1 metre.

``city_to_svg(origin, heading)`` is the affine map city -> SVG user space:

    svg = F R(-heading) (city - origin),   F = diag(1, -1)

It is stored in every scene file as ``data-city-to-svg="a b c d e f"`` (SVG matrix order).
Headings are radians, counter-clockwise from the city +x axis.
"""

from __future__ import annotations

import math

import numpy as np

from ..transform import Affine


def city_to_svg(origin: tuple[float, float], heading: float) -> Affine:
    """The map from city coordinates to a scene's SVG user space (see the module docstring)."""
    c, s = math.cos(heading), math.sin(heading)
    ox, oy = origin
    # Rows of F R(-h): (c, s) and (s, -c).
    return Affine(c, s, s, -c, -(c * ox + s * oy), -(s * ox - c * oy))


def svg_to_focal() -> Affine:
    """SVG user space -> focal frame: just the y flip."""
    return Affine(1.0, 0.0, 0.0, -1.0, 0.0, 0.0)


def heading_from_track(xy: np.ndarray, min_step: float = 0.5) -> float | None:
    """Heading at the last point of ``xy`` ([T, 2], city frame): the direction from the most
    recent earlier point at least ``min_step`` metres away. None when the track never moves
    that far (a parked car has no heading from positions alone).
    """
    if len(xy) < 2:
        return None
    last = xy[-1]
    d = np.hypot(*(last - xy[:-1]).T)
    far = np.nonzero(d >= min_step)[0]
    if len(far) == 0:
        return None
    dx, dy = last - xy[far[-1]]
    return math.atan2(dy, dx)
