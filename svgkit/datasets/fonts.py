"""Font glyphs -> one SVG file per glyph, with fontTools (TrueType, CFF OpenType, WOFF, WOFF2, collections).

The contract: for every usable font face, :func:`extract_fonts` (and :func:`extract_glyphs` for one
font file) writes ``OUT/<slug>/<name>.svg`` for each requested character (default
:data:`DEFAULT_CHARS`, the 62 characters ``0-9 a-z A-Z``), where

- ``<slug>`` is ``face_slug(family, style)``, e.g. ``dejavu-sans-bold``: ASCII, lower case, ``-``
  between words; family and style come from the ``name`` table, typographic names (nameID 16/17)
  first, else nameID 1/2;
- ``<name>`` is ``char_file_name(c)``: ``digit-0``, ``lower-a``, ``upper-A``, else ``u0021``, so
  ``a`` and ``A`` never collide on a case-insensitive file system;
- each file is one ``<svg>`` with one ``<path d>``, the glyph's outline as the font draws it
  (TrueType quadratics stay ``Q``; svgkit makes them exact cubics) **with overlapping contours
  merged** (see below), in **font units** with the y
  axis flipped for SVG: ``x_svg = x_font``, ``y_svg = ascender - y_font``, where ascender and
  descender are the ``hhea`` table's (required in every TrueType/OpenType font, and what most
  renderers use for the line box). The baseline is at ``y = ascender``, the top of the line box at
  0. The viewBox is the advance box ``0 0 advance (ascender - descender)``, grown outwards just
  enough (to whole font units) to hold an outline that reaches past it (italic overhangs,
  negative side bearings, the rare descender below the line box: :func:`glyph_box`), so the
  whole glyph is always in view; ``width``/``height`` are the viewBox's size;
- the root carries ``data-char``, ``data-codepoint`` (decimal), ``data-glyph-name``,
  ``data-font-family``, ``data-font-style``, ``data-font-file`` (the file's name, no folder),
  ``data-font-number`` (collections only: the face's index), ``data-units-per-em``,
  ``data-ascender``, ``data-descender`` and ``data-advance`` (all font units), and
  ``data-overlaps`` (``removed`` or ``kept``);
- files are written atomically, and every file loads with :func:`svgkit.load` as one path with
  no warnings.

Overlaps: variable fonts draw a letter from pieces that overlap (a serif laid over a stem, the
two strokes of an ``x``), and their static instances, as npm's ``@fontsource`` packages carry
them, keep the pieces: 12-14 % of the glyphs of 537 families. The ink is the same either way,
but an outline reader sees the pieces. So every outline is the union of its contours (the
non-zero fill the font means), computed by skia-pathops, the library fontTools'
``removeOverlaps`` and fontmake use for the same job: the contours that remain are the ink's
boundary, holes included, and points where contours crossed are written to 1/100 font unit.
``remove_overlaps=False`` (``svgkit fonts --keep-overlaps``) writes the contours as drawn. A
glyph whose union fails, or is empty (contours that cancel out), skips its face, naming the
character.

A face is used whole or not at all, so every extracted family has the full character set. It
is **skipped** (reported with the reason, not an error) when it

- has a symbol cmap (platform 3, encoding 0) or no Unicode cmap at all;
- lacks any requested character (the message lists them) or maps one to ``.notdef``;
- draws any of them as an empty outline (no contours, or a zero-area box);
- is a symbol or placeholder font in disguise: most letters are drawn by glyphs whose names
  (``post`` table or CFF charset) belong to other characters (``a`` -> ``alpha``, as in Symbol
  fonts, or Adobe's Zapf Dingbats names ``a1``...``a191``, as in URW's D050000L), or the
  characters share so few outlines that fewer than half are distinct (a font that draws every
  letter as the same box);
- is a pictograph font whose letters are not letters (:func:`pictograph_problem`): at least
  90 % of the characters have one and the same bounding box (keycap fonts such as Linux
  Biolinum Keyboard, every letter inside the same key; also block fonts such as Monofett,
  while pixel fonts, whose capitals share a cell and lowercase another, are kept), or, when both are requested, the lowercase letters
  without ascenders (``acemnorsuvwxz``) are about as tall as the flat-topped capitals (median
  top at least 0.9 of theirs above the baseline: dingbats, keycaps, caps-only fonts, where
  ``a`` and ``A`` are one drawing);
- has no usable metrics (``hhea`` ascender <= descender, or an advance width <= 0);
- has the same family and style as a face already extracted in the same run (the first file, in
  sorted order, wins);
- has a family, style or glyph name (or a file name) with a control character that an XML
  file cannot hold.

A folder among the inputs that holds no font file at all is an error (exit 1), not an empty
success. One Ctrl-C stops the job; glyph files are written atomically, so running it again
resumes with the missing ones.

A file that fontTools cannot read (not a font, truncated, corrupt tables) **fails** with a
:class:`FontError` naming it; the batch goes on with the other files. A collection (``.ttc``,
``.otc``) is read face by face, and one unreadable face fails the file.

Resuming: a glyph file that exists, is at least as new as its font file and was written with
the same overlap rule (its ``data-overlaps``) is left as it is (``force=True`` rewrites it); a
font whose files are all up to date still counts as extracted.
Variable fonts give their default instance.

Decorated faces (``decorate``, ``svgkit fonts --decorate outline,inline,shadow``): every
extracted face is written again as each synthetic face asked for, drawn from its outlines
(:mod:`svgkit.datasets.decorate`), in ``OUT/<slug>/`` of the style ``"<style> Outline
(synthetic)"`` and so on, with ``data-synthetic`` on the root; the family is the face's.
"""

