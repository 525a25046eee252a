"""Outlines redrawn as polygons of evenly spaced points: the same letter, whatever the font's segments.

Letters: ``P`` rows, ``S`` commands per row, ``N`` points.

Fonts draw the same curve with very different segments: a TrueType ``a`` (quadratic
splines, converted exactly to cubics by svgkit) has about 36 segments, the same ``a`` of a
CFF font 21 cubics with other on-curve points. A model reading the commands learns those
habits: trained on the three TrueType packages (DejaVu, Liberation, Noto) it read CFF fonts
(URW, TeX Gyre, Latin Modern) at 13-30 %. :func:`resample` removes the segmentation: each
contour (its rows joined again where a long subpath was split) is sampled densely, then
redrawn as a closed polygon of points evenly spaced along its length, from the same start
point (the canonical order's top-left, when the rows are canonical), in the same direction,
the contours in the same order. ``points`` is the whole glyph's budget, shared among its
contours by length (at least ``MIN_POINTS`` each). The rows follow svgkit's tensor schema
(README "Command tensors"): ``M`` then ``L`` commands, ``Z`` back to the start on the last row
of a contour, continuation rows starting with an ``M`` at the current point.
"""

from __future__ import annotations

import numpy as np
import torch

from svgkit import CMD_END, CMD_L, CMD_M, CMD_Z

from ..icons.geometry import icon_geometry, sample_points

#: The fewest points a contour keeps (a dot or a small counter still has an area).
MIN_POINTS = 4
#: Points sampled per source segment before the even redistribution.
DENSE = 16


def contours(commands: np.ndarray, args: np.ndarray, rows: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """A glyph's rows -> its contours as dense point lists [N, 2] (box units) and whether each is
    closed; pieces of one subpath split over continuation rows are joined again."""
    out: list[tuple[list[np.ndarray], bool]] = []
    for sub in icon_geometry(commands, args, rows):
        pts = sample_points([sub], DENSE)                                     # [n*DENSE, 2]
        if not len(pts):
            continue
        if out and not out[-1][1] and np.abs(out[-1][0][-1][-1] - pts[0]).max() < 1e-4:
            out[-1][0].append(pts)  # a continuation row of the same subpath
            out[-1] = (out[-1][0], sub.closed)
        else:
            out.append(([pts], sub.closed))
    result = []
    for parts, closed in out:
        p = np.concatenate(parts)
        keep = np.ones(len(p), bool)
        keep[1:] = np.abs(np.diff(p, axis=0)).max(-1) > 1e-9                  # drop repeated points
        p = p[keep]
        if not closed and len(p) > 2 and np.abs(p[-1] - p[0]).max() < 1e-4:  # joined back to the start
            p, closed = p[:-1], True
        result.append((p, closed))
    return result


def even_points(p: np.ndarray, n: int, closed: bool) -> np.ndarray:
    """``n`` points [n, 2] evenly spaced along the polyline ``p`` [N, 2] (around it when
    ``closed``), the first at ``p[0]``.

    >>> even_points(np.array([[0., 0], [4, 0], [4, 4], [0, 4]]), 8, True)[:, 0].tolist()
    [0.0, 2.0, 4.0, 4.0, 4.0, 2.0, 0.0, 0.0]
    """
    q = np.concatenate([p, p[:1]]) if closed else p
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])                              # [N+1] arc length
    if s[-1] <= 0:
        return np.repeat(p[:1], n, 0)
    t = np.linspace(0.0, s[-1], n, endpoint=not closed)                       # [n]
    return np.stack([np.interp(t, s, q[:, 0]), np.interp(t, s, q[:, 1])], 1)


def resample(item: dict[str, torch.Tensor], points: int) -> dict[str, torch.Tensor]:
    """A sample's path keys (:mod:`svgnet.drawings`, not modified) -> the same glyph as polygons
    of ``points`` evenly spaced points in all, in rows of the same shape [P, S]. Contours that
    do not fit the P rows are dropped (the last ones), as svgkit drops paths beyond P rows."""
    cmd = item["path_cmd"].numpy()
    P, S = cmd.shape
    found = contours(cmd, item["path_args"].numpy(), item["path_mask"].numpy())
    new_cmd = np.full((P, S), CMD_END, np.int64)
    args = np.zeros((P, S, 4, 2), np.float32)
    amask = np.zeros((P, S, 4), bool)
    if found:
        lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() + 1e-9 for p, _ in found])
        share = np.maximum(MIN_POINTS, np.round(points * lengths / lengths.sum()).astype(int))
        row = 0
        for (p, closed), n in zip(found, share):
            q = even_points(p, int(n), closed)                                # [n, 2]
            ops = [(CMD_M, q[0], q[0])] + [(CMD_L, a, b) for a, b in zip(q[:-1], q[1:])]
            if closed:
                ops.append((CMD_Z, q[-1], q[0]))
            # Rows of S commands; a continuation row starts with an M at the current point.
            chunks, cur = [], ops[:S]
            rest = ops[S:]
            while True:
                chunks.append(cur)
                if not rest:
                    break
                cur, rest = [(CMD_M, cur[-1][2], cur[-1][2])] + rest[:S - 1], rest[S - 1:]
            if row + len(chunks) > P:
                break
            for chunk in chunks:
                for j, (c, start, end) in enumerate(chunk):
                    new_cmd[row, j] = c
                    args[row, j, 3] = end
                    amask[row, j, 3] = True
                    if c != CMD_M:
                        args[row, j, 0] = start
                        amask[row, j, 0] = True
                row += 1
    out = dict(item)
    out["path_cmd"] = torch.from_numpy(new_cmd)
    out["path_args"] = torch.from_numpy(args)
    out["path_arg_mask"] = torch.from_numpy(amask)
    out["path_cmd_mask"] = torch.from_numpy(new_cmd != CMD_END)
    out["path_mask"] = torch.from_numpy((new_cmd != CMD_END).any(1))
    return out


class Resampled(torch.utils.data.Dataset):
    """A dataset whose items' outlines go through :func:`resample` (computed once per item, kept
    when ``keep``: the training set is read every epoch)."""

    def __init__(self, items: torch.utils.data.Dataset, points: int, keep: bool = True):
        self.items, self.points, self.keep = items, points, keep
        self.done: dict[int, dict[str, torch.Tensor]] = {}

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if i in self.done:
            return self.done[i]
        out = resample(self.items[i], self.points)
        if self.keep:
            self.done[i] = out
        return out
