"""svgkit.datasets.fonts and `svgkit fonts`: glyph SVGs from fonts built here with fontTools' FontBuilder.

Every font is made in the test (TrueType, CFF, WOFF2, a collection, a symbol font, fonts lacking
or emptying glyphs); one real font rides along: DejaVu Sans subset to the 62 characters
(tests/fixtures/fonts, its license beside it).
"""

from __future__ import annotations

import json
import os
import string
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from fontTools.fontBuilder import FontBuilder
from fontTools.pens.t2CharStringPen import T2CharStringPen
from fontTools.pens.ttGlyphPen import TTGlyphPen
from fontTools.ttLib import TTCollection, TTFont
from fontTools.ttLib.tables._c_m_a_p import CmapSubtable

import svgkit
import svgkit.render
from cli.svgkit import main
from conftest import FIXTURES
from svgkit.datasets.fonts import (DEFAULT_CHARS, FontError, char_file_name, extract_fonts, extract_glyphs, face_slug,
                          find_fonts, read_faces)

DEJAVU = FIXTURES / "fonts" / "DejaVuSans-subset.ttf"
ASCENT, DESCENT, UPM = 800, -200, 1000


def _outline(pen, i: int, char: str) -> None:
    """A distinct outline per character: a box whose height grows with ``i``; 'A' and 'g' are exact.

    'A': x 100..500, y 0..700 (baseline to cap height). 'g': y -200..500 (a descender).
    'o' is a TrueType-style quadratic diamond, to see Q pass through.
    """
    if char == "A":
        box = (100, 0, 500, 700)
    elif char == "g":
        box = (100, -200, 400, 500)
    else:
        box = (50, 0, 450, 100 + 8 * i)
    if char == "o" and hasattr(pen, "qCurveTo"):
        pen.moveTo((250, 0))
        pen.qCurveTo((450, 0), (450, 250))
        pen.qCurveTo((450, 500), (250, 500))
        pen.qCurveTo((50, 500), (50, 250))
        pen.qCurveTo((50, 0), (250, 0))
        pen.closePath()
        return
    x0, y0, x1, y1 = box
    pen.moveTo((x0, y0))
    pen.lineTo((x0, y1))
    pen.lineTo((x1, y1))
    pen.lineTo((x1, y0))
    pen.closePath()


def build_font(path: Path, chars: str = DEFAULT_CHARS, *, cff: bool = False, family: str = "Test Sans",
               style: str = "Bold", typographic: tuple[str, str] | None = None, empty: str = "",
               names: dict[str, str] | None = None, same_outline: bool = False, symbol_cmap: bool = False,
               flavor: str | None = None, drawn: dict | None = None) -> Path:
    """A small font with a glyph for each of ``chars``.

    drawn : characters drawn by ``drawn[c](pen)`` instead of the default outline.

    empty : characters whose glyph has no contours.
    names : glyph names to use instead of the characters' own (a Symbol-like font).
    same_outline : every character drawn as the same box (a placeholder font).
    symbol_cmap : the cmap is one (3, 0) symbol subtable.
    """
    names = names or {}
    glyph_of = {c: names.get(c, f"uni{ord(c):04X}") for c in chars}
    order = [".notdef", *glyph_of.values()]
    fb = FontBuilder(UPM, isTTF=not cff)
    fb.setupGlyphOrder(order)
    fb.setupCharacterMap({ord(c): g for c, g in glyph_of.items()})

    def draw(pen, i, c):
        if drawn and c in drawn:
            drawn[c](pen)
        elif c not in empty:
            _outline(pen, 0 if same_outline else i, "x" if same_outline else c)

    if cff:
        charstrings = {}
        for i, name in enumerate(order):
            pen = T2CharStringPen(600, None)
            if i:
                draw(pen, i, chars[i - 1])
            charstrings[name] = pen.getCharString()
        fb.setupCFF("TestSans-Bold", {"FullName": f"{family} {style}"}, charstrings, {})
    else:
        glyphs = {}
        for i, name in enumerate(order):
            pen = TTGlyphPen(None)
            if i:
                draw(pen, i, chars[i - 1])
            glyphs[name] = pen.glyph()
        fb.setupGlyf(glyphs)
    # TrueType places an outline by its hmtx left side bearing, so keep it equal to xMin.
    glyf = fb.font["glyf"] if not cff else None
    fb.setupHorizontalMetrics({g: (600, getattr(glyf[g], "xMin", 0) if glyf else 50) for g in order})
    fb.setupHorizontalHeader(ascent=ASCENT, descent=DESCENT)
    name_strings = {"familyName": family, "styleName": style}
    if typographic:
        name_strings.update(typographicFamily=typographic[0], typographicSubfamily=typographic[1])
    fb.setupNameTable(name_strings)
    fb.setupOS2(sTypoAscender=ASCENT, sTypoDescender=DESCENT, usWinAscent=ASCENT, usWinDescent=-DESCENT)
    fb.setupPost()
    if symbol_cmap:
        sub = CmapSubtable.newSubtable(4)
        sub.platformID, sub.platEncID, sub.language = 3, 0, 0
        sub.cmap = {0xF000 + ord(c): g for c, g in glyph_of.items()}
        fb.font["cmap"].tables = [sub]
    if flavor:
        fb.font.flavor = flavor
    fb.save(str(path))
    return path