from __future__ import annotations

import logging
import math
import os
import re
import string
import unicodedata
from collections import Counter, deque
from dataclasses import dataclass, field, replace
from multiprocessing.pool import AsyncResult
from pathlib import Path
from typing import Callable, Iterable

from . import require
from ..files import Report, check_output_folder, describe_error, remove_temporaries, worker_pool
from ..errors import InputError, printable
from ..xmlwrite import Raw, check_xml_chars, element, number

__all__ = [
    "DEFAULT_CHARS", "FONT_SUFFIXES", "FontError", "Glyph", "Face", "FontResult", "FontReport",
    "char_file_name", "face_slug", "check_chars", "find_fonts", "pictograph_problem", "read_faces", "glyph_box",
    "glyph_svg",
    "write_face", "extract_glyphs", "extract_fonts",
]

#: The characters extracted unless asked otherwise: ``0-9``, ``a-z``, ``A-Z`` (62).
DEFAULT_CHARS = string.digits + string.ascii_lowercase + string.ascii_uppercase

#: File name endings (any case) that :func:`find_fonts` picks up in folders.
FONT_SUFFIXES = (".ttf", ".otf", ".ttc", ".otc", ".woff", ".woff2")

_SVG_NS = "http://www.w3.org/2000/svg"


class FontError(InputError):
    """A font file that cannot be read. The message names the file and the problem."""


@dataclass(frozen=True)
class Glyph:
    """One character's outline. ``path_data`` is SVG ``d`` in font units, y flipped (see module doc)."""

    char: str
    glyph_name: str
    advance: int
    path_data: str
    bounds: tuple[float, float, float, float]  # xMin, yMin, xMax, yMax of the outline, font units, y up


@dataclass
class Face:
    """One font face as read, before anything is written.

    source : the file, plus ``#n`` for face n of a collection; names the face in reports.
    font_number : the face's index in a collection, None for a single font file.
    ascender, descender, units_per_em : ``hhea`` ascender and descender, ``head`` unitsPerEm.
    glyphs : the requested characters' outlines, in request order (empty when ``problem`` is set
        before drawing).
    problem : why the face is not usable, or None.
    overlaps : "removed" (the outlines are the union of their contours) or "kept" (as drawn).
    synthetic : None for a face as the font draws it, else the decoration that drew this one
        from it (:mod:`svgkit.datasets.decorate`).
    """

    path: Path
    source: str
    font_number: int | None
    family: str
    style: str
    units_per_em: int
    ascender: int
    descender: int
    glyphs: list[Glyph] = field(default_factory=list)
    problem: str | None = None
    overlaps: str = "removed"
    synthetic: str | None = None

    @property
    def slug(self) -> str:
        return face_slug(self.family, self.style, fallback=self.path.stem)


@dataclass
class FontResult:
    """What happened to one face: written to ``folder``, or skipped with ``skipped`` as the reason."""

    source: str
    family: str
    style: str
    folder: Path | None = None
    written: int = 0
    up_to_date: int = 0
    skipped: str | None = None
    synthetic: str | None = None

    def as_dict(self) -> dict:
        return {"source": self.source, "family": self.family, "style": self.style,
                "folder": None if self.folder is None else str(self.folder), "written": self.written,
                "up_to_date": self.up_to_date, "skipped": self.skipped, "synthetic": self.synthetic}


