"""LSTM ED baseline (Argoverse, Chang et al. 2019): the focal history only, no map, no agents.

Letters: ``B`` batch, ``T`` observed steps, ``H`` predicted steps, ``K`` modes, ``Z`` = d_z
(the LSTM width).

Encoder: each observed frame (x / COORD_SCALE_M, y / COORD_SCALE_M, valid) -> Linear + ReLU
-> an LSTM over the T frames. Decoder: an LSTM cell unrolled H steps; its input is the
previous step's displacement (metres; at the first step the last observed one), its output
the next displacement, in metres per step (order 1 at 10 Hz, so unscaled); positions are
the running sum from the last observed position. For K > 1 the decoder runs K times from
the encoder state plus a learned per-mode offset, and a Linear on the encoder state gives
the K logits. Same ``forward(batch) -> Prediction`` as SVGNet.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import ModelConfig
from .layers import COORD_SCALE_M
from .svgnet import Prediction


class LSTMBaseline(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        Z, K = config.d_z, config.modes
        self.enc_in = nn.Linear(3, Z)
        self.encoder = nn.LSTM(Z, Z, batch_first=True)
        self.dec_in = nn.Linear(2, Z)
        self.decoder = nn.LSTMCell(Z, Z)
        self.dec_out = nn.Linear(Z, 2)
        self.mode_offset = nn.Parameter(torch.zeros(K, Z)) if K > 1 else None
        self.mode_logits = nn.Linear(Z, K) if K > 1 else None
        if K > 1:
            nn.init.normal_(self.mode_offset, std=0.5)  # distinct starts, or the K modes coincide

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def forward(self, batch: dict[str, torch.Tensor]) -> Prediction:
        """hist [B, T, 2], hist_mask [B, T] -> Prediction (traj [B, K, H, 2] metres)."""
        hist, mask = batch["hist"], batch["hist_mask"]                        # [B, T, 2], [B, T]
        B, K, H = hist.shape[0], self.config.modes, self.config.t_pred
        hist = torch.where(mask.unsqueeze(-1), hist, 0.0)                     # missing frames -> 0
        x = torch.cat([hist / COORD_SCALE_M, mask.unsqueeze(-1).to(hist.dtype)], -1)  # [B, T, 3]
        _, (h, c) = self.encoder(F.relu(self.enc_in(x)))                      # [1, B, Z] each
        h, c = h[0], c[0]                                                     # [B, Z]
        logits = self.mode_logits(h) if K > 1 else None                       # [B, K]
        if K > 1:
            h = (h.unsqueeze(1) + self.mode_offset).reshape(B * K, -1)        # [B*K, Z]
            c = c.repeat_interleave(K, dim=0)                                 # [B*K, Z]
        last_step_valid = (mask[:, -1] & mask[:, -2]).unsqueeze(-1)           # [B, 1]
        step = torch.where(last_step_valid, hist[:, -1] - hist[:, -2], 0.0)   # [B, 2] metres
        step = step.repeat_interleave(K, dim=0)                               # [B*K, 2]
        steps = []
        for _ in range(H):
            h, c = self.decoder(F.relu(self.dec_in(step)), (h, c))            # [B*K, Z]
            step = self.dec_out(h)                                            # [B*K, 2]
            steps.append(step)
        disp = torch.stack(steps, dim=1).view(B, K, H, 2)                     # [B, K, H, 2]
        traj = hist[:, -1].view(B, 1, 1, 2) + disp.cumsum(dim=2)              # [B, K, H, 2]
        return Prediction(traj, logits)
