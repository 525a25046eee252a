"""Driving scenes as SVG files: the scene format, its frames, spatial queries and figures.

The layer above the SVG core: a :class:`Scene` is written as an ordinary SVG document
(map paths plus agent histories as ``data-*`` metadata, :mod:`.scene`) and read back
through :func:`svgkit.load` like any other SVG.
"""

from .scene import (FORMAT_VERSION, MAP_KINDS, ROLES, TRACK_NUMBERS, MapElement, Prediction, Scene, Track,
                    TrackTable, from_drawing, inspect_dict, is_scene, is_scene_file, read, to_svg, track_table, write)

from .figure import render_scene
from .windows import FRAME_TOLERANCE_S, Windows, track_windows

__all__ = ["FORMAT_VERSION", "MAP_KINDS", "ROLES", "TRACK_NUMBERS", "MapElement", "Prediction", "Scene", "Track",
           "TrackTable", "track_table", "FRAME_TOLERANCE_S", "Windows", "track_windows", "from_drawing", "inspect_dict", "is_scene", "is_scene_file", "read", "render_scene", "to_svg", "write"]
