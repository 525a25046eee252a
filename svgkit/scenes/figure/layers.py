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
from dataclasses import dataclass, field

import numpy as np

from ...transform import Affine
from ...xmlwrite import Raw, element, number, start_tag
from ..scene import Scene, Track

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


#: Decimals of every figure number (user units are metres: a millimetre is far below a pixel).
DECIMALS = 3


def _n(v: float) -> str:
    """A coordinate: :data:`DECIMALS` decimals, no trailing zeros."""
    return number(v, DECIMALS)


def _el(tag: str, items=(), **kw) -> str:
    """An element whose float attributes have :data:`DECIMALS` decimals."""
    return element(tag, items, decimals=DECIMALS, **kw)


def _open(tag: str, items=()) -> str:
    return start_tag(tag, items, decimals=DECIMALS)


def _pts(xy: np.ndarray) -> Raw:
    """``points`` of a polygon: ``x,y x,y ...``."""
    return Raw(" ".join(f"{_n(x)},{_n(y)}" for x, y in np.asarray(xy, dtype=float).tolist()))


def _d(xy: np.ndarray, closed: bool = False) -> Raw:
    """Path data through the points (one point: a zero-length line), explicit ``L`` commands."""
    pts = np.asarray(xy, dtype=float).tolist()
    if len(pts) == 1:
        pts = pts * 2
    return Raw("M" + " L".join(f"{_n(x)} {_n(y)}" for x, y in pts) + ("Z" if closed else ""))


def _text(x: float, y: float, s: str, size: float, *, anchor: str = "start", color: str = TEXT,
          weight: str = "normal", halo: bool = False) -> str:
    """Text at (x, y) baseline; ``halo`` draws a white outline under it for legibility on the map."""
    common = {"x": x, "y": y, "font-family": FONT, "font-size": size, "text-anchor": anchor, "font-weight": weight}
    out = ""
    if halo:
        out = _el("text", {**common, "fill": BACKGROUND, "stroke": BACKGROUND, "stroke-width": size * 0.28,
                           "stroke-linejoin": "round"}, text=s)
    return out + _el("text", {**common, "fill": color}, text=s)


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


@dataclass
class _Canvas:
    """What the layers of one figure share, and what they drew (for the legend).

    ``t`` maps the scene's city frame to the figure's user space (metres, SVG y-down);
    ``content_px`` collects the drawn trajectories in output pixels, so the legend can go
    where it hides the least.
    """

    scene: Scene
    w: Window
    t: Affine
    lane_op: dict[int, float]
    agent_op: dict[str, float]
    pad: float = 2.0  # metres: what reaches this close to the window is drawn
    content_px: list[np.ndarray] = field(default_factory=list)
    # Filled in by the layers, read by the legend.
    lanes: str | None = None  # "attention", "sparse" (centerlines only), "dense", or None: none drawn
    has_av: bool = False
    has_other: bool = False
    has_truth: bool = False
    mode_colors: tuple[str, ...] = ()

    @property
    def px(self) -> float:
        return self.w.px


def _root(scene: Scene, w: Window, size: int) -> list[str]:
    """The root element's start tag, the title and the background."""
    box = Raw(f"{_n(w.x0)} {_n(w.y0)} {_n(w.side)} {_n(w.side)}")
    return [
        _open("svg", {"xmlns": "http://www.w3.org/2000/svg", "viewBox": box, "width": size, "height": size,
                      "data-svgkit-figure": "1", "data-scene-id": scene.scene_id, "data-city": scene.city}),
        _el("title", text=" ".join(s for s in (scene.dataset, scene.city, scene.scene_id) if s)),
        _el("rect", {"id": "background", "x": w.x0, "y": w.y0, "width": w.side, "height": w.side,
                     "fill": BACKGROUND}),
    ]


