"""Synthetic decorated faces: a font face's outlines drawn as an outline, inline or shadow face.

Display typefaces decorate their letters in a few recurring ways, and an outline reader sees
each as a different drawing of the same letter: an *outline* face (``Bungee Outline``) is the
band along the letter's boundary, two contours for each of the letter's; an *inline* face
(``Bungee Inline``) cuts a thin line inside the strokes; a *shadow* face (``Bungee Shade``)
adds an offset copy behind the letter, apart from it by a gap. A raster model sees nearly the
same ink in all of them; an outline model that trained on text faces alone has never met those
contours (issue 12: SVG-Net's gap to ResNet-18 at scale is almost all on display families).
:func:`decorate_face` makes such a face from any face, exactly, with skia-pathops' stroke and
boolean operations (the library :mod:`svgkit.datasets.fonts` already unions contours with):

- ``outline``: the boundary stroked with a band of width ``w`` (round joins), the band's
  union: the letter hollow, its ink the band;
- ``inline``: the letter minus a groove of width ``t`` along its boundary eroded by ``r`` (the
  letter minus a band of ``2r`` along its boundary), so the groove runs inside the strokes;
  where a stroke is thinner than ``2r`` it has no groove;
- ``shadow``: the letter united with its copy moved by ``(s, s)`` (right and down, y down)
  minus the letter dilated by the gap ``g``.

Sizes are in ems and drawn per face from a generator seeded by family, style and kind
(``random.Random``, deterministic across runs and machines): ``w`` 0.025-0.05, ``t`` 0.012-0.025,
``r`` 0.03-0.05, ``s`` 0.04-0.08, ``g`` 0.015-0.03 em, so a corpus holds a spread of them.

A decorated face keeps its family (so the split by family keeps it on its family's side: it
can never put a decorated copy of a test font into training), takes the style ``"<style>
<Kind> (synthetic)"`` and has ``synthetic`` set to its kind, which :func:`~svgkit.datasets.fonts.glyph_svg`
writes as ``data-synthetic``; ``svgnet classify`` trains on such glyphs and never validates or
evaluates on them. Metrics and advances stay the face's; the bounds are the new outline's.
"""

from __future__ import annotations

import random
from dataclasses import replace
from typing import TYPE_CHECKING

from ..xmlwrite import number

if TYPE_CHECKING:  # fonts calls this module from extract_fonts: a runtime import would be a loop
    from .fonts import Face

#: The decorations :func:`decorate_face` draws.
DECORATIONS = ("outline", "inline", "shadow")

#: Each decoration's sizes, (low, high) in ems.
SIZES = {
    "outline": {"w": (0.025, 0.05)},
    "inline": {"t": (0.012, 0.025), "r": (0.03, 0.05)},
    "shadow": {"s": (0.04, 0.08), "g": (0.015, 0.03)},
}


def check_decorations(kinds) -> tuple[str, ...]:
    """``kinds`` (an iterable of names, or one comma-separated string) as a tuple, in
    :data:`DECORATIONS` order without repeats. Raises ValueError naming an unknown one."""
    names = [k.strip() for k in (kinds.split(",") if isinstance(kinds, str) else kinds) if k.strip()]
    unknown = [k for k in names if k not in DECORATIONS]
    if unknown:
        raise ValueError(f"unknown decoration {unknown[0]!r} (one of {', '.join(DECORATIONS)})")
    return tuple(k for k in DECORATIONS if k in names)


def face_sizes(face: "Face", kind: str) -> dict[str, float]:
    """The sizes of ``kind`` for ``face``, in font units (see the module doc)."""
    rng = random.Random(f"{face.family}\0{face.style}\0{kind}")
    return {name: face.units_per_em * rng.uniform(lo, hi) for name, (lo, hi) in SIZES[kind].items()}


def decorated_style(style: str, kind: str) -> str:
    """The style name of a face's ``kind`` decoration, which names its folder."""
    return f"{style} {kind.capitalize()} (synthetic)".strip()


def decorate_face(face: "Face", kind: str) -> "Face":
    """A new :class:`Face`: ``face``'s glyphs decorated as ``kind`` (:data:`DECORATIONS`).

    A glyph whose decoration skia-pathops cannot compute, or that comes out empty, sets the new
    face's ``problem`` naming the character (the face is then skipped, as a font face is).
    """
    import pathops

    if kind not in DECORATIONS:
        raise ValueError(f"unknown decoration {kind!r} (one of {', '.join(DECORATIONS)})")
    out = replace(face, style=decorated_style(face.style, kind), glyphs=[], synthetic=kind)  # a face's problem stays its problem
    if face.problem is not None:
        return out
    sizes = face_sizes(face, kind)
    for glyph in face.glyphs:
        try:
            path = _DRAW[kind](_parse(glyph.path_data, pathops), pathops, **sizes)
        except pathops.PathOpsError as e:
            out.problem = f"{kind} of {glyph.char!r}: skia-pathops failed ({e})"
            return out
        if not path.contours or path.area <= 0:
            out.problem = f"{kind} of {glyph.char!r} is empty"
            return out
        x0, y0, x1, y1 = path.bounds  # y down; Glyph.bounds are font units, y up
        out.glyphs.append(replace(glyph, path_data=_path_data(path),
                                  bounds=(x0, face.ascender - y1, x1, face.ascender - y0)))
    return out


def _parse(d: str, pathops):
    from fontTools.svgLib.path import parse_path

    path = pathops.Path()
    parse_path(d, path.getPen())
    return path


def _path_data(path) -> str:
    from fontTools.pens.svgPathPen import SVGPathPen

    pen = SVGPathPen(None, ntos=lambda v: number(v, 2))  # as the fonts' own outlines (fonts._outline)
    path.draw(pen)
    return pen.getCommands()


def _band(path, width: float, pathops):
    """The union of ``path``'s boundary stroked ``width`` wide (round joins, so no spikes)."""
    band = pathops.Path()
    band.addPath(path)
    band.stroke(width, pathops.LineCap.BUTT_CAP, pathops.LineJoin.ROUND_JOIN, 4)
    band.convertConicsToQuads()  # round joins are conics, which the boolean operations refuse
    return pathops.simplify(band, fix_winding=True)


def _op(a, b, op, pathops):
    return pathops.op(a, b, getattr(pathops.PathOp, op), fix_winding=True)


def _outline(path, pathops, w):
    return _band(path, w, pathops)


def _inline(path, pathops, t, r):
    inner = _op(path, _band(path, 2 * r, pathops), "DIFFERENCE", pathops)
    return _op(path, _band(inner, t, pathops), "DIFFERENCE", pathops)


def _shadow(path, pathops, s, g):
    grown = _op(path, _band(path, 2 * g, pathops), "UNION", pathops)
    copy = _op(path.transform(1, 0, 0, 1, s, s), grown, "DIFFERENCE", pathops)
    return _op(path, copy, "UNION", pathops)


_DRAW = {"outline": _outline, "inline": _inline, "shadow": _shadow}
