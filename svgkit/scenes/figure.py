"""Publication-quality figures of driving scenes: one standalone SVG (or PNG) per scene.

:func:`figure_svg` draws a :class:`svgkit.scenes.scene.Scene` for a paper: the map (drivable
area, crosswalks, lane boundaries, dashed centerlines), the other agents' observed tracks
(grey, a dot at the current position), the AV's (green), the focal history (bold blue,
a filled circle and a heading arrow at the current position), the focal ground-truth
future (red dashed, end marker), the K predicted modes (one color each, labelled with
their probability) and, when the scene carries attention weights, lanes and agents drawn
with opacity by weight (the qualitative figures of the SVG-Net paper). A legend, a scale
bar and a caption (dataset, city, scene id) complete it.

Frame: the figure's user space is the scene's SVG frame (focal frame in metres, y flipped,
see :mod:`svgkit.scenes.frames`), so the figure lines up with the scene file; its viewBox is a
square window around the focal agent. Strokes and text are sized in *pixels* of the
``size``-pixel output (one pixel is ``window / size`` metres), so the figure looks the
same whatever the window. The overlay (legend, scale bar, caption, title) lives in a
group scaled to pixel units.

The figure is not a scene file: it has no ``data-svgnet-scene`` and holds ``<text>``.
:func:`render_scene` is the ``svgkit render SCENE.svg -o scene.png`` path.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from .scene import Scene, Track

# -- style ----------------------------------------------------------------------------------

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


def _n(v: float) -> str:
    """A coordinate: 3 decimals, no trailing zeros."""
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("", "-0") else s


def _pts(xy: np.ndarray) -> str:
    return " ".join(f"{_n(x)},{_n(y)}" for x, y in np.asarray(xy, dtype=float).tolist())


def _d(xy: np.ndarray, closed: bool = False) -> str:
    pts = np.asarray(xy, dtype=float).tolist()
    if len(pts) == 1:
        pts = pts * 2
    return "M" + " L".join(f"{_n(x)} {_n(y)}" for x, y in pts) + ("Z" if closed else "")


def _text(x: float, y: float, s: str, size: float, *, anchor: str = "start", color: str = TEXT,
          weight: str = "normal", halo: bool = False) -> str:
    """Text at (x, y) baseline; ``halo`` draws a white outline under it for legibility on the map."""
    common = (f'x="{_n(x)}" y="{_n(y)}" font-family="{FONT}" font-size="{_n(size)}" '
              f'text-anchor="{anchor}" font-weight="{weight}"')
    body = escape(s)
    out = ""
    if halo:
        out = (f'<text {common} fill="{BACKGROUND}" stroke="{BACKGROUND}" stroke-width="{_n(size * 0.28)}" '
               f'stroke-linejoin="round">{body}</text>')
    return out + f'<text {common} fill="{color}">{body}</text>'


def _text_width(s: str, size: float) -> float:
    """A generous estimate of a sans-serif string's width (no font metrics here)."""
    return size * sum(0.33 if c in " .,:;il1|()'" else 0.6 for c in s)


# -- window ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Window:
    """The square of SVG user space (metres) the figure shows, and its pixel scale."""

    x0: float
    y0: float
    side: float
    size: int

    @property
    def px(self) -> float:
        """Metres per output pixel."""
        return self.side / self.size

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=float) - (self.x0, self.y0)) / self.px

    def intersects(self, xy: np.ndarray, pad: float = 0.0) -> bool:
        if len(xy) == 0:
            return False
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        return bool(lo[0] <= self.x0 + self.side + pad and hi[0] >= self.x0 - pad
                    and lo[1] <= self.y0 + self.side + pad and hi[1] >= self.y0 - pad)


def figure_window(scene: Scene, size: int = 800, show_future: bool = True,
                  min_side: float = MIN_WINDOW) -> Window:
    """A square around the focal history, its future (if shown) and the predictions, with a
    margin of 15% (at least 8 m) each side, at least ``min_side`` metres across.
    """
    t = scene.city_to_svg
    focal = scene.focal
    parts = [t.apply(focal.xy[: focal.observed])]
    if show_future and focal.future:
        parts.append(t.apply(focal.xy[focal.observed:]))
    if scene.predictions is not None and np.size(scene.predictions.xy):
        parts.append(t.apply(np.asarray(scene.predictions.xy, dtype=float).reshape(-1, 2)))
    pts = np.concatenate([p for p in parts if len(p)] or [np.zeros((1, 2))])
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float(max(hi - lo))
    side = max(extent + 2 * max(8.0, 0.15 * extent), min_side)
    cx, cy = (lo + hi) / 2
    return Window(float(cx - side / 2), float(cy - side / 2), float(side), int(size))


