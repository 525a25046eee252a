"""Drawing -> SVG text.

The output holds only ``<path>`` elements with absolute ``M``/``L``/``C``/``Z`` data and
the resolved style as presentation attributes, inside a root ``<svg>`` with the
drawing's viewBox, size and preserveAspectRatio. With ``precision=None`` numbers are
written with Python's shortest round-trip repr, so parsing the output gives back the
same float64 coordinates bit for bit.
"""

from __future__ import annotations

from .drawing import Drawing, Path, PathStyle
from .pathdata import CUBIC
from .xmlsafe import quote_attr as quoteattr  # quoteattr that refuses what XML cannot hold

_DEFAULTS = PathStyle()


def _fmt(v: float, precision: int | None) -> str:
    if precision is not None:
        v = round(v, precision)
    if v == 0:
        return "0"
    s = repr(v)
    return s[:-2] if s.endswith(".0") else s


def path_data(path: Path, precision: int | None = None) -> str:
    """The ``d`` attribute of one path: absolute M, L, C and Z only."""
    parts: list[str] = []
    f = _fmt
    for sp in path.subpaths:
        pts = sp.points.tolist()
        kinds = sp.kinds.tolist()
        x, y = pts[0][0]
        parts.append(f"M{f(x, precision)} {f(y, precision)}")
        for k, p in zip(kinds, pts):
            (ex, ey) = p[3]
            if k == CUBIC:
                (ax, ay), (bx, by) = p[1], p[2]
                parts.append(f"C{f(ax, precision)} {f(ay, precision)} {f(bx, precision)} {f(by, precision)} "
                             f"{f(ex, precision)} {f(ey, precision)}")
            else:
                parts.append(f"L{f(ex, precision)} {f(ey, precision)}")
        if sp.closed:
            parts.append("Z")
    return "".join(parts)


def _style_attrs(st: PathStyle, precision: int | None) -> list[str]:
    a = [f"fill={quoteattr(st.fill)}"]
    if st.fill_opacity != 1.0:
        a.append(f'fill-opacity="{_fmt(st.fill_opacity, None)}"')
    if st.fill_rule != "nonzero":
        a.append(f'fill-rule="{st.fill_rule}"')
    if st.stroke != "none":
        a.append(f"stroke={quoteattr(st.stroke)}")
        a.append(f'stroke-width="{_fmt(st.stroke_width, precision)}"')
        if st.stroke_opacity != 1.0:
            a.append(f'stroke-opacity="{_fmt(st.stroke_opacity, None)}"')
        for name, default in (("stroke_linecap", "butt"), ("stroke_linejoin", "miter")):
            v = getattr(st, name)
            if v != default:
                a.append(f"{name.replace('_', '-')}={quoteattr(v)}")
        if st.stroke_miterlimit != 4.0:
            a.append(f'stroke-miterlimit="{_fmt(st.stroke_miterlimit, None)}"')
        if st.stroke_dasharray:
            a.append('stroke-dasharray="' + " ".join(_fmt(v, precision) for v in st.stroke_dasharray) + '"')
            if st.stroke_dashoffset:
                a.append(f'stroke-dashoffset="{_fmt(st.stroke_dashoffset, precision)}"')
    if st.opacity != 1.0:
        a.append(f'opacity="{_fmt(st.opacity, None)}"')
    if st.paint_order != "normal":
        a.append(f"paint-order={quoteattr(st.paint_order)}")
    return a


def drawing_to_svg(drawing: Drawing, precision: int | None = None) -> str:
    """Serialize a drawing; see the module docstring."""
    vb = " ".join(_fmt(v, precision) for v in drawing.viewbox)
    head = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{vb}" '
            f'width="{_fmt(drawing.width, None)}" height="{_fmt(drawing.height, None)}"')
    if drawing.preserve_aspect_ratio:
        head += f" preserveAspectRatio={quoteattr(drawing.preserve_aspect_ratio)}"
    for k, v in drawing.data.items():
        head += f" data-{k}={quoteattr(v)}"
    lines = [head + ">"]
    for p in drawing.paths:
        attrs = []
        if p.id is not None:
            attrs.append(f"id={quoteattr(p.id)}")
        if p.classes:
            attrs.append(f"class={quoteattr(' '.join(p.classes))}")
        for k, v in p.data.items():
            attrs.append(f"data-{k}={quoteattr(v)}")
        attrs.append(f'd="{path_data(p, precision)}"')
        attrs.extend(_style_attrs(p.style, precision))
        lines.append("<path " + " ".join(attrs) + "/>")
    lines.append("</svg>\n")
    return "\n".join(lines)


def drawing_to_dict(drawing: Drawing) -> dict:
    """The drawing as plain JSON-ready data (the schema of ``svgkit parse --json``).

    ``{"source", "viewbox": [x, y, w, h], "width", "height", "warnings": [{"code", "message"}],
    "paths": [{"tag", "id", "classes", "data", "clip_path", "style": {...},
    "subpaths": [{"closed", "start": [x, y], "commands": [["L", x, y] | ["C", x1, y1, x2, y2, x, y]]}]}]}``,
    coordinates in the drawing's user space (SVG y-down).
    """
    from dataclasses import asdict

    paths = []
    for p in drawing.paths:
        subs = []
        for sp in p.subpaths:
            cmds = []
            for k, pts in zip(sp.kinds.tolist(), sp.points.tolist()):
                if k == CUBIC:
                    cmds.append(["C", *pts[1], *pts[2], *pts[3]])
                else:
                    cmds.append(["L", *pts[3]])
            subs.append({"closed": sp.closed, "start": sp.points[0, 0].tolist(), "commands": cmds})
        st = asdict(p.style)
        if st["stroke_dasharray"] is not None:
            st["stroke_dasharray"] = list(st["stroke_dasharray"])
        paths.append({"tag": p.tag, "id": p.id, "classes": list(p.classes), "data": p.data,
                      "clip_path": p.clip_path, "style": st, "subpaths": subs})
    return {
        "source": drawing.source,
        "viewbox": list(drawing.viewbox),
        "width": drawing.width,
        "height": drawing.height,
        "warnings": [{"code": w.code, "message": w.message} for w in drawing.warnings],
        "paths": paths,
    }