def load_ok(path: Path) -> svgkit.Drawing:
    d = svgkit.load(path)
    assert d.paths, path
    assert not d.warnings, (path, d.warnings)
    svgkit.check_normalized(d)
    return d


def glyph_files(out: Path) -> list[Path]:
    return sorted(out.rglob("*.svg"))


# --- names -----------------------------------------------------------------------------------

def test_file_names_are_distinct_ignoring_case():
    names = [char_file_name(c) for c in DEFAULT_CHARS]
    assert len(DEFAULT_CHARS) == 62
    assert len({n.lower() for n in names}) == 62
    assert names[:1] + names[10:11] + names[36:37] == ["digit-0", "lower-a", "upper-A"]


def test_slug():
    assert face_slug("DejaVu Sans", "Book") == "dejavu-sans-book"
    assert face_slug("", "", fallback="x") == "x"


# --- one font --------------------------------------------------------------------------------

def test_ttf_layout_metadata_and_y_flip(tmp_path):
    font = build_font(tmp_path / "TestSans-Bold.ttf")
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped is None and r.written == 62 and r.up_to_date == 0
    assert r.folder == tmp_path / "out" / "test-sans-bold"
    files = glyph_files(tmp_path / "out")
    assert {f.name for f in files} == {f"{char_file_name(c)}.svg" for c in DEFAULT_CHARS}
    assert {f.parent for f in files} == {r.folder}
    for f in files:
        load_ok(f)

    a = load_ok(r.folder / "upper-A.svg")
    assert a.data["char"] == "A" and a.data["codepoint"] == "65"
    assert a.data["font-family"] == "Test Sans" and a.data["font-style"] == "Bold"
    assert a.data["font-file"] == "TestSans-Bold.ttf"
    assert a.data["ascender"] == "800" and a.data["descender"] == "-200" and a.data["advance"] == "600"
    assert a.data["units-per-em"] == "1000" and "font-number" not in a.data
    assert a.viewbox == (0, 0, 600, 1000) and (a.width, a.height) == (600, 1000)
    # y_svg = ascender - y_font: the cap top (700) at 100, the baseline (0) at y = ascender.
    assert a.bbox() == (100, 100, 500, 800)

    g = load_ok(r.folder / "lower-g.svg")
    assert g.bbox() == (100, 300, 400, 1000)  # the descender reaches the bottom of the line box


def test_quadratics_are_written_as_the_pen_gives_them(tmp_path):
    [r] = extract_glyphs(build_font(tmp_path / "q.ttf"), tmp_path / "out")
    text = (r.folder / "lower-o.svg").read_text()
    assert "Q" in text
    o = load_ok(r.folder / "lower-o.svg")
    assert o.bbox() == (50, 300, 450, 800)


def test_outline_past_the_advance_box_grows_the_viewbox(tmp_path):
    font = build_font(tmp_path / "wide.ttf")
    tt = TTFont(font)
    tt["hmtx"]["uni0041"] = (300, 100)  # 'A' reaches x = 500, past its advance of 300
    tt.save(font)
    [r] = extract_glyphs(font, tmp_path / "out")
    a = load_ok(r.folder / "upper-A.svg")
    assert a.viewbox == (0, 0, 500, 1000)
    assert a.data["advance"] == "300"
    b = load_ok(r.folder / "upper-B.svg")
    assert b.viewbox == (0, 0, 600, 1000)