def scale_bar_length(side: float) -> float:
    """The largest round length (1, 2, 5, 10, 20, 25, 50... m) at most a quarter of the window."""
    best = SCALE_STEPS[0]
    for s in SCALE_STEPS:
        if s <= side / 4:
            best = s
    return float(best)


# -- attention ------------------------------------------------------------------------------

def _attention(scene: Scene) -> tuple[dict[int, float], dict[str, float]] | None:
    """Opacity per map element (by index) and per track id, or None when the scene has no
    attention. Weights are normalized together to the largest one (one attention
    distribution over map and agents) and floored at :data:`ATTENTION_FLOOR`; elements and
    agents without a weight get the floor when their kind carries weights at all.
    """
    map_w = {i: m.attention for i, m in enumerate(scene.map) if m.attention is not None}
    agent_w = dict(scene.attention)
    if not map_w and not agent_w:
        return None
    values = [v for v in (*map_w.values(), *agent_w.values()) if math.isfinite(v)]
    top = max(values, default=0.0)

    def op(v: float | None) -> float:
        if v is None or not math.isfinite(v) or top <= 0:
            return ATTENTION_FLOOR
        return float(min(1.0, max(ATTENTION_FLOOR, v / top)))

    lanes = {}
    if map_w:
        lanes = {i: op(map_w.get(i)) for i, m in enumerate(scene.map) if m.kind == "centerline"}
    agents = {}
    if agent_w:
        agents = {tr.track_id: op(agent_w.get(tr.track_id)) for tr in scene.tracks if tr.role != "focal"}
    return lanes, agents


# -- the figure -----------------------------------------------------------------------------

