"""svgnet: SVG-Net (Bahari et al., 2021) trained and run on scene SVGs read through svgkit."""

__version__ = "0.1.0"
