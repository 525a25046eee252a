"""Writing XML text: how every svgkit writer spells numbers, escapes text and builds elements.

The writers (:mod:`svgkit.write` for drawings, :mod:`svgkit.scenes.scene` for scene files,
:mod:`svgkit.scenes.figure` for figures, :mod:`svgkit.datasets.fonts` for glyph files and the
SUMO vector map in :mod:`svgkit.datasets.sumo.vectormap`) write text directly, not through an
lxml tree (several times faster for scenes), and all of them through these functions:

- numbers: :func:`exact` (the shortest text that reads back bit for bit), :func:`number` (a
  coordinate or length, optionally rounded; zero is ``0``) and :func:`fixed` (a whole array
  with a fixed number of decimals, in one ``%`` format that runs in C);
- escaping: :func:`escape_text` (element text), :func:`escape_attr` (a double-quoted attribute
  value), both refusing what XML cannot hold (:func:`check_xml_chars`);
- elements: :func:`attr` (`` name="escaped value"``), :func:`raw_attr` (a value the writer made
  itself, such as numbers: not escaped), :func:`attrs`, :func:`start_tag` and :func:`element`.

Examples
--------
>>> exact(2.0), exact(-0.0), exact(0.1), number(-0.0), number(2.71828, 3)
('2', '-0', '0.1', '0', '2.718')
>>> fixed([[1, 2.5]], 4)
'1.0000 2.5000'
>>> element("text", {"x": 1.25, "font-size": 12, "class": None}, text="A & <B>")
'<text x="1.25" font-size="12">A &amp; &lt;B&gt;</text>'
>>> element("g", [("id", 'a"b')], children=[element("path", {"d": Raw("M0 0")})])
'<g id="a&quot;b"><path d="M0 0"/></g>'
"""

from __future__ import annotations

import re
from typing import Iterable, Mapping

import numpy as np

from . import accel
from .errors import InputError, printable

# -- numbers ----------------------------------------------------------------------------------


def exact(v: float) -> str:
    """The shortest text that reads back as ``v`` bit for bit, without a trailing ``.0``.

    ``2.0 -> "2"``, ``-0.0 -> "-0"`` (the sign kept), ``1e-07 -> "1e-07"``, ``nan -> "nan"``.
    For metadata that must round-trip exactly (a scene's transform, heading, radius).
    """
    s = repr(float(v))
    return s[:-2] if s.endswith(".0") else s


def number(v: float, decimals: int | None = None) -> str:
    """A coordinate or length: ``v`` rounded to ``decimals`` places (None: :func:`exact`), no
    trailing zeros, and a zero of either sign written ``0``.

    ``number(0.1) -> "0.1"``, ``number(-0.0001, 3) -> "0"``, ``number(12.30049, 3) -> "12.3"``.
    """
    if decimals is not None:
        v = round(v, decimals)
    if v == 0:
        return "0"
    s = repr(float(v))  # exact(v), inline: path data calls this for every coordinate
    return s[:-2] if s.endswith(".0") else s


_FIXED: dict[int, str] = {}


def fixed(values, decimals: int) -> str:
    """Every number of ``values`` (any shape, read in C order) with exactly ``decimals`` places,
    separated by spaces: ``fixed([[1, 2.5]], 4) -> "1.0000 2.5000"``; ``""`` for no values.

    Scene files hold thousands of such numbers each: the compiled core formats the whole
    array (``svgkit._core.format_fixed``, the same text, ~7x faster); the reference is one
    ``%`` format over the whole array, itself twice as fast as joining per-number strings.
    """
    a = np.ascontiguousarray(values, dtype=np.float64)
    fast = getattr(accel.core, "format_fixed", None)
    if fast is not None and 0 <= decimals <= 9:
        text = fast(a, decimals, " ")
        if text is not None:  # None: a NaN or infinity, which Python spells
            return text
    v = a.ravel().tolist()
    f = _FIXED.get(decimals)
    if f is None:
        f = _FIXED[decimals] = f"%.{int(decimals)}f "
    return (f * len(v) % tuple(v))[:-1]


# -- escaping ---------------------------------------------------------------------------------

#: Characters that XML 1.0 cannot hold at all, not even as character references.
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")

