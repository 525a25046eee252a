"""``<style>`` sheets and ``style`` attributes -> declarations per element.

Selectors are matched by cssselect2 and sheets tokenized by tinycss2 (both are
already cairosvg's dependencies, and are the field's standard CSS tooling in Python):
type, class, id, attribute, universal, combinators and structural pseudo-classes all
work. At-rules (``@media``, ``@import``, ``@font-face``) are skipped with a warning,
since no media or external sheet is evaluated.
"""

from __future__ import annotations

import functools
import re
from typing import Iterable, NamedTuple

import cssselect2
import tinycss2

#: One declaration: (property name, value text, !important).
Declaration = tuple[str, str, bool]


def parse_declarations(text: str) -> list[Declaration]:
    """Parse a ``style`` attribute (``"fill: red; stroke: blue !important"``).

    The common case (no comment, no url() or quoted value) takes a fast split; the rest
    goes through tinycss2, which knows where a ``;`` inside ``url(data:...;...)`` belongs.

    >>> parse_declarations("fill:red; STROKE : blue!important;;")
    [('fill', 'red', False), ('stroke', 'blue', True)]
    """
    if "(" in text or "/*" in text or '"' in text or "'" in text:
        out = []
        for d in tinycss2.parse_blocks_contents(text, skip_comments=True, skip_whitespace=True):
            if d.type == "declaration":
                out.append((d.lower_name, tinycss2.serialize(d.value).strip(), d.important))
        return out
    out = []
    for part in text.split(";"):
        name, sep, value = part.partition(":")
        if not sep:
            continue
        name = name.strip().lower()
        value = value.strip()
        important = False
        if value.endswith("important"):
            head, bang, _ = value.rpartition("!")
            if bang and _.strip().lower() == "important":
                value, important = head.strip(), True
        if name and value:
            out.append((name, value, important))
    return out


#: Class attribute words, split as cssselect2 splits them (ASCII whitespace).
_CLASS_WORDS = re.compile("[^ \t\r\n\f]+").findall


class _Simple(NamedTuple):
    """A compound selector of a type (or ``*``), an id and classes only: ``path.map#a``."""

    specificity: tuple[int, int, int]
    order: int
    tag: str | None
    id: str | None
    classes: frozenset
    decls: list


def _simple_selectors(prelude, start_order: int) -> list[tuple] | None:
    """A rule's selector list as ``(specificity, order, tag, id, classes)`` when every
    selector is a compound of type/universal, id and class selectors; None otherwise
    (combinators, attributes, pseudo-classes: cssselect2 matches those)."""
    out: list[tuple] = []
    tag = ident = None
    classes: list[str] = []
    seen = False  # something in the current compound
    after_space = False
    tokens = list(prelude) + [None]
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t is None or (t.type == "literal" and t.value == ","):
            if not seen:
                return None
            out.append(((1 if ident else 0, len(classes), 1 if tag else 0), start_order + len(out),
                        tag, ident, frozenset(classes)))
            tag = ident = None
            classes = []
            seen = after_space = False
        elif t.type == "whitespace":
            after_space = seen
        elif after_space:
            return None  # a descendant combinator
        elif t.type == "ident" and not seen:
            tag, seen = t.value, True
        elif t.type == "literal" and t.value == "*" and not seen:
            seen = True
        elif t.type == "hash" and t.is_identifier and ident is None:
            ident, seen = t.value, True
        elif (t.type == "literal" and t.value == "." and i + 1 < len(tokens) and tokens[i + 1] is not None
              and tokens[i + 1].type == "ident"):
            classes.append(tokens[i + 1].value)
            seen = True
            i += 1
        else:
            return None
        i += 1
    return out


class _Rules(NamedTuple):
    """The parsed sheets of a document: what does not depend on its elements."""

    simple: dict | None  # index key -> [_Simple], when every selector is simple
    matcher: cssselect2.Matcher | None  # otherwise
    count: int
    warnings: tuple[tuple[str, str], ...]


