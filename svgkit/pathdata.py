"""Path data (``d``) -> absolute Line/Cubic segments in the element's local space.

Every command of SVG 1.1 and SVG 2 is read, absolute and relative, with implicit
repeats (extra pairs after ``M`` are line-tos) and packed arc flags
(``a10 10 0 110-20`` is ``a 10 10 0 1 1 0 -20``). Quadratics become exact cubics,
arcs become cubics (see :mod:`svgkit.curves`), ``H``/``V`` become lines.

An error in the middle of the data keeps everything before it, as browsers do
(SVG 2 appendix B.4.2 "Error handling in path data"):

    <path d="M 10 10 L 20 20 L 30 x 40"/>   renders the first line, then stops

The result is flat lists so that a whole path is turned into one numpy array.
Each segment is 8 floats ``x0 y0 x1 y1 x2 y2 x3 y3`` (start, control 1, control 2,
end); a Line stores its start and end as its controls, so every segment is also a
valid cubic for evaluation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .curves import arc_to_cubics, quad_to_cubic
from .lexer import NUMBER_PATTERN

LINE = 1
CUBIC = 2

_TOKEN = re.compile(r"[MmZzLlHhVvCcSsQqTtAa]|" + NUMBER_PATTERN + r"|[^\s,]")
_COMMANDS = frozenset("MmZzLlHhVvCcSsQqTtAa")
_ARITY = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7}


@dataclass
class PathData:
    """Parsed path data: flat segment lists plus subpath boundaries.

    kinds : LINE or CUBIC per segment.
    coords : 8 floats per segment (local user units).
    subpaths : ``(first segment index, closed)`` per subpath, in order; every subpath
        has at least one segment.
    error : None, or a message saying where the data went wrong (what came before is kept).
    """

    kinds: list[int] = field(default_factory=list)
    coords: list[float] = field(default_factory=list)
    subpaths: list[tuple[int, bool]] = field(default_factory=list)
    error: str | None = None


def _offset(d: str, token_index: int) -> int:
    for i, m in enumerate(_TOKEN.finditer(d)):
        if i == token_index:
            return m.start()
    return len(d)


def parse_path(d: str) -> PathData:
    """Parse path data into absolute segments; see the module docstring.

    >>> p = parse_path("M0 0h10v10z")
    >>> p.kinds, p.subpaths, p.error
    ([1, 1], [(0, True)], None)
    >>> parse_path("M0 0 L10 0 L 5").error
    'path data error at char 13: expected 2 numbers after L'
    >>> parse_path("m0 0 a0 5 0 0 1 10 0").kinds  # zero radius arc -> line
    [1]
    """
    toks = _TOKEN.findall(d)
    n = len(toks)
    kinds: list[int] = []
    co: list[float] = []
    subs: list[list] = []  # [first index, closed]
    out = PathData(kinds, co)
    x = y = sx = sy = 0.0
    cmd = ""
    # Last control point for S (reflected cubic) and T (reflected quadratic).
    last_c2x = last_c2y = last_qx = last_qy = 0.0
    last_kind = ""
    in_sub = False
    i = 0
    err = None
    err_at = 0
    while i < n:
        t = toks[i]
        if t in _COMMANDS:
            if cmd == "" and t not in "Mm":
                err, err_at = "path data must start with M", i
                break
            cmd = t
            i += 1
            if t == "Z" or t == "z":
                if in_sub:
                    subs[-1][1] = True
                x, y = sx, sy
                in_sub = False
                last_kind = "Z"
                if i < n and toks[i] not in _COMMANDS:
                    err, err_at = "numbers after Z", i
                    break
                continue
            if i >= n or toks[i] in _COMMANDS:
                err, err_at = f"no numbers after {t}", i
                break
            continue
        if cmd == "":
            err, err_at = "path data must start with M", i
            break
        if cmd == "Z" or cmd == "z":
            err, err_at = "numbers after Z", i
            break
        up = cmd.upper()
        rel = cmd != up
        start_i = i
        if up == "A":
            try:
                rx = float(toks[i])
                ry = float(toks[i + 1])
                rot = float(toks[i + 2])
                i += 3
                flags = []
                for _ in range(2):
                    f = toks[i]
                    if f[0] not in "01":
                        raise ValueError
                    flags.append(f[0] == "1")
                    if len(f) > 1:
                        toks[i] = f[1:]  # packed flags: "110" is 1, 1, then "0"
                    else:
                        i += 1
                v = [rx, ry, rot, float(toks[i]), float(toks[i + 1])]
                i += 2
            except (ValueError, IndexError):
                err, err_at = f"bad arc arguments after {cmd}", start_i
                break
        else:
            k = _ARITY[up]
            if i + k > n:
                err, err_at = f"expected {k} numbers after {cmd}", i
                break
            try:
                v = [float(s) for s in toks[i:i + k]]
            except ValueError:
                err, err_at = f"expected {k} numbers after {cmd}", i
                break
            i += k
        if up == "M":
            if rel:
                x += v[0]
                y += v[1]
            else:
                x, y = v
            sx, sy = x, y
            if in_sub and subs[-1][0] == len(kinds):
                subs[-1][0] = len(kinds)  # an M after an empty subpath replaces it
            else:
                subs.append([len(kinds), False])
            in_sub = True
            cmd = "l" if rel else "L"  # implicit repeats of M are line-tos
            last_kind = "M"
            continue
        if not in_sub:
            # A drawing command after Z starts a new subpath at the closed one's start.
            subs.append([len(kinds), False])
            in_sub = True
        if up == "L" or up == "H" or up == "V" or up == "T":
            if up == "L":
                nx, ny = (x + v[0], y + v[1]) if rel else (v[0], v[1])
            elif up == "H":
                nx, ny = (x + v[0] if rel else v[0]), y
            elif up == "V":
                nx, ny = x, (y + v[0] if rel else v[0])
            else:
                qx, qy = (2 * x - last_qx, 2 * y - last_qy) if last_kind == "Q" else (x, y)
                nx, ny = (x + v[0], y + v[1]) if rel else (v[0], v[1])
                kinds.append(CUBIC)
                co.extend(quad_to_cubic(x, y, qx, qy, nx, ny))
                last_qx, last_qy, last_kind = qx, qy, "Q"
                x, y = nx, ny
                continue
            kinds.append(LINE)
            co.extend((x, y, x, y, nx, ny, nx, ny))
            x, y = nx, ny
            last_kind = "L"
        elif up == "C" or up == "S":
            if up == "C":
                if rel:
                    c1x, c1y, c2x, c2y, nx, ny = (x + v[0], y + v[1], x + v[2], y + v[3], x + v[4], y + v[5])
                else:
                    c1x, c1y, c2x, c2y, nx, ny = v
            else:
                c1x, c1y = (2 * x - last_c2x, 2 * y - last_c2y) if last_kind == "C" else (x, y)
                if rel:
                    c2x, c2y, nx, ny = x + v[0], y + v[1], x + v[2], y + v[3]
                else:
                    c2x, c2y, nx, ny = v
            kinds.append(CUBIC)
            co.extend((x, y, c1x, c1y, c2x, c2y, nx, ny))
            last_c2x, last_c2y, last_kind = c2x, c2y, "C"
            x, y = nx, ny
        elif up == "Q":
            if rel:
                qx, qy, nx, ny = x + v[0], y + v[1], x + v[2], y + v[3]
            else:
                qx, qy, nx, ny = v
            kinds.append(CUBIC)
            co.extend(quad_to_cubic(x, y, qx, qy, nx, ny))
            last_qx, last_qy, last_kind = qx, qy, "Q"
            x, y = nx, ny
        else:  # A
            nx, ny = (x + v[3], y + v[4]) if rel else (v[3], v[4])
            pieces = arc_to_cubics(x, y, v[0], v[1], v[2], flags[0], flags[1], nx, ny)
            if pieces is None:
                kinds.append(LINE)
                co.extend((x, y, x, y, nx, ny, nx, ny))
            else:
                for p in pieces:
                    kinds.append(CUBIC)
                    co.extend(p)
            x, y = nx, ny
            last_kind = "A"
    if err is not None:
        out.error = f"path data error at char {_offset(d, err_at)}: {err}"
    # Drop subpaths without segments (a lone "M x y" draws nothing).
    ends = [s[0] for s in subs[1:]] + [len(kinds)]
    out.subpaths = [(s[0], s[1]) for s, e in zip(subs, ends) if e > s[0]]
    return out
