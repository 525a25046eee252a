"""The compiled radius query (svgkit/_spatial.c) against the numpy reference: the same
polylines for every query, on a real city map and on random ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from svgkit import accel
from svgkit.scenes.spatial import PolylineIndex

pytestmark = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")

MAPS = Path(__file__).parent / "fixtures" / "argoverse1" / "derived_city_centerlines"


def _agree(index: PolylineIndex, queries: np.ndarray, radii) -> None:
    for (x, y), r in zip(queries.tolist(), radii):
        got = index.query((x, y), r)
        with accel.reference():
            want = index.query((x, y), r)
        assert got.dtype == want.dtype and np.array_equal(got, want), (x, y, r)


def test_real_city_maps():
    from svgkit.datasets.argoverse1 import find_maps, load_city_map

    maps = find_maps(MAPS.parent)
    assert maps
    rng = np.random.default_rng(0)
    for path in maps.values():
        m = load_city_map(path)
        pts = np.concatenate([lane.xy for lane in m.lanes])
        q = pts[rng.integers(0, len(pts), 300)] + rng.normal(0, 20, (300, 2))
        _agree(m.index, q, rng.choice([1.0, 10.0, 50.0, 150.0, 400.0], 300))


@pytest.mark.parametrize("seed", range(6))
def test_random_maps_with_points_and_long_segments(seed):
    rng = np.random.default_rng(seed)
    lines = [np.cumsum(rng.normal(0, rng.choice([0.5, 5, 60]), (rng.integers(1, 12), 2)), axis=0) + rng.uniform(-300, 300, 2)
             for _ in range(200)]
    index = PolylineIndex(lines, cell=rng.choice([4.0, 32.0, 100.0]))
    q = rng.uniform(-350, 350, (200, 2))
    _agree(index, q, rng.uniform(0, 200, 200))
    # Queries exactly at the radius of a segment end (the comparison's edge).
    ends = np.array([ln[0] for ln in lines[:50]])
    _agree(index, ends + [3.0, 4.0], [5.0] * 50)


def test_empty_index():
    assert len(PolylineIndex([]).query((0.0, 0.0), 10.0)) == 0
