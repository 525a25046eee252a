"""The exceptions and the warning type that svgkit reports.

Only a few conditions raise (see :class:`InputError`); everything else that the
parser cannot turn into geometry becomes an :class:`SvgWarning` on the
``Drawing`` and the best partial result, the way browsers render what they can.
"""

from __future__ import annotations

from dataclasses import dataclass


def printable(text: object, newlines: bool = False, limit: int | None = None) -> str:
    """``text`` safe to print on a terminal: every non-printable character escaped.

    Control characters (escape sequences, bell, carriage return, NUL...), format characters
    (bidirectional overrides) and lone surrogates become ``\\xNN``, ``\\uNNNN`` or
    ``\\UNNNNNNNN`` the way :func:`repr` writes them; ``\\n`` too unless ``newlines``.
    Printable text (accents, CJK) is kept. ``limit`` cuts the result to about that many
    characters, ending in ``...``. Applying it twice changes nothing more.

    Examples
    --------
    >>> printable("a\\x1b[31mb\\x00")
    'a\\\\x1b[31mb\\\\x00'
    >>> printable("café")
    'café'
    """
    s = str(text)
    if not s.isprintable():
        out = []
        for c in s:
            if c.isprintable() or (newlines and c == "\n"):
                out.append(c)
            else:
                out.append(repr(c)[1:-1] if c not in "'\"" else c)
        s = "".join(out)
    if limit is not None and len(s) > limit:
        s = s[:limit] + "..."
    return s


class SvgkitError(Exception):
    """Base class of every error svgkit raises on purpose.

    The message is for people: ``str()`` gives it with non-printable characters escaped
    (:func:`printable`; line breaks are kept), so an error that quotes hostile input never
    writes raw control bytes or terminal escape sequences.
    """

    def __str__(self) -> str:
        return printable(super().__str__(), newlines=True)


class InputError(SvgkitError):
    """The input cannot be used. The message names the source and the problem."""


class ParseError(InputError):
    """Not well-formed XML, not an SVG document, or no usable size."""


class RefusedError(InputError):
    """Input refused for safety: entities, nesting depth, size, element count, `use` cycles."""


class OutputError(SvgkitError, OSError):
    """An output cannot be written (read-only folder, a file where a folder must be, a folder
    where a file must be, disk full). The message names the output, not the input.

    Also an :class:`OSError`, so code that caught the operating system's error still does.
    """


class NormalizationError(SvgkitError, AssertionError):
    """A drawing breaks the normalization contract (:func:`svgkit.drawing.check_normalized`).

    An AssertionError too, as the check was documented to raise, but raised explicitly, so
    ``python -O`` does not turn the check off.
    """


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
