"""The square window a figure shows, its scale bar length, and the attention opacities."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import Scene
from .style import ATTENTION_FLOOR, MIN_WINDOW, SCALE_STEPS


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

def attention_opacity(scene: Scene) -> tuple[dict[int, float], dict[str, float]] | None:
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
