"""The cascade and inheritance of the presentation properties svgkit resolves.

For each element, declarations come in this order, later winning (CSS Cascade 4 with
SVG 2 section 6.8): presentation attributes (``fill="red"``), then matching ``<style>``
rules by specificity and order, then the ``style`` attribute; ``!important`` rules of
sheets, then of the ``style`` attribute, beat all of them. ``inherit`` takes the
parent's value; ``initial`` the default.

``currentColor`` stays a keyword while it inherits and is resolved against the
element's own ``color`` when a path is emitted (resvg test ``structure/style`` cases
"currentColor for fill before color").
"""

from __future__ import annotations

from types import MappingProxyType

#: Inherited properties and their initial values.
INHERITED = MappingProxyType({
    "fill": "black",
    "fill-opacity": "1",
    "fill-rule": "nonzero",
    "stroke": "none",
    "stroke-width": "1",
    "stroke-opacity": "1",
    "stroke-linecap": "butt",
    "stroke-linejoin": "miter",
    "stroke-miterlimit": "4",
    "stroke-dasharray": "none",
    "stroke-dashoffset": "0",
    "visibility": "visible",
    "color": "black",
    "font-size": "16",
    "paint-order": "normal",
    "marker-start": "none",
    "marker-mid": "none",
    "marker-end": "none",
    "clip-rule": "nonzero",
})

#: Properties that apply to one element only, with initial values.
NOT_INHERITED = MappingProxyType({
    "opacity": "1",
    "display": "inline",
    "clip-path": "none",
    "mask": "none",
    "filter": "none",
    "transform-origin": "0 0",
    "stop-color": "black",
    "stop-opacity": "1",
})

PROPERTIES = frozenset(INHERITED) | frozenset(NOT_INHERITED) | {"marker", "transform"}

Style = dict  # property name -> specified value text


def declared(attrib, sheet_decls, style_attr_decls) -> dict[str, str]:
    """Merge one element's declarations in cascade order; see the module docstring.

    ``attrib`` is the element's attribute mapping; the other two are lists of
    ``(name, value, important)``.
    """
    out: dict[str, str] = {}
    for name in PROPERTIES.intersection(attrib.keys()):
        if name != "transform":  # the attribute is read by the tree walk; CSS transform lands here
            out[name] = attrib[name].strip()
    important: dict[str, str] = {}
    for decls in (sheet_decls, style_attr_decls):
        for name, value, imp in decls:
            if name in PROPERTIES:
                if imp:
                    important[name] = value
                else:
                    out[name] = value
    out.update(important)
    if "marker" in out:
        m = out.pop("marker")
        for side in ("marker-start", "marker-mid", "marker-end"):
            out.setdefault(side, m)
    return out


def inherit(parent: Style, decl: dict[str, str]) -> Style:
    """The computed inherited properties of an element: its parent's, overridden by ``decl``.

    Returns the parent's dict itself when nothing inherited changes, so plain trees
    share one style object.
    """
    changes = {}
    for name, value in decl.items():
        if name not in INHERITED:
            continue
        if value == "inherit":
            continue
        if value == "initial":
            value = INHERITED[name]
        if parent.get(name) != value:
            changes[name] = value
    if not changes:
        return parent
    merged = dict(parent)
    merged.update(changes)
    return merged


def own(decl: dict[str, str], name: str, parent_value: str | None = None) -> str:
    """A non-inherited property's specified value (``inherit`` takes ``parent_value``)."""
    value = decl.get(name)
    if value is None or value == "initial":
        return NOT_INHERITED[name]
    if value == "inherit":
        return parent_value if parent_value is not None else NOT_INHERITED[name]
    return value


def number(value: str, default: float) -> float:
    """A plain number or percentage (``"50%"`` is 0.5) clamped to nothing; default when invalid."""
    try:
        if value.endswith("%"):
            return float(value[:-1]) / 100.0
        return float(value)
    except ValueError:
        return default


def opacity(value: str) -> float:
    """An alpha value, clamped to [0, 1] as CSS Color 4 says."""
    return min(1.0, max(0.0, number(value, 1.0)))


def mean_color(stops: list[tuple[float, str, float]]) -> str:
    """The average color of a gradient with ``(offset, color, opacity)`` stops, as CSS text.

    Colors are parsed by tinycss2 (CSS Color 3); the gradient is integrated over [0, 1]
    with the first and last stop colors padding the ends. No stops: ``"none"``.

    >>> mean_color([(0, "black", 1), (1, "white", 1)])
    'rgb(127.5,127.5,127.5)'
    """
    from tinycss2.color3 import parse_color

    pts = []
    for off, color, alpha in stops:
        c = parse_color(color)
        if c is None or isinstance(c, str):  # invalid or currentColor
            c = parse_color("black")
        pts.append((off, c.red, c.green, c.blue, c.alpha * alpha))
    if not pts:
        return "none"
    offs = sorted(pts, key=lambda p: p[0])
    acc = [0.0, 0.0, 0.0, 0.0]
    knots = [(0.0, *offs[0][1:])] + offs + [(1.0, *offs[-1][1:])]
    for a, b in zip(knots, knots[1:]):
        w = max(0.0, b[0] - a[0])
        for i in range(4):
            acc[i] += w * (a[i + 1] + b[i + 1]) / 2
    al = acc[3]
    r, g, bl = (round(v * 255, 3) for v in acc[:3])
    rgb = ",".join(f"{v:g}" for v in (r, g, bl))
    return f"rgb({rgb})" if al >= 0.999 else f"rgba({rgb},{al:.3g})"
