"""Render, decode and compare raster images for the conformance benchmark.

All images are numpy arrays indexed ``[row, column, channel]`` with ``uint8``
channels; sizes are in pixels. RGBA arrays carry *straight* (not premultiplied)
alpha; RGB arrays are opaque, usually the result of :func:`composite_over_white`.

The helpers only depend on numpy, cairocffi and cairosvg, which cairosvg already
brings along, so tests can reuse them without extra dependencies.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import cairocffi
import cairosvg.surface
import numpy as np
import numpy.typing as npt

__all__ = [
    "Comparison",
    "FetchRefused",
    "compare",
    "composite_over_white",
    "decode_png",
    "differing_pixels",
    "encode_png",
    "highlight_differences",
    "load_png",
    "png_size",
    "refuse_url",
    "render_svg",
    "side_by_side",
]

Image = npt.NDArray[np.uint8]
Mask = npt.NDArray[np.bool_]

#: Default anti-aliasing tolerance: a pixel differs when a channel differs by more than this (0-255).
DEFAULT_CHANNEL_TOLERANCE = 32
#: Default share of differing pixels (0-1) up to which two renderings still agree.
DEFAULT_MAX_DIFF_SHARE = 0.005


class FetchRefused(Exception):
    """Raised by :func:`refuse_url`: the renderer asked for an external resource."""


def refuse_url(url: str, resource_type: str) -> bytes:
    """A cairosvg ``url_fetcher`` that refuses every URL, ``data:`` ones included.

    Both the original and the normalized drawing are rendered without any
    resource from outside the document, so that a comparison never depends on
    the network or the file system. cairosvg does not catch the exception, so a
    document that needs a resource cannot be rendered, and is reported as such.
    """
    raise FetchRefused(f"refused to fetch {resource_type} from {url[:80]!r}")


def render_svg(svg: bytes | str, width: int, height: int) -> Image:
    """Render an SVG document with cairosvg to an RGBA image of ``width`` x ``height`` pixels.

    The document is stretched to that size the way cairosvg does with both
    ``output_width`` and ``output_height`` (its viewBox and preserveAspectRatio
    apply), so two documents that describe the same picture render to
    pixel-comparable images. External resources are refused (:func:`refuse_url`).
    Raises whatever cairosvg raises for a document it cannot render.
    """
    if isinstance(svg, str):
        svg = svg.encode("utf-8")
    # cairosvg 2.9's svg2png() does not pass url_fetcher on, but the surface's
    # convert() (which svg2png wraps) forwards extra keyword arguments to the Tree.
    png = cairosvg.surface.PNGSurface.convert(
        bytestring=svg,
        output_width=width,
        output_height=height,
        unsafe=False,
        url_fetcher=refuse_url,
    )
    assert isinstance(png, bytes)
    image = decode_png(png)
    if image.shape[:2] != (height, width):
        # cairosvg rounds surface sizes; a mismatch would make the comparison meaningless.
        raise ValueError(f"cairosvg rendered {image.shape[1]}x{image.shape[0]} px, asked {width}x{height}")
    return image


def _surface_to_rgba(surface: cairocffi.ImageSurface) -> Image:
    """Read a cairo surface of any format into a straight-alpha RGBA image."""
    width, height = surface.get_width(), surface.get_height()
    # Painting onto a fresh ARGB32 surface converts every format cairo may load a
    # PNG into (RGB24, A8, the float formats of 16-bit PNGs) into one known layout.
    argb = cairocffi.ImageSurface(cairocffi.FORMAT_ARGB32, width, height)
    context = cairocffi.Context(argb)
    context.set_source_surface(surface, 0, 0)
    context.set_operator(cairocffi.OPERATOR_SOURCE)
    context.paint()
    argb.flush()
    stride = argb.get_stride()
    # ARGB32 pixels are native-endian 32-bit words, so reading them as uint32
    # and shifting is independent of the machine's byte order.
    words = np.frombuffer(argb.get_data(), dtype=np.uint32).reshape(height, stride // 4)[:, :width]
    alpha = (words >> 24).astype(np.float64)
    premultiplied = np.stack([(words >> 16) & 0xFF, (words >> 8) & 0xFF, words & 0xFF], axis=-1).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        straight = np.where(alpha[..., None] > 0, premultiplied * 255.0 / alpha[..., None], 0.0)
    rgba = np.empty((height, width, 4), dtype=np.uint8)
    rgba[..., :3] = np.clip(np.rint(straight), 0, 255).astype(np.uint8)
    rgba[..., 3] = alpha.astype(np.uint8)
    return rgba


def decode_png(data: bytes) -> Image:
    """Decode PNG bytes into an RGBA image (straight alpha), ``shape == (height, width, 4)``."""
    return _surface_to_rgba(cairocffi.ImageSurface.create_from_png(io.BytesIO(data)))


def load_png(path: Path | str) -> Image:
    """Read a PNG file into an RGBA image (straight alpha)."""
    return decode_png(Path(path).read_bytes())


def png_size(path: Path | str) -> tuple[int, int]:
    """The ``(width, height)`` in pixels of a PNG file, read from its header only."""
    with open(path, "rb") as file:
        header = file.read(24)
    if len(header) < 24 or header[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    return int.from_bytes(header[16:20], "big"), int.from_bytes(header[20:24], "big")


def composite_over_white(rgba: Image) -> Image:
    """Composite an RGBA image (straight alpha) over an opaque white background; returns RGB.

    Comparing composited colours rather than raw RGBA makes fully transparent
    pixels equal whatever colour they carry, and weighs a colour difference by
    how visible it is, which is what "renders the same" means.
    """
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"expected an RGBA image, got shape {rgba.shape}")
    color = rgba[..., :3].astype(np.float64)
    alpha = rgba[..., 3:4].astype(np.float64) / 255.0
    return np.clip(np.rint(color * alpha + 255.0 * (1.0 - alpha)), 0, 255).astype(np.uint8)


def differing_pixels(a: Image, b: Image, tolerance: int = DEFAULT_CHANNEL_TOLERANCE) -> Mask:
    """Boolean mask (``height x width``) of the pixels where any channel differs by more than ``tolerance``.

    ``a`` and ``b`` must have the same shape (RGB, or RGBA compared channel by
    channel). ``tolerance`` is in channel units, 0-255; it absorbs the small
    colour differences that anti-aliasing of equivalent geometry produces.
    """
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    delta = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return np.asarray(delta.max(axis=-1) > tolerance)


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing two renderings of the same size.

    ``diff_share`` is the fraction (0-1) of pixels that differ; ``agree`` is
    whether it stays within the allowed share; ``mask`` marks the differing pixels.
    """

    diff_share: float
    agree: bool
    mask: Mask