@dataclass
class FontReport(Report):
    """A :class:`~svgkit.files.Report` over font faces, plus glyph file counts.

    ``done`` holds the faces extracted (or already up to date), ``skipped`` the unusable faces
    with reasons, ``failed`` the unreadable files; ``fonts`` one :class:`FontResult` per face.
    """

    verb: str = "extracted"
    fonts: list[FontResult] = field(default_factory=list)

    @property
    def glyphs_written(self) -> int:
        return sum(r.written for r in self.fonts)

    @property
    def glyphs_up_to_date(self) -> int:
        return sum(r.up_to_date for r in self.fonts)

    @property
    def families(self) -> int:
        return len({r.family for r in self.fonts if r.skipped is None})

    def summary(self) -> str:
        w, u = self.glyphs_written, self.glyphs_up_to_date
        synthetic = sum(r.synthetic is not None and r.skipped is None for r in self.fonts)
        return (f"{len(self.done):,} fonts extracted ({self.families:,} families"
                + (f"; {synthetic:,} of the fonts synthetic" if synthetic else "") + "), "
                f"{w + u:,} glyph files ({w:,} written, {u:,} up to date), "
                f"{len(self.skipped):,} skipped, {len(self.failed):,} failed")

    def as_dict(self) -> dict:
        out = super().as_dict()
        out.update(glyphs_written=self.glyphs_written, glyphs_up_to_date=self.glyphs_up_to_date,
                   families=self.families, fonts=[r.as_dict() for r in self.fonts])
        return out


def char_file_name(char: str) -> str:
    """The file name stem for one character, distinct from every other's even ignoring case.

    Examples
    --------
    >>> [char_file_name(c) for c in "0aA"]
    ['digit-0', 'lower-a', 'upper-A']
    >>> char_file_name("!"), char_file_name("é")
    ('u0021', 'u00e9')
    """
    if char in string.digits:
        return f"digit-{char}"
    if char in string.ascii_lowercase:
        return f"lower-{char}"
    if char in string.ascii_uppercase:
        return f"upper-{char}"
    return f"u{ord(char):04x}"


def face_slug(family: str, style: str, fallback: str = "font") -> str:
    """A folder name for a face: ASCII, lower case, words joined by ``-``.

    Accents are dropped (NFKD); a name with no ASCII letters or digits left uses ``fallback``
    (the font file's stem) instead.

    Examples
    --------
    >>> face_slug("DejaVu Sans", "Bold")
    'dejavu-sans-bold'
    >>> face_slug("Noto Sans", "Condensed ExtraBold Italic")
    'noto-sans-condensed-extrabold-italic'
    >>> face_slug("明朝", "", fallback="MyFont-W3")
    'myfont-w3'
    """
    def slug(text: str) -> str:
        text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
        return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")

    return slug(f"{family} {style}") or slug(fallback) or "font"


def check_chars(chars: str) -> str:
    """The characters to extract, duplicates removed, order kept.

    Raises
    ------
    InputError : empty, or a whitespace or control character (those have no outline).

    Examples
    --------
    >>> check_chars("abca")
    'abc'
    """
    out = "".join(dict.fromkeys(chars))
    if not out:
        raise InputError("no characters to extract")
    bad = [c for c in out if c.isspace() or unicodedata.category(c).startswith("C")]
    if bad:
        raise InputError(f"characters without an outline cannot be extracted: {', '.join(repr(c) for c in bad)}")
    return out


def find_fonts(inputs: Iterable[str | os.PathLike]) -> list[Path]:
    """Files named directly plus every font file (:data:`FONT_SUFFIXES`) under named folders.

    Sorted within each folder, no duplicates (a symbolic link to a file already listed is left
    out). Raises InputError for an input that does not exist.
    """
    out: list[Path] = []
    seen: set[Path] = set()  # resolved paths
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix.lower() in FONT_SUFFIXES and q.is_file())
        elif p.exists():
            found = [p]
        else:
            raise InputError(f"{p}: no such file or folder")
        for q in found:
            key = q.resolve()
            if key not in seen:
                seen.add(key)
                out.append(q)
    return out


