"""Parser behaviour: path data, shapes, structure, transforms, units and style."""

from __future__ import annotations

import math

import numpy as np
import pytest

import svgkit
from svgkit.pathdata import CUBIC, LINE, parse_path
from svgkit.transform import Affine, parse_transform, viewbox_transform
from conftest import svg


def points(d: svgkit.Drawing, i: int = 0) -> np.ndarray:
    """End points (start of the first segment, then each end) of path i's first subpath."""
    sp = d.paths[i].subpaths[0]
    return np.concatenate([sp.points[:1, 0], sp.points[:, 3]])


def load(body: str, **kw) -> svgkit.Drawing:
    d = svgkit.load(svg(body, **kw))
    svgkit.check_normalized(d)
    return d


# -- path data ---------------------------------------------------------------------------

@pytest.mark.parametrize("d, ends", [
    ("M1-2L3-4", [(1, -2), (3, -4)]),
    ("M.5.5L1.5.5", [(0.5, 0.5), (1.5, 0.5)]),
    ("M13.,1e1L1e-5 2E+1", [(13, 10), (1e-5, 20)]),
    ("m10 10 5 0 0 5", [(10, 10), (15, 10), (15, 15)]),  # implicit l after m
    ("M0 0H10V10H0", [(0, 0), (10, 0), (10, 10), (0, 10)]),
    ("M0 0h10v10h-10", [(0, 0), (10, 0), (10, 10), (0, 10)]),
    ("M0 0L10 0 10 10 0 10", [(0, 0), (10, 0), (10, 10), (0, 10)]),  # implicit repeats of L
])
def test_path_end_points(d, ends):
    got = points(load(f'<path d="{d}"/>'))
    np.testing.assert_allclose(got, ends)


def test_packed_arc_flags_equal_spelled_out():
    a = load('<path d="M50 50a10 10 0 110-14"/>')
    b = load('<path d="M50 50a10 10 0 1 1 0 -14"/>')
    np.testing.assert_array_equal(a.paths[0].subpaths[0].points, b.paths[0].subpaths[0].points)
    assert a.paths[0].subpaths[0].kinds.tolist() == [CUBIC] * 4  # a 271 degree arc: 4 pieces


def test_degenerate_arcs():
    p = parse_path("M0 0 A0 5 0 0 1 10 0 A5 5 0 0 1 10 0")
    assert p.kinds == [LINE]  # zero radius -> line; equal end points -> omitted
    p = parse_path("M0 0 A1 1 0 0 1 10 0")  # radii too small are scaled up: a half circle
    assert len(p.kinds) == 2
    xy = np.array(p.coords).reshape(-1, 4, 2)
    np.testing.assert_allclose(xy[0, 3], [5, -5], atol=1e-12)


def test_quadratics_are_exact_cubics():
    p = parse_path("M0 0 Q10 10 20 0 T40 0")
    xy = np.array(p.coords).reshape(-1, 4, 2)
    np.testing.assert_allclose(xy[0], [[0, 0], [20 / 3, 20 / 3], [40 / 3, 20 / 3], [20, 0]])
    # T reflects the previous control point (10, 10) about (20, 0) -> (30, -10).
    np.testing.assert_allclose(xy[1, 1], [20 + 2 / 3 * 10, -2 / 3 * 10])


def test_smooth_cubic_reflection_and_fallback():
    xy = np.array(parse_path("M0 0 C0 10 10 10 10 0 S20 -10 20 0").coords).reshape(-1, 4, 2)
    np.testing.assert_allclose(xy[1, 1], [10, -10])
    xy = np.array(parse_path("M0 0 L5 0 S20 -10 20 0").coords).reshape(-1, 4, 2)
    np.testing.assert_allclose(xy[1, 1], [5, 0])  # no previous cubic: first control = current point


def test_relative_after_close_starts_at_subpath_start():
    d = load('<path d="M10 10 l10 0 l0 10 z l5 5"/>')
    subs = d.paths[0].subpaths
    assert [s.closed for s in subs] == [True, False]
    np.testing.assert_allclose(subs[1].points[0], [[10, 10], [10, 10], [15, 15], [15, 15]])


@pytest.mark.parametrize("d, kept", [
    ("M10 10 L20 20 L30 x 40", 1),
    ("M10 10 L20 20 L30", 1),
    ("L10 10", 0),
    ("M10 10 Z 5", 0),
    ("M10 10 L20 20 #", 1),
    ("M0 0 L10 10 A10 10 0 2 1 20 20", 1),  # flag must be 0 or 1
])
def test_path_errors_keep_prefix(d, kept):
    p = parse_path(d)
    assert p.error is not None and "char" in p.error
    assert len(p.kinds) == kept


