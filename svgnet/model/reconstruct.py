"""SVG reconstruction: SVG-Net's scene encoder + a DeepSVG-style non-autoregressive decoder.

The pretraining model of the paper's transfer experiment (section IV, "Leveraging other SVG
data"): the scene encoder is trained to reconstruct SVG icons, then copied (frozen) into
SVG-Net for trajectories (``svgnet train --init-scene-encoder RUN/best.pt``).

Letters: ``B`` batch, ``P`` path rows, ``S`` commands per row, ``D`` = d_m, ``Z`` = d_z,
``R`` independent rows (B x P flattened, or only the real rows of a batch).

    z      = path_encoder(paths)                   [B, P, Z]   path_encoder.py, unchanged
    x      = queries + Linear(z)                   [B*P, S, D] one learned query per position
    h      = transformer(x)                        [B*P, S, D] layers.py Transformer
    logits = Linear(h)                             [B, P, S, 5]     M, L, C, Z, END
    args   = Linear(h)                             [B, P, S, 4, 2]  slots x (x, y)

The encoder is exactly :class:`~svgnet.model.path_encoder.TransformerPathEncoder`, stored as
``path_encoder``: its state-dict keys are ``path_encoder.*``, the keys SVG-Net's encoder
has when built from the same :class:`~svgnet.config.ModelConfig`.

The decoder is DeepSVG's one-stage decoder (Carlier et al. 2020, ``model_cfg.decode_stages
= 1``, non-autoregressive): S learned constant query embeddings (DeepSVG's ``ConstEmbedding``
is a learned position table) with the row's latent added, self-attention over the S queries,
and two linear heads. DeepSVG adds the latent in every layer (``linear_global``); here it is
added once, before the first layer, so that the decoder is the project's plain
:class:`~svgnet.model.layers.Transformer`. DeepSVG predicts each argument as one of 256
quantized values; our arguments are continuous (box units, as the embedding reads them), so
the argument head is a regression: the 8 values of the 4 slots, in units of
``COORD_SCALE_M`` (``args * COORD_SCALE_M`` is in the input's units). Every row is decoded
on its own, so one latent per row is the whole description of that row.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from ..config import ModelConfig
from .embedding import N_ARGS, N_COMMANDS
from .layers import Transformer
from .path_encoder import TransformerPathEncoder


@dataclass
class Reconstruction:
    """What :class:`SVGAutoencoder` returns (rows in the batch's layout).

    logits : [B, P, S, 5] scores of the command ids M, L, C, Z, END (svgkit.tensors.CMD_*).
    args : [B, P, S, 4, 2] the slots start, control 1, control 2, end, each (x, y), in units
        of ``COORD_SCALE_M`` (multiply by it for the input's units, SVG y-down).
    latent : [B, P, Z] the encoder's one latent per row.
    """

    logits: torch.Tensor
    args: torch.Tensor
    latent: torch.Tensor

    @property
    def commands(self) -> torch.Tensor:
        """[B, P, S] int64: the most likely command id at every position."""
        return self.logits.argmax(dim=-1)


class ReconstructionDecoder(nn.Module):
    """One latent per row -> that row's S commands, all at once (non-autoregressive)."""

    def __init__(self, config: ModelConfig, n_layers: int):
        super().__init__()
        D, S = config.d_m, config.max_commands
        self.queries = nn.Embedding(S, D)  # DeepSVG ConstEmbedding: a learned position table
        self.latent = nn.Linear(config.d_z, D)
        self.transformer = Transformer(D, config.n_heads, 2 * D, n_layers, config.dropout)
        self.command = nn.Linear(D, N_COMMANDS)
        self.args = nn.Linear(D, N_ARGS)

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """z [R, Z] -> (logits [R, S, 5], args [R, S, 4, 2] in units of COORD_SCALE_M)."""
        R = z.shape[0]
        S = self.queries.num_embeddings
        x = self.queries.weight.unsqueeze(0) + self.latent(z).unsqueeze(1)    # [R, S, D]
        every = torch.ones(R, S, dtype=torch.bool, device=z.device)           # [R, S]: no padding
        h = self.transformer(x, every)                                        # [R, S, D]
        return self.command(h), self.args(h).view(R, S, 4, 2)                 # [R, S, 5], [R, S, 4, 2]


class SVGAutoencoder(nn.Module):
    """SVG-Net's scene encoder + the reconstruction decoder; see the module docstring.

    decoder_layers : transformer layers of the decoder (default: ``config.n_layers_path``,
        the encoder's depth, as DeepSVG's encoder and decoder have the same depth).
    """

    def __init__(self, config: ModelConfig, decoder_layers: int | None = None):
        super().__init__()
        if config.path_encoder != "transformer":
            raise ValueError(f"path_encoder={config.path_encoder!r}: the autoencoder pretrains the "
                             "transformer scene encoder")
        self.config = config
        self.decoder_layers = decoder_layers or config.n_layers_path
        self.path_encoder = TransformerPathEncoder(config)
        self.decoder = ReconstructionDecoder(config, self.decoder_layers)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def forward(self, batch: dict[str, torch.Tensor]) -> Reconstruction:
        """Path tensors (path_cmd [B, P, S], path_args [B, P, S, 4, 2], path_arg_mask,
        path_cmd_mask, path_kind; see embedding.py) -> Reconstruction. Never modifies ``batch``."""
        z = self.path_encoder(batch)                                          # [B, P, Z]
        B, P, Z = z.shape
        logits, args = self.decoder(z.reshape(B * P, Z))                      # [B*P, S, 5], [B*P, S, 4, 2]
        S = logits.shape[1]
        return Reconstruction(logits.view(B, P, S, N_COMMANDS), args.view(B, P, S, 4, 2), z)
