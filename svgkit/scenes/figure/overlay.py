"""The overlay in output pixels: title, legend (what the layers drew), scale bar, caption."""

from __future__ import annotations

import numpy as np

from ...xmlwrite import Raw, number
from .layers import Canvas
from .style import (ATTENTION, ATTENTION_FLOOR, AV, BACKGROUND, CAPTION, CENTERLINE, CENTERLINE_SPARSE, FOCAL,
                    FONT_CAPTION, FONT_LEGEND, FONT_TITLE, OTHER, PX_ATT_LANE, PX_AV, PX_CENTERLINE, PX_FOCAL,
                    PX_OTHER, PX_PRED, PX_TRUTH, TEXT, TRUTH, el, num, open_tag, text_el, text_width)
from .window import Window, scale_bar_length

SWATCH = 30.0  # px, length of a legend swatch


def _line_swatch(color: str, width: float, dash: str = "", opacity: float = 1.0) -> str:
    return el("path", {"d": Raw(f"M0 0 L{num(SWATCH)} 0"), "stroke": color, "stroke-width": width,
                       "stroke-dasharray": dash or None, "stroke-opacity": opacity if opacity < 1 else None,
                       "stroke-linecap": "round", "fill": "none"})


def _dot(color: str, r: str) -> str:
    return el("circle", {"cx": SWATCH, "cy": "0", "r": r, "fill": color})


def legend_entries(c: Canvas, attention: bool) -> list[tuple[str, str]]:
    """(swatch drawn at the origin, label) for each thing the figure drew."""
    entries = [(_line_swatch(FOCAL, PX_FOCAL) + _dot(FOCAL, "4.5"), "focal history")]
    if c.has_truth:
        entries.append((_line_swatch(TRUTH, PX_TRUTH, "7 4.5") + _dot(TRUTH, "4"), "ground truth"))
    if c.mode_colors:
        n = min(len(c.mode_colors), 6)
        seg = SWATCH / n
        sws = "".join(el("path", {"d": Raw(f"M{num(i * seg + 1)} 0 L{num((i + 1) * seg - 1)} 0"),
                                  "stroke": c.mode_colors[i], "stroke-width": PX_PRED + 0.6,
                                  "stroke-linecap": "round", "fill": "none"}) for i in range(n))
        k = len(c.mode_colors)
        entries.append((sws, "prediction" if k == 1 else f"predictions (K={k})"))
    if c.has_other:
        entries.append((_line_swatch(OTHER, PX_OTHER) + _dot(OTHER, "4"), "other agents"))
    if c.has_av:
        entries.append((_line_swatch(AV, PX_AV) + _dot(AV, "4.6"), "AV"))
    if c.lanes == "attention":
        entries.append((_line_swatch(ATTENTION, PX_ATT_LANE), "lanes"))
    elif c.lanes is not None:
        color = CENTERLINE_SPARSE if c.lanes == "sparse" else CENTERLINE
        entries.append((_line_swatch(color, PX_CENTERLINE + 0.6, "4 3"), "lanes"))
    if attention:
        steps = 6
        ops = np.linspace(ATTENTION_FLOOR, 1.0, steps)
        ramp = "".join(el("path", {"d": Raw(f"M{num(i * SWATCH / steps)} 0 L{num((i + 1) * SWATCH / steps)} 0"),
                                   "stroke": ATTENTION, "stroke-width": "6", "stroke-opacity": ops[i],
                                   "fill": "none"}) for i in range(steps))
        entries.append((ramp, "attention (low \u2192 high)"))
    return entries


