"""A spatial index of map polylines for radius queries around an agent.

Segments are bucketed by the grid cell of their midpoint and stored sorted by cell key
(``ix * 2**32 + iy``), so the cells of one grid column that overlap the query are one
contiguous range: a query is a few ``searchsorted`` calls; cells wholly inside the
radius are taken without distance tests, and one vectorized point-to-segment distance
decides the ring of cells on the edge. Nothing scans the map (see
``benchmarks/convert_speed.py`` for measured query times on a full city).
"""

from __future__ import annotations

import numpy as np

from .. import accel

_SHIFT = np.int64(1 << 32)


def concat_ranges(start: np.ndarray, length: np.ndarray) -> np.ndarray:
    """The ranges ``start[k] : start[k] + length[k]`` one after the other, as one int64 index
    array, without a Python loop."""
    first = np.repeat(np.cumsum(length) - length, length)
    return (np.repeat(start, length) + np.arange(len(first)) - first).astype(np.int64, copy=False)


class PolylineIndex:
    """Index over polylines (each [n_i, 2], city frame, metres).

    ``query(center, radius)`` returns the sorted indices of the polylines that come within
    ``radius`` metres of ``center`` (by true point-to-segment distance; single points count).
    """

    def __init__(self, polylines: list[np.ndarray], cell: float = 32.0) -> None:
        starts, ends, owner = [], [], []
        for i, xy in enumerate(polylines):
            xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
            if len(xy) == 1:
                xy = np.repeat(xy, 2, axis=0)
            starts.append(xy[:-1])
            ends.append(xy[1:])
            owner.append(np.full(len(xy) - 1, i, dtype=np.int64))
        a = np.concatenate(starts) if starts else np.zeros((0, 2))
        b = np.concatenate(ends) if ends else np.zeros((0, 2))
        own = np.concatenate(owner) if owner else np.zeros(0, np.int64)
        self.cell = float(cell)
        mid = (a + b) / 2
        ij = np.floor(mid / self.cell).astype(np.int64)
        keys = ij[:, 0] * _SHIFT + ij[:, 1]
        order = np.argsort(keys, kind="stable")
        self._keys = keys[order]
        self._a, self._b, self._owner = a[order], b[order], own[order]
        # A segment can reach this far from its midpoint's cell.
        self._reach = float(np.hypot(*(b - a).T).max() / 2) if len(a) else 0.0
        self.size = len(polylines)

    def _ranges(self, cols: np.ndarray, j0: np.ndarray, j1: np.ndarray) -> np.ndarray:
        """Segment positions in the cells (cols[k], j0[k]..j1[k]), as one index array."""
        keep = j1 >= j0
        cols, j0, j1 = cols[keep], j0[keep], j1[keep]
        lo = np.searchsorted(self._keys, cols * _SHIFT + j0, side="left")
        hi = np.searchsorted(self._keys, cols * _SHIFT + j1, side="right")
        return concat_ranges(lo, hi - lo)

    def query(self, center: tuple[float, float], radius: float) -> np.ndarray:
        if len(self._keys) == 0:
            return np.zeros(0, np.int64)
        near = getattr(accel.core, "polylines_near", None)
        if near is not None:  # the same steps in C (svgkit/_spatial.c), bit for bit
            return np.frombuffer(near(self._keys, self._a, self._b, self._owner, self.size, float(center[0]),
                                      float(center[1]), float(radius), self._reach, self.cell), np.int64)
        found = np.zeros(self.size, dtype=bool)
        cx, cy = center
        c = self.cell
        r = radius + self._reach
        cols = np.arange(int(np.floor((cx - r) / c)), int(np.floor((cx + r) / c)) + 1, dtype=np.int64)
        j0 = np.full(len(cols), int(np.floor((cy - r) / c)), dtype=np.int64)
        j1 = np.full(len(cols), int(np.floor((cy + r) / c)), dtype=np.int64)
        # Cells whose every point is within radius - reach hold only segments that qualify:
        # per column, the rows with |dy| <= sqrt(r_in^2 - dx_far^2) at the cell's far edge.
        r_in = radius - self._reach
        dx_far = np.maximum(np.abs(cols * c - cx), np.abs((cols + 1) * c - cx))
        room = r_in * r_in - dx_far * dx_far
        ok = (room > 0) & (r_in > 0)
        half = np.sqrt(np.where(ok, room, 0.0))
        i_lo = np.where(ok, np.ceil((cy - half) / c), 1).astype(np.int64)
        i_hi = np.where(ok, np.floor((cy + half) / c) - 1, 0).astype(np.int64)
        inner = self._ranges(cols, i_lo, i_hi)
        found[self._owner[inner]] = True
        has_inner = i_hi >= i_lo
        ring = np.concatenate([
            self._ranges(cols, j0, np.where(has_inner, i_lo - 1, j1)),
            self._ranges(cols[has_inner], i_hi[has_inner] + 1, j1[has_inner]),
        ])
        a, b = self._a[ring], self._b[ring]
        ab = b - a
        p = np.array([cx, cy])
        denom = (ab * ab).sum(axis=1)
        t = np.clip(((p - a) * ab).sum(axis=1) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
        d2 = ((a + t[:, None] * ab - p) ** 2).sum(axis=1)
        found[self._owner[ring[d2 <= radius * radius]]] = True
        return np.flatnonzero(found)
