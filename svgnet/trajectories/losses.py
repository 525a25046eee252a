"""The training loss, one function for train and val. Squared metres (and metres, below).

Letters: ``B`` batch, ``K`` modes, ``H`` predicted steps.

K = 1 (the paper): the MSE between prediction and ground truth over the valid future steps
(mean over the valid x and y coordinates, m^2).

K > 1, four terms, each a mean over the samples with a valid step:

- ``mse``, winner-takes-all: the mode with the smallest ADE over the valid steps (no
  gradient through the choice) gets that same MSE; the others get none. With K = 1 this is
  exactly the paper's loss, so one regression loss (MSE) serves both.
- ``mse0``, the mean mode: mode 0 also gets the MSE on every sample, as a K = 1 model would,
  so one mode is always the conditional mean whatever the others specialize in.
- ``cls``: cross-entropy of the logits towards the soft target
  ``softmax(-FDE_k / MODE_TEMPERATURE_M)`` over the modes (each mode's final error, detached)
  rather than towards the one winner: modes near the truth share the credit.
- ``risk``: the expected final error under the predicted probabilities, ``sum_k p_k FDE_k``
  (metres, FDE detached; weight :data:`RISK_WEIGHT` per metre). Its minimum puts the
  probability on the mode of the smallest *expected* final error, which is what FDE@1 scores.

Why the last three: a hard winner target teaches P(mode k is the closest), whose most
probable mode is the one that wins alone most often (a narrow manoeuvre, or "stopped"),
rather than one of several near-equal modes that share the common case between them; on the
simulated towns that model's FDE@1 was twice the K = 1 model's. The risk term ranks the modes
by expected error, and the mean mode makes sure one of them is as good as the K = 1 model
(README: "Mode probabilities").

The total is mse + mse0 + cls + RISK_WEIGHT * risk. Samples with no valid future step
contribute nothing.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .metrics import ade, fde

#: Metres: the soft mode target's temperature, softmax(-FDE / MODE_TEMPERATURE_M).
MODE_TEMPERATURE_M = 2.0
#: Per metre: the weight of the expected final error under the mode probabilities.
RISK_WEIGHT = 1.0


def mode_targets(fde_k: torch.Tensor, temperature_m: float = MODE_TEMPERATURE_M) -> torch.Tensor:
    """Soft classification targets from each mode's final error: fde_k [B, K] metres -> [B, K]
    probabilities (rows sum to 1), the smaller the error the larger; no gradient.

    >>> mode_targets(torch.tensor([[0.0, 0.0, 100.0]])).round(decimals=6).tolist()
    [[0.5, 0.5, 0.0]]
    """
    return (-fde_k.detach().float() / temperature_m).softmax(dim=-1)


def _mse(traj: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """traj, target [B, H, 2] metres, mask [B, H] -> the mean squared error over valid coordinates, m^2."""
    sq = ((traj - target) ** 2).sum(-1) * mask                                # [B, H]
    return sq.sum() / (2 * mask.sum()).clamp(min=1)


def loss(pred, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """pred (a Prediction: traj [B, K, H, 2], logits [B, K] or None), batch (future [B, H, 2],
    future_mask [B, H]) -> (total, {"mse": ...; with K > 1 also "mse0", "cls", "risk"}, the
    parts detached)."""
    traj = pred.traj.float()                                                  # AMP: sums in float32
    target, mask = batch["future"].float(), batch["future_mask"]              # [B, H, 2], [B, H]
    B, K = traj.shape[:2]
    rows = torch.arange(B, device=traj.device)
    best = ade(traj.detach(), target, mask).argmin(dim=1) if K > 1 else torch.zeros(
        B, dtype=torch.long, device=traj.device)                              # [B]
    mse = _mse(traj[rows, best], target, mask)                                # the winner: [B, H, 2]
    parts = {"mse": mse.detach()}
    total = mse
    if K > 1 and pred.logits is not None:
        valid = mask.any(dim=1).float()                                       # [B]
        n = valid.sum().clamp(min=1)
        mse0 = _mse(traj[:, 0], target, mask)                                 # the mean mode
        fde_k = fde(traj.detach(), target, mask)                              # [B, K] metres
        logits = pred.logits.float()                                          # [B, K]
        cls = (F.cross_entropy(logits, mode_targets(fde_k), reduction="none") * valid).sum() / n
        risk = ((logits.softmax(-1) * fde_k).sum(-1) * valid).sum() / n       # metres
        parts.update(mse0=mse0.detach(), cls=cls.detach(), risk=risk.detach())
        total = total + mse0 + cls + RISK_WEIGHT * risk
    return total, parts
