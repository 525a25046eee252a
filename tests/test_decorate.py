"""svgkit.datasets.decorate and `svgkit fonts --decorate`: synthetic outline, inline and shadow faces.

The geometry is checked against cairosvg's rendering of the written outlines (an independent
rasterizer, not skia-pathops), on a box letter whose edges are known: where the band, the
groove, the gap and the shadow must be ink and where they must not.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pathops
import pytest
from click.testing import CliRunner

import svgkit
import svgkit.render
from cli.svgkit import main
from conftest import FIXTURES
from svgkit.datasets import decorate as deco
from svgkit.datasets.decorate import DECORATIONS, check_decorations, decorate_face, face_sizes
from svgkit.datasets.fonts import Face, Glyph, extract_fonts, glyph_svg

DEJAVU = FIXTURES / "fonts" / "DejaVuSans-subset.ttf"
# A box letter in SVG units (y down): x 100..500, y 100..800; the face's em is 1000 units.
BOX = "M100 100H500V800H100Z"


def box_face(style: str = "Regular") -> Face:
    return Face(Path("box.ttf"), "box.ttf", None, "Box Sans", style, 1000, 800, -200,
                glyphs=[Glyph("A", "A", 600, BOX, (100, 0, 500, 700))])


def ink(d: str) -> np.ndarray:
    """cairosvg's ink of path data ``d`` on the 1000-unit square, one pixel a unit: [y, x] bool."""
    svg = f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1000 1000"><path d="{d}"/></svg>'
    return svgkit.render.rasterize(svg, 1000, gray=True) > 127


def contours(d: str) -> int:
    return d.count("M")


def drawn(kind: str):
    """The box letter decorated as ``kind``: its sizes, its one glyph and that glyph's ink."""
    face = box_face()
    [g] = decorate_face(face, kind).glyphs
    return face_sizes(face, kind), g, ink(g.path_data)


def test_outline_is_a_band_of_width_w_along_the_boundary():
    s, g, px = drawn("outline")
    w = s["w"]
    assert contours(g.path_data) == 2  # outer and inner edge of the band
    assert not px[450, 300]  # hollow
    for x in (100 - 0.3 * w, 100, 100 + 0.3 * w, 500 + 0.3 * w):
        assert px[450, round(x)], x
    for x in (100 - w / 2 - 4, 100 + w / 2 + 4, 500 + w / 2 + 4):
        assert not px[450, round(x)], x
    x0, y0, x1, y1 = g.bounds  # font units, y up: the box grown by w / 2
    assert (x0, x1) == pytest.approx((100 - w / 2, 500 + w / 2), abs=0.02)
    assert (y0, y1) == pytest.approx((-w / 2, 700 + w / 2), abs=0.02)


def test_inline_cuts_a_groove_of_width_t_at_depth_r_inside_the_strokes():
    s, g, px = drawn("inline")
    t, r = s["t"], s["r"]
    assert contours(g.path_data) == 3  # the letter's edge, and the groove's two edges
    assert px[450, 300] and px[450, round(100 + r / 2)]  # the inside and the rim stay ink
    assert not px[450, round(100 + r)] and not px[450, round(500 - r)] and not px[round(100 + r), 300]
    assert px[450, round(100 + r + t / 2 + 4)]
    assert g.bounds == pytest.approx((100, 0, 500, 700), abs=0.02)  # the ink's extent is the letter's


def test_shadow_is_an_offset_copy_behind_a_gap():
    s, g, px = drawn("shadow")
    off, gap = s["s"], s["g"]
    assert px[450, 300]
    assert not px[450, round(500 + gap / 2)]  # the gap between the letter and its shadow
    assert px[450, round(500 + (gap + off) / 2)]  # the shadow, right of the gap
    assert not px[450, round(500 + off + 4)] and not px[round(800 + off + 4), 300]
    assert px[round(800 + (gap + off) / 2), 300]  # and below
    assert not px[round(100 + off / 2), round(500 + (gap + off) / 2)]  # the copy starts off lower
    assert g.bounds == pytest.approx((100, -off, 500 + off, 700), abs=0.02)


def test_sizes_are_drawn_per_face_in_their_ranges_and_repeat_across_runs():
    a, b = box_face("Regular"), box_face("Bold")
    for kind in DECORATIONS:
        sa = face_sizes(a, kind)
        assert sa == face_sizes(box_face("Regular"), kind) and sa != face_sizes(b, kind)
        for name, (lo, hi) in deco.SIZES[kind].items():
            assert lo * 1000 <= sa[name] <= hi * 1000
    # Seeded by a string: the same on every machine and Python process (no hash randomization).
    assert face_sizes(a, "outline")["w"] == pytest.approx(1000 * __import__("random").Random(
        "Box Sans\0Regular\0outline").uniform(0.025, 0.05))


def test_a_decorated_face_keeps_family_metrics_and_marks_itself():
    face = box_face()
    d = decorate_face(face, "shadow")
    assert (d.family, d.style, d.synthetic) == ("Box Sans", "Regular Shadow (synthetic)", "shadow")
    assert (d.units_per_em, d.ascender, d.descender, d.glyphs[0].advance) == (1000, 800, -200, 600)
    assert d.slug == "box-sans-regular-shadow-synthetic" and face.synthetic is None and face.glyphs
    svg = glyph_svg(d, d.glyphs[0])
    assert 'data-synthetic="shadow"' in svg and "data-synthetic" not in glyph_svg(face, face.glyphs[0])