def _map_layer(c: _Canvas) -> list[str]:
    """Drivable area, crosswalks, boundaries and centerlines, back to front; only what reaches
    into the window. With attention, the lanes are drawn by weight, the strongest on top."""
    px = c.px
    attended: list[tuple[float, str]] = []  # (opacity, path) of lanes drawn by attention
    by_kind: dict[str, list[str]] = {k: [] for k in ("drivable_area", "crosswalk", "boundary", "centerline")}
    for i, m in enumerate(c.scene.map):
        if m.kind not in by_kind or len(m.xy) == 0:
            continue
        xy = c.t.apply(np.asarray(m.xy, dtype=float))
        if not c.w.intersects(xy, c.pad):
            continue
        if m.kind == "centerline" and c.lane_op:
            op = c.lane_op.get(i, ATTENTION_FLOOR)
            attended.append((op, _el("path", {"d": _d(xy), "stroke-opacity": op})))
        else:
            closed = m.closed or m.kind in ("drivable_area", "crosswalk")
            by_kind[m.kind].append(_el("path", {"d": _d(xy, closed)}))
    by_kind["centerline"] += [p for _, p in sorted(attended, key=lambda a: a[0])]  # strongest on top
    if c.lane_op:
        lanes = {"id": "centerlines", "stroke": ATTENTION, "stroke-width": PX_ATT_LANE * px}
        c.lanes = "attention"
    else:
        sparse = not by_kind["boundary"] and not by_kind["drivable_area"]  # Argoverse 1: centerlines only
        lanes = {"id": "centerlines", "stroke": CENTERLINE_SPARSE if sparse else CENTERLINE,
                 "stroke-width": (PX_CENTERLINE_SPARSE if sparse else PX_CENTERLINE) * px,
                 "stroke-dasharray": Raw(f"{_n(4 * px)} {_n(3 * px)}")}
        c.lanes = "sparse" if sparse else "dense"
    if not by_kind["centerline"]:
        c.lanes = None
    return [
        _open("g", {"id": "map", "fill": "none", "stroke-linecap": "round", "stroke-linejoin": "round"}),
        _open("g", {"id": "drivable-area", "fill": DRIVABLE, "stroke": DRIVABLE, "stroke-width": 0.6 * px}),
        *by_kind["drivable_area"], "</g>",
        _open("g", {"id": "crosswalks", "fill": CROSSWALK_FILL, "stroke": CROSSWALK_STROKE,
                    "stroke-width": 0.8 * px}),
        *by_kind["crosswalk"], "</g>",
        _open("g", {"id": "boundaries", "stroke": BOUNDARY, "stroke-width": PX_BOUNDARY * px}),
        *by_kind["boundary"], "</g>",
        _open("g", lanes), *by_kind["centerline"], "</g></g>",
    ]


_LAYER = {"fill": "none", "stroke-linecap": "round", "stroke-linejoin": "round"}


def _others(scene: Scene) -> list[Track]:
    """The tracks but the focal one, in drawing order: others, then the AV."""
    role_order = {"other": 0, "av": 1}
    return sorted((tr for tr in scene.tracks if tr is not scene.focal), key=lambda tr: role_order.get(tr.role, 0))


def _agents_layer(c: _Canvas) -> list[str]:
    """The other agents' and the AV's observed tracks, a dot at each current position."""
    px = c.px
    out = [_open("g", {"id": "agents", **_LAYER})]
    for tr in _others(c.scene):
        xy = _track_xy(tr, c.t, "observed")
        if len(xy) == 0 or not c.w.intersects(xy, c.pad):
            continue
        av = tr.role == "av"
        c.has_av |= av
        c.has_other |= not av
        color, width = (AV, PX_AV) if av else (OTHER, PX_OTHER)
        op = c.agent_op.get(tr.track_id, 1.0)
        op = op if op < 1 else None
        out.append(_open("g", {"class": f"agent {tr.role}", "data-track-id": tr.track_id}))
        if len(xy) > 1:
            out.append(_el("path", {"d": _d(xy), "stroke": color, "stroke-width": width * px, "stroke-opacity": op}))
        out.append(_el("circle", {"cx": xy[-1, 0], "cy": xy[-1, 1], "r": (width + 2.2) * px, "fill": color,
                                  "fill-opacity": op, "stroke": BACKGROUND, "stroke-width": 0.9 * px,
                                  "stroke-opacity": op}))
        out.append("</g>")
        c.content_px.append(c.w.to_px(xy))
    out.append("</g>")
    return out