_TEXT_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;"})
#: Whether an attribute value needs escaping or holds what XML cannot: one search for both.
_ATTR_PLAIN = re.compile('[&<>"\t\n\r\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]').search
_ATTR_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;",
                               "\t": "&#9;", "\n": "&#10;", "\r": "&#13;"})


def check_xml_chars(value: str, what: str = "text") -> str:
    """``value`` unchanged if XML can hold it; else InputError naming ``what`` and the character.

    XML 1.0 has no way to write most C0 control characters (U+0000-U+001F but tab, line
    feed and carriage return), lone surrogates, U+FFFE and U+FFFF: a file that held them
    would no longer parse.
    """
    m = _NOT_XML.search(value)
    if m is not None:
        raise InputError(f"{what} '{printable(value, limit=80)}' holds the control character "
                         f"U+{ord(m.group()):04X}, which an XML file cannot hold")
    return value


def escape_text(value: str, what: str = "text") -> str:
    """Element text: ``& < >`` become entities; what XML cannot hold raises InputError."""
    return check_xml_chars(str(value), what).translate(_TEXT_ESCAPES)


def escape_attr(value: str, what: str = "attribute value") -> str:
    """Text for inside a double-quoted XML attribute, read back exactly as given.

    ``& < > "`` become entities, tab, line feed and carriage return character references
    (a parser would turn them into spaces otherwise); characters XML cannot hold raise
    :class:`~svgkit.errors.InputError` (:func:`check_xml_chars`).
    """
    value = str(value)
    if _ATTR_PLAIN(value) is None:  # nothing to escape or refuse: most ids and names
        return value
    return check_xml_chars(value, what).translate(_ATTR_ESCAPES)


def quote_attr(value: str, what: str = "attribute value") -> str:
    """:func:`escape_attr` in double quotes: ``'a"b' -> '"a&quot;b"'``."""
    return f'"{escape_attr(value, what)}"'


# -- elements ---------------------------------------------------------------------------------


class Raw(str):
    """Text the writer made itself (numbers, path data): :func:`element` writes it unescaped."""

    __slots__ = ()


def attr(name: str, value) -> str:
    """`` name="value"`` with the value escaped: for text that comes from outside (ids, names,
    types); InputError names the attribute when XML cannot hold it."""
    return f' {name}="{escape_attr(str(value), name)}"'


def raw_attr(name: str, text) -> str:
    """`` name="text"`` for a value the writer formatted itself (numbers): nothing to escape."""
    return f' {name}="{text}"'


def attrs(items: Mapping[str, object] | Iterable[tuple[str, object]], decimals: int | None = None) -> str:
    """The attributes of a start tag, each with its leading space, in the order given.

    A ``None`` value is left out; a :class:`Raw` one is written as it is; an ``int`` as its
    digits, a ``float`` as :func:`number` (rounded to ``decimals``); anything else is text,
    escaped (:func:`attr`).
    """
    out = []
    for name, v in (items.items() if isinstance(items, Mapping) else items):
        if v is None:
            continue
        if isinstance(v, Raw):
            out.append(raw_attr(name, v))
        elif isinstance(v, (float, np.floating)):
            out.append(raw_attr(name, number(v, decimals)))
        elif isinstance(v, (int, np.integer)) and not isinstance(v, bool):
            out.append(raw_attr(name, int(v)))
        else:
            out.append(attr(name, v))
    return "".join(out)


def start_tag(tag: str, items: Mapping[str, object] | Iterable[tuple[str, object]] = (),
              decimals: int | None = None) -> str:
    """``<tag ...>``: the start of an element whose content the caller writes (see :func:`attrs`)."""
    return f"<{tag}{attrs(items, decimals)}>"


def element(tag: str, items: Mapping[str, object] | Iterable[tuple[str, object]] = (), *,
            text: str | None = None, children: Iterable[str] | None = None,
            decimals: int | None = None) -> str:
    """One element as text: ``<tag .../>``, or with content ``<tag ...>content</tag>``.

    items : the attributes (see :func:`attrs`; floats rounded to ``decimals``).
    text : element text, escaped (:func:`escape_text`).
    children : markup already written (other :func:`element` results), joined as they are;
        it follows ``text`` when both are given.
    """
    head = f"<{tag}{attrs(items, decimals)}"
    body = "" if text is None else escape_text(text, f"<{tag}> text")
    if children is not None:
        body += "".join(children)
    if text is None and children is None:
        return head + "/>"
    return f"{head}>{body}</{tag}>"
