"""Scene encoder f_scene: every SVG path -> one latent of width d_z (or the raster -> one).

Letters: ``B`` batch, ``P`` paths, ``S`` commands per path, ``D`` = d_m, ``Z`` = d_z, ``R``
raster side in pixels.

"transformer" (the paper, after DeepSVG's encoder): the commands of one path go through a
``n_layers_path``-layer transformer of width d_m with the padding commands masked, are
mean-pooled over the real commands (DeepSVG pools the same way) and projected to d_z. The
feed-forward width is 2 d_m, DeepSVG's (d_model 256, dim_feedforward 512); ModelConfig's d_f
is the decoder's. Paths are independent of each other here: [B, P] is flattened into rows.

"mlp" (the paper's "MLP encoded paths" ablation): the command embeddings of a path, padding
zeroed and padded to max_commands, are flattened and go through Linear -> ``n_layers_path``
residual blocks -> Linear to d_z.

"raster" (the paper's "Rasterized scene" ablation, Table III): the same map paths rendered
by cairosvg (the batch's ``raster`` [B, 3, R, R] uint8, one colour channel per map kind; see
svgnet.data) -> /255 -> ResNet-18 (resnet.py, trained from scratch) -> [B, 512] ->
Linear to d_z: ONE scene token [B, 1, Z] instead of one per path, so the decoder's attention
over the scene is a single weight, not one per map element.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import ModelConfig
from .embedding import CommandEmbedding
from .layers import Transformer, masked_mean, residual_mlp
from .resnet import ResNet18


class TransformerPathEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.embed = CommandEmbedding(config)
        self.transformer = Transformer(config.d_m, config.n_heads, 2 * config.d_m, config.n_layers_path,
                                       config.dropout, config.shared_layers)
        self.out = nn.Linear(config.d_m, config.d_z)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Path tensors (see embedding.py) -> [B, P, Z]."""
        x = self.embed(batch)                                                 # [B, P, S, D]
        B, P, S, D = x.shape
        cmd_mask = batch["path_cmd_mask"].reshape(B * P, S)                   # [B*P, S]
        h, _ = self.transformer(x.reshape(B * P, S, D), cmd_mask)             # [B*P, S, D]
        pooled = masked_mean(h, cmd_mask, dim=1)                              # [B*P, D]
        return self.out(pooled).view(B, P, self.out.out_features)            # [B, P, Z]


class MLPPathEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.embed = CommandEmbedding(config)
        self.max_commands = config.max_commands
        self.inp = nn.Linear(config.max_commands * config.d_m, config.d_m)
        self.blocks = residual_mlp(config.d_m, config.n_layers_path, config.dropout)
        self.out = nn.Linear(config.d_m, config.d_z)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Path tensors (see embedding.py) -> [B, P, Z]."""
        x = self.embed(batch)                                                 # [B, P, S, D]
        x = x * batch["path_cmd_mask"].unsqueeze(-1)                          # padding commands -> 0
        B, P, S, D = x.shape
        x = F.pad(x, (0, 0, 0, self.max_commands - S))                        # [B, P, S_max, D]
        h = F.relu(self.inp(x.reshape(B, P, self.max_commands * D)))          # [B, P, D]
        return self.out(self.blocks(h))                                       # [B, P, Z]


class RasterSceneEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.cnn = ResNet18(3, 0)
        self.out = nn.Linear(self.cnn.out_features, config.d_z)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """raster [B, 3, R, R] uint8 -> [B, 1, Z]."""
        x = batch["raster"].float() / 255.0                                   # [B, 3, R, R] in [0, 1]
        return self.out(self.cnn(x)).unsqueeze(1)                             # [B, 512] -> [B, 1, Z]


#: ModelConfig.path_encoder values -> classes.
PATH_ENCODERS = {"transformer": TransformerPathEncoder, "mlp": MLPPathEncoder, "raster": RasterSceneEncoder}


def build_path_encoder(config: ModelConfig) -> nn.Module:
    if config.path_encoder not in PATH_ENCODERS:
        raise ValueError(f"path_encoder={config.path_encoder!r}; choose one of {sorted(PATH_ENCODERS)}")
    return PATH_ENCODERS[config.path_encoder](config)
