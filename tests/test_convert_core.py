"""The whole conversion with the compiled core (CSV reader, map query, number formatting)
writes the same bytes as with the pure-Python reference."""

from __future__ import annotations

from pathlib import Path

import pytest

from svgkit import accel
from svgkit.datasets import argoverse1 as av1
from svgkit.scenes.scene import to_svg

pytestmark = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")

FIXTURES = Path(__file__).parent / "fixtures" / "argoverse1"


def _texts() -> list[str]:
    maps = av1.LazyMaps(av1.find_maps(FIXTURES))
    return [to_svg(av1.convert(f, maps)) for f in sorted(FIXTURES.rglob("*.csv"))]


def test_scene_files_byte_identical_to_the_reference():
    fast = _texts()
    with accel.reference():
        ref = _texts()
    assert len(fast) >= 9 and fast == ref
