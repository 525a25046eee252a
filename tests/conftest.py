"""Shared test helpers: SVG snippets and pixel comparison of two renderings."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

FIXTURES = Path(__file__).parent / "fixtures"
SHARED = Path(__file__).resolve().parents[2] / "shared"


def svg(body: str, viewbox: str = "0 0 100 100", extra: str = "") -> str:
    """A minimal SVG document around ``body``."""
    return (f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'viewBox="{viewbox}" {extra}>{body}</svg>')


def pixels(svg_text: str | bytes, size: int = 128) -> np.ndarray:
    """Render with cairosvg to [size, size, 3] uint8 RGB over white."""
    import cairocffi

    from svgkit.render import render_png

    png = render_png(svg_text, width=size, height=size, background="white")
    surf = cairocffi.ImageSurface.create_from_png(io.BytesIO(png))
    buf = np.frombuffer(surf.get_data(), dtype=np.uint8).reshape(surf.get_height(), surf.get_stride() // 4, 4)
    return buf[:, : surf.get_width(), 2::-1].copy()  # BGRA (opaque here) -> RGB


def differing_share(a: np.ndarray, b: np.ndarray, tol: int = 32) -> float:
    """Share of pixels where any channel differs by more than ``tol``."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > tol).mean())


@pytest.fixture
def no_torch(monkeypatch):
    """Make ``import torch`` fail, for checking that svgkit never needs it."""
    import sys

    monkeypatch.setitem(sys.modules, "torch", None)
