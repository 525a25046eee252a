"""The output types of the parser: :class:`Subpath`, :class:`Path`, :class:`PathStyle`, :class:`Drawing`.

Every Drawing satisfies the normalization contract (checked by :func:`check_normalized`):
segments are absolute Line or Cubic in the drawing's user space (SVG y-down, the root
viewBox's units) with every transform applied; styles are resolved values.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, ClassVar, Iterator, NamedTuple

import numpy as np

from .errors import NormalizationError, SvgWarning
from .pathdata import CUBIC, LINE
from .transform import IDENTITY, Affine


class Segment(NamedTuple):
    """One segment: ``kind`` is LINE (1) or CUBIC (2); points are (x, y) in user units.

    A Line's controls equal its end points, so every segment evaluates as a cubic.
    """

    kind: int
    start: tuple[float, float]
    c1: tuple[float, float]
    c2: tuple[float, float]
    end: tuple[float, float]


@dataclass
class Subpath:
    """A run of connected segments.

    kinds : (n,) uint8, LINE or CUBIC.
    points : (n, 4, 2) float64: start, control 1, control 2, end of each segment, user units.
    closed : True when the subpath ends with Z (a closing line back to the start is implied).
    """

    kinds: np.ndarray
    points: np.ndarray
    closed: bool = False

    def __len__(self) -> int:
        return len(self.kinds)

    def segments(self) -> Iterator[Segment]:
        for k, p in zip(self.kinds.tolist(), self.points.tolist()):
            yield Segment(k, tuple(p[0]), tuple(p[1]), tuple(p[2]), tuple(p[3]))

    @property
    def start(self) -> np.ndarray:
        return self.points[0, 0]


@dataclass(frozen=True)
class PathStyle:
    """Resolved presentation of one path. Colors are CSS color text or ``"none"``.

    stroke_width, stroke_dasharray, stroke_dashoffset : user units of the drawing, after
    transforms (a width of 2 under ``scale(3)`` is 6).
    opacity : the element's opacity times its ancestors' (group opacity folded in).
    """

    fill: str = "black"
    fill_opacity: float = 1.0
    fill_rule: str = "nonzero"
    stroke: str = "none"
    stroke_width: float = 1.0
    stroke_opacity: float = 1.0
    stroke_linecap: str = "butt"
    stroke_linejoin: str = "miter"
    stroke_miterlimit: float = 4.0
    stroke_dasharray: tuple[float, ...] | None = None
    stroke_dashoffset: float = 0.0
    opacity: float = 1.0
    paint_order: str = "normal"


@dataclass
class Path:
    """One visible element's geometry and style.

    tag : the source element's local name (``path``, ``rect``, ``circle``...).
    id, classes, data : the element's ``id``, ``class`` (split) and ``data-*`` attributes
        (keys without the ``data-`` prefix).
    clip_path : the ``clip-path`` reference, kept but not applied.
    """

    subpaths: list[Subpath]
    style: PathStyle = field(default_factory=PathStyle)
    tag: str = "path"
    id: str | None = None
    classes: tuple[str, ...] = ()
    data: dict[str, str] = field(default_factory=dict)
    clip_path: str | None = None

    def segments(self) -> Iterator[Segment]:
        for sp in self.subpaths:
            yield from sp.segments()

    @property
    def n_segments(self) -> int:
        return sum(len(s) for s in self.subpaths)

    def transformed(self, t: Affine, width_scale: float) -> "Path":
        subs = [Subpath(s.kinds, t.apply(s.points), s.closed) for s in self.subpaths]
        st = self.style
        st = replace(
            st,
            stroke_width=st.stroke_width * width_scale,
            stroke_dashoffset=st.stroke_dashoffset * width_scale,
            stroke_dasharray=None if st.stroke_dasharray is None else tuple(v * width_scale for v in st.stroke_dasharray),
        )
        return replace(self, subpaths=subs, style=st)


@dataclass
class Drawing:
    """A parsed SVG document: visible geometry in document order plus what was skipped.

    viewbox : (min-x, min-y, width, height) of the user space the paths are in.
    width, height : the document's size in px (from width/height, else the viewBox).
    preserve_aspect_ratio : the root's attribute, kept so ``to_svg`` renders the same.
    warnings : what was skipped or approximated, and why.
    to_source : maps this drawing's coordinates back to the source's user space
        (identity unless the drawing was normalized).
    source : the file name, or ``"<svg>"`` for data.
    data : the root element's ``data-*`` attributes (keys without the prefix), e.g. a
        scene file's metadata.

    Two conversions are methods too: ``to_tensors(max_paths=64, max_commands=64,
    quantize=None)`` is :func:`svgkit.tensors.to_tensors` and ``to_svg(precision=None)`` is
    :func:`svgkit.write.drawing_to_svg`. Those modules build on this one, so this module
    imports neither: ``svgkit/__init__.py``, which every import of svgkit runs first, sets
    the two attributes to those functions (one implementation, no import loop).
    """

    # Set by svgkit/__init__.py (see the docstring); declared here so readers and type checkers see them.
    to_tensors: ClassVar[Callable[..., Any]]
    to_svg: ClassVar[Callable[..., str]]

    paths: list[Path]
    viewbox: tuple[float, float, float, float]
    width: float
    height: float
    preserve_aspect_ratio: str | None = None
    warnings: list[SvgWarning] = field(default_factory=list)
    to_source: Affine = IDENTITY
    source: str = "<svg>"
    data: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.paths)

    def bbox(self) -> tuple[float, float, float, float] | None:
        """(min x, min y, max x, max y) of all control points, or None for an empty drawing."""
        pts = [s.points.reshape(-1, 2) for p in self.paths for s in p.subpaths]
        if not pts:
            return None
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def transformed(self, t: Affine, viewbox: tuple[float, float, float, float]) -> "Drawing":
        """The drawing mapped by ``t`` into a new user space with the given viewBox."""
        s = t.mean_scale
        return replace(
            self,
            paths=[p.transformed(t, s) for p in self.paths],
            viewbox=viewbox,
            to_source=self.to_source @ t.inverse(),
        )

    def normalized(self, box: float = 1.0, fit: str = "viewbox") -> "Drawing":
        """Map the geometry into the square ``[0, box] x [0, box]``, keeping the aspect ratio.

        ``fit="viewbox"`` maps the viewBox (centred, like ``xMidYMid meet``);
        ``fit="bbox"`` maps the bounding box of the geometry instead. The map is kept
        in ``to_source`` so :meth:`denormalized` undoes it.

        >>> from svgkit import load
        >>> d = load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 12"><path d="M0 0H24"/></svg>')
        >>> n = d.normalized(box=2)
        >>> n.paths[0].subpaths[0].points[0, 3].tolist(), n.viewbox
        ([2.0, 0.5], (0.0, 0.0, 2.0, 2.0))
        """
        if fit == "bbox":
            bb = self.bbox()
            x0, y0, x1, y1 = bb if bb is not None else (0.0, 0.0, 1.0, 1.0)
            vx, vy, vw, vh = x0, y0, max(x1 - x0, 1e-12), max(y1 - y0, 1e-12)
        elif fit == "viewbox":
            vx, vy, vw, vh = self.viewbox
        else:
            raise ValueError(f"fit must be 'viewbox' or 'bbox', not {fit!r}")
        s = box / max(vw, vh)
        tx = (box - vw * s) / 2 - vx * s
        ty = (box - vh * s) / 2 - vy * s
        return self.transformed(Affine(s, 0.0, 0.0, s, tx, ty), (0.0, 0.0, float(box), float(box)))

    def denormalized(self) -> "Drawing":
        """Back to the source's user space (the inverse of :meth:`normalized`)."""
        x, y, w, h = self.viewbox
        corners = self.to_source.apply(np.array([[x, y], [x + w, y + h]], dtype=np.float64))
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        vb = (float(lo[0]), float(lo[1]), float(hi[0] - lo[0]), float(hi[1] - lo[1]))
        return replace(self.transformed(self.to_source, vb), to_source=IDENTITY)


