"""Outlines redrawn in evenly spaced cubic segments: the same letter, whatever the font's segments.

Letters: ``P`` rows, ``S`` commands per row, ``N`` points.

Fonts draw the same curve with very different segments: a TrueType ``a`` (quadratic
splines, converted exactly to cubics by svgkit) has about 36 segments, the same ``a`` of a
CFF font 21 cubics with other on-curve points. A model reading the commands learns those
habits: trained on the three TrueType packages (DejaVu, Liberation, Noto) it read CFF fonts
(URW, TeX Gyre, Latin Modern) at 13-30 %. :func:`resample` removes the segmentation: each
contour (its rows joined again where a long subpath was split) is sampled densely, cut into
spans of equal length from the same start point (:func:`top_left_start`), in the same
direction, the contours in the same order, and each span is redrawn as the cubic through its
two ends that fits ``FIT`` points along it best (least squares, the points at evenly spaced
arc length and ``t``). ``segments`` is the whole glyph's budget, shared
among its contours by length (at least ``MIN_SEGMENTS``, at most ``S - 2`` each: a contour stays
in one row, one token). The rows follow svgkit's tensor
schema (README "Command tensors"): ``M``, ``C`` commands and, for a closed contour, ``Z`` back
to the start. Before that, each closed contour can be low-passed along its arc length
(:func:`smooth_contour`): serifs and terminals are details a few units wide that one font has
and another lacks.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch

from svgkit import CMD_C, CMD_END, CMD_M, CMD_Z, worker_pool

from ..icons.geometry import icon_geometry, sample_points
from .stored import ResampleStore, item_key

#: The fewest segments a contour keeps (a dot or a small counter still has an area).
MIN_SEGMENTS = 3
#: Points inside each span that its cubic is fitted to.
FIT = 8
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


def _arc(p: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """The polyline (closed back to its start when ``closed``) and its arc length at each point."""
    q = np.concatenate([p, p[:1]]) if closed else p
    return q, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])


def _at(q: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points [..., 2] at arc lengths ``t`` [...] along the polyline ``q`` (lengths ``s``)."""
    return np.stack([np.interp(t, s, q[:, 0]), np.interp(t, s, q[:, 1])], -1)


_T = np.arange(1, FIT + 1) / (FIT + 1)                                        # [FIT] inside a span
_B = np.stack([(1 - _T) ** 3, 3 * (1 - _T) ** 2 * _T, 3 * (1 - _T) * _T ** 2, _T ** 3], 1)  # [FIT, 4]
_SOLVE = np.linalg.inv(_B[:, 1:3].T @ _B[:, 1:3]) @ _B[:, 1:3].T             # [2, FIT] least squares


def fit_cubics(p: np.ndarray, n: int, closed: bool) -> np.ndarray:
    """The polyline ``p`` [N, 2] as ``n`` cubics [n, 4, 2] (start, control 1, control 2, end) over
    spans of equal length from ``p[0]`` (around back to it when ``closed``).

    >>> c = fit_cubics(np.array([[0., 0], [9, 0]]), 3, closed=False)
    >>> c[:, [0, 3], 0].tolist(), np.allclose(c[:, 1:3, 1], 0)
    ([[0.0, 3.0], [3.0, 6.0], [6.0, 9.0]], True)
    """
    return _fit(*_arc(p, closed), n)


def _fit(q: np.ndarray, s: np.ndarray, n: int) -> np.ndarray:
    """:func:`fit_cubics` on the polyline ``q`` and its arc lengths ``s`` (:func:`_arc`)."""
    bounds = np.linspace(0.0, s[-1], n + 1)                                   # [n+1]
    ends = _at(q, s, bounds)                                                  # [n+1, 2]
    inside = _at(q, s, bounds[:-1, None] + _T[None] * np.diff(bounds)[:, None])  # [n, FIT, 2]
    r = inside - _B[None, :, :1] * ends[:-1, None] - _B[None, :, 3:] * ends[1:, None]  # [n, FIT, 2]
    ctrl = np.einsum("kf,nfd->nkd", _SOLVE, r)                                # [n, 2, 2]
    return np.concatenate([ends[:-1, None], ctrl, ends[1:, None]], 1)         # [n, 4, 2]


