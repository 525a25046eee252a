"""svgkit.ingest.flatten (the C walker's second product) and read_sample's flat path.

The contracts: for every document flatten answers, the same paths as svgkit.load (tag,
id, classes, data; subpaths with equal kinds, bit-identical points, the same closed
flags) and the same viewbox, size, source and root data; and read_sample gives the same
arrays (bytes, dtypes, shapes) and SampleMeta, or the same exception, with the flat path
on and off. Each case says whether flatten must answer it, so an always-None flatten
cannot pass.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import svgkit
from svgkit import accel, ingest
from svgkit.datasets import convert
from svgnet.trajectories import scenes as sdata
from svgnet.config import DataConfig

from conftest import SHARED_DATA

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_SCENES = sorted((ROOT / "examples" / "scenes").glob("*.svg"))
SHARED_AV1 = SHARED_DATA / "argoverse1"

needs_flat = pytest.mark.skipif(accel.core is None or not hasattr(accel.core, "flatten"),
                                reason=f"svgkit runs {accel.DESCRIPTION}")
pytestmark = needs_flat


def assert_flat_equal(f: ingest.FlatDrawing, d: svgkit.Drawing) -> None:
    assert f.viewbox == d.viewbox and f.width == d.width and f.height == d.height
    assert f.source == d.source
    assert f.data == d.data and list(f.data) == list(d.data)
    assert len(f.paths) == len(d.paths)
    for i, (a, b) in enumerate(zip(f.paths, d.paths)):
        assert (a.tag, a.id, a.classes, a.data) == (b.tag, b.id, b.classes, b.data), i
        assert list(a.data) == list(b.data), i
        assert len(a.subpaths) == len(b.subpaths), i
        for s, t in zip(a.subpaths, b.subpaths):
            assert s.closed == t.closed
            assert s.kinds.dtype == t.kinds.dtype and np.array_equal(s.kinds, t.kinds)
            assert s.points.dtype == t.points.dtype and s.points.shape == t.points.shape
            assert s.points.tobytes() == t.points.tobytes()  # bit for bit


def check_flatten(source, answers: bool) -> None:
    """flatten(source) against load(source); ``answers``: flatten must give a FlatDrawing."""
    f = ingest.flatten(source)
    assert (f is not None) == answers, "flatten answered" if f is not None else "flatten fell back"
    if f is not None:
        assert_flat_equal(f, svgkit.load(source))


def _sample(path, cfg, **kw):
    try:
        return sdata.read_sample(path, cfg, **kw)
    except svgkit.SvgkitError as e:
        return e


def check_read_sample(path, answers: bool, cfg: DataConfig | None = None, **kw) -> None:
    """read_sample with the flat path against read_sample through svgkit.load."""
    cfg = cfg or DataConfig()
    ingest.stats.clear()
    a = _sample(path, cfg, **kw)
    assert (ingest.stats["flat"] >= 1) == answers, dict(ingest.stats)  # 2: read again without flatten's skip
    saved = sdata.FLAT
    sdata.FLAT = False
    try:
        b = _sample(path, cfg, **kw)
    finally:
        sdata.FLAT = saved
    if isinstance(a, Exception) or isinstance(b, Exception):
        assert type(a) is type(b) and str(a) == str(b), (a, b)
        return
    assert a[1] == b[1]
    assert list(a[0]) == list(b[0])
    for k in a[0]:
        x, y = a[0][k], b[0][k]
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k


@pytest.fixture(scope="module")
def fixture_scenes(converted_av1) -> list[Path]:
    return converted_av1


def test_fixture_and_example_scenes(fixture_scenes):
    assert EXAMPLE_SCENES
    for p in fixture_scenes + EXAMPLE_SCENES:
        check_flatten(p, True)
        check_read_sample(p, True)
        check_read_sample(p, True, future=False)


@pytest.mark.full_data
def test_the_full_argoverse1_scenes(tmp_path):
    src = SHARED_AV1 / "extra_sequences"
    if not src.is_dir():
        pytest.skip(f"optional full data set {src} not present (tests/fixtures covers the suite)")
    report = convert.run(src, tmp_path, maps=SHARED_AV1 / "derived_city_centerlines")
    assert not report.failed
    files = sorted(tmp_path.glob("*.svg"))
    assert len(files) >= 40
    for p in files:
        check_flatten(p, True)
        check_read_sample(p, True)


@pytest.fixture(scope="module")
def scene_text(fixture_scenes) -> str:
    return fixture_scenes[0].read_text()


def _variant(tmp_path, text: str, name: str = "v.svg") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _first_map_path(text: str) -> int:
    return text.index('<path class="map')


def test_a_sheet_that_hides_a_class_falls_back(tmp_path, scene_text):
    text = scene_text.replace("<style>", "<style>.centerline { display: none }", 1)
    p = _variant(tmp_path, text)
    check_flatten(p, False)
    check_read_sample(p, False)
    # and the fallback is right: no centerline rows
    arrays, meta = sdata.read_sample(p, DataConfig())
    assert not arrays["path_mask"].any()


@pytest.mark.parametrize("rule", [".map { visibility: hidden }", "g { transform: translate(1px, 2px) }",
                                  "#map { TRANSFORM-origin: 1px 1px }", ".agent { Display : none }"])
def test_sheets_that_touch_geometry_fall_back(tmp_path, scene_text, rule):
    p = _variant(tmp_path, scene_text.replace("</style>", rule + "</style>", 1))
    check_flatten(p, False)
    check_read_sample(p, False)


@pytest.mark.parametrize("style, answers", [
    ('<style type="text/foo">.map { display: none }</style>', True),  # not a CSS sheet: not read
    ('<style type=" TEXT/CSS ">.map { display: none }</style>', False),
    ('<style type="">.map { display: none }</style>', False),
    ("<style>@media print { .map { display: none } }</style>", True),  # at-rules are skipped
    ("<style>/* display: none */ .map { fill: red }</style>", True),
    ("<style><![CDATA[.map { fill: red }]]></style>", False),
    ("<style>.map { fill: red } &#x20;</style>", False),
    ("<style>.map { fill: red }<!-- x --></style>", False),
    ("<style/>", True),
    ('<x:style xmlns:x="http://www.w3.org/2000/svg">.map { display: none }</x:style>', False),
    ('<defs><style>.map { display: none }</style></defs>', False),
    ('<f:g xmlns:f="http://example.com/f"><style>.map { display: none }</style></f:g>', False),
])
def test_style_elements(tmp_path, scene_text, style, answers):
    p = _variant(tmp_path, scene_text.replace("<title>", style + "<title>", 1))
    check_flatten(p, answers)
    check_read_sample(p, answers)


def test_a_nan_in_a_track_gives_the_same_error(tmp_path, scene_text):
    m = re.search(r'data-timestamps="([-0-9.]+) ', scene_text)
    text = scene_text[:m.start(1)] + "nan" + scene_text[m.end(1):]
    p = _variant(tmp_path, text)
    check_flatten(p, True)
    with pytest.raises(svgkit.InputError, match="holds nan"):
        sdata.read_sample(p, DataConfig())
    check_read_sample(p, True)


def test_a_transform_on_a_map_path(tmp_path, scene_text):
    i = _first_map_path(scene_text)
    text = scene_text[:i] + '<path transform="rotate(30) translate(3 -4)"' + scene_text[i + 5:]
    p = _variant(tmp_path, text)
    check_flatten(p, True)
    check_read_sample(p, True)


def test_a_path_hidden_by_visibility(tmp_path, scene_text):
    for attr in ('visibility="hidden"', 'display="none"', 'style="visibility: hidden"'):
        text = re.sub(r'<path class="map', f'<path {attr} class="map', scene_text, count=40)
        p = _variant(tmp_path, text)
        answers = not attr.startswith("style")  # a style attribute naming visibility falls back
        check_flatten(p, answers)
        check_read_sample(p, answers)


def test_a_use_element_falls_back(tmp_path, scene_text):
    p = _variant(tmp_path, scene_text.replace("</svg>", '<use href="#map" x="5"/></svg>'))
    check_flatten(p, False)
    check_read_sample(p, False)


def test_attribute_values_are_decoded_as_lxml_decodes_them(tmp_path, scene_text):
    text = scene_text.replace('class="agent observed focal"',
                              'class="agent&#9;observed &#x20;focal&#10;" id="f&amp;1&#233;"', 1)
    text = re.sub(r'data-track-id="([^"]*)"', lambda m: f'data-track-id="{m.group(1)}&lt;&#x4E2D;\u00e9\t\r\nx"',
                  text, count=3)
    text = text.replace("data-svgnet-scene", 'data-note=" caf\u00e9 &quot;&apos;" data-svgnet-scene', 1)
    p = _variant(tmp_path, text)
    check_flatten(p, True)
    check_read_sample(p, True)
    f = ingest.flatten(p)
    assert f.data["note"] == " caf\u00e9 \"'"


def test_non_scenes_and_errors(tmp_path, scene_text):
    check_read_sample(_variant(tmp_path, scene_text.replace("data-svgnet-scene", "data-other")), True)
    check_read_sample(tmp_path / "absent.svg", False)
    check_read_sample(_variant(tmp_path, scene_text[:5000]), False)  # truncated: lxml's error


def test_shapes_and_plain_documents():
    ns = 'xmlns="http://www.w3.org/2000/svg"'
    docs = [
        f'<svg {ns} viewBox="0 0 10 10"><rect x="1" y="1" width="5" height="3" rx="1" class=" a  b "/>'
        f'<circle cx="5" cy="5" r="2" id="c" data-x="1"/><g transform="scale(2)"><ellipse rx="1" ry="2"/>'
        f'<line x2="3" y2="4"/><polyline points="1 1 2 2 3"/><polygon points="0,0 1,0 1,1"/></g></svg>',
        f'<svg {ns} width="20mm" height="10" data-a="b"><path d="M0 0L1 1M3 3L4 4Z"/><path d=""/></svg>',
    ]
    for text in docs:
        check_flatten(text.encode(), True)
    check_flatten(f'<svg {ns} viewBox="0 0 10 10"><switch><rect width="1" height="1"/></switch></svg>'.encode(),
                  False)
    # a rounded rect too small for any piece: the reference keeps an empty subpath
    check_flatten(f'<svg {ns} viewBox="0 0 10 10"><rect x="1" y="1" width="2e-116" height="2e-274" rx="1"/></svg>'
                  .encode(), False)
    check_flatten(f'<svg {ns} viewBox="0 0 10 10"><polygon points="1 1"/><polyline points=""/><rect width="0" '
                  f'height="1" rx="1"/><circle r="0"/></svg>'.encode(), True)


def test_the_reference_switch():
    doc = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>'
    assert ingest.flatten(doc) is not None
    with accel.reference():
        assert ingest.flatten(doc) is None


def test_track_number_lists_parsed_by_the_core_are_numpys(fixture_scenes, tmp_path, scene_text):
    odd = re.sub(r'data-city-xy="([-0-9. ]+)"', lambda m: f'data-city-xy="{m.group(1)} 1"', scene_text, count=1)
    odd = re.sub(r'data-timestamps="([-0-9.]+) ', 'data-timestamps="+1e1 .5\t', odd, count=1)
    odd = re.sub(r'data-timestamps="([-0-9.]+) ', 'data-timestamps="1x ', odd, count=1)
    parsed = 0
    for p in fixture_scenes + EXAMPLE_SCENES + [_variant(tmp_path, odd)]:
        f = ingest.flatten(p, numeric=("timestamps", "city-xy"))
        for i, (data, s) in enumerate(zip(f.datas, f.numspans)):
            for k, key in enumerate(("timestamps", "city-xy")):
                text = data.get(key)
                a, b = (-1, -1) if s is None else s[2 * k: 2 * k + 2]
                if a < 0:
                    assert text is None or not _plain(text), (key, text)
                    continue
                parsed += 1
                want = np.array(text.split(), dtype=np.float64)
                assert f.numbers[a:b].tobytes() == want.tobytes()
        check_read_sample(p, True)
    assert parsed > 100


def _plain(text: str) -> bool:
    try:
        return bool(np.isfinite(np.array(text.split(), dtype=np.float64)).all())
    except ValueError:
        return False


def test_the_compiled_nearest_selection_is_numpys(fixture_scenes, monkeypatch):
    """core.nearest_flat against the numpy selection it stands for (ties included)."""
    import types

    ns = 'xmlns="http://www.w3.org/2000/svg"'
    ties = (f'<svg {ns} viewBox="-9 -9 18 18">' + "".join(
        f'<path class="map" data-kind="centerline" data-id="{i}" d="M{(-1) ** i * (i % 3)} {i % 2} l1 1"/>'
        for i in range(40)) + "</svg>").encode()
    flats = [ingest.flatten(p) for p in fixture_scenes + EXAMPLE_SCENES] + [ingest.flatten(ties)]
    cfgs = [DataConfig(), DataConfig(max_paths=3, path_radius=1.0), DataConfig(max_paths=200, path_radius=1e9)]
    got = [[sdata._nearest_flat(f, c) for c in cfgs] for f in flats]
    monkeypatch.setattr(sdata.svgkit.accel, "core", types.SimpleNamespace())  # no nearest_flat
    want = [[sdata._nearest_flat(f, c) for c in cfgs] for f in flats]
    assert got == want
    assert any(len(g) > 3 for gs in got for g in gs)


# --- differential fuzz: wherever flatten answers, it agrees with load ---------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from test_fast_tensorize import _BASES, _PIECES, _element, doc  # noqa: E402

_FLAT_PIECES = _PIECES + [
    b"<style>.a{fill:red}</style>", b"<style>", b"</style>", b"<style type='text/css'>", b"display:none",
    b"visibility:hidden", b"transform:scale(2)", b"@media x{", b"}", b"{", b";", b' class="a b"', b' id="i"',
    b' data-x="1 2"', b' data-y="&lt;&#233;"', b"data-", b" class=", b"\xc3\xa9", b"\xe2\x80\x83",
]


def flat_agrees(data: bytes) -> bool:
    f = ingest.flatten(data)
    if f is None:
        return False
    assert_flat_equal(f, svgkit.load(data))  # load must not raise where flatten answered
    return True


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_element(), min_size=1, max_size=5),
       st.sampled_from(["", "<style>.a { fill: red }</style>", "<style>path { display: none }</style>"]),
       st.lists(st.sampled_from([' class="a  b"', ' id="x&amp;y"', ' data-k="v&#9;w"', ' data-n="1 2 3"']),
                max_size=3))
def test_generated_documents_agree(elements, sheet, attrs):
    body = "".join(elements)
    extra = "".join(attrs)
    body = body.replace("<path ", f"<path{extra} ", 1).replace("<rect ", f"<rect{extra} ", 1)
    flat_agrees(doc(sheet + body).encode())


_FLAT_BASES = _BASES + [
    doc('<style>.m { stroke: red } @media print { .m { display: none } }</style><title>t</title>'
        '<g id="map" transform="matrix(1 0 0 -1 5 5)"><path class="map m" data-id="1" data-kind="centerline" '
        'd="M0 0L1 1L2 0"/><rect class="m" width="2" height="3" data-a="x"/></g><g id="agents">'
        '<path class="agent observed focal" data-track-id="t" data-timestamps="0.1 0.2" data-city-xy="1 2 3 4" '
        'd="M1 2 3 4"/></g>').encode(),
]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_FLAT_BASES), st.lists(st.tuples(st.floats(0, 1), st.sampled_from(_FLAT_PIECES),
                                                        st.integers(0, 3)), min_size=1, max_size=3))
def test_mutated_documents_agree(base, edits):
    data = bytearray(base)
    for where, piece, cut in edits:
        at = int(where * len(data))
        data[at:at + cut] = piece
    flat_agrees(bytes(data))


def test_the_fuzz_bases_are_answered():
    assert flat_agrees(_FLAT_BASES[-1])
    assert sum(flat_agrees(b) for b in _FLAT_BASES) >= len(_FLAT_BASES) // 2


def test_tensorize_falls_back_for_a_rounded_rect_too_small_for_any_piece():
    """The reference keeps the rect's empty subpath (an M Z row); the fast path used to drop it."""
    from test_fast_tensorize import assert_same

    ns = 'xmlns="http://www.w3.org/2000/svg"'
    data = (f'<svg {ns} viewBox="0 0 100 100"><rect x="1" y="1" width="2.25e-116" height="2.51e-274" rx="1"/>'
            f'<circle r="2"/></svg>').encode()
    ingest.stats.clear()
    assert_same(ingest.tensorize(data, 4, 8), svgkit.loads(data).to_tensors(4, 8), "tiny rounded rect")
    assert ingest.stats["fallback"] == 1


