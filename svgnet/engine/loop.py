"""The one training loop: trajectories, icon pretraining and glyph classification all train here.

A task hands :func:`fit` a :class:`Task`: its model (on its device already), its training
batches, one step (batch -> loss), its validation metric and what its checkpoints carry.
The rest is the same for every task:

- **Optimization**: AdamW over the parameters that require a gradient, the lr schedule of
  ``TrainConfig.schedule`` (:mod:`svgnet.engine.schedule`: the paper's step decay, or a
  cosine over the run's steps or its time budget; stepped per batch), gradient clipping at
  ``TrainConfig.grad_clip`` (norm), AMP on CUDA (bfloat16 where the GPU has it, else
  float16 with loss scaling).
- **Averaged weights**: with ``TrainConfig.ema`` > 0 an exponential moving average of the
  weights (:class:`svgnet.engine.ema.Ema`) is what is validated, scored and saved as the
  checkpoints' ``model``; last.pt also keeps the optimizer's own weights (``ema["raw"]``)
  that a resumed run goes on from.
- **DDP** when ``torch.distributed`` is initialized (``torchrun``): the model is wrapped,
  rank 0 alone logs and writes checkpoints, and the ranks take every stop decision together
  (one all-reduce of the flags per step, one per epoch), so ``max_minutes``, a NaN on one
  rank or the patience stop them all at the same step.
- **Budget**: ``TrainConfig.epochs`` epochs; with ``epochs=None`` and ``max_minutes``, until
  the budget runs out or the score has not improved for ``patience`` epochs (early
  stopping); with neither, the task's ``default_epochs``. The epoch in progress when the
  budget runs out ends there, is validated and saved.
- **Files** in the run folder: ``log.csv`` (one row per epoch: epoch, train_loss, the
  step's parts as ``train_*``, lr, epoch_s, val_s, samples_per_s, the metrics as ``val_*``;
  a fresh run starts a fresh log, a resumed one appends), TensorBoard in ``tb/`` when it is
  installed, ``best.pt`` when the score improves and ``last.pt`` after every epoch, both
  written atomically (:mod:`svgnet.engine.checkpoint`), best.pt first: a run killed between
  the two saves resumes from the older last.pt and reads the score best.pt was saved with,
  so a resumed run never replaces ``best.pt`` by a worse epoch.
- **A folder holding a run** (best.pt or last.pt) is refused without ``resume`` or
  ``overwrite`` (:func:`svgnet.engine.checkpoint.claim_run_folder`); ``overwrite`` removes
  its checkpoints and log before the first step.
- **Resume** from ``last.pt`` (weights, average, optimizer, schedule, epoch, best score); when there is
  none yet (a run killed in its first epoch) it says so and starts at epoch 1, so a restart
  loop can always pass it.
- **Integrity**: a NaN or infinite loss (on any rank), gradient norm, weight or validation
  score stops training with a :class:`TrainingError` naming the run, the epoch and the step,
  before anything of that epoch is saved, so ``best.pt`` and ``last.pt`` keep the last good
  epoch.

The score that picks ``best.pt`` (and that the patience watches) is the task's validation
metric ``Task.score``, epochs of equal score told apart by ``Task.tiebreak`` when the task
names one; without validation data, the epoch's training loss (lower is better).
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
import torch.distributed as dist

import svgkit

from ..config import TrainConfig, check_config
from . import checkpoint
from .ema import Ema
from .progress import Progress, append_csv
from .schedule import Schedule


class TrainingError(svgkit.SvgkitError):
    """Training cannot go on (the loss or the weights became NaN or infinite); the message
    names the run folder, the epoch and step, and what the checkpoints hold."""


class NonFiniteOutput(svgkit.SvgkitError):
    """A model (damaged, or diverged) gave NaN or infinite outputs; a task's validation raises
    it (on every rank together) and :func:`fit` stops with a :class:`TrainingError`."""


def seed_everything(seed: int) -> torch.Generator:
    """Seed Python, numpy and torch; returns a generator for the DataLoader's shuffling."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    g = torch.Generator()
    g.manual_seed(seed)
    return g