def compare(
    a: Image,
    b: Image,
    tolerance: int = DEFAULT_CHANNEL_TOLERANCE,
    max_diff_share: float = DEFAULT_MAX_DIFF_SHARE,
) -> Comparison:
    """Compare two RGBA renderings of the same pixel size, both composited over white.

    They agree when at most ``max_diff_share`` (0-1) of the pixels differ by more
    than ``tolerance`` (0-255) in some channel.
    """
    mask = differing_pixels(composite_over_white(a), composite_over_white(b), tolerance)
    share = float(mask.mean()) if mask.size else 0.0
    return Comparison(diff_share=share, agree=share <= max_diff_share, mask=mask)


def highlight_differences(base: Image, mask: Mask) -> Image:
    """An RGB image for people: ``base`` (RGB) faded, with the differing pixels of ``mask`` in red."""
    faded = (base.astype(np.float64) * 0.25 + 255.0 * 0.75).astype(np.uint8)
    faded[mask] = (255, 0, 0)
    return faded


def side_by_side(images: list[Image], gap: int = 4) -> Image:
    """Place RGB images left to right, top-aligned, ``gap`` pixels apart, on a mid-grey background."""
    if not images:
        raise ValueError("no images")
    height = max(image.shape[0] for image in images)
    width = sum(image.shape[1] for image in images) + gap * (len(images) - 1)
    # Grey, not white, so that the panels' white backgrounds stay visibly separate.
    canvas = np.full((height, width, 3), 128, dtype=np.uint8)
    x = 0
    for image in images:
        canvas[: image.shape[0], x : x + image.shape[1]] = image[..., :3]
        x += image.shape[1] + gap
    return canvas


def encode_png(rgb: Image) -> bytes:
    """Encode an opaque RGB image as PNG bytes."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an RGB image, got shape {rgb.shape}")
    height, width = rgb.shape[:2]
    stride = cairocffi.ImageSurface.format_stride_for_width(cairocffi.FORMAT_RGB24, width)
    words = np.zeros((height, stride // 4), dtype=np.uint32)
    channels = rgb.astype(np.uint32)
    words[:, :width] = 0xFF000000 | (channels[..., 0] << 16) | (channels[..., 1] << 8) | channels[..., 2]
    buffer = bytearray(words.tobytes())
    surface = cairocffi.ImageSurface.create_for_data(buffer, cairocffi.FORMAT_RGB24, width, height, stride)
    output = io.BytesIO()
    surface.write_to_png(output)
    return output.getvalue()
