"""SVG source -> command tensors in one call, by a whole-document fast path where it applies.

:func:`tensorize` gives exactly ``load(source).to_tensors(max_paths, max_commands, quantize)``
(every field ``np.array_equal``, same dtypes and shapes, same ``dropped_paths``, same
exceptions). For the documents the compiled core fully understands it goes from the bytes
straight to the tensors in C (``svgkit._core.tensorize``: its own XML scanner, walk,
shapes and packing, no lxml, no Python objects per element); every other document, and
any call with ``quantize`` (or with sizes to_tensors refuses) or on the pure-Python
reference, runs the reference
(:func:`svgkit.loads` then :meth:`Drawing.to_tensors`). :data:`stats` counts which one
answered.

What the fast path accepts (anything else falls back, so it is never wrong, only slower):

* **XML**: UTF-8 bytes (optional BOM) of XML Chars, at most 9 MB; an optional
  ``<?xml version="1.0" [encoding="utf-8"] [standalone="yes|no"]?>`` declaration;
  comments, processing instructions, elements and attributes in ``'`` or ``"`` quotes;
  the references ``&lt; &gt; &amp; &quot; &apos; &#N; &#xN;``. No DOCTYPE (so no
  entities), no CDATA, ASCII names of at most 1,000 characters, at most
  ``min(limits.max_depth, 200)`` levels and ``limits.max_elements`` elements, well formed
  in every respect libxml2 checks (a doubt is a fallback, which then raises lxml's own
  error).
* **Namespaces**: ``xmlns`` and ``xmlns:p`` declarations per element scope; SVG elements
  unprefixed or prefixed, in the SVG namespace or none; elements of other namespaces are
  skipped with their subtree; prefixed attributes are ignored.
* **Root** ``<svg>``: a viewBox or both width and height (numbers or px, pt, pc, mm, cm,
  in; not zero or negative); no ``transform``, ``requiredExtensions`` or
  ``systemLanguage``; its ``display``, ``visibility`` and ``style`` as below.
* **Anywhere**: no ``<style>`` element.
* **Walked elements** (children of the root, ``g`` and ``a``): ``g``, ``a``, ``path``,
  ``rect``, ``circle``, ``ellipse``, ``line``, ``polyline``, ``polygon``; non-rendering,
  non-geometry and unknown elements are skipped with their subtree as the reference
  skips them. Nested ``svg``, ``use`` and ``switch`` fall back.
* **Attributes** of those: ``transform`` (every SVG 1.1 function; an invalid list is
  ignored, as the reference ignores it), ``display`` and ``visibility`` presentation
  attributes, lengths as numbers or absolute units (``%``, ``em``, ``ex``, ``rem``, or a
  ``_`` fall back; an invalid value takes the default, as the reference does), path
  data, points; a ``style`` attribute only when it mentions none of ``display``,
  ``visibility`` and ``transform`` (and has no CSS escape); no ``requiredExtensions``,
  ``systemLanguage`` or ``transform-origin``; ASCII values wherever they are read.
* **Output**: every coordinate finite and within the float32 range (the reference raises
  beyond it); no rounded ``rect`` so small that none of its pieces is drawn (the
  reference keeps its empty subpath).

Only the tensors are produced: no :class:`~svgkit.drawing.Drawing`, no styles and no
warnings. ``benchmarks/fast_agreement.py`` measures the fast path's share of a corpus
and checks it against the reference file by file.

:func:`flatten` is the same scanner and walk with a second product: each path's tag,
``id``, ``classes``, ``data`` and subpaths (bit-identical points), the viewBox, size and
root ``data`` that :func:`svgkit.load` would give, with no styles and no warnings (and
none of the output rule above: coordinates only have to be finite). Its subset is the
one above plus ``<style>`` elements whose sheets cannot change geometry: the sheets the
reference reads (``style`` elements in the SVG namespace or none, anywhere in the
document, whose ``type`` is absent, empty or ``text/css``) must be plain ASCII text up
to the end tag (no reference, CDATA, comment, child element or carriage return), and no
qualified rule of them may declare ``display``, ``visibility``, ``transform`` or
``transform-origin`` (:func:`svgkit.css.sheets_neutral`, cached per text; at-rules are
skipped by the reference, so they are neutral). Attribute values (``id``, ``class``,
``data-*``) are decoded as lxml decodes them, non-ASCII included. ``svgnet.data.read_sample``
reads scene files through it (``tests/test_fast_scene.py``).
"""