def _arrowhead(tip: np.ndarray, angle: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    d, n = np.array([c, s]), np.array([-s, c])
    base = tip - d * length
    return np.array([tip, base + n * width / 2, base - n * width / 2])


def _direction(xy: np.ndarray, min_step: float) -> float | None:
    """Angle (SVG user space) of the last motion of at least ``min_step`` along ``xy``."""
    if len(xy) < 2:
        return None
    d = np.hypot(*(xy[-1] - xy[:-1]).T)
    far = np.nonzero(d >= min_step)[0]
    if len(far) == 0:
        return None
    dx, dy = xy[-1] - xy[far[-1]]
    return math.atan2(dy, dx)


def _track_xy(tr: Track, t, part: str) -> np.ndarray:
    xy = tr.xy[: tr.observed] if part == "observed" else tr.xy[tr.observed:]
    xy = t.apply(np.asarray(xy, dtype=float)) if len(xy) else np.zeros((0, 2))
    return xy[np.isfinite(xy).all(axis=1)]


def figure_svg(scene: Scene, *, size: int = 800, show_future: bool = True, title: str | None = None,
               others_future: bool = False) -> str:
    """A standalone SVG figure of ``scene`` for a paper, ``size`` x ``size`` pixels.

    show_future : draw the ground-truth future of the focal agent (red dashed).
    others_future : also draw the other agents' futures, faintly (needs ``show_future``).
    title : a line of text on top of the figure.

    The user space is the scene's SVG frame (metres); see the module docstring.
    """
    size = int(size)
    if size < 16:
        raise ValueError(f"figure size {size} px is too small")
    w = figure_window(scene, size, show_future)
    px = w.px
    t = scene.city_to_svg
    att = _attention(scene)
    lane_op, agent_op = att if att is not None else ({}, {})
    out: list[str] = []
    add = out.append
    add(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{_n(w.x0)} {_n(w.y0)} {_n(w.side)} {_n(w.side)}" '
        f'width="{size}" height="{size}" data-svgkit-figure="1" data-scene-id={quoteattr(scene.scene_id)} '
        f'data-city={quoteattr(scene.city)}>')
    add(f"<title>{escape(' '.join(s for s in (scene.dataset, scene.city, scene.scene_id) if s))}</title>")
    add(f'<rect id="background" x="{_n(w.x0)}" y="{_n(w.y0)}" width="{_n(w.side)}" height="{_n(w.side)}" '
        f'fill="{BACKGROUND}"/>')

    # Map, back to front; only what reaches into the window.
    pad = 2.0
    attended: list[tuple[float, str]] = []  # (opacity, path) of lanes drawn by attention
    by_kind: dict[str, list[str]] = {k: [] for k in ("drivable_area", "crosswalk", "boundary", "centerline")}
    for i, m in enumerate(scene.map):
        if m.kind not in by_kind or len(m.xy) == 0:
            continue
        xy = t.apply(np.asarray(m.xy, dtype=float))
        if not w.intersects(xy, pad):
            continue
        if m.kind == "centerline" and lane_op:
            op = lane_op.get(i, ATTENTION_FLOOR)
            attended.append((op, f'<path d="{_d(xy)}" stroke-opacity="{_n(op)}"/>'))
        else:
            closed = m.closed or m.kind in ("drivable_area", "crosswalk")
            by_kind[m.kind].append(f'<path d="{_d(xy, closed)}"/>')
    add('<g id="map" fill="none" stroke-linecap="round" stroke-linejoin="round">')
    add(f'<g id="drivable-area" fill="{DRIVABLE}" stroke="{DRIVABLE}" stroke-width="{_n(0.6 * px)}">')
    out += by_kind["drivable_area"]
    add("</g>")
    add(f'<g id="crosswalks" fill="{CROSSWALK_FILL}" stroke="{CROSSWALK_STROKE}" stroke-width="{_n(0.8 * px)}">')
    out += by_kind["crosswalk"]
    add("</g>")
    add(f'<g id="boundaries" stroke="{BOUNDARY}" stroke-width="{_n(PX_BOUNDARY * px)}">')
    out += by_kind["boundary"]
    add("</g>")
    by_kind["centerline"] += [p for _, p in sorted(attended, key=lambda a: a[0])]  # strongest on top
    sparse = False
    if lane_op:
        add(f'<g id="centerlines" stroke="{ATTENTION}" stroke-width="{_n(PX_ATT_LANE * px)}">')
    else:
        sparse = not by_kind["boundary"] and not by_kind["drivable_area"]  # Argoverse 1: centerlines only
        add(f'<g id="centerlines" stroke="{CENTERLINE_SPARSE if sparse else CENTERLINE}" '
            f'stroke-width="{_n((PX_CENTERLINE_SPARSE if sparse else PX_CENTERLINE) * px)}" '
            f'stroke-dasharray="{_n(4 * px)} {_n(3 * px)}">')
    out += by_kind["centerline"]
    add("</g></g>")

    # Agents: others, then the AV, then predictions, the ground truth and the focal agent on top.
    focal = scene.focal
    has_av = has_other = False
    content_px: list[np.ndarray] = []  # drawn trajectory points, for placing the legend
    add('<g id="agents" fill="none" stroke-linecap="round" stroke-linejoin="round">')
    role_order = {"other": 0, "av": 1}
    others = sorted((tr for tr in scene.tracks if tr is not focal), key=lambda tr: role_order.get(tr.role, 0))
    for tr in others:
        xy = _track_xy(tr, t, "observed")
        if len(xy) == 0 or not w.intersects(xy, pad):
            continue
        av = tr.role == "av"
        has_av |= av
        has_other |= not av
        color, width = (AV, PX_AV) if av else (OTHER, PX_OTHER)
        op = agent_op.get(tr.track_id, 1.0)
        o = f' stroke-opacity="{_n(op)}"' if op < 1 else ""
        fo = f' fill-opacity="{_n(op)}"' if op < 1 else ""
        add(f'<g class="agent {tr.role}" data-track-id={quoteattr(tr.track_id)}>')
        if len(xy) > 1:
            add(f'<path d="{_d(xy)}" stroke="{color}" stroke-width="{_n(width * px)}"{o}/>')
        add(f'<circle cx="{_n(xy[-1, 0])}" cy="{_n(xy[-1, 1])}" r="{_n((width + 2.2) * px)}" fill="{color}"{fo} '
            f'stroke="{BACKGROUND}" stroke-width="{_n(0.9 * px)}"{o}/>')
        add("</g>")
        content_px.append(w.to_px(xy))
    add("</g>")

    hist = _track_xy(focal, t, "observed")
    now = hist[-1] if len(hist) else t.apply(np.array([scene.origin], dtype=float))[0]

    # Predictions: lowest probability first so the most likely mode is on top; colors by rank.
    modes: list[tuple[int, np.ndarray, float, str]] = []
    if scene.predictions is not None:
        pxy = np.asarray(scene.predictions.xy, dtype=float)
        if pxy.ndim == 2:
            pxy = pxy[None]
        probs = np.asarray(scene.predictions.probabilities, dtype=float).reshape(-1)
        probs = np.concatenate([probs, np.full(max(0, len(pxy) - len(probs)), np.nan)])[: len(pxy)]
        rank = sorted(range(len(pxy)), key=lambda k: -(probs[k] if math.isfinite(probs[k]) else -1.0))
        for r, k in enumerate(rank):
            xy = t.apply(pxy[k]) if len(pxy[k]) else np.zeros((0, 2))
            xy = xy[np.isfinite(xy).all(axis=1)]
            if len(xy):
                modes.append((k, np.concatenate([now[None], xy]), float(probs[k]),
                              PREDICTION_COLORS[r % len(PREDICTION_COLORS)]))
    labels: list[str] = []
    if modes:
        add(f'<g id="predictions" fill="none" stroke-linecap="round" stroke-linejoin="round"'
            f'{" data-model=" + quoteattr(scene.predictions.model) if scene.predictions.model else ""}>')
        placed: list[tuple[float, float, float, float]] = []
        for k, line, p, color in reversed(modes):
            ang = _direction(line, 0.5 * px) or 0.0
            tip = line[-1] + 3.0 * px * np.array([math.cos(ang), math.sin(ang)])
            add(f'<g class="mode" data-mode="{k}" data-probability="{_n(p) if math.isfinite(p) else "nan"}">')
            add(f'<path d="{_d(line)}" stroke="{color}" stroke-width="{_n(PX_PRED * px)}"/>')
            add(f'<polygon points="{_pts(_arrowhead(tip, ang, 10 * px, 9 * px))}" fill="{color}"/>')
            add("</g>")
            content_px.append(w.to_px(line))
        # Probability labels, most likely first, moved off each other when they would overlap.
        for k, line, p, color in modes:
            if not math.isfinite(p):
                continue
            ang = _direction(line, 0.5 * px) or 0.0
            s = f"{p:.2f}"
            lw, lh = _text_width(s, FONT_LABEL) * px, FONT_LABEL * px
            end = line[-1] + 16 * px * np.array([math.cos(ang), math.sin(ang)])
            cands = []
            for dy in (0, -1, 1, -2, 2, -3, 3, -4, 4):  # the end point, then above and below it
                # Top-left corner of the label box, kept inside the window.
                bx = min(max(end[0] - lw / 2, w.x0 + 2 * px), w.x0 + w.side - lw - 2 * px)
                by = min(max(end[1] - lh / 2 + dy * (lh + 2 * px), w.y0 + 2 * px), w.y0 + w.side - lh - 2 * px)
                cands.append((bx, by, bx + lw, by + lh))
            box = next((c for c in cands if all(c[2] < b[0] or c[0] > b[2] or c[3] < b[1] or c[1] > b[3]
                                                for b in placed)), cands[0])
            placed.append(box)
            labels.append(_text(box[0] + lw / 2, box[1] + lh * 0.85, s, FONT_LABEL * px, anchor="middle",
                                color=color, weight="bold", halo=True))
        add("</g>")

    # The ground truth over the predictions (dashed: the modes show through its gaps).
    has_truth = False
    if show_future:
        add('<g id="ground-truth" fill="none" stroke-linecap="round" stroke-linejoin="round">')
        if others_future:
            for tr in others:
                fut = _track_xy(tr, t, "future")
                obs = _track_xy(tr, t, "observed")
                if len(fut) == 0 or not w.intersects(fut, pad):
                    continue
                line = np.concatenate([obs[-1:], fut])
                add(f'<path d="{_d(line)}" stroke="{TRUTH}" stroke-opacity="0.35" stroke-width="{_n(1.4 * px)}" '
                    f'stroke-dasharray="{_n(5 * px)} {_n(4 * px)}"/>')
        fut = _track_xy(focal, t, "future")
        if len(fut):
            has_truth = True
            line = np.concatenate([now[None], fut])
            add(f'<path class="focal-future" d="{_d(line)}" stroke="{TRUTH}" stroke-width="{_n(PX_TRUTH * px)}" '
                f'stroke-dasharray="{_n(7 * px)} {_n(4.5 * px)}"/>')
            add(f'<circle cx="{_n(fut[-1, 0])}" cy="{_n(fut[-1, 1])}" r="{_n(5 * px)}" fill="{TRUTH}" '
                f'stroke="{BACKGROUND}" stroke-width="{_n(1.2 * px)}"/>')
            content_px.append(w.to_px(line))
        add("</g>")

    # The focal agent on top: bold history, a filled circle and a heading arrow.
    add(f'<g id="focal" data-track-id={quoteattr(focal.track_id)} stroke-linecap="round" stroke-linejoin="round">')
    if len(hist) > 1:
        add(f'<path d="{_d(hist)}" fill="none" stroke="{FOCAL}" stroke-width="{_n(PX_FOCAL * px)}"/>')
        content_px.append(w.to_px(hist))
    ang = _direction(hist, 0.5) if len(hist) else None
    if ang is None:
        ang = 0.0  # the SVG frame's +x is the focal heading
    r = 6.0 * px
    tip = now + (r + 11 * px) * np.array([math.cos(ang), math.sin(ang)])
    add(f'<polygon points="{_pts(_arrowhead(tip, ang, 11 * px, 11 * px))}" fill="{FOCAL}" '
        f'stroke="{BACKGROUND}" stroke-width="{_n(1.0 * px)}" stroke-linejoin="round"/>')
    add(f'<circle cx="{_n(now[0])}" cy="{_n(now[1])}" r="{_n(r)}" fill="{FOCAL}" stroke="{BACKGROUND}" '
        f'stroke-width="{_n(1.6 * px)}"/>')
    add("</g>")
    if labels:
        add('<g id="prediction-labels">')
        out += labels
        add("</g>")

    # Overlay in pixel units: title, legend, scale bar, caption.
    add(f'<g id="overlay" transform="translate({_n(w.x0)} {_n(w.y0)}) scale({px!r})">')
    top = 10.0
    if title:
        add(f'<rect x="0" y="0" width="{size}" height="{_n(FONT_TITLE + 16)}" fill="{BACKGROUND}" '
            f'fill-opacity="0.85"/>')
        add(_text(size / 2, FONT_TITLE + 5, title, FONT_TITLE, anchor="middle", weight="bold"))
        top += FONT_TITLE + 16

    entries: list[tuple[str, str]] = []  # (swatch svg at origin, label)
    sw = 30.0

    def line_swatch(color: str, width: float, dash: str = "", opacity: float = 1.0) -> str:
        da = f' stroke-dasharray="{dash}"' if dash else ""
        op = f' stroke-opacity="{_n(opacity)}"' if opacity < 1 else ""
        return (f'<path d="M0 0 L{_n(sw)} 0" stroke="{color}" stroke-width="{_n(width)}"{da}{op} '
                f'stroke-linecap="round" fill="none"/>')

    entries.append((line_swatch(FOCAL, PX_FOCAL) + f'<circle cx="{_n(sw)}" cy="0" r="4.5" fill="{FOCAL}"/>',
                    "focal history"))
    if has_truth:
        entries.append((line_swatch(TRUTH, PX_TRUTH, "7 4.5")
                        + f'<circle cx="{_n(sw)}" cy="0" r="4" fill="{TRUTH}"/>', "ground truth"))
    if modes:
        n = min(len(modes), 6)
        seg = sw / n
        sws = "".join(f'<path d="M{_n(i * seg + 1)} 0 L{_n((i + 1) * seg - 1)} 0" stroke="{modes[i][3]}" '
                      f'stroke-width="{_n(PX_PRED + 0.6)}" stroke-linecap="round" fill="none"/>' for i in range(n))
        entries.append((sws, "prediction" if len(modes) == 1 else f"predictions (K={len(modes)})"))
    if has_other:
        entries.append((line_swatch(OTHER, PX_OTHER) + f'<circle cx="{_n(sw)}" cy="0" r="4" fill="{OTHER}"/>',
                        "other agents"))
    if has_av:
        entries.append((line_swatch(AV, PX_AV) + f'<circle cx="{_n(sw)}" cy="0" r="4.6" fill="{AV}"/>', "AV"))
    if by_kind["centerline"]:
        if lane_op:
            entries.append((line_swatch(ATTENTION, PX_ATT_LANE), "lanes"))
        else:
            entries.append((line_swatch(CENTERLINE_SPARSE if sparse else CENTERLINE, PX_CENTERLINE + 0.6, "4 3"),
                            "lanes"))
    if att is not None:
        steps = 6
        ops = np.linspace(ATTENTION_FLOOR, 1.0, steps)
        ramp = "".join(f'<path d="M{_n(i * sw / steps)} 0 L{_n((i + 1) * sw / steps)} 0" stroke="{ATTENTION}" '
                       f'stroke-width="6" stroke-opacity="{_n(ops[i])}" fill="none"/>' for i in range(steps))
        entries.append((ramp, "attention (low \u2192 high)"))

    row, padx = 20.0, 10.0
    lw = padx * 2 + sw + 8 + max(_text_width(s, FONT_LEGEND) for _, s in entries)
    lh = padx * 1.2 + row * len(entries)
    margin = 10.0
    bottom_reserved = 34.0  # scale bar and caption
    corners = [(margin, top), (size - margin - lw, top), (size - margin - lw, size - bottom_reserved - lh)]
    pts_px = np.concatenate(content_px) if content_px else np.zeros((0, 2))

    def crowd(c: tuple[float, float]) -> int:
        if len(pts_px) == 0:
            return 0
        x, y = c
        inside = (pts_px[:, 0] >= x - 8) & (pts_px[:, 0] <= x + lw + 8) & \
                 (pts_px[:, 1] >= y - 8) & (pts_px[:, 1] <= y + lh + 8)
        return int(inside.sum())

    lx, ly = min(corners, key=crowd)  # ties keep the earlier corner: top-left first
    add(f'<g id="legend" transform="translate({_n(lx)} {_n(ly)})">')
    add(f'<rect x="0" y="0" width="{_n(lw)}" height="{_n(lh)}" rx="4" fill="{BACKGROUND}" fill-opacity="0.92" '
        f'stroke="#ced4da" stroke-width="1"/>')
    for i, (swatch, label) in enumerate(entries):
        y = padx * 0.6 + row * (i + 0.5)
        # No inherited round caps: cairosvg cannot set "butt" back on a child (the ramp needs it).
        add(f'<g transform="translate({_n(padx)} {_n(y)})">{swatch}</g>')
        add(_text(padx + sw + 10, y + FONT_LEGEND * 0.36, label, FONT_LEGEND))
    add("</g>")

    # Scale bar, bottom left.
    length = scale_bar_length(w.side)
    bar = length / px
    label = f"{length:g} m"
    bx, by = margin + 6, size - margin - 6
    add(f'<g id="scale-bar" data-length-m="{length:g}">')
    add(f'<rect x="{_n(bx - 6)}" y="{_n(by - 28)}" width="{_n(bar + 12)}" height="32" rx="3" fill="{BACKGROUND}" '
        f'fill-opacity="0.85"/>')
    add(f'<path d="M{_n(bx)} {_n(by - 6)} L{_n(bx)} {_n(by)} L{_n(bx + bar)} {_n(by)} '
        f'L{_n(bx + bar)} {_n(by - 6)}" '
        f'fill="none" stroke="{TEXT}" stroke-width="2" stroke-linecap="square"/>')
    add(_text(bx + bar / 2, by - 10, label, FONT_LEGEND, anchor="middle"))
    add("</g>")

    # Caption, bottom right.
    cap = " \u00b7 ".join(s for s in (scene.dataset, scene.city, scene.scene_id) if s)
    if cap:
        caption = _text(size - margin, size - margin, cap, FONT_CAPTION, anchor="end", color=CAPTION, halo=True)
        add(f'<g id="caption">{caption}</g>')
    add("</g>")
    add("</svg>\n")
    return "\n".join(out)


def render_scene(path: str | os.PathLike, out_png: str | os.PathLike, size: int = 800, *,
                 show_future: bool = True, title: str | None = None) -> None:
    """Read the scene file ``path`` (with its ground truth) and write its figure as a PNG.

    The PNG is written atomically; rendering goes through :func:`svgkit.render.render_png`
    (cairosvg, external resources refused), over a white background.
    """
    from ..render import render_png
    from .scene import read
    from ..files import write_atomic

    scene = read(path, future=True)
    svg = figure_svg(scene, size=size, show_future=show_future, title=title)
    write_atomic(out_png, render_png(svg, size=size, background=BACKGROUND))