def _modes(c: _Canvas, now: np.ndarray) -> list[tuple[int, np.ndarray, float, str]]:
    """The predicted modes as (index, line from ``now``, probability, color), most likely first."""
    pred = c.scene.predictions
    if pred is None:
        return []
    pxy = np.asarray(pred.xy, dtype=float)
    if pxy.ndim == 2:
        pxy = pxy[None]
    probs = np.asarray(pred.probabilities, dtype=float).reshape(-1)
    probs = np.concatenate([probs, np.full(max(0, len(pxy) - len(probs)), np.nan)])[: len(pxy)]
    rank = sorted(range(len(pxy)), key=lambda k: -(probs[k] if math.isfinite(probs[k]) else -1.0))
    modes = []
    for r, k in enumerate(rank):
        xy = c.t.apply(pxy[k]) if len(pxy[k]) else np.zeros((0, 2))
        xy = xy[np.isfinite(xy).all(axis=1)]
        if len(xy):
            modes.append((k, np.concatenate([now[None], xy]), float(probs[k]),
                          PREDICTION_COLORS[r % len(PREDICTION_COLORS)]))
    return modes


def _prediction_labels(c: _Canvas, modes) -> list[str]:
    """Probability labels, most likely first, moved off each other when they would overlap."""
    px, w = c.px, c.w
    placed: list[tuple[float, float, float, float]] = []
    labels = []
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
        box = next((b for b in cands if all(b[2] < q[0] or b[0] > q[2] or b[3] < q[1] or b[1] > q[3]
                                            for q in placed)), cands[0])
        placed.append(box)
        labels.append(_text(box[0] + lw / 2, box[1] + lh * 0.85, s, FONT_LABEL * px, anchor="middle",
                            color=color, weight="bold", halo=True))
    return labels


def _predictions_layer(c: _Canvas, now: np.ndarray) -> tuple[list[str], list[str]]:
    """The K modes from the current position, lowest probability first so the most likely is
    on top, colors by rank, an arrowhead at each end; and their probability labels (drawn
    later, over everything)."""
    modes = _modes(c, now)
    if not modes:
        return [], []
    px = c.px
    c.mode_colors = tuple(color for *_, color in modes)
    model = c.scene.predictions.model or None
    out = [_open("g", {"id": "predictions", **_LAYER, "data-model": model})]
    for k, line, p, color in reversed(modes):
        ang = _direction(line, 0.5 * px) or 0.0
        tip = line[-1] + 3.0 * px * np.array([math.cos(ang), math.sin(ang)])
        out += [_open("g", {"class": "mode", "data-mode": k, "data-probability": p}),
                _el("path", {"d": _d(line), "stroke": color, "stroke-width": PX_PRED * px}),
                _el("polygon", {"points": _pts(_arrowhead(tip, ang, 10 * px, 9 * px)), "fill": color}),
                "</g>"]
        c.content_px.append(c.w.to_px(line))
    out.append("</g>")
    return out, _prediction_labels(c, modes)


def _truth_layer(c: _Canvas, now: np.ndarray, others_future: bool) -> list[str]:
    """The ground truth over the predictions (dashed: the modes show through its gaps): the
    focal future from the current position with an end marker, and, faintly, the others'."""
    px = c.px
    out = [_open("g", {"id": "ground-truth", **_LAYER})]
    if others_future:
        for tr in _others(c.scene):
            fut = _track_xy(tr, c.t, "future")
            obs = _track_xy(tr, c.t, "observed")
            if len(fut) == 0 or not c.w.intersects(fut, c.pad):
                continue
            out.append(_el("path", {"d": _d(np.concatenate([obs[-1:], fut])), "stroke": TRUTH,
                                    "stroke-opacity": "0.35", "stroke-width": 1.4 * px,
                                    "stroke-dasharray": Raw(f"{_n(5 * px)} {_n(4 * px)}")}))
    fut = _track_xy(c.scene.focal, c.t, "future")
    if len(fut):
        c.has_truth = True
        line = np.concatenate([now[None], fut])
        out.append(_el("path", {"class": "focal-future", "d": _d(line), "stroke": TRUTH,
                                "stroke-width": PX_TRUTH * px,
                                "stroke-dasharray": Raw(f"{_n(7 * px)} {_n(4.5 * px)}")}))
        out.append(_el("circle", {"cx": fut[-1, 0], "cy": fut[-1, 1], "r": 5 * px, "fill": TRUTH,
                                  "stroke": BACKGROUND, "stroke-width": 1.2 * px}))
        c.content_px.append(c.w.to_px(line))
    out.append("</g>")
    return out


