"""Pictures of icon reconstructions: the input (black) beside its reconstruction (red).

Both as outlines in their 100-box frames, one ``NN-NAME.svg`` and ``.png`` per icon and an
``overview.png`` of them all (:func:`write_reconstructions`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

import svgkit

from ..cache import CachedSamples
from ..engine.loop import collate, to_device
from ..model.reconstruct import SVGAutoencoder
from .geometry import icon_geometry
from .objective import icon_rows, pack_rows

_INPUT_STYLE = svgkit.PathStyle(fill="none", stroke="black", stroke_linejoin="round", stroke_linecap="round")
_RECON_STYLE = replace(_INPUT_STYLE, stroke="#c0392b")
_FRAME_STYLE = svgkit.PathStyle(fill="none", stroke="#bbbbbb")


def _moved(subs: list[svgkit.Subpath], dx: float, dy: float) -> list[svgkit.Subpath]:
    return [svgkit.Subpath(s.kinds, s.points + np.array([dx, dy]), s.closed) for s in subs]


def _pair_paths(inp: list[svgkit.Subpath], rec: list[svgkit.Subpath], box: float, dx: float, dy: float
                ) -> list[svgkit.Path]:
    """The input at (dx, dy) and its reconstruction one box and a margin to the right, each in a frame."""
    h, gap, w = box / 2, box * 0.1, box / 100
    frames = []
    for ox in (dx, dx + box + gap):
        c = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + [ox, dy]
        seg = np.stack([c, c, np.roll(c, -1, 0), np.roll(c, -1, 0)], axis=1)  # [4, 4, 2] lines
        frames.append(svgkit.Path([svgkit.Subpath(np.full(4, svgkit.LINE, np.uint8), seg, True)],
                                  replace(_FRAME_STYLE, stroke_width=0.5 * w)))
    return frames + [svgkit.Path(_moved(inp, dx, dy), replace(_INPUT_STYLE, stroke_width=0.8 * w)),
                     svgkit.Path(_moved(rec, dx + box + gap, dy), replace(_RECON_STYLE, stroke_width=0.8 * w))]


def _pairs_svg(pairs: list[tuple[list, list]], box: float, columns: int) -> str:
    """SVG text of input | reconstruction pairs on a grid of ``columns`` pairs per line."""
    gap = box * 0.1
    pw, ph = 2 * box + 3 * gap, box + 2 * gap                                 # one pair with margins
    paths = []
    for i, (inp, rec) in enumerate(pairs):
        r, c = divmod(i, columns)
        paths += _pair_paths(inp, rec, box, c * pw, r * ph)
    cols, lines = min(columns, len(pairs)), math.ceil(len(pairs) / columns)
    x0, y0 = -box / 2 - gap, -box / 2 - gap
    d = svgkit.Drawing(paths, (x0, y0, cols * pw, lines * ph), cols * pw * 2, lines * ph * 2)
    return d.to_svg(precision=3)


@torch.no_grad()
def write_reconstructions(model: SVGAutoencoder, dataset: CachedSamples, indices: list[int], folder: Path,
                          device: torch.device, box: float = 100.0) -> list[str]:
    """Pictures of input | reconstruction for dataset items ``indices`` (see the module
    docstring); returns the SVG files written."""
    model.eval()
    folder.mkdir(parents=True, exist_ok=True)
    written, pairs = [], []
    for k, i in enumerate(indices):
        batch = to_device(collate([dataset[i]]), device)
        packed = pack_rows(batch)
        rec = model(packed)
        tc, ta, pc, pa = next(icon_rows(rec, packed, [int(packed["path_mask"].shape[1])]))
        every = np.ones(len(tc), dtype=bool)
        pair = (icon_geometry(tc, ta, every), icon_geometry(pc, pa, every))
        pairs.append(pair)
        name = folder / f"{k:02d}-{Path(dataset.index.files[i]).stem}"
        svg = _pairs_svg([pair], box, 1)
        svgkit.write_atomic(name.with_suffix(".svg"), svg)
        svgkit.write_atomic(name.with_suffix(".png"), svgkit.render_png(svg, size=512, background="white"))
        written.append(str(name.with_suffix(".svg")))
    if pairs:
        svgkit.write_atomic(folder / "overview.png", svgkit.render_png(_pairs_svg(pairs, box, 4), size=1600, background="white"))
    return written
