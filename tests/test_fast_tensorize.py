"""svgkit.tensorize (the compiled whole-document fast path) against loads().to_tensors().

The contract (svgkit/ingest.py): for every input, every CommandTensors field equal
(np.array_equal, same dtype and shape) and the same dropped_paths, or the same exception
type and message. Checked on every shipped SVG, the resvg suite, hand-written documents
for each rule of the fast path's subset (each one also says whether the fast path must
answer it, so a silent always-fallback cannot pass), and generated documents.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import svgkit
from svgkit import accel, ingest
from svgkit.tensors import CommandTensors, _pack_compiled
from svgkit.xmlsafe import Limits

from conftest import FIXTURES, SHARED_DATA, full_data_params

ROOT = Path(__file__).resolve().parents[1]
SVG_FILES = sorted({*FIXTURES.rglob("*.svg"), *(ROOT / "examples").rglob("*.svg")})
RESVG_FIXTURES = FIXTURES / "resvg-fast"
RESVG = SHARED_DATA / "resvg-tests"
SHAPES = [(64, 128), (4, 8), (1, 2), (2, 3), (3, 5)]
NS = 'xmlns="http://www.w3.org/2000/svg"'

needs_fast = pytest.mark.skipif(accel.core is None or not hasattr(accel.core, "tensorize"),
                                reason=f"svgkit runs {accel.DESCRIPTION}")


def test_the_fast_path_is_built_unless_the_reference_is_asked_for():
    # A core that fails to build or load would make every call a silent fallback.
    import os

    if os.environ.get("SVGKIT_PURE_PYTHON", "") in ("", "0"):
        assert accel.core is not None and hasattr(accel.core, "tensorize"), accel.DESCRIPTION


def _result(fn):
    try:
        return fn()
    except Exception as e:  # noqa: BLE001 - the exception itself is compared
        return e


def assert_same(a, b, what="") -> None:
    if isinstance(a, BaseException) or isinstance(b, BaseException):
        assert type(a) is type(b) and str(a) == str(b), f"{what}: {a!r} != {b!r}"
        return
    assert isinstance(a, CommandTensors) and isinstance(b, CommandTensors)
    for f in fields(CommandTensors):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "dropped_paths":
            assert x == y, f"{what}: dropped_paths {x} != {y}"
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, f"{what}: {f.name} {x.dtype}{x.shape} != {y.dtype}{y.shape}"
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{what}: {f.name} differs"


def assert_same_doubles(raw: bytes, P: int, S: int, limits: Limits) -> None:
    """The fast path's coordinates before the float32 rounding are the reference drawing's, bit
    for bit (float32 equality alone would hide a last-bit difference in most cases)."""
    core = accel.core
    out = [np.empty((P, S), np.uint8), np.empty((P, S, 4, 2), np.float64), np.empty((P, S, 4), bool),
           np.empty((P, S), bool), np.empty(P, np.int32), np.empty(P, bool), np.empty(P, bool),
           np.empty(6), np.empty(4), np.empty(2)]
    dropped = core.tensorize(raw, P, S, *out, min(limits.max_depth, 1 << 30), min(limits.max_elements, 1 << 60))
    assert dropped is not None
    commands, args, arg_mask, path_index, continues, ref_dropped = _pack_compiled(svgkit.loads(raw, limits=limits),
                                                                                  P, S, 2)  # float64, unrounded
    assert dropped == ref_dropped
    for got, want in ((out[0], commands), (out[1], args), (out[2], arg_mask), (out[4], path_index), (out[6], continues)):
        assert got.dtype == want.dtype and np.array_equal(got.view(np.uint8), want.view(np.uint8)), raw[:200]


def check(data: bytes | str, fast: bool | None = None, shapes=SHAPES, limits: Limits = svgkit.DEFAULT_LIMITS) -> None:
    """tensorize == loads().to_tensors at every shape; fast: whether the fast path must answer
    (True), must not (False), or either (None)."""
    raw = data.encode() if isinstance(data, str) else data
    for P, S in shapes:
        before = ingest.stats["fast"]
        got = _result(lambda: svgkit.tensorize(raw, P, S, limits=limits))
        answered = ingest.stats["fast"] > before
        want = _result(lambda: svgkit.loads(raw, limits=limits).to_tensors(P, S))
        assert_same(got, want, f"{raw[:120]!r} at ({P}, {S})")
        if fast is not None and accel.core is not None:
            assert answered == fast, f"fast path {'did not answer' if fast else 'answered'}: {raw[:200]!r}"
        if answered:
            assert_same_doubles(raw, P, S, limits)


def doc(body: str, extra: str = 'viewBox="0 0 100 100"') -> str:
    return f"<svg {NS} {extra}>{body}</svg>"


# --- every file the repository ships, and the resvg suite ---------------------------------------

@pytest.mark.parametrize("path", SVG_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_shipped_files(path):
    check(path.read_bytes(), shapes=[(64, 128), (4, 8), (1, 2)])


@pytest.mark.parametrize("path", full_data_params(sorted(RESVG_FIXTURES.rglob("*.svg")), RESVG, "**/*.svg",
                                                  RESVG_FIXTURES, name=lambda p: str(p.with_suffix(""))[-60:]))
def test_resvg_suite(path):
    check(path.read_bytes(), shapes=[(64, 128), (4, 8), (1, 2)])


@needs_fast
def test_the_fast_path_answers_most_of_the_resvg_copy():
    before = dict(ingest.stats)
    for p in sorted(RESVG_FIXTURES.rglob("*.svg")):
        _result(lambda: svgkit.tensorize(p.read_bytes()))
    fast = ingest.stats["fast"] - before.get("fast", 0)
    fallback = ingest.stats["fallback"] - before.get("fallback", 0)
    assert fast >= 20 and fallback >= 5, (fast, fallback)


# --- the subset, rule by rule ---------------------------------------------------------------------

P1 = '<path d="M10 10 L90 10 L50 80 Z"/>'

IN_SUBSET = {
    "plain": doc(P1),
    "bom": "\ufeff" + doc(P1),
    "xml-declaration": '<?xml version="1.0"?>' + doc(P1),
    "xml-declaration-utf8": "<?xml version='1.0' encoding='UTF-8' standalone='no'?>\n" + doc(P1),
    "xml-declaration-spaces": "<?xml version = '1.0' ?>" + doc(P1),
    "xml-stylesheet-pi": '<?xml version="1.0"?><?xml-stylesheet href="a.css" type="text/css"?>' + doc(P1),
    "comments-and-pis": '<!-- a --><?pi x?>\n' + doc("<!-- b -->" + P1 + "<?p?>") + "\n<!-- c --><?q r?>\n",
    "no-namespace": f'<svg viewBox="0 0 10 10">{P1}</svg>',
    "prefixed": '<s:svg xmlns:s="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><s:g><s:path d="M0 0L5 5"/></s:g></s:svg>',
    "foreign-elements": doc('<sodipodi:namedview xmlns:sodipodi="http://x"><path d="M0 0L1 1"/></sodipodi:namedview>' + P1),
    "namespace-names": doc('<metadata xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
                           'xmlns:cc="http://creativecommons.org/ns#" xmlns:u="urn:x-a:b" xmlns:q="https://a.b:8080/p?q=1&amp;r#f" '
                           'xmlns:e="http://a/%41"/>' + P1),
    "foreign-default-ns": doc('<g xmlns="http://other"><path d="M0 0L1 1"/></g>' + P1),
    "undeclared-default-ns": doc('<g xmlns=""><path d="M0 0L1 1"/></g>'),
    "prefixed-attributes": doc('<path xmlns:i="http://i" i:d="M0 0L9 9" xml:space="preserve" d="M1 1L2 2"/>'),
    "entities": doc('<path id="a&amp;b&lt;&gt;&quot;&apos;" d="M0 0&#10;L10&#x20;10&#9;L5&#13;5"/>'),
    "text-with-refs": doc("<title>a &amp; b &#x41; &lt;</title>" + P1),
    "whitespace-in-values": doc('<path d="M0 0\n\tL10 10\r\nL5\r5"/>'),
    "single-quotes": doc("<path d='M0 0L5 5'/>"),
    "non-ascii-ignored": doc('<path id="é✓" d="M0 0L5 5"/><desc>ünïcode</desc>'),
    "display-none": doc('<g display="none">' + P1 + '</g><path display=" none " d="M0 0L1 1"/>'
                        '<path display="inline" d="M0 0L2 2"/><path display="NONE" d="M0 0L3 3"/>'),
    "visibility": doc('<g visibility="hidden"><path d="M0 0L1 1"/><path visibility="visible" d="M0 0L2 2"/>'
                      '<g visibility="inherit"><path d="M0 0L3 3"/></g><path visibility="initial" d="M0 0L4 4"/>'
                      '<path visibility=" collapse " d="M0 0L5 5"/></g><path visibility="collapse" d="M0 0L6 6"/>'
                      '<rect visibility="hidden" width="5" height="5"/><path visibility="bogus" d="M0 0L7 7"/>'),
    "root-visibility": doc(P1 + '<path visibility="visible" d="M0 0L1 1"/>', 'viewBox="0 0 9 9" visibility="hidden"'),
    "root-display-none": doc(P1, 'viewBox="0 0 9 9" display="none"'),
    "style-attribute": doc('<path style="fill:red;stroke:blue" d="M0 0L5 5"/>', 'viewBox="0 0 9 9" style="fill:red"'),
    "silent-and-skipped": doc('<defs><use href="#a"/><svg/><style>path{display:none}</style></defs>'.replace(
        "<style>path{display:none}</style>", "") + '<text>x</text><image/><foo><path d="M0 0L1 1"/></foo>'
        '<symbol><path d="M0 0L1 1"/></symbol><clipPath><path d="M0 0L1 1"/></clipPath>' + P1),
    "conditions-in-skipped": doc('<defs><g systemLanguage="fr"/></defs>' + P1),
    "a-container": doc('<a href="#x" transform="translate(5)"><path d="M0 0L5 5"/></a>'),
    "path-errors": doc('<path d="M 10 10 L 20 20 L 30 x 40"/><path d="L5 5"/><path d=""/><path/>'
                       '<path d="M0 0"/><path d="M0 0 A5 5 0 2 0 10 10"/>'),
    "many-paths": doc("".join(f'<path d="M{i} 0L{i} 9L0 {i}z"/>' for i in range(12))),
    "long-path": doc('<path d="M0 0' + " L1 2 3 4 5 6 C1 2 3 4 5 6" * 20 + ' Z M5 5 L6 6 Z m1 1 l1 1"/>'),
    "deep-nesting": doc("<g>" * 60 + P1 + "</g>" * 60),
    "shape-children": doc('<rect width="5" height="5"><animate/><title>t</title></rect>'),
}

TRANSFORMS = [
    "translate(10)", "translate(10,20)", "translate(-384.57-515.8)", "scale(2)", "scale(2 3)", "rotate(30)",
    "rotate(30 5 5)", "rotate(30,0,0)", "rotate(-45 0 7)", "skewX(20)", "skewY(-10)", "matrix(1 2 3 4 5 6)",
    "matrix(0 0 0 0 0 0)", "translate(1) rotate(5) scale(2)", "translate(1),scale(2)", " , translate(1)\n\t,scale(2) ",
    "scale(1e3) translate(.5.5)", "rotate (10)", "translate(0)", "scale(1)", "",
    "   ", "translate(1 2 3)", "foo(1)", "scale()", "rotate(1 2)", "translate(1", "translate(1) x",
    "translate(1) scale(x)", "translate(1)scale(2)", "Translate(1)", "matrix(1,2,3,4,5)", "rotate(90 1e-320 0)",
    "translate(1))", "translate((1)", "scale(-1 1)", "skewX(90)",
    # inexact values, so that any reordering of the arithmetic shows in the last bits
    "translate(0.3) rotate(33.3) translate(1.1 2.2)", "rotate(17.3 4.1 5.9)", "rotate(-71.9, 0.7, 0.1) skewX(13.7)",
    "matrix(0.7 0.3 -0.2 1.1 0.13 7.9) matrix(1.3 -0.9 0.1 0.3 4.4 -0.6) translate(0.1 0.7)",
    "scale(1.7 0.3) skewY(41.1) rotate(7.7 1.3 3.1) translate(0.37)",
]

LENGTHS = ["10", " 5 ", "1e1", "+.5", "-3", "5.", "nan", "inf", "-Infinity", "1e999", "5px", "5PX", "5 px", "2mm",
           "1in", "12pt", "2pc", "1cm", "5foo", "auto", "", " ", "x", "1e", "5e-1mm", "0", "-0", "1.5.5", "5 5"]


@pytest.mark.parametrize("name", sorted(IN_SUBSET))
def test_documents_in_the_subset(name):
    check(IN_SUBSET[name], fast=True)


@pytest.mark.parametrize("t", TRANSFORMS)
def test_transforms(t):
    check(doc(f'<g transform="{t}"><path d="M1 2 L30 40 C5 6 7 8 9 10 Z"/>'
              f'<rect x="1" y="2" width="30" height="20" rx="3" transform="{t}"/></g>'
              f'<circle cx="5" cy="5" r="4" transform="{t}"/>'
              f'<g transform="rotate(11.1 0.3 0.7)"><g transform="{t}"><g transform="translate(0.1 0.3) scale(1.1)">'
              f'<path d="M0.1 0.2 L3.3 4.7 A3.1 1.7 13 1 0 7.9 2.3" transform="skewX(3.3)"/>'
              f'<ellipse cx="1.1" cy="2.3" rx="3.7" ry="1.9"/></g></g></g>'), fast=True)


@pytest.mark.parametrize("v", LENGTHS)
def test_lengths(v):
    check(doc(f'<rect x="{v}" y="1" width="{v}" height="20"/><rect width="10" height="{v}"/>'
              f'<circle cx="{v}" r="{v}"/><ellipse rx="{v}" ry="3"/><line x1="{v}" y2="{v}"/>'
              f'<rect width="20" height="20" rx="{v}"/><rect width="20" height="20" ry="{v}"/>'), fast=True)


@pytest.mark.parametrize("body", [
    '<rect width="20" height="10" rx="auto" ry="3"/>', '<rect width="20" height="10" rx=" auto "/>',
    '<rect width="20" height="10" rx="3"/>', '<rect width="20" height="10" ry="3"/>',
    '<rect width="20" height="10" rx="-3" ry="2"/>', '<rect width="20" height="10" rx="-3" ry="-2"/>',
    '<rect width="20" height="10" rx="30" ry="30"/>', '<rect width="20" height="10" rx="10" ry="5"/>',
    '<rect width="0" height="10"/>', '<rect width="-5" height="10"/>', '<rect x="-5" y="-5" width="5" height="5"/>',
    '<circle r="0"/>', '<circle r="-1"/>', '<circle cx="3" cy="4" r="5"/>', '<ellipse rx="5"/>', '<ellipse ry="5"/>',
    '<ellipse rx="-5" ry="3"/>', '<ellipse rx="4" ry="-3"/>', '<ellipse/>', '<line/>', '<line x1="1" y1="2" x2="3" y2="4"/>',
    '<polyline points="0 0 10 10 20"/>', '<polyline points="0,0 10,10 x 20 20"/>', '<polyline points=""/>',
    '<polyline points="5 5"/>', '<polygon points="0 0 10 0 10 10"/>', '<polygon points="0-1-2-3.5.5"/>', '<polyline/>',
    '<polygon points="1e999 0 1 1"/>',
])
def test_shapes(body):
    check(doc(body + f'<g transform="rotate(33) scale(2 3)">{body}</g>'), fast=not body.startswith('<polygon points="1e999'))


@pytest.mark.parametrize("root", [
    'viewBox="0 0 10 20"', 'width="10" height="20"', 'width="10mm" height="1in"', 'viewBox="0 0 10 20" width="5"',
    'viewBox="0 0 10 20" height="5"', 'viewBox="0 0 10 20" width="5" height="7"', 'viewBox="0,0,10,20" width="x"',
    'viewBox="0 0 0 20" width="5" height="7"', 'viewBox="0 0 -1 20" width="5" height="7"', 'viewBox="bad" width="5" height="7"',
    'viewBox="1 2 3" width="5" height="7"', 'viewBox=" -5 -5 10 10 "', 'width=" 5 " height="1e1"',
])
def test_root_sizes(root):
    check(doc(P1, root), fast=True)


FALLBACK = {
    # outside the subset, but well formed: the reference answers
    "style-element": doc("<style>path{fill:red}</style>" + P1),
    "style-element-in-defs": doc("<defs><style></style></defs>" + P1),
    "use": doc('<path id="p" d="M0 0L1 1"/><use href="#p" x="5"/>'),
    "switch": doc("<switch><path d='M0 0L1 1'/></switch>"),
    "nested-svg": doc('<svg width="10" height="10"><path d="M0 0L50 50"/></svg>'),
    "style-display": doc('<path style="display:none" d="M0 0L1 1"/>'),
    "style-visibility": doc('<path style="Visibility: hidden" d="M0 0L1 1"/>'),
    "style-transform": doc('<path style="transform: scale(2)" d="M0 0L1 1"/>'),
    "style-escape": doc('<path style="dis\\70 lay:none" d="M0 0L1 1"/>'),
    "root-style-display": doc(P1, 'viewBox="0 0 9 9" style="display:none"'),
    "root-transform": doc(P1, 'viewBox="0 0 9 9" transform="scale(2)"'),
    "transform-origin": doc('<path transform="rotate(9)" transform-origin="5 5" d="M0 0L1 1"/>'),
    "system-language": doc('<path systemLanguage="fr" d="M0 0L1 1"/>' + P1),
    "required-extensions": doc('<g requiredExtensions=""><path d="M0 0L1 1"/></g>'),
    "percent": doc('<rect width="50%" height="5"/>'),
    "em": doc('<rect width="2em" height="5"/>'),
    "ex": doc('<circle r="1ex"/>'),
    "rem": doc('<circle r="1rem"/>'),
    "underscore": doc('<rect width="1_0" height="5"/>'),
    "non-ascii-d": doc('<path d="M0 0L5 5\u00a0L1 1"/>'),
    "non-ascii-display": doc('<path display="none\u00a0" d="M0 0L1 1"/><path display="\u2003none" d="M0 0L1 1"/>'),
    "non-ascii-root-display": doc(P1, 'viewBox="0 0 9 9" display="\u00a0none"'),
    "non-ascii-visibility": doc('<path visibility="hidden\u00a0" d="M0 0L1 1"/>'),
    "non-ascii-transform": doc('<path transform="scale(2)\u00a0" d="M0 0L1 1"/>'),
    "non-ascii-viewbox": doc(P1, 'viewBox="0 0 9 9\u00a0"'),
    "non-ascii-points": doc('<polyline points="0 0 1 1\u00a02 2"/>'),
    "non-ascii-length": doc('<rect width="\uff15" height="5"/>'),
    "root-percent": doc(P1, 'width="100%" height="10" viewBox="0 0 5 5"'),
    "root-no-size": doc(P1, ""),
    "root-width-only": doc(P1, 'width="10"'),
    "root-em": doc(P1, 'width="1em" height="5"'),
    "doctype": '<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">' + doc(P1),
    "entity": '<!DOCTYPE svg [<!ENTITY ns "http://www.w3.org/2000/svg">]><svg xmlns="&ns;" viewBox="0 0 9 9">' + P1 + "</svg>",
    "cdata": doc("<desc><![CDATA[x]]></desc>" + P1),
    "encoding-latin1": '<?xml version="1.0" encoding="ISO-8859-1"?>' + doc(P1),
    "xml-1.1": '<?xml version="1.1"?>' + doc(P1),
    "xml-declaration-no-space": '<?xml version="1.0"encoding="utf-8"?>' + doc(P1),
    "xml-declaration-no-version": '<?xml encoding="utf-8"?>' + doc(P1),
    "xml-declaration-empty": "<?xml?>" + doc(P1),
    "xml-declaration-unclosed": '<?xml version="1.0"' + doc(P1),
    "xml-declaration-bad-standalone": '<?xml version="1.0" standalone="maybe"?>' + doc(P1),
    "xmlns-xml": '<svg xmlns:xml="http://www.w3.org/XML/1998/namespace" viewBox="0 0 9 9">' + P1 + "</svg>",
    "huge-coordinate": doc('<path d="M0 0 L1e39 0"/>'),
    "inf-coordinate": doc('<path d="M0 0 L1e999 0"/>'),
    "nan-coordinate": doc('<path transform="scale(1e300) scale(1e300)" d="M0 0 L1 0"/>'),
    # not an SVG or not well formed: the reference raises, with lxml's message
    "root-not-svg": f"<html {NS}/>",
    "root-foreign": '<svg xmlns="http://other" viewBox="0 0 9 9"/>',
    "root-zero-width": doc(P1, 'width="0" height="5"'),
    "root-negative-height": doc(P1, 'viewBox="0 0 5 5" height="-5"'),
    "empty": "",
    "whitespace-only": "  \n",
    "comment-only": "<!-- x -->",
    "mismatched": doc("<g></a>"),
    "unclosed": f"<svg {NS} viewBox='0 0 9 9'><g>",
    "unquoted": doc("<path d=M0/>"),
    "duplicate-attribute": doc('<path d="M0 0" d="M1 1"/>'),
    "duplicate-namespaced": '<svg xmlns:a="u" xmlns:b="u" a:x="1" b:x="2" viewBox="0 0 9 9"/>',
    "no-space-between-attributes": doc('<path id="a"d="M0 0"/>'),
    "lt-in-attribute": doc('<path id="a<b" d="M0 0"/>'),
    "bad-entity-attr": doc('<path id="&nbsp;" d="M0 0"/>'),
    "bad-entity-text": doc("<desc>&nbsp;</desc>"),
    "bare-ampersand": doc("<desc>a & b</desc>"),
    "bad-char-ref": doc("<desc>&#0;</desc>"),
    "bad-char-ref-fffe": doc('<path id="&#xFFFE;"/>'),
    "cdata-end-in-text": doc("<desc>]]></desc>"),
    "double-hyphen-comment": doc("<!-- a -- b -->"),
    "text-after-root": doc(P1) + "x",
    "second-root": doc(P1) + "<svg/>",
    "text-before-root": "x" + doc(P1),
    "xml-declaration-late": " " + '<?xml version="1.0"?>' + doc(P1),
    "pi-colon": "<?a:b?>" + doc(P1),
    "undeclared-prefix": doc("<x:path/>"),
    "undeclared-attr-prefix": doc('<path x:d="1"/>'),
    "namespace-not-a-uri": doc('<g xmlns:a="http://x y"/>'),
    "namespace-not-a-uri-2": doc('<g xmlns="a#b#c"/>'),
    "namespace-empty-port": doc('<g xmlns:a="http://a:/"/>'),
    "namespace-bad-percent": doc('<g xmlns:a="http://a/%zz"/>'),
    "namespace-non-ascii": doc('<g xmlns:a="http://\u00e9.com/"/>'),
    "namespace-relative": doc('<g xmlns:a="foo"><path d="M0 0L1 1"/></g>'),
    "empty-prefix-decl": doc('<g xmlns:a=""/>'),
    "control-char": doc("<desc>\x01</desc>"),
    "control-char-attr": doc('<path id="\x1f"/>'),
    "invalid-utf8": doc(P1).encode()[:-6] + b"\xff</svg>",
    "surrogate-utf8": doc("<desc>") + "\ud800" + "</desc></svg>",
    "overlong-utf8": b"<svg viewBox='0 0 9 9'><desc>\xc0\xaf</desc></svg>",
    "truncated": doc(P1)[:-3],
    "lone-lt": doc("<desc>a < b</desc>"),
    "colon-name": doc("<:path/>"),
    "two-colons": '<svg xmlns:a="u" viewBox="0 0 9 9"><a:b:c/></svg>',
}


@pytest.mark.parametrize("name", sorted(FALLBACK))
def test_documents_outside_the_subset(name):
    data = FALLBACK[name]
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    check(raw, fast=False)


def test_limits_are_the_references():
    deep = doc("<g>" * 30 + P1 + "</g>" * 30)
    check(deep, fast=False, limits=Limits(max_depth=10))
    check(deep, fast=True, limits=Limits(max_depth=40))
    many = doc(P1 * 50)
    check(many, fast=False, limits=Limits(max_elements=20))
    check(many, fast=True, limits=Limits(max_elements=100))
    check(doc("<g>" * 250 + "</g>" * 250), fast=False)  # the reference refuses the depth
    check(many, fast=False, limits=Limits(max_bytes=100))
    check(many, fast=True, limits=Limits(max_depth=10**30, max_elements=10**30))


def test_libxml2_size_limits_are_left_to_the_reference():
    # libxml2 refuses an attribute value over 10,000,000 characters and very long names.
    check(doc('<path d="M0 0' + " L1 1" * 2_000_001 + '"/>'), fast=False, shapes=[(4, 8)])
    check(doc(f"<{'g' * 60_000}/>"), fast=False, shapes=[(4, 8)])


# --- the API around the core --------------------------------------------------------------------

def test_sources_as_load_takes_them(tmp_path):
    text = doc(P1)
    f = tmp_path / "a.svg"
    f.write_text(text)
    want = svgkit.load(text).to_tensors(4, 8)
    for source in (text, text.encode(), f, str(f), "\ufeff " + text):
        assert_same(svgkit.tensorize(source, 4, 8), want, repr(source)[:40])
    assert_same(_result(lambda: svgkit.tensorize(tmp_path / "missing.svg")),
                _result(lambda: svgkit.load(tmp_path / "missing.svg")))
    big = tmp_path / "big.svg"
    big.write_text(text)
    tiny = Limits(max_bytes=10)
    assert_same(_result(lambda: svgkit.tensorize(big, limits=tiny)), _result(lambda: svgkit.load(big, limits=tiny)))


def test_arguments_the_fast_path_leaves_to_the_reference():
    text = doc(P1)
    before = ingest.stats["fallback"]
    assert_same(svgkit.tensorize(text, 4, 8, quantize=64), svgkit.load(text).to_tensors(4, 8, quantize=64))
    for P, S in ((0, 8), (4, 1)):
        assert_same(_result(lambda: svgkit.tensorize(text, P, S)), _result(lambda: svgkit.load(text).to_tensors(P, S)))
    # errors of the document come before those of the arguments, as in load().to_tensors()
    assert_same(_result(lambda: svgkit.tensorize("<svg>", 0, 8)), _result(lambda: svgkit.load("<svg>").to_tensors(0, 8)))
    assert ingest.stats["fallback"] - before == 4


@needs_fast
def test_defaults_and_reference_mode():
    text = doc(P1)
    assert_same(svgkit.tensorize(text), svgkit.load(text).to_tensors())
    before = dict(ingest.stats)
    with accel.reference():
        assert_same(svgkit.tensorize(text), svgkit.load(text).to_tensors())
    assert ingest.stats["fallback"] == before.get("fallback", 0) + 1
    assert "tensorize" in svgkit.__all__


@needs_fast
def test_the_buffers_are_checked():
    import numpy as np

    core = accel.core
    P, S = 2, 4
    good = [np.empty((P, S), np.uint8), np.empty((P, S, 4, 2), np.float32), np.empty((P, S, 4), bool),
            np.empty((P, S), bool), np.empty(P, np.int32), np.empty(P, bool), np.empty(P, bool),
            np.empty(6), np.empty(4), np.empty(2)]
    assert core.tensorize(doc(P1).encode(), P, S, *good, 200, 1000) == 0
    for k in range(len(good)):
        bad = list(good)
        bad[k] = np.empty(1, np.uint8)
        with pytest.raises(ValueError):
            core.tensorize(doc(P1).encode(), P, S, *bad, 200, 1000)
    with pytest.raises(ValueError):
        core.tensorize(doc(P1).encode(), 0, S, *good, 200, 1000)


# --- exact number conversion --------------------------------------------------------------------

@needs_fast
@settings(max_examples=500, deadline=None)
@given(st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.tuples(st.integers(0, 10**17), st.integers(0, 10**17), st.integers(-30, 30)).map(
        lambda t: f"{t[0]}.{t[1]}e{t[2]}"),
    st.tuples(st.integers(-10**16, 10**16), st.integers(0, 20)).map(lambda t: f"{t[0]}." + "0" * t[1]),
    st.tuples(st.integers(0, 99999), st.integers(0, 25)).map(lambda t: "." + "0" * t[1] + str(t[0])),
))
def test_numbers_are_read_as_float_reads_them(text):
    kinds, pts, subs, err = accel.core.parse_path(f"M0 0L{text} 0", None)
    assert err is None
    assert np.frombuffer(pts, np.float64)[6] == float(text)


# --- generated documents ---------------------------------------------------------------------------

_num = st.one_of(st.integers(-50, 50).map(str), st.floats(-100, 100, allow_nan=False).map(lambda v: f"{v:.3g}"),
                 st.floats(-100, 100, allow_nan=False).map(repr))
_transform = st.one_of(
    st.just(""),
    st.builds(lambda a, b: f"translate({a} {b})", _num, _num),
    st.builds(lambda a: f"scale({a})", _num),
    st.builds(lambda a, b: f"scale({a},{b})", _num, _num),
    st.builds(lambda a: f"rotate({a})", _num),
    st.builds(lambda a, b, c: f"rotate({a} {b} {c})", _num, _num, _num),
    st.builds(lambda a: f"skewX({a})", _num),
    st.builds(lambda a: f"skewY({a})", _num),
    st.builds(lambda *m: "matrix(" + " ".join(m) + ")", _num, _num, _num, _num, _num, _num),
    st.just("bogus(1)"),
    st.just("translate(1,"),
)
_transforms = st.lists(_transform, max_size=3).map(" ".join)
_display = st.sampled_from([None, "none", "inline", " none"])
_visibility = st.sampled_from([None, "hidden", "visible", "collapse", "inherit", "initial"])


def _attrs(draw) -> str:
    out = []
    t = draw(_transforms)
    if t or draw(st.booleans()):
        out.append(f'transform="{t}"')
    d = draw(_display)
    if d is not None:
        out.append(f'display="{d}"')
    v = draw(_visibility)
    if v is not None:
        out.append(f'visibility="{v}"')
    return " ".join(out)


@st.composite
def _element(draw, depth=0):
    kind = draw(st.sampled_from(["g", "path", "rect", "circle", "a"] if depth < 4 else ["path", "rect", "circle"]))
    attrs = _attrs(draw)
    if kind in ("g", "a"):
        children = draw(st.lists(_element(depth + 1), max_size=4))
        return f"<{kind} {attrs}>{''.join(children)}</{kind}>"
    if kind == "path":
        cmds = draw(st.lists(st.sampled_from(["L{} {}", "C{} {} {} {} {} {}", "Q{} {} {} {}", "A{} {} {} 1 0 {} {}",
                                              "H{}", "v{}", "Z", "m{} {}"]), min_size=1, max_size=8))
        parts = []
        for c in cmds:
            parts.append(c.format(*(draw(_num) for _ in range(c.count("{}")))))
        return f'<path {attrs} d="M{draw(_num)} {draw(_num)} {" ".join(parts)}"/>'
    if kind == "rect":
        rx = draw(st.one_of(st.just(""), _num.map(lambda v: f'rx="{v}"')))
        return f'<rect {attrs} x="{draw(_num)}" y="{draw(_num)}" width="{draw(_num)}" height="{draw(_num)}" {rx}/>'
    return f'<circle {attrs} cx="{draw(_num)}" cy="{draw(_num)}" r="{draw(_num)}"/>'


@needs_fast
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_element(), min_size=1, max_size=5), st.sampled_from([(64, 128), (4, 8), (1, 2), (3, 5)]))
def test_generated_documents(elements, shape):
    text = doc("".join(elements))
    # Inside the subset unless the geometry overflows float32 (the reference raises), holds a NaN,
    # or has an empty subpath (a rounded rect too small for any piece: the fast path falls back).
    pts = [sp.points for p in svgkit.loads(text.encode()).paths for sp in p.subpaths]
    inside = all(p.size and np.isfinite(p).all() and np.abs(p).max() <= np.finfo(np.float32).max for p in pts)
    check(text, fast=True if inside else None, shapes=[shape])


# --- mutated documents: a differential fuzz of the scanner ---------------------------------------

_BASES = [p.read_bytes() for p in sorted(RESVG_FIXTURES.rglob("*.svg"))[:12]] + [
    doc('<g transform="rotate(7 1 2)"><path d="M0 0L10 10A5 5 0 0 1 20 0Z"/><rect width="5" height="5" rx="1"/></g>'
        '<circle cx="3" cy="3" r="2"/><polyline points="0 0 5 5 9 1"/>').encode(),
    ('<?xml version="1.0" encoding="UTF-8"?>\n<!-- x -->\n<svg xmlns="http://www.w3.org/2000/svg" '
     'xmlns:q="http://q/#n" width="24" height="24" viewBox="0 0 24 24" q:a="1"><q:e><path d="M1 1"/></q:e>'
     '<path d="M2 2h20v20z" fill="none" stroke="currentColor" stroke-width="2"/></svg>\n').encode(),
]
_PIECES = [b"&", b"<", b">", b'"', b"'", b"&amp;", b"&#10;", b"&#x41;", b"&#0;", b"\xc2\xa0", b"\xff", b"\t", b"\r\n",
           b" ", b"=", b"/", b"<!--x-->", b"<?p?>", b"]]>", b'xmlns:a="u"', b'xmlns:a="http://a/"', b"a:", b":",
           b"<g>", b"</g>", b"<g/>", b' transform="rotate(7 1 2)"', b' display="none"', b' visibility="hidden"',
           b' style="fill:red"', b"e", b".", b"-", b"1e999", b"%", b"em", b"mm", b"\x00", b"<![CDATA[x]]>", b"--",
           b'xmlns=""', b' x="1"', b'<path d="M0 0L1 1"/>', b'<use href="#a"/>', b"<q:g>", b"</q:g>", b"svg:",
           b'<?xml version="1.0"?>', b"\xef\xbb\xbf", b"<!DOCTYPE x>", b"&#xD800;", b"\xef\xbf\xbf", b' rx="auto"']


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_BASES), st.lists(st.tuples(st.floats(0, 1), st.sampled_from(_PIECES), st.integers(0, 3)),
                                          min_size=1, max_size=3))
def test_mutated_documents(base, edits):
    data = bytearray(base)
    for where, piece, cut in edits:
        at = int(where * len(data))
        data[at:at + cut] = piece
    check(bytes(data), shapes=[(64, 128), (3, 5)])
