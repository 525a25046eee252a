"""Dataset converters: Argoverse 1 and 2 to scene SVGs, and a SUMO-simulated Argoverse 1 dataset."""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from ..errors import UnsupportedError


def require(module: str, extra: str, load: bool = True) -> ModuleType | None:
    """``import module``, or :class:`~svgkit.errors.UnsupportedError` naming the extra that brings it.

    The converters' dependencies are extras of the svgnet distribution (pyproject.toml):
    ``require("pyarrow", "datasets")`` raises "pyarrow is not installed: install the datasets
    extra: pip install 'svgnet[datasets]'" where pyarrow is missing. ``load=False`` only checks
    that it is there (a job's first line, before any work: importing pyarrow takes 0.2 s that a
    job reading its files with the compiled core never needs).
    """
    try:
        if not load:
            if importlib.util.find_spec(module.split(".")[0]) is None:
                raise ImportError(module)
            return None
        mod = importlib.import_module(module)
    except ImportError:
        raise UnsupportedError(f"{module} is not installed: install the {extra} extra: "
                               f"pip install 'svgnet[{extra}]'") from None
    if module.split(".")[0] == "pyarrow":
        # pyarrow swaps in a SIGINT handler of its own around each read and re-raises the signal
        # after it; a Ctrl-C that lands near the end of a read is lost in that hand-over (about
        # 1 in 8 in a loop of small reads, measured), so the batch runs on to its end, and one
        # that lands inside it fails a good file as damaged (ArrowCancelled). Our files are small:
        # Python's own handler, run as each read returns, stops a job just as promptly.
        importlib.import_module("pyarrow").enable_signal_handlers(False)
    return mod
