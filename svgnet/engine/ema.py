"""An exponential moving average of a model's weights (Polyak averaging).

At a high lr the weights of any one step carry that step's noise: the validation minFDE of a
K = 6 run at lr 1e-3 jumped by 22 % from one epoch to the next. The average of the last
~1/(1 - decay) steps' weights is what :func:`svgnet.engine.loop.fit` validates and saves.
"""

from __future__ import annotations

import copy

import torch


class Ema:
    """``model``'s weights averaged over the steps: after each optimizer step,
    ``avg <- d avg + (1 - d) w`` with ``d = min(decay, (1 + n) / (10 + n))`` at the n-th update
    (the warm-up keeps the first steps from dragging the start's random weights along).
    Buffers (batch-norm statistics) are copied, not averaged. ``model`` (the average) is a
    copy, on the same device, with no gradients."""

    def __init__(self, model: torch.nn.Module, decay: float):
        self.decay, self.updates = decay, 0
        self.model = copy.deepcopy(model).requires_grad_(False)

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = min(self.decay, (1 + self.updates) / (10 + self.updates))
        avg = [p for p in self.model.parameters() if p.is_floating_point()]
        new = [p.detach() for p in model.parameters() if p.is_floating_point()]
        torch._foreach_lerp_(avg, new, 1.0 - d)
        for a, b in zip(self.model.buffers(), model.buffers()):
            a.copy_(b)

    def state_dict(self) -> dict:
        return {"decay": self.decay, "updates": self.updates}

    def load(self, weights: dict, state: dict | None) -> None:
        """Restore a checkpoint's average (its ``model`` entry) and update count."""
        self.model.load_state_dict(weights)
        self.updates = int((state or {}).get("updates", 0))
