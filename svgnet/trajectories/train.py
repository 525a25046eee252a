"""Training SVG-Net (or the LSTM baseline) on folders of scene SVGs.

Single process (device picked automatically: CUDA, then MPS, then CPU)::

    svgnet train scenes/train --val scenes/val --out runs/svgnet --preset cpu

Several GPUs or machines with torch.distributed (DDP), one process per device::

    torchrun --nproc_per_node=4 -m cli.svgnet train scenes/train --val scenes/val --out runs/ddp

Each process takes ``--batch-size`` samples per step, so the effective batch is
``batch_size x world_size``; the learning rate is not rescaled (say so when comparing
runs). On CPUs DDP uses gloo, on CUDA nccl. Rank 0 alone logs, evaluates and writes
checkpoints; the seed of rank r is ``seed + r``.

The loop is the paper's: AdamW, lr decayed by 0.9 every 2.5 epochs (per step, so
fractional epochs decay on time), MSE (K = 1) or winner-takes-all (K > 1). Logs go to
``OUT/log.csv`` (and TensorBoard when installed); ``OUT/last.pt`` after every epoch and
``OUT/best.pt`` whenever the validation FDE (minFDE for K > 1) improves (without validation
data: the epoch's training loss); ``--resume`` continues from ``OUT/last.pt``, and when there
is none yet (a run killed in its first epoch) says so and starts at epoch 1, so a restart
loop can always pass it. A resumed run never replaces ``best.pt`` by a worse epoch: it reads
the score ``best.pt`` was saved with.

Integrity: a NaN or infinite loss (on any rank), gradient norm, weight or validation score
stops training with a :class:`TrainingError` naming the run, the epoch and the step, before
anything is saved, so ``best.pt`` and ``last.pt`` keep the last good epoch. Under DDP the
ranks take every stop decision together (one all-reduce of the flags per step), so
``--max-minutes`` stops them all at the same step.
"""

from __future__ import annotations

import math
import os
import random
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, DistributedSampler

from svgkit.errors import InputError, SvgkitError

from . import checkpoint
from .cache import SceneDataset
from .config import PRESETS, DataConfig, ModelConfig, TrainConfig, check_config
from .data import SceneFiles, collate
from .device import pick_device
from .losses import loss as loss_fn
from .metrics import MetricSum
from .model import MODELS, build_model
from .progress import Progress, append_csv


def seed_everything(seed: int) -> torch.Generator:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    g = torch.Generator()
    g.manual_seed(seed)
    return g


def step_decay(optimizer: torch.optim.Optimizer, tc: TrainConfig, steps_per_epoch: int):
    """The paper's schedule: lr x ``tc.lr_decay`` every ``tc.lr_decay_every`` epochs, stepped per
    batch (so a fractional decay period decays on time)."""
    return torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: tc.lr_decay ** math.floor(step / steps_per_epoch / tc.lr_decay_every))


