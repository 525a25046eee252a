"""``<style>`` sheets and ``style`` attributes -> declarations per element.

Selectors are matched by cssselect2 and sheets tokenized by tinycss2 (both are
already cairosvg's dependencies, and are the field's standard CSS tooling in Python):
type, class, id, attribute, universal, combinators and structural pseudo-classes all
work. At-rules (``@media``, ``@import``, ``@font-face``) are skipped with a warning,
since no media or external sheet is evaluated.
"""

from __future__ import annotations

from typing import Iterable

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


class StyleSheets:
    """All ``<style>`` sheets of one document, matched against its elements once.

    ``declarations(element)`` gives the element's matching declarations in cascade
    order (specificity, then source order), or ``()``.
    """

    def __init__(self, root, sheets: Iterable[str], warn) -> None:
        matcher = cssselect2.Matcher()
        count = 0
        for css in sheets:
            for rule in tinycss2.parse_stylesheet(css, skip_comments=True, skip_whitespace=True):
                if rule.type == "at-rule":
                    warn("css", f"CSS at-rule @{rule.lower_at_keyword} skipped")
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
                    warn("css", f"CSS selector {tinycss2.serialize(rule.prelude).strip()!r} skipped: {e}")
                    continue
                for sel in selectors:
                    if sel.pseudo_element is None:
                        matcher.add_selector(sel, decls)
                        count += 1
        self._matches: dict = {}
        if count == 0:
            return
        for wrapper in cssselect2.ElementWrapper.from_xml_root(root).iter_subtree():
            found = matcher.match(wrapper)
            if found:
                # match() returns (specificity, order, pseudo, payload); sort = cascade order.
                found.sort(key=lambda m: (m[0], m[1]))
                self._matches[wrapper.etree_element] = [d for m in found for d in m[3]]

    def declarations(self, element) -> list[Declaration] | tuple:
        return self._matches.get(element, ())
