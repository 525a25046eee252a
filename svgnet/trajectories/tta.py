"""Test-time mirror averaging: a model's prediction of a scene averaged with its prediction of
the scene's mirror image, mirrored back.

A model trained on mirrored scenes (``svgnet train --mirror P``) has learned both the towns
and their mirror images, so the two predictions of one scene are two views of it whose errors
are partly independent; their average is a two-member ensemble at the cost of a batch twice
as large, with no second model. For K modes the mirrored prediction's modes are first matched
to the plain one's (the assignment of least total distance, mean over the future's steps)
and each matched pair averaged, positions and probabilities. Measured on models trained 40
CPU minutes with ``--mirror 0.5``, it lowers the error on every split, trained towns and
unseen ones: K = 6 minFDE by 2-9 %, K = 1 FDE by 1-6 % (README: "Mirrored scenes and test-time
mirror averaging"). A model trained without mirrored scenes predicts a left-hand world it never
saw for the mirror image (K = 1 FDE 1.83 -> 3.27 m on val), so it is refused there.

Letters: ``B`` batch, ``K`` modes, ``H`` future steps, ``C`` Bézier points.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from svgkit import InputError

from ..model.svgnet import Prediction
from .augment import mirror

#: ``--tta``'s values: "auto" averages for a model trained with mirrored scenes and not for
#: one trained without; "off" never; "mirror" always (refused for a model trained without).
TTA = ("auto", "off", "mirror")


def trained_mirror(state: dict) -> float:
    """The share of training scenes a checkpoint's (or an export's) model saw mirrored; 0 for
    runs stored before ``--mirror`` existed."""
    return float((state.get("extra") or {}).get("mirror", 0.0))


def _flip(t: torch.Tensor | None) -> torch.Tensor | None:
    """Focal-frame points ``[..., 2]`` mirrored back, y -> -y."""
    return None if t is None else torch.stack([t[..., 0], -t[..., 1]], dim=-1)


def match_modes(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """[B, K] long: for each scene, the mode of ``b`` [B, K, H, 2] matched to each mode of
    ``a`` [B, K, H, 2], the assignment of least total mean distance (metres; the Hungarian
    method, scipy's linear_sum_assignment)."""
    from scipy.optimize import linear_sum_assignment

    cost = (a[:, :, None].float() - b[:, None].float()).norm(dim=-1).mean(-1).cpu().numpy()  # [B, K, K]
    out = np.empty(cost.shape[:2], dtype=np.int64)
    for i, c in enumerate(cost):
        rows, cols = linear_sum_assignment(c)
        out[i, rows] = cols
    return torch.from_numpy(out).to(a.device)


def average(plain: Prediction, mirrored: Prediction) -> Prediction:
    """The mean of ``plain``, a prediction of the scenes, and ``mirrored``, the same model's
    prediction of their mirror images (in their own frame): mirrored back, its modes matched
    to ``plain``'s, each pair's positions (and Bézier points) and probabilities averaged. The
    attention is ``plain``'s."""
    traj, bezier = _flip(mirrored.traj), _flip(mirrored.bezier)
    logits = None
    if plain.logits is not None:
        pick = match_modes(plain.traj, traj)                                  # [B, K]
        rows = torch.arange(len(pick), device=pick.device)[:, None]
        traj = traj[rows, pick]
        bezier = None if bezier is None else bezier[rows, pick]
        probs = (plain.probs + mirrored.probs[rows, pick]) / 2                # [B, K]
        logits = probs.clamp_min(1e-12).log()
    return replace(plain, traj=(plain.traj + traj) / 2, logits=logits,
                   bezier=None if bezier is None else (plain.bezier + bezier) / 2)


class MirrorAveraged(torch.nn.Module):
    """A trajectory model (a torch module, or any ``batch -> Prediction`` callable such as an
    ONNX runner) whose prediction is :func:`average` of the batch and its mirror image, both
    in one forward pass of twice the batch."""

    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, batch: dict[str, torch.Tensor]) -> Prediction:
        n = len(batch["hist"])
        flipped = mirror(batch, torch.ones(n, dtype=torch.bool, device=batch["hist"].device))
        out = self.model({k: torch.cat([v, flipped[k]]) for k, v in batch.items()})

        def half(s: slice) -> Prediction:
            return replace(out, **{f: getattr(out, f)[s] if getattr(out, f) is not None else None
                                   for f in ("traj", "logits", "attention", "bezier")})

        plain, other = half(slice(0, n)), half(slice(n, 2 * n))
        return average(plain, other)


def with_tta(model, state: dict, tta: str, name: str):
    """The model to predict with under ``tta`` (:data:`TTA`): ``model`` itself, or
    :class:`MirrorAveraged` of it.

    Raises InputError naming ``name`` (the checkpoint or export) for an unknown value, and for
    "mirror" on a model trained without mirrored scenes.
    """
    if tta not in TTA:
        raise InputError(f"unknown --tta {tta!r} (one of {', '.join(TTA)})")
    p = trained_mirror(state)
    if tta == "mirror" and p <= 0:
        raise InputError(f"{name}: --tta mirror needs a model trained on mirrored scenes (svgnet train --mirror P); "
                         "this one never saw one, so its mirrored predictions would be of a world it does not know")
    return MirrorAveraged(model) if (tta == "mirror" or (tta == "auto" and p > 0)) else model