#: Where a resampled closed contour starts (:func:`resample`).
STARTS = ("top-left", "first")
#: The classifier's default low-pass of each contour, in box units (``Resampling.smooth``).
SMOOTH = 5.0
#: The classifier's default spread of that smoothing over training reads (``Resampled.jitter``)...
SMOOTH_JITTER = 0.4
#: ... with fewer training families than this; from this many on, none. Measured (README, issue
#: 12): +0.4 and +1.3 points on unseen fonts with 11 training families, -0.6 and -1.1 with 374
#: (equal per epoch there, but the four extra levels cost epochs); between them, not measured.
JITTER_FAMILIES = 100


def default_jitter(train_families: int) -> float:
    """The smoothing jitter a classifier trains with when none is given: ``SMOOTH_JITTER`` for a
    few training families, which must stand for many, 0 for hundreds, which vary the detail of
    their strokes themselves."""
    return SMOOTH_JITTER if train_families < JITTER_FAMILIES else 0.0


@dataclass(frozen=True)
class Resampling:
    """How :func:`resample` redraws a glyph: ``segments`` cubics in all, each closed contour
    low-passed by a Gaussian of ``smooth`` box units (0: not at all) and started at ``start``
    (``STARTS``). A classifier stores these as ``resample``, ``resample_smooth`` and
    ``resample_start`` in its checkpoint; :meth:`stored` reads them back."""

    segments: int
    start: str
    smooth: float

    def __post_init__(self):
        if self.start not in STARTS:
            raise ValueError(f"start={self.start!r}; choose one of {', '.join(STARTS)}")
        if not self.smooth >= 0:
            raise ValueError(f"smooth={self.smooth!r}: a width in box units, 0 or more")

    @classmethod
    def stored(cls, extra: dict) -> Resampling | None:
        """A checkpoint's rule (its ``extra``); None when it read the outlines' own commands.
        Runs from before an option read the rule of their time: the first vertex, no smoothing."""
        if not extra.get("resample"):
            return None
        return cls(int(extra["resample"]), extra.get("resample_start", "first"),
                   float(extra.get("resample_smooth", 0.0)))


def smooth_contour(p: np.ndarray, sigma: float, step: float = 0.25) -> np.ndarray:
    """The closed polyline ``p`` [N, 2] (box units) sampled every ``step`` units of its length
    and convolved, around the loop, with a Gaussian of standard deviation ``sigma`` units.

    Why: a serif, a terminal or an ink trap is a few units wide (an em is 80 in the "em"
    frame) and one font has it where another does not; left in, it takes cubics from the
    budget and moves every later cubic along the contour. Strokes and bowls are far wider and
    stay. Measured (README, issue 12): +3 points on unseen families at ``sigma`` 5, most of it
    on serif faces. A contour shrinks a little where it curves (a dot of radius r by about
    sigma^2 / (2 r)).
    """
    return _smoothed(_spectrum(p, step), sigma)