# -- flatten(skip=...): the track paths' path data left unparsed ------------------------------

def test_skipped_paths_keep_everything_but_their_geometry(fixture_scenes):
    for p in fixture_scenes:
        f = ingest.flatten(p, numeric=sdata.TRACK_NUMBERS, skip=("agent",))
        d = svgkit.load(p)
        assert len(f) == len(d.paths)
        agents = [i for i, c in enumerate(f.classes) if "agent" in c]
        assert f.skipped.tolist() == agents and agents
        for i, (a, b) in enumerate(zip(f.paths, d.paths)):
            assert (a.tag, a.id, a.classes, a.data) == (b.tag, b.id, b.classes, b.data), i
            if i in agents:
                assert a.subpaths == []
            else:
                assert [s.points.tobytes() for s in a.subpaths] == [s.points.tobytes() for s in b.subpaths], i
        assert ingest.flatten(p).skipped.tolist() == []


def _edit_first_agent(text: str, edit) -> str:
    m = re.search(r'<path class="agent[^>]*/>', text)
    return text[:m.start()] + edit(m.group(0)) + text[m.end():]


def _set_d(d: str):
    return lambda el: re.sub(r' d="[^"]*"', f' d="{d}"', el)


@pytest.mark.parametrize("name, edit", [
    # load drops a track path without a segment: so must read_sample's flat path
    ("a lone moveto", _set_d("M 1 2")),
    ("nothing after M", _set_d("M")),
    ("an arc first", _set_d("M 0 0 A 1 1 0 0 0 0 0 L 3 4")),
    ("garbage after the first segment", _set_d("M 1 2 3 4 garbage")),
    ("an infinity after the first segment", _set_d("M 1 2 3 4 5 1e999")),
    ("an infinity in the first segment", _set_d("M 1 2 3 1e999 5 6")),
    ("commas and a relative moveto", _set_d("m1,2,3,4 5,6")),
    ("tabs in the class list", lambda el: el.replace('class="agent ', 'class="agent\t', 1)),
    ("a map path of the agent class", lambda el: el.replace('class="agent ', 'class="map agent ', 1)),
])
def test_read_sample_with_odd_track_paths(tmp_path, scene_text, name, edit):
    p = _variant(tmp_path, _edit_first_agent(scene_text, edit))
    check_read_sample(p, True)


def test_skip_arguments_are_checked():
    with pytest.raises(TypeError):
        ingest.flatten(b"<svg xmlns='http://www.w3.org/2000/svg'/>", skip=("",))
    with pytest.raises(ValueError):
        ingest.flatten(b"<svg xmlns='http://www.w3.org/2000/svg'/>", skip=tuple("abcdefghi"))