def test_path_error_is_a_warning_not_an_exception():
    d = svgkit.load(svg('<path id="p" d="M0 0 L10 10 L 5"/>'))
    assert d.paths[0].n_segments == 1
    assert any(w.code == "path-data" and "id='p'" in w.message for w in d.warnings)


# -- shapes ------------------------------------------------------------------------------

def test_rect_rx_auto_and_clamp():
    d = load('<rect width="20" height="10" rx="100"/>')  # ry = rx, then both clamped
    bb = d.bbox()
    assert bb == pytest.approx((0, 0, 20, 10))
    assert d.paths[0].n_segments == 4  # the corners meet: four arcs, no zero-length sides


@pytest.mark.parametrize("body", [
    '<rect width="0" height="10"/>', '<rect width="-5" height="10"/>', '<rect height="10"/>',
    '<circle r="0"/>', '<circle r="-3"/>', '<ellipse/>', '<polyline points="5 5"/>', '<path d=""/>',
])
def test_shapes_that_render_nothing(body):
    assert load(body).paths == []


def test_circle_is_accurate():
    d = load('<circle cx="50" cy="50" r="40"/>')
    sp = d.paths[0].subpaths[0]
    assert sp.closed and len(sp) == 4
    t = np.linspace(0, 1, 50)[:, None]
    for p0, c1, c2, p3 in sp.points:
        b = ((1 - t) ** 3) * p0 + 3 * ((1 - t) ** 2) * t * c1 + 3 * (1 - t) * t * t * c2 + t ** 3 * p3
        r = np.hypot(*(b - 50).T)
        assert np.abs(r - 40).max() <= svgkit.curves.ARC_MAX_RELATIVE_ERROR * 40


def test_ellipse_svg2_auto_radius():
    d = load('<ellipse cx="50" cy="50" rx="20"/>')
    assert d.bbox() == pytest.approx((30, 30, 70, 70))


def test_polygon_closed_polyline_open_and_odd_points():
    d = svgkit.load(svg('<polygon points="0,0 10,0 10,10"/><polyline points="0 0 10 0 10"/>'))
    assert d.paths[0].subpaths[0].closed and not d.paths[1].subpaths[0].closed
    assert d.paths[1].n_segments == 1
    assert any(w.code == "points" for w in d.warnings)


def test_units_and_percentages():
    d = load('<rect x="1in" y="10%" width="50%" height="2em" style="font-size:10px"/>', viewbox="0 0 200 100")
    assert d.bbox() == pytest.approx((96, 10, 196, 30))
    d = load('<circle r="10%" cx="0" cy="0"/>', viewbox="0 0 300 400")
    r = 0.1 * math.sqrt((300 ** 2 + 400 ** 2) / 2)
    assert d.bbox()[2] == pytest.approx(r)


# -- transforms and viewports --------------------------------------------------------------

def test_transform_compact_and_composed():
    assert parse_transform("translate(-384.57-515.8)") == Affine.translate(-384.57, -515.8)
    t = parse_transform("translate(10,20)scale(2)rotate(90)")
    np.testing.assert_allclose(t.apply(np.array([1.0, 0.0])), [10, 22], atol=1e-12)
    assert parse_transform("rotate(1 2)") is None and parse_transform("foo(1)") is None
    d = load('<g transform="translate(10 0)"><g transform="scale(2)"><path d="M1 1L2 2"/></g></g>')
    np.testing.assert_allclose(points(d), [(12, 2), (14, 4)])


def test_invalid_transform_is_ignored_with_warning():
    d = svgkit.load(svg('<path transform="scale(2" d="M1 1L2 2"/>'))
    np.testing.assert_allclose(points(d), [(1, 1), (2, 2)])
    assert any(w.code == "transform" for w in d.warnings)


