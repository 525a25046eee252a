"""Pretraining SVG-Net's scene encoder on SVG icons: reconstruction, DeepSVG style.

The paper's transfer experiment (section IV, "Leveraging other SVG data"): the scene
encoder learns to reconstruct icons (:class:`~svgnet.model.reconstruct.SVGAutoencoder`),
then SVG-Net is trained for trajectories with that encoder copied in and frozen::

    svgnet pretrain icons/ --out runs/icons --preset cpu --max-minutes 12
    svgnet train scenes/train --val scenes/val --out runs/transfer --preset cpu \\
        --init-scene-encoder runs/icons/best.pt --freeze-scene-encoder

Letters: ``B`` icons in a batch, ``P`` path rows, ``S`` commands per row, ``R`` real rows
of a batch, ``N`` sampled points.

**Data.** Any folders of SVG files, each file one icon, through the cache
(:class:`svgnet.cache.CachedSamples`, :data:`svgnet.drawings.DRAWINGS`) with an
:class:`~svgnet.config.SvgConfig` (files that fail are skipped and reported):
normalized into the square ``[-box/2, box/2]^2`` (box 100 by default), SVG y-down.

**Split** (by file, seeded): the files that loaded, in the dataset's order (sorted paths),
are permuted by ``numpy.random.default_rng(seed)``; the first ``max(1, round(n *
val_fraction))`` are held out. ``RUN/split.json`` lists the held-out files. A file that
starts (or stops) failing to load changes the split: compare runs on the stored list.

The loss and the counts are in :mod:`svgnet.icons.objective`, the geometry and the Chamfer
distance in :mod:`svgnet.icons.geometry`, the pictures in :mod:`svgnet.icons.pictures`;
the loop is the engine's (:mod:`svgnet.engine.loop`), with a constant lr.

**Metrics** on the held-out icons (:func:`evaluate`), box units where the box is 100:

- ``command_accuracy``: predicted command id == true id on the real commands (END not
  counted); ``command_accuracy_with_end`` counts the END padding of real rows too;
- ``argument_error``: mean Euclidean distance (x, y) between predicted and true slot points,
  on the slots the true command uses, where the predicted command is the true one;
- ``chamfer``: per icon, points sampled on the input's and on the reconstruction's geometry
  (:mod:`svgnet.icons.geometry`: 8 per segment, closing lines included), then the
  symmetric mean nearest distance (the mean of the two one-way means); averaged over icons. Icons whose
  reconstruction draws nothing are counted in ``empty_reconstructions`` and left out
  (``chamfer`` is null, not NaN, in metrics.json when every one is empty).

**Outputs** in ``RUN/``: the engine's ``log.csv``, ``last.pt`` and ``best.pt`` (the lowest
validation loss), ``split.json``, ``metrics.json`` (the
best checkpoint's held-out metrics), and ``reconstructions/``: for ``reconstructions``
held-out icons evenly spread over the held-out list (so over the folders given, whose files
come one folder after the other) ``NN-NAME.svg`` and ``.png`` (input left in black,
reconstruction right in red, both as outlines in their 100-box frames) and ``overview.png``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Subset

import svgkit
from svgkit import InputError

from ..cache import CachedSamples, sample_files
from ..config import PRESETS, ModelConfig, SvgConfig, TrainConfig, sized
from ..drawings import DRAWINGS, cut_warning, outline_cut
from ..engine import checkpoint
from ..engine.device import pick_device
from ..engine.loop import Task, collate, fit, seed_everything, to_device
from ..engine.progress import Progress
from ..model.reconstruct import SVGAutoencoder
from .geometry import chamfer, icon_geometry, sample_points
from .objective import LOSS_WEIGHTS, SMOOTH_L1_BETA, command_counts, finish_counts, icon_rows, loss, pack_rows
from .pictures import write_reconstructions

MODEL_KIND = "svg-autoencoder"


@torch.no_grad()
def evaluate(model: SVGAutoencoder, loader: DataLoader, device: torch.device, box: float = 100.0,
             chamfer_too: bool = True, weights: dict[str, float] | None = None) -> dict[str, float]:
    """Loss and the metrics of the module docstring over a loader of icons (box units of 100)."""
    model.eval()
    sums = dict.fromkeys(("right", "real", "right_end", "positions", "arg_err", "slots"), 0.0)
    total, n_rows = 0.0, 0
    cham, empty, icons = [], 0, 0
    for batch in loader:
        batch = to_device(batch, device)
        packed = pack_rows(batch)
        rec = model(packed)
        value, _ = loss(rec, packed, weights)
        rows = int(packed["path_mask"].shape[1])
        total, n_rows = total + float(value) * rows, n_rows + rows
        for k, v in command_counts(rec, packed, box).items():
            sums[k] += v
        icons += len(batch["path_mask"])
        if chamfer_too:
            counts = batch["path_mask"].sum(1).tolist()
            for tc, ta, pc, pa in icon_rows(rec, packed, counts):
                every = np.ones(len(tc), dtype=bool)
                a = sample_points(icon_geometry(tc, ta, every))
                b = sample_points(icon_geometry(pc, pa, every))
                if len(b) == 0:
                    empty += 1
                elif len(a):
                    cham.append(chamfer(a, b) * 100.0 / box)
    out = {"loss": total / max(n_rows, 1), **finish_counts(sums), "icons": icons}
    if chamfer_too:
        out.update(chamfer=float(np.mean(cham)) if cham else None, chamfer_icons=len(cham),
                   empty_reconstructions=empty)
    return out


def split_indices(n: int, val_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """(train, held-out) item indices of n files: a seeded permutation, the first
    ``max(1, round(n * val_fraction))`` held out; both sorted.

    >>> split_indices(10, 0.2, 0) == split_indices(10, 0.2, 0)
    True
    >>> [len(p) for p in split_indices(10, 0.2, 0)]
    [8, 2]
    """
    perm = np.random.default_rng(seed).permutation(n)
    n_val = max(1, round(n * val_fraction))
    return sorted(perm[n_val:].tolist()), sorted(perm[:n_val].tolist())


def model_config(preset: str, svg_config: SvgConfig) -> ModelConfig:
    """The preset's ModelConfig with ``max_commands`` of the SVG config: SVG-Net built from the
    same preset (and scenes with the same max_commands) has the same scene encoder."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    return sized(preset, max_commands=svg_config.max_commands)