from __future__ import annotations

import os
from collections import Counter
from typing import NamedTuple

import numpy as np

from . import accel, css
from .drawing import Subpath
from .tensors import CommandTensors
from .xmlsafe import DEFAULT_LIMITS, Limits, read_source

__all__ = ["tensorize", "flatten", "FlatDrawing", "FlatPath", "stats"]

_U8, _F32, _BOOL, _I32, _F64 = (np.dtype(t) for t in (np.uint8, np.float32, np.bool_, np.int32, np.float64))

#: How many calls the fast path answered ("fast") and how many ran the reference ("fallback").
stats: Counter = Counter()

def tensorize(source: bytes | str | os.PathLike, max_paths: int = 64, max_commands: int = 64,
              quantize: int | None = None, limits: Limits = DEFAULT_LIMITS) -> CommandTensors:
    """``load(source, limits).to_tensors(max_paths, max_commands, quantize)``, fast where it can be.

    ``source`` is what :func:`svgkit.load` takes: a path, SVG bytes, or a ``str`` of SVG
    text. See the module docstring for the documents the fast path answers.

    >>> t = tensorize(b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><path d="M1 1L9 1L9 9Z"/></svg>', 2, 6)
    >>> t.commands.tolist()
    [[0, 1, 1, 3, 4, 4], [4, 4, 4, 4, 4, 4]]
    """
    if type(source) is bytes:
        data, name = source, "<svg>"
    else:
        data, name = read_source(source, limits)
    core = accel.core
    fast = getattr(core, "tensorize", None)
    P, S = max_paths, max_commands
    if (fast is not None and quantize is None and type(P) is int and type(S) is int and P >= 1 and S >= 2
            and len(data) <= limits.max_bytes and P * S <= 1 << 26):
        # Uninitialized: the core writes every byte (END padding, zeros, -1 indices, masks).
        empty = np.empty
        commands = empty((P, S), _U8)
        args = empty((P, S, 4, 2), _F32)
        arg_mask = empty((P, S, 4), _BOOL)
        command_mask = empty((P, S), _BOOL)
        path_index = empty(P, _I32)
        path_mask = empty(P, _BOOL)
        continues = empty(P, _BOOL)
        to_source = empty(6, _F64)
        viewbox = empty(4, _F64)
        size = empty(2, _F64)
        dropped = fast(data, P, S, commands, args, arg_mask, command_mask, path_index, path_mask, continues,
                       to_source, viewbox, size, min(limits.max_depth, 1 << 30), min(limits.max_elements, 1 << 60))
        if dropped is not None:
            stats["fast"] += 1
            return CommandTensors(commands=commands, args=args, arg_mask=arg_mask, command_mask=command_mask,
                                  path_mask=path_mask, path_index=path_index, continues=continues,
                                  to_source=to_source, viewbox=viewbox, size=size, dropped_paths=dropped)
    stats["fallback"] += 1
    from .reader import loads

    return loads(data, name, limits).to_tensors(max_paths, max_commands, quantize)


# -- flatten ------------------------------------------------------------------------------

_IDENTITY6 = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)


class FlatPath(NamedTuple):
    """One path of :func:`flatten`: what the Drawing's :class:`~svgkit.drawing.Path` holds
    besides its style (``tag``, ``id``, ``classes``, ``data``, ``subpaths``)."""

    tag: str
    id: str | None
    classes: tuple[str, ...]
    data: dict[str, str]
    subpaths: list[Subpath]


