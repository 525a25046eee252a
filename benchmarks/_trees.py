"""Shared by the benchmarks' ``--baseline-tree``: another checkout's svgnet imported beside this one."""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from typing import Iterator


def _svgnet_modules() -> dict:
    return {k: v for k, v in sys.modules.items() if k == "svgnet" or k.startswith("svgnet.")}


@contextmanager
def other_svgnet(tree: str) -> Iterator[None]:
    """Inside, ``import svgnet...`` imports checkout ``tree``'s package; on leaving, this tree's
    modules are back in ``sys.modules`` and what was imported inside keeps working under the
    references taken to it, so two versions run in one process."""
    ours = _svgnet_modules()
    for k in ours:
        del sys.modules[k]
    sys.path.insert(0, os.path.abspath(tree))
    try:
        yield
    finally:
        sys.path.remove(os.path.abspath(tree))
        for k in _svgnet_modules():
            del sys.modules[k]
        sys.modules.update(ours)
