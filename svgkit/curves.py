"""Exact quadratic -> cubic conversion and elliptical arc -> cubic approximation.

Arcs are split into pieces of at most 90 degrees, each a cubic with the standard
``k = 4/3 tan(theta/4)`` handles. For a 90 degree piece the largest radial deviation
from the true ellipse is :data:`ARC_MAX_RELATIVE_ERROR` times the larger radius
(about 0.027 %: 0.27 px on a 1000 px circle); smaller pieces are far closer. The
error is measured in ``tests/test_curves.py``.
"""

from __future__ import annotations

import math

#: Maximum radial error of one 90-degree cubic arc piece, relative to the larger radius.
#: For the unit circle: sqrt((1 - 0.75 k^2)^2 ... ) - 1 at t = 1/2, i.e. 2.725e-4.
ARC_MAX_RELATIVE_ERROR = 2.73e-4

_HALF_PI = math.pi / 2


def quad_to_cubic(x0: float, y0: float, qx: float, qy: float, x3: float, y3: float) -> tuple[float, ...]:
    """The cubic that traces exactly the quadratic (x0,y0)-(qx,qy)-(x3,y3): 8 floats p0 c1 c2 p3."""
    return (
        x0, y0,
        x0 + 2.0 / 3.0 * (qx - x0), y0 + 2.0 / 3.0 * (qy - y0),
        x3 + 2.0 / 3.0 * (qx - x3), y3 + 2.0 / 3.0 * (qy - y3),
        x3, y3,
    )


def arc_to_cubics(
    x1: float, y1: float, rx: float, ry: float, phi_deg: float,
    large_arc: bool, sweep: bool, x2: float, y2: float,
) -> list[tuple[float, ...]] | None:
    """Convert an SVG elliptical arc to cubics (each 8 floats p0 c1 c2 p3), in the same space.

    Follows SVG 2 appendix B.2.5 (out-of-range radii): equal end points give ``[]``
    (the arc is omitted), a zero radius gives ``None`` (the caller draws a line), and
    so do radii so large that the arc is straight to double precision; radii too small
    to reach the end point are scaled up.

    >>> arc_to_cubics(0, 0, 0, 5, 0, False, True, 10, 0) is None
    True
    >>> len(arc_to_cubics(0, 0, 5, 5, 0, False, True, 10, 0))  # a half circle
    2
    """
    if x1 == x2 and y1 == y2:
        return []
    rx, ry = abs(rx), abs(ry)
    if rx == 0.0 or ry == 0.0:
        return None
    phi = math.radians(phi_deg % 360.0)
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    dx, dy = (x1 - x2) / 2.0, (y1 - y2) / 2.0
    x1p = cos_phi * dx + sin_phi * dy
    y1p = -sin_phi * dx + cos_phi * dy
    # Ratios first, so radii of 1e-200 or 1e200 neither underflow nor overflow when squared.
    qx, qy = x1p / rx, y1p / ry
    root_lam = math.hypot(qx, qy)  # hypot: no overflow for radii of 1e-200
    if root_lam < 1e-12:
        # Radii over 1e12 times the half chord: the arc is straight to double precision
        # (sagitta / chord < 1e-12), and its centre is too far away to compute points from.
        return None
    if root_lam > 1.0:
        s = root_lam
        rx, ry, qx, qy = rx * s, ry * s, qx / s, qy / s
    lam = min(1.0, root_lam * root_lam)
    # SVG 2 B.2.4 (F.6.5.2) with numerator and denominator divided by rx^2 ry^2.
    coef = math.sqrt(max(0.0, (1.0 - lam) / lam))
    if large_arc == sweep:
        coef = -coef
    cxp = coef * qy * rx
    cyp = -coef * qx * ry
    cx = cos_phi * cxp - sin_phi * cyp + (x1 + x2) / 2.0
    cy = sin_phi * cxp + cos_phi * cyp + (y1 + y2) / 2.0
    ux, uy = qx - cxp / rx, qy - cyp / ry
    vx, vy = -qx - cxp / rx, -qy - cyp / ry
    theta1 = math.atan2(uy, ux)
    dtheta = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
    if not sweep and dtheta > 0:
        dtheta -= 2 * math.pi
    elif sweep and dtheta < 0:
        dtheta += 2 * math.pi
    n = max(1, math.ceil(abs(dtheta) / _HALF_PI - 1e-9))
    delta = dtheta / n
    k = 4.0 / 3.0 * math.tan(delta / 4.0)
    # Unit-circle points mapped onto the rotated ellipse.
    a, b, c, d = rx * cos_phi, rx * sin_phi, -ry * sin_phi, ry * cos_phi
    out: list[tuple[float, ...]] = []
    t0 = theta1
    ct0, st0 = math.cos(t0), math.sin(t0)
    px, py = x1, y1
    for i in range(n):
        t1 = theta1 + (i + 1) * delta
        ct1, st1 = math.cos(t1), math.sin(t1)
        e1x, e1y = ct0 - k * st0, st0 + k * ct0
        e2x, e2y = ct1 + k * st1, st1 - k * ct1
        if i == n - 1:
            qx, qy = x2, y2  # land exactly on the requested end point
        else:
            qx, qy = cx + a * ct1 + c * st1, cy + b * ct1 + d * st1
        out.append((
            px, py,
            cx + a * e1x + c * e1y, cy + b * e1x + d * e1y,
            cx + a * e2x + c * e2y, cy + b * e2x + d * e2y,
            qx, qy,
        ))
        px, py, ct0, st0 = qx, qy, ct1, st1
    return out
