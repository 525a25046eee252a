"""Icon geometry: command rows -> subpaths -> sampled points, and the Chamfer distance.

Letters: ``S`` commands per row, ``P`` rows, ``N`` sampled points.

Rows are read (:func:`row_geometry`) as SVG reads path data, row by row: the commands up
to the row's first END; each segment starts at the current point (the start slots, which path
data does not have, are used only for a row that does not begin with M). A Z is a line from
the current point to its end slot: the tensors store the subpath's start there, also in a
continuation row (a path longer than S commands goes on in the next row, which starts with an
M at the current point, so that row's own M is not where its Z must close to).

The Chamfer distance (:func:`chamfer`) of an icon and its reconstruction: points sampled
on both geometries (:func:`icon_geometry`, :func:`sample_points`: 8 per segment, Bernstein
evaluation of lines and cubics, closing lines included), then the symmetric mean nearest
distance (the mean of the two one-way means).
"""

from __future__ import annotations

import functools

import numpy as np

import svgkit
from svgkit import CMD_C, CMD_END, CMD_L, CMD_M, CMD_Z

#: Points sampled per segment for the Chamfer distance.
POINTS_PER_SEGMENT = 8


def row_geometry(commands, args) -> list[svgkit.Subpath]:
    """One row's commands [S] and args [S, 4, 2] (box units) -> its subpaths, read as SVG
    path data is: up to the first END, each segment from the current point. Z draws a line to
    its end slot (the subpath's start, which in a continuation row is not the row's M): a
    closed subpath when that is where the subpath began. A row not beginning with M starts
    at its first command's start slot.

    >>> import numpy as np
    >>> a = np.zeros((4, 4, 2)); a[0, 3] = (0, 0); a[1, 3] = (10, 0); a[2, 3] = (10, 10)
    >>> [(len(s), s.closed) for s in row_geometry([CMD_M, CMD_L, CMD_L, CMD_Z], a)]
    [(2, True)]
    >>> a[0, 3] = (5, 0)  # a continuation row: its M is the current point, Z goes to (0, 0)
    >>> [(len(s), s.closed, s.points[-1, 3].tolist()) for s in row_geometry([CMD_M, CMD_L, CMD_L, CMD_Z], a)]
    [(3, False, [0.0, 0.0])]
    >>> row_geometry([CMD_END, CMD_L], a)
    []
    """
    args = np.asarray(args, dtype=np.float64)
    subs: list[svgkit.Subpath] = []
    kinds: list[int] = []
    pts: list[np.ndarray] = []
    cur = start = None

    def flush(closed: bool) -> None:
        if kinds:
            subs.append(svgkit.Subpath(np.array(kinds, np.uint8), np.array(pts).reshape(-1, 4, 2), closed))
        kinds.clear()
        pts.clear()

    for c, a in zip([int(c) for c in commands], args):
        if c == CMD_END:
            break
        if c == CMD_M:
            flush(False)
            cur = start = a[3]
            continue
        if cur is None:
            cur = start = a[0]
        if c == CMD_L:
            kinds.append(svgkit.LINE)
            pts.append(np.array([cur, cur, a[3], a[3]]))
            cur = a[3]
        elif c == CMD_C:
            kinds.append(svgkit.CUBIC)
            pts.append(np.array([cur, a[1], a[2], a[3]]))
            cur = a[3]
        elif c == CMD_Z:
            if np.abs(a[3] - start).max() > 1e-6:
                kinds.append(svgkit.LINE)
                pts.append(np.array([cur, cur, a[3], a[3]]))
                flush(False)
            else:
                flush(True)
            cur = start = a[3]
    flush(False)
    return subs


def icon_geometry(commands, args, rows) -> list[svgkit.Subpath]:
    """An icon's rows: commands [P, S], args [P, S, 4, 2] (box units), rows [P] bool -> subpaths."""
    return [s for r in np.nonzero(np.asarray(rows))[0] for s in row_geometry(commands[r], args[r])]


def sample_points(subpaths: list[svgkit.Subpath], per_segment: int = POINTS_PER_SEGMENT) -> np.ndarray:
    """Points on every segment (and closing line): [N, 2], ``per_segment`` per segment at
    t = 0 .. 1 evenly (Bernstein form; a line is its cubic with controls at 1/3 and 2/3,
    so its points are evenly spaced). No subpaths -> [0, 2].

    >>> line = svgkit.Subpath(np.array([svgkit.LINE], np.uint8), np.array([[[0., 0], [0, 0], [3, 0], [3, 0]]]))
    >>> sample_points([line], per_segment=4)[:, 0].round(9).tolist()
    [0.0, 1.0, 2.0, 3.0]
    """
    segs = []
    for sp in subpaths:
        p = sp.points.astype(np.float64).copy()                               # [n, 4, 2]
        if sp.closed and np.linalg.norm(p[-1, 3] - p[0, 0]) > 1e-9:
            p = np.concatenate([p, np.array([[p[-1, 3], p[-1, 3], p[0, 0], p[0, 0]]])])
            kinds = np.concatenate([sp.kinds, [svgkit.LINE]])
        else:
            kinds = sp.kinds
        line = kinds == svgkit.LINE
        p[line, 1] = p[line, 0] + (p[line, 3] - p[line, 0]) / 3
        p[line, 2] = p[line, 0] + 2 * (p[line, 3] - p[line, 0]) / 3
        segs.append(p)
    if not segs:
        return np.zeros((0, 2))
    p = np.concatenate(segs)                                                  # [n, 4, 2]
    return np.einsum("kj,njd->nkd", _bernstein(per_segment), p).reshape(-1, 2)  # [n*k, 2]


@functools.lru_cache(maxsize=8)
def _bernstein(k: int) -> np.ndarray:
    """The cubic Bernstein basis at ``k`` evenly spaced t in [0, 1]: [k, 4], read-only."""
    t = np.linspace(0.0, 1.0, k)[:, None]                                     # [k, 1]
    b = np.concatenate([(1 - t) ** 3, 3 * (1 - t) ** 2 * t, 3 * (1 - t) * t ** 2, t ** 3], axis=1)
    b.flags.writeable = False
    return b


def _nearest(a: np.ndarray, b: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """[N] distance from each point of a [N, 2] to its nearest point of b [M, 2]."""
    out = np.empty(len(a))
    for i in range(0, len(a), chunk):
        d = a[i:i + chunk, None, :] - b[None, :, :]                           # [c, M, 2]
        out[i:i + chunk] = np.sqrt(np.einsum("cmd,cmd->cm", d, d).min(axis=1))
    return out


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance of two point sets [N, 2], [M, 2]: the mean of (mean distance
    of a's points to their nearest in b) and (the same from b to a), in their units. NaN if
    either is empty.

    >>> a = np.array([[0.0, 0.0], [10.0, 0.0]])
    >>> chamfer(a, a), chamfer(a, a + [0.0, 1.0])
    (0.0, 1.0)
    """
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    return 0.5 * float(_nearest(a, b).mean() + _nearest(b, a).mean())
