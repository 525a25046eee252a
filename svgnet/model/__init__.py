"""SVG-Net and its baseline; one file per part, in dependency order:

layers.py (residual MLP, feed-forward stack, transformer over packed real tokens) ->
embedding.py (SVG commands) -> path_encoder.py (scene encoders; resnet.py for the
rasterized-scene variant) -> history.py (history encoders) -> decoder.py -> svgnet.py
(SVGNet, Prediction). lstm.py (the LSTM ED baseline) and mlp_baseline.py (the plain-MLP
reference over history, centerlines and agents) have the same interface. classifier.py
and reconstruct.py reuse the scene encoder for glyph classification and icon pretraining.

:data:`MODELS` keys ("svgnet", "lstm", "mlp") are the names stored in checkpoints and given
to ``--model``; they stay as they are.
"""

from __future__ import annotations

from torch import nn

from ..config import ModelConfig
from .lstm import LSTMBaseline
from .mlp_baseline import MLPBaseline
from .svgnet import INPUTS, Prediction, SVGNet

#: Model names the CLI accepts -> classes built from a ModelConfig.
MODELS = {"svgnet": SVGNet, "lstm": LSTMBaseline, "mlp": MLPBaseline}


def build_model(name: str, config: ModelConfig) -> nn.Module:
    """``MODELS[name](config)``, with a readable error for an unknown name."""
    if name not in MODELS:
        raise ValueError(f"model {name!r}; choose one of {sorted(MODELS)}")
    return MODELS[name](config)


__all__ = ["INPUTS", "MODELS", "LSTMBaseline", "MLPBaseline", "Prediction", "SVGNet", "build_model"]
