"""Progress of a training run: a one-line display on stderr (loss and ETA), quiet when stderr
is not a terminal, and the per-epoch CSV log every training loop writes."""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path


def append_csv(path: Path, row: dict) -> None:
    """Append one row to a CSV log, writing the header (the row's keys) when the file is new."""
    new = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)


class Progress:
    """``update(n, **figures)`` redraws ``label [####....] 40% 120/300 loss 1.23 ETA 0:42``."""

    def __init__(self, total: int, label: str = "", stream=None, every: float = 0.25) -> None:
        self.total, self.label, self.done = max(total, 1), label, 0
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.start = self.last = time.monotonic()
        self.every = every
        self.figures: dict[str, float] = {}

    def update(self, n: int = 1, **figures: float) -> None:
        self.done += n
        self.figures.update(figures)
        now = time.monotonic()
        if self.tty and (now - self.last >= self.every or self.done >= self.total):
            self.last = now
            self.stream.write("\r" + self.line(now))
            self.stream.flush()

    def line(self, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        frac = min(1.0, self.done / self.total)
        elapsed = now - self.start
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        bar = "#" * int(frac * 20) + "." * (20 - int(frac * 20))
        figs = " ".join(f"{k} {v:.3g}" for k, v in self.figures.items())
        return (f"{self.label} [{bar}] {frac:4.0%} {self.done}/{self.total} {figs} "
                f"ETA {int(eta // 60)}:{int(eta % 60):02d}")

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