class FlatDrawing:
    """:func:`flatten`'s answer: a Drawing's geometry and identifying attributes, no styles.

    ``paths`` (list of :class:`FlatPath`, made on first use), ``viewbox``, ``width``,
    ``height``, ``source`` and ``data`` as :class:`~svgkit.drawing.Drawing` has them.
    Without making the paths: ``tags``, ``ids``, ``classes``, ``datas`` (one entry per
    path), ``kinds`` [n] uint8 and ``points`` [n, 4, 2] float64 of all paths' segments
    one after the other, ``spans`` [paths, 4] int64 (first segment, end segment, first
    subpath, end subpath) and ``subs`` [subpaths, 2] int64 (first segment, closed), and
    :meth:`subpaths` of path i. With ``numeric`` keys (flatten's argument): ``numspans``,
    per path None or, per key, (start, end) into ``numbers`` (float64) of the value's
    numbers when it is a list of finite SVG numbers (``np.array(value.split(), float)``
    gives them), else (-1, -1). ``skipped``: [k] int64, the paths that flatten's ``skip``
    left without geometry (their ``subpaths`` are empty; everything else as load gives it).
    """

    __slots__ = ("viewbox", "width", "height", "source", "data", "tags", "ids", "classes", "datas",
                 "kinds", "points", "spans", "subs", "numeric", "numbers", "numspans", "skipped", "_paths")

    def __init__(self, raw: tuple, source: str, numeric: tuple[str, ...] = ()) -> None:
        (vb, self.width, self.height, self.data, _styles, self.tags, self.ids, self.classes, self.datas,
         kinds, points, spans, subs, numbers, self.numspans, skipped) = raw
        self.numeric = numeric
        self.skipped = np.frombuffer(skipped, np.int64)
        self.numbers = np.frombuffer(numbers, np.float64)
        self.viewbox = vb
        self.source = source
        self.kinds = np.frombuffer(kinds, np.uint8)
        self.points = np.frombuffer(points, np.float64).reshape(-1, 4, 2)
        self.spans = np.frombuffer(spans, np.int64).reshape(-1, 4)
        self.subs = np.frombuffer(subs, np.int64).reshape(-1, 2)
        self._paths = None

    def __len__(self) -> int:
        return len(self.tags)

    def subpaths(self, i: int) -> list[Subpath]:
        """Path i's subpaths, as the Drawing's path holds them (views of :attr:`points`)."""
        seg0, seg1, sub0, sub1 = self.spans[i].tolist()
        firsts = self.subs[sub0:sub1, 0].tolist() + [seg1]
        closed = self.subs[sub0:sub1, 1].tolist()
        kinds, points = self.kinds, self.points
        return [Subpath(kinds[a:b], points[a:b], bool(c)) for a, b, c in zip(firsts, firsts[1:], closed)]

    def drawing(self, paths: list[int] | None = None):
        """A :class:`~svgkit.drawing.Drawing` of these paths (all by default), as load gives
        them but with the default style and no warnings."""
        from .drawing import Drawing, Path

        idx = range(len(self.tags)) if paths is None else paths
        return Drawing([Path(self.subpaths(i), tag=self.tags[i], id=self.ids[i], classes=self.classes[i],
                             data=self.datas[i]) for i in idx],
                       self.viewbox, self.width, self.height, source=self.source, data=self.data)

    def to_tensors(self, max_paths: int = 64, max_commands: int = 64, paths: list[int] | None = None) -> CommandTensors:
        """``self.drawing(paths).to_tensors(max_paths, max_commands)`` (every field equal, the
        same exceptions), packed straight from the flat arrays where the core can."""
        P, S = max_paths, max_commands
        idx = list(range(len(self.tags))) if paths is None else paths
        pack = getattr(accel.core, "pack_flat", None)
        if pack is not None and type(P) is int and type(S) is int and P >= 1 and S >= 2 and P * S <= 1 << 26:
            commands = np.full((P, S), 4, dtype=_U8)  # CMD_END
            args = np.zeros((P, S, 4, 2), dtype=_F32)
            arg_mask = np.zeros((P, S, 4), dtype=_BOOL)
            path_index = np.full(P, -1, dtype=_I32)
            continues = np.zeros(P, dtype=_BOOL)
            dropped, too_big = pack(self.kinds, self.points, self.spans, self.subs, idx, P, S,
                                    commands, args, arg_mask, path_index, continues)
            if not too_big:  # else the Drawing raises to_tensors' own error
                return CommandTensors(commands=commands, args=args, arg_mask=arg_mask, command_mask=commands != 4,
                                      path_mask=path_index >= 0, path_index=path_index, continues=continues,
                                      to_source=np.array(_IDENTITY6, dtype=_F64),
                                      viewbox=np.array(self.viewbox, dtype=_F64),
                                      size=np.array([self.width, self.height], dtype=_F64), dropped_paths=dropped)
        return self.drawing(idx).to_tensors(max_paths, max_commands)

    def nearest(self, candidates: list[int], radius: float, limit: int) -> list[int]:
        """Of the paths ``candidates`` (indices), those whose nearest point comes within
        ``radius`` of the origin (user units), nearest first (ties in the given order), at
        most ``limit`` of them.

        A point is any of a segment's four points (its control points included); the
        distance is ``sqrt(min(x*x + y*y))``, the same numbers in the compiled core and here.
        """
        if not candidates:
            return []
        fast = getattr(accel.core, "nearest_flat", None)
        if fast is not None and type(limit) is int and limit >= 0:
            return fast(self.points, self.spans, candidates, float(radius), limit)
        pts = self.points.reshape(-1, 2)
        d2 = np.einsum("ij,ij->i", pts, pts)
        # Every path's segments follow the previous path's: one reduceat over all of them.
        near = np.sqrt(np.minimum.reduceat(d2, self.spans[:, 0] * 4)[candidates])
        order = np.argsort(near, kind="stable")
        order = order[near[order] <= radius][:limit].tolist()
        return [candidates[k] for k in order]

    @property
    def paths(self) -> list[FlatPath]:
        if self._paths is None:
            self._paths = [FlatPath(t, i, c, dt, self.subpaths(k))
                           for k, (t, i, c, dt) in enumerate(zip(self.tags, self.ids, self.classes, self.datas))]
        return self._paths