def to_device(batch: dict, device: torch.device) -> dict:
    return {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


class Batch(dict):
    """A collated batch, key -> tensor ``[B, ...]``: every tensor a view of one byte buffer.

    A DataLoader worker hands a batch to the main process by pickling it: a dict of tensors
    goes as one shared-memory block and one file descriptor per key, which cost the main
    process ~10 ms for a batch of 64 scenes (13 keys), a fifth of a core beside two
    workers; a Batch goes as one block (its buffer, in shared memory from the start in a
    worker) and comes back as views of it. A Batch whose tensors are no longer all views of
    its buffer (a key replaced or added) pickles as a plain dict.
    """

    def __reduce__(self):
        buf, layout = getattr(self, "_buffer", None), getattr(self, "_layout", ())
        ptr = buf.untyped_storage().data_ptr() if buf is not None else None
        if {k for k, *_ in layout} != set(self) or any(self[k].untyped_storage().data_ptr() != ptr for k in self):
            return dict, (dict(self),)
        return _batch_from, (buf, layout)


def _batch_from(buf: torch.Tensor, layout) -> Batch:
    out = Batch()
    for k, dtype, shape, offset, n in layout:
        out[k] = buf[offset:offset + n].view(dtype).view(shape)
    out._buffer, out._layout = buf, layout
    return out


def collate(batch: list[dict[str, torch.Tensor] | None]) -> Batch:
    """Stack samples into a :class:`Batch`: every key gets a leading ``B``. ``None`` items
    (scenes that :class:`svgnet.trajectories.scenes.SceneFiles` could not read) are left out.

    >>> b = collate([{"hist": torch.zeros(20, 2)}, None, {"hist": torch.ones(20, 2)}])
    >>> tuple(b["hist"].shape), b["hist"].dtype
    ((2, 20, 2), torch.float32)
    """
    batch = [s for s in batch if s is not None]
    if not batch:
        raise svgkit.InputError("a batch in which no scene could be read (see the warnings above)")
    B, layout, size = len(batch), [], 0
    for k, v in batch[0].items():
        n = B * v.numel() * v.element_size()
        layout.append((k, v.dtype, (B, *v.shape), size, n))
        size += -(-n // 64) * 64  # 64-byte aligned: a view of any dtype
    if torch.utils.data.get_worker_info() is not None:  # in a DataLoader worker: shared memory from the start
        buf = torch.empty(0, dtype=torch.uint8).set_(torch.UntypedStorage._new_shared(size))
    else:
        buf = torch.empty(size, dtype=torch.uint8)
    out = _batch_from(buf, layout)
    for k in out:
        torch.stack([s[k] for s in batch], out=out[k])
    return out


def _finite_params(model: torch.nn.Module) -> str | None:
    """The name of the first parameter or buffer holding a NaN or an infinity, or None."""
    for name, t in list(model.named_parameters()) + list(model.named_buffers()):
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            return name
    return None


def check_epoch(model: torch.nn.Module, train_loss: float | None, out: Path, epoch: int) -> None:
    """Before an epoch is validated and saved (epoch counts from 0): raise TrainingError when the training loss
    or a weight is NaN or infinite, so a good checkpoint is never replaced by a diverged one."""
    bad = _finite_params(model)
    if bad is not None or (train_loss is not None and not math.isfinite(train_loss)):
        what = f"weight {bad}" if bad is not None else f"the training loss ({train_loss})"
        raise TrainingError(f"{out}: training stopped at epoch {epoch + 1}: {what} became NaN or infinite; "
                            "nothing of this epoch was saved (lower --lr, or check the data)")


@dataclass
class Task:
    """What one task gives :func:`fit`.

    model : the model, on its device. batches : the training DataLoader (a
        DistributedSampler's epoch is set by fit).
    step : (model, batch on the device) -> (loss, parts): the loss to minimize and figures
        logged as ``train_<name>`` (epoch means, weighted by batch size); run under autocast.
        ``model`` is the DDP wrapper under torchrun.
    validate : model -> metrics (floats, or None where a metric is undefined) over the
        held-out data, summed across ranks under DDP; may raise :class:`NonFiniteOutput`.
        None: no validation data.
    score : the metric that picks best.pt; higher_is_better : its direction.
    tiebreak : a validation metric, lower is better, that decides between epochs of equal
        score, or None. A small validation set's accuracy saturates (558 glyphs: 100 % from
        epoch 82 of 284 in one run) while its loss still falls; the patience counts the epochs
        that improve neither, so such a run goes on while it still learns.
    saved : the checkpoint entries besides the weights and the loop's state
        (``model_config``, ``data_config``, ``model_kind``, ``extra``).
    fits : a resumed ``last.pt`` state -> None, or why it is another run's (an InputError
        names the file and says so).
    default_epochs : epochs when the config gives neither ``epochs`` nor ``max_minutes``.
    slow_hint : what to pass instead when an epoch takes long or will not fit the time budget
        (the ETA note of :func:`fit`), e.g. a smaller preset on a CPU; None: no advice.
    """

    model: torch.nn.Module
    batches: torch.utils.data.DataLoader
    step: Callable[[torch.nn.Module, dict], tuple[torch.Tensor, dict[str, Any]]]
    saved: dict
    validate: Callable[[torch.nn.Module], dict[str, Any]] | None = None
    score: str = "loss"
    higher_is_better: bool = False
    tiebreak: str | None = None
    fits: Callable[[dict], str | None] | None = None
    default_epochs: int = 20
    slow_hint: str | None = None


#: The first epoch's pace is measured over this many steps (at least) and seconds before the ETA note.
ETA_STEPS, ETA_SECONDS = 5, 3.0


def eta_note(rate: float, steps_per_epoch: int, step_s: float, left_s: float | None,
             max_minutes: float | None, hint: str | None) -> str | None:
    """The note :func:`fit` prints early in its first epoch when an epoch takes long: the ETA of
    one epoch (``step_s`` seconds per step); with a budget, how many epochs the ``left_s``
    seconds of the ``max_minutes`` budget hold, or that the run stops inside its first one;
    then what to pass instead (``hint``). None when an epoch takes under 2 minutes and fits
    the budget."""
    epoch_s = step_s * steps_per_epoch
    over = left_s is not None and epoch_s > left_s
    if epoch_s < 120 and not over:
        return None
    text = f"note: {rate:,.0f} samples/s: one epoch ({steps_per_epoch:,} steps) takes about {epoch_s / 60:,.1f} min"
    if over:
        text += (f", more than the {max_minutes:g}-minute budget: the run will stop inside its first epoch "
                 "with a barely trained model")
    elif left_s is not None:
        text += f": about {int(left_s // epoch_s)} in the {max_minutes:g}-minute budget"
    return text + (f"; {hint}" if hint else "")


@dataclass
class Fit:
    """What :func:`fit` did. best : the best score (``score`` names it), best_epoch its epoch.
    epochs : the last epoch trained (counting resumed ones). epoch_seconds : training time of
    each epoch of this call. stopped : why training ended before ``epochs`` ran out ("budget",
    "patience") or None. metrics : the last epoch's validation metrics."""

    best: float | None
    score: str
    best_epoch: int
    epochs: int
    epoch_seconds: list[float] = field(default_factory=list)
    stopped: str | None = None
    metrics: dict = field(default_factory=dict)
    parameters: int = 0


def _stored_best(path: Path, score_key: str, log) -> tuple[float | None, float | None]:
    """The score and tiebreak best.pt was saved with (for a resumed run, so it is never replaced
    by a worse one); (None, None) when there is none."""
    if not path.exists():
        return None, None
    try:
        state = checkpoint.load(path)
    except svgkit.InputError as e:
        log(f"warning: {e}; it will be replaced at the next improvement")
        return None, None
    x = state["extra"]
    value, tie = x.get("score_value", x.get("best")), x.get("tiebreak_value")
    if x.get("score") != score_key or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None, None
    return float(value), (float(tie) if isinstance(tie, (int, float)) and math.isfinite(tie) else None)


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except Exception:  # tensorboard is optional
        return None
    return SummaryWriter(str(out / "tb"))


def _rank_max(values: list[float], device: torch.device, distributed: bool) -> list[float]:
    """Each value's maximum over the ranks (one all-reduce)."""
    t = torch.tensor(values, dtype=torch.float64 if device.type != "mps" else torch.float32, device=device)
    if distributed:
        dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return t.tolist()


def _any_rank(flags: list[bool], device: torch.device, distributed: bool) -> list[bool]:
    """Each flag set on any rank (one all-reduce)."""
    return [v > 0 for v in _rank_max([1.0 if f else 0.0 for f in flags], device, distributed)]


def fit(task: Task, out: str | Path, tc: TrainConfig, *, resume: bool = False, overwrite: bool = False,
        log=print) -> Fit:
    """Train ``task`` into the run folder ``out``; see the module docstring.

    Raises
    ------
    svgkit.InputError : ``out`` holds a run and neither ``resume`` nor ``overwrite`` is set;
        ``resume`` from a last.pt of another run (``task.fits`` says why).
    TrainingError : the loss, a gradient, a weight or the score became NaN or infinite;
        nothing of that epoch was saved.
    """
    out = Path(out)
    check_config(tc, "training")
    checkpoint.claim_run_folder(out, resume=resume, overwrite=overwrite)
    distributed = dist.is_available() and dist.is_initialized()
    rank = dist.get_rank() if distributed else 0
    world = dist.get_world_size() if distributed else 1
    is_main = rank == 0
    say = log if is_main else (lambda m: None)
    model = task.model
    dev = next(model.parameters()).device
    epochs = tc.epochs if tc.epochs is not None else (None if tc.max_minutes else task.default_epochs)
    score_key = task.score if task.validate is not None else "train_loss"
    higher = task.higher_is_better and task.validate is not None

    tie_key = task.tiebreak if task.validate is not None else None

    def better(a: float, tie_a: float | None, b: float | None, tie_b: float | None) -> bool:
        if b is None:
            return True
        if a != b:
            return a > b if higher else a < b
        return tie_a is not None and (tie_b is None or tie_a < tie_b)

    params = [p for p in model.parameters() if p.requires_grad]
    # The fused kernel: one pass over all parameters (the cpu preset's step 3.1 -> 0.6 ms, the
    # paper's 14.6 -> 2.2 ms on the development CPU); torch has it for CPU and CUDA tensors.
    optimizer = torch.optim.AdamW(params, lr=tc.lr, weight_decay=tc.weight_decay,
                                  fused=dev.type in ("cpu", "cuda") or None)
    steps_per_epoch = max(1, len(task.batches))
    scheduler = Schedule(optimizer, tc, steps_per_epoch, epochs)
    start_epoch, best, best_tie, best_epoch = 0, None, None, 0
    last = out / "last.pt"
    averaged = None  # a resumed run's average (last.pt's model) and its state
    if resume:
        if last.exists():
            state = checkpoint.load(last, map_location=dev)
            why = task.fits(state) if task.fits is not None else None
            if why is not None:
                raise svgkit.InputError(f"{last}: {why}; use another --out or no --resume")
            raw = (state.get("ema") or {}).get("raw")
            model.load_state_dict(raw if raw is not None else state["model"])
            if raw is not None:
                averaged = (state["model"], state["ema"])
            if state["optimizer"] is not None:
                optimizer.load_state_dict(state["optimizer"])
            if state["scheduler"] is not None:
                scheduler.load_state_dict(state["scheduler"])
            start_epoch = state["epoch"]
            x = state["extra"]
            best = x.get("best") if x.get("score") == score_key else None
            best_tie = x.get("best_tiebreak") if best is not None else None
            best_epoch = x.get("best_epoch", start_epoch) if best is not None else 0
            say(f"resumed from {last} at epoch {start_epoch}")
            if best is None and x.get("best") is not None:
                say(f"note: {last} scored its best by {x.get('score')}, this run by {score_key}: "
                    "best.pt is replaced by the next epoch")
        else:
            say(f"note: --resume: no {last} yet (nothing to resume): starting at epoch 1")
        stored, stored_tie = _stored_best(out / "best.pt", score_key, say)
        if stored is not None and better(stored, stored_tie, best, best_tie):
            best, best_tie = stored, stored_tie  # best.pt is newer than last.pt (killed between the two saves)
    ema = Ema(model, tc.ema) if tc.ema > 0 else None
    if ema is not None and averaged is not None:
        ema.load(*averaged)
    scored = ema.model if ema is not None else model  # the weights validated and saved
    ddp_model = torch.nn.parallel.DistributedDataParallel(model) if distributed else model
    n_params = sum(p.numel() for p in model.parameters())

    use_amp = dev.type == "cuda"
    amp_dtype = torch.bfloat16 if use_amp and torch.cuda.is_bf16_supported() else torch.float16
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)
    # The first clock reading of the run (tests/ddp_skewed_clock.py skews the ones after it).
    deadline = time.monotonic() + tc.max_minutes * 60 if tc.max_minutes else None
    scheduler.start()
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "log.csv"
    if is_main and start_epoch == 0:
        # A fresh run: a fresh log; with overwrite, none of the replaced run's checkpoints either.
        for stale in [log_path] + ([] if resume else [out / name for name in checkpoint.RUN_FILES]):
            stale.unlink(missing_ok=True)
    writer = _tensorboard(out) if is_main else None
    saved = "best.pt and last.pt keep the last good epoch" if last.exists() else "no checkpoint was written"

    def fail(epoch: int, step: int, what: str) -> TrainingError:
        return TrainingError(f"{out}: training stopped at epoch {epoch + 1}, step {step}: {what}; {saved} "
                             f"(lower --lr, or check the data)")

    result = Fit(best=best, score=score_key, best_epoch=best_epoch, epochs=start_epoch, parameters=n_params)
    sampler = getattr(task.batches, "sampler", None)
    stale = 0  # epochs since the score last improved (the patience)
    eta_said = False
    epoch = start_epoch
    try:
        while epochs is None or epoch < epochs:
            if hasattr(sampler, "set_epoch"):
                sampler.set_epoch(epoch)
            ddp_model.train()
            bar = Progress(steps_per_epoch, f"epoch {epoch + 1}" + (f"/{epochs}" if epochs else "")) if is_main else None
            t0, seen, running, sums = time.monotonic(), 0, 0.0, {}
            past_deadline = False
            for step, batch in enumerate(task.batches, 1):
                batch = to_device(batch, dev)
                n = len(next(iter(batch.values())))
                with torch.autocast(dev.type, dtype=amp_dtype, enabled=use_amp):
                    loss, parts = task.step(ddp_model, batch)
                # One decision for every rank (a rank that left the loop alone would hang the
                # others in their next all-reduce): stop on a non-finite loss anywhere, and when
                # any rank is past the deadline; and one lr (a budget's cosine reads each rank's
                # clock: the furthest one sets everybody's).
                finite = bool(torch.isfinite(loss.detach()))
                bad, past, progress = _rank_max([float(not finite),
                                                 float(deadline is not None and time.monotonic() > deadline),
                                                 scheduler.part_done()], dev, distributed)
                bad, past_deadline = bad > 0, past > 0
                if bad:
                    raise fail(epoch, step, f"the loss is {float(loss.detach())}" if not finite
                               else "the loss is NaN or infinite on another rank")
                optimizer.zero_grad(set_to_none=True)
                scaler.scale(loss).backward()
                scaler.unscale_(optimizer)
                norm = torch.nn.utils.clip_grad_norm_(params, tc.grad_clip)
                if not scaler.is_enabled() and not bool(torch.isfinite(norm)):
                    # (With fp16 loss scaling an infinite gradient is normal: the scaler skips the step.)
                    raise fail(epoch, step, f"the gradient norm is {float(norm)}")
                scaler.step(optimizer)
                scaler.update()
                scheduler.step(progress)
                if ema is not None:
                    ema.update(model)
                running = 0.9 * running + 0.1 * loss.item() if seen else loss.item()
                seen += n
                for k, v in parts.items():
                    sums[k] = sums.get(k, 0.0) + float(v) * n
                if bar is not None:
                    bar.update(1, loss=running)
                if epoch == start_epoch and not eta_said and step >= ETA_STEPS and time.monotonic() - t0 >= ETA_SECONDS:
                    eta_said = True
                    step_s = (time.monotonic() - t0) / step
                    note = eta_note(seen * world / (step_s * step), steps_per_epoch, step_s,
                                    deadline - t0 if deadline is not None else None, tc.max_minutes, task.slow_hint)
                    if note is not None:
                        say(note)
                if past_deadline:
                    break
            if bar is not None:
                bar.close()
            elapsed = time.monotonic() - t0
            result.epoch_seconds.append(elapsed)
            check_epoch(model, running, out, epoch)
            if scored is not model:
                check_epoch(scored, None, out, epoch)
            t1 = time.monotonic()
            try:
                metrics = task.validate(scored) if task.validate is not None else {}
            except NonFiniteOutput as e:
                raise fail(epoch, steps_per_epoch, f"on the validation data {e}") from None
            val_s = time.monotonic() - t1
            score = metrics.get(score_key) if task.validate is not None else running
            if score is None or not math.isfinite(score):
                raise fail(epoch, steps_per_epoch, f"the {score_key} is {score}")
            tie = metrics.get(tie_key) if tie_key is not None else None
            tie = tie if tie is not None and math.isfinite(tie) else None
            improved = better(score, tie, result.best, best_tie)
            if improved:
                result.best, best_tie, result.best_epoch, stale = score, tie, epoch + 1, 0
            else:
                stale += 1
            result.epochs, result.metrics = epoch + 1, metrics
            if is_main:
                row = {"epoch": epoch + 1, "train_loss": running,
                       **{f"train_{k}": v / max(seen, 1) for k, v in sums.items()},
                       "lr": scheduler.get_last_lr()[0], "epoch_s": elapsed, "val_s": val_s,
                       "samples_per_s": seen * world / max(elapsed, 1e-9),
                       **{f"val_{k}": v for k, v in metrics.items()}}
                append_csv(log_path, row)
                if writer is not None:
                    for k, v in row.items():
                        if isinstance(v, (int, float)):
                            writer.add_scalar(k, v, epoch + 1)
                say(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
                common = dict(model=scored, optimizer=optimizer, scheduler=scheduler, train_config=tc,
                              ema=ema.state_dict() if ema is not None else None,
                              epoch=epoch + 1, metrics=metrics,
                              **{**task.saved, "extra": {**task.saved.get("extra", {}), "best": result.best,
                                                         "score": score_key, "score_value": score,
                                                         "best_tiebreak": best_tie, "tiebreak_value": tie,
                                                         "best_epoch": result.best_epoch}})
                # best.pt first: a run killed between the two saves resumes from the older
                # last.pt, and the resumed run reads best.pt's score (never saves a worse one).
                if improved:
                    checkpoint.save(out / "best.pt", **common)
                checkpoint.save(last, **common, raw=model if ema is not None else None)
                saved = "best.pt and last.pt keep the last good epoch"
            epoch += 1
            # The patience counts only when the budget, not a number of epochs, ends the run.
            patience_out = epochs is None and stale >= tc.patience
            if past_deadline:
                result.stopped = "budget"
                say(f"stopped after {tc.max_minutes} minutes (--max-minutes)")
                break
            if _any_rank([patience_out], dev, distributed)[0]:
                result.stopped = "patience"
                what = (f"neither the {score_key} nor, at equal {score_key}, the {tie_key} has improved" if tie_key
                        else f"the {score_key} has not improved")
                say(f"stopped at epoch {epoch}: {what} for {tc.patience} epochs "
                    f"(best {result.best:.4g} at epoch {result.best_epoch})")
                break
    finally:
        if writer is not None:
            writer.close()
    if distributed:
        dist.barrier()
    return result