@pytest.mark.parametrize("par, expect", [
    ("xMinYMin meet", (0, 0, 50, 50)), ("xMidYMid meet", (0, 25, 50, 75)), ("xMaxYMax meet", (0, 50, 50, 100)),
    ("xMinYMin slice", (0, 0, 100, 100)), ("xMidYMid slice", (-25, 0, 75, 100)), ("none", (0, 0, 50, 100)),
    ("bogus", (0, 25, 50, 75)),
])
def test_preserve_aspect_ratio(par, expect):
    # viewBox 10x10 into a 50x100 viewport; the unit square maps to expect (x0, y0, x1, y1).
    t = viewbox_transform((0, 0, 10, 10), 50, 100, par)
    if par.endswith("slice"):
        t = viewbox_transform((0, 0, 10, 10), 100, 100 * 2, par) @ Affine.scale(1)
        t = viewbox_transform((0, 0, 10, 10), 50, 100, par)
    lo, hi = t.apply(np.array([0.0, 0.0])), t.apply(np.array([10.0, 10.0]))
    assert (*lo, *hi) == pytest.approx(expect)


def test_nested_svg_viewport():
    d = load('<svg x="10" y="20" width="40" height="40" viewBox="0 0 4 4"><rect width="4" height="4"/></svg>')
    assert d.bbox() == pytest.approx((10, 20, 50, 60))


def test_root_size_and_units():
    d = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" width="2in" height="1in"><rect width="5" height="5"/></svg>')
    assert (d.width, d.height, d.viewbox) == (192, 96, (0, 0, 192, 96))
    d = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 20 10" width="100"/>')
    assert (d.width, d.height) == (100, 50)
    d = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg"><rect x="2" width="5" height="3"/></svg>')
    assert (d.width, d.height, d.viewbox) == (7, 3, (0, 0, 7, 3)) and d.warnings[0].code == "size"
    with pytest.raises(svgkit.ParseError, match="no usable size"):
        svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" width="0" height="10"/>')


# -- use, symbol, switch, visibility ------------------------------------------------------

def test_use_symbol_and_nested_use():
    d = load('<defs><rect id="r" width="10" height="10"/><g id="g"><use href="#r" x="5"/></g></defs>'
             '<use xlink:href="#g" y="7"/>')
    assert d.bbox() == pytest.approx((5, 7, 15, 17))
    d = load('<symbol id="s" viewBox="0 0 1 1"><rect width="1" height="1"/></symbol><use href="#s" width="30" height="30"/>')
    assert d.bbox() == pytest.approx((0, 0, 30, 30))


@pytest.mark.parametrize("body", [
    '<g id="a"><use href="#a"/></g>',
    '<use id="u1" href="#u2"/><use id="u2" href="#u1"/>',
])
def test_use_cycles_are_refused(body):
    with pytest.raises(svgkit.RefusedError, match="cycle"):
        svgkit.load(svg(body))


def test_use_expansion_bomb_is_refused():
    # Each level doubles: 2^40 rects if expanded.
    levels = ['<rect id="l0" width="1" height="1"/>']
    for i in range(1, 41):
        levels.append(f'<g id="l{i}"><use href="#l{i - 1}"/><use href="#l{i - 1}"/></g>')
    with pytest.raises(svgkit.RefusedError, match="elements"):
        svgkit.load(svg("<defs>" + "".join(levels) + '</defs><use href="#l40"/>'))


def test_missing_use_target_warns():
    d = svgkit.load(svg('<use href="#nope"/>'))
    assert d.paths == [] and any(w.code == "use" for w in d.warnings)


def test_switch_and_system_language():
    d = load('<switch><rect systemLanguage="fr" width="1" height="1" fill="red"/>'
             '<rect systemLanguage="en-GB" width="2" height="2" fill="green"/><rect width="3" height="3"/></switch>')
    assert len(d.paths) == 1 and d.paths[0].style.fill == "green"
    d = svgkit.load(svg('<rect systemLanguage="ru" width="1" height="1"/>'), languages=("ru",))
    assert len(d.paths) == 1


def test_display_none_and_visibility():
    d = load('<g display="none"><rect width="1" height="1"/></g>'
             '<g visibility="hidden"><rect width="2" height="2"/><rect width="3" height="3" visibility="visible"/></g>')
    assert [p.subpaths[0].points[0, 3, 0] for p in d.paths] == [3]  # only the visible 3-wide rect


# -- style -----------------------------------------------------------------------------

def test_cascade_order():
    css = "<style>rect{fill:red} .c{fill:orange} #i{fill:green} rect.c{stroke:blue !important}</style>"
    d = load(css + '<rect id="i" class="c" width="1" height="1" fill="black" style="stroke:red"/>'
                   '<rect class="c" width="1" height="1" style="fill:yellow"/>'
                   '<rect width="1" height="1" fill="black"/>')
    assert [p.style.fill for p in d.paths] == ["green", "yellow", "red"]
    assert d.paths[0].style.stroke == "blue"


