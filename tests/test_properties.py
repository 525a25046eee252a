"""Properties of svgkit on random input (hypothesis).

- path data: compact spellings parse exactly like spaced ones; ``to_svg`` -> ``load`` is
  bit-exact and the writer is idempotent; every drawing passes ``check_normalized``;
- transforms: nested ``<g transform>`` lists map the points by the composed matrix
  (composed here with numpy from our own definitions of each function);
- tensors: ``to_tensors`` -> ``from_tensors`` keeps the geometry (float32), also when
  long paths are split over rows; quantized tensors stay in their bins.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import svgkit

NS = "http://www.w3.org/2000/svg"
SETTINGS = settings(max_examples=200, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

ARITY = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}


def doc(body: str, viewbox: str = "-1000 -1000 2000 2000") -> str:
    return f'<svg xmlns="{NS}" viewBox="{viewbox}">{body}</svg>'


def load(text: str) -> svgkit.Drawing:
    d = svgkit.load(text)
    svgkit.check_normalized(d)
    return d


# -- numbers and path data as text ---------------------------------------------------------

_values = st.one_of(
    st.integers(-1000, 1000).map(float),
    st.floats(-1000, 1000, allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 0.5, -0.5, 1e-5, -1e-5, 13.0, 1e-300, 999.999]),
)


@st.composite
def number_text(draw, values=_values) -> str:
    """One SVG number in a random legal spelling: shortest repr, fixed, exponent (e or E,
    with or without '+' and leading zeros), '.5' for '0.5', '13.' for 13, a leading '+'."""
    v = draw(values)
    style = draw(st.sampled_from(["repr", "fixed", "exp", "int"]))
    if style == "repr":
        t = repr(v)
    elif style == "fixed":
        t = f"{v:.{draw(st.integers(0, 6))}f}"
    elif style == "exp":
        t = f"{v:.{draw(st.integers(0, 8))}e}"
        if draw(st.booleans()):
            t = t.replace("e+", "e").replace("e-0", "e-").replace("e0", "e")
        if draw(st.booleans()):
            t = t.upper()
    else:
        t = str(int(round(v)))
        if draw(st.booleans()):
            t += "."  # "13."
    if draw(st.booleans()):
        if t.startswith("0.") and t[2:3].isdigit():
            t = t[1:]
        elif t.startswith("-0.") and t[3:4].isdigit():
            t = "-" + t[2:]
    if not t.startswith("-") and draw(st.booleans()):
        t = "+" + t
    assert math.isfinite(float(t))
    return t


def _gap_options(a: tuple[str, str], b: tuple[str, str]) -> list[str]:
    """The legal separators between two tokens: ("C", letter), ("N", number), ("F", flag)."""
    ka, ta = a
    kb, tb = b
    if ka == "C" or kb == "C":
        return ["", "", " ", "\n", "  "]  # no commas next to command letters
    spaced = [" ", ",", ", ", " ,", "\t"]
    if ka == "F":
        return ["", "", ""] + spaced  # a flag is one character: anything may follow it unseparated
    if kb == "N" and (tb[0] in "+-" or (tb[0] == "." and ("." in ta or "e" in ta.lower()))):
        return ["", "", ""] + spaced
    return spaced


# Arc radii: 0 (a line), or 0.01 to 300 of either sign. (Radii so small that squaring them
# underflows are a case of their own in test_differential; ones like 1e-67 next to 77 make
# needle ellipses reaching 1e68, past float32.)
_radius = number_text(st.one_of(st.just(0.0), st.floats(0.01, 300), st.floats(-300, -0.01)))


@st.composite
def path_tokens(draw, max_commands: int = 10, coord=None):
    """A random path as tokens: M/m first, then any commands with implicit repeats."""
    num = number_text() if coord is None else coord
    toks = [("C", draw(st.sampled_from("Mm"))), ("N", draw(num)), ("N", draw(num))]
    for _ in range(draw(st.integers(0, max_commands))):
        c = draw(st.sampled_from("MmLlHhVvCcSsQqTtAaZz"))
        toks.append(("C", c))
        if c in "Zz":
            continue
        for _ in range(draw(st.integers(1, 3))):
            if c in "Aa":
                for _ in range(2):
                    toks.append(("N", draw(_radius)))
                toks.append(("N", draw(number_text(st.floats(-720, 720)))))  # rotation
                toks.append(("F", draw(st.sampled_from("01"))))
                toks.append(("F", draw(st.sampled_from("01"))))
                toks += [("N", draw(num)), ("N", draw(num))]
            else:
                toks += [("N", draw(num)) for _ in range(ARITY[c.upper()])]
    return toks


@st.composite
def path_data(draw, **kw) -> tuple[str, str]:
    """(compact d, spaced d) for the same random tokens."""
    toks = draw(path_tokens(**kw))
    out = [toks[0][1]]
    for a, b in zip(toks, toks[1:]):
        out.append(draw(st.sampled_from(_gap_options(a, b))))
        out.append(b[1])
    return "".join(out), " ".join(t for _, t in toks)


def geometry(d: svgkit.Drawing):
    return [[(s.closed, s.kinds, s.points) for s in p.subpaths] for p in d.paths]


def assert_same(d1: svgkit.Drawing, d2: svgkit.Drawing) -> None:
    """Same paths, subpaths, closed flags, kinds and points, bit for bit (0.0 == -0.0)."""
    g1, g2 = geometry(d1), geometry(d2)
    assert len(g1) == len(g2)
    for i, (p1, p2) in enumerate(zip(g1, g2)):
        assert len(p1) == len(p2), f"path {i}: {len(p1)} vs {len(p2)} subpaths"
        for j, ((c1, k1, x1), (c2, k2, x2)) in enumerate(zip(p1, p2)):
            assert c1 == c2, f"path {i} subpath {j}: closed {c1} vs {c2}"
            assert np.array_equal(k1, k2), f"path {i} subpath {j}: kinds {k1} vs {k2}"
            assert x1.shape == x2.shape and np.array_equal(x1, x2), \
                f"path {i} subpath {j}: max difference {np.abs(x1 - x2).max() if x1.shape == x2.shape else x1.shape}"


def assert_round_trip(d1: svgkit.Drawing) -> None:
    text = d1.to_svg()
    d2 = load(text)
    assert_same(d1, d2)
    assert d2.to_svg() == text  # the writer is idempotent
    assert d2.viewbox == d1.viewbox


# -- path data -----------------------------------------------------------------------------

@SETTINGS
@given(path_data())
def test_compact_path_data_parses_like_spaced(ds):
    compact, spaced = ds
    a = load(doc(f'<path d="{compact}"/>'))
    b = load(doc(f'<path d="{spaced}"/>'))
    assert not a.warnings and not b.warnings, (a.warnings, b.warnings)
    assert_same(a, b)


@SETTINGS
@given(st.lists(path_data(), min_size=1, max_size=3))
def test_write_then_parse_is_exact(ds):
    d1 = load(doc("".join(f'<path d="{c}"/>' for c, _ in ds)))
    assert not d1.warnings, d1.warnings
    assert_round_trip(d1)


# -- transforms ----------------------------------------------------------------------------

def _m(a, b, c, d, e, f) -> np.ndarray:
    return np.array([[a, c, e], [b, d, f], [0.0, 0.0, 1.0]])


def _tan(deg: float) -> float:
    return math.tan(math.radians(deg))


def _rot(deg: float, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    t = math.radians(deg)
    r = _m(math.cos(t), math.sin(t), -math.sin(t), math.cos(t), 0, 0)
    return _m(1, 0, 0, 1, cx, cy) @ r @ _m(1, 0, 0, 1, -cx, -cy)


def _nums(lo, hi, nonzero_from=None):
    vals = st.floats(lo, hi, allow_nan=False)
    if nonzero_from is not None:
        vals = vals.filter(lambda v: abs(v) >= nonzero_from)
    return number_text(vals)


@st.composite
def transform_function(draw) -> tuple[list[str], str, np.ndarray]:
    """(number texts, name, matrix) of one random nonsingular transform function."""
    name = draw(st.sampled_from(["translate", "scale", "rotate", "skewX", "skewY", "matrix"]))
    if name == "translate":
        args = [draw(_nums(-200, 200)) for _ in range(draw(st.integers(1, 2)))]
        v = [float(a) for a in args] + [0.0]
        m = _m(1, 0, 0, 1, v[0], v[1])
    elif name == "scale":
        args = [draw(_nums(-5, 5, 0.2)) for _ in range(draw(st.integers(1, 2)))]
        v = [float(a) for a in args]
        m = _m(v[0], 0, 0, v[-1], 0, 0)
    elif name == "rotate":
        args = [draw(_nums(-720, 720))]
        if draw(st.booleans()):
            args += [draw(_nums(-200, 200)), draw(_nums(-200, 200))]
        m = _rot(*(float(a) for a in args))
    elif name in ("skewX", "skewY"):
        args = [draw(_nums(-70, 70))]
        t = _tan(float(args[0]))
        m = _m(1, 0, t, 1, 0, 0) if name == "skewX" else _m(1, t, 0, 1, 0, 0)
    else:
        while True:
            args = [draw(_nums(-3, 3)) for _ in range(4)] + [draw(_nums(-200, 200)) for _ in range(2)]
            v = [float(a) for a in args]
            if abs(v[0] * v[3] - v[1] * v[2]) >= 0.1:
                break
        m = _m(*v)
    return args, name, m


@st.composite
def transform_list(draw) -> tuple[str, np.ndarray]:
    """A transform attribute of 1-3 functions in random legal spelling, and its matrix."""
    parts, m = [], np.eye(3)
    for _ in range(draw(st.integers(1, 3))):
        args, name, fm = draw(transform_function())
        text = args[0]
        for a, b in zip(args, args[1:]):
            text += draw(st.sampled_from(_gap_options(("N", a), ("N", b))))
            text += b
        pad = draw(st.sampled_from(["", " "]))
        parts.append(f"{name}{draw(st.sampled_from(['', ' ']))}({pad}{text}{pad})")
        m = m @ fm
    out = parts[0]
    for p in parts[1:]:
        out += draw(st.sampled_from([" ", ",", ", ", "\n", ""])) + p
    return out, m


_small_coord = number_text(st.floats(-100, 100, allow_nan=False))


@SETTINGS
@given(path_data(max_commands=6, coord=_small_coord), st.lists(transform_list(), min_size=1, max_size=4))
def test_nested_transforms_map_points_by_the_composed_matrix(ds, transforms):
    d = ds[0]
    base = load(doc(f'<path d="{d}"/>'))
    *groups, own = transforms
    body = f'<path transform="{own[0]}" d="{d}"/>'
    for t, _ in reversed(groups):
        body = f'<g transform="{t}">{body}</g>'
    got = load(doc(body))
    assert not got.warnings, got.warnings
    m = np.eye(3)
    for _, tm in transforms:
        m = m @ tm
    assert len(got.paths) == len(base.paths)
    for p_got, p_base in zip(got.paths, base.paths):
        assert len(p_got.subpaths) == len(p_base.subpaths)
        for s_got, s_base in zip(p_got.subpaths, p_base.subpaths):
            assert s_got.closed == s_base.closed
            assert np.array_equal(s_got.kinds, s_base.kinds)
            want = s_base.points @ m[:2, :2].T + m[:2, 2]
            scale = np.abs(m[:2, :2]).sum() * max(1.0, np.abs(s_base.points).max()) + np.abs(m[:2, 2]).max() + 1.0
            err = np.abs(s_got.points - want).max()
            assert err <= 1e-9 * scale, f"error {err} (scale {scale}) for {body}"
    assert_round_trip(got)


# -- tensors -------------------------------------------------------------------------------

def _n_commands(d: svgkit.Drawing) -> int:
    return sum(len(s) + 1 + s.closed for p in d.paths for s in p.subpaths)


def assert_close(orig: svgkit.Drawing, back: svgkit.Drawing, tol: float) -> None:
    assert len(orig.paths) == len(back.paths)
    for i, (po, pb) in enumerate(zip(orig.paths, back.paths)):
        assert len(po.subpaths) == len(pb.subpaths), f"path {i}: {len(po.subpaths)} vs {len(pb.subpaths)}"
        for so, sb in zip(po.subpaths, pb.subpaths):
            assert so.closed == sb.closed
            assert np.array_equal(so.kinds, sb.kinds)
            err = np.abs(so.points - sb.points).max()
            assert err <= tol, f"path {i}: error {err} > {tol}"


@SETTINGS
@given(st.lists(path_data(max_commands=8), min_size=1, max_size=4), st.integers(2, 8))
def test_tensors_round_trip(ds, s):
    d = load(doc("".join(f'<path d="{c}"/>' for c, _ in ds)))
    rows = _n_commands(d) + 1  # enough rows: every row takes at least one command
    t = d.to_tensors(max_paths=rows, max_commands=s)
    assert t.dropped_paths == 0
    assert t.commands.shape == (rows, s) and t.args.shape == (rows, s, 4, 2)
    assert t.args.dtype == np.float32
    assert (t.args[~t.arg_mask] == 0).all()
    used = t.path_mask
    assert (t.commands[used, 0] == 0).all(), "every row starts with M"
    assert (t.commands[~used] == 4).all()
    for r in np.flatnonzero(t.continues):
        # a continuation row's M is the current point: the end of the previous row's last command
        assert t.path_index[r] == t.path_index[r - 1]
        last = np.flatnonzero(t.command_mask[r - 1])[-1]
        assert np.array_equal(t.args[r, 0, 3], t.args[r - 1, last, 3])
    back = svgkit.from_tensors(t)
    svgkit.check_normalized(back)
    size = max(d.viewbox[2], d.viewbox[3])
    big = max([size] + [float(np.abs(sp.points).max()) for p in d.paths for sp in p.subpaths])
    assert_close(d, back, 1e-6 * big)
    # through np.savez-style dicts too
    assert_close(d, svgkit.from_tensors(t.as_dict()), 1e-6 * big)


@SETTINGS
@given(st.lists(path_data(max_commands=8), min_size=1, max_size=4), st.integers(2, 8), st.booleans())
def test_quantized_tensors(ds, s, tall):
    body = "".join(f'<path d="{c}"/>' for c, _ in ds)
    first = load(doc(body))
    bb = first.bbox()
    if bb is None:
        return
    # A viewBox holding every control point, so that the bins cover the geometry.
    x0, y0, x1, y1 = bb
    w, h = x1 - x0 + 2.0, y1 - y0 + 2.0
    w, h = (w, h * 1.5) if tall else (w * 1.5, h)
    d = load(doc(body, f"{x0 - 1.0!r} {y0 - 1.0!r} {w!r} {h!r}"))
    bins = 256
    t = d.to_tensors(max_paths=_n_commands(d) + 1, max_commands=s, quantize=bins)
    assert t.dropped_paths == 0
    assert np.issubdtype(t.args.dtype, np.integer)
    used = np.broadcast_to(t.arg_mask[..., None], t.args.shape)
    assert (t.args[~used] == -1).all()
    assert t.args[used].min() >= 0 and t.args[used].max() <= bins - 1, (t.args[used].min(), t.args[used].max())
    back = svgkit.from_tensors(t)
    svgkit.check_normalized(back)
    size = max(w, h)
    assert_close(d, back.denormalized(), size / (bins - 1))


# -- normalized / denormalized -------------------------------------------------------------

@SETTINGS
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(1.0, 1e3), st.floats(0.5, 2.0),
       st.sampled_from([1.0, 2.0, 255.0]), st.sampled_from(["viewbox", "bbox"]))
def test_normalized_then_denormalized_is_the_identity_on_points(x, y, w, aspect, box, fit):
    d = load(doc(f'<path d="M{x!r} {y!r} l{w!r} {w * aspect!r} h{-w / 2!r} z"/>',
                 f"{x!r} {y!r} {w!r} {w * aspect!r}"))
    n = d.normalized(box=box, fit=fit)
    pts = np.concatenate([s.points.reshape(-1, 2) for p in n.paths for s in p.subpaths])
    assert pts.min() >= -1e-9 * box and pts.max() <= box * (1 + 1e-9)
    assert_close(d, n.denormalized(), 1e-9 * max(w, w * aspect, abs(x), abs(y)))


@pytest.mark.parametrize("viewbox", [(10.0, 20.0, 300.0, 300.0), (-5.0, 0.0, 1.0, 1.0)])
def test_denormalized_drawing_is_in_the_source_viewbox(viewbox):
    """``denormalized`` is the inverse of ``normalized``: for a square viewBox (where the
    normalized box maps back onto exactly the source viewBox) it gives back the source's
    viewBox along with its coordinates, so ``to_svg`` of it renders like the source."""
    vb = " ".join(repr(v) for v in viewbox)
    d = load(doc(f'<path d="M{viewbox[0]!r} {viewbox[1]!r} l{viewbox[2]!r} {viewbox[3]!r}"/>', vb))
    back = d.normalized(box=255.0).denormalized()
    assert_close(d, back, 1e-9 * 300)
    assert np.allclose(back.viewbox, d.viewbox, rtol=0, atol=1e-9 * 300), (back.viewbox, d.viewbox)
