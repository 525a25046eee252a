"""Reading SVG into a :class:`~svgkit.drawing.Drawing`: :func:`load` and :func:`loads`.

The top of the reference pipeline (``read_source`` -> ``parse_xml`` -> ``parse_tree``), in a
module of its own so the modules that fall back on it (ingest, render, the scene reader)
import it from below rather than from the package.
"""

from __future__ import annotations

import os

from .drawing import Drawing
from .tree import parse_tree
from .xmlsafe import DEFAULT_LIMITS, Limits, parse_xml, read_source


def loads(data: bytes, source: str = "<svg>", limits: Limits = DEFAULT_LIMITS,
          languages: tuple[str, ...] = ("en",)) -> Drawing:
    """Parse SVG bytes into a :class:`Drawing`. ``source`` names the input in messages.

    Raises
    ------
    ParseError : not XML, not SVG, or no usable size.
    RefusedError : unsafe or oversized input (see :mod:`svgkit.xmlsafe`), ``use`` cycles.
    """
    return parse_tree(parse_xml(data, source, limits), source, limits, languages)


def load(source: str | bytes | os.PathLike, limits: Limits = DEFAULT_LIMITS,
         languages: tuple[str, ...] = ("en",)) -> Drawing:
    """Parse an SVG from a file path, SVG bytes or a ``str`` of SVG text.

    A ``str`` whose first non-blank character is ``<`` is SVG text (a byte order mark
    before it is allowed: text read from a UTF-8 file with one); any other ``str`` is a path.

    Examples
    --------
    >>> d = load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><circle r="0"/><rect width="4" height="2"/></svg>')
    >>> len(d.paths), d.paths[0].tag, d.viewbox
    (1, 'rect', (0.0, 0.0, 10.0, 10.0))

    Raises
    ------
    InputError : the file cannot be read (its name and the reason are in the message),
        or any error of :func:`loads`.
    """
    data, name = read_source(source, limits)
    return loads(data, name, limits, languages)
