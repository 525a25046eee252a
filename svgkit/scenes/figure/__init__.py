"""Publication-quality figures of driving scenes (see :mod:`.layers`)."""

from .layers import Window, figure_svg, figure_window, render_scene, scale_bar_length

__all__ = ["Window", "figure_svg", "figure_window", "render_scene", "scale_bar_length"]
