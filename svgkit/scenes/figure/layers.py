"""The figure's layers in user space (metres, the scene's SVG frame), back to front: map, other
agents, predictions and their labels, ground truth, focal agent. Each is one function over a
:class:`Canvas` that also records what was drawn, for the legend."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...transform import Affine
from ...xmlwrite import Raw
from ..scene import Scene, Track
from .style import (ATTENTION, ATTENTION_FLOOR, AV, BACKGROUND, BOUNDARY, CENTERLINE, CENTERLINE_SPARSE,
                    CROSSWALK_FILL, CROSSWALK_STROKE, DRIVABLE, FOCAL, FONT_LABEL, OTHER, PREDICTION_COLORS,
                    PX_ATT_LANE, PX_AV, PX_BOUNDARY, PX_CENTERLINE, PX_CENTERLINE_SPARSE, PX_FOCAL, PX_OTHER,
                    PX_PRED, PX_TRUTH, TRUTH, el, num, open_tag, path_d, points, text_el, text_width)
from .window import Window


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


def track_xy(tr: Track, t, part: str) -> np.ndarray:
    xy = tr.xy[: tr.observed] if part == "observed" else tr.xy[tr.observed:]
    xy = t.apply(np.asarray(xy, dtype=float)) if len(xy) else np.zeros((0, 2))
    return xy[np.isfinite(xy).all(axis=1)]


@dataclass
class Canvas:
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


def root(scene: Scene, w: Window, size: int) -> list[str]:
    """The root element's start tag, the title and the background."""
    box = Raw(f"{num(w.x0)} {num(w.y0)} {num(w.side)} {num(w.side)}")
    return [
        open_tag("svg", {"xmlns": "http://www.w3.org/2000/svg", "viewBox": box, "width": size, "height": size,
                         "data-svgkit-figure": "1", "data-scene-id": scene.scene_id, "data-city": scene.city}),
        el("title", text=" ".join(s for s in (scene.dataset, scene.city, scene.scene_id) if s)),
        el("rect", {"id": "background", "x": w.x0, "y": w.y0, "width": w.side, "height": w.side,
                    "fill": BACKGROUND}),
    ]


def map_layer(c: Canvas) -> list[str]:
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
            attended.append((op, el("path", {"d": path_d(xy), "stroke-opacity": op})))
        else:
            closed = m.closed or m.kind in ("drivable_area", "crosswalk")
            by_kind[m.kind].append(el("path", {"d": path_d(xy, closed)}))
    by_kind["centerline"] += [p for _, p in sorted(attended, key=lambda a: a[0])]  # strongest on top
    if c.lane_op:
        lanes = {"id": "centerlines", "stroke": ATTENTION, "stroke-width": PX_ATT_LANE * px}
        c.lanes = "attention"
    else:
        sparse = not by_kind["boundary"] and not by_kind["drivable_area"]  # Argoverse 1: centerlines only
        lanes = {"id": "centerlines", "stroke": CENTERLINE_SPARSE if sparse else CENTERLINE,
                 "stroke-width": (PX_CENTERLINE_SPARSE if sparse else PX_CENTERLINE) * px,
                 "stroke-dasharray": Raw(f"{num(4 * px)} {num(3 * px)}")}
        c.lanes = "sparse" if sparse else "dense"
    if not by_kind["centerline"]:
        c.lanes = None
    return [
        open_tag("g", {"id": "map", "fill": "none", "stroke-linecap": "round", "stroke-linejoin": "round"}),
        open_tag("g", {"id": "drivable-area", "fill": DRIVABLE, "stroke": DRIVABLE, "stroke-width": 0.6 * px}),
        *by_kind["drivable_area"], "</g>",
        open_tag("g", {"id": "crosswalks", "fill": CROSSWALK_FILL, "stroke": CROSSWALK_STROKE,
                       "stroke-width": 0.8 * px}),
        *by_kind["crosswalk"], "</g>",
        open_tag("g", {"id": "boundaries", "stroke": BOUNDARY, "stroke-width": PX_BOUNDARY * px}),
        *by_kind["boundary"], "</g>",
        open_tag("g", lanes), *by_kind["centerline"], "</g></g>",
    ]


_LAYER = {"fill": "none", "stroke-linecap": "round", "stroke-linejoin": "round"}


def _others(scene: Scene) -> list[Track]:
    """The tracks but the focal one, in drawing order: others, then the AV."""
    role_order = {"other": 0, "av": 1}
    return sorted((tr for tr in scene.tracks if tr is not scene.focal), key=lambda tr: role_order.get(tr.role, 0))


def agents_layer(c: Canvas) -> list[str]:
    """The other agents' and the AV's observed tracks, a dot at each current position."""
    px = c.px
    out = [open_tag("g", {"id": "agents", **_LAYER})]
    for tr in _others(c.scene):
        xy = track_xy(tr, c.t, "observed")
        if len(xy) == 0 or not c.w.intersects(xy, c.pad):
            continue
        av = tr.role == "av"
        c.has_av |= av
        c.has_other |= not av
        color, width = (AV, PX_AV) if av else (OTHER, PX_OTHER)
        op = c.agent_op.get(tr.track_id, 1.0)
        op = op if op < 1 else None
        out.append(open_tag("g", {"class": f"agent {tr.role}", "data-track-id": tr.track_id}))
        if len(xy) > 1:
            out.append(el("path", {"d": path_d(xy), "stroke": color, "stroke-width": width * px, "stroke-opacity": op}))
        out.append(el("circle", {"cx": xy[-1, 0], "cy": xy[-1, 1], "r": (width + 2.2) * px, "fill": color,
                                 "fill-opacity": op, "stroke": BACKGROUND, "stroke-width": 0.9 * px,
                                 "stroke-opacity": op}))
        out.append("</g>")
        c.content_px.append(c.w.to_px(xy))
    out.append("</g>")
    return out