def legend(c: Canvas, entries: list[tuple[str, str]], size: int, top: float) -> list[str]:
    """The legend box, in the corner (top-left, top-right, bottom-right) over the fewest drawn
    trajectory points; ties keep the earlier corner."""
    row, padx, margin = 20.0, 10.0, 10.0
    lw = padx * 2 + SWATCH + 8 + max(text_width(s, FONT_LEGEND) for _, s in entries)
    lh = padx * 1.2 + row * len(entries)
    bottom_reserved = 34.0  # scale bar and caption
    corners = [(margin, top), (size - margin - lw, top), (size - margin - lw, size - bottom_reserved - lh)]
    pts_px = np.concatenate(c.content_px) if c.content_px else np.zeros((0, 2))

    def crowd(corner: tuple[float, float]) -> int:
        if len(pts_px) == 0:
            return 0
        x, y = corner
        inside = (pts_px[:, 0] >= x - 8) & (pts_px[:, 0] <= x + lw + 8) & \
                 (pts_px[:, 1] >= y - 8) & (pts_px[:, 1] <= y + lh + 8)
        return int(inside.sum())

    lx, ly = min(corners, key=crowd)
    out = [open_tag("g", {"id": "legend", "transform": Raw(f"translate({num(lx)} {num(ly)})")}),
           el("rect", {"x": "0", "y": "0", "width": lw, "height": lh, "rx": "4", "fill": BACKGROUND,
                       "fill-opacity": "0.92", "stroke": "#ced4da", "stroke-width": "1"})]
    for i, (swatch, label) in enumerate(entries):
        y = padx * 0.6 + row * (i + 0.5)
        # No inherited round caps: cairosvg cannot set "butt" back on a child (the ramp needs it).
        out.append(el("g", {"transform": Raw(f"translate({num(padx)} {num(y)})")}, children=[swatch]))
        out.append(text_el(padx + SWATCH + 10, y + FONT_LEGEND * 0.36, label, FONT_LEGEND))
    out.append("</g>")
    return out


def scale_bar(w: Window, size: int, margin: float = 10.0) -> list[str]:
    """A round length (:func:`scale_bar_length`) as a bracket with its label, bottom left."""
    length = scale_bar_length(w.side)
    bar = length / w.px
    bx, by = margin + 6, size - margin - 6
    bracket = Raw(f"M{num(bx)} {num(by - 6)} L{num(bx)} {num(by)} "
                  f"L{num(bx + bar)} {num(by)} L{num(bx + bar)} {num(by - 6)}")
    return [
        open_tag("g", {"id": "scale-bar", "data-length-m": length}),
        el("rect", {"x": bx - 6, "y": by - 28, "width": bar + 12, "height": "32", "rx": "3", "fill": BACKGROUND,
                    "fill-opacity": "0.85"}),
        el("path", {"d": bracket, "fill": "none", "stroke": TEXT, "stroke-width": "2", "stroke-linecap": "square"}),
        text_el(bx + bar / 2, by - 10, f"{number(length)} m", FONT_LEGEND, anchor="middle"),
        "</g>",
    ]


def overlay(c: Canvas, size: int, title: str | None, attention: bool) -> list[str]:
    """Title, legend, scale bar and caption in a group scaled to output pixels."""
    w = c.w
    out = [open_tag("g", {"id": "overlay", "transform": Raw(f"translate({num(w.x0)} {num(w.y0)}) scale({w.px!r})")})]
    top = 10.0
    if title:
        out.append(el("rect", {"x": "0", "y": "0", "width": size, "height": FONT_TITLE + 16, "fill": BACKGROUND,
                               "fill-opacity": "0.85"}))
        out.append(text_el(size / 2, FONT_TITLE + 5, title, FONT_TITLE, anchor="middle", weight="bold"))
        top += FONT_TITLE + 16
    out += legend(c, legend_entries(c, attention), size, top)
    out += scale_bar(w, size)
    scene, margin = c.scene, 10.0
    cap = " \u00b7 ".join(s for s in (scene.dataset, scene.city, scene.scene_id) if s)
    if cap:
        caption = text_el(size - margin, size - margin, cap, FONT_CAPTION, anchor="end", color=CAPTION, halo=True)
        out.append(el("g", {"id": "caption"}, children=[caption]))
    out.append("</g>")
    return out