def flatten(source: bytes | str | os.PathLike, limits: Limits = DEFAULT_LIMITS,
            numeric: tuple[str, ...] = (), skip: tuple[str, ...] = ()) -> FlatDrawing | None:
    """The geometry and identifying attributes ``load(source, limits)`` would give, or None.

    For every document it answers, path for path: the same ``tag``, ``id``, ``classes``
    and ``data``, and subpaths with equal kinds, bit-identical points and the same closed
    flags; the same ``viewbox``, ``width``, ``height`` and root ``data``. No styles and no
    warnings. None for any document outside the subset of the module docstring, widened
    by ``<style>`` sheets that cannot change geometry (no qualified rule declares
    ``display``, ``visibility``, ``transform`` or ``transform-origin``; plain ASCII text
    without references); then the caller runs :func:`svgkit.load`. :data:`stats` counts
    "flat" and "flat-fallback". ``numeric``: data-* keys (without the prefix, at most 8)
    whose number lists the core parses too (see :class:`FlatDrawing`). ``skip``: classes (at
    most 8) whose paths the caller reads for their attributes only: a path of such a class
    whose data opens with ``M x y x y`` is kept (load keeps it: it has a segment) without its
    geometry, the rest of its data unread, and listed in ``FlatDrawing.skipped``.
    """
    if type(source) is bytes:
        data, name = source, "<svg>"
    else:
        data, name = read_source(source, limits)
    fast = getattr(accel.core, "flatten", None)
    raw = None
    if fast is not None and len(data) <= limits.max_bytes:
        raw = fast(data, min(limits.max_depth, 1 << 30), min(limits.max_elements, 1 << 60), tuple(numeric),
                   tuple(skip))
    if raw is not None:
        sheets = raw[4]
        if sheets and any(s.strip() for s in sheets) and not css.sheets_neutral(tuple(sheets)):
            raw = None
    if raw is None:
        stats["flat-fallback"] += 1
        return None
    stats["flat"] += 1
    return FlatDrawing(raw, name, tuple(numeric))
