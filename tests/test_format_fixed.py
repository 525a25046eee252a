"""The compiled fixed-decimal formatter (svgkit._core.format_fixed) writes what Python's
``'%.*f' % v`` writes, for every finite double: the scene files stay byte-identical."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from svgkit import accel

pytestmark = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")


def _python(v: np.ndarray, d: int, sep: str = " ") -> str:
    return sep.join(f"%.{d}f" % x for x in v.tolist())


@pytest.mark.parametrize("d", [0, 1, 4, 6, 9])
def test_random_and_edge_values(d):
    rng = np.random.default_rng(d)
    cases = [rng.uniform(-1e4, 1e4, 20000), rng.uniform(3.1e8, 3.2e8, 20000), rng.normal(0, 1, 20000),
             np.round(rng.uniform(-100, 100, 20000), d),                  # decimals that sit on the grid
             np.round(rng.uniform(-100, 100, 20000) * 2 ** 7) / 2 ** 7,  # exact binary ties
             np.array([0.0, -0.0, 0.5, 1.5, 2.5, -0.5, 1e-7, -1e-7, 5e-7, -5e-7, 1.5e-6, 9.9999995, 0.9999999999,
                       2.0 ** 53, 2.0 ** 53 + 2, 2.0 ** 63, 1e300, -1e300, 5e-324, -5e-324])]
    for v in cases:
        v = np.ascontiguousarray(v, np.float64)
        assert accel.core.format_fixed(v, d, " ") == _python(v, d)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=0, max_size=40), st.integers(0, 9))
def test_any_finite_double(values, d):
    v = np.array(values, dtype=np.float64)
    assert accel.core.format_fixed(v, d, ",") == _python(v, d, ",")


def test_non_finite_is_left_to_python():
    assert accel.core.format_fixed(np.array([1.0, np.nan]), 6, " ") is None
    assert accel.core.format_fixed(np.array([np.inf]), 6, " ") is None
    with pytest.raises(ValueError):
        accel.core.format_fixed(np.array([1.0]), 10, " ")