def _modes(c: Canvas, now: np.ndarray) -> list[tuple[int, np.ndarray, float, str]]:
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


def _prediction_labels(c: Canvas, modes) -> list[str]:
    """Probability labels, most likely first, moved off each other when they would overlap."""
    px, w = c.px, c.w
    placed: list[tuple[float, float, float, float]] = []
    labels = []
    for k, line, p, color in modes:
        if not math.isfinite(p):
            continue
        ang = _direction(line, 0.5 * px) or 0.0
        s = f"{p:.2f}"
        lw, lh = text_width(s, FONT_LABEL) * px, FONT_LABEL * px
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
        labels.append(text_el(box[0] + lw / 2, box[1] + lh * 0.85, s, FONT_LABEL * px, anchor="middle",
                              color=color, weight="bold", halo=True))
    return labels


def predictions_layer(c: Canvas, now: np.ndarray) -> tuple[list[str], list[str]]:
    """The K modes from the current position, lowest probability first so the most likely is
    on top, colors by rank, an arrowhead at each end; and their probability labels (drawn
    later, over everything)."""
    modes = _modes(c, now)
    if not modes:
        return [], []
    px = c.px
    c.mode_colors = tuple(color for *_, color in modes)
    model = c.scene.predictions.model or None
    out = [open_tag("g", {"id": "predictions", **_LAYER, "data-model": model})]
    for k, line, p, color in reversed(modes):
        ang = _direction(line, 0.5 * px) or 0.0
        tip = line[-1] + 3.0 * px * np.array([math.cos(ang), math.sin(ang)])
        out += [open_tag("g", {"class": "mode", "data-mode": k, "data-probability": p}),
                el("path", {"d": path_d(line), "stroke": color, "stroke-width": PX_PRED * px}),
                el("polygon", {"points": points(_arrowhead(tip, ang, 10 * px, 9 * px)), "fill": color}),
                "</g>"]
        c.content_px.append(c.w.to_px(line))
    out.append("</g>")
    return out, _prediction_labels(c, modes)


def truth_layer(c: Canvas, now: np.ndarray, others_future: bool) -> list[str]:
    """The ground truth over the predictions (dashed: the modes show through its gaps): the
    focal future from the current position with an end marker, and, faintly, the others'."""
    px = c.px
    out = [open_tag("g", {"id": "ground-truth", **_LAYER})]
    if others_future:
        for tr in _others(c.scene):
            fut = track_xy(tr, c.t, "future")
            obs = track_xy(tr, c.t, "observed")
            if len(fut) == 0 or not c.w.intersects(fut, c.pad):
                continue
            out.append(el("path", {"d": path_d(np.concatenate([obs[-1:], fut])), "stroke": TRUTH,
                                   "stroke-opacity": "0.35", "stroke-width": 1.4 * px,
                                   "stroke-dasharray": Raw(f"{num(5 * px)} {num(4 * px)}")}))
    fut = track_xy(c.scene.focal, c.t, "future")
    if len(fut):
        c.has_truth = True
        line = np.concatenate([now[None], fut])
        out.append(el("path", {"class": "focal-future", "d": path_d(line), "stroke": TRUTH,
                               "stroke-width": PX_TRUTH * px,
                               "stroke-dasharray": Raw(f"{num(7 * px)} {num(4.5 * px)}")}))
        out.append(el("circle", {"cx": fut[-1, 0], "cy": fut[-1, 1], "r": 5 * px, "fill": TRUTH,
                                 "stroke": BACKGROUND, "stroke-width": 1.2 * px}))
        c.content_px.append(c.w.to_px(line))
    out.append("</g>")
    return out


def focal_layer(c: Canvas, hist: np.ndarray, now: np.ndarray) -> list[str]:
    """The focal agent on top: bold history, a filled circle and a heading arrow."""
    px = c.px
    out = [open_tag("g", {"id": "focal", "data-track-id": c.scene.focal.track_id, "stroke-linecap": "round",
                          "stroke-linejoin": "round"})]
    if len(hist) > 1:
        out.append(el("path", {"d": path_d(hist), "fill": "none", "stroke": FOCAL, "stroke-width": PX_FOCAL * px}))
        c.content_px.append(c.w.to_px(hist))
    ang = _direction(hist, 0.5) if len(hist) else None
    if ang is None:
        ang = 0.0  # the SVG frame's +x is the focal heading
    r = 6.0 * px
    tip = now + (r + 11 * px) * np.array([math.cos(ang), math.sin(ang)])
    out.append(el("polygon", {"points": points(_arrowhead(tip, ang, 11 * px, 11 * px)), "fill": FOCAL,
                              "stroke": BACKGROUND, "stroke-width": 1.0 * px, "stroke-linejoin": "round"}))
    out.append(el("circle", {"cx": now[0], "cy": now[1], "r": r, "fill": FOCAL, "stroke": BACKGROUND,
                             "stroke-width": 1.6 * px}))
    out.append("</g>")
    return out
