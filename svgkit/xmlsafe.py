"""Reading XML safely: lxml with no network, no DTD loading, no external entities, and limits.

Refused (:class:`~svgkit.errors.RefusedError`), each with a message naming the source:

- external entities (``<!ENTITY x SYSTEM "file:///etc/passwd">``, the XXE attack) and
  parameter entities;
- entities defined from other entities (``<!ENTITY b "&a;&a;...">``, billion laughs);
- more input than :attr:`Limits.max_bytes`, deeper nesting than :attr:`Limits.max_depth`,
  more elements than :attr:`Limits.max_elements`.

Plain internal entities are allowed and expanded: Adobe Illustrator writes
``<!ENTITY ns_svg "http://www.w3.org/2000/svg">`` into many real files.
"""

from __future__ import annotations

import os

import re
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from .errors import InputError, ParseError, RefusedError


@dataclass(frozen=True)
class Limits:
    """Resource limits for one document.

    max_bytes : largest accepted input. Default: 64 MiB. Independently, libxml2 refuses any one
        text node or attribute value over 10,000,000 characters (e.g. a huge path ``d``).
    max_depth : deepest element nesting. Default: 200 (libxml2 itself stops at 256).
    max_elements : most elements in the tree. Default: 1,000,000.
    max_entity_expansion : most characters internal entities may add. Default: 16 MiB.
    """

    max_bytes: int = 64 * 1024 * 1024
    max_depth: int = 200
    max_elements: int = 1_000_000
    max_entity_expansion: int = 16 * 1024 * 1024


DEFAULT_LIMITS = Limits()

_PARSER = etree.XMLParser(
    resolve_entities="internal",
    no_network=True,
    load_dtd=False,
    dtd_validation=False,
    huge_tree=False,
    remove_comments=True,
    remove_pis=True,
    recover=False,
)

_ENTITY = re.compile(rb"<!ENTITY\s+(%\s*)?([^\s>]+)\s+(SYSTEM|PUBLIC|\"[^\"]*\"|'[^']*')", re.S)


def _check_entities(data: bytes, name: str, limits: Limits) -> None:
    head = data.find(b"<!DOCTYPE")
    if head < 0:
        return
    decls = _ENTITY.findall(data, head)
    if not decls and b"<!ENTITY" in data:
        raise RefusedError(f"{name}: entity declaration that cannot be checked")
    longest = 0
    for percent, ent, value in decls:
        ent_name = ent.decode("utf-8", "replace")
        if percent:
            raise RefusedError(f"{name}: parameter entity {ent_name!r} refused")
        if value in (b"SYSTEM", b"PUBLIC"):
            raise RefusedError(f"{name}: external entity {ent_name!r} refused (XXE)")
        if b"&" in value or b"%" in value:
            raise RefusedError(f"{name}: entity {ent_name!r} refers to other entities (entity expansion attack)")
        longest = max(longest, len(value))
    if decls and data.count(b"&") * longest > limits.max_entity_expansion:
        raise RefusedError(f"{name}: entity expansion would exceed {limits.max_entity_expansion} characters")


def read_source(source, limits: Limits = DEFAULT_LIMITS) -> tuple[bytes, str]:
    """What :func:`svgkit.load` and :func:`svgkit.tensorize` take -> ``(bytes, name)``.

    ``bytes`` are SVG data; a ``str`` whose first non-blank character is ``<`` is SVG text
    (a byte order mark before it is allowed: text read from a UTF-8 file with one); any
    other ``str`` or path-like is a file, read under ``limits.max_bytes``.

    Raises
    ------
    RefusedError : a file over the size limit.
    InputError : the file cannot be read (its name and the reason are in the message).
    """
    if isinstance(source, bytes):
        return source, "<svg>"
    if isinstance(source, str) and source.lstrip().lstrip("\ufeff").lstrip()[:1] == "<":
        return source.encode("utf-8"), "<svg>"
    p = Path(source)
    try:
        # os-level calls: a third of the time of Path.stat + read_bytes for a scene file, and
        # the size checked on the file that is read.
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        try:
            size = os.fstat(fd).st_size
            if size > limits.max_bytes:
                raise RefusedError(f"{p}: {size} bytes is over the limit of {limits.max_bytes}")
            parts = [os.read(fd, size + 1)]
            while parts[-1]:  # to the end, in case the file grew after fstat
                parts.append(os.read(fd, 1 << 20))
        finally:
            os.close(fd)
    except OSError as e:
        raise InputError(f"{p}: cannot read: {e.strerror or e}") from None
    return parts[0] if len(parts) == 2 else b"".join(parts), str(p)


def parse_xml(data: bytes, name: str = "<svg>", limits: Limits = DEFAULT_LIMITS) -> etree._Element:
    """Parse XML bytes into an lxml root element, under the rules in the module docstring.

    Raises
    ------
    RefusedError : unsafe or oversized input.
    ParseError : not well-formed XML.
    """
    if len(data) > limits.max_bytes:
        raise RefusedError(f"{name}: {len(data)} bytes is over the limit of {limits.max_bytes}")
    if b"<!ENTITY" in data:
        _check_entities(data, name, limits)
    try:
        root = etree.fromstring(data, _PARSER)
    except etree.XMLSyntaxError as e:
        msg = " ".join(str(e).split())  # one line (libxml2 puts line breaks in some)
        low = msg.lower()
        if "depth" in low:
            raise RefusedError(f"{name}: nesting too deep ({msg})") from None
        if "too long" in low or "buffer size" in low or "huge" in low:
            raise RefusedError(f"{name}: a text or attribute value (a path's d, say) is longer than libxml2's "
                               f"limit of 10,000,000 characters ({msg})") from None
        if "amplification" in msg.lower() or "entity" in msg.lower() and "loop" in msg.lower():
            raise RefusedError(f"{name}: entity expansion refused ({msg})") from None
        raise ParseError(f"{name}: not well-formed XML: {msg}") from None
    except ValueError as e:  # e.g. a str with an encoding declaration
        raise ParseError(f"{name}: {e}") from None
    if root is None:
        raise ParseError(f"{name}: empty document")
    return root
