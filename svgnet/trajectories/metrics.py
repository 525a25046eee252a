"""Displacement metrics, as the Argoverse evaluator defines them. Distances in metres.

Letters: ``B`` batch, ``K`` modes, ``H`` predicted steps.

Pure functions on tensors (``ade``, ``fde``, ``miss_rate``, ``displacement_metrics``) and
``MetricSum``, an accumulator of per-sample sums and a sample count (tensors), so that
ranks can be summed (``all_reduce``) or shards merged (``merge``) before the one division.
Every model and baseline goes through this code.

Masks: ``mask`` [B, H] marks the valid future steps. ADE averages over the valid steps; FDE
is the error at the last valid step. A sample with no valid step gets 0 from ``ade``/``fde``
and is left out of ``MetricSum`` (it is not counted).

Names reported by ``MetricSum.compute``:
K = 1: ``ADE``, ``FDE``, ``MR`` (FDE > 2 m).
K > 1 (``get_displacement_errors_and_miss_rate`` of argoverse-api): the mode with the
smallest FDE gives ``minFDE``, ``minADE`` (the ADE of that same mode, not the smallest ADE)
and ``MR`` (its FDE > 2 m); ``brier-minFDE`` = minFDE + (1 - p)^2 with p that mode's softmax
probability (uniform 1/K when there are no logits); ``ADE@1``, ``FDE@1``, ``MR@1`` of the
most probable mode (ties and no logits: the first mode).
Smoothness, for every K: ``jerk``, the mean magnitude of the third difference of the predicted
positions (the most probable mode's for K > 1) over the future, in m/s^3 at 10 Hz
(:data:`STEP_S`), and ``jerk_gt``, the same of the ground truth: a model whose futures zigzag
from step to step has a jerk far above the ground truth's.
"""

from __future__ import annotations

import torch

MISS_THRESHOLD_M = 2.0
#: Seconds between predicted steps (Argoverse 1 and 2 and the SUMO data are 10 Hz).
STEP_S = 0.1


def _all_valid(target: torch.Tensor) -> torch.Tensor:
    return torch.ones(target.shape[:2], dtype=torch.bool, device=target.device)  # [B, H]


