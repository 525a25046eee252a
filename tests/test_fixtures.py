"""Viewable fixture pairs: tests/fixtures/<case>.svg and its expected <case>.normalized.svg.

Each pair is checked three ways: the normalized output is exactly the reviewed file,
the drawing meets the normalization contract, and the two render the same (pixels).
Regenerate after a reviewed change with ``SVGKIT_REGEN=1 pytest tests/test_fixtures.py``.
"""

from __future__ import annotations

import os

import pytest

import svgkit
from conftest import FIXTURES, differing_share, pixels

# Where cairosvg 2.9 itself departs from the spec, the pixel check has no trustworthy
# oracle; svgkit follows the spec (and resvg's reference renderings) there.
CAIROSVG_DEPARTS = {
    "not-geometry": "text and images are not geometry, so the renderings differ on purpose",
    "switch-display": "cairosvg renders the first <switch> child, ignoring requiredExtensions/systemLanguage",
    "path-error": "cairosvg keeps drawing past a path data error; SVG 2 B.4.2 says stop there",
    "shapes-edge-cases": "cairosvg does not render <ellipse> without ry (SVG 2 makes ry auto = rx)",
}

CASES = sorted(p for p in FIXTURES.glob("*.svg") if not p.name.endswith(".normalized.svg"))


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_fixture(case):
    d = svgkit.load(case)
    svgkit.check_normalized(d)
    out = d.to_svg()
    expected = case.with_name(case.stem + ".normalized.svg")
    if os.environ.get("SVGKIT_REGEN"):
        expected.write_text(out)
    assert out == expected.read_text()
    if case.stem not in CAIROSVG_DEPARTS:
        assert differing_share(pixels(case.read_bytes()), pixels(out)) <= 0.005
