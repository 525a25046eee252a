"""2-D affine transforms: the ``transform`` attribute, ``transform-origin`` and viewBox mapping.

An :class:`Affine` ``(a, b, c, d, e, f)`` is the SVG matrix

    | a c e |
    | b d f |
    | 0 0 1 |

mapping ``(x, y)`` to ``(a x + c y + e, b x + d y + f)``. Composition reads like
matrix products: ``p @ q`` maps by ``q`` first, then ``p``. Angles are degrees; in
SVG's y-down user space a positive ``rotate`` turns clockwise on screen.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

from .lexer import numbers


class Affine(NamedTuple):
    """An affine map of the plane; see the module docstring for the layout and order."""

    a: float = 1.0
    b: float = 0.0
    c: float = 0.0
    d: float = 1.0
    e: float = 0.0
    f: float = 0.0

    def __matmul__(self, other: "Affine") -> "Affine":  # type: ignore[override]
        a1, b1, c1, d1, e1, f1 = self
        a2, b2, c2, d2, e2, f2 = other
        return Affine(
            a1 * a2 + c1 * b2,
            b1 * a2 + d1 * b2,
            a1 * c2 + c1 * d2,
            b1 * c2 + d1 * d2,
            a1 * e2 + c1 * f2 + e1,
            b1 * e2 + d1 * f2 + f1,
        )

    @staticmethod
    def translate(tx: float, ty: float = 0.0) -> "Affine":
        return Affine(1.0, 0.0, 0.0, 1.0, tx, ty)

    @staticmethod
    def scale(sx: float, sy: float | None = None) -> "Affine":
        return Affine(sx, 0.0, 0.0, sx if sy is None else sy, 0.0, 0.0)

    @staticmethod
    def rotate(degrees: float, cx: float = 0.0, cy: float = 0.0) -> "Affine":
        t = math.radians(degrees)
        cos, sin = math.cos(t), math.sin(t)
        r = Affine(cos, sin, -sin, cos, 0.0, 0.0)
        if cx or cy:
            return Affine.translate(cx, cy) @ r @ Affine.translate(-cx, -cy)
        return r

    @property
    def is_identity(self) -> bool:
        return self == IDENTITY

    @property
    def determinant(self) -> float:
        return self.a * self.d - self.b * self.c

    @property
    def is_conformal(self) -> bool:
        """True when the map keeps angles and scales uniformly (no skew, equal axis scales)."""
        a, b, c, d = self.a, self.b, self.c, self.d
        n1, n2 = a * a + b * b, c * c + d * d
        tol = 1e-9 * max(n1, n2, 1e-300)
        return abs(n1 - n2) <= tol and abs(a * c + b * d) <= tol

    @property
    def mean_scale(self) -> float:
        """sqrt(|det|): the factor a stroke width is scaled by under this map."""
        return math.sqrt(abs(self.determinant))

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map an array ``[..., 2]`` of points (not vectors); returns a new float64 array."""
        a, b, c, d, e, f = self
        out = np.empty(points.shape, dtype=np.float64)
        x = points[..., 0]
        y = points[..., 1]
        # An infinite coordinate (1e309 in the file) comes out NaN or infinite, as it should: the
        # tensorizer names the file and refuses it; numpy's warning would only repeat that.
        with np.errstate(invalid="ignore", over="ignore"):
            out[..., 0] = a * x + c * y + e
            out[..., 1] = b * x + d * y + f
        return out

    def inverse(self) -> "Affine":
        det = self.determinant
        if det == 0:
            raise ZeroDivisionError("singular transform")
        a, b, c, d, e, f = self
        return Affine(d / det, -b / det, -c / det, a / det, (c * f - d * e) / det, (b * e - a * f) / det)


IDENTITY = Affine()

_FUNC = re.compile(r"\s*,?\s*([a-zA-Z]+)\s*\(([^)]*)\)")
_ARITY = {
    "matrix": (6,),
    "translate": (1, 2),
    "scale": (1, 2),
    "rotate": (1, 3),
    "skewX": (1,),
    "skewY": (1,),
}


def parse_transform(text: str) -> Affine | None:
    """Parse a transform list; ``None`` when it is invalid (the attribute is then ignored).

    >>> parse_transform("translate(-384.57-515.8)")
    Affine(a=1.0, b=0.0, c=0.0, d=1.0, e=-384.57, f=-515.8)
    >>> parse_transform("rotate(90 10 10)").apply(np.array([10.0, 0.0])).round(9).tolist()
    [20.0, 10.0]
    >>> parse_transform("scale(") is None
    True
    """
    result = IDENTITY
    pos = 0
    text = text.strip()
    n = len(text)
    while pos < n:
        m = _FUNC.match(text, pos)
        if m is None:
            return None
        name, args = m.group(1), numbers(m.group(2))
        if args is None or name not in _ARITY or len(args) not in _ARITY[name]:
            return None
        if name == "matrix":
            t = Affine(*args)
        elif name == "translate":
            t = Affine.translate(args[0], args[1] if len(args) == 2 else 0.0)
        elif name == "scale":
            t = Affine.scale(args[0], args[1] if len(args) == 2 else None)
        elif name == "rotate":
            t = Affine.rotate(*args) if len(args) == 3 else Affine.rotate(args[0])
        elif name == "skewX":
            t = Affine(1.0, 0.0, math.tan(math.radians(args[0])), 1.0, 0.0, 0.0)
        else:
            t = Affine(1.0, math.tan(math.radians(args[0])), 0.0, 1.0, 0.0, 0.0)
        result = result @ t
        pos = m.end()
        while pos < n and text[pos] in " \t\r\n,":
            pos += 1
    return result