def ade(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Average displacement error, metres: pred [B, K, H, 2], target [B, H, 2], mask [B, H] -> [B, K]."""
    mask = _all_valid(target) if mask is None else mask
    dist = torch.linalg.vector_norm(pred - target.unsqueeze(1), dim=-1)      # [B, K, H]
    m = mask.unsqueeze(1).to(dist.dtype)                                      # [B, 1, H]
    return (dist * m).sum(-1) / m.sum(-1).clamp(min=1.0)                      # [B, K]


def fde(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Final displacement error at the last valid step, metres: [B, K, H, 2], [B, H, 2], [B, H] -> [B, K]."""
    mask = _all_valid(target) if mask is None else mask
    B, K, H, _ = pred.shape
    steps = torch.arange(H, device=mask.device).expand(B, H)                 # [B, H]
    last = torch.where(mask, steps, -1).max(dim=1).values                     # [B]; -1: none valid
    i = last.clamp(min=0).view(B, 1, 1)
    t_last = target.gather(1, i.expand(B, 1, 2))                              # [B, 1, 2]
    p_last = pred.gather(2, i.unsqueeze(1).expand(B, K, 1, 2)).squeeze(2)     # [B, K, 2]
    err = torch.linalg.vector_norm(p_last - t_last, dim=-1)                   # [B, K]
    return err * (last >= 0).unsqueeze(1)                                     # 0 where no step is valid


def jerk(traj: torch.Tensor, mask: torch.Tensor | None = None, step_s: float = STEP_S) -> torch.Tensor:
    """Mean jerk magnitude, m/s^3: traj [B, H, 2] metres, mask [B, H] -> [B], over the windows of
    4 consecutive valid steps (the third difference / step_s^3); 0 for a sample without one."""
    mask = torch.ones(traj.shape[:2], dtype=torch.bool, device=traj.device) if mask is None else mask
    d3 = traj[:, 3:] - 3 * traj[:, 2:-1] + 3 * traj[:, 1:-2] - traj[:, :-3]    # [B, H - 3, 2]
    ok = (mask[:, 3:] & mask[:, 2:-1] & mask[:, 1:-2] & mask[:, :-3]).to(traj.dtype)  # [B, H - 3]
    mag = torch.linalg.vector_norm(d3, dim=-1) / step_s ** 3
    return (mag * ok).sum(-1) / ok.sum(-1).clamp(min=1.0)


def miss_rate(fde_m: torch.Tensor, threshold_m: float = MISS_THRESHOLD_M) -> torch.Tensor:
    """1.0 where the final displacement error (metres) exceeds ``threshold_m`` or is not a number
    (a NaN prediction is a miss, never a hit), else 0.0 (same shape)."""
    return (~(fde_m <= threshold_m)).float()


def displacement_metrics(traj: torch.Tensor, logits: torch.Tensor | None, target: torch.Tensor,
                         mask: torch.Tensor | None = None,
                         threshold_m: float = MISS_THRESHOLD_M) -> dict[str, torch.Tensor]:
    """Per-sample metrics [B] (names in the module docstring) and ``valid`` [B] (any valid step).

    traj [B, K, H, 2] metres, logits [B, K] or None, target [B, H, 2], mask [B, H].
    """
    mask = _all_valid(target) if mask is None else mask
    traj, target = traj.float(), target.float()
    B, K = traj.shape[:2]
    ade_k, fde_k = ade(traj, target, mask), fde(traj, target, mask)           # [B, K] each
    out = {"valid": mask.any(dim=1), "jerk_gt": jerk(target, mask)}
    if K == 1:
        out.update(ADE=ade_k[:, 0], FDE=fde_k[:, 0], MR=miss_rate(fde_k[:, 0], threshold_m), jerk=jerk(traj[:, 0], mask))
        return out
    probs = (logits.float().softmax(-1) if logits is not None
             else torch.full((B, K), 1.0 / K, device=traj.device))             # [B, K]
    rows = torch.arange(B, device=traj.device)
    best = fde_k.argmin(dim=1)                                                # [B]: first on ties
    top = probs.argmax(dim=1)                                                 # [B]
    min_fde = fde_k[rows, best]
    out.update({
        "minADE": ade_k[rows, best], "minFDE": min_fde, "MR": miss_rate(min_fde, threshold_m),
        "brier-minFDE": min_fde + (1.0 - probs[rows, best]) ** 2,
        "ADE@1": ade_k[rows, top], "FDE@1": fde_k[rows, top],
        "MR@1": miss_rate(fde_k[rows, top], threshold_m), "jerk": jerk(traj[rows, top], mask),
    })
    return out


def metric_names(modes: int) -> tuple[str, ...]:
    """What ``MetricSum(modes).compute()`` reports."""
    if modes == 1:
        return ("ADE", "FDE", "MR", "jerk", "jerk_gt")
    return ("minADE", "minFDE", "MR", "brier-minFDE", "ADE@1", "FDE@1", "MR@1", "jerk", "jerk_gt")


class MetricSum:
    """Sums of per-sample metrics and the number of samples; ``compute()`` divides.

    The set of names is fixed by ``modes`` at construction, so every DDP rank holds the same
    states even before its first batch. ``update`` accepts a ``Prediction`` (anything with
    ``.traj`` and ``.logits``) or a bare trajectory tensor [B, K, H, 2], and the batch dict
    (``future``, ``future_mask``). The states live on ``device`` (default CPU); under NCCL pass
    the rank's CUDA device.
    """

    def __init__(self, modes: int = 1, threshold_m: float = MISS_THRESHOLD_M,
                 device: torch.device | str | None = None):
        self.modes, self.threshold_m = modes, threshold_m
        self.sums = {name: torch.zeros((), device=device) for name in metric_names(modes)}
        self.count = torch.zeros((), device=device)

    @torch.no_grad()
    def update(self, pred, batch: dict[str, torch.Tensor]) -> None:
        traj, logits = (pred, None) if isinstance(pred, torch.Tensor) else (pred.traj, pred.logits)
        if traj.shape[1] != self.modes:
            raise ValueError(f"MetricSum(modes={self.modes}) got {traj.shape[1]} modes")
        per = displacement_metrics(traj, logits, batch["future"], batch.get("future_mask"), self.threshold_m)
        w = per.pop("valid").float()                                          # [B]
        for name in self.sums:
            self.sums[name] = self.sums[name] + (per[name] * w).sum().to(self.count.device)
        self.count = self.count + w.sum().to(self.count.device)

    def merge(self, other: MetricSum) -> MetricSum:
        """Add ``other``'s sums into this one (same modes); returns self."""
        if other.sums.keys() != self.sums.keys():
            raise ValueError("cannot merge MetricSums with different modes")
        for name in self.sums:
            self.sums[name] = self.sums[name] + other.sums[name].to(self.sums[name].device)
        self.count = self.count + other.count.to(self.count.device)
        return self

    def all_reduce(self) -> MetricSum:
        """Sum the states over torch.distributed ranks (a no-op without a process group); returns self."""
        import torch.distributed as dist

        if not (dist.is_available() and dist.is_initialized()):
            return self
        names = list(self.sums)
        flat = torch.stack([self.sums[n] for n in names] + [self.count])      # [M + 1]
        dist.all_reduce(flat)
        self.sums = {name: flat[i] for i, name in enumerate(names)}
        self.count = flat[-1]
        return self

    def compute(self) -> dict[str, float]:
        """Means over the counted samples (NaN before any)."""
        n = float(self.count)
        return {name: (float(s) / n if n else float("nan")) for name, s in self.sums.items()}
