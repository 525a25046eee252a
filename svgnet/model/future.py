"""The future as a path: a few cubic Bézier segments sampled at 10 Hz, or free points.

Letters: ``B`` batch, ``K`` modes, ``H`` predicted steps, ``G`` Bézier segments, ``M`` free
control points per mode, ``C`` = 3 G + 1 Bézier control points of the whole path.

Every coordinate is in the focal frame (origin at the focal agent's last observed position,
+x its heading, metres). ``ModelConfig.future`` says how the decoder's head output becomes
the K futures:

- ``"points"`` (the paper): H x 2 free coordinates per mode.
- ``"bezier"``: each future is one cubic spline of G = ``future_segments`` segments of equal
  duration, a clamped uniform cubic B-spline whose interior knots have multiplicity
  3 - ``continuity`` (2: position, velocity and acceleration are continuous, C2; 1: C1; 0:
  independent Bézier segments that only share their end points). Its first control point is
  the focal agent's current position, the origin, and is fixed; the head gives the M others
  (C2: M = G + 2), in units of ``COORD_SCALE_M``. The future is that curve at the H sample
  times t_h = h x 0.1 s, h = 1..H (the curve spans [0, H x 0.1 s]; the current position is
  t = 0 and is not a predicted step)::

      traj     = basis @ controls      [H, M] @ [B, K, M, 2] -> [B, K, H, 2]
      polygon  = bezier @ controls     [C, M] @ [B, K, M, 2] -> [B, K, C, 2]

  ``basis`` and ``bezier`` are fixed buffers (one matmul each, so the ONNX export is the same
  graph with two more constants). ``polygon`` is the same curve as G cubic Bézier segments
  (points 3g .. 3g + 3 are segment g's; polygon[0] is the origin), which is SVG path data as
  it stands: ``M p0 C p1 p2 p3 C p4 p5 p6 ...`` (``svgnet predict`` writes it).

The piecewise cubic has a third derivative that is constant on each segment, so the jerk of
a C2 future is bounded by construction where free points can zigzag from step to step.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ..config import FUTURES

DEGREE = 3


def knots(segments: int, continuity: int = 2) -> np.ndarray:
    """The clamped uniform knot vector of a cubic spline of ``segments`` unit-length segments
    (parameter u in [0, G]) with C^continuity joints: (4 + 4 + (3 - continuity)(G - 1),) float64.

    >>> knots(2).tolist()
    [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 2.0]
    >>> knots(1, continuity=0).tolist()   # one segment: a plain cubic Bézier
    [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]
    """
    if segments < 1 or continuity not in (0, 1, 2):
        raise ValueError(f"segments={segments}, continuity={continuity}: need segments >= 1, continuity 0..2")
    inner = np.repeat(np.arange(1, segments, dtype=np.float64), DEGREE - continuity)
    return np.concatenate([np.zeros(DEGREE + 1), inner, np.full(DEGREE + 1, float(segments))])


def _span_basis(t: np.ndarray, span: int, u: float) -> np.ndarray:
    """The 4 cubic B-spline basis functions N_{span-3..span}(u) that are nonzero on the knot
    span [t[span], t[span + 1]] (The NURBS Book, algorithm A2.2), u in that closed span."""
    n = np.zeros(DEGREE + 1)
    left, right = np.zeros(DEGREE + 1), np.zeros(DEGREE + 1)
    n[0] = 1.0
    for j in range(1, DEGREE + 1):
        left[j], right[j] = u - t[span + 1 - j], t[span + j] - u
        saved = 0.0
        for r in range(j):
            tmp = n[r] / (right[r + 1] + left[j - r])
            n[r] = saved + right[r + 1] * tmp
            saved = left[j - r] * tmp
        n[j] = saved
    return n


def bernstein(s: np.ndarray) -> np.ndarray:
    """Cubic Bernstein polynomials at s in [0, 1]: (n,) -> (n, 4), rows summing to 1."""
    s = np.asarray(s, dtype=np.float64)[:, None]
    k = np.arange(DEGREE + 1)
    binom = np.array([1.0, 3.0, 3.0, 1.0])
    return binom * s ** k * (1.0 - s) ** (DEGREE - k)


def bezier_matrix(segments: int, continuity: int = 2) -> np.ndarray:
    """Spline control points -> the Bézier points of its G segments: (C, n) float64, C = 3G + 1,
    n = len(knots) - 4. Row 3g + i is point i of segment g (the joints shared).

    Each segment's 4 Bézier points are the exact inverse of the Bernstein matrix applied to
    the spline at s = 0, 1/3, 2/3, 1 of that segment.
    """
    t = knots(segments, continuity)
    n_ctrl = len(t) - DEGREE - 1
    mult = DEGREE - continuity
    thirds = np.arange(DEGREE + 1) / DEGREE
    to_bezier = np.linalg.inv(bernstein(thirds))                            # [4, 4]: curve at thirds -> points
    out = np.zeros((3 * segments + 1, n_ctrl))
    for g in range(segments):
        span = DEGREE + mult * g                                             # t[span] = g < t[span + 1] = g + 1
        values = np.zeros((DEGREE + 1, n_ctrl))                              # [4 thirds, n]
        for a, s in enumerate(thirds):
            values[a, span - DEGREE: span + 1] = _span_basis(t, span, g + s)
        out[3 * g: 3 * g + 4] = to_bezier @ values
    return out


def future_basis(t_pred: int, segments: int, continuity: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``(basis [H, M], bezier [C, M])`` float64 of the module docstring, for H = ``t_pred``
    steps: the free controls (every spline control point but the first, the fixed origin)
    -> the sampled future, and -> the Bézier points.

    Sample h (1..H) lies at u = h G / H: segment g = min(floor(u), G - 1), s = u - g.

    >>> basis, bez = future_basis(30, 3)
    >>> basis.shape, bez.shape
    ((30, 5), (10, 5))
    >>> bool(np.allclose(basis[-1], np.eye(5)[-1]))   # the last control is the end point
    True
    """
    if not 1 <= segments:
        raise ValueError(f"future_segments={segments}, expected >= 1")
    full = bezier_matrix(segments, continuity)                               # [C, n]
    h = np.arange(1, t_pred + 1)
    seg = np.minimum(h * segments // t_pred, segments - 1)                   # [H]
    s = (h * segments - seg * t_pred) / t_pred                               # [H] in (0, 1]
    rows = seg[:, None] * DEGREE + np.arange(DEGREE + 1)                     # [H, 4] Bézier rows used
    sampled = np.einsum("hi,hin->hn", bernstein(s), full[rows])             # [H, n]
    return sampled[:, 1:], full[:, 1:]                                       # column 0: the origin, times 0


class FutureHead(nn.Module):
    """The head's raw output -> the K futures (focal frame, metres).

    ``n_out`` numbers per mode: 2 H (points) or 2 M (bezier). ``forward(out [B, K * n_out])``
    -> ``(traj [B, K, H, 2], polygon [B, K, C, 2] or None)``; ``out`` is in units of ``scale``
    metres (the decoder's COORD_SCALE_M).
    """

    def __init__(self, kind: str, modes: int, t_pred: int, segments: int, scale: float, continuity: int = 2):
        super().__init__()
        if kind not in FUTURES:
            raise ValueError(f"future={kind!r}; choose one of {FUTURES}")
        self.kind, self.modes, self.t_pred, self.scale = kind, modes, t_pred, scale
        if kind == "bezier":
            basis, bez = future_basis(t_pred, segments, continuity)
            # Not persistent: derived from the config, so they are not weights to store or load.
            self.register_buffer("basis", torch.tensor(basis, dtype=torch.float32), persistent=False)   # [H, M]
            self.register_buffer("bezier", torch.tensor(bez, dtype=torch.float32), persistent=False)    # [C, M]
            self.n_controls = basis.shape[1]
        else:
            self.n_controls = t_pred
        self.n_out = 2 * self.n_controls

    def forward(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        B = out.shape[0]
        values = out.reshape(B, self.modes, self.n_controls, 2) * self.scale  # [B, K, M or H, 2] metres
        if self.kind == "points":
            return values, None                                               # [B, K, H, 2]
        traj = torch.matmul(self.basis.to(values.dtype), values)              # [H, M] @ [B, K, M, 2] -> [B, K, H, 2]
        polygon = torch.matmul(self.bezier.to(values.dtype), values)          # [C, M] @ [B, K, M, 2] -> [B, K, C, 2]
        return traj, polygon
