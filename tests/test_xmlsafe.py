"""Unsafe and malformed XML is refused with a clear error naming the source."""

from __future__ import annotations

import pytest

import svgkit
from svgkit.xmlsafe import Limits


def test_xxe_is_refused(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP SECRET")
    data = (f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file://{secret}">]>'
            '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"><text>&x;</text></svg>').encode()
    with pytest.raises(svgkit.RefusedError, match="external entity"):
        svgkit.loads(data, source="evil.svg")


def test_billion_laughs_is_refused():
    ents = '<!ENTITY a "lol">' + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(9))
    data = f'<!DOCTYPE svg [{ents}]><svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"><desc>&j;</desc></svg>'
    with pytest.raises(svgkit.RefusedError, match="entit"):
        svgkit.loads(data.encode())


def test_parameter_entities_are_refused():
    data = b'<!DOCTYPE svg [<!ENTITY % p "x">]><svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>'
    with pytest.raises(svgkit.RefusedError, match="parameter entity"):
        svgkit.loads(data)


def test_deep_nesting_is_refused():
    data = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1">' + "<g>" * 5000 + "</g>" * 5000 + "</svg>")
    with pytest.raises(svgkit.RefusedError, match="deep"):
        svgkit.loads(data.encode())


def test_nesting_under_libxml_limit_but_over_ours():
    data = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1">' + "<g>" * 220 + '<rect width="1" height="1"/>'
            + "</g>" * 220 + "</svg>")
    with pytest.raises(svgkit.RefusedError, match="deeper"):
        svgkit.loads(data.encode())


def test_size_limit(tmp_path):
    big = tmp_path / "big.svg"
    big.write_bytes(b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1">' + b" " * 2000 + b"</svg>")
    with pytest.raises(svgkit.RefusedError, match="big.svg.*over the limit"):
        svgkit.load(big, limits=Limits(max_bytes=1000))


@pytest.mark.parametrize("data, match", [
    (b"", "not well-formed|empty"),
    (b"<svg", "not well-formed"),
    (b"not xml at all", "not well-formed"),
    (b'<html xmlns="http://www.w3.org/1999/xhtml"/>', "not an SVG"),
    (b"\xff\xfe\x00garbage", "not well-formed"),
])
def test_not_svg(data, match):
    with pytest.raises(svgkit.ParseError, match=match):
        svgkit.loads(data, source="bad.svg")


def test_missing_file_names_it(tmp_path):
    with pytest.raises(svgkit.InputError, match="nope.svg"):
        svgkit.load(tmp_path / "nope.svg")


def test_errors_form_a_hierarchy():
    assert issubclass(svgkit.ParseError, svgkit.InputError)
    assert issubclass(svgkit.RefusedError, svgkit.InputError)
    assert issubclass(svgkit.InputError, svgkit.SvgkitError)
