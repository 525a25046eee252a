"""The one number grammar of SVG, shared by path data, transforms, viewBox, points and lengths.

SVG numbers may be packed without separators: ``1-2`` is two numbers, ``.5.5`` is
two, ``13.`` is one, ``1e-5`` is one. picosvg keeps two grammars and fails on
``translate(-384.57-515.8)``; here every attribute goes through :data:`NUMBER`.
"""

from __future__ import annotations

import re

#: An SVG number (https://www.w3.org/TR/SVG2/paths.html#PathDataBNF), with an optional exponent.
NUMBER_PATTERN = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
NUMBER = re.compile(NUMBER_PATTERN)

# Anything that is not a separator or part of a number is its own token, so a stray
# character shows up as a token that float() rejects instead of being skipped.
_LIST_TOKEN = re.compile(NUMBER_PATTERN + r"|[^\s,]")
_LENGTH = re.compile(r"\s*(" + NUMBER_PATTERN + r")\s*([a-zA-Z]+|%)?\s*$")


def numbers(text: str) -> list[float] | None:
    """Parse a list of numbers separated by whitespace and/or commas.

    Returns ``None`` when the text holds anything that is not a number.

    Examples
    --------
    >>> numbers("-384.57-515.8 .5.5 13. 1e-1")
    [-384.57, -515.8, 0.5, 0.5, 13.0, 0.1]
    >>> numbers("1 2 x") is None
    True
    """
    try:
        return [float(t) for t in _LIST_TOKEN.findall(text)]
    except ValueError:
        return None


def numbers_prefix(text: str) -> tuple[list[float], bool]:
    """Parse numbers up to the first bad token: ``(numbers, ok)`` where ok is False on an error.

    ``points`` attributes keep the valid prefix when they go wrong, as browsers do.
    """
    out: list[float] = []
    for t in _LIST_TOKEN.findall(text):
        try:
            out.append(float(t))
        except ValueError:
            return out, False
    return out, True


def length(text: str) -> tuple[float, str] | None:
    """Split an SVG length into ``(value, unit)``; the unit is ``""`` when absent, ``"%"`` for percent.

    >>> length(" 12.5mm ")
    (12.5, 'mm')
    >>> length("auto") is None
    True
    """
    m = _LENGTH.match(text)
    if m is None:
        return None
    return float(m.group(1)), (m.group(2) or "").lower()