def test_typographic_names_preferred(tmp_path):
    font = build_font(tmp_path / "t.ttf", family="Test Sans Condensed", style="Bold",
                      typographic=("Test Sans", "Condensed Bold"))
    [face] = read_faces(font)
    assert (face.family, face.style, face.slug) == ("Test Sans", "Condensed Bold", "test-sans-condensed-bold")


def test_cff_opentype(tmp_path):
    [r] = extract_glyphs(build_font(tmp_path / "TestSans.otf", cff=True), tmp_path / "out")
    assert r.skipped is None and r.written == 62
    for f in glyph_files(tmp_path / "out"):
        load_ok(f)
    assert load_ok(r.folder / "upper-A.svg").bbox() == (100, 100, 500, 800)


@pytest.mark.parametrize("flavor", ["woff", "woff2"])
def test_woff_and_woff2(tmp_path, flavor):
    font = build_font(tmp_path / f"TestSans.{flavor}", flavor=flavor)
    assert font.read_bytes()[:4] == {"woff": b"wOFF", "woff2": b"wOF2"}[flavor]
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.written == 62
    a = load_ok(r.folder / "upper-A.svg")
    assert a.bbox() == (100, 100, 500, 800) and a.data["font-file"] == f"TestSans.{flavor}"


def test_collection_faces(tmp_path):
    regular = build_font(tmp_path / "r.ttf", style="Regular")
    bold = build_font(tmp_path / "b.ttf", style="Bold")
    coll = TTCollection()
    coll.fonts = [TTFont(regular), TTFont(bold)]
    coll.save(tmp_path / "Test.ttc")
    results = extract_glyphs(tmp_path / "Test.ttc", tmp_path / "out")
    assert [r.style for r in results] == ["Regular", "Bold"]
    assert [r.source.rsplit("#", 1)[1] for r in results] == ["0", "1"]
    d = load_ok(tmp_path / "out" / "test-sans-bold" / "lower-a.svg")
    assert d.data["font-number"] == "1" and d.data["font-file"] == "Test.ttc"


def test_real_font_subset():
    """DejaVu Sans (subset): every glyph loads, the baseline and cap height sit where hhea says."""
    [face] = read_faces(DEJAVU)
    assert face.problem is None, face.problem
    assert (face.family, face.style) == ("DejaVu Sans", "Book")
    assert (face.ascender, face.descender, face.units_per_em) == (1901, -483, 2048)


def test_real_font_files(tmp_path):
    [r] = extract_glyphs(DEJAVU, tmp_path)
    assert r.written == 62
    for f in glyph_files(tmp_path):
        load_ok(f)
    h = load_ok(r.folder / "upper-H.svg")
    x0, y0, x1, y1 = h.bbox()
    assert y1 == 1901  # on the baseline
    assert y0 == 1901 - 1493  # DejaVu Sans cap height: 1493 units
    assert "glyph-name" in h.data and h.data["glyph-name"] == "H"


# --- overlapping contours -------------------------------------------------------------------

def _box(pen, x0, y0, x1, y1, clockwise=True) -> None:
    corners = [(x0, y0), (x0, y1), (x1, y1), (x1, y0)]
    pen.moveTo(corners[0])
    for c in (corners[1:] if clockwise else corners[:0:-1]):
        pen.lineTo(c)
    pen.closePath()


def _cross(pen) -> None:
    """'t' as a variable font draws it: a stem with a bar laid over it (two overlapping contours)."""
    _box(pen, 200, 0, 300, 700)
    _box(pen, 50, 400, 450, 500)


def _ring(pen) -> None:
    """'o' with a hole (inner contour the other way round): two contours, no overlap."""
    _box(pen, 50, 0, 450, 500)
    _box(pen, 150, 100, 350, 400, clockwise=False)


OVERLAPS = {"t": _cross, "o": _ring}


def _subpaths(path: Path) -> int:
    return sum(len(p.subpaths) for p in load_ok(path).paths)


