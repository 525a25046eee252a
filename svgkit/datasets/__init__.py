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
        return importlib.import_module(module)
    except ImportError:
        raise UnsupportedError(f"{module} is not installed: install the {extra} extra: "
                               f"pip install 'svgnet[{extra}]'") from None