def test_style_attribute_important_beats_sheet_important():
    d = load("<style>rect{fill:red !important}</style>"
             '<rect width="1" height="1" style="fill:green !important"/>')
    assert d.paths[0].style.fill == "green"


def test_inheritance_inherit_and_current_color():
    d = load('<g fill="currentColor" stroke="blue" stroke-width="3"><g color="green">'
             '<rect width="1" height="1" stroke="inherit"/></g></g>')
    st = d.paths[0].style
    assert (st.fill, st.stroke, st.stroke_width) == ("green", "blue", 3)


def test_stroke_width_in_user_units_after_transform():
    d = load('<g transform="scale(3)"><path d="M0 0L1 1" stroke="black" stroke-width="2" stroke-dasharray="1,2"/></g>')
    st = d.paths[0].style
    assert st.stroke_width == pytest.approx(6) and st.stroke_dasharray == pytest.approx((3, 6))


def test_group_opacity_folds_in():
    d = load('<g opacity="0.5"><rect width="1" height="1" opacity="0.5" fill-opacity="2"/></g>')
    st = d.paths[0].style
    assert (st.opacity, st.fill_opacity) == (0.25, 1.0)


def test_metadata_attributes_kept():
    d = load('<path id="lane7" class="lane centerline" data-turn="left" d="M0 0L1 1"/>')
    p = d.paths[0]
    assert (p.id, p.classes, p.data, p.tag) == ("lane7", ("lane", "centerline"), {"turn": "left"}, "path")


def test_gradient_fill_becomes_its_mean_color_with_warning():
    d = svgkit.load(svg('<linearGradient id="g"><stop offset="0" stop-color="#123456"/></linearGradient>'
                        '<linearGradient id="h" href="#k"/><linearGradient id="k"><stop offset=".5" stop-color="red"/>'
                        '<stop offset="1" stop-color="blue" stop-opacity="0"/></linearGradient>'
                        '<rect width="1" height="1" fill="url(#g)"/><rect width="1" height="1" fill="url(#missing) blue"/>'
                        '<rect width="1" height="1" fill="url(#h)"/>'))
    assert [p.style.fill for p in d.paths] == ["rgb(18,52,86)", "blue", "rgba(191.25,0,63.75,0.75)"]
    assert any(w.code == "paint-server" for w in d.warnings)


def test_not_geometry_is_listed_never_silent():
    d = svgkit.load(svg('<text>hi</text><image width="1" height="1"/><g clip-path="url(#c)" mask="url(#m)">'
                        '<path d="M0 0L1 1" stroke="black" marker-end="url(#m)"/></g><foreignObject/>'))
    codes = {w.code for w in d.warnings}
    assert {"text", "image", "clip-path", "mask", "marker", "foreignObject"} <= codes
    assert d.paths[0].clip_path == "url(#c)"


def test_repeated_warnings_are_counted():
    d = svgkit.load(svg("<text>a</text>" * 5))
    assert len(d.warnings) == 1 and "5 times" in d.warnings[0].message


def test_css_transform_property_beats_the_attribute():
    d = load('<style>#a { transform: translateX(10px) rotate(0.25turn) }</style>'
             '<path id="a" transform="scale(100)" d="M1 0L2 0"/><path style="transform: scale(2)" d="M1 1L2 2"/>')
    np.testing.assert_allclose(points(d, 0), [(10, 1), (10, 2)], atol=1e-12)
    np.testing.assert_allclose(points(d, 1), [(2, 2), (4, 4)])


def test_nested_viewport_clips_fill_exactly():
    d = load('<svg x="0" y="0" width="50" height="100"><circle cx="50" cy="50" r="30"/></svg>')
    assert d.bbox() == pytest.approx((20, 20, 50, 80))
    d = load('<svg width="50" height="100" overflow="visible"><circle cx="50" cy="50" r="30"/></svg>')
    assert d.bbox()[2] == pytest.approx(80)


def test_entity_defined_attribute_values_work():
    data = (b'<!DOCTYPE svg [<!ENTITY ns_svg "http://www.w3.org/2000/svg"><!ENTITY w "10">]>'
            b'<svg xmlns="&ns_svg;" viewBox="0 0 20 20"><rect width="&w;" height="&w;"/></svg>')
    assert svgkit.loads(data).bbox() == (0, 0, 10, 10)
