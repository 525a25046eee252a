"""Scene encoders f_scene: every SVG path -> one latent of width d_z (or the raster -> one).

Letters: ``B`` batch, ``P`` paths, ``S`` commands per path, ``D`` = d_m, ``Z`` = d_z, ``R``
raster side in pixels, ``n`` real commands of the batch.

"transformer" (:class:`TransformerPathEncoder`, the paper, after DeepSVG's encoder): the
commands of one path go through a ``n_layers_path``-layer transformer of width d_m with the
padding commands masked, are mean-pooled over the real commands (DeepSVG pools the same way)
and projected to d_z. The feed-forward width is 2 d_m, DeepSVG's (d_model 256,
dim_feedforward 512); ModelConfig's d_f is the decoder's. Paths are independent of each other
here. Only the real commands of the real paths (``path_mask`` and ``path_cmd_mask``) are
computed: they are packed into [n, D] (layers.Packing), so a scene whose paths use 5 of 16
command slots on average costs a third of the padded grid. A padding path's latent is
``Linear(0)`` (what the mean over no commands gives), and what padding slots hold never
matters.

"mlp" (:class:`ConcatPathEncoder`, the paper's "MLP encoded paths" ablation): the command
embeddings of a path, padding zeroed and padded to max_commands, are concatenated into one
vector and go through Linear -> ``n_layers_path`` residual blocks -> Linear to d_z.

"raster" (:class:`RasterSceneEncoder`, the paper's "Rasterized scene" ablation, Table III):
the same map paths rendered by cairosvg (the batch's ``raster`` [B, 3, R, R] uint8, one
colour channel per map kind; see svgnet.data) -> /255 -> ResNet-18 (resnet.py, trained from
scratch) -> [B, 512] -> Linear to d_z: ONE scene token [B, 1, Z] instead of one per path, so
the decoder's attention over the scene is a single weight, not one per map element.

:data:`SCENE_ENCODERS` maps the ``ModelConfig.path_encoder`` values (the names checkpoints
and the CLI use) to these classes.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import ModelConfig
from .embedding import CommandEmbedding
from .layers import Packing, Transformer, residual_mlp
from .resnet import ResNet18


class TransformerPathEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.embed = CommandEmbedding(config)
        self.transformer = Transformer(config.d_m, config.n_heads, 2 * config.d_m, config.n_layers_path,
                                       config.dropout, config.shared_layers)
        self.out = nn.Linear(config.d_m, config.d_z)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Path tensors (see embedding.py) -> [B, P, Z]; only the real commands are computed."""
        cmd_mask = batch["path_cmd_mask"]                                     # [B, P, S]
        B, P, S = cmd_mask.shape
        real = cmd_mask & batch["path_mask"].unsqueeze(-1)                    # [B, P, S]
        packing = Packing(real.reshape(B * P, S))                             # rows: the B*P paths
        x = self.embed.tokens(batch, packing.flat)                            # [n, D]
        h = self.transformer.packed(x, packing)                               # [n, D]
        return self.out(packing.mean(h)).view(B, P, self.out.out_features)   # [B*P, D] -> [B, P, Z]


class ConcatPathEncoder(nn.Module):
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


#: ModelConfig.path_encoder values (stored in checkpoints, given on the command line) -> the
#: scene encoders: two per-path encoders ([B, P, Z]) and the raster one ([B, 1, Z]).
SCENE_ENCODERS = {"transformer": TransformerPathEncoder, "mlp": ConcatPathEncoder, "raster": RasterSceneEncoder}


def build_scene_encoder(config: ModelConfig) -> nn.Module:
    """``SCENE_ENCODERS[config.path_encoder](config)``, with a readable error for an unknown name."""
    if config.path_encoder not in SCENE_ENCODERS:
        raise ValueError(f"path_encoder={config.path_encoder!r}; choose one of {sorted(SCENE_ENCODERS)}")
    return SCENE_ENCODERS[config.path_encoder](config)
