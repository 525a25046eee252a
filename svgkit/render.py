"""SVG -> PNG through cairosvg, with every external resource refused.

The only module that imports cairosvg. ``unsafe=False`` keeps cairosvg's XML
protections on (no entities, no external DTD) and its safe fetcher, which resolves
only ``data:`` URLs: rendering a file never reads another file or the network
(an ``<image href="file:///etc/passwd">`` draws nothing).
"""

from __future__ import annotations

import os

import numpy as np

from .errors import InputError


def render_png(svg: str | bytes, size: int | None = None, width: int | None = None,
               height: int | None = None, background: str | None = None) -> bytes:
    """Render SVG text to PNG bytes.

    size : the longer side in pixels, keeping the aspect ratio (overrides width/height).
    background : a CSS color to paint behind the drawing, or None for transparent.
    """
    import cairosvg  # deferred: importing cairo costs ~100 ms and svgkit works without rendering

    data = svg.encode("utf-8") if isinstance(svg, str) else svg
    if not data.strip():
        # cairosvg would take empty input for a URL and report the current folder.
        raise InputError(f"empty document ({len(data)} bytes): nothing to render")
    kwargs = {}
    if size is not None:
        from .reader import loads

        try:
            d = loads(data)
        except InputError:
            d = None  # let cairosvg decide the aspect ratio of files svgkit refuses to size
    if size is not None and d is None:
        kwargs = {"output_width": size}
    elif size is not None:
        if d.width >= d.height:
            kwargs = {"output_width": size, "output_height": max(1, round(size * d.height / d.width))}
        else:
            kwargs = {"output_height": size, "output_width": max(1, round(size * d.width / d.height))}
    else:
        if width is not None:
            kwargs["output_width"] = width
        if height is not None:
            kwargs["output_height"] = height
    try:
        return cairosvg.svg2png(bytestring=data, unsafe=False, background_color=background, **kwargs)
    except InputError:
        raise
    except Exception as e:  # cairosvg raises many types for bad input
        raise InputError(f"cannot render: {type(e).__name__}: {e}") from None


def render_file(src: str | os.PathLike, out: str | os.PathLike, size: int | None = None,
                background: str | None = None) -> None:
    """Render an SVG file to a PNG file (written atomically)."""
    from pathlib import Path

    from .files import write_atomic

    p = Path(src)
    if Path(out).is_dir():
        from .errors import OutputError

        raise OutputError(f"{out}: is a folder; name the PNG file to write")
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InputError(f"{p}: cannot read: {e.strerror or e}") from None
    try:
        png = render_png(data, size=size, background=background)
    except InputError as e:
        raise InputError(f"{p}: {e}") from None
    write_atomic(out, png)


def rasterize(svg: str | bytes, size: int, background: str = "white", gray: bool = False) -> np.ndarray:
    """Render SVG text into a square pixel array: ``[size, size, 3]`` uint8 RGB, or
    ``[size, size]`` uint8 ink (0 = background, 255 = black) with ``gray=True``.

    The viewBox is fitted into the square, centred (SVG's default ``xMidYMid meet``).
    The input rasters of the CNN baselines (glyphs, icons, scene maps) are made here.
    """
    import io

    from PIL import Image  # cairosvg's own dependency; deferred like cairosvg

    png = render_png(svg, width=size, height=size, background=background)
    img = Image.open(io.BytesIO(png)).convert("RGB")
    if img.size != (size, size):  # cairosvg keeps the aspect ratio of a non-square root
        canvas = Image.new("RGB", (size, size), background)
        canvas.paste(img, ((size - img.size[0]) // 2, (size - img.size[1]) // 2))
        img = canvas
    rgb = np.asarray(img, dtype=np.uint8)
    if not gray:
        return rgb
    return (255 - np.asarray(img.convert("L"), dtype=np.uint8)).astype(np.uint8)
