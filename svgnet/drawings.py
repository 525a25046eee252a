"""Any SVG drawing (an icon, a font glyph) -> the scene encoder's fixed-shape tensors.

The same path as a scene's map: ``svgkit.load`` parses the file, the drawing is normalized
(see :class:`svgnet.config.SvgConfig`: a square of side ``box`` centred on the origin, SVG
y-down, aspect kept), optionally put in DeepSVG's canonical order (``cfg.canonical``), and
``Drawing.to_tensors`` makes the command rows. The keys are the
path keys of a scene sample (:mod:`svgnet.trajectories.scenes`), so :class:`svgnet.model.SVGNet`'s path
encoder reads either; every path gets kind 0.

=================  ===================  ==================================================
key                shape, dtype         meaning
=================  ===================  ==================================================
``path_cmd``       [P, S] int64         svgkit command ids (M=0 L=1 C=2 Z=3); END=4 pads
``path_args``      [P, S, 4, 2] f32     slots start, control 1, control 2, end; 0 unused
``path_arg_mask``  [P, S, 4] bool       which slots a command uses
``path_cmd_mask``  [P, S] bool          real commands (not END)
``path_mask``      [P] bool             rows that hold a path
``path_kind``      [P] int64            0
``raster``         [1, R, R] uint8      only when ``cfg.raster`` = R > 0: cairosvg ink
=================  ===================  ==================================================

The file's root ``data-*`` attributes come back as the sample's *info* (strings): a glyph
file's ``char``, ``font-family`` and ``font-style`` (see :mod:`svgkit.datasets.fonts`) are its label
and its split key. :data:`DRAWINGS` is the cache's reader of such files
(:class:`svgnet.cache.CachedSamples`; ``about(i)["info"]`` holds those attributes).
"""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

import svgkit

from .cache import Reader
from .config import SvgConfig

#: The sample's tensor keys, in order (``raster`` follows when the config asks for it).
KEYS = ("path_cmd", "path_args", "path_arg_mask", "path_cmd_mask", "path_mask", "path_kind")


def path_fields(P: int, S: int) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of the path keys (``KEYS``) for P rows of S commands: scenes and SVGs alike."""
    f32, i64, b = np.dtype(np.float32), np.dtype(np.int64), np.dtype(bool)
    return {"path_cmd": ((P, S), i64), "path_args": ((P, S, 4, 2), f32), "path_arg_mask": ((P, S, 4), b),
            "path_cmd_mask": ((P, S), b), "path_mask": ((P,), b), "path_kind": ((P,), i64)}


def path_arrays(t: svgkit.CommandTensors, kind: np.ndarray, clean: bool = False) -> dict[str, np.ndarray]:
    """svgkit command tensors + each row's path kind [P] -> the path keys (unused slots 0).

    ``clean``: the caller knows the unused argument slots hold +0.0 (svgkit's contract, kept
    by an in-place change that skipped them), so they are not zeroed again.
    """
    return {
        "path_cmd": t.commands.astype(np.int64),
        "path_args": (t.args.astype(np.float32, copy=False) if clean
                      else np.where(t.arg_mask[..., None], t.args, 0).astype(np.float32)),
        "path_arg_mask": t.arg_mask,
        "path_cmd_mask": t.command_mask,
        "path_mask": t.path_mask,
        "path_kind": kind,
    }


def svg_fields(cfg: SvgConfig) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of every sample key for ``cfg``."""
    out = path_fields(cfg.max_paths, cfg.max_commands)
    if cfg.raster:
        out["raster"] = ((1, cfg.raster, cfg.raster), np.dtype(np.uint8))
    return out


def normalize(d: svgkit.Drawing, cfg: SvgConfig) -> svgkit.Drawing:
    """``d`` in the config's frame: the square ``[-box/2, box/2]^2``, SVG y-down."""
    h = cfg.box / 2
    n = d.normalized(box=cfg.box, fit=cfg.fit)
    return n.transformed(svgkit.Affine(1.0, 0.0, 0.0, 1.0, -h, -h), (-h, -h, cfg.box, cfg.box))


def read_svg(path: str | os.PathLike, cfg: SvgConfig) -> tuple[dict[str, np.ndarray], dict[str, str], dict]:
    """One SVG file -> (sample arrays, the root's ``data-*`` attributes, its size: ``{}``, or
    when it does not fit ``cfg.max_paths`` one contour per row, ``contours`` (its number of
    subpaths) and ``dropped_paths`` (``Tensors.dropped_paths``: paths whose last rows the arrays
    leave out, when there are any)).

    Raises svgkit.InputError naming the file: not SVG, or no geometry to encode.
    """
    name = str(path)
    d = svgkit.load(path)
    if not d.paths:
        raise svgkit.InputError(f"{name}: no geometry (no visible path or shape)")
    n = normalize(d, cfg)
    t = (svgkit.canonicalize(n) if cfg.canonical else n).to_tensors(max_paths=cfg.max_paths, max_commands=cfg.max_commands)
    out = path_arrays(t, np.zeros(cfg.max_paths, dtype=np.int64))
    if cfg.raster:
        # The normalized drawing, black on white, so every file is drawn the same way
        # whatever its own colours (icons often use currentColor or strokes only).
        ink = replace(n, width=cfg.raster, height=cfg.raster, preserve_aspect_ratio=None,
                      paths=[replace(p, style=_ink(p.style)) for p in n.paths])
        out["raster"] = svgkit.rasterize(ink.to_svg(precision=3), cfg.raster, gray=True)[None]
    contours = sum(len(p.subpaths) for p in n.paths)
    size = {"contours": contours, **({"dropped_paths": int(t.dropped_paths)} if t.dropped_paths else {})}
    return out, dict(d.data), size if contours > cfg.max_paths or t.dropped_paths else {}


def _ink(style: svgkit.PathStyle) -> svgkit.PathStyle:
    fill = "none" if style.fill == "none" else "black"
    stroke = "none" if style.stroke == "none" else "black"
    return replace(style, fill=fill, stroke=stroke, fill_opacity=1.0, stroke_opacity=1.0, opacity=1.0)


def _read_entry(path: str, cfg: SvgConfig) -> tuple[dict[str, np.ndarray], dict]:
    arrays, info, size = read_svg(path, cfg)
    return arrays, {"info": info, **size}


def outline_cut(about: dict, max_paths: int, one_row_per_contour: bool = False) -> bool:
    """Whether a cached drawing's outline lost contours to its ``max_paths`` rows: paths cut
    short in the arrays, or (``one_row_per_contour``: read resampled, one row per contour,
    :mod:`svgnet.glyphs.resample`) more contours than rows."""
    return bool(about.get("dropped_paths")) or (one_row_per_contour and about.get("contours", 0) > max_paths)


def cut_warning(cut: list[str], total: int, what: str, max_paths: int, hint: str) -> str | None:
    """One warning line for the ``cut`` files of ``total`` whose outline did not fit
    ``max_paths`` rows, or None when none was cut. ``hint`` says how to keep more."""
    if not cut:
        return None
    return (f"warning: {len(cut):,} of {total:,} {what} have more contours than {max_paths} rows hold: the rest "
            f"of each outline is left out of what the model reads (e.g. {cut[0]}); {hint}")


#: Any SVG files in the cache (:class:`svgnet.cache.CachedSamples`): icons, glyphs.
DRAWINGS = Reader("SVG", svg_fields, _read_entry)
