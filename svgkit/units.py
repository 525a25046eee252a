"""Lengths with units -> user units (px), at 96 dpi as CSS defines.

Relative units need context: ``em``/``ex`` the font size, ``%`` the viewport size along
the axis the attribute measures (``"x"``, ``"y"``, or ``"xy"`` for the normalized
diagonal that radii and stroke widths use, per SVG 2 section 8.9).
"""

from __future__ import annotations

import math

from .lexer import length

#: px per unit at 96 dpi (CSS Values 4, absolute lengths).
ABSOLUTE_UNITS: dict[str, float] = {
    "": 1.0,
    "px": 1.0,
    "pt": 96.0 / 72.0,
    "pc": 16.0,
    "mm": 96.0 / 25.4,
    "cm": 96.0 / 2.54,
    "in": 96.0,
}


def to_user(
    text: str | None,
    *,
    axis: str = "xy",
    viewport: tuple[float, float] = (100.0, 100.0),
    font_size: float = 16.0,
    default: float | None = None,
) -> float | None:
    """Convert a length attribute to user units.

    Parameters
    ----------
    text : the attribute value, or None when absent.
    axis : ``"x"``, ``"y"`` or ``"xy"``: what a percentage is relative to.
    viewport : (width, height) of the nearest viewport, user units.
    font_size : the computed font size in px, for ``em`` (``ex`` is half of it).
    default : returned when the value is absent or invalid.

    >>> to_user("1in")
    96.0
    >>> to_user("50%", axis="x", viewport=(200, 100))
    100.0
    >>> to_user("bogus", default=0.0)
    0.0
    """
    if text is None:
        return default
    if "_" not in text:  # float() would read "1_0"
        try:
            v = float(text)  # the common case, a bare number, skips the regex
        except ValueError:
            pass
        else:
            return v if v - v == 0.0 else default  # float() also reads "nan" and "inf"
    parsed = length(text)
    if parsed is None:
        return default
    value, unit = parsed
    scale = ABSOLUTE_UNITS.get(unit)
    if scale is not None:
        return value * scale
    if unit == "%":
        w, h = viewport
        if axis == "x":
            ref = w
        elif axis == "y":
            ref = h
        else:
            ref = math.sqrt((w * w + h * h) / 2.0)
        return value * ref / 100.0
    if unit == "em":
        return value * font_size
    if unit == "ex":
        return value * font_size / 2.0
    if unit == "rem":
        return value * 16.0
    # Q and the font- and viewport-relative units of CSS Values 4 (ch, vw, vmin...) are not
    # accepted in SVG attributes by resvg or cairosvg; they are invalid here too.
    return default
