"""svgkit.scenes.track_windows: the compiled core (svgkit/_tracks.c) gives the numpy
reference's grids bit for bit, on real scenes and on random track tables with the awkward
cases (points between frames, two points on one frame, a window starting before frame 0,
tied distances, more candidates than agent slots); and the reference does what it says."""

from __future__ import annotations

import numpy as np
import pytest

import svgkit
from svgkit import accel, scenes
from svgkit.scenes import windows

FIELDS = ("hist", "hist_mask", "future", "future_mask", "agents", "agents_mask")
FLIP = svgkit.Affine(1.0, 0.0, 0.0, -1.0, 0.0, 0.0)


def _same(a: windows.Windows, b: windows.Windows) -> None:
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k
    assert a.agents_track == b.agents_track and a.n_obs == b.n_obs


def _both(*args):
    with accel.reference():
        ref = windows.track_windows(*args)
    return windows.track_windows(*args), ref


needs_core = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")


@needs_core
def test_real_scenes(converted_av1):
    for p in converted_av1:
        d = svgkit.flatten(p, numeric=scenes.TRACK_NUMBERS)
        sc = scenes.from_drawing(d, future=True, maps=False, tracks=False)
        table = scenes.track_table(d, True)
        focal = table.roles.index("focal")
        for T, H, N in ((20, 30, 16), (20, 30, 3), (50, 10, 64), (1, 1, 1)):
            _same(*_both(table, sc.frame_timestamps, FLIP @ sc.city_to_svg, focal, sc.observed_frames, T, H, N))


def _random_table(rng: np.random.Generator, n_tracks: int, n_frames: int):
    frames = np.round(np.arange(n_frames) * 0.1 + rng.uniform(0, 100), 6)
    track, ts, xy = [], [], []
    for k in range(n_tracks):
        m = int(rng.integers(0, 2 * n_frames))
        f = rng.integers(-3, n_frames + 3, m)
        t = 0.1 * f + frames[0] + rng.choice([0.0, 0.0, 0.004, -0.0049, 0.006, 0.05], m)
        p = rng.choice([rng.normal(0, 30, (m, 2)), np.round(rng.normal(0, 3, (m, 2)))])  # rounded: tied distances
        track += [k] * m
        ts.append(t)
        xy.append(p)
    table = scenes.TrackTable([f"t{k}" for k in range(n_tracks)], ["other"] * n_tracks, np.array(track, np.int64),
                              np.concatenate(ts), np.concatenate(xy).reshape(-1, 2))
    return table, frames


@needs_core
def test_random_tables():
    rng = np.random.default_rng(0)
    for case in range(400):
        n_tracks, n_frames = int(rng.integers(1, 12)), int(rng.integers(1, 30))
        table, frames = _random_table(rng, n_tracks, n_frames)
        a = svgkit.Affine(*rng.normal(0, 1, 6)) if case % 2 else svgkit.Affine.translate(-3.0, 2.0)
        focal = int(rng.integers(0, n_tracks))
        observed = int(rng.integers(0, n_frames + 1))
        T, H, N = int(rng.integers(1, 25)), int(rng.integers(0, 12)), int(rng.integers(0, 8))
        _same(*_both(table, frames, a, focal, observed, T, H, N))


def test_the_reference_on_a_small_case():
    frames = np.array([0.0, 0.1, 0.2, 0.3])
    # focal (0): frames 0..3, a second point on frame 2 (wins) and one off every frame;
    # agent 1 seen at frame 1 only, agent 2 nearer but only in the future, agent 3 at frame 0.
    table = scenes.TrackTable(["f", "a", "b", "c"], ["focal", "other", "other", "other"],
                              np.array([0, 0, 0, 0, 0, 0, 1, 2, 3]),
                              np.array([0.0, 0.1, 0.2, 0.2004, 0.3, 0.25, 0.1, 0.3, 0.0]),
                              np.array([[0, 0], [1, 0], [2, 0], [9, 9], [3, 0], [7, 7], [5, 0], [0.5, 0], [4, 0]], float))
    with accel.reference():
        w = windows.track_windows(table, frames, svgkit.Affine(), 0, 2, 2, 2, 5)
    assert w.hist.tolist() == [[0, 0], [1, 0]] and w.hist_mask.tolist() == [True, True]
    assert w.future.tolist() == [[9, 9], [3, 0]] and w.future_mask.tolist() == [True, True]
    assert w.n_obs == 2
    assert w.agents_track == [3, 1]  # b is not seen in the window; c (4 m) before a (5 m)
    assert w.agents_mask[:2].tolist() == [[True, False], [False, True]]
    assert w.agents[2:].any() == False  # noqa: E712


@needs_core
def test_bad_arrays_are_refused():
    table = scenes.TrackTable(["f"], ["focal"], np.array([3]), np.array([0.0]), np.array([[0.0, 0.0]]))
    with pytest.raises(ValueError):
        windows.track_windows(table, np.array([0.0]), svgkit.Affine(), 0, 1, 1, 1, 1)
