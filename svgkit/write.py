"""Drawing -> SVG text.

The output holds only ``<path>`` elements with absolute ``M``/``L``/``C``/``Z`` data and
the resolved style as presentation attributes, inside a root ``<svg>`` with the
drawing's viewBox, size and preserveAspectRatio. With ``precision=None`` numbers are
written with Python's shortest round-trip repr, so parsing the output gives back the
same float64 coordinates bit for bit (a zero is written ``0`` whatever its sign).
Numbers and escaping are :mod:`svgkit.xmlwrite`'s, like every other svgkit writer's.
"""

from __future__ import annotations

from .drawing import Drawing, Path, PathStyle
from .pathdata import CUBIC
from .xmlwrite import attr, number, raw_attr

_DEFAULTS = PathStyle()


def path_data(path: Path, precision: int | None = None) -> str:
    """The ``d`` attribute of one path: absolute M, L, C and Z only."""
    parts: list[str] = []
    f = number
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
    a = [attr("fill", st.fill)]
    if st.fill_opacity != 1.0:
        a.append(raw_attr("fill-opacity", number(st.fill_opacity)))
    if st.fill_rule != "nonzero":
        a.append(attr("fill-rule", st.fill_rule))
    if st.stroke != "none":
        a.append(attr("stroke", st.stroke))
        a.append(raw_attr("stroke-width", number(st.stroke_width, precision)))
        if st.stroke_opacity != 1.0:
            a.append(raw_attr("stroke-opacity", number(st.stroke_opacity)))
        for name, default in (("stroke_linecap", "butt"), ("stroke_linejoin", "miter")):
            v = getattr(st, name)
            if v != default:
                a.append(attr(name.replace("_", "-"), v))
        if st.stroke_miterlimit != 4.0:
            a.append(raw_attr("stroke-miterlimit", number(st.stroke_miterlimit)))
        if st.stroke_dasharray:
            a.append(raw_attr("stroke-dasharray", " ".join(number(v, precision) for v in st.stroke_dasharray)))
            if st.stroke_dashoffset:
                a.append(raw_attr("stroke-dashoffset", number(st.stroke_dashoffset, precision)))
    if st.opacity != 1.0:
        a.append(raw_attr("opacity", number(st.opacity)))
    if st.paint_order != "normal":
        a.append(attr("paint-order", st.paint_order))
    return a


def drawing_to_svg(drawing: Drawing, precision: int | None = None) -> str:
    """Serialize a drawing; see the module docstring."""
    vb = " ".join(number(v, precision) for v in drawing.viewbox)
    head = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{vb}"'
            f'{raw_attr("width", number(drawing.width))}{raw_attr("height", number(drawing.height))}')
    if drawing.preserve_aspect_ratio:
        head += attr("preserveAspectRatio", drawing.preserve_aspect_ratio)
    for k, v in drawing.data.items():
        head += attr(f"data-{k}", v)
    lines = [head + ">"]
    for p in drawing.paths:
        a = []
        if p.id is not None:
            a.append(attr("id", p.id))
        if p.classes:
            a.append(attr("class", " ".join(p.classes)))
        for k, v in p.data.items():
            a.append(attr(f"data-{k}", v))
        a.append(raw_attr("d", path_data(p, precision)))
        a.extend(_style_attrs(p.style, precision))
        lines.append("<path" + "".join(a) + "/>")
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