def test_unknown_decorations_are_refused():
    assert check_decorations("shadow, outline") == ("outline", "shadow")
    assert check_decorations(()) == () and check_decorations("") == ()
    with pytest.raises(ValueError, match="unknown decoration 'bevel'"):
        check_decorations("outline,bevel")
    with pytest.raises(ValueError, match="unknown decoration"):
        decorate_face(box_face(), "bevel")


def test_extract_fonts_writes_each_face_and_its_decorations(tmp_path):
    out = tmp_path / "g"
    report = extract_fonts([DEJAVU], out, decorate=("outline", "inline", "shadow"))
    assert not report.failed and not report.skipped
    folders = sorted(p.name for p in out.iterdir())
    assert folders == ["dejavu-sans-book", "dejavu-sans-book-inline-synthetic", "dejavu-sans-book-outline-synthetic",
                       "dejavu-sans-book-shadow-synthetic"]
    assert report.glyphs_written == 4 * 62 and report.families == 1
    assert "4 fonts extracted (1 families; 3 of the fonts synthetic)" in report.summary()
    for folder in folders:
        files = sorted((out / folder).glob("*.svg"))
        assert len(files) == 62
        for f in files:
            d = svgkit.load(f)
            assert d.paths and not d.warnings, f
            svgkit.check_normalized(d)
            assert d.data["font-family"] == "DejaVu Sans"
            assert d.data.get("synthetic") == (None if folder == "dejavu-sans-book" else folder.split("-")[3])
    # An outline face doubles every contour of the letter: o has 2, its outline 4.
    o = [(out / f / "lower-o.svg").read_text() for f in ("dejavu-sans-book", "dejavu-sans-book-outline-synthetic")]
    assert (o[0].count("M"), o[1].count("M")) == (2, 4)
    again = extract_fonts([DEJAVU], out, decorate=("outline", "inline", "shadow"))
    assert again.glyphs_written == 0 and again.glyphs_up_to_date == 4 * 62


def test_a_shadow_that_leaves_the_advance_box_grows_the_viewbox(tmp_path):
    extract_fonts([DEJAVU], tmp_path, decorate=("shadow",))
    plain = svgkit.load(tmp_path / "dejavu-sans-book" / "upper-W.svg")
    shadow = svgkit.load(tmp_path / "dejavu-sans-book-shadow-synthetic" / "upper-W.svg")
    assert shadow.bbox()[2] > plain.bbox()[2] and shadow.bbox()[3] > plain.bbox()[3]
    vb = [float(v) for v in (tmp_path / "dejavu-sans-book-shadow-synthetic" / "upper-W.svg").read_text()
          .split('viewBox="')[1].split('"')[0].split()]
    bx = shadow.bbox()
    assert vb[0] <= bx[0] and vb[1] <= bx[1] and vb[0] + vb[2] >= bx[2] and vb[1] + vb[3] >= bx[3]


def test_a_failed_decoration_skips_that_face_naming_the_character(tmp_path, monkeypatch):
    def fail(path, pathops_, **sizes):
        raise pathops.PathOpsError("boom")

    monkeypatch.setitem(deco._DRAW, "inline", fail)
    report = extract_fonts([DEJAVU], tmp_path, decorate=("outline", "inline"))
    assert not report.failed
    assert [r for _, r in report.skipped] == [f"{DEJAVU} (inline): inline of '0': skia-pathops failed (boom)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dejavu-sans-book", "dejavu-sans-book-outline-synthetic"]


def test_cli_decorate_and_its_usage_error(tmp_path):
    r = CliRunner().invoke(main, ["fonts", str(DEJAVU), "-o", str(tmp_path / "g"), "--decorate", "outline",
                                  "--report", str(tmp_path / "r.json")])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "r.json").read_text())
    assert [f["synthetic"] for f in rep["fonts"]] == [None, "outline"]
    assert (tmp_path / "g" / "dejavu-sans-book-outline-synthetic" / "upper-A.svg").exists()
    r = CliRunner().invoke(main, ["fonts", str(DEJAVU), "-o", str(tmp_path / "h"), "--decorate", "outline,bevel"])
    assert r.exit_code == 2 and "unknown decoration 'bevel'" in r.output and not (tmp_path / "h").exists()


def test_an_unexpected_error_in_a_decoration_fails_that_face_and_the_batch_goes_on(tmp_path, monkeypatch):
    def broken(path, pathops_, **sizes):
        raise RuntimeError("unexpected")

    monkeypatch.setitem(deco._DRAW, "shadow", broken)
    report = extract_fonts([DEJAVU], tmp_path, decorate=("outline", "shadow"))
    [(source, reason)] = report.failed
    assert source == f"{DEJAVU} (shadow)" and "unexpected" in reason and str(DEJAVU) in reason
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dejavu-sans-book", "dejavu-sans-book-outline-synthetic"]
