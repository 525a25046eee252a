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

Modules: :mod:`.style` (colors and sizes; numbers, paths and text as the figure writes them, through
:mod:`svgkit.xmlwrite`), :mod:`.window` (the window, the scale bar's length, attention opacities),
:mod:`.layers` (map, agents, predictions, ground truth, focal agent, in user space) and
:mod:`.overlay` (title, legend, scale bar, caption, in output pixels); :func:`figure_svg` composes them.
"""

from __future__ import annotations

import os

import numpy as np

from ..scene import Scene
from .layers import (Canvas, agents_layer, focal_layer, map_layer, predictions_layer, root, track_xy,
                     truth_layer)
from .overlay import overlay
from .style import BACKGROUND, PREDICTION_COLORS
from .window import Window, attention_opacity, figure_window, scale_bar_length

__all__ = ["PREDICTION_COLORS", "Window", "figure_svg", "figure_window", "render_scene", "scale_bar_length"]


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
    att = attention_opacity(scene)
    c = Canvas(scene, w, scene.city_to_svg, *(att if att is not None else ({}, {})))
    out = root(scene, w, size)
    out += map_layer(c)
    out += agents_layer(c)
    hist = track_xy(scene.focal, c.t, "observed")
    now = hist[-1] if len(hist) else c.t.apply(np.array([scene.origin], dtype=float))[0]
    predictions, labels = predictions_layer(c, now)
    out += predictions
    if show_future:
        out += truth_layer(c, now, others_future)
    out += focal_layer(c, hist, now)
    if labels:
        out += ['<g id="prediction-labels">', *labels, "</g>"]
    out += overlay(c, size, title, att is not None)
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
