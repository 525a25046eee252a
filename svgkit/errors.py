"""The exceptions and the warning type that svgkit reports.

Only a few conditions raise (see :class:`InputError`); everything else that the
parser cannot turn into geometry becomes an :class:`SvgWarning` on the
``Drawing`` and the best partial result, the way browsers render what they can.
"""

from __future__ import annotations

from dataclasses import dataclass


class SvgkitError(Exception):
    """Base class of every error svgkit raises on purpose."""


class InputError(SvgkitError):
    """The input cannot be used. The message names the source and the problem."""


class ParseError(InputError):
    """Not well-formed XML, not an SVG document, or no usable size."""


class RefusedError(InputError):
    """Input refused for safety: entities, nesting depth, size, element count, `use` cycles."""


class UnsupportedError(SvgkitError):
    """A feature that svgkit deliberately does not implement was asked for explicitly."""


@dataclass(frozen=True)
class SvgWarning:
    """Something in the document that was skipped or approximated, and why.

    ``code`` is a short stable key (``"text"``, ``"path-data"``, ``"clip-path"``...)
    for filtering; ``message`` is for people and names the element.
    """

    code: str
    message: str

    def __str__(self) -> str:
        return self.message