@functools.lru_cache(maxsize=64)
def _compile(sheets: tuple[str, ...]) -> _Rules:
    """Parse and compile the sheets once per distinct text (a dataset's scenes share one)."""
    matcher = cssselect2.Matcher()
    simple: list[_Simple] | None = []
    warnings: list[tuple[str, str]] = []
    count = 0
    for css in sheets:
        for rule in tinycss2.parse_stylesheet(css, skip_comments=True, skip_whitespace=True):
            if rule.type == "at-rule":
                warnings.append(("css", f"CSS at-rule @{rule.lower_at_keyword} skipped"))
                continue
            if rule.type != "qualified-rule":
                continue
            decls = [
                (d.lower_name, tinycss2.serialize(d.value).strip(), d.important)
                for d in tinycss2.parse_blocks_contents(rule.content, skip_comments=True, skip_whitespace=True)
                if d.type == "declaration"
            ]
            try:
                selectors = cssselect2.compile_selector_list(rule.prelude)
            except cssselect2.SelectorError as e:
                warnings.append(("css", f"CSS selector {tinycss2.serialize(rule.prelude).strip()!r} skipped: {e}"))
                continue
            kept = [sel for sel in selectors if sel.pseudo_element is None]
            for sel in kept:
                matcher.add_selector(sel, decls)
            if simple is not None:
                found = _simple_selectors(rule.prelude, count) if len(kept) == len(selectors) else None
                if found is None or len(found) != len(kept) or [f[0] for f in found] != [k.specificity for k in kept]:
                    simple = None
                else:
                    simple.extend(_Simple(*f, decls) for f in found)
            count += len(kept)
    index: dict | None = None
    if simple is not None:
        # Each selector under one key it requires (id, else a class, else its type, else
        # ""), so an element only tries the selectors that could match it.
        index = {}
        for sel in simple:
            key = ("#", sel.id) if sel.id else (".", min(sel.classes)) if sel.classes else ("", sel.tag or "")
            index.setdefault(key, []).append(sel)
    return _Rules(index, None if index is not None else matcher, count, tuple(warnings))


class StyleSheets:
    """All ``<style>`` sheets of one document, matched against its elements.

    ``declarations(element)`` gives the element's matching declarations in cascade
    order (specificity, then source order), or ``()``. The sheets are parsed once per
    distinct text; when every selector is a compound of type, class and id selectors
    (scene files, most icons) elements are matched on demand from an index, and equal
    (tag, id, class) triples share one answer. Anything else is matched by cssselect2
    over the whole tree.
    """

    def __init__(self, root, sheets: Iterable[str], warn) -> None:
        rules = _compile(tuple(sheets))
        for code, message in rules.warnings:
            warn(code, message)
        self._simple = rules.simple
        self._memo: dict = {}
        self._matches: dict = {}
        if rules.count == 0 or rules.matcher is None:
            return
        for wrapper in cssselect2.ElementWrapper.from_xml_root(root).iter_subtree():
            found = rules.matcher.match(wrapper)
            if found:
                # match() returns (specificity, order, pseudo, payload); sort = cascade order.
                found.sort(key=lambda m: (m[0], m[1]))
                self._matches[wrapper.etree_element] = [d for m in found for d in m[3]]

    def declarations(self, element) -> list[Declaration] | tuple:
        if self._simple is None:
            return self._matches.get(element, ())
        tag = element.tag
        local = tag.rpartition("}")[2] if isinstance(tag, str) else ""
        ident = element.get("id")
        cls = element.get("class")
        key = (local, ident, cls)
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        classes = frozenset(_CLASS_WORDS(cls)) if cls else frozenset()
        index = self._simple
        cands = list(index.get(("", ""), ()))
        cands += index.get(("", local), ())
        if ident is not None:
            cands += index.get(("#", ident), ())
        for c in classes:
            cands += index.get((".", c), ())
        found = [s for s in cands if (s.tag is None or s.tag == local) and (s.id is None or s.id == ident)
                 and s.classes <= classes]
        found.sort(key=lambda m: (m.specificity, m.order))
        out = [d for m in found for d in m.decls] if found else ()
        self._memo[key] = out
        return out


#: Properties through which a sheet changes which geometry a document has, or where.
_GEOMETRY_PROPERTIES = frozenset({"display", "visibility", "transform", "transform-origin"})


@functools.lru_cache(maxsize=64)
def sheets_neutral(sheets: tuple[str, ...]) -> bool:
    """True when these ``<style>`` texts cannot change any path's geometry: no qualified
    rule declares display, visibility, transform or transform-origin (at-rules are skipped
    by :func:`_compile`, so they are neutral), and they compile. For
    :func:`svgkit.ingest.flatten`; cached per text, like :func:`_compile`."""
    try:
        _compile(sheets)
    except Exception:  # the reference would meet the same error: let it
        return False
    for css in sheets:
        for rule in tinycss2.parse_stylesheet(css, skip_comments=True, skip_whitespace=True):
            if rule.type != "qualified-rule":
                continue
            for d in tinycss2.parse_blocks_contents(rule.content, skip_comments=True, skip_whitespace=True):
                if d.type == "declaration" and d.lower_name in _GEOMETRY_PROPERTIES:
                    return False
    return True
