"""svgnet: SVG-Net (Bahari et al., 2021) trained and run on scene SVGs read through svgkit."""

import importlib.util

if importlib.util.find_spec("torch") is None:  # a base install (svgkit alone): say which extra, not a traceback later
    raise ImportError("svgnet needs torch: install the svgnet extra: pip install 'svgnet[svgnet]'")

__version__ = "0.1.0"