def test_overlapping_contours_are_merged_into_one_outline(tmp_path):
    font = build_font(tmp_path / "v.ttf", drawn=OVERLAPS)
    [merged] = extract_glyphs(font, tmp_path / "merged")
    [kept] = extract_glyphs(font, tmp_path / "kept", remove_overlaps=False)
    t, t_kept = merged.folder / "lower-t.svg", kept.folder / "lower-t.svg"
    assert (_subpaths(t), _subpaths(t_kept)) == (1, 2)
    assert load_ok(t).data["overlaps"] == "removed" and load_ok(t_kept).data["overlaps"] == "kept"
    assert load_ok(t).bbox() == load_ok(t_kept).bbox() == (50, 100, 450, 800)
    # The same ink: the union is what the non-zero fill of the drawn contours covers.
    ink, ink_kept = (svgkit.render.rasterize(f.read_bytes(), 64, gray=True) for f in (t, t_kept))
    assert np.array_equal(ink, ink_kept)
    # A hole is not an overlap: both contours stay, and the hole stays unpainted.
    o = merged.folder / "lower-o.svg"
    assert _subpaths(o) == 2
    assert np.array_equal(svgkit.render.rasterize(o.read_bytes(), 64, gray=True),
                          svgkit.render.rasterize((kept.folder / "lower-o.svg").read_bytes(), 64, gray=True))
    # Outlines without overlaps keep their points.
    assert load_ok(merged.folder / "upper-A.svg").bbox() == (100, 100, 500, 800)


def test_overlap_rule_decides_what_is_up_to_date(tmp_path):
    font = build_font(tmp_path / "v.ttf", drawn=OVERLAPS)
    out = tmp_path / "out"
    [first] = extract_glyphs(font, out, remove_overlaps=False)
    assert first.written == 62
    [same] = extract_glyphs(font, out, remove_overlaps=False)
    assert (same.written, same.up_to_date) == (0, 62)
    [other] = extract_glyphs(font, out)  # files drawn the other way are stale, not kept
    assert (other.written, other.up_to_date) == (62, 0)
    assert _subpaths(other.folder / "lower-t.svg") == 1
    target = other.folder / "upper-A.svg"  # a file from before the attribute existed: stale
    target.write_text(target.read_text().replace(' data-overlaps="removed"', ""))
    [again] = extract_glyphs(font, out)
    assert (again.written, again.up_to_date) == (1, 61)


def test_a_failed_union_skips_the_face_naming_the_character(tmp_path, monkeypatch):
    import pathops

    real = pathops.simplify

    def simplify(path, **kw):
        if len(list(path.contours)) == 2 and path.bounds[3] == 700:  # 't', nothing else
            raise pathops.PathOpsError("cannot simplify")
        return real(path, **kw)

    monkeypatch.setattr(pathops, "simplify", simplify)
    [r] = extract_glyphs(build_font(tmp_path / "v.ttf", drawn=OVERLAPS), tmp_path / "out")
    assert r.folder is None and r.written == 0
    assert "overlaps of 't' cannot be removed" in r.skipped and "--keep-overlaps" in r.skipped
    [kept] = extract_glyphs(tmp_path / "v.ttf", tmp_path / "kept", remove_overlaps=False)
    assert kept.written == 62


def test_contours_that_cancel_out_skip_the_face(tmp_path):
    def cancelled(pen):  # a box and the same box the other way round: winding 0 everywhere
        _box(pen, 100, 0, 500, 700)
        _box(pen, 100, 0, 500, 700, clockwise=False)

    [r] = extract_glyphs(build_font(tmp_path / "c.ttf", drawn={"k": cancelled}), tmp_path / "out")
    assert r.folder is None and r.skipped == "the contours of 'k' cover no area (their union is empty)"