def _focal_layer(c: _Canvas, hist: np.ndarray, now: np.ndarray) -> list[str]:
    """The focal agent on top: bold history, a filled circle and a heading arrow."""
    px = c.px
    out = [_open("g", {"id": "focal", "data-track-id": c.scene.focal.track_id, "stroke-linecap": "round",
                       "stroke-linejoin": "round"})]
    if len(hist) > 1:
        out.append(_el("path", {"d": _d(hist), "fill": "none", "stroke": FOCAL, "stroke-width": PX_FOCAL * px}))
        c.content_px.append(c.w.to_px(hist))
    ang = _direction(hist, 0.5) if len(hist) else None
    if ang is None:
        ang = 0.0  # the SVG frame's +x is the focal heading
    r = 6.0 * px
    tip = now + (r + 11 * px) * np.array([math.cos(ang), math.sin(ang)])
    out.append(_el("polygon", {"points": _pts(_arrowhead(tip, ang, 11 * px, 11 * px)), "fill": FOCAL,
                               "stroke": BACKGROUND, "stroke-width": 1.0 * px, "stroke-linejoin": "round"}))
    out.append(_el("circle", {"cx": now[0], "cy": now[1], "r": r, "fill": FOCAL, "stroke": BACKGROUND,
                              "stroke-width": 1.6 * px}))
    out.append("</g>")
    return out


# -- the overlay, in output pixels ----------------------------------------------------------

SWATCH = 30.0  # px, length of a legend swatch


def _line_swatch(color: str, width: float, dash: str = "", opacity: float = 1.0) -> str:
    return _el("path", {"d": Raw(f"M0 0 L{_n(SWATCH)} 0"), "stroke": color, "stroke-width": width,
                        "stroke-dasharray": dash or None, "stroke-opacity": opacity if opacity < 1 else None,
                        "stroke-linecap": "round", "fill": "none"})


def _dot(color: str, r: str) -> str:
    return _el("circle", {"cx": SWATCH, "cy": "0", "r": r, "fill": color})