_CSS_UNIT = re.compile(r"(" + r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?" + r")(px|deg|rad|grad|turn)\b")
_CSS_FACTOR = {"px": 1.0, "deg": 1.0, "rad": 180.0 / math.pi, "grad": 0.9, "turn": 360.0}
_CSS_FUNC = re.compile(r"(translateX|translateY|scaleX|scaleY|skew)\s*\(([^)]*)\)")


def _css_func(m: re.Match) -> str:
    name, args = m.group(1), m.group(2)
    if name == "translateX":
        return f"translate({args} 0)"
    if name == "translateY":
        return f"translate(0 {args})"
    if name == "scaleX":
        return f"scale({args} 1)"
    if name == "scaleY":
        return f"scale(1 {args})"
    vals = numbers(args) or [0.0]
    ax, ay = vals[0], vals[1] if len(vals) > 1 else 0.0
    return f"matrix(1 {math.tan(math.radians(ay))} {math.tan(math.radians(ax))} 1 0 0)"


def parse_css_transform(text: str) -> Affine | None:
    """The CSS ``transform`` property (``style="transform: rotate(45deg) translateX(10px)"``).

    CSS Transforms 1 functions with units (px; deg, rad, grad, turn) become their SVG
    equivalents; ``none`` is the identity.

    >>> parse_css_transform("translateX(10px) scale(2)")
    Affine(a=2.0, b=0.0, c=0.0, d=2.0, e=10.0, f=0.0)
    """
    text = text.strip()
    if text == "none":
        return IDENTITY
    text = _CSS_UNIT.sub(lambda m: repr(float(m.group(1)) * _CSS_FACTOR[m.group(2)]), text)
    return parse_transform(_CSS_FUNC.sub(_css_func, text))


_ALIGN = {
    "none", "xMinYMin", "xMidYMin", "xMaxYMin", "xMinYMid", "xMidYMid",
    "xMaxYMid", "xMinYMax", "xMidYMax", "xMaxYMax",
}


def parse_viewbox(text: str | None) -> tuple[float, float, float, float] | None:
    """``"min-x min-y width height"``; None if absent or invalid (negative or zero size disables it)."""
    if text is None:
        return None
    vals = numbers(text)
    if vals is None or len(vals) != 4 or vals[2] <= 0 or vals[3] <= 0:
        return None
    return vals[0], vals[1], vals[2], vals[3]


def viewbox_transform(
    viewbox: tuple[float, float, float, float],
    width: float,
    height: float,
    preserve_aspect_ratio: str | None = None,
    x: float = 0.0,
    y: float = 0.0,
) -> Affine:
    """The map from viewBox coordinates to the viewport ``(x, y, width, height)``.

    Implements every ``preserveAspectRatio`` value (SVG 2 section 8.8), ``meet`` by default;
    an invalid value falls back to ``xMidYMid meet`` as the spec says.

    >>> viewbox_transform((0, 0, 10, 20), 100, 100, "xMinYMin meet")
    Affine(a=5.0, b=0.0, c=0.0, d=5.0, e=0.0, f=0.0)
    """
    vx, vy, vw, vh = viewbox
    align, slice_ = "xMidYMid", False
    if preserve_aspect_ratio:
        parts = preserve_aspect_ratio.split()
        if parts and parts[0] == "defer":
            parts = parts[1:]
        if parts and parts[0] in _ALIGN and (len(parts) == 1 or parts[1] in ("meet", "slice")) and len(parts) <= 2:
            align = parts[0]
            slice_ = len(parts) == 2 and parts[1] == "slice"
    sx, sy = width / vw, height / vh
    if align == "none":
        return Affine(sx, 0.0, 0.0, sy, x - vx * sx, y - vy * sy)
    s = max(sx, sy) if slice_ else min(sx, sy)
    tx, ty = x - vx * s, y - vy * s
    extra_w, extra_h = width - vw * s, height - vh * s
    if "xMid" in align:
        tx += extra_w / 2
    elif "xMax" in align:
        tx += extra_w
    if "YMid" in align:
        ty += extra_h / 2
    elif "YMax" in align:
        ty += extra_h
    return Affine(s, 0.0, 0.0, s, tx, ty)
