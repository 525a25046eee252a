"""Which implementation of the hot path runs: the compiled core or the pure-Python reference.

svgkit's ingestion has two implementations of its innermost loops, with one contract:

* the **reference**, plain Python and numpy (:func:`svgkit.pathdata.parse_path`,
  :mod:`svgkit.curves`, :mod:`svgkit.tensors`): the definition of the behaviour, always
  importable;
* the **compiled core**, ``svgkit._core`` (``svgkit/_core.c``, built by
  ``pip install``): the same path-data lexing, relative -> absolute, H/V/Q/T/S/A ->
  Line/Cubic, transform, and packing into command tensors, on whole attribute strings
  and whole drawings at a time.

They give identical command streams, and coordinates equal within 1e-9 of the
drawing's size (``tests/test_core_differential.py``; ``benchmarks/core_agreement.py``
over whole corpora). The core answers None for the rare input it does not handle
exactly (path data with non-ASCII characters), and the reference runs for that input.

``SVGKIT_PURE_PYTHON=1`` in the environment (read at import) forces the reference, as
does a missing or broken compiled module; :data:`ACCELERATED` says which one runs.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from types import ModuleType


def _load() -> tuple[ModuleType | None, str]:
    if os.environ.get("SVGKIT_PURE_PYTHON", "").strip() not in ("", "0"):
        return None, "the pure-Python reference (SVGKIT_PURE_PYTHON is set)"
    try:
        from . import _core
    except ImportError as e:
        return None, f"the pure-Python reference (no compiled core: {e})"
    return _core, "the compiled core (svgkit._core)"


#: The compiled module, or None when the reference runs.
core, DESCRIPTION = _load()
#: True when the compiled core runs.
ACCELERATED: bool = core is not None


@contextmanager
def reference():
    """Run the pure-Python reference inside this block (for differential tests and benchmarks).

    >>> from svgkit import accel
    >>> with accel.reference():
    ...     accel.core is None
    True
    """
    global core
    saved = core
    core = None
    try:
        yield
    finally:
        core = saved
