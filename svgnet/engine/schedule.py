"""The lr schedules of :func:`svgnet.engine.loop.fit`.

The paper's step decay was meant for 20 long epochs: inside a 40-minute CPU budget it never
anneals (a K = 6 run stopped with the lr still at 0.39x its start). The cosine schedule brings
the lr down as the run's steps, or its time budget, run out.
"""

from __future__ import annotations

import math
import time

import torch

from ..config import TrainConfig

#: The cosine schedule's last lr, as a fraction of the first.
COSINE_FLOOR = 0.01


def schedule_kind(tc: TrainConfig, epochs: int | None) -> str:
    """"step" or "cosine" (``tc.schedule``, "auto" resolved: cosine when the time budget, not a
    number of epochs, ends the run)."""
    if tc.schedule != "auto":
        return tc.schedule
    return "cosine" if epochs is None and tc.max_minutes else "step"


class Schedule:
    """The lr of each step, as a factor of ``TrainConfig.lr`` (see ``TrainConfig.schedule``).

    ``step``: ``lr_decay ** floor(step / steps_per_epoch / lr_decay_every)``. ``cosine``:
    ``floor + (1 - floor) (1 + cos(pi p)) / 2`` with ``p`` the part of the run done: steps over
    ``epochs x steps_per_epoch``, or, with no epoch count, time over the ``max_minutes`` budget
    (:meth:`start` sets the clock; a resumed run anneals over its new budget from where the
    old one stopped). Over the first ``tc.warmup`` steps the factor is scaled by
    ``(step + 1) / warmup``: from a random start at lr 1e-3 the ``paper`` preset stays at chance
    on glyphs without it (README, "The `paper` preset trains now"). The interface is the part
    of ``torch.optim.lr_scheduler`` that :func:`svgnet.engine.loop.fit` and the checkpoints
    use: ``step``, ``get_last_lr``, ``state_dict``, ``load_state_dict``.
    """

    def __init__(self, optimizer: torch.optim.Optimizer, tc: TrainConfig, steps_per_epoch: int,
                 epochs: int | None):
        self.optimizer, self.tc, self.steps_per_epoch, self.epochs = optimizer, tc, steps_per_epoch, epochs
        self.kind = schedule_kind(tc, epochs)
        if self.kind == "cosine" and epochs is None and not tc.max_minutes:
            raise ValueError("a cosine schedule needs epochs or max_minutes")
        self.base = [g["lr"] for g in optimizer.param_groups]
        self.steps, self.progress, self._from, self._t0 = 0, 0.0, 0.0, None
        self._set_lr()

    def start(self) -> None:
        """Start the budget's clock (time-based cosine only)."""
        self._t0, self._from = time.monotonic(), self.progress

    def part_done(self) -> float:
        """The part of the run done after the next step, 0..1 (0 for the step schedule)."""
        if self.kind == "step":
            return 0.0
        if self.epochs is not None:
            return (self.steps + 1) / max(1, self.epochs * self.steps_per_epoch)
        if self._t0 is None:
            self.start()
        used = (time.monotonic() - self._t0) / (self.tc.max_minutes * 60)
        return self._from + (1.0 - self._from) * used

    def factor(self) -> float:
        """The next step's lr over ``tc.lr``."""
        if self.kind == "step":
            f = self.tc.lr_decay ** math.floor(self.steps / self.steps_per_epoch / self.tc.lr_decay_every)
        else:
            f = COSINE_FLOOR + (1 - COSINE_FLOOR) * 0.5 * (1 + math.cos(math.pi * self.progress))
        return f * min(1.0, (self.steps + 1) / self.tc.warmup) if self.tc.warmup > 0 else f

    def step(self, progress: float | None = None) -> None:
        """One optimizer step done; ``progress``: :meth:`part_done` as all the ranks agreed on
        (the largest), else this process's own."""
        self.progress = min(1.0, max(self.progress, self.part_done() if progress is None else progress))
        self.steps += 1
        self._set_lr()

    def _set_lr(self) -> None:
        f = self.factor()
        for g, base in zip(self.optimizer.param_groups, self.base):
            g["lr"] = base * f

    def get_last_lr(self) -> list[float]:
        return [g["lr"] for g in self.optimizer.param_groups]

    def state_dict(self) -> dict:
        return {"kind": self.kind, "steps": self.steps, "progress": self.progress}

    def load_state_dict(self, state: dict) -> None:
        # A LambdaLR's state (checkpoints before this schedule) counts its steps in last_epoch.
        self.steps = int(state.get("steps", state.get("last_epoch", 0)))
        self.progress = float(state.get("progress", 0.0))
        self._t0 = None
        self._set_lr()
