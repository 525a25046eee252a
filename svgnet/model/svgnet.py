"""SVG-Net (Bahari et al. 2021): scene SVG paths + agent histories -> the main agent's future.

Letters: ``B`` batch, ``P`` paths, ``S`` commands per path, ``N`` other agents, ``T`` observed
steps, ``H`` predicted steps, ``K`` modes, ``Z`` = d_z, ``L`` = P + N + 1 decoder tokens.

    P_hat   = path_encoder(paths)                 [B, P, Z]   path_encoder.py
              (or path_encoder(raster)            [B, 1, Z]   the rasterized-scene ablation)
    X_other = history_encoder(agents)             [B, N, Z]   history.py (its own weights)
    X_main  = history_encoder(hist)               [B, Z]      history.py (its own weights)
    Y       = decoder(P_hat (+) X_other (+) X_main, hist)      decoder.py

The batch is a dict of tensors (see the data module); every coordinate is in the focal
agent's frame, metres. ``config.inputs`` drops the scene and/or agent tokens (the paper's
Table II); the parts that an input choice does not use are not built. With
``config.path_encoder == "raster"`` the scene is one token (a ResNet-18 over the raster), so
P = 1 in the token layout, ``Prediction.n_paths`` is 1 and its attention weight is the whole
scene's, not a map element's.

Only what is real is computed: the path transformer runs over the real commands of the real
paths, packed ([n, D], layers.Packing), the agent encoder over the real agents, and the
decoder over the real tokens, its last layer over the main agent's token alone. Padding
slots (``path_mask``/``path_cmd_mask``/``agents_valid``/``agents_mask`` False) are never read,
and the predictions equal those of the full padded grid up to float rounding
(tests/test_packing.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from ..config import ModelConfig
from .decoder import Decoder
from .history import build_history_encoder
from .path_encoder import build_scene_encoder

INPUTS = ("history", "history+scene", "history+scene+agents")


@dataclass
class Prediction:
    """What every model returns. Coordinates: focal frame, metres.

    traj : [B, K, H, 2] predicted future positions.
    logits : [B, K] mode scores (softmax -> probabilities), or None when K = 1.
    attention : [B, P + N + 1] the decoder's attention of the main agent's token over the
        tokens [paths; agents; main] (last layer, mean over heads; 0 on padding), or None.
    n_paths, n_agents : P and N of that token layout (0 for inputs the model did not use).
    bezier : [B, K, C, 2] the same futures as C = 3G + 1 cubic Bézier points (G segments;
        bezier[:, :, 0] is the current position, the origin) when the model predicts Bézier
        futures (``ModelConfig.future``), else None (:mod:`svgnet.model.future`).
    """

    traj: torch.Tensor
    logits: torch.Tensor | None = None
    attention: torch.Tensor | None = None
    n_paths: int = 0
    n_agents: int = 0
    bezier: torch.Tensor | None = None

    @property
    def probs(self) -> torch.Tensor | None:
        """[B, K] mode probabilities (softmax of ``logits``), or None when there are no logits."""
        return None if self.logits is None else self.logits.float().softmax(dim=-1)

    def split_attention(self) -> dict[str, torch.Tensor]:
        """``attention`` cut into ``paths`` [B, P], ``agents`` [B, N] and ``main`` [B]."""
        if self.attention is None:
            raise ValueError("this prediction carries no attention")
        P, N = self.n_paths, self.n_agents
        return {"paths": self.attention[:, :P], "agents": self.attention[:, P:P + N],
                "main": self.attention[:, P + N]}


def check_config(config: ModelConfig) -> None:
    if config.inputs not in INPUTS:
        raise ValueError(f"inputs={config.inputs!r}; choose one of {INPUTS}")
    if config.modes < 1:
        raise ValueError(f"modes={config.modes}; need at least 1")
    for name, d in (("d_m", config.d_m), ("d_z", config.d_z)):
        if d % config.n_heads:
            raise ValueError(f"{name}={d} is not divisible by n_heads={config.n_heads}")


class SVGNet(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        check_config(config)
        self.config = config
        self.path_encoder = build_scene_encoder(config) if "scene" in config.inputs else None
        self.agent_encoder = build_history_encoder(config) if "agents" in config.inputs else None
        self.main_encoder = build_history_encoder(config)
        self.decoder = Decoder(config)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def forward(self, batch: dict[str, torch.Tensor]) -> Prediction:
        """The batch dict (never modified) -> Prediction."""
        hist, hist_mask = batch["hist"], batch["hist_mask"]                   # [B, T, 2], [B, T]
        tokens, masks = [], []
        if self.path_encoder is not None:
            tokens.append(self.path_encoder(batch))                           # [B, P, Z] (raster: [B, 1, Z])
            if self.config.path_encoder == "raster":
                masks.append(torch.ones_like(hist_mask[:, :1]))               # [B, 1]: the scene, always there
            else:
                masks.append(batch["path_mask"] & batch["path_cmd_mask"].any(-1))  # [B, P]
        if self.agent_encoder is not None:
            agents, agents_mask = batch["agents"], batch["agents_mask"]       # [B, N, T, 2], [B, N, T]
            B, N, T = agents_mask.shape
            valid = batch["agents_valid"] & agents_mask.any(-1)               # [B, N]
            real = valid.reshape(-1).nonzero().squeeze(1)                     # [n_a]: only real agents are encoded
            z = self.agent_encoder(agents.reshape(B * N, T, 2).index_select(0, real),
                                   agents_mask.reshape(B * N, T).index_select(0, real))  # [n_a, Z]
            tokens.append(z.new_zeros(B * N, z.shape[1]).index_copy(0, real, z).view(B, N, -1))  # [B, N, Z]
            masks.append(valid)
        tokens.append(self.main_encoder(hist, hist_mask).unsqueeze(1))        # [B, 1, Z]
        masks.append(torch.ones_like(hist_mask[:, :1]))                       # [B, 1]: always valid
        traj, logits, attention, bezier = self.decoder(torch.cat(tokens, 1), torch.cat(masks, 1),
                                                       hist, hist_mask)       # [B, L, Z] in
        n_paths = tokens[0].shape[1] if self.path_encoder is not None else 0
        n_agents = tokens[-2].shape[1] if self.agent_encoder is not None else 0
        return Prediction(traj, logits, attention, n_paths, n_agents, bezier)
