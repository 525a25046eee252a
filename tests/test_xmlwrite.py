"""svgkit.xmlwrite, the one writer every svgkit file format goes through: numbers, escaping, elements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from lxml import etree

from svgkit.errors import InputError
from svgkit.xmlwrite import (Raw, attr, element, escape_attr, escape_text, exact, fixed, number, quote_attr,
                             raw_attr, start_tag)

_floats = st.floats(allow_nan=False, allow_infinity=False)


@given(_floats)
def test_exact_reads_back_bit_for_bit(v):
    s = exact(v)
    assert not s.endswith(".0")
    assert math.copysign(1.0, float(s)) == math.copysign(1.0, v) and float(s) == v


def test_number_edge_cases():
    assert [number(v) for v in (0.0, -0.0, 2.0, 0.1, -1.5, 1e-7, float("nan"))] == \
        ["0", "0", "2", "0.1", "-1.5", "1e-07", "nan"]
    assert [number(v, 3) for v in (-0.0004, 12.30049, 2.0004, 7)] == ["0", "12.3", "2", "7"]
    assert exact(-0.0) == "-0"  # metadata keeps the sign; coordinates (number) do not


@given(st.floats(-1e9, 1e9), st.integers(0, 8))
def test_number_with_decimals_is_the_rounded_value(v, decimals):
    fixed_text = f"{v:.{decimals}f}"
    assert float(number(v, decimals)) == float(fixed_text)
    if decimals <= 4:  # no exponent below 1e-4: the fixed text itself, trailing zeros dropped (figures: 3)
        want = fixed_text.rstrip("0").rstrip(".") if decimals else fixed_text
        assert number(v, decimals) == ("0" if want in ("", "-0") else want)


@given(st.lists(st.floats(-1e7, 1e7), max_size=40), st.integers(0, 9))
def test_fixed_is_one_percent_format_over_the_array(values, decimals):
    ref = " ".join(f"{v:.{decimals}f}" for v in values)
    assert fixed(np.array(values), decimals) == ref
    assert fixed(np.array(values).reshape(-1, 1), decimals) == ref  # any shape, C order


def test_fixed_empty_and_non_finite():
    assert fixed(np.zeros((0, 2)), 4) == ""
    assert fixed([1.0, float("nan"), float("inf")], 2) == "1.00 nan inf"


def test_escaping_round_trips_through_a_parser():
    hostile = 'a"b\'c<&>\td\ne\rf'
    doc = f"<r{attr('v', hostile)}>{escape_text(hostile)}</r>"
    root = etree.fromstring(doc)
    assert root.get("v") == hostile
    assert root.text == hostile.replace("\r", "\n")  # XML normalizes line ends in text
    assert quote_attr('a"b') == '"a&quot;b"' and escape_attr("x&y") == "x&amp;y"
    for bad in ("\x00", "a\x1b[31m", "\ud800", "\uffff"):
        with pytest.raises(InputError, match="cannot hold"):
            attr("data-id", bad)
        with pytest.raises(InputError, match="cannot hold"):
            escape_text(bad, "title")


def test_element_builder():
    assert raw_attr("d", "M0 0") == ' d="M0 0"'
    assert start_tag("g", {"id": "map", "opacity": 0.5}) == '<g id="map" opacity="0.5">'
    assert element("circle", {"cx": 1.23456, "cy": np.float64(-0.0), "r": 2, "fill": None}, decimals=2) == \
        '<circle cx="1.23" cy="0" r="2"/>'
    assert element("text", [("x", 1)], text="A & B") == '<text x="1">A &amp; B</text>'
    assert element("g", children=[element("path", {"d": Raw('M0 0"')})]) == '<g><path d="M0 0""/></g>'
    assert element("g", children=[]) == "<g></g>"
    assert element("tag", {"v": str(True)}) == '<tag v="True"/>'