# --- reading ---------------------------------------------------------------------------------

def _claimed_char(glyph_name: str) -> str | None:
    """The character a glyph's name stands for (AGL names, ``uniXXXX``, ``uXXXX``), or None.

    Suffixes (``a.sc``) are dropped; ligature names (``f_i``) and meaningless names (``glyph12``,
    ``cid00042``) claim nothing.
    """
    from fontTools import agl

    base = glyph_name.split(".", 1)[0]
    if not base or "_" in base:
        return None
    if _DINGBAT_NAME.fullmatch(base):
        return "\u2701"  # Adobe's Zapf Dingbats names a1..a191 (zapfdingbats.txt): a dingbat
    u = agl.toUnicode(base)
    return u if len(u) == 1 else None


_DINGBAT_NAME = re.compile(r"a[1-9][0-9]{0,2}")

#: Lowercase letters without ascender or descender, and flat-topped capitals: the x-height and
#: cap-height references of :func:`pictograph_problem`.
_X_HEIGHT, _CAP_HEIGHT = "acemnorsuvwxz", "EFHIKLMNTUVWXYZ"


def pictograph_problem(bounds: dict[str, tuple[float, float, float, float]], units_per_em: int) -> str | None:
    """Why a face's "letters" are pictographs, or None (see the module doc).

    ``bounds``: each character's outline bounds (xMin, yMin, xMax, yMax), font units, y up.

    Examples
    --------
    >>> key = (120, -212, 1000, 754)  # every letter inside the same key
    >>> pictograph_problem({c: key for c in "abcdefgH"}, 1000)
    'keycap, pictograph or block font: 8 of 8 characters have the same bounding box'
    >>> text = {"x": (0, 0, 500, 500), "o": (0, -10, 500, 510), "H": (0, 0, 600, 700)}
    >>> pictograph_problem(text, 1000) is None
    True
    >>> pictograph_problem({"x": (0, 0, 500, 690), "H": (0, 0, 600, 700)}, 1000)
    'pictograph or caps-only font: the lowercase letters are as tall as the capitals (x-height 0.99 of the cap height)'
    """
    q = max(units_per_em, 1) / 100  # boxes compared to 1 % of the em
    boxes = Counter(tuple(round(v / q) for v in b) for b in bounds.values())
    same = boxes.most_common(1)[0][1] if boxes else 0
    if len(bounds) >= 4 and same >= 0.9 * len(bounds):
        return (f"keycap, pictograph or block font: {same} of {len(bounds)} characters have the same "
                "bounding box")
    low = sorted(bounds[c][3] for c in _X_HEIGHT if c in bounds)
    cap = sorted(bounds[c][3] for c in _CAP_HEIGHT if c in bounds)
    if low and cap:
        x_height, cap_height = low[len(low) // 2], cap[len(cap) // 2]
        if cap_height > 0 and x_height >= 0.9 * cap_height:
            return ("pictograph or caps-only font: the lowercase letters are as tall as the capitals "
                    f"(x-height {x_height / cap_height:.2f} of the cap height)")
    return None


def _impostor_letters(chars: str, names: dict[str, str]) -> list[tuple[str, str]]:
    """Characters whose glyph name belongs to another character (case ignored)."""
    out = []
    for c in chars:
        claimed = _claimed_char(names[c])
        if claimed is not None and claimed.casefold() != c.casefold():
            out.append((c, names[c]))
    return out


def _bounds(glyph_set, name: str) -> tuple[float, float, float, float] | None:
    """The outline's tight bounds in font units (y up), or None when it encloses no area."""
    from fontTools.pens.boundsPen import BoundsPen

    pen = BoundsPen(glyph_set)
    glyph_set[name].draw(pen)
    if pen.bounds is None:
        return None
    x0, y0, x1, y1 = pen.bounds
    return pen.bounds if x1 > x0 and y1 > y0 else None


def _short_list(chars: Iterable[str], limit: int = 62) -> str:
    chars = list(chars)
    text = "".join(chars[:limit])
    return text + ("..." if len(chars) > limit else "")


def _outline(glyph_set, name: str, flip: tuple, pathops) -> str:
    """SVG path data of glyph ``name``, y flipped by ``flip``; the union of its contours when
    ``pathops`` is the skia-pathops module (None: as drawn).

    Raises ``pathops.PathOpsError`` where skia-pathops cannot compute the union.
    """
    from fontTools.pens.svgPathPen import SVGPathPen
    from fontTools.pens.transformPen import TransformPen

    # Two decimals: font outlines are integers (TrueType's implied on-curve points halves), and
    # the crossings the union adds are float32 values whose full repr says nothing more.
    pen = SVGPathPen(glyph_set, ntos=lambda v: number(v, 2))
    if pathops is None:
        glyph_set[name].draw(TransformPen(pen, flip))
        return pen.getCommands()
    path = pathops.Path()
    glyph_set[name].draw(path.getPen(glyphSet=glyph_set))  # components drawn in place
    pathops.simplify(path, fix_winding=True, keep_starting_points=False).draw(TransformPen(pen, flip))
    return pen.getCommands()


def _read_face(font, path: Path, source: str, font_number: int | None, chars: str, pathops=None) -> Face:
    """Everything about one open ``TTFont`` that writing needs; sets ``problem`` if unusable.
    ``pathops``: the skia-pathops module to merge overlapping contours with, None to keep them."""
    union_failed = pathops.PathOpsError if pathops is not None else ()
    name = font["name"]
    family = (name.getDebugName(16) or name.getDebugName(1) or "").strip()
    style = (name.getDebugName(17) or name.getDebugName(2) or "").strip()
    hhea = font["hhea"]
    face = Face(path, source, font_number, family or path.stem, style, int(font["head"].unitsPerEm),
                int(hhea.ascent), int(hhea.descent), overlaps="removed" if pathops is not None else "kept")

    cmap_table = font["cmap"]
    if any(t.platformID == 3 and t.platEncID == 0 for t in cmap_table.tables):
        face.problem = "symbol font (cmap platform 3, encoding 0)"
        return face
    cmap = font.getBestCmap()
    if not cmap:
        face.problem = "no Unicode cmap"
        return face
    missing = [c for c in chars if ord(c) not in cmap or font.getGlyphID(cmap[ord(c)]) == 0]  # 0: .notdef
    if missing:
        face.problem = f"lacks {len(missing)} of {len(chars)} characters: {_short_list(missing)}"
        return face
    names = {c: cmap[ord(c)] for c in chars}
    impostors = _impostor_letters(chars, names)
    if impostors and 2 * len(impostors) > len(chars):
        shown = ", ".join(f"{c!r} -> {g!r}" for c, g in impostors[:3])
        face.problem = (f"symbol font: {len(impostors)} of {len(chars)} characters are drawn by glyphs "
                        f"named for other characters ({shown})")
        return face
    if face.ascender <= face.descender:
        face.problem = f"no usable metrics: hhea ascender {face.ascender} <= descender {face.descender}"
        return face

    glyph_set = font.getGlyphSet()
    hmtx = font["hmtx"]
    bounds = {c: _bounds(glyph_set, names[c]) for c in chars}
    empty = [c for c in chars if bounds[c] is None]
    if empty:
        face.problem = f"empty outline for {len(empty)} of {len(chars)} characters: {_short_list(empty)}"
        return face
    flip = (1, 0, 0, -1, 0, face.ascender)  # x_svg = x, y_svg = ascender - y
    for c in chars:
        g = names[c]
        advance = int(hmtx[g][0])
        if advance <= 0:
            face.problem = f"no usable metrics: advance width {advance} for {c!r}"
            face.glyphs = []
            return face
        try:
            path_data = _outline(glyph_set, g, flip, pathops)
        except union_failed as e:  # a face is used whole, so it goes
            face.problem = (f"the overlaps of {c!r} cannot be removed ({type(e).__name__}: {e}); "
                            f"--keep-overlaps writes the contours as drawn")
            face.glyphs = []
            return face
        if not path_data:  # contours that cancel out under the non-zero rule: no ink to write
            face.problem = f"the contours of {c!r} cover no area (their union is empty)"
            face.glyphs = []
            return face
        face.glyphs.append(Glyph(c, g, advance, path_data, bounds[c]))
    for what, text in (("family name", face.family), ("style name", face.style), ("file name", path.name),
                       *((f"glyph name for {gl.char!r}", gl.glyph_name) for gl in face.glyphs)):
        try:
            check_xml_chars(text, what)
        except InputError as e:  # the glyph files could not be parsed back
            face.problem, face.glyphs = str(e), []
            return face
    distinct = len({gl.path_data for gl in face.glyphs})
    if 2 * distinct < len(chars):
        face.problem = f"placeholder font: only {distinct} distinct outlines for {len(chars)} characters"
    else:
        face.problem = pictograph_problem(bounds, face.units_per_em)
    if face.problem is not None:
        face.glyphs = []
    return face


def read_faces(font_path: str | os.PathLike, chars: str = DEFAULT_CHARS, remove_overlaps: bool = True) -> list[Face]:
    """Read every face of a font file (one, or each of a collection's) for ``chars``.

    Unusable faces come back with ``problem`` set (see the module doc), usable ones with every
    glyph drawn: as the union of its contours, or as drawn with ``remove_overlaps=False``.

    Raises
    ------
    FontError : the file is not a font fontTools can read, or is corrupt.
    OSError : the file cannot be opened.
    """
    require("fontTools", "fonts")
    pathops = require("pathops", "fonts") if remove_overlaps else None
    from fontTools.ttLib import TTCollection, TTFont, TTLibError

    # fontTools logs harmless oddities (an old 'created' timestamp in head) without naming the
    # file; real damage raises and is reported per file instead.
    logging.getLogger("fontTools").setLevel(logging.ERROR)

    path = Path(font_path)
    chars = check_chars(chars)
    with open(path, "rb") as fh:
        head = fh.read(4)
    try:
        if head == b"ttcf":
            with TTCollection(path, lazy=True) as coll:
                return [_read_face(font, path, f"{path}#{i}", i, chars, pathops)
                        for i, font in enumerate(coll.fonts)]
        with TTFont(path, lazy=True) as font:
            return [_read_face(font, path, str(path), None, chars, pathops)]
    except TTLibError as e:
        raise FontError(f"{path}: not a readable font: {e}") from e
    except Exception as e:
        # fontTools reads tables lazily and reports damage as whatever its parser hit first
        # (struct.error, AssertionError, IndexError, KeyError for a missing table...).
        raise FontError(f"{path}: not a readable font (corrupt data: {type(e).__name__}: {e})") from e


# --- writing ---------------------------------------------------------------------------------

def glyph_box(face: Face, glyph: Glyph) -> tuple[int, int, int, int]:
    """The viewBox as (x0, y0, x1, y1) in SVG user units (font units, y down).

    The advance box ``0 0 advance (ascender - descender)``, grown outwards (to whole units) just
    enough to hold an outline that reaches past it.
    """
    bx0, by0, bx1, by1 = glyph.bounds
    return (min(0, math.floor(bx0)), min(0, math.floor(face.ascender - by1)),
            max(glyph.advance, math.ceil(bx1)), max(face.ascender - face.descender, math.ceil(face.ascender - by0)))


def glyph_svg(face: Face, glyph: Glyph) -> str:
    """The SVG text of one glyph file (see the module doc for the layout and attributes)."""
    x0, y0, x1, y1 = glyph_box(face, glyph)
    w, h = number(x1 - x0), number(y1 - y0)
    attrs = {
        "xmlns": _SVG_NS,
        "viewBox": f"{number(x0)} {number(y0)} {w} {h}",
        "width": w,
        "height": h,
        "data-char": glyph.char,
        "data-codepoint": str(ord(glyph.char)),
        "data-glyph-name": glyph.glyph_name,
        "data-font-family": face.family,
        "data-font-style": face.style,
        "data-font-file": face.path.name,
    }
    if face.font_number is not None:
        attrs["data-font-number"] = str(face.font_number)
    attrs.update({"data-units-per-em": str(face.units_per_em), "data-ascender": str(face.ascender),
                  "data-descender": str(face.descender), "data-advance": str(glyph.advance),
                  "data-overlaps": face.overlaps})
    if face.synthetic is not None:
        attrs["data-synthetic"] = face.synthetic
    return element("svg", attrs, children=[element("path", {"d": Raw(glyph.path_data)})]) + "\n"


def _root_has(path: Path, text: bytes) -> bool:
    """Whether the root tag of a glyph file written by :func:`glyph_svg` holds ``text``."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    return text in head[:head.find(b">")]


def write_face(face: Face, out_dir: str | os.PathLike, force: bool = False) -> FontResult:
    """Write a usable face's glyph files under ``out_dir/<slug>/``, leaving up-to-date ones.

    A file counts as up to date when it exists, its mtime is at least the font file's and its
    ``data-overlaps`` is the face's (a file written before the attribute existed is stale).
    """
    from ..files import write_atomic

    if face.problem is not None:
        return FontResult(face.source, face.family, face.style, skipped=face.problem, synthetic=face.synthetic)
    folder = Path(out_dir) / face.slug
    font_mtime = face.path.stat().st_mtime
    marker = f'data-overlaps="{face.overlaps}"'.encode()
    result = FontResult(face.source, face.family, face.style, folder=folder, synthetic=face.synthetic)
    for glyph in face.glyphs:
        target = folder / f"{char_file_name(glyph.char)}.svg"
        if not force:
            try:
                if target.stat().st_mtime >= font_mtime and _root_has(target, marker):
                    result.up_to_date += 1
                    continue
            except FileNotFoundError:
                pass
        write_atomic(target, glyph_svg(face, glyph))
        result.written += 1
    return result


def extract_glyphs(font_path: str | os.PathLike, out_dir: str | os.PathLike, chars: str = DEFAULT_CHARS,
                   force: bool = False, remove_overlaps: bool = True) -> list[FontResult]:
    """Extract ``chars`` from one font file (every face of a collection) into ``out_dir``.

    Returns one :class:`FontResult` per face: written (``folder`` set) or skipped (``skipped``
    holds the reason). Raises :class:`FontError` for a file that cannot be read.
    """
    return [write_face(f, out_dir, force) for f in read_faces(font_path, chars, remove_overlaps)]


def _write(face: Face, out_dir, force: bool, report: FontReport, verbose: bool) -> bool:
    """Write one face into ``report`` (done, skipped or failed); False where writing failed."""
    try:
        result = write_face(face, out_dir, force)
    except (OSError, InputError) as e:  # OutputError names the glyph file
        report.failed.append((face.source, describe_error(face.source, e, verbose)))
        return False
    report.fonts.append(result)
    if result.skipped is None:
        report.done.append(face.source)
    else:
        report.skipped.append((face.source, f"{face.source}: {result.skipped}"))
    return True


def _read(path: Path, chars: str, remove_overlaps: bool, verbose: bool) -> list[Face] | str:
    """One font file's faces, or the line that says why it cannot be read (one bad file never
    stops the batch)."""
    try:
        return read_faces(path, chars, remove_overlaps)
    except Exception as e:
        return describe_error(str(path), e, verbose)


def _face(face: Face, out_dir, force: bool, decorate: tuple[str, ...], verbose: bool) -> FontReport:
    """Write one face and its decorations: what happened to them, as a report to merge."""
    from .decorate import decorate_face

    report = FontReport()
    if not _write(face, out_dir, force, report, verbose) or face.problem is not None:
        return report
    for kind in decorate:
        source = f"{face.source} ({kind})"
        try:
            decorated = decorate_face(face, kind)
        except Exception as e:  # pathops' own failures skip the face; anything else fails it
            report.failed.append((source, describe_error(source, e, verbose)))
            continue
        decorated.source = source
        _write(decorated, out_dir, force, report, verbose)
    return report


def _merge(report: FontReport, part: FontReport) -> None:
    report.fonts += part.fonts
    report.done += part.done
    report.skipped += part.skipped
    report.failed += part.failed


def extract_fonts(inputs: Iterable[str | os.PathLike], out_dir: str | os.PathLike, chars: str = DEFAULT_CHARS,
                  force: bool = False, progress: Callable[[int], None] | None = None,
                  on_total: Callable[[int], None] | None = None, verbose: bool = False,
                  remove_overlaps: bool = True, decorate: Iterable[str] = (), workers: int = 1) -> FontReport:
    """Extract ``chars`` from every font under ``inputs`` (files or folders) into ``out_dir``.

    ``remove_overlaps``: each outline as the union of its contours (the module doc), else as drawn.
    ``decorate``: decorations (:data:`svgkit.datasets.decorate.DECORATIONS`) to write of every
    extracted face as well, each as a synthetic face of its own (its source in reports is the
    face's plus `` (kind)``). ``workers``: processes that read the fonts and write the faces;
    the files written and the report are the same for any number (a family and style found in
    two files goes to the first in path order, whichever process reads it first).

    Unreadable files go to ``report.failed``, unusable faces (and repeats of a family and style
    already extracted) to ``report.skipped``; the rest are written. ``progress(1)`` is called per
    file, ``on_total(n)`` once with the number of files.

    Raises
    ------
    InputError : an input does not exist, or ``chars`` is unusable.
    """
    from .decorate import check_decorations

    require("fontTools", "fonts")  # once, before any work: not once per failed input
    try:
        decorate = check_decorations(decorate)
    except ValueError as e:
        raise InputError(str(e)) from None
    if remove_overlaps or decorate:
        require("pathops", "fonts", load=False)
    chars = check_chars(chars)
    inputs = list(inputs)
    paths = find_fonts(inputs)
    if on_total is not None:
        on_total(len(paths))
    report = FontReport()
    for item in inputs:  # a folder without fonts is an error, not an empty success
        if Path(item).is_dir() and not find_fonts([item]):
            report.failed.append((str(item), f"{printable(item)}: no font files ({', '.join(FONT_SUFFIXES)}) "
                                             "in this folder"))
    check_output_folder(out_dir)
    owners: dict[str, str] = {}  # slug -> the source that took it
    folders: list[Path] = []  # of the faces claimed: where this run writes
    names = [f"{char_file_name(c)}.svg" for c in chars]

    def claim(faces: list[Face]) -> list[Face]:
        """The faces of one file, a family and style another file took first marked so (in path
        order). What a killed run left in their folders is removed before they are written."""
        for face in faces:
            if face.problem is None and owners.setdefault(face.slug, face.source) != face.source:
                face.problem = f"same family and style ({face.family} {face.style}) as {owners[face.slug]}"
            if face.problem is None:
                mine = [Path(out_dir) / s for s in _slugs(face, decorate)]
                remove_temporaries(f / n for f in mine for n in names)
                folders.extend(mine)
        return faces

    try:
        return _extract(paths, claim, report, (out_dir, force, decorate, verbose), chars, remove_overlaps,
                        verbose, workers, progress)
    except BaseException:
        # A worker the pool had to SIGKILL (it outran the grace period) left its temporary file.
        remove_temporaries(f / n for f in folders for n in names)
        raise


def _slugs(face: Face, decorate: tuple[str, ...]) -> list[str]:
    """The folder names of a face and of its decorations."""
    from .decorate import decorated_style

    return [face.slug] + [replace(face, style=decorated_style(face.style, k), glyphs=[]).slug for k in decorate]


def _extract(paths: list[Path], claim: Callable[[list[Face]], list[Face]], report: FontReport, job: tuple,
             chars: str, remove_overlaps: bool, verbose: bool, workers: int,
             progress: Callable[[int], None] | None) -> FontReport:
    """Read, claim and write the faces of ``paths`` in ``workers`` processes, into ``report``."""
    workers = max(1, min(workers, len(paths)))
    if workers == 1:
        for p in paths:
            try:
                faces = _read(p, chars, remove_overlaps, verbose)
                if isinstance(faces, str):
                    report.failed.append((str(p), faces))
                    continue
                for face in claim(faces):
                    _merge(report, _face(face, *job))
            finally:
                if progress is not None:
                    progress(1)
        return report
    # Files are read in parallel and claimed here in path order; their faces are written in
    # parallel and merged in that order too, so the report is the one a single process gives.
    # A few files per worker are in flight at a time, so the faces held here stay few.
    ahead = 2 * workers
    reads: deque[tuple[Path, AsyncResult]] = deque()
    writes: deque[tuple[tuple[str, str] | None, list[AsyncResult]]] = deque()  # per file: failure, or writes

    def drain(keep: int) -> None:
        """Merge the files at the front whose writes are done, and wait for more while over ``keep``."""
        while writes and (len(writes) > keep or all(r.ready() for r in writes[0][1])):
            failure, pending = writes.popleft()
            if failure is not None:
                report.failed.append(failure)
            for r in pending:
                _merge(report, r.get())
            if progress is not None:
                progress(1)

    with worker_pool(workers) as pool:
        for k in range(len(paths) + ahead):
            if k < len(paths):
                reads.append((paths[k], pool.apply_async(_read, (paths[k], chars, remove_overlaps, verbose))))
            if reads and (len(reads) > ahead or k >= len(paths)):
                p, read = reads.popleft()
                faces = read.get()
                if isinstance(faces, str):
                    writes.append(((str(p), faces), []))
                else:
                    writes.append((None, [pool.apply_async(_face, (face, *job)) for face in claim(faces)]))
                drain(keep=ahead)
        drain(keep=0)
    return report
