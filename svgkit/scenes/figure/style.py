"""The figure's look, and how its elements are written: colors, line widths and font sizes in
output pixels, numbers with :data:`DECIMALS` decimals, path data, text with a halo."""

from __future__ import annotations

import numpy as np

from ...xmlwrite import Raw, element, number, start_tag

FONT = "sans-serif"
BACKGROUND = "#ffffff"
DRIVABLE = "#e9ecef"
CROSSWALK_FILL = "#dee2e6"
CROSSWALK_STROKE = "#c4cad0"
BOUNDARY = "#a5aeb8"
CENTERLINE = "#b4bcc5"
CENTERLINE_SPARSE = "#9aa5b1"  # when the map has centerlines only
ATTENTION = "#343a40"   # lanes drawn by attention weight
OTHER = "#868e96"
AV = "#2f9e44"
FOCAL = "#1c7ed6"
TRUTH = "#e03131"
TEXT = "#212529"
CAPTION = "#6c757d"
#: Mode colors, highest probability first: none of them is near the focal blue, the
#: ground-truth red, the AV green or the agents' grey.
PREDICTION_COLORS = ("#f08c00", "#ae3ec9", "#1098ad", "#d6336c", "#8d6e63", "#94a100",
                     "#5f3dc4", "#e8590c")

ATTENTION_FLOOR = 0.08
MIN_WINDOW = 60.0  # metres, side of the smallest window
SCALE_STEPS = (1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000)

# Widths and sizes in output pixels.
PX_FOCAL, PX_TRUTH, PX_PRED, PX_OTHER, PX_AV = 3.6, 2.6, 2.6, 1.8, 2.4
PX_BOUNDARY, PX_CENTERLINE, PX_CENTERLINE_SPARSE, PX_ATT_LANE = 1.0, 0.9, 1.2, 2.0
FONT_LEGEND, FONT_LABEL, FONT_CAPTION, FONT_TITLE = 13.0, 12.0, 11.0, 16.0


#: Decimals of every figure number (user units are metres: a millimetre is far below a pixel).
DECIMALS = 3


def num(v: float) -> str:
    """A coordinate: :data:`DECIMALS` decimals, no trailing zeros."""
    return number(v, DECIMALS)


def el(tag: str, items=(), **kw) -> str:
    """An element whose float attributes have :data:`DECIMALS` decimals."""
    return element(tag, items, decimals=DECIMALS, **kw)


def open_tag(tag: str, items=()) -> str:
    return start_tag(tag, items, decimals=DECIMALS)


def points(xy: np.ndarray) -> Raw:
    """``points`` of a polygon: ``x,y x,y ...``."""
    return Raw(" ".join(f"{num(x)},{num(y)}" for x, y in np.asarray(xy, dtype=float).tolist()))


def path_d(xy: np.ndarray, closed: bool = False) -> Raw:
    """Path data through the points (one point: a zero-length line), explicit ``L`` commands."""
    pts = np.asarray(xy, dtype=float).tolist()
    if len(pts) == 1:
        pts = pts * 2
    return Raw("M" + " L".join(f"{num(x)} {num(y)}" for x, y in pts) + ("Z" if closed else ""))


def text_el(x: float, y: float, s: str, size: float, *, anchor: str = "start", color: str = TEXT,
            weight: str = "normal", halo: bool = False) -> str:
    """Text at (x, y) baseline; ``halo`` draws a white outline under it for legibility on the map."""
    common = {"x": x, "y": y, "font-family": FONT, "font-size": size, "text-anchor": anchor, "font-weight": weight}
    out = ""
    if halo:
        out = el("text", {**common, "fill": BACKGROUND, "stroke": BACKGROUND, "stroke-width": size * 0.28,
                          "stroke-linejoin": "round"}, text=s)
    return out + el("text", {**common, "fill": color}, text=s)


def text_width(s: str, size: float) -> float:
    """A generous estimate of a sans-serif string's width (no font metrics here)."""
    return size * sum(0.33 if c in " .,:;il1|()'" else 0.6 for c in s)
