"""Glyph (or icon) classifiers: SVG-Net without agents, and the ResNet-18 raster baseline.

Letters: ``B`` batch, ``P`` path rows, ``S`` commands per row, ``Z`` = d_z, ``C`` classes,
``R`` raster side in pixels.

``GlyphClassifier`` is SVG-Net with the agents removed and a class head instead of the
trajectory head (the paper, section V, "Font dataset" classification)::

    P_hat = path_encoder(paths)                      [B, P, Z]   path_encoder.py, unchanged
    R     = Transformer([cls] (+) P_hat)             [B, 1+P, Z] decoder-style: width d_z, FF d_f,
                                                                 n_layers_dec layers, padding masked
    y     = MLP(Residual_3(R_cls))                   [B, C]      head_hidden widths, then C logits

Pooling: a **learned class token** (``cls``), prepended to the path tokens and always
valid. It plays the part of the main agent's token in SVG-Net's decoder, which the
trajectory is read out from; like there, the transformer has no positional encoding, so
the logits do not depend on the order of the path rows. The path encoder keeps the
attribute name ``path_encoder`` and SVGNet's layout, so scene- or icon-pretrained encoder
weights (``path_encoder.*``) load into it.

``RasterClassifier`` is ResNet-18 (torchvision's layout, from scratch) on the ``raster``
ink image [B, 1, R, R] uint8 that :mod:`svgnet.svgdata` stores, scaled to [0, 1].
"""

from __future__ import annotations

import torch
from torch import nn

from ..config import ModelConfig
from .layers import Transformer, feed_forward, residual_mlp
from .path_encoder import TransformerPathEncoder
from .resnet import ResNet18

#: Model kinds the classifier trainer accepts.
CLASSIFIERS = ("svgnet", "resnet18")


def trim_batch(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The path keys cut to the rows and commands any sample of the batch uses.

    Exact, only cheaper: padding rows and commands are masked everywhere (attention weight
    exactly 0, excluded from the means), and rows are filled from the first one (svgkit's
    tensors), so the cut-off part is padding only. Glyphs use 2-5 of 32 rows.
    """
    cmd_mask = batch["path_cmd_mask"]                                         # [B, P, S]
    rows = batch["path_mask"] & cmd_mask.any(-1)                              # [B, P]
    p = int(rows.any(0).nonzero().max()) + 1 if rows.any() else 1
    s = int(cmd_mask.any(0).any(0).nonzero().max()) + 1 if cmd_mask.any() else 1
    out = {}
    for k in ("path_cmd", "path_args", "path_arg_mask", "path_cmd_mask"):
        out[k] = batch[k][:, :p, :s]                                          # [B, p, s, ...]
    out["path_mask"] = batch["path_mask"][:, :p]                              # [B, p]
    out["path_kind"] = batch["path_kind"][:, :p]                              # [B, p]
    return out


class GlyphClassifier(nn.Module):
    """Path tensors of :mod:`svgnet.svgdata` -> class logits [B, n_classes]."""

    def __init__(self, config: ModelConfig, n_classes: int):
        super().__init__()
        if config.d_z % config.n_heads:
            raise ValueError(f"d_z={config.d_z} is not divisible by n_heads={config.n_heads}")
        if n_classes < 2:
            raise ValueError(f"n_classes={n_classes}; need at least 2")
        self.config, self.n_classes = config, n_classes
        self.path_encoder = TransformerPathEncoder(config)
        self.cls = nn.Parameter(torch.zeros(1, 1, config.d_z))               # [1, 1, Z]
        nn.init.normal_(self.cls, std=0.02)
        self.transformer = Transformer(config.d_z, config.n_heads, config.d_f, config.n_layers_dec,
                                       config.dropout, config.shared_layers)
        self.residual = residual_mlp(config.d_z, config.n_res_dec, config.dropout)
        self.head = feed_forward([config.d_z, *config.head_hidden, n_classes])

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """The batch dict (never modified) -> logits [B, C]."""
        b = trim_batch(batch)
        paths = self.path_encoder(b)                                          # [B, P, Z]
        mask = b["path_mask"] & b["path_cmd_mask"].any(-1)                    # [B, P]
        B = paths.shape[0]
        tokens = torch.cat([self.cls.expand(B, -1, -1).to(paths.dtype), paths], 1)  # [B, 1+P, Z]
        mask = torch.cat([torch.ones_like(mask[:, :1]), mask], 1)             # [B, 1+P]
        r = self.transformer(tokens, mask)                                    # [B, 1+P, Z]
        return self.head(self.residual(r[:, 0]))                              # [B, Z] -> [B, C]


class RasterClassifier(nn.Module):
    """``raster`` [B, 1, R, R] uint8 ink -> class logits [B, n_classes] (ResNet-18)."""

    def __init__(self, n_classes: int):
        super().__init__()
        self.n_classes = n_classes
        self.resnet = ResNet18(1, n_classes)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        x = batch["raster"].float() / 255.0                                   # [B, 1, R, R] in [0, 1]
        return self.resnet(x)                                                 # [B, C]


def build_classifier(kind: str, config: ModelConfig, n_classes: int) -> nn.Module:
    """``GlyphClassifier`` ("svgnet") or ``RasterClassifier`` ("resnet18")."""
    if kind == "svgnet":
        return GlyphClassifier(config, n_classes)
    if kind == "resnet18":
        return RasterClassifier(n_classes)
    raise ValueError(f"classifier {kind!r}; choose one of {CLASSIFIERS}")