def _spectrum(p: np.ndarray, step: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """The closed polyline ``p`` sampled every ``step`` units, as its Fourier transform [n, 2] and
    the frequency of each row [n] (cycles per unit): what every smoothing of it shares."""
    q, s = _arc(p, closed=True)
    n = max(16, int(np.ceil(s[-1] / step)))
    u = _at(q, s, np.arange(n) * (s[-1] / n))                                 # [n, 2] evenly spaced
    return np.fft.fft(u, axis=0), np.fft.fftfreq(n, d=s[-1] / n)


def _smoothed(spectrum: tuple[np.ndarray, np.ndarray], sigma: float) -> np.ndarray:
    """The polyline of :func:`_spectrum` convolved with a Gaussian of ``sigma`` units."""
    f, freq = spectrum
    gain = np.exp(-2.0 * (np.pi * sigma * freq) ** 2)                         # the Gaussian's transform
    return np.real(np.fft.ifft(f * gain[:, None], axis=0))


def top_left_start(p: np.ndarray, tol: float = 0.5) -> np.ndarray:
    """The closed polyline ``p`` [N, 2] (densely sampled) restarted at its top-left point: the
    leftmost point of it within ``tol`` box units of its top (SVG y-down), a vertex or where
    an edge crosses ``top + tol`` (then inserted).

    Why not the canonical order's start (the top-left *vertex*): fonts put their vertices in
    different places (one has an on-curve point at the top of an ``O``, another not), so the
    first vertex, and with it every cubic's index along the contour, moves from font to font;
    this point does not (nor does it depend on the dense sampling: the crossing is
    interpolated). Measured (README, issue 12): +2.3 points on unseen font families.
    """
    level = p[:, 1].min() + tol
    near = np.flatnonzero(p[:, 1] <= level)                                   # vertices in the band
    b = np.concatenate([p[1:], p[:1]])                                        # edges p[i] -> b[i]
    cross = np.flatnonzero((p[:, 1] - level) * (b[:, 1] - level) < 0)         # edges crossing its edge
    t = (level - p[cross, 1]) / (b[cross, 1] - p[cross, 1])
    points = np.concatenate([p[near], p[cross] + t[:, None] * (b[cross] - p[cross])])
    k = int(np.lexsort((points[:, 1], points[:, 0]))[0])                      # leftmost, then topmost
    if k < len(near):  # a vertex
        j = int(near[k])
        return np.concatenate([p[j:], p[:j]])
    i = int(cross[k - len(near)])
    return np.concatenate([points[k:k + 1], p[i + 1:], p[:i + 1]])


def ink_sides(found: list[tuple[np.ndarray, bool]]) -> np.ndarray:
    """For each contour of :func:`contours`: +1 where its inside is ink (an outer contour), -1
    where it is a hole (inside an odd number of the other closed contours: the canonical order
    turns every contour clockwise, so the direction no longer tells), 0 for an open contour."""
    closed = [k for k, (p, c) in enumerate(found) if c and len(p) > 2]
    sides = np.zeros(len(found))
    for k in closed:
        probe = found[k][0][:: max(1, len(found[k][0]) // 16)]                 # [<=32, 2]
        # Inside another contour when most of its points are: one point can sit on a shared edge.
        depth = sum(_inside(probe, found[j][0]).mean() > 0.5 for j in closed if j != k)
        sides[k] = -1.0 if depth % 2 else 1.0
    return sides


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Whether each of ``points`` [n, 2] lies inside the closed polyline ``poly`` [m, 2] (even-odd)."""
    a, b = poly, np.roll(poly, -1, axis=0)                                    # edges a[i] -> b[i]
    y = points[:, 1:2]                                                        # [n, 1]
    crosses = (a[:, 1] > y) != (b[:, 1] > y)                                  # [n, m]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])  # [n, m] where it crosses
    return (crosses & (points[:, :1] < x)).sum(1) % 2 == 1


def offset_contour(p: np.ndarray, delta: float) -> np.ndarray:
    """The closed polyline ``p`` [N, 2] (densely sampled, box units) with each point moved
    ``delta`` units along the outward normal there: ``delta > 0`` grows the region it encloses.

    Why: fonts draw one letter at many weights (a regular stem is about 7 units of an 80-unit
    em, a bold one 11), and a stroke's weight is not the letter. An outer contour moved out and a
    hole moved in make the strokes bolder by ``2 delta``. Meant for offsets well below the
    radius of the contour's tightest curve (the smoothing keeps that above a few units): beyond
    it an inner corner folds over itself.
    """
    t = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)                       # [N, 2] tangents
    t = t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    q = np.roll(p, -1, axis=0)
    area = 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    # The inside is to the left of the travel direction, (-ty, tx), when the shoelace area is positive.
    outward = np.stack([t[:, 1], -t[:, 0]], 1) * (1.0 if area >= 0 else -1.0)
    return p + delta * outward


def resample(item: dict[str, torch.Tensor], segments: int, start: str = "top-left",
             smooth: float = 0.0, weight: float = 0.0) -> dict[str, torch.Tensor]:
    """A sample's path keys (:mod:`svgnet.drawings`, not modified) -> the same glyph in about
    ``segments`` evenly spaced cubics, one row per contour, in the same shape [P, S]. Contours
    beyond P rows are dropped (the last ones), as svgkit drops paths beyond P rows.

    start : where each closed contour's first cubic begins (``STARTS``): "top-left"
        (:func:`top_left_start`, the default) or "first" (its first point as given: the
        canonical order's start, a vertex of the font; classifiers trained before the option).
    smooth : each closed contour first through :func:`smooth_contour` with this ``sigma`` (box
        units); 0: as drawn.
    weight : then each closed contour through :func:`offset_contour`, outward for an outer
        contour and inward for a hole (:func:`ink_sides`) by this many box units: the strokes
        ``2 weight`` bolder (lighter when negative); 0: as drawn.
    """
    return resample_levels(item, segments, start, (smooth,), (weight,))[0]


def resample_levels(item: dict[str, torch.Tensor], segments: int, start: str = "top-left",
                    smooths: Sequence[float] = (0.0,),
                    weights: Sequence[float] = (0.0,)) -> list[dict[str, torch.Tensor]]:
    """:func:`resample` at each smoothing of ``smooths`` and, for each, each weight offset of
    ``weights`` (``len(smooths) * len(weights)`` items, smoothing-major), the same as one call
    per level (to the bit) but sharing the contours and each contour's spectrum: the training
    set's levels (:class:`Resampled`) at about half the cost of one call each."""
    for smooth in smooths:
        Resampling(segments, start, smooth)  # checks the rule
    cmd = item["path_cmd"].numpy()
    found = contours(cmd, item["path_args"].numpy(), item["path_mask"].numpy())
    spectra = [_spectrum(p) if closed and len(p) > 2 else None for p, closed in found]
    sides = ink_sides(found) if any(weights) else np.zeros(len(found))
    out = []
    for smooth in smooths:
        smoothed = [(_smoothed(f, smooth), c) if smooth > 0 and f is not None else (p, c)
                    for (p, c), f in zip(found, spectra)]
        for weight in weights:
            level = [(offset_contour(p, weight * side), c) if weight and side else (p, c)
                     for (p, c), side in zip(smoothed, sides)]
            if start == "top-left":
                level = [(top_left_start(p), c) if c else (p, c) for p, c in level]
            out.append(_redrawn(item, cmd.shape, level, segments))
    return out


def _redrawn(item: dict[str, torch.Tensor], shape: tuple[int, int], found: list[tuple[np.ndarray, bool]],
             segments: int) -> dict[str, torch.Tensor]:
    """``item`` with its path keys replaced by the contours ``found`` in cubics, one row each."""
    P, S = shape
    new_cmd = np.full((P, S), CMD_END, np.int64)
    args = np.zeros((P, S, 4, 2), np.float32)
    amask = np.zeros((P, S, 4), bool)
    if found:
        arcs = [_arc(p, closed) for p, closed in found]
        lengths = np.array([s[-1] + 1e-9 for _, s in arcs])
        share = np.maximum(MIN_SEGMENTS, np.round(segments * lengths / lengths.sum()).astype(int))
        # One row per contour (M, the cubics, Z): a contour is one token of the path encoder.
        # Measured: contours spread over continuation rows learn far slower (32 segments:
        # cross-entropy 3.46 after 4 epochs against 2.88 for 12).
        share = np.minimum(share, S - 2)
        for row, ((q, s), (_, closed), n) in enumerate(zip(arcs[:P], found, share)):
            cubics = _fit(q, s, int(n))                                       # [n, 4, 2]
            first = cubics[0, 0]
            new_cmd[row, 0], args[row, 0, 3], amask[row, 0, 3] = CMD_M, first, True
            new_cmd[row, 1:n + 1], args[row, 1:n + 1], amask[row, 1:n + 1] = CMD_C, cubics, True
            if closed:
                new_cmd[row, n + 1], amask[row, n + 1, [0, 3]] = CMD_Z, True
                args[row, n + 1, 0], args[row, n + 1, 3] = cubics[-1, 3], first
    out = dict(item)
    out["path_cmd"] = torch.from_numpy(new_cmd)
    out["path_args"] = torch.from_numpy(args)
    out["path_arg_mask"] = torch.from_numpy(amask)
    out["path_cmd_mask"] = torch.from_numpy(new_cmd != CMD_END)
    out["path_mask"] = torch.from_numpy((new_cmd != CMD_END).any(1))
    return out


class Resampled(torch.utils.data.Dataset):
    """A dataset whose items' outlines go through :func:`resample` by ``rule``, computed once per
    item (every smoothing level at its first read) and kept when ``keep`` (the training set is
    read every epoch).

    jitter : for training, each read draws the smoothing at random from ``LEVELS`` times
        ``rule.smooth`` spread by this fraction (0.4: 3, 4, 5, 6 or 7 box units around 5), each
        level computed once per item; 0: always ``rule.smooth``. Why: fonts differ in how much
        detail a stroke has, and a model that saw only one smoothing learns its particular
        rounding of corners (measured, README issue 12: ``5`` and ``S``, the pair it confused
        most, read 0 to 24 points better on three seeds).
    weight : for training, each read also draws a weight offset (:func:`offset_contour`) from
        ``LEVELS`` times this many box units (1.5: strokes -3 to +3 units bolder), every pair
        of smoothing and weight a level of its own; 0: as drawn. Why: a font family's regular
        face may be light or heavy, and the stroke's weight is not the letter.
    padded : a kept item's path keys padded back to the drawing's rows; False: as kept, only
        the rows in use (:class:`svgnet.glyphs.data.Collate` pads a whole batch at once).
    store : a tensor cache's folder: every item's levels are also kept on disk beside it
        (:class:`svgnet.glyphs.stored.ResampleStore`) and found there by the next dataset of the
        same rule, in this run or a later one; None: in memory only. log : the store's problems.
    """

    def __init__(self, items: torch.utils.data.Dataset, rule: Resampling, keep: bool = True, jitter: float = 0.0,
                 weight: float = 0.0, padded: bool = True, store: str | os.PathLike | None = None,
                 log: Callable[[str], None] = print):
        if not 0 <= jitter < 1:
            raise ValueError(f"jitter={jitter!r}: a fraction of the smoothing, in [0, 1)")
        if not 0 <= weight <= MAX_WEIGHT:
            raise ValueError(f"weight={weight!r}: an offset in box units, in [0, {MAX_WEIGHT}]")
        self.items, self.rule, self.keep, self.padded = items, rule, keep, padded
        self.smooths = (rule.smooth * (1 + jitter * LEVELS)).tolist() if jitter and rule.smooth else [rule.smooth]
        self.weights = (weight * LEVELS).tolist() if weight else [0.0]
        self.done: dict[tuple[int, int], tuple[int, dict[str, torch.Tensor]]] = {}
        self.store = (None if store is None else
                      ResampleStore.beside(store, rule.segments, rule.start, self.smooths, self.weights, log))
        self._read: set[int] = set()  # items whose levels were found or made, to flush the store after the last

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        n = len(self.smooths) * len(self.weights)
        k = int(torch.randint(n, ())) if n > 1 else 0
        if (i, k) in self.done:
            return self._kept(i, k)
        r = self.rule
        if not self.keep and self.store is None:
            w = len(self.weights)
            return resample(self.items[i], r.segments, r.start, self.smooths[k // w], self.weights[k % w])
        levels = self._levels(self.items[i])
        if self.keep:
            for j, packed in enumerate(levels):
                self.done[(i, j)] = packed
        self._read.add(i)
        if self.store is not None and len(self._read) == len(self):
            self.store.flush()
        P, kept = levels[k]
        return _unpack(P, kept) if self.padded else dict(kept)

    def fill(self, workers: int) -> int:
        """Resample every item the store lacks in ``workers`` processes, into the store, so the
        first epoch reads them instead of resampling on its one thread; how many were resampled
        (0 without a store or with one worker: the epoch resamples them as it reads them). The
        store's tensors are the same to the bit whichever process made them."""
        if self.store is None or workers < 2 or len(self) < 2 * FILL_CHUNK or not self.store.probe():
            return 0
        r = self.rule
        n = 0
        # The workers read the items themselves (the frame's map costs as much as a tenth of a
        # resampling) and skip what the store held when they started; this process only keeps
        # what they send back, so it never becomes what the pool waits for.
        try:
            with worker_pool(workers, _fill_start, (self.items, self.store.index, r.segments, r.start,
                                                    self.smooths, self.weights)) as pool:
                for done in pool.imap(_fill_one, range(len(self)), chunksize=FILL_CHUNK):
                    if done is None:
                        continue
                    key, levels = done
                    self.store.add(key, [{"path_cmd": torch.from_numpy(c.astype(np.int64)),
                                          "path_args": torch.from_numpy(a)} for c, a in levels])
                    n += 1
                    if not self.store.writable:  # said so once: the epoch resamples the rest as it reads them
                        raise _Unwritable
        except _Unwritable:
            # Left by an exception, worker_pool stops the workers itself, killing one that does
            # not leave in its grace period; a bare Pool.terminate() here once waited forever on
            # a worker that never left.
            pass
        self.store.flush()
        return n

    def _levels(self, item: dict[str, torch.Tensor]) -> list[tuple[int, dict[str, torch.Tensor]]]:
        """Every level of ``item`` as :func:`_pack` keeps it: from the store when it holds them,
        else resampled (and queued for the store)."""
        key = item_key(item) if self.store is not None else None
        stored = self.store.get(key) if key is not None else None
        if stored is not None:
            rest = {k: v for k, v in item.items() if k not in _ROWS}
            return [(len(item["path_mask"]), {**rest, **rows}) for rows in stored]
        r = self.rule
        levels = _packed_levels(item, r.segments, r.start, self.smooths, self.weights)
        if key is not None:
            self.store.add(key, [kept for _, kept in levels])
        return levels

    def _kept(self, i: int, k: int) -> dict[str, torch.Tensor]:
        P, kept = self.done[(i, k)]
        return _unpack(P, kept) if self.padded else dict(kept)


#: Resampled.fill's items per task.
FILL_CHUNK = 32
_FILL: dict = {}


class _Unwritable(Exception):
    """Resampled.fill's way out of its worker pool once the store can no longer be written."""


def _fill_start(items, known, segments: int, start: str, smooths: list[float], weights: list[float]) -> None:
    torch.set_num_threads(1)  # as a DataLoader worker: the processes are the parallelism
    _FILL.update(items=items, known=known, segments=segments, start=start, smooths=smooths, weights=weights)


def _fill_one(i: int) -> tuple[bytes, list[tuple[np.ndarray, np.ndarray]]] | None:
    """Item i's key and levels in a worker, only the rows in use: (commands uint8, arguments)
    each; None when the store held it already."""
    f = _FILL
    item = f["items"][i]
    key = item_key(item)
    if key in f["known"]:
        return None
    return key, [(kept["path_cmd"].numpy().astype(np.uint8), kept["path_args"].numpy())
                 for _, kept in _packed_levels(item, f["segments"], f["start"], f["smooths"], f["weights"])]


def _packed_levels(item: dict[str, torch.Tensor], segments: int, start: str, smooths: list[float],
                   weights: list[float]) -> list[tuple[int, dict[str, torch.Tensor]]]:
    """Every level of ``item``, resampled and cut by :func:`_pack`. All at once: they share the
    contours and spectra, so five cost about what three computed one by one would."""
    return [_pack(out) for out in resample_levels(item, segments, start, smooths, weights)]


#: Resampled's smoothing levels for training, as offsets in units of its ``jitter``, and its
#: weight offsets in units of its ``weight``.
LEVELS = np.linspace(-1.0, 1.0, 5)
#: The largest weight offset (box units): a regular stem is about 7 units wide.
MAX_WEIGHT = 3.0
#: The path keys :func:`resample` redraws; their rows after the contours are padding.
_ROWS = ("path_cmd", "path_args", "path_arg_mask", "path_cmd_mask", "path_mask")


def _pack(out: dict[str, torch.Tensor]) -> tuple[int, dict[str, torch.Tensor]]:
    """``out`` with the redrawn keys cut to the rows in use (a glyph has 1-5 of 32): what a kept
    item costs in memory, five smoothing levels per glyph included."""
    P = len(out["path_mask"])
    n = int(out["path_mask"].nonzero().max()) + 1 if out["path_mask"].any() else 0
    return P, {k: (v[:n].clone() if k in _ROWS else v) for k, v in out.items()}


def _unpack(P: int, kept: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The item :func:`_pack` kept, its rows padded back to ``P`` as :func:`resample` pads them."""
    return {**kept, **{k: pad_rows([kept[k]], P, k)[0] for k in _ROWS}}


def pad_rows(rows: list[torch.Tensor], n: int, key: str) -> torch.Tensor:
    """The path key ``key``'s tensors ``rows`` (each [r_b, ...], r_b <= n: items as :func:`_pack`
    keeps them) as one [B, n, ...], the rows after each padded as :func:`resample` pads them
    (``CMD_END`` commands, zeros elsewhere), in one scatter for the whole batch."""
    counts = torch.tensor([len(r) for r in rows])                            # [B]
    fill = CMD_END if key == "path_cmd" else 0
    out = torch.full((len(rows) * n, *rows[0].shape[1:]), fill, dtype=rows[0].dtype)
    starts = torch.arange(len(rows)) * n                                     # [B]
    within = torch.arange(int(counts.sum())) - torch.repeat_interleave(torch.cumsum(counts, 0) - counts, counts)
    out[torch.repeat_interleave(starts, counts) + within] = torch.cat(rows)
    return out.view(len(rows), n, *rows[0].shape[1:])
