"""svgkit's path geometry against svgpathtools, an independent path-data implementation.

For each case the ``d`` is parsed by svgkit (through :func:`svgkit.load`) and by
``svgpathtools.parse_path`` (or, where svgpathtools' tokenizer cannot read a compact
form, the same path spelled out with plain separators). The two are compared as
geometry, not parameterization:

- segment by segment, in order: a svgpathtools Line is one svgkit LINE, a Quadratic or
  Cubic one svgkit CUBIC (the same control points, elevated for quadratics), an Arc is
  ``ceil(sweep / 90 degrees)`` svgkit cubics; svgkit's closed flag is an implied closing
  line, which svgpathtools makes explicit when the end differs from the start;
- end points agree to 1e-9 of the drawing size;
- the symmetric Hausdorff distance of each pair (dense samples, each refined to the
  true closest point on the other curve) is at most 1e-6 of the size, plus
  ``ARC_MAX_RELATIVE_ERROR`` times the (scaled-up) radius for arcs.

The subpath structure (count, closed flags) is written by hand per case, since
svgpathtools keeps one flat segment list.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import svgpathtools as spt
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from svgpathtools.parser import parse_transform as spt_transform

import svgkit
from svgkit.curves import ARC_MAX_RELATIVE_ERROR
from svgkit.pathdata import CUBIC, LINE

NS = "http://www.w3.org/2000/svg"


# -- geometry helpers ---------------------------------------------------------------------

def _cubic_group(g: np.ndarray):
    """The curve u -> point of consecutive cubics g [m, 4] complex, u in [0, m]."""
    m = len(g)

    def f(u):
        u = np.asarray(u, dtype=float)
        i = np.clip(np.floor(u).astype(int), 0, m - 1)
        t = u - i
        p = g[i]
        s = 1.0 - t
        return s * s * s * p[..., 0] + 3 * s * s * t * p[..., 1] + 3 * s * t * t * p[..., 2] + t * t * t * p[..., 3]

    return f, float(m)


def curve_distance(q: np.ndarray, f, t1: float, n: int = 400, iters: int = 50, k: int = 3) -> np.ndarray:
    """Distance from each point of q (complex) to the curve f on [0, t1].

    The k nearest local minima among n samples each bracket a candidate closest point,
    which golden-section search refines, so the result is the true closest-point distance
    (not sample to sample), also on curves that fold back on themselves.
    """
    ts = np.linspace(0.0, t1, n)
    d = np.abs(q[:, None] - f(ts)[None, :])
    best = d.min(axis=1)
    pad = np.pad(d, ((0, 0), (1, 1)), constant_values=np.inf)
    local = np.where((d <= pad[:, :-2]) & (d <= pad[:, 2:]), d, np.inf)
    k = min(k, n)
    cand = np.argpartition(local, k - 1, axis=1)[:, :k]
    qq = np.repeat(q, k)
    j = cand.ravel()
    a = ts[np.maximum(j - 1, 0)]
    b = ts[np.minimum(j + 1, n - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(iters):
        c = b - g * (b - a)
        e = a + g * (b - a)
        left = np.abs(qq - f(c)) < np.abs(qq - f(e))
        b = np.where(left, e, b)
        a = np.where(left, a, c)
    refined = np.abs(qq - f((a + b) / 2)).reshape(len(q), k).min(axis=1)
    return np.minimum(best, refined)


def hausdorff(fa, ta: float, fb, tb: float, samples: int = 200) -> float:
    """Symmetric Hausdorff distance of two parametric curves (closest-point, both ways)."""
    qa = fa(np.linspace(0.0, ta, int(samples * max(ta, 1.0)) + 1))
    qb = fb(np.linspace(0.0, tb, int(samples * max(tb, 1.0)) + 1))
    return float(max(curve_distance(qa, fb, tb).max(), curve_distance(qb, fa, ta).max()))


def _apply(m: np.ndarray, z):
    z = np.asarray(z, dtype=complex)
    x, y = z.real, z.imag
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2]) + 1j * (m[1, 0] * x + m[1, 1] * y + m[1, 2])


def kit_segments(drawing: svgkit.Drawing) -> list[tuple[int, np.ndarray]]:
    """svgkit's segments as (kind, [4] complex), with each closed subpath's implied
    closing line made explicit when the end differs from the start (as svgpathtools does)."""
    out = []
    for sp in drawing.paths[0].subpaths:
        z = sp.points[..., 0] + 1j * sp.points[..., 1]
        out.extend((int(k), p) for k, p in zip(sp.kinds.tolist(), z))
        if sp.closed and z[-1, 3] != z[0, 0]:
            e, s = z[-1, 3], z[0, 0]
            out.append((LINE, np.array([e, e, s, s])))
    return out


def _arc_piece_counts(arc) -> list[int]:
    x = abs(arc.delta) / 90.0
    return sorted({max(1, math.ceil(x - 1e-6)), max(1, math.ceil(x + 1e-6))})


def compare(drawing: svgkit.Drawing, ref: spt.Path, size: float, m: np.ndarray | None = None) -> None:
    """Assert svgkit's first path matches svgpathtools' path ``ref`` mapped by ``m`` (3x3)."""
    m = np.eye(3) if m is None else m
    lin = m[:2, :2]
    sigma = float(np.linalg.svd(lin, compute_uv=False).max())
    scale = size * max(1.0, sigma)
    tol_end = 1e-9 * scale
    kit = kit_segments(drawing)
    j = 0
    for i, seg in enumerate(ref):
        where = f"svgpathtools segment {i} ({type(seg).__name__})"
        start, end = _apply(m, seg.start), _apply(m, seg.end)
        if isinstance(seg, spt.Arc):
            counts = [c for c in _arc_piece_counts(seg)
                      if j + c <= len(kit) and abs(kit[j + c - 1][1][3] - end) <= tol_end]
            assert counts, f"{where}: no run of {_arc_piece_counts(seg)} svgkit cubics ends at {end}"
            c = counts[0]
            group = kit[j:j + c]
            assert all(k == CUBIC for k, _ in group), f"{where}: arc pieces must be cubics"
            radius = max(abs(seg.radius.real), abs(seg.radius.imag))
            tol = ARC_MAX_RELATIVE_ERROR * radius * sigma + 1e-6 * scale
        else:
            assert j < len(kit), f"{where}: svgkit has only {len(kit)} segments"
            c = 1
            group = kit[j:j + 1]
            k, p = group[0]
            if isinstance(seg, spt.Line):
                assert k == LINE, f"{where}: svgkit kind {k}"
                want = np.array([seg.start, seg.start, seg.end, seg.end])
            elif isinstance(seg, spt.QuadraticBezier):
                assert k == CUBIC, f"{where}: svgkit kind {k}"
                want = np.array([seg.start, seg.start + 2 / 3 * (seg.control - seg.start),
                                 seg.end + 2 / 3 * (seg.control - seg.end), seg.end])
            else:
                assert k == CUBIC, f"{where}: svgkit kind {k}"
                want = np.array([seg.start, seg.control1, seg.control2, seg.end])
            err = np.abs(p - _apply(m, want)).max()
            assert err <= tol_end, f"{where}: control points differ by {err}: {p} vs {_apply(m, want)}"
            tol = 1e-6 * scale
        g = np.array([p for _, p in group])
        assert abs(g[0, 0] - start) <= tol_end, f"{where}: start {g[0, 0]} != {start}"
        assert abs(g[-1, 3] - end) <= tol_end, f"{where}: end {g[-1, 3]} != {end}"
        fk, tk = _cubic_group(g)
        h = hausdorff(fk, tk, lambda t, s=seg: _apply(m, s.point(t)), 1.0)
        assert h <= tol, f"{where}: Hausdorff distance {h} > {tol}"
        j += c
    assert j == len(kit), f"svgkit has {len(kit) - j} segments more than svgpathtools ({len(kit)} vs {j})"


def ref_path(d: str) -> spt.Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zero-radius arcs -> lines are announced
        return spt.parse_path(d)


def load_one(body: str, w: float, h: float) -> svgkit.Drawing:
    drawing = svgkit.load(f'<svg xmlns="{NS}" viewBox="0 0 {w} {h}">{body}</svg>')
    svgkit.check_normalized(drawing)
    assert not drawing.warnings, drawing.warnings
    return drawing


def shape(drawing: svgkit.Drawing) -> str:
    """Subpath structure, one letter each: c closed, o open."""
    return "".join("c" if s.closed else "o" for p in drawing.paths for s in p.subpaths)


# -- the cases ------------------------------------------------------------------------------
# (id, d for svgkit, d for svgpathtools or None for the same, expected subpath shape[, W, H])

CASES = [
    ("L abs", "M10 10 L90 10 L90 90", None, "o"),
    ("l rel", "m10 10 l80 0 l0 80", None, "o"),
    ("HVZ abs", "M10 10 H90 V90 H10 Z", None, "c"),
    ("hvz rel", "m10 10 h80 v80 h-80 z", None, "c"),
    ("implicit L after M", "M10 10 20 20 30 10", None, "o"),
    ("implicit l after m", "m10 10 20 20 30 -10", None, "o"),
    ("implicit L repeats", "M10 10 L20 20 30 10 40 20", None, "o"),
    ("implicit H V repeats", "M10 10 H20 30 40 V20 30", None, "o"),
    ("implicit h v repeats", "M10 10 h10 10 v10 10", None, "o"),
    ("C abs", "M10 80 C20 10 40 10 50 80", None, "o"),
    ("c rel", "m10 80 c10 -70 30 -70 40 0", None, "o"),
    ("implicit C", "M10 80 C20 10 40 10 50 80 60 10 80 10 90 80", None, "o"),
    ("S after C", "M10 80 C20 10 40 10 50 80 S80 10 90 80", None, "o"),
    ("s after c compact", "M10 80c10-70 30-70 40 0s30-70 40 0", None, "o"),
    ("S after L", "M10 80 L20 80 S40 10 50 80", None, "o"),
    ("S first", "M10 80 S40 10 50 80", None, "o"),
    ("implicit S chain", "M10 80 S30 10 40 80 60 10 80 80", None, "o"),
    ("S after Q", "M10 80 Q20 10 30 80 S50 10 60 80", None, "o"),
    ("S after Z", "M10 80 C20 10 40 10 50 80 Z S70 10 90 80", None, "co"),
    ("Q abs", "M10 80 Q30 10 50 80", None, "o"),
    ("q rel", "m10 80 q20 -70 40 0", None, "o"),
    ("T after Q", "M10 80 Q30 10 50 80 T90 80", None, "o"),
    ("T after T chain", "M10 80 Q30 10 50 80 T70 80 90 80", None, "o"),
    ("T after L", "M10 80 L30 80 T50 10", None, "o"),
    ("T first", "M10 80 T50 10", None, "o"),
    ("T T after M", "M10 80 T30 10 T50 80", None, "o"),
    ("t chain compact", "m10 80q20-70 40 0t20 0t20 0", None, "o"),
    ("T after C", "M10 80 C20 10 30 10 40 80 T60 80", None, "o"),
    ("T after Z", "M10 10 Q20 0 30 10 Z T40 20", None, "co"),
    ("A 00", "M20 50 A40 40 0 0 0 80 50", None, "o"),
    ("A 01", "M20 50 A40 40 0 0 1 80 50", None, "o"),
    ("A 10", "M20 50 A40 40 0 1 0 80 50", None, "o"),
    ("A 11", "M20 50 A40 40 0 1 1 80 50", None, "o"),
    ("a rel", "m20 50 a40 40 0 1 1 60 0", None, "o"),
    ("A quarter", "M50 10 A40 40 0 0 1 90 50", None, "o"),
    ("A rotated ellipse", "M20 50 A40 20 30 0 1 80 60", None, "o"),
    ("A rotated ellipse large ccw", "M20 50 A40 20 -45 1 0 80 60", None, "o"),
    ("A rotation over 360", "M20 50 A40 20 390 1 1 80 60", None, "o"),
    ("A radii too small", "M10 50 A5 5 0 0 1 90 50", None, "o"),
    ("A radii too small ellipse", "M10 50 A5 10 30 1 0 90 60", None, "o"),
    ("A radii too small rotated", "M10 10 A1 2 45 0 0 90 80", None, "o"),
    ("A negative radii", "M20 50 A-30 -30 0 0 1 80 50", None, "o"),
    ("A zero radius is a line", "M10 10 A0 10 0 0 1 50 50", None, "o"),
    ("A implicit repeat", "M10 50 A20 20 0 0 1 50 50 20 20 0 0 0 90 50", None, "o"),
    ("A nearly full circle", "M50 10 A40 40 0 1 1 49.9 10", None, "o"),
    ("A huge radius", "M10 50 A1e4 1e4 0 0 1 90 50", None, "o"),
    ("a packed flags", "M50 90 a10 10 0 110-20", "M50 90 a10 10 0 1 1 0 -20", "o"),
    ("a packed flags 0120", "M20 50a30 30 0 0120 0", "M20 50 a30 30 0 0 1 20 0", "o"),
    ("A packed flags 1020", "M20 50A30 30 0 1020 10", "M20 50 A30 30 0 1 0 20 10", "o"),
    ("a packed flags then minus", "M50 50a20 20 0 01-30-10", "M50 50 a20 20 0 0 1 -30 -10", "o"),
    ("a packed flags then dot", "M50 50a20 20 0 11.5 30", "M50 50 a20 20 0 1 1 0.5 30", "o"),
    ("a packed repeat", "M50 50a10 10 0 110-20 10 10 0 01 20 0",
     "M50 50 a10 10 0 1 1 0 -20 a10 10 0 0 1 20 0", "o"),
    ("A commas", "M20 50 A30,30,0,1,0,40,10", None, "o"),
    ("A omitted when end is start", "M10 10 L20 20 A5 5 0 0 1 20 20 L30 10", "M10 10 L20 20 L30 10", "o"),
    ("compact minus", "M1-2L3-4l-.5.5", None, "o"),
    ("compact dots", "M.5.5L10.5.5.5 10", "M0.5 0.5 L10.5 0.5 0.5 10", "o"),
    ("exponents", "M1e-5 1E1L2e1-3e-1", "M0.00001 10 L20 -0.3", "o"),
    ("trailing dot", "M13. 7.L20. 30.", "M13 7 L20 30", "o"),
    ("trailing dot then minus", "M13.-5L1.5.5", "M13 -5 L1.5 0.5", "o"),
    ("signed exponents", "M-.5e1-.5e1L.5e1+.5e1", "M-5 -5 L5 5", "o"),
    ("whitespace and commas", "M 10,10\n L\t20 , 20 ,30,10", None, "o"),
    ("no spaces", "M10,10L20,20Z", None, "c"),
    ("multiple subpaths", "M10 10 L20 10 M30 30 L40 30 L40 40 Z M50 50 L60 60", None, "oco"),
    ("Z then relative l", "M10 10 l10 0 l0 10 z l-5 5", None, "co"),
    ("Z then relative m", "M10 10 l10 0 0 10 z m5 5 l10 0 0 10z", None, "cc"),
    ("Z then h v", "M10 10 H20 V20 Z h5 v5", None, "co"),
    ("Z twice", "M10 10 L20 20 L30 10 Z Z", None, "c"),
    ("Z at the start point", "M10 10 L20 10 L20 20 L10 10 Z", None, "c"),
    ("closed curve", "M10 50 C10 10 90 10 90 50 Z", None, "c"),
    ("m implicit in later subpath", "M10 10 L20 20 m10 0 10 10 10 -10", None, "oo"),
    ("everything relative", "M10 10 l10 10 L30 10 h10 V30 c5 5 10 5 15 0 s10 -10 15 0 q5 -10 10 0 t10 0 "
                            "a5 5 0 0 1 10 0 z", None, "c"),
    ("big drawing", "M100 900 C300 100 700 100 900 900 A400 300 20 1 0 100 900 Z", None, "c", 1000, 1000),
    ("wide drawing", "M0 5 Q50 0 100 5 T200 5 A100 4 0 0 1 0 5", None, "o", 200, 10),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_path_data_matches_svgpathtools(case):
    name, d, d_ref, want_shape, *wh = case
    w, h = wh if wh else (100, 100)
    drawing = load_one(f'<path d="{d}"/>', w, h)
    assert len(drawing.paths) == 1
    assert shape(drawing) == want_shape
    compare(drawing, ref_path(d_ref or d), max(w, h))


def test_case_list_is_broad():
    """The cases use every command letter, absolute and relative."""
    letters = set("".join(c for case in CASES for c in case[1] if c.isalpha() and c not in "eE"))
    assert letters >= set("MmLlHhVvCcSsQqTtAaZz"), set("MmLlHhVvCcSsQqTtAaZz") - letters
    assert len(CASES) >= 60


# -- transforms -----------------------------------------------------------------------------
# (id, transforms outer -> inner (the last one on the path itself), the same spelled out
#  for svgpathtools' parser or None, d, expected shape)

TRANSFORM_CASES = [
    ("translate", ["translate(10 20)"], None, "M10 10 L50 10 Q60 40 50 60 Z", "c"),
    ("scale arc", ["scale(2)"], None, "M10 30 A20 20 0 0 1 50 30 L10 30", "o"),
    ("rotate about a point", ["rotate(30 50 50)"], None, "M20 50 A30 30 0 1 1 80 50 C70 70 30 70 20 50", "o"),
    ("skewX", ["skewX(20)"], None, "M10 10 H80 V80 A35 35 0 0 1 10 80 Z", "c"),
    ("skewY rotate", ["skewY(-15) rotate(45)"], None, "M10 10 L40 10 A15 15 0 0 1 70 10", "o"),
    ("matrix arc", ["matrix(1 0.5 -0.3 1.2 10 -5)"], None, "M20 50 A20 10 30 1 0 60 50 T80 50", "o"),
    ("nested non-uniform", ["translate(5,5)", "rotate(-20)", "scale(1.5 0.5)"], None,
     "M10 50 A30 30 0 0 1 70 50 S80 90 60 90 z", "c"),
    ("compact numbers", ["translate(-384.57-515.8)", "scale(.5.25)"],
     ["translate(-384.57 -515.8)", "scale(0.5 0.25)"], "M800 1100 l100 0 a50 50 0 0 1 0 100", "o"),
    ("list with commas", ["translate(10,0), rotate(90) ,scale(1,-1)"],
     ["translate(10,0) rotate(90) scale(1,-1)"], "M0 0 C10 0 20 10 20 20 A10 10 0 0 0 40 20", "o"),
]


def _nest(transforms: list[str], d: str) -> str:
    *groups, own = transforms
    body = f'<path transform="{own}" d="{d}"/>'
    for t in reversed(groups):
        body = f'<g transform="{t}">{body}</g>'
    return body


@pytest.mark.parametrize("case", TRANSFORM_CASES, ids=[c[0] for c in TRANSFORM_CASES])
def test_transformed_path_matches_svgpathtools(case):
    name, kit_t, ref_t, d, want_shape = case
    drawing = load_one(_nest(kit_t, d), 100, 100)
    assert shape(drawing) == want_shape
    m = np.eye(3)
    for t in ref_t or kit_t:
        m = m @ spt_transform(t, strict=True)
    compare(drawing, ref_path(d), 100, m)


# -- random paths, against svgpathtools ----------------------------------------------------

_coord = st.integers(-100, 100) | st.floats(-100, 100, allow_nan=False).map(lambda v: round(v, 3))


@st.composite
def _spaced_path(draw):
    """Random path data with plain separators (every command, absolute and relative)."""
    parts = [f"{draw(st.sampled_from('Mm'))} {draw(_coord)} {draw(_coord)}"]
    for _ in range(draw(st.integers(1, 10))):
        c = draw(st.sampled_from("MmLlHhVvCcSsQqTtAaZz"))
        n = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 0, "Z": 0}[c.upper()]
        if c in "Zz":
            parts.append(c)
            continue
        groups = []
        for _ in range(draw(st.integers(1, 2))):
            if c in "Aa":
                rx, ry = draw(st.integers(-60, 60)), draw(st.integers(-60, 60))
                rot = draw(st.integers(-360, 360))
                x, y = draw(_coord), draw(_coord)
                if c == "a" and x == 0 and y == 0:
                    x = 1  # an arc to its own start is omitted (svgpathtools makes a NaN arc)
                groups.append(f"{rx} {ry} {rot} {draw(st.sampled_from('01'))} {draw(st.sampled_from('01'))} {x} {y}")
            else:
                groups.append(" ".join(str(draw(_coord)) for _ in range(n)))
        parts.append(c + " " + " ".join(groups))
    return " ".join(parts)


@settings(max_examples=100, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(_spaced_path())
def test_random_paths_match_svgpathtools(d):
    drawing = svgkit.load(f'<svg xmlns="{NS}" viewBox="-100 -100 200 200"><path d="{d}"/></svg>')
    svgkit.check_normalized(drawing)
    ref = ref_path(d)
    # svgpathtools keeps an absolute arc to its own start as a degenerate Arc (svgkit omits it,
    # as SVG says); such inputs are not comparable.
    if any(isinstance(s, spt.Arc) and s.start == s.end for s in ref):
        return
    if not drawing.paths:
        assert len(ref) == 0, ref
        return
    compare(drawing, ref, 200.0)


# -- the arc error bound --------------------------------------------------------------------

def _ellipse(cx, cy, rx, ry, phi):
    c, s = math.cos(phi), math.sin(phi)

    def at(theta):
        x, y = rx * np.cos(theta), ry * np.sin(theta)
        return (cx + c * x - s * y) + 1j * (cy + s * x + c * y)

    return at


def _arc_case(rng, circle: bool, dtheta_deg: float | None = None):
    r = float(np.exp(rng.uniform(math.log(0.5), math.log(2000.0))))
    rx, ry = (r, r) if circle else (r, r * float(rng.uniform(0.2, 1.0)))
    if rng.random() < 0.5:
        rx, ry = ry, rx
    phi_deg = float(rng.uniform(0, 360))
    cx, cy = (float(v) for v in rng.uniform(-1000, 1000, 2))
    t1 = float(rng.uniform(0, 2 * math.pi))
    if dtheta_deg is None:
        dtheta_deg = float(rng.choice([1, 30, 45, 89.9, 90, 120, 180, 200, 270, 300, 359])) \
            if rng.random() < 0.4 else float(rng.uniform(0.5, 359.5))
        dtheta_deg *= 1 if rng.random() < 0.5 else -1
    return rx, ry, phi_deg, cx, cy, t1, math.radians(dtheta_deg)


def _arc_drawing(rx, ry, phi_deg, cx, cy, t1, dt):
    at = _ellipse(cx, cy, rx, ry, math.radians(phi_deg))
    p0, p1 = complex(at(t1)), complex(at(t1 + dt))
    large, sweep = int(abs(dt) > math.pi), int(dt > 0)
    d = f"M{p0.real!r} {p0.imag!r}A{rx!r} {ry!r} {phi_deg!r} {large} {sweep} {p1.real!r} {p1.imag!r}"
    drawing = svgkit.load(f'<svg xmlns="{NS}" viewBox="-3000 -3000 6000 6000"><path d="{d}"/></svg>')
    svgkit.check_normalized(drawing)
    (sp,) = drawing.paths[0].subpaths
    assert (sp.kinds == CUBIC).all()
    g = sp.points[..., 0] + 1j * sp.points[..., 1]
    assert g[0, 0] == p0 and g[-1, 3] == p1
    return d, g, at


def test_arc_error_is_within_the_stated_bound():
    rng = np.random.default_rng(20240611)
    worst = 0.0
    for trial in range(300):
        rx, ry, phi_deg, cx, cy, t1, dt = _arc_case(rng, circle=trial % 3 == 0)
        d, g, at = _arc_drawing(rx, ry, phi_deg, cx, cy, t1, dt)
        x = abs(dt) / (math.pi / 2)
        assert len(g) in (max(1, math.ceil(x - 1e-6)), max(1, math.ceil(x + 1e-6))), (d, len(g))
        bound = ARC_MAX_RELATIVE_ERROR * max(rx, ry)
        slack = 1e-9 * (abs(cx) + abs(cy) + max(rx, ry))
        fk, tk = _cubic_group(g)
        # cubics -> the true arc (only the requested part of the ellipse) and back
        h = hausdorff(fk, tk, lambda s: at(t1 + s * dt), 1.0)
        assert h <= bound + slack, f"{d}: error {h} > {bound} (ratio {h / bound:.4f})"
        worst = max(worst, h / bound)
    assert worst > 0.5, f"the worst arc was only {worst:.3f} of the bound"


def test_arc_error_bound_is_tight_for_quarter_circles():
    """A 90 degree piece of a circle is off by nearly the full bound (so it is not loose)."""
    rng = np.random.default_rng(7)
    for _ in range(30):
        rx, ry, phi_deg, cx, cy, t1, dt = _arc_case(rng, circle=True, dtheta_deg=float(rng.choice([90.0, -90.0])))
        d, g, at = _arc_drawing(rx, ry, phi_deg, cx, cy, t1, dt)
        assert len(g) in (1, 2), d
        if len(g) != 1:
            continue  # 90 degrees computed as a hair more: two pieces (legal, not a 90 degree piece)
        fk, tk = _cubic_group(g)
        err = curve_distance(fk(np.linspace(0, 1, 2001)), lambda s: at(t1 + s * dt), 1.0).max()
        bound = ARC_MAX_RELATIVE_ERROR * rx
        assert 0.9 * bound <= err <= bound, f"{d}: error {err} is {err / bound:.4f} of the bound"


# -- arcs whose radii square to 0 or infinity ----------------------------------------------

@pytest.mark.parametrize("r", ["1e-200", "1e-170", "1e-163"])
def test_arc_with_tiny_radii_is_scaled_up(r):
    """Radii too small are scaled up (SVG 2 B.2.5): any positive radius gives the half circle
    of radius 5 here, however small (it must not divide by zero)."""
    drawing = load_one(f'<path d="M0 0 A{r} {r} 0 0 1 10 0"/>', 100, 100)
    (sp,) = drawing.paths[0].subpaths
    assert (sp.kinds == CUBIC).all() and len(sp) == 2
    compare(drawing, ref_path("M0 0 A5 5 0 0 1 10 0"), 100)


@pytest.mark.parametrize("r", ["1e80", "1e160", "1e300"])
def test_arc_with_huge_radii_is_nearly_straight(r):
    """A circle of huge radius through two close points is all but their chord."""
    drawing = load_one(f'<path d="M0 0 A{r} {r} 0 0 1 10 0"/>', 100, 100)
    pts = np.concatenate([s.points.reshape(-1, 2) for s in drawing.paths[0].subpaths])
    assert np.isfinite(pts).all()
    assert np.abs(pts[:, 1]).max() <= 1e-6 and pts[:, 0].min() >= -1e-6 and pts[:, 0].max() <= 10 + 1e-6, pts