def check_normalized(drawing: Drawing) -> None:
    """Raise :class:`~svgkit.errors.NormalizationError` (an AssertionError) if the drawing
    breaks the normalization contract.

    Tests call it on every parser output: only Line/Cubic segments, (n, 4, 2) finite
    float64 points, connected segments, Lines whose controls are their end points,
    non-negative stroke widths, opacities in [0, 1]. The checks are explicit, not
    ``assert`` statements, so they also run under ``python -O``.
    """
    def need(ok, message) -> None:
        if not ok:
            raise NormalizationError(message)

    for i, p in enumerate(drawing.paths):
        need(p.subpaths, f"path {i} has no subpaths")
        for s in p.subpaths:
            k, pts = s.kinds, s.points
            need(pts.dtype == np.float64 and pts.ndim == 3 and pts.shape[1:] == (4, 2),
                 f"path {i}: points of shape {pts.shape} and type {pts.dtype}, not (n, 4, 2) float64")
            need(len(k) == len(pts) > 0, f"path {i}: {len(k)} kinds for {len(pts)} segments")
            need(set(np.unique(k).tolist()) <= {LINE, CUBIC}, f"path {i}: segment kinds {np.unique(k)}")
            need(np.isfinite(pts).all(), f"path {i}: non-finite coordinates")
            need(np.array_equal(pts[1:, 0], pts[:-1, 3]), f"path {i}: segments not connected")
            lines = pts[k == LINE]
            need(np.array_equal(lines[:, 1], lines[:, 0]) and np.array_equal(lines[:, 2], lines[:, 3]),
                 f"path {i}: a line whose control points are not its end points")
        st = p.style
        need(st.stroke_width >= 0, f"path {i}: negative stroke width {st.stroke_width}")
        for name in ("opacity", "fill_opacity", "stroke_opacity"):
            a = getattr(st, name)
            need(0.0 <= a <= 1.0, f"path {i}: {name.replace('_', '-')} {a} outside [0, 1]")
        need(st.fill_rule in ("nonzero", "evenodd"), f"path {i}: fill-rule {st.fill_rule!r}")