def _legend_entries(c: _Canvas, attention: bool) -> list[tuple[str, str]]:
    """(swatch drawn at the origin, label) for each thing the figure drew."""
    entries = [(_line_swatch(FOCAL, PX_FOCAL) + _dot(FOCAL, "4.5"), "focal history")]
    if c.has_truth:
        entries.append((_line_swatch(TRUTH, PX_TRUTH, "7 4.5") + _dot(TRUTH, "4"), "ground truth"))
    if c.mode_colors:
        n = min(len(c.mode_colors), 6)
        seg = SWATCH / n
        sws = "".join(_el("path", {"d": Raw(f"M{_n(i * seg + 1)} 0 L{_n((i + 1) * seg - 1)} 0"),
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
        ramp = "".join(_el("path", {"d": Raw(f"M{_n(i * SWATCH / steps)} 0 L{_n((i + 1) * SWATCH / steps)} 0"),
                                    "stroke": ATTENTION, "stroke-width": "6", "stroke-opacity": ops[i],
                                    "fill": "none"}) for i in range(steps))
        entries.append((ramp, "attention (low \u2192 high)"))
    return entries


def _legend(c: _Canvas, entries: list[tuple[str, str]], size: int, top: float) -> list[str]:
    """The legend box, in the corner (top-left, top-right, bottom-right) over the fewest drawn
    trajectory points; ties keep the earlier corner."""
    row, padx, margin = 20.0, 10.0, 10.0
    lw = padx * 2 + SWATCH + 8 + max(_text_width(s, FONT_LEGEND) for _, s in entries)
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
    out = [_open("g", {"id": "legend", "transform": Raw(f"translate({_n(lx)} {_n(ly)})")}),
           _el("rect", {"x": "0", "y": "0", "width": lw, "height": lh, "rx": "4", "fill": BACKGROUND,
                        "fill-opacity": "0.92", "stroke": "#ced4da", "stroke-width": "1"})]
    for i, (swatch, label) in enumerate(entries):
        y = padx * 0.6 + row * (i + 0.5)
        # No inherited round caps: cairosvg cannot set "butt" back on a child (the ramp needs it).
        out.append(_el("g", {"transform": Raw(f"translate({_n(padx)} {_n(y)})")}, children=[swatch]))
        out.append(_text(padx + SWATCH + 10, y + FONT_LEGEND * 0.36, label, FONT_LEGEND))
    out.append("</g>")
    return out


def _scale_bar(w: Window, size: int, margin: float = 10.0) -> list[str]:
    """A round length (:func:`scale_bar_length`) as a bracket with its label, bottom left."""
    length = scale_bar_length(w.side)
    bar = length / w.px
    bx, by = margin + 6, size - margin - 6
    bracket = Raw(f"M{_n(bx)} {_n(by - 6)} L{_n(bx)} {_n(by)} L{_n(bx + bar)} {_n(by)} L{_n(bx + bar)} {_n(by - 6)}")
    return [
        _open("g", {"id": "scale-bar", "data-length-m": length}),
        _el("rect", {"x": bx - 6, "y": by - 28, "width": bar + 12, "height": "32", "rx": "3", "fill": BACKGROUND,
                     "fill-opacity": "0.85"}),
        _el("path", {"d": bracket, "fill": "none", "stroke": TEXT, "stroke-width": "2", "stroke-linecap": "square"}),
        _text(bx + bar / 2, by - 10, f"{number(length)} m", FONT_LEGEND, anchor="middle"),
        "</g>",
    ]


def _overlay(c: _Canvas, size: int, title: str | None, attention: bool) -> list[str]:
    """Title, legend, scale bar and caption in a group scaled to output pixels."""
    w = c.w
    out = [_open("g", {"id": "overlay", "transform": Raw(f"translate({_n(w.x0)} {_n(w.y0)}) scale({w.px!r})")})]
    top = 10.0
    if title:
        out.append(_el("rect", {"x": "0", "y": "0", "width": size, "height": FONT_TITLE + 16, "fill": BACKGROUND,
                                "fill-opacity": "0.85"}))
        out.append(_text(size / 2, FONT_TITLE + 5, title, FONT_TITLE, anchor="middle", weight="bold"))
        top += FONT_TITLE + 16
    out += _legend(c, _legend_entries(c, attention), size, top)
    out += _scale_bar(w, size)
    scene, margin = c.scene, 10.0
    cap = " \u00b7 ".join(s for s in (scene.dataset, scene.city, scene.scene_id) if s)
    if cap:
        caption = _text(size - margin, size - margin, cap, FONT_CAPTION, anchor="end", color=CAPTION, halo=True)
        out.append(_el("g", {"id": "caption"}, children=[caption]))
    out.append("</g>")
    return out


def figure_svg(scene: Scene, *, size: int = 800, show_future: bool = True, title: str | None = None,
               others_future: bool = False) -> str:
    """A standalone SVG figure of ``scene`` for a paper, ``size`` x ``size`` pixels.

    show_future : draw the ground-truth future of the focal agent (red dashed).
    others_future : also draw the other agents' futures, faintly (needs ``show_future``).
    title : a line of text on top of the figure.

    The user space is the scene's SVG frame (metres); see the module docstring. Layers, back
    to front: map, other agents, predictions, ground truth, focal agent, prediction labels,
    overlay (title, legend, scale bar, caption).
    """
    size = int(size)
    if size < 16:
        raise ValueError(f"figure size {size} px is too small")
    w = figure_window(scene, size, show_future)
    att = _attention(scene)
    c = _Canvas(scene, w, scene.city_to_svg, *(att if att is not None else ({}, {})))
    out = _root(scene, w, size)
    out += _map_layer(c)
    out += _agents_layer(c)
    hist = _track_xy(scene.focal, c.t, "observed")
    now = hist[-1] if len(hist) else c.t.apply(np.array([scene.origin], dtype=float))[0]
    predictions, labels = _predictions_layer(c, now)
    out += predictions
    if show_future:
        out += _truth_layer(c, now, others_future)
    out += _focal_layer(c, hist, now)
    if labels:
        out += ['<g id="prediction-labels">', *labels, "</g>"]
    out += _overlay(c, size, title, att is not None)
    out.append("</svg>\n")
    return "\n".join(out)


def render_scene(path: str | os.PathLike, out_png: str | os.PathLike, size: int = 800, *,
                 show_future: bool = True, title: str | None = None) -> None:
    """Read the scene file ``path`` (with its ground truth) and write its figure as a PNG.

    The PNG is written atomically; rendering goes through :func:`svgkit.render.render_png`
    (cairosvg, external resources refused), over a white background.
    """
    from ...render import render_png
    from ..scene import read
    from ...files import write_atomic

    scene = read(path, future=True)
    svg = figure_svg(scene, size=size, show_future=show_future, title=title)
    write_atomic(out_png, render_png(svg, size=size, background=BACKGROUND))
