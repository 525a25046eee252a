"""One traversal of the element tree -> :class:`~svgkit.drawing.Drawing`.

An immutable context (current transform, inherited style, viewport, ancestor opacity,
clip reference, ``use`` stack) is passed down the tree once, like usvg's ``State``.
Containers: ``svg`` (root and nested, with viewBox and preserveAspectRatio), ``g``,
``a``, ``switch`` (first child whose conditions hold), ``use`` (of any element,
``symbol`` or ``svg``; ``href`` or ``xlink:href``). Elements that are never rendered
directly (``defs``, ``symbol``, paint servers, ``clipPath``, ``mask``, ``marker``...)
are skipped; content that is not geometry here (text, images, filters, masks, clip
paths, markers) is listed in the warnings.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import shapes, style as css_style
from .clip import clip_to_polygon
from .css import StyleSheets, parse_declarations
from .drawing import Drawing, Path, PathStyle, Subpath
from .errors import ParseError, RefusedError, SvgWarning
from .lexer import numbers, numbers_prefix
from .pathdata import parse_path
from .transform import IDENTITY, Affine, parse_css_transform, parse_transform, parse_viewbox, viewbox_transform
from . import accel
from .units import to_user
from .xmlsafe import DEFAULT_LIMITS, Limits

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_HREF = "{http://www.w3.org/1999/xlink}href"

_SHAPES = frozenset({"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"})
_CONTAINERS = frozenset({"g", "a", "switch", "svg", "use"})
# Never rendered where they stand: definitions, resources and metadata.
_SILENT = frozenset({
    "defs", "symbol", "title", "desc", "metadata", "style", "script",
    "linearGradient", "radialGradient", "pattern", "clipPath", "mask", "marker",
    "filter", "font", "font-face", "glyph", "missing-glyph", "color-profile", "cursor",
    "view", "animate", "animateMotion", "animateTransform", "set", "mpath", "stop",
    "solidcolor", "hatch",
})
# Content that is real but not geometry in this library: said in a warning.
_NOT_GEOMETRY = {
    "text": "text", "image": "image", "foreignObject": "foreignObject",
    "video": "media", "audio": "media", "canvas": "media", "iframe": "media",
}
_PAINT_SERVERS = frozenset({"linearGradient", "radialGradient", "pattern", "solidcolor", "meshgradient", "hatch"})


_NO_DECLARATIONS: dict = {}  # shared, never written to

#: Declarations whose effect on the child context differs per element (warnings name it).
_PER_ELEMENT = frozenset({"transform", "clip-path", "mask", "filter"})

#: Resolved PathStyles by (computed style items, mean scale, opacity, viewport), across documents.
_SHARED_STYLES: dict[tuple, PathStyle] = {}


class _Ctx(NamedTuple):
    ctm: Affine
    style: dict
    viewport: tuple[float, float]
    opacity: float
    clip: str | None
    uses: tuple
    depth: int


def _local(tag) -> str | None:
    """The SVG local name of a tag, or None for comments and foreign-namespace elements."""
    if not isinstance(tag, str):
        return None
    if tag[0] == "{":
        ns, _, name = tag[1:].partition("}")
        return name if ns == SVG_NS else None
    return tag


def _describe(el) -> str:
    name = _local(el.tag) or str(el.tag)
    i = el.get("id")
    return f"<{name} id={i!r}>" if i else f"<{name}> (line {el.sourceline})"


class _Walker:
    def __init__(self, root, source: str, limits: Limits, languages: tuple[str, ...]) -> None:
        self.root = root
        self.source = source
        self.limits = limits
        self.languages = languages
        self.paths: list[Path] = []
        self._counts: dict[tuple[str, str], int] = {}  # insertion-ordered
        self._ids: dict | None = None
        self._visits = 0
        self._sizes: dict = {}
        self._styles: dict = {}
        self._inherits: dict = {}
        self._sheet_only: dict = {}
        self._subs: dict = {}
        sheets = [el.text or "" for el in root.iter("{%s}style" % SVG_NS, "style")
                  if (el.get("type") or "text/css").strip().lower() in ("text/css", "")]
        self.sheets = StyleSheets(root, sheets, self.warn) if any(s.strip() for s in sheets) else None

    # -- helpers ---------------------------------------------------------------------------
    def warn(self, code: str, message: str) -> None:
        # Repeats are counted rather than listed: 5,000 <text> elements make one warning.
        key = (code, message)
        self._counts[key] = self._counts.get(key, 0) + 1

    def final_warnings(self) -> list[SvgWarning]:
        return [SvgWarning(code, f"{self.source}: {msg}" + (f" ({n} times)" if n > 1 else ""))
                for (code, msg), n in self._counts.items()]

    def element_by_id(self, ident: str):
        if self._ids is None:
            self._ids = {}
            for el in self.root.iter():
                i = el.get("id")
                if i is not None:
                    self._ids.setdefault(i.strip(), el)
        return self._ids.get(ident)

    def href_target(self, el):
        href = el.get("href")
        if href is None:
            href = el.get(XLINK_HREF)
        if href is None:
            return None, None
        href = href.strip()
        if not href.startswith("#"):
            return None, href
        return self.element_by_id(href[1:]), href

    def url_target(self, value: str):
        """``url(#id)`` (quoted or not) -> (element or None, fallback text)."""
        inner, _, rest = value[4:].partition(")")
        ident = inner.strip().strip("'\"")
        if ident.startswith("#"):
            ident = ident[1:]
        return self.element_by_id(ident), rest.strip()

    def conditions_pass(self, el) -> bool:
        attrib = el.attrib
        if "requiredExtensions" in attrib:
            return False  # no extension is supported; empty also evaluates to false
        langs = attrib.get("systemLanguage")
        if langs is not None:
            wanted = [t.strip().lower() for t in langs.split(",") if t.strip()]
            # SVG 1.1 5.8.5: a user language matches a tag equal to it or a tag it prefixes
            # up to a "-" (user "en" matches "en-US").
            return any(w == u or w.startswith(u + "-") for w in wanted for u in self.languages)
        return True

    # -- style -----------------------------------------------------------------------------
    def inherit(self, parent: dict, decl: dict) -> dict:
        """css_style.inherit, memoized so siblings with equal declarations share one style object."""
        key = (id(parent), tuple(decl.items()))
        hit = self._inherits.get(key)
        if hit is not None and hit[0] is parent:
            return hit[1]
        out = css_style.inherit(parent, decl)
        self._inherits[key] = (parent, out)
        return out

    def declarations(self, el) -> dict[str, str]:
        """The element's declarations in cascade order (style.declared); read-only, since
        elements styled by the sheets alone share one dict per matching rule list."""
        attrib = el.attrib
        sheet = self.sheets.declarations(el) if self.sheets is not None else ()
        st = attrib.get("style")
        if st is None and sheet and not css_style.PROPERTIES.intersection(attrib.keys()):
            hit = self._sheet_only.get(id(sheet))
            if hit is not None and hit[0] is sheet:
                return hit[1]
            out = css_style.declared({}, sheet, ())
            self._sheet_only[id(sheet)] = (sheet, out)
            return out
        return css_style.declared(attrib, sheet, parse_declarations(st) if st else ())

    def paint(self, value: str, color: str, el) -> str:
        value = value.strip()
        if value == "currentColor" or value.lower() == "currentcolor":
            return color
        if value.startswith("url("):
            target, fallback = self.url_target(value)
            if target is None:
                if fallback:
                    return self.paint(fallback, color, el)
                return "none"
            name = _local(target.tag)
            if name not in _PAINT_SERVERS:
                return fallback or "none"
            if fallback and fallback != "none":
                self.warn("paint-server", f"{_describe(el)} uses a {name}; drawn with its fallback {fallback}")
                return self.paint(fallback, color, el)
            solid = self.gradient_color(target)
            self.warn("paint-server", f"{_describe(el)} uses a {name}; drawn in one color ({solid})")
            return solid
        return value

    def gradient_stops(self, el, depth: int = 0) -> list:
        """A paint server's stops as (offset, stop-color, stop-opacity), following href chains."""
        stops = []
        for stop in el:
            if _local(stop.tag) == "stop":
                decl = self.declarations(stop)
                off = css_style.number(stop.get("offset", "0").strip(), 0.0)
                stops.append((min(1.0, max(0.0, off)), decl.get("stop-color", "black"),
                              css_style.opacity(decl.get("stop-opacity", "1"))))
        if not stops:
            target, _ = self.href_target(el)
            if target is not None and depth < 16:
                return self.gradient_stops(target, depth + 1)
        return stops

    def gradient_color(self, el) -> str:
        """A paint server's stand-in solid color: the mean of its gradient over offsets [0, 1]."""
        return css_style.mean_color(self.gradient_stops(el))

    # -- traversal -------------------------------------------------------------------------
    def walk_children(self, el, ctx: _Ctx) -> None:
        for child in el:
            self.walk(child, ctx)

    def walk(self, el, ctx: _Ctx) -> None:
        name = _local(el.tag)
        if name is None:
            return
        if name in _SILENT:
            return
        self._visits += 1
        if self._visits > self.limits.max_elements:
            raise RefusedError(f"{self.source}: more than {self.limits.max_elements} elements after expanding <use>")
        if ctx.depth > self.limits.max_depth:
            raise RefusedError(f"{self.source}: nesting deeper than {self.limits.max_depth}")
        if name in _NOT_GEOMETRY:
            self.warn(_NOT_GEOMETRY[name], f"<{name}> is not geometry here and was skipped")
            return
        if name not in _SHAPES and name not in _CONTAINERS:
            return  # unknown elements are not rendered (SVG 2 section 5.10)
        attrib = el.attrib
        if attrib and not self.conditions_pass(el):
            return
        decl = self.declarations(el) if attrib else _NO_DECLARATIONS
        if decl.get("display") == "none":
            return
        t = attrib.get("transform")
        # Siblings styled alike (scene map paths, icon strokes) get the same child context:
        # without a transform and without the properties that warn per element, it is a
        # function of (parent context, declarations) alone.
        plain = t is None and not _PER_ELEMENT.intersection(decl)
        if plain:
            hit = self._subs.get((id(ctx), id(decl)))
            if hit is not None and hit[0] is ctx and hit[1] is decl:
                self.enter(el, name, hit[2], decl, t)
                return
        inherited = self.inherit(ctx.style, decl) if decl else ctx.style
        ctm = ctx.ctm
        css_t = decl.get("transform")
        if (css_t is not None or t is not None) and name != "svg":
            # The CSS property beats the attribute (CSS Transforms 1 section 7; resvg, cairosvg).
            text, parser, what = (css_t, parse_css_transform, "CSS transform") if css_t is not None \
                else (t, parse_transform, "transform")
            parsed = parser(text)
            if parsed is None:
                self.warn("transform", f"invalid {what} {text!r} on {_describe(el)} ignored")
            else:
                if "transform-origin" in decl:
                    ox, oy = self.origin(decl["transform-origin"], ctx, inherited)
                    parsed = Affine.translate(ox, oy) @ parsed @ Affine.translate(-ox, -oy)
                ctm = ctm @ parsed
        opacity = ctx.opacity
        if "opacity" in decl:
            opacity *= css_style.opacity(css_style.own(decl, "opacity"))
        clip = ctx.clip
        for prop, code in (("clip-path", "clip-path"), ("mask", "mask"), ("filter", "filter")):
            v = decl.get(prop)
            if v is not None and v != "none":
                self.warn(code, f"{prop} on {_describe(el)} not applied (the reference stays in Path.clip_path)"
                          if prop == "clip-path" else f"{prop} on {_describe(el)} not applied")
                if prop == "clip-path":
                    clip = v
        sub = _Ctx(ctm, inherited, ctx.viewport, opacity, clip, ctx.uses, ctx.depth + 1)
        if plain:
            self._subs[(id(ctx), id(decl))] = (ctx, decl, sub)
        self.enter(el, name, sub, decl, t)

    def enter(self, el, name: str, sub: _Ctx, decl: dict, t: str | None) -> None:
        """Render one element in its own context ``sub`` (``t``: its transform attribute)."""
        if name in _SHAPES:
            self.shape(el, name, sub, decl)
        elif name == "g" or name == "a":
            self.walk_children(el, sub)
        elif name == "switch":
            for child in el:
                cname = _local(child.tag)
                if cname is None or cname in ("title", "desc", "metadata"):
                    continue
                if not child.attrib or self.conditions_pass(child):
                    self.walk(child, sub)
                    break
        elif name == "svg":
            self.nested_svg(el, sub, decl, t)
        else:
            self.use(el, sub)

    def origin(self, text: str, ctx: _Ctx, st: dict) -> tuple[float, float]:
        """``transform-origin`` -> a point in user units (CSS Transforms 1; the z part is ignored).

        Percentages are of the nearest viewport (the reference box of SVG elements is the
        view box); a single value leaves the other axis centred.
        """
        words = (text.split() + ["center"])[:2]
        if words[0] in ("top", "bottom") or words[1] in ("left", "right"):
            words.reverse()  # "top left" names y first
        keyword = {"left": "0%", "right": "100%", "top": "0%", "bottom": "100%", "center": "50%"}
        fs = self.font_size(st)
        x, y = (keyword.get(w, w) for w in words)
        return (to_user(x, axis="x", viewport=ctx.viewport, font_size=fs, default=0.0) or 0.0,
                to_user(y, axis="y", viewport=ctx.viewport, font_size=fs, default=0.0) or 0.0)

    @staticmethod
    def font_size(st: dict) -> float:
        return to_user(st.get("font-size", "16"), default=16.0) or 16.0

    def length(self, el, attr: str, axis: str, ctx: _Ctx, default: float | None = 0.0) -> float | None:
        v = el.get(attr)
        if v is None:
            return default
        out = to_user(v, axis=axis, viewport=ctx.viewport, font_size=self.font_size(ctx.style))
        if out is None:
            self.warn("attribute", f"invalid {attr}={v!r} on {_describe(el)}")
            return default
        return out

    def nested_svg(self, el, ctx: _Ctx, decl: dict, transform: str | None) -> None:
        x = self.length(el, "x", "x", ctx)
        y = self.length(el, "y", "y", ctx)
        w = self.length(el, "width", "x", ctx, None)
        h = self.length(el, "height", "y", ctx, None)
        self.viewport_content(el, el, ctx, x or 0.0, y or 0.0, w, h, transform)

    def viewport_content(self, el, content, ctx: _Ctx, x: float, y: float, w: float | None, h: float | None,
                         transform: str | None = None) -> None:
        """Render ``content``'s children in a new viewport (nested svg, or a used symbol/svg)."""
        vb = parse_viewbox(content.get("viewBox"))
        if w is None:
            w = to_user("100%", axis="x", viewport=ctx.viewport) or 0.0
        if h is None:
            h = to_user("100%", axis="y", viewport=ctx.viewport) or 0.0
        if w <= 0 or h <= 0:
            return
        outer = ctx.ctm
        if transform is not None:  # SVG 2: transform on a nested svg applies in the parent's space
            parsed = parse_transform(transform)
            if parsed is not None:
                outer = outer @ parsed
        if vb is not None:
            ctm = outer @ viewbox_transform(vb, w, h, content.get("preserveAspectRatio"), x, y)
            viewport = (vb[2], vb[3])
        else:
            ctm = outer @ Affine.translate(x, y)
            viewport = (w, h)
        first = len(self.paths)
        self.walk_children(content, ctx._replace(ctm=ctm, viewport=viewport))
        overflow = (content.get("overflow") or el.get("overflow") or "hidden").strip()
        if overflow in ("hidden", "scroll") and len(self.paths) > first:
            # The viewport clips its content (UA style sheet: overflow hidden on svg and symbol).
            corners = outer.apply(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=np.float64))
            kept: list[Path] = []
            for p in self.paths[first:]:
                clipped = clip_to_polygon(p, corners)
                if clipped is None:
                    kept.append(p)
                    continue
                kept.extend(clipped)
                if p.style.stroke != "none":
                    self.warn("clip", f"{_describe(el)} clips a stroke: it is cut at the viewport edge, "
                                      "without the half width that reaches past it")
            self.paths[first:] = kept

    def expanded_size(self, el, active: frozenset = frozenset()) -> int:
        """How many elements ``el`` becomes once every ``use`` inside it is expanded (memoized).

        Lets a ``use`` bomb (each level using the previous twice) be refused before any work.
        """
        memo = self._sizes
        if el in memo:
            return memo[el]
        n = 0
        for node in el.iter():
            n += 1
            if _local(node.tag) == "use":
                target, _ = self.href_target(node)
                if target is not None and target not in active and target is not el:
                    n += self.expanded_size(target, active | {el})
            if n > self.limits.max_elements:
                break
        memo[el] = n
        return n

    def use(self, el, ctx: _Ctx) -> None:
        target, href = self.href_target(el)
        if target is None:
            if href is not None:
                self.warn("use", f"{_describe(el)} refers to {href!r}, which is not in the document")
            return
        if target in ctx.uses or any(a is target for a in el.iterancestors()):
            raise RefusedError(f"{self.source}: {_describe(el)} refers to {href!r} in a cycle")
        if self._visits + self.expanded_size(target) > self.limits.max_elements:
            raise RefusedError(f"{self.source}: {_describe(el)} expands to more than "
                               f"{self.limits.max_elements} elements")
        x = self.length(el, "x", "x", ctx)
        y = self.length(el, "y", "y", ctx)
        ctm = ctx.ctm @ Affine.translate(x or 0.0, y or 0.0)
        sub = ctx._replace(ctm=ctm, uses=ctx.uses + (target,))
        tname = _local(target.tag)
        if tname in ("symbol", "svg"):
            decl = self.declarations(target)
            if decl.get("display") == "none":
                return
            inherited = css_style.inherit(sub.style, decl) if decl else sub.style
            opacity = sub.opacity * css_style.opacity(css_style.own(decl, "opacity")) if "opacity" in decl else sub.opacity
            sub = sub._replace(style=inherited, opacity=opacity)
            w = self.length(el, "width", "x", ctx, None)
            h = self.length(el, "height", "y", ctx, None)
            if w is None:
                w = self.length(target, "width", "x", ctx, None)
            if h is None:
                h = self.length(target, "height", "y", ctx, None)
            # The target's own x/y still place it (SVG 2 section 5.6); use's x/y came on top.
            tx = self.length(target, "x", "x", ctx) or 0.0
            ty = self.length(target, "y", "y", ctx) or 0.0
            self.viewport_content(el, target, sub, tx, ty, w, h, target.get("transform") if tname == "svg" else None)
        elif tname in _SILENT and tname not in ("defs",):
            return
        else:
            self.walk(target, sub)

    # -- shapes ----------------------------------------------------------------------------
    def shape(self, el, name: str, ctx: _Ctx, decl: dict) -> None:
        st = ctx.style
        if name == "path":
            d = el.get("d")
            if not d:
                return
            ctm = ctx.ctm
            fast = accel.core.parse_path(d, None if ctm.is_identity else tuple(ctm)) if accel.core is not None else None
            if fast is not None:
                kinds, pts, subpaths, error = fast
                if error:
                    self.warn("path-data", f"{error} in {_describe(el)}: kept {len(kinds)} segments")
                if not subpaths:
                    return
                if st.get("visibility", "visible") in ("hidden", "collapse"):
                    return
                self.emit(el, name, np.frombuffer(kinds, np.uint8),
                          np.frombuffer(pts, np.float64).reshape(-1, 4, 2), subpaths, ctx)
                return
            pd = parse_path(d)
            if pd.error:
                self.warn("path-data", f"{pd.error} in {_describe(el)}: kept {len(pd.kinds)} segments")
        elif name == "rect":
            rx = self.length(el, "rx", "x", ctx, None)
            ry = self.length(el, "ry", "y", ctx, None)
            if el.get("rx", "").strip() == "auto":
                rx = None
            pd = shapes.rect(self.length(el, "x", "x", ctx), self.length(el, "y", "y", ctx),
                             self.length(el, "width", "x", ctx), self.length(el, "height", "y", ctx), rx, ry)
        elif name == "circle":
            r = self.length(el, "r", "xy", ctx)
            pd = shapes.ellipse(self.length(el, "cx", "x", ctx), self.length(el, "cy", "y", ctx), r, r)
        elif name == "ellipse":
            rx = self.length(el, "rx", "x", ctx, None)
            ry = self.length(el, "ry", "y", ctx, None)
            # SVG 2: rx/ry "auto" (missing, or negative hence invalid) take the other radius.
            if rx is not None and rx < 0:
                rx = None
            if ry is not None and ry < 0:
                ry = None
            if rx is None:
                rx = ry
            if ry is None:
                ry = rx
            pd = shapes.ellipse(self.length(el, "cx", "x", ctx), self.length(el, "cy", "y", ctx), rx or 0.0, ry or 0.0)
        elif name == "line":
            pd = shapes.line(self.length(el, "x1", "x", ctx), self.length(el, "y1", "y", ctx),
                             self.length(el, "x2", "x", ctx), self.length(el, "y2", "y", ctx))
        else:
            text = el.get("points", "")
            pts, ok = numbers_prefix(text)
            if not ok or len(pts) % 2:
                self.warn("points", f"points of {_describe(el)} have an error; kept {len(pts) // 2} points")
            pd = shapes.poly(pts[: len(pts) // 2 * 2], closed=name == "polygon")
        if not pd.subpaths:
            return
        vis = st.get("visibility", "visible")
        if vis in ("hidden", "collapse"):
            return
        pts = np.array(pd.coords, dtype=np.float64).reshape(-1, 4, 2)
        if not ctx.ctm.is_identity:
            pts = ctx.ctm.apply(pts)
        self.emit(el, name, np.array(pd.kinds, dtype=np.uint8), pts, pd.subpaths, ctx)

    def emit(self, el, name: str, kinds: np.ndarray, pts: np.ndarray, subpaths: list[tuple[int, bool]],
             ctx: _Ctx) -> None:
        """Append one Path: ``kinds`` [n] and ``pts`` [n, 4, 2] already in the drawing's user
        space, cut into subpaths at ``(first segment, closed)``."""
        st = ctx.style
        ctm = ctx.ctm
        if len(subpaths) == 1:
            subs = [Subpath(kinds, pts, subpaths[0][1])]
        else:
            ends = [s[0] for s in subpaths[1:]] + [len(kinds)]
            subs = [Subpath(kinds[a:b], pts[a:b], closed) for (a, closed), b in zip(subpaths, ends)]
        # Sibling paths usually share one computed style object and one transform: resolve
        # the style, the stroke check and the marker check once per context.
        key = (id(st), id(ctm), ctx.opacity, ctx.viewport)
        hit = self._styles.get(key)
        if hit is not None and hit[0] is st and hit[1] is ctm:
            style, skewed_stroke, markers = hit[2], hit[3], hit[4]
        else:
            if st.get("fill", "").startswith("url(") or st.get("stroke", "").startswith("url("):
                style = self.path_style(st, ctm, ctx, el)  # paint servers: this document's
            else:
                # Without paint servers the style is a function of these values alone, so
                # documents that share a look (an icon set) share the resolved PathStyle.
                shared = (tuple(st.items()), ctm.mean_scale, ctx.opacity, ctx.viewport)
                style = _SHARED_STYLES.get(shared)
                if style is None:
                    style = self.path_style(st, ctm, ctx, el)
                    if len(_SHARED_STYLES) > 4096:
                        _SHARED_STYLES.clear()
                    _SHARED_STYLES[shared] = style
            skewed_stroke = style.stroke != "none" and style.stroke_width > 0 and not ctm.is_conformal
            markers = (st.get("marker-start", "none") != "none" or st.get("marker-mid", "none") != "none"
                       or st.get("marker-end", "none") != "none")
            if not (style.fill.startswith("url(") or st.get("fill", "").startswith("url(")
                    or st.get("stroke", "").startswith("url(")):
                self._styles[key] = (st, ctm, style, skewed_stroke, markers)
        if skewed_stroke:
            self.warn("stroke-transform", f"stroke of {_describe(el)} is under a non-uniform transform; "
                                          "its width is the mean scale")
        if markers and name in ("path", "line", "polyline", "polygon"):
            self.warn("marker", f"markers on {_describe(el)} are not drawn")
        attrib = el.attrib
        cls = attrib.get("class")
        data = {k[5:]: v for k, v in attrib.items() if k.startswith("data-")}
        self.paths.append(Path(
            subs, style, tag=name, id=attrib.get("id"),
            classes=tuple(cls.split()) if cls else (), data=data, clip_path=ctx.clip,
        ))

    def path_style(self, st: dict, ctm: Affine, ctx: _Ctx, el) -> PathStyle:
        """Computed style text -> resolved PathStyle, lengths in the drawing's user units."""
        color = st.get("color", "black")
        fill = self.paint(st.get("fill", "black"), color, el)
        stroke = self.paint(st.get("stroke", "none"), color, el)
        scale = ctm.mean_scale
        viewport = ctx.viewport
        fs = self.font_size(st)
        sw = to_user(st.get("stroke-width", "1"), axis="xy", viewport=viewport, font_size=fs, default=1.0)
        if sw is None or sw < 0:
            sw = 1.0
        dash = None
        dv = st.get("stroke-dasharray", "none")
        if dv != "none":
            vals = [to_user(v, axis="xy", viewport=viewport, font_size=fs) for v in dv.replace(",", " ").split()]
            if vals and all(v is not None and v >= 0 for v in vals) and sum(vals) > 0:
                dash = tuple(v * scale for v in vals)
        fill_rule = st.get("fill-rule", "nonzero")
        return PathStyle(
            fill=fill,
            fill_opacity=css_style.opacity(st.get("fill-opacity", "1")),
            fill_rule=fill_rule if fill_rule in ("nonzero", "evenodd") else "nonzero",
            stroke=stroke,
            stroke_width=sw * scale,
            stroke_opacity=css_style.opacity(st.get("stroke-opacity", "1")),
            stroke_linecap=st.get("stroke-linecap", "butt"),
            stroke_linejoin=st.get("stroke-linejoin", "miter"),
            stroke_miterlimit=max(1.0, css_style.number(st.get("stroke-miterlimit", "4"), 4.0)),
            stroke_dasharray=dash,
            stroke_dashoffset=(to_user(st.get("stroke-dashoffset", "0"), axis="xy", viewport=viewport,
                                       font_size=fs, default=0.0) or 0.0) * scale,
            opacity=ctx.opacity,
            paint_order=st.get("paint-order", "normal"),
        )


def _root_size(root, source: str, font_size: float = 16.0):
    vb = parse_viewbox(root.get("viewBox"))  # an invalid viewBox is ignored, as browsers do

    def dim(attr: str, axis: int) -> float | None:
        v = root.get(attr)
        if v is None:
            return None
        v = v.strip()
        if v.endswith("%"):
            # A percentage of an unknown outer viewport: take it of the viewBox, like cairosvg.
            if vb is None:
                return None
            return vb[2 + axis] * float(numbers(v[:-1])[0] if numbers(v[:-1]) else 100.0) / 100.0
        return to_user(v, font_size=font_size)

    w, h = dim("width", 0), dim("height", 1)
    if vb is not None:
        if w is None and h is None:
            w, h = vb[2], vb[3]
        elif w is None:
            w = h * vb[2] / vb[3]
        elif h is None:
            h = w * vb[3] / vb[2]
    if (w is not None and w <= 0) or (h is not None and h <= 0):
        # SVG 2 section 8.2: zero disables rendering, negative is an error; either way no drawing.
        raise ParseError(f"{source}: no usable size: the root <svg> has a zero or negative width or height")
    return vb, w, h


def parse_tree(root, source: str = "<svg>", limits: Limits = DEFAULT_LIMITS,
               languages: tuple[str, ...] = ("en",)) -> Drawing:
    """Turn a parsed lxml root element into a :class:`Drawing`.

    Parameters
    ----------
    root : lxml element whose local name is ``svg``.
    source : the name used in warnings and errors.
    languages : user languages for ``systemLanguage``, lowercase BCP 47 tags.

    Raises
    ------
    ParseError : the root is not ``<svg>``, or there is no usable size.
    RefusedError : a ``use`` cycle, or too many elements after expanding ``use``.
    """
    if _local(root.tag) != "svg":
        raise ParseError(f"{source}: not an SVG document (the root element is <{root.tag}>)")
    vb, w, h = _root_size(root, source)
    walker = _Walker(root, source, limits, tuple(lang.lower() for lang in languages))
    sized = w is not None and h is not None
    # Without a size, percentages resolve against 100 x 100 and the size comes from the content.
    viewbox = vb if vb is not None else (0.0, 0.0, w if w is not None else 100.0, h if h is not None else 100.0)
    ctm = IDENTITY
    t = root.get("transform")
    if t is not None:
        parsed = parse_transform(t)
        if parsed is not None and not parsed.is_identity:
            # On the root the transform acts on the canvas (px); express it in viewBox units.
            to_px = viewbox_transform(viewbox, w, h, root.get("preserveAspectRatio"))
            ctm = to_px.inverse() @ parsed @ to_px
    decl = walker.declarations(root)
    st = css_style.inherit(dict(css_style.INHERITED), decl)
    opacity = css_style.opacity(css_style.own(decl, "opacity")) if "opacity" in decl else 1.0
    ctx = _Ctx(ctm, st, (viewbox[2], viewbox[3]), opacity, None, (), 1)
    if decl.get("display") != "none" and walker.conditions_pass(root):
        walker.walk_children(root, ctx)
    if not sized:
        # resvg's behaviour: the content's extent from the origin (browsers would use 300 x 150).
        pts = [s.points.reshape(-1, 2) for p in walker.paths for s in p.subpaths]
        hi = np.concatenate(pts).max(axis=0) if pts else np.array([100.0, 100.0])
        w = w if w is not None else (float(hi[0]) if hi[0] > 0 else 100.0)
        h = h if h is not None else (float(hi[1]) if hi[1] > 0 else 100.0)
        viewbox = (0.0, 0.0, w, h)
        walker.warn("size", f"the root <svg> has no viewBox and no width or height; using {w:g} x {h:g} "
                            "from the content")
    data = {k[5:]: v for k, v in root.attrib.items() if k.startswith("data-")}
    return Drawing(walker.paths, tuple(float(v) for v in viewbox), float(w), float(h),
                   root.get("preserveAspectRatio"), walker.final_warnings(), IDENTITY, source, data)