def test_missing_pathops_names_the_extra(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pathops" else real(name, *a))
    font = build_font(tmp_path / "v.ttf")
    with pytest.raises(svgkit.UnsupportedError, match=r"pathops is not installed.*svgnet\[fonts\]"):
        extract_fonts([font], tmp_path / "out")
    [r] = extract_glyphs(font, tmp_path / "kept", remove_overlaps=False)  # not needed to keep them
    assert r.written == 62


def test_cli_keep_overlaps(tmp_path):
    font = build_font(tmp_path / "v.ttf", drawn=OVERLAPS)
    for args, n in (([], 1), (["--keep-overlaps"], 2)):
        out = tmp_path / f"out{n}"
        result = CliRunner().invoke(main, ["fonts", str(font), "-o", str(out), *args])
        assert result.exit_code == 0, result.output
        assert _subpaths(out / "test-sans-bold" / "lower-t.svg") == n


# --- unusable fonts --------------------------------------------------------------------------

def test_missing_glyphs_skip_the_face_and_name_them(tmp_path):
    chars = DEFAULT_CHARS.replace("q", "").replace("Z", "")
    font = build_font(tmp_path / "gappy.ttf", chars)
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped == "lacks 2 of 62 characters: qZ"
    assert not (tmp_path / "out").exists()
    # asking only for what it has works
    [r] = extract_glyphs(font, tmp_path / "out", chars="abc")
    assert r.skipped is None and r.written == 3


def test_char_mapped_to_notdef_counts_as_missing(tmp_path):
    font = build_font(tmp_path / "n.ttf")
    tt = TTFont(font)
    for sub in tt["cmap"].tables:
        sub.cmap[ord("k")] = ".notdef"
    tt.save(font)
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped == "lacks 1 of 62 characters: k"


def test_empty_outline_skips(tmp_path):
    [r] = extract_glyphs(build_font(tmp_path / "e.ttf", empty="xY"), tmp_path / "out")
    assert r.skipped == "empty outline for 2 of 62 characters: xY"


def test_symbol_cmap_skips(tmp_path):
    [r] = extract_glyphs(build_font(tmp_path / "sym.ttf", symbol_cmap=True), tmp_path / "out")
    assert r.skipped is not None and r.skipped.startswith("symbol font (cmap platform 3, encoding 0)")


def test_letters_named_for_other_characters_skip(tmp_path):
    """A Symbol-style font: Unicode cmap, but 'a' is drawn by 'alpha', 'b' by 'beta'..."""
    greek = {c: f"uni{0x0391 + i:04X}" for i, c in enumerate(DEFAULT_CHARS)}
    greek["a"] = "alpha"
    [r] = extract_glyphs(build_font(tmp_path / "greek.ttf", names=greek), tmp_path / "out")
    assert r.skipped is not None and r.skipped.startswith("symbol font: 62 of 62 characters")
    assert "'0' -> 'uni0391'" in r.skipped


def test_a_few_odd_glyph_names_are_fine(tmp_path):
    odd = {"a": "a.ss01", "b": "glyph12", "c": "alpha"}  # one claims another character: not a majority
    [r] = extract_glyphs(build_font(tmp_path / "odd.ttf", names=odd), tmp_path / "out")
    assert r.skipped is None


def test_placeholder_outlines_skip(tmp_path):
    [r] = extract_glyphs(build_font(tmp_path / "box.ttf", same_outline=True), tmp_path / "out")
    assert r.skipped == "placeholder font: only 1 distinct outlines for 62 characters"


@pytest.mark.parametrize("data", [b"", b"not a font at all", b"\x00\x01\x00\x00" + b"\x00" * 40])
def test_corrupt_file_raises_naming_it(tmp_path, data):
    bad = tmp_path / "Broken.ttf"
    bad.write_bytes(data)
    with pytest.raises(FontError, match=r"Broken\.ttf: not a readable font"):
        read_faces(bad)


def test_truncated_font_raises(tmp_path):
    data = build_font(tmp_path / "ok.ttf").read_bytes()
    bad = tmp_path / "Truncated.ttf"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(FontError, match=r"Truncated\.ttf: not a readable font"):
        read_faces(bad)


# --- batches and resuming --------------------------------------------------------------------

def batch_fonts(fonts: Path) -> Path:
    """A folder of five fonts: A, a broken file, a symbol font, D, and E of A's family and style."""
    fonts.mkdir()
    build_font(fonts / "A.ttf", style="Regular")
    (fonts / "B-broken.otf").write_bytes(b"OTTO broken")
    build_font(fonts / "C-symbol.ttf", family="Sym", symbol_cmap=True)
    build_font(fonts / "D.woff2", style="Bold", cff=True, flavor="woff2")
    build_font(fonts / "E-again.ttf", style="Regular")  # the same family and style as A: A keeps it
    return fonts


def test_batch_keeps_going(tmp_path):
    fonts = batch_fonts(tmp_path / "fonts")
    (fonts / "notes.txt").write_text("not a font")
    assert [p.name for p in find_fonts([fonts])] == ["A.ttf", "B-broken.otf", "C-symbol.ttf", "D.woff2", "E-again.ttf"]

    report = extract_fonts([fonts], tmp_path / "out")
    assert [Path(s).name for s in report.done] == ["A.ttf", "D.woff2"]
    assert [Path(s).name for s, _ in report.failed] == ["B-broken.otf"]
    assert "B-broken.otf: not a readable font" in report.failed[0][1]
    skipped = dict((Path(s).name, why) for s, why in report.skipped)
    assert "symbol font" in skipped["C-symbol.ttf"]
    assert "same family and style (Test Sans Regular) as" in skipped["E-again.ttf"]
    assert report.exit_code == 1
    assert report.summary() == ("2 fonts extracted (1 families), 124 glyph files (124 written, 0 up to date), "
                                "2 skipped, 1 failed")
    assert len(glyph_files(tmp_path / "out")) == 124
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["test-sans-bold", "test-sans-regular"]


def test_workers_write_the_same_files_and_report_as_one_process(tmp_path):
    fonts = batch_fonts(tmp_path / "fonts")
    runs = {}
    for workers in (1, 3):
        out, ticks = tmp_path / f"out-{workers}", []
        report = extract_fonts([fonts, DEJAVU], out, decorate=("outline",), workers=workers, progress=ticks.append)
        files = {str(f.relative_to(out)): f.read_bytes() for f in glyph_files(out)}
        as_dict = json.loads(json.dumps(report.as_dict()).replace(str(out), "OUT"))
        runs[workers] = (files, as_dict, report.summary(), len(ticks))
    assert runs[3] == runs[1]
    files, as_dict, summary, ticks = runs[1]
    assert ticks == 6 and len(files) == 6 * 62  # three faces, each with its outline face
    assert "same family and style (Test Sans Regular) as" in dict(as_dict["skipped"])[str(fonts / "E-again.ttf")]
    assert summary.startswith("6 fonts extracted (2 families; 3 of the fonts synthetic)")


def test_resume_skips_up_to_date_files(tmp_path):
    font = build_font(tmp_path / "r.ttf")
    out = tmp_path / "out"
    [first] = extract_glyphs(font, out)
    target = first.folder / "lower-a.svg"
    for f in glyph_files(out):
        os.utime(f, (1e9 + 10, 1e9 + 10))
    os.utime(font, (1e9, 1e9))
    (first.folder / "upper-Z.svg").unlink()
    [second] = extract_glyphs(font, out)
    assert (second.written, second.up_to_date) == (1, 61)  # only the deleted one comes back
    assert target.stat().st_mtime == 1e9 + 10

    for f in glyph_files(out):
        os.utime(f, (1e9 + 10, 1e9 + 10))
    os.utime(font, (1e9 + 20, 1e9 + 20))  # the font changed: everything is stale
    [third] = extract_glyphs(font, out)
    assert (third.written, third.up_to_date) == (62, 0)
    [forced] = extract_glyphs(font, out, force=True)
    assert forced.written == 62


def test_what_a_killed_run_left_is_removed_and_nothing_else(tmp_path):
    """A worker SIGKILLed mid-write (the pool's grace period ran out) leaves write_atomic's
    temporary file; the next run removes those of its own outputs, face and decoration alike."""
    fonts = tmp_path / "fonts"
    fonts.mkdir()
    build_font(fonts / "k.ttf", family="Kill Sans", style="Regular")
    out = tmp_path / "out"
    stale = [out / "kill-sans-regular" / ".upper-B.svg.x1_y2z3.tmp",
             out / "kill-sans-regular-outline-synthetic" / ".digit-0.svg.abc_de.tmp"]
    kept = [out / "kill-sans-regular" / ".notes.txt.abc_de.tmp",  # not an output of this run
            out / "other-face" / ".upper-B.svg.abc_de.tmp",      # another face's folder
            out / "kill-sans-regular" / "upper-B.svg.tmp"]       # not write_atomic's name
    for p in stale + kept:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("half")
    report = extract_fonts([fonts], out, decorate=("outline",))
    assert report.exit_code == 0, report.failed
    assert [p for p in stale if p.exists()] == []
    assert [p for p in kept if not p.exists()] == []


def test_an_interrupt_removes_what_a_killed_worker_left(tmp_path, monkeypatch):
    """Leaving by an exception (Ctrl-C) sweeps the claimed faces' folders: a worker that outran
    the pool's grace period was SIGKILLed before write_atomic could remove its file."""
    import svgkit.datasets.fonts as fonts_mod

    font = build_font(tmp_path / "i.ttf", family="Int Sans", style="Regular")
    out = tmp_path / "out"

    def killed_mid_write(face, out_dir, *args):
        left = Path(out_dir) / face.slug / ".lower-a.svg.k1ll3d.tmp"
        left.parent.mkdir(parents=True, exist_ok=True)
        left.write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(fonts_mod, "_face", killed_mid_write)
    with pytest.raises(KeyboardInterrupt):
        extract_fonts([font], out)
    assert (out / "int-sans-regular").is_dir()
    assert not list(out.rglob("*.tmp"))


# --- the command -----------------------------------------------------------------------------

def test_cli_fonts(tmp_path):
    fonts = tmp_path / "fonts"
    fonts.mkdir()
    build_font(fonts / "Good.ttf")
    (fonts / "Bad.ttf").write_bytes(b"\x00\x01\x00\x00 garbage")
    build_font(fonts / "Gappy.otf", "abc", family="Gappy", cff=True)
    out, report_path = tmp_path / "out", tmp_path / "report.json"
    result = CliRunner().invoke(main, ["fonts", str(fonts), str(DEJAVU), "-o", str(out),
                                       "--report", str(report_path)])
    assert result.exit_code == 1, result.output
    lines = result.output.splitlines()
    assert any(line.startswith("error: ") and "Bad.ttf: not a readable font" in line for line in lines), lines
    assert any(line.startswith("skipped: ") and "Gappy.otf: lacks 59 of 62 characters" in line for line in lines)
    assert lines[-1] == ("2 fonts extracted (2 families), 124 glyph files (124 written, 0 up to date), "
                         "1 skipped, 1 failed")
    assert "Traceback" not in result.output
    assert sorted(p.name for p in out.iterdir()) == ["dejavu-sans-book", "test-sans-bold"]
    for f in glyph_files(out):
        load_ok(f)
    report = json.loads(report_path.read_text())
    assert report["glyphs_written"] == 124 and report["families"] == 2
    assert {Path(f["source"]).name: f["skipped"] for f in report["fonts"]}["Gappy.otf"].startswith("lacks 59")

    again = CliRunner().invoke(main, ["fonts", str(fonts / "Good.ttf"), "-o", str(out)])
    assert again.exit_code == 0, again.output
    assert again.output.splitlines()[-1].startswith("1 fonts extracted (1 families), 62 glyph files (0 written, 62 up to date)")


def test_cli_chars_and_usage_errors(tmp_path):
    font = build_font(tmp_path / "f.ttf")
    runner = CliRunner()
    ok = runner.invoke(main, ["fonts", str(font), "-o", str(tmp_path / "out"), "--chars", "aaB7"])
    assert ok.exit_code == 0, ok.output
    assert sorted(p.name for p in glyph_files(tmp_path / "out")) == ["digit-7.svg", "lower-a.svg", "upper-B.svg"]
    bad = runner.invoke(main, ["fonts", str(font), "-o", str(tmp_path / "out"), "--chars", "a b"])
    assert bad.exit_code == 2 and "--chars" in bad.output
    missing = runner.invoke(main, ["fonts", str(tmp_path / "nope"), "-o", str(tmp_path / "out")])
    assert missing.exit_code == 1 and "nope: no such file or folder" in missing.output


def test_every_default_char_is_alphanumeric_ascii():
    assert DEFAULT_CHARS == string.digits + string.ascii_lowercase + string.ascii_uppercase


def test_find_fonts_leaves_out_links_to_listed_files(tmp_path):
    font = build_font(tmp_path / "A.ttf")
    (tmp_path / "B-link.ttf").symlink_to(font)
    (tmp_path / "C.WOFF2").write_bytes(b"")
    assert [p.name for p in find_fonts([tmp_path, font])] == ["A.ttf", "C.WOFF2"]


# --- pictograph fonts: letters that are not letters -------------------------------------------

def _font_with_boxes(path: Path, box_of) -> Path:
    """A TrueType font whose character c is the rectangle ``box_of(c)`` (x0, y0, x1, y1, y up),
    with a distinct small notch per character so that no two outlines are the same."""
    order = [".notdef", *(f"uni{ord(c):04X}" for c in DEFAULT_CHARS)]
    fb = FontBuilder(UPM, isTTF=True)
    fb.setupGlyphOrder(order)
    fb.setupCharacterMap({ord(c): f"uni{ord(c):04X}" for c in DEFAULT_CHARS})
    glyphs = {".notdef": TTGlyphPen(None).glyph()}
    for i, c in enumerate(DEFAULT_CHARS):
        x0, y0, x1, y1 = box_of(c)
        pen = TTGlyphPen(None)
        for contour in ([(x0, y0), (x0, y1), (x1, y1), (x1, y0)],
                        [(x0 + 20, y0 + 20), (x1 - 20, y0 + 20), (x1 - 20, y0 + 30 + 3 * i), (x0 + 20, y0 + 30 + 3 * i)]):
            pen.moveTo(contour[0])
            for pt in contour[1:]:
                pen.lineTo(pt)
            pen.closePath()
        glyphs[f"uni{ord(c):04X}"] = pen.glyph()
    fb.setupGlyf(glyphs)
    fb.setupHorizontalMetrics({g: (1100, getattr(fb.font["glyf"][g], "xMin", 0)) for g in order})
    fb.setupHorizontalHeader(ascent=ASCENT, descent=DESCENT)
    fb.setupNameTable({"familyName": "Boxes", "styleName": "Regular"})
    fb.setupOS2(sTypoAscender=ASCENT, sTypoDescender=DESCENT, usWinAscent=ASCENT, usWinDescent=-DESCENT)
    fb.setupPost()
    fb.save(str(path))
    return path


def test_keycap_font_skips(tmp_path):
    """Linux Biolinum Keyboard: every character inside the same key (one bounding box)."""
    font = _font_with_boxes(tmp_path / "keys.ttf", lambda c: (120, -212, 1000, 754))
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped == "keycap, pictograph or block font: 62 of 62 characters have the same bounding box"
    assert not (tmp_path / "out").exists()


def test_pixel_font_with_two_cells_is_kept(tmp_path):
    """Capitals in one cell, lowercase and digits in another (a pixel font): letters, kept."""
    font = _font_with_boxes(tmp_path / "pixel.ttf",
                            lambda c: (100, 0, 900, 700) if c.isupper() else (100, 0, 900, 500))
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped is None and r.written == 62


def test_caps_only_font_skips_but_not_for_capitals_alone(tmp_path):
    """Lowercase letters as tall as the capitals (Bebas Neue, dingbats): 'a' and 'A' one drawing."""
    def box(c):
        return (100, 0, 400 + 10 * (ord(c) % 40), 700 if c.isalpha() else 650)

    font = _font_with_boxes(tmp_path / "caps.ttf", box)
    [r] = extract_glyphs(font, tmp_path / "out")
    assert r.skipped is not None and r.skipped.startswith("pictograph or caps-only font: the lowercase letters "
                                                           "are as tall as the capitals (x-height 1.00")
    [r] = extract_glyphs(font, tmp_path / "upper", chars=string.ascii_uppercase)
    assert r.skipped is None and r.written == 26


def test_zapf_dingbats_names_skip(tmp_path):
    """URW's D050000L: the letters are drawn by glyphs a1 ... a191 (Adobe's Zapf Dingbats names)."""
    names = {c: f"a{10 + i}" for i, c in enumerate(DEFAULT_CHARS)}
    [r] = extract_glyphs(build_font(tmp_path / "dingbats.ttf", names=names), tmp_path / "out")
    assert r.skipped is not None and r.skipped.startswith("symbol font: 62 of 62 characters are drawn by glyphs "
                                                           "named for other characters ('0' -> 'a10'")
    odd = {"a": "a1"}  # one such name is not a dingbat font
    [r] = extract_glyphs(build_font(tmp_path / "one.ttf", names=odd), tmp_path / "out2")
    assert r.skipped is None
