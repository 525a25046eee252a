"""A scene's tracks on a window of its frames: the focal agent's history and future and the
nearest other agents, as fixed grids in one frame.

The model's sample is built from these (svgnet's scene reader); they are scene-format
work, the frame index of :data:`Scene.frame_timestamps`, so they live here. Two
implementations with one contract: :func:`_reference` (numpy, the definition) and the
compiled core's ``track_windows`` (``svgkit/_tracks.c``), which gives the same bits
(``tests/test_track_windows.py``). Tracks are aligned on the frame index, not on time: a
point belongs to the frame whose timestamp is nearest, when it is within ``tolerance_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import accel
from ..transform import Affine
from .scene import TrackTable

#: A track point matches a frame when their timestamps differ by at most this (seconds;
#: frames are ~0.1 s apart).
FRAME_TOLERANCE_S = 5e-3


@dataclass
class Windows:
    """The grids of :func:`track_windows`; coordinates in the frame ``to_frame`` maps to.

    hist : [T, 2] float32, frames ``start .. start + T - 1``; hist_mask : [T] bool.
    future : [H, 2] float32, frames ``observed .. observed + H - 1``; future_mask : [H] bool.
    agents : [N, T, 2] float32 on the history's frames; agents_mask : [N, T] bool.
    agents_track : the track index (into ``TrackTable.ids``) of each filled agent row,
        nearest first (at most N).
    n_obs : the focal track's points on observed frames ``max(start, 0) .. observed - 1``.
    Unfilled slots are 0 / False; when a track has two points on one frame the later wins.
    """

    hist: np.ndarray
    hist_mask: np.ndarray
    future: np.ndarray
    future_mask: np.ndarray
    agents: np.ndarray
    agents_mask: np.ndarray
    agents_track: list[int]
    n_obs: int


def track_windows(table: TrackTable, frames: np.ndarray, to_frame: Affine, focal: int, observed: int,
                  T: int, H: int, N: int, tolerance_s: float = FRAME_TOLERANCE_S) -> Windows:
    """The focal track's last T observed frames and next H frames, and the N other tracks
    nearest to the origin, on those T frames.

    ``table`` : every track point (city frame, metres; seconds). ``frames`` : the scene's
    frame timestamps (sorted, seconds). ``to_frame`` : city frame -> the output frame
    (e.g. the focal frame). ``focal`` : the focal track's index in the table.
    ``observed`` : the number of observed frames; the history is frames ``observed - T ..
    observed - 1`` (``start`` may be negative: those slots stay empty).

    The other agents are the tracks seen in the history window, ordered by the distance to
    the origin of their last point in it (float32, as stored; a stable order, so ties keep
    the table's order).
    """
    fast = getattr(accel.core, "track_windows", None)
    if fast is not None and len(frames) and len(table.track):
        return _compiled(fast, table, frames, to_frame, focal, observed, T, H, N, tolerance_s)
    return _reference(table, frames, to_frame, focal, observed, T, H, N, tolerance_s)


def _compiled(fast, table, frames, to_frame, focal, observed, T, H, N, tolerance_s) -> Windows:
    hist, hist_mask = np.zeros((T, 2), np.float32), np.zeros(T, bool)
    fut, fut_mask = np.zeros((H, 2), np.float32), np.zeros(H, bool)
    agents, agents_mask = np.zeros((N, T, 2), np.float32), np.zeros((N, T), bool)
    chosen = np.zeros(N, np.int64)
    track = np.ascontiguousarray(table.track, dtype=np.int64)
    ts = np.ascontiguousarray(table.timestamps, dtype=np.float64)
    xy = np.ascontiguousarray(table.xy, dtype=np.float64)
    n_obs, n_chosen = fast(track, ts, xy, np.ascontiguousarray(frames, dtype=np.float64), tuple(to_frame),
                           len(table.ids), focal, observed, T, H, N, float(tolerance_s),
                           hist, hist_mask, fut, fut_mask, agents, agents_mask, chosen)
    return Windows(hist, hist_mask, fut, fut_mask, agents, agents_mask, chosen[:n_chosen].tolist(), n_obs)


def frame_index(ts: np.ndarray, frames: np.ndarray, tolerance_s: float = FRAME_TOLERANCE_S) -> np.ndarray:
    """Each timestamp's frame index in ``frames`` (sorted seconds): the nearest frame (the
    earlier on a tie) when within ``tolerance_s``, else -1."""
    if len(frames) == 0:
        return np.full(len(ts), -1, dtype=np.int64)
    i = np.searchsorted(frames, ts)  # in 0 .. len(frames): the clips are one bound each
    lo, hi = np.maximum(i - 1, 0), np.minimum(i, len(frames) - 1)
    i = np.where(np.abs(frames[lo] - ts) <= np.abs(frames[hi] - ts), lo, hi)
    return np.where(np.abs(frames[i] - ts) <= tolerance_s, i, -1)


def _place(xy: np.ndarray, idx: np.ndarray, start: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """Points on frames ``idx`` -> ([length, 2] on frames start..start+length-1, mask)."""
    out = np.zeros((length, 2), dtype=np.float32)
    mask = np.zeros(length, dtype=bool)
    k = idx - start
    keep = (idx >= 0) & (k >= 0) & (k < length)
    out[k[keep]] = xy[keep]
    mask[k[keep]] = True
    return out, mask


def _reference(table: TrackTable, frames: np.ndarray, to_frame: Affine, focal: int, observed: int,
               T: int, H: int, N: int, tolerance_s: float) -> Windows:
    start = observed - T
    idx = frame_index(table.timestamps, frames, tolerance_s)
    xy = to_frame.apply(table.xy) if len(table.xy) else table.xy
    is_focal = table.track == focal
    f_idx, f_xy = idx[is_focal], xy[is_focal]
    n_obs = int(((f_idx >= max(start, 0)) & (f_idx < observed)).sum())
    hist, hist_mask = _place(f_xy, f_idx, start, T)
    fut, fut_mask = _place(f_xy, f_idx, observed, H)

    # Every other track's points placed at once ([tracks, T] grids).
    counts = np.bincount(table.track, minlength=len(table.ids))
    others = [k for k in range(len(table.ids)) if k != focal and counts[k]]
    agents = np.zeros((N, T, 2), dtype=np.float32)
    agents_mask = np.zeros((N, T), dtype=bool)
    chosen: list[int] = []
    if others:
        other_row = np.full(len(table.ids), -1, dtype=np.int64)
        other_row[others] = np.arange(len(others))
        row = other_row[table.track]
        k = idx - start
        keep = (row >= 0) & (idx >= 0) & (k >= 0) & (k < T)
        grid = np.zeros((len(others), T, 2), dtype=np.float32)
        seen = np.zeros((len(others), T), dtype=bool)
        grid[row[keep], k[keep]] = xy[keep]
        seen[row[keep], k[keep]] = True
        cand = np.nonzero(seen.any(axis=1))[0]
        last = grid[cand, T - 1 - np.argmax(seen[cand, ::-1], axis=1)]
        dist = np.hypot(last[:, 0], last[:, 1])
        chosen = cand[np.argsort(dist, kind="stable")][:N].tolist()
        agents[: len(chosen)], agents_mask[: len(chosen)] = grid[chosen], seen[chosen]
    return Windows(hist, hist_mask, fut, fut_mask, agents, agents_mask, [others[i] for i in chosen], n_obs)