def load_autoencoder(path: str | os.PathLike, device: str | torch.device = "cpu") -> tuple[SVGAutoencoder, dict]:
    """A pretraining checkpoint's model with its weights, in eval mode: ``(model, state)``.

    Raises InputError naming the file when it is not a pretraining checkpoint or its weights
    do not fit.
    """
    def build(state: dict) -> SVGAutoencoder:
        if state["model_kind"] != MODEL_KIND:
            raise InputError(f"{path}: a {state['model_kind']!r} checkpoint, not {MODEL_KIND!r} (svgnet pretrain)")
        return SVGAutoencoder(state["model_config"], state["extra"].get("decoder_layers"))

    return checkpoint.load_model(path, device, build)


def pretrain(icons, out: str | os.PathLike, *, preset: str = "cpu", svg_config: SvgConfig = SvgConfig(),
             epochs: int | None = None, batch_size: int = 32, lr: float = 1e-3, max_minutes: float | None = None,
             val_fraction: float = 0.1, seed: int = 0, reconstructions: int = 16, device: str | None = None,
             workers: int = 1, overwrite: bool = False, schedule: str = "auto", ema: float = 0.999, warmup: int = 0,
             log=print) -> dict:
    """Pretrain the scene encoder on icon folders; returns the held-out metrics (see the module
    docstring for the data, split, loss, metrics and the files written under ``out``).

    Parameters
    ----------
    icons : a folder or file, or a list of them (every ``*.svg`` under a folder).
    out : the run folder. preset : "cpu" or "paper" (:data:`svgnet.config.PRESETS`): train
        SVG-Net with the same preset to transfer the encoder.
    epochs : None: 50, or with ``max_minutes`` until the budget runs out or the validation
        loss stops improving (:class:`~svgnet.config.TrainConfig`).
    max_minutes : stop training after this long (the epoch in progress ends there).
    val_fraction : share of the files held out (0 < f < 1). reconstructions : pictures written.
    workers : processes for building the cache. overwrite : start afresh in a folder that
        holds a run (else refused: there is no resume). schedule, warmup, ema : the lr schedule, its warmup and
        the weight average (:class:`~svgnet.config.TrainConfig`).

    Raises
    ------
    svgkit.InputError : a folder without SVG files, no usable SVG, too few files to split,
        an unknown preset, ``out`` holds a run and ``overwrite`` is not set.
    """
    items = [icons] if isinstance(icons, (str, os.PathLike)) else list(icons)
    if not items:
        raise InputError("no icon folders given")
    if not 0 < val_fraction < 1:
        raise InputError(f"val_fraction {val_fraction}: must be between 0 and 1")
    mc = model_config(preset, svg_config)
    files = 0
    for item in items:
        if not Path(item).exists():
            raise InputError(f"{item}: no such file or folder")
        n = len(sample_files(item))
        if n == 0:
            raise InputError(f"{item}: no SVG files (*.svg)")
        files += n
    out = Path(out)
    checkpoint.claim_run_folder(out, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)
    dev = pick_device(device)
    gen = seed_everything(seed)

    bar = Progress(files, "caching")
    ds = CachedSamples(items, DRAWINGS, svg_config, workers=workers, progress=bar.update)
    bar.close()
    if ds.failures:
        log(f"{len(ds.failures):,} of {files:,} files skipped, e.g. {ds.failures[0][1]}")
    lost = [ds.index.files[i] for i in range(len(ds)) if outline_cut(ds.about(i), svg_config.max_paths)]
    warning = cut_warning(lost, len(ds), "icons", svg_config.max_paths, f"--max-paths {2 * svg_config.max_paths} keeps more")
    if warning is not None:
        log(warning)
    if len(ds) == 0:
        raise InputError(f"{', '.join(map(str, items))}: no usable SVG among {files:,} files"
                         + (f" (e.g. {ds.failures[0][1]})" if ds.failures else ""))
    if len(ds) < 2:
        raise InputError(f"{', '.join(map(str, items))}: {len(ds)} usable SVG; need 2 or more to hold some out")
    train_idx, val_idx = split_indices(len(ds), val_fraction, seed)
    svgkit.write_atomic(out / "split.json", json.dumps({
        "seed": seed, "val_fraction": val_fraction, "train_files": len(train_idx),
        "val_files": [ds.index.files[i] for i in val_idx], "failed": [list(f) for f in ds.failures]}, indent=1))

    model = SVGAutoencoder(mc).to(dev)
    n_params = model.num_parameters()
    n_enc = sum(p.numel() for p in model.path_encoder.parameters())
    log(f"{MODEL_KIND}: {n_params:,} parameters ({n_enc:,} in the scene encoder) on {dev}; "
        f"{len(train_idx):,} training icons, {len(val_idx):,} held out")
    train_loader = DataLoader(Subset(ds, train_idx), batch_size=batch_size, shuffle=True, collate_fn=collate,
                              generator=gen, drop_last=len(train_idx) > batch_size)
    val_loader = DataLoader(Subset(ds, val_idx), batch_size=max(batch_size, 64), collate_fn=collate)
    # A constant lr for a number of epochs (lr_decay 1); a budget-driven run anneals (schedule "auto").
    tc = TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed, max_minutes=max_minutes,
                     lr_decay=1.0, schedule=schedule, ema=ema, warmup=warmup)
    extra = {"decoder_layers": model.decoder_layers, "loss_weights": LOSS_WEIGHTS,
             "smooth_l1_beta": SMOOTH_L1_BETA, "split_seed": seed, "val_fraction": val_fraction}

    def step(net: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict]:
        packed = pack_rows(batch)
        return loss(net(packed), packed)

    def validate(net: torch.nn.Module) -> dict:
        metrics = evaluate(net, val_loader, dev, svg_config.box, chamfer_too=False)
        metrics.pop("icons")
        return metrics

    task = Task(model=model, batches=train_loader, step=step, validate=validate, score="loss", default_epochs=50,
                saved=dict(model_config=mc, data_config=svg_config, model_kind=MODEL_KIND, extra=extra))
    run = fit(task, out, tc, overwrite=overwrite, log=log)

    model, _ = load_autoencoder(out / "best.pt", dev)
    final = evaluate(model, val_loader, dev, svg_config.box)
    shown = np.unique(np.linspace(0, len(val_idx) - 1, min(reconstructions, len(val_idx))).round().astype(int))
    pictures = write_reconstructions(model, ds, [val_idx[i] for i in shown], out / "reconstructions", dev,
                                     svg_config.box)
    cut = run.stopped == "budget"
    whole = run.epoch_seconds[:-1] if cut and len(run.epoch_seconds) > 1 else run.epoch_seconds  # a cut epoch is shorter
    result = {**final, "best_epoch": run.best_epoch, "epochs": run.epochs, "stopped_early": run.stopped is not None,
              "seconds_per_epoch": float(np.mean(whole)) if whole else 0.0,
              "train_icons": len(train_idx), "val_icons": len(val_idx), "skipped_files": len(ds.failures),
              "parameters": n_params, "encoder_parameters": n_enc, "preset": preset,
              "checkpoint": str(out / "best.pt"), "reconstructions": len(pictures)}
    svgkit.write_atomic(out / "metrics.json", json.dumps(result, indent=1))
    log(json.dumps(result))
    return result