def to_device(batch: dict, device: torch.device) -> dict:
    return {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


class NonFinitePrediction(SvgkitError):
    """A model (damaged, or diverged) predicted NaN or infinite positions."""


class TrainingError(SvgkitError):
    """Training cannot go on (the loss or the weights became NaN or infinite); the message
    names the run folder, the epoch and step, and what the checkpoints hold."""


@torch.no_grad()
def validate(model: torch.nn.Module, loader: DataLoader, device: torch.device, modes: int) -> dict[str, float]:
    """The metrics of :mod:`svgnet.metrics` over a loader (summed across ranks under DDP).

    Raises NonFinitePrediction when the model predicts a NaN or an infinity for any scene
    (decided after the ranks' counts are summed, so every rank raises together).
    """
    model.eval()
    acc = MetricSum(modes=modes, device=device)
    total, n, bad = 0.0, 0, 0
    for batch in loader:
        batch = to_device(batch, device)
        pred = model(batch)
        traj = pred if isinstance(pred, torch.Tensor) else pred.traj
        bad += int((~torch.isfinite(traj.float()).flatten(1).all(dim=1)).sum())
        loss, _ = loss_fn(pred, batch)
        total += float(loss) * len(batch["hist"])
        n += len(batch["hist"])
        acc.update(pred, batch)
    if dist.is_available() and dist.is_initialized():
        acc.all_reduce()
        t = torch.tensor([total, n, bad], dtype=torch.float64, device=device)
        dist.all_reduce(t)
        total, n, bad = float(t[0]), int(t[1]), int(t[2])
    if bad:
        raise NonFinitePrediction(f"the model predicts NaN or infinite positions for {bad} of {n} scenes")
    out = acc.compute()
    out["loss"] = total / max(n, 1)
    return out


def _first_failures(failures: list[tuple[str, str]], what: str, log, limit: int = 10) -> None:
    """One warning line per unreadable file (the first ``limit``), then a count."""
    for _, reason in failures[:limit]:
        log(f"warning: {reason} (left out of the {what})")
    if len(failures) > limit:
        log(f"warning: {len(failures) - limit} more {what} files could not be read (left out)")


def _finite_params(model: torch.nn.Module) -> str | None:
    """The name of the first parameter or buffer holding a NaN or an infinity, or None."""
    for name, t in list(model.named_parameters()) + list(model.named_buffers()):
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            return name
    return None


def check_epoch(model: torch.nn.Module, train_loss: float | None, out: Path, epoch: int) -> None:
    """Before an epoch's checkpoints are written (pretraining and classification too): raise
    TrainingError when the training loss or a weight is NaN or infinite, so a good checkpoint
    is never replaced by a diverged one."""
    bad = _finite_params(model)
    if bad is not None or (train_loss is not None and not math.isfinite(train_loss)):
        what = f"weight {bad}" if bad is not None else f"the training loss ({train_loss})"
        raise TrainingError(f"{out}: training stopped at epoch {epoch + 1}: {what} became NaN or infinite; "
                            "nothing of this epoch was saved (lower --lr, or check the data)")


def _stored_best(path: Path, score_key: str, log) -> float | None:
    """The score best.pt was saved with (for a resumed run, so it is never replaced by a worse one)."""
    if not path.exists():
        return None
    try:
        state = checkpoint.load(path)
    except InputError as e:
        log(f"warning: {e}; it will be replaced at the next improvement")
        return None
    x = state["extra"]
    value = x.get("score_value", x.get("best"))
    if x.get("score") != score_key or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def train(data: str | os.PathLike, out: str | os.PathLike, *, val: str | os.PathLike | None = None,
          model_kind: str = "svgnet", preset: str = "paper", model_overrides: dict | None = None,
          data_config: DataConfig | None = None, train_config: TrainConfig | None = None,
          resume: bool = False, device: str | None = None, workers: int = 0,
          init_scene_encoder: str | None = None, freeze_scene_encoder: bool = False,
          cache_dir: str | os.PathLike | None = None, cache: bool = True, log=print) -> dict:
    """Train a model; returns the best score (``score`` names it). See the module docstring.

    Raises
    ------
    svgkit.InputError : a bad config or input (the message names it).
    TrainingError : the loss or the weights became NaN or infinite; nothing bad was saved.
    """
    tc = train_config or TrainConfig()
    dc = data_config or DataConfig()
    if model_kind not in MODELS:
        raise InputError(f"unknown model {model_kind!r} (one of {', '.join(MODELS)})")
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    check_config(dc, "svgnet train")
    check_config(tc, "svgnet train")
    try:
        mc = replace(ModelConfig(t_obs=dc.t_obs, t_pred=dc.t_pred, max_commands=dc.max_commands),
                     **PRESETS[preset], **(model_overrides or {}))
    except TypeError as e:
        raise InputError(f"svgnet train: {e}") from None
    check_config(mc, "svgnet train")
    if mc.path_encoder == "raster":  # the cache (and the checkpoint, so eval and predict) carry rasters
        dc = replace(dc, raster=mc.raster)
    out = Path(out)

    distributed = int(os.environ.get("WORLD_SIZE", "1")) > 1
    rank = 0
    if distributed:
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        dist.init_process_group(backend)
        rank = dist.get_rank()
        if torch.cuda.is_available():
            local = int(os.environ.get("LOCAL_RANK", "0"))
            torch.cuda.set_device(local)
            device = device or f"cuda:{local}"
    try:
        return _train(data, out, val, model_kind, mc, dc, tc, resume, device, workers, init_scene_encoder,
                      freeze_scene_encoder, cache_dir, cache, log, distributed, rank)
    finally:
        if distributed and dist.is_initialized():
            dist.destroy_process_group()


def _train(data, out: Path, val, model_kind: str, mc: ModelConfig, dc: DataConfig, tc: TrainConfig, resume: bool,
           device, workers: int, init_scene_encoder, freeze_scene_encoder: bool, cache_dir, cache: bool, log,
           distributed: bool, rank: int) -> dict:
    is_main = rank == 0
    dev = pick_device(device)
    gen = seed_everything(tc.seed + rank)

    def dataset(files):
        # The cache reads every scene once, up front; without it the DataLoader's workers
        # parse the SVG files themselves, every epoch (SceneFiles).
        return SceneDataset(files, dc, cache_dir=cache_dir) if cache else SceneFiles(files, dc, warn=log)

    train_set = dataset(data)
    if is_main:
        _first_failures(train_set.failures, "training data", log)
    if len(train_set) == 0:
        raise InputError(f"{data}: no usable scenes")
    val_set = dataset(val) if val is not None else None
    if val_set is not None and is_main:
        _first_failures(val_set.failures, "validation data", log)
    if is_main:
        for line in train_set.repairs + (val_set.repairs if val_set is not None else []):
            log(f"warning: {line}")
    sampler = DistributedSampler(train_set, seed=tc.seed) if distributed else None
    train_loader = DataLoader(train_set, batch_size=tc.batch_size, shuffle=sampler is None, sampler=sampler,
                              collate_fn=collate, num_workers=workers, generator=gen, drop_last=len(train_set) > tc.batch_size)
    val_loader = None
    if val_set is not None and len(val_set):
        vs = DistributedSampler(val_set, shuffle=False) if distributed else None
        val_loader = DataLoader(val_set, batch_size=max(tc.batch_size, 64), sampler=vs, collate_fn=collate,
                                num_workers=workers)

    model = build_model(model_kind, mc).to(dev)
    if init_scene_encoder:
        _load_scene_encoder(model, init_scene_encoder, freeze_scene_encoder)
    n_params = sum(p.numel() for p in model.parameters())
    if is_main:
        log(f"{model_kind}: {n_params:,} parameters on {dev}; {len(train_set):,} training scenes"
            + (f", {len(val_set):,} validation scenes" if val_set is not None else ""))
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=tc.lr, weight_decay=tc.weight_decay)
    steps_per_epoch = max(1, len(train_loader))
    scheduler = step_decay(optimizer, tc, steps_per_epoch)
    # Without validation data the training loss is the score (lower is better, like the FDE).
    score_key = ("FDE" if mc.modes == 1 else "minFDE") if val_loader is not None else "train_loss"
    start_epoch, best = 0, None
    if resume:
        last = out / "last.pt"
        if last.exists():
            state = checkpoint.load(last, map_location=dev)
            if state["model_config"] != mc or state["data_config"] != dc or state["model_kind"] != model_kind:
                raise InputError(f"{last}: a checkpoint of another config; use another --out or no --resume")
            model.load_state_dict(state["model"])
            if state["optimizer"] is not None:
                optimizer.load_state_dict(state["optimizer"])
            if state["scheduler"] is not None:
                scheduler.load_state_dict(state["scheduler"])
            start_epoch = state["epoch"]
            x = state["extra"]
            best = x.get("best") if x.get("score") == score_key else None
            if is_main:
                log(f"resumed from {last} at epoch {start_epoch}")
                if best is None and x.get("best") is not None:
                    log(f"note: {last} scored its best by {x.get('score')}, this run by {score_key}: "
                        "best.pt is replaced by the next epoch")
        elif is_main:
            log(f"note: --resume: no {last} yet (nothing to resume): starting at epoch 1")
        stored = _stored_best(out / "best.pt", score_key, log if is_main else (lambda m: None))
        if stored is not None and (best is None or stored < best):
            best = stored  # best.pt is newer than last.pt (a run killed between the two saves)
    ddp_model = torch.nn.parallel.DistributedDataParallel(model) if distributed else model

    use_amp = dev.type == "cuda"
    amp_dtype = torch.bfloat16 if use_amp and torch.cuda.is_bf16_supported() else torch.float16
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)
    writer = _tensorboard(out) if is_main else None
    log_path = out / "log.csv"
    deadline = time.monotonic() + tc.max_minutes * 60 if tc.max_minutes else None
    out.mkdir(parents=True, exist_ok=True)
    saved = "best.pt and last.pt keep the last good epoch" if (out / "last.pt").exists() else "no checkpoint was written"

    def fail(epoch: int, step: int, what: str) -> TrainingError:
        return TrainingError(f"{out}: training stopped at epoch {epoch + 1}, step {step}: {what}; {saved} "
                             f"(lower --lr, or check the data)")

    stopped = False
    try:
        for epoch in range(start_epoch, tc.epochs):
            if sampler is not None:
                sampler.set_epoch(epoch)
            ddp_model.train()
            bar = Progress(steps_per_epoch, f"epoch {epoch + 1}/{tc.epochs}") if is_main else None
            t0, seen, running = time.monotonic(), 0, 0.0
            for step, batch in enumerate(train_loader, 1):
                batch = to_device(batch, dev)
                with torch.autocast(dev.type, dtype=amp_dtype, enabled=use_amp):
                    pred = ddp_model(batch)
                    loss, parts = loss_fn(pred, batch)
                # One decision for every rank (a rank that left the loop alone would hang the
                # others in their next all-reduce): stop on a non-finite loss anywhere, and when
                # any rank is past --max-minutes.
                flags = torch.tensor([0.0 if bool(torch.isfinite(loss.detach())) else 1.0,
                                      1.0 if deadline is not None and time.monotonic() > deadline else 0.0],
                                     device=dev)
                if distributed:
                    dist.all_reduce(flags, op=dist.ReduceOp.MAX)
                if flags[0] > 0:
                    raise fail(epoch, step, f"the loss is {float(loss.detach())}" if bool(~torch.isfinite(loss.detach()))
                               else "the loss is NaN or infinite on another rank")
                optimizer.zero_grad(set_to_none=True)
                scaler.scale(loss).backward()
                scaler.unscale_(optimizer)
                norm = torch.nn.utils.clip_grad_norm_(params, 5.0)
                if not scaler.is_enabled() and not bool(torch.isfinite(norm)):
                    # (With fp16 loss scaling an infinite gradient is normal: the scaler skips the step.)
                    raise fail(epoch, step, f"the gradient norm is {float(norm)}")
                scaler.step(optimizer)
                scaler.update()
                scheduler.step()
                seen += len(batch["hist"])
                running = 0.9 * running + 0.1 * loss.item() if seen > len(batch["hist"]) else loss.item()
                if bar is not None:
                    bar.update(1, loss=running)
                if flags[1] > 0:
                    stopped = True
                    break
            if bar is not None:
                bar.close()
            elapsed = time.monotonic() - t0
            bad = _finite_params(model)
            if bad is not None:
                raise fail(epoch, seen, f"weight {bad} became NaN or infinite")
            try:
                metrics = validate(model, val_loader, dev, mc.modes) if val_loader is not None else {}
            except NonFinitePrediction as e:
                raise fail(epoch, steps_per_epoch, f"on the validation data {e}") from None
            score = metrics.get(score_key, running) if val_loader is not None else running
            if not math.isfinite(score):
                raise fail(epoch, steps_per_epoch, f"the {score_key} is {score}")
            if is_main:
                row = {"epoch": epoch + 1, "train_loss": running, "lr": scheduler.get_last_lr()[0],
                       "samples_per_s": seen * (dist.get_world_size() if distributed else 1) / max(elapsed, 1e-9),
                       **{f"val_{k}": v for k, v in metrics.items()}}
                append_csv(log_path, row)
                if writer is not None:
                    for k, v in row.items():
                        writer.add_scalar(k, v, epoch + 1)
                log(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
                improved = best is None or score < best
                if improved:
                    best = score
                common = dict(model=model, model_config=mc, data_config=dc, train_config=tc, optimizer=optimizer,
                              scheduler=scheduler, epoch=epoch + 1, metrics=metrics, model_kind=model_kind,
                              extra={"best": best, "score": score_key, "score_value": score})
                # best.pt first: a run killed between the two saves resumes from the older
                # last.pt, and the resumed run reads best.pt's score (never saves a worse one).
                if improved:
                    checkpoint.save(out / "best.pt", **common)
                checkpoint.save(out / "last.pt", **common)
                saved = "best.pt and last.pt keep the last good epoch"
            if stopped:
                if is_main:
                    log(f"stopped after {tc.max_minutes} minutes (--max-minutes)")
                break
    finally:
        if writer is not None:
            writer.close()
    if distributed:
        dist.barrier()
    return {"best": best, "score": score_key, "parameters": n_params}


def _load_scene_encoder(model: torch.nn.Module, path: str, freeze: bool) -> None:
    """Copy the path (scene) encoder's weights from a pretraining or training checkpoint.

    Raises InputError naming the file when it holds no scene encoder, when this model has
    none (``--model lstm``, ``--inputs history``), or when the two encoders differ in size or
    kind (another preset, another max_commands): the message gives both sides.
    """
    state = checkpoint.load(path)
    prefix = "path_encoder."
    weights = {k[len(prefix):]: v for k, v in state["model"].items() if k.startswith(prefix)}
    if not weights:
        raise InputError(f"{path}: has no scene encoder weights to initialize from")
    encoder = getattr(model, "path_encoder", None)
    if encoder is None:
        raise InputError(f"{path}: this model has no scene encoder to initialize "
                         "(the LSTM baseline and --inputs history have none)")
    # What the encoder's weights depend on; n_heads changes no shape but does change the model.
    fields = ("path_encoder", "d_m", "d_z", "n_heads", "n_layers_path", "shared_layers", "max_commands",
              "n_path_kinds")

    def preset_of(cfg: ModelConfig) -> str:
        name = next((n for n, over in PRESETS.items()
                     if all(getattr(replace(ModelConfig(), **over), f) == getattr(cfg, f)
                            for f in fields if f != "max_commands")), None)
        return f"the {name} preset" if name else "no preset"

    theirs, ours = state["model_config"], model.config
    own = encoder.state_dict()
    misfit = sorted({k for k in own if k not in weights or weights[k].shape != own[k].shape}
                    | (set(weights) - set(own)))
    differ = [f"{f} {getattr(theirs, f)} vs {getattr(ours, f)}" for f in fields
              if getattr(theirs, f) != getattr(ours, f)]
    if misfit or differ:
        raise InputError(f"{path}: its scene encoder does not fit this model's: the checkpoint's is "
                         f"{preset_of(theirs)}, this model's {preset_of(ours)} ("
                         + (", ".join(differ) if differ else f"{prefix}{misfit[0]} differs")
                         + "); train with the preset the encoder was trained with")
    encoder.load_state_dict(weights)
    if freeze:
        for p in encoder.parameters():
            p.requires_grad_(False)


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except Exception:  # tensorboard is optional
        return None
    return SummaryWriter(str(out / "tb"))
