"""svgkit: any SVG -> normalized Line/Cubic paths and command tensors. No torch needed.

The normalization contract: every :class:`Drawing` returned by :func:`load` guarantees

- only absolute **Line** and **Cubic** segments (plus a closed flag per subpath):
  ``H``/``V`` are lines, quadratics exact cubics, arcs cubics of at most 90 degrees
  (error at most :data:`svgkit.curves.ARC_MAX_RELATIVE_ERROR` of the radius);
- coordinates in the root's user space (the root viewBox's units, SVG y-down), with
  every ``transform``, nested viewport, ``preserveAspectRatio`` and unit applied;
- ``use`` expanded (cycles refused), ``switch`` and conditional attributes evaluated;
- CSS resolved: ``<style>`` sheets, ``style`` attributes, presentation attributes,
  inheritance, ``!important``, ``currentColor``; stroke widths in user units;
- invisible content dropped (``display:none``, ``visibility:hidden``, zero-size shapes);
- everything that is not geometry here (text, images, filters, masks, clip paths,
  markers, gradients drawn as one color) listed in ``Drawing.warnings``, never dropped
  silently.

:func:`svgkit.drawing.check_normalized` states the contract as code.

Entry points, from the top: ``load(path | bytes | str)`` -> ``loads(data: bytes)`` ->
``parse_tree(lxml root)``; ``Drawing.to_tensors`` / :func:`from_tensors`;
``Drawing.to_svg``.

Everything in ``__all__`` (and :mod:`svgkit.scenes`' ``__all__``) is the public API, the
one that svgnet is allowed to use: files (:func:`find_svgs`, :func:`write_atomic`,
:func:`worker_pool`, :class:`Report`), rendering (:func:`render_png`, :func:`rasterize`),
the command codes of the tensors (``CMD_*``) and the fast readers (:func:`tensorize`,
:func:`flatten`). Other module-level names are internal and may change.
"""

from __future__ import annotations

from .drawing import Drawing, Path, PathStyle, Segment, Subpath, check_normalized
from .accel import ACCELERATED
from .errors import (InputError, NormalizationError, OutputError, ParseError, RefusedError, SvgkitError,
                     SvgWarning, UnsupportedError)
from .pathdata import CUBIC, LINE
from .tensors import CMD_C, CMD_END, CMD_L, CMD_M, CMD_Z, CommandTensors, from_tensors, to_tensors
from .transform import Affine
from .tree import parse_tree
from .xmlsafe import DEFAULT_LIMITS, Limits, parse_xml, read_source
from .reader import load, loads
from .ingest import FlatDrawing, flatten, tensorize
from .canonical import canonicalize
from .files import Report, check_output_folder, describe_error, find_svgs, worker_pool, write_atomic
from .render import rasterize, render_png
from .write import drawing_to_svg

# Drawing's two conversion methods are the functions of tensors.py and write.py, which import
# drawing.py (the data model) and so cannot be imported by it; they are bound here, the one
# module above all three, which Python runs before any import of a svgkit module.
Drawing.to_tensors = to_tensors
Drawing.to_svg = drawing_to_svg

__version__ = "0.1.0"

__all__ = [
    "load", "loads", "tensorize", "flatten", "parse_tree", "from_tensors", "to_tensors", "check_normalized",
    "canonicalize", "read_source", "parse_xml",
    "Drawing", "FlatDrawing", "Path", "PathStyle", "Subpath", "Segment", "CommandTensors", "Affine", "Limits",
    "DEFAULT_LIMITS", "LINE", "CUBIC", "CMD_M", "CMD_L", "CMD_C", "CMD_Z", "CMD_END",
    "find_svgs", "write_atomic", "check_output_folder", "worker_pool", "Report", "describe_error",
    "render_png", "rasterize",
    "SvgkitError", "InputError", "ParseError", "RefusedError", "UnsupportedError", "OutputError",
    "NormalizationError", "SvgWarning", "ACCELERATED",
]
