"""Glyph classification: SVG-Net without agents vs ResNet-18 on rasters of the same glyphs.

The paper's section V experiment (SVG-Net 72.2 %, ResNet-18 73.0 %)::

    svgkit fonts /usr/share/fonts -o glyphs/
    svgnet classify train glyphs/ --out runs/cls-svgnet --model svgnet --max-minutes 10
    svgnet classify train glyphs/ --out runs/cls-resnet --model resnet18 --max-minutes 10
    svgnet classify eval other-glyphs/ --checkpoint runs/cls-svgnet/best.pt [--json]   # unseen families
    svgnet classify eval glyphs/ --checkpoint runs/cls-svgnet/best.pt --split test    # the stored split

The glyphs, the class sets, the split, the frames and the augmentation are in
:mod:`svgnet.glyphs.data`, the outlines redrawn in evenly spaced cubics in
:mod:`svgnet.glyphs.resample`, the confusion figures and the Markdown report in
:mod:`svgnet.glyphs.report`.

**Training** (:mod:`svgnet.engine.loop`): AdamW, cross-entropy, a step decay (x0.9 every
``lr_decay_every`` epochs: 10 by default; the paper's 2.5 suits far larger epochs than the
38 steps of 2,480 glyphs); the validation accuracy every epoch; ``OUT/log.csv``,
``OUT/split.json``, ``OUT/last.pt`` after every epoch and ``OUT/best.pt`` when the
validation accuracy improves.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path

import numpy as np
import torch

import svgkit
from svgkit import InputError

from ..config import ARG_EMBEDDINGS, PRESETS, SvgConfig, TrainConfig, sized
from ..drawings import cut_warning
from ..engine import checkpoint
from ..engine.device import pick_device
from ..engine.loop import Task, fit, seed_everything, to_device
from ..model.classifier import CLASSIFIERS, build_classifier
from .data import (CLASS_SETS, FRAMES, SPLIT_BY, SPLITS, TEST_SHARE, VAL_SHARE, AffineJitter, Glyphs,
                   family_root, load_glyphs, loader, model_keys, split_families, split_from, view_loaders, views)
from .report import by_group, confusions
from .resample import MAX_WEIGHT, SMOOTH, STARTS, Resampling, default_jitter


def _forward(model: torch.nn.Module, loader, device: torch.device):
    """(labels [B], logits [B, C] float) of each batch of a loader, the model in eval mode."""
    model.eval()
    for batch in loader:
        batch = to_device(batch, device)
        yield batch["label"], model(batch).float()


@torch.no_grad()
def predict(model: torch.nn.Module, loader, device: torch.device) -> tuple[np.ndarray, np.ndarray, float]:
    """(true labels, predicted labels, mean cross-entropy) over a loader."""
    ys, ps, total = [], [], 0.0
    for label, logits in _forward(model, loader, device):                    # [B], [B, C]
        total += float(torch.nn.functional.cross_entropy(logits, label, reduction="sum"))
        ys.append(label.cpu().numpy())
        ps.append(logits.argmax(-1).cpu().numpy())
    y = np.concatenate(ys) if ys else np.zeros(0, dtype=np.int64)
    p = np.concatenate(ps) if ps else np.zeros(0, dtype=np.int64)
    return y, p, total / max(len(y), 1)


@torch.no_grad()
def view_probabilities(model: torch.nn.Module, loaders: list, device: torch.device
                       ) -> tuple[np.ndarray, np.ndarray, float]:
    """(true labels, predicted labels, mean cross-entropy) from the class probabilities averaged
    over test-time views; ``loaders`` (:func:`~svgnet.glyphs.data.view_loaders`): one per view,
    of the same (at least one) glyphs in the same order."""
    total = 0.0
    for view_loader in loaders:
        out = [(label.cpu(), logits.softmax(-1).cpu())
               for label, logits in _forward(model, view_loader, device)]
        y = torch.cat([label for label, _ in out])                            # [n], the same in every view
        total = total + torch.cat([probs for _, probs in out])                # [n, C]
    mean = total / len(loaders)
    loss = float(-mean.gather(1, y[:, None]).clamp_min(1e-12).log().mean())
    return y.numpy(), mean.argmax(-1).numpy(), loss


def _families(names: list[str], shown: int = 8) -> tuple[str, str]:
    """("N families", "A, B, ...") for a note naming them ("1 family" for one)."""
    n = len(names)
    return f"{n} famil{'y' if n == 1 else 'ies'}", ", ".join(names[:shown]) + ("..." if n > shown else "")


def _given_split(path: str | os.PathLike, counts: dict[str, int], by: str, log) -> dict[str, list[str]]:
    """``--split-file``: the split it holds, over these families (:func:`split_from`)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        fixed = data.get("split", data) if isinstance(data, dict) else None
        if not isinstance(fixed, dict) or not all(
                isinstance(fixed.get(k), list) and all(isinstance(f, str) for f in fixed[k]) for k in SPLITS):
            raise ValueError("not a split: a JSON object of train, val and test family lists "
                             "(or a run's split.json) was expected")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise InputError(f"{path}: {getattr(e, 'strerror', None) or e}") from None
    try:
        split, left = split_from(fixed, counts, by=by)
    except InputError as e:
        raise InputError(f"{path}: {e}") from None
    new = sorted(set(split["train"]) - set(fixed["train"]))
    if new:
        count, names = _families(new)
        log(f"note: {count} that {path} does not list train: {names}")
    if left:
        count, names = _families(left)
        log(f"note: {count} left out, near relatives of {path}'s val or test families: {names}")
    return split


def train_classifier(glyphs, out: str | os.PathLike, *, model: str = "svgnet", classes: str = "all",
                     preset: str = "cpu", epochs: int | None = None, batch_size: int = 64, lr: float = 1e-3,
                     max_minutes: float | None = None, seed: int = 0, raster: int = 64,
                     canonical: bool = True, augment: bool = True, patience: int = 100, lr_decay_every: float = 10.0,
                     init_encoder: str | os.PathLike | None = None, max_paths: int = 32, resample: int | None = 32,
                     resample_start: str | None = None, resample_smooth: float | None = None,
                     resample_smooth_jitter: float | None = None, resample_weight_jitter: float | None = None,
                     arg_embedding: str | None = None, dropout: float | None = None,
                     frame: str | None = None, split_by: str = "root", split_file: str | os.PathLike | None = None,
                     resume: bool = False, overwrite: bool = False, schedule: str = "auto", ema: float = 0.999, warmup: int = 0,
                     device: str | None = None,
                     cache_dir: str | os.PathLike | None = None, model_overrides: dict | None = None,
                     workers: int | None = None, log=print) -> dict:
    """Train a glyph classifier on the train families; returns the run's summary.

    Parameters
    ----------
    glyphs : glyph SVG files and/or folders (see :mod:`svgnet.glyphs.data`).
    out : the run folder (log.csv, split.json, last.pt, best.pt).
    model : "svgnet" (:class:`~svgnet.model.classifier.GlyphClassifier`) or "resnet18"
        (:class:`~svgnet.model.classifier.RasterClassifier` on ``raster``-pixel images).
    classes : "all" (62) or "upper" (26). preset : ModelConfig preset of the svgnet model.
    canonical : feed the svgnet model the outlines in DeepSVG's canonical order
        (:class:`~svgnet.config.SvgConfig`); fonts disagree on where a contour starts.
    augment : draw each training glyph through a random slant/aspect/scale/rotation
        (:class:`~svgnet.glyphs.data.AffineJitter`; outline and raster alike).
    patience : with ``max_minutes`` and no ``epochs``, stop after this many epochs without a
        better validation accuracy or, at equal accuracy, a lower validation loss (``best.pt``
        is picked the same way).
    lr_decay_every : lr x 0.9 every this many epochs (the paper: 2.5 epochs of a far larger
        data set; 2,480 glyphs make an epoch of 38 steps).
    max_paths : rows of each glyph's outline kept in the cache (``SvgConfig.max_paths``; a
        contour longer than 16 commands takes several). A glyph with more has its last contours
        left out of the outline (a warning counts them; the raster has them all). Stored in the
        checkpoint; ``eval`` does the same.
    resample : the svgnet model reads the outlines redrawn as polygons of this many evenly
        spaced points (:mod:`svgnet.glyphs.resample`: the font's own segments removed); None
        or 0: the outlines' own commands. Stored in the checkpoint; ``eval`` does the same.
    resample_start : where each resampled closed contour starts
        (:data:`svgnet.glyphs.resample.STARTS`): "top-left" (of the outline) or "first" (the
        canonical order's first vertex, the rule before). None: "top-left", a resumed run its own.
    resample_smooth : the low-pass of each resampled closed contour, a Gaussian's standard
        deviation in box units (:func:`svgnet.glyphs.resample.smooth_contour`; 0: none). None:
        ``SMOOTH`` (5), a resumed run its own (0 for runs before the option).
    resample_smooth_jitter : with ``augment``, each training read of a glyph smoothed at one of
        five levels spread by this fraction around ``resample_smooth``
        (:class:`~svgnet.glyphs.resample.Resampled`; 0: none); evaluation always uses
        ``resample_smooth``. None: 0.4 with fewer than ``JITTER_FAMILIES`` (100) training
        families, else 0 (:func:`~svgnet.glyphs.resample.default_jitter`); a resumed run its own
        (0 before the option).
    resample_weight_jitter : with ``augment``, each training read of a glyph also with its
        closed contours offset along their normals by one of five amounts in
        ``[-W, W]`` box units (strokes up to ``2 W`` bolder or lighter;
        :func:`~svgnet.glyphs.resample.offset_contour`); evaluation never. None: 0, a resumed
        run its own (0 before the option).
    arg_embedding : the svgnet model's ``ModelConfig.arg_embedding`` (``ARG_EMBEDDINGS``); None:
        "linear", a resumed run its own.
    dropout : the svgnet model's ``ModelConfig.dropout``, in every transformer and residual
        layer (0: none). None: 0, a resumed run its own.
    frame : "em" or "viewbox", the frame both models read the glyph in
        (:mod:`svgnet.glyphs.data`: the outline coordinates, and the raster warped alike);
        stored in the checkpoint, ``eval`` does the same. None: "em", a resumed run its own
        (runs before this default were "viewbox").
    split_by : "root": a family's near relatives (names with the same
        :func:`~svgnet.glyphs.data.family_root`) go to its split; "family": the names alone.
        Stored in the checkpoint; ``eval`` of unseen families leaves out the trained roots too.
    split_file : a split to train by instead of drawing one: a run's ``split.json`` or a JSON
        object ``{"train": [...], "val": [...], "test": [...]}`` of family names
        (:func:`~svgnet.glyphs.data.split_from`: families it does not list train, their near
        relatives of its val and test families left out). A resumed run keeps its own.
    init_encoder : a checkpoint (``svgnet pretrain``, ``svgnet train``, another classifier)
        whose scene encoder (``path_encoder.*``) the svgnet model starts from; same preset.
    epochs : None: 30, or with ``max_minutes`` until the budget runs out or the validation
        accuracy and loss stop improving (:class:`~svgnet.config.TrainConfig`).
    max_minutes : stop training after this long (the epoch in progress is validated and
        saved). resume : continue from ``out/last.pt`` with its stored split. overwrite : start
        afresh in a folder that holds a run (else refused). schedule, ema : the lr schedule and
        the weight average (:class:`~svgnet.config.TrainConfig`; "step" decays as ``lr_decay_every``).
        warmup : steps of linear lr warmup (``TrainConfig.warmup``; 0: none).
    workers : processes that build the tensor cache and resample the outlines it does not keep
        yet (:mod:`svgnet.glyphs.stored`) before the first epoch; None: every core. Training
        itself runs in this process.

    Returns
    -------
    dict : ``best_val_accuracy``, ``epochs``, ``epoch_s`` (mean training seconds per epoch),
        ``parameters``, ``split`` (families/fonts/glyphs per split), ``failures``.

    Raises
    ------
    InputError : bad arguments, no usable glyphs, fewer than 3 families, a resume from a run of
        other settings, or ``out`` holds a run and neither ``resume`` nor ``overwrite`` is set.
    """
    if model not in CLASSIFIERS:
        raise InputError(f"unknown model {model!r} (one of {', '.join(CLASSIFIERS)})")
    if classes not in CLASS_SETS:
        raise InputError(f"unknown class set {classes!r} (one of {', '.join(CLASS_SETS)})")
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    resample = (resample or None) if model == "svgnet" else None
    if resample_start is not None and resample_start not in STARTS:
        raise InputError(f"unknown resample start {resample_start!r} (one of {', '.join(STARTS)})")
    if arg_embedding is not None and arg_embedding not in ARG_EMBEDDINGS:
        raise InputError(f"unknown argument embedding {arg_embedding!r} (one of {', '.join(ARG_EMBEDDINGS)})")
    if dropout is not None and not 0 <= dropout < 1:
        raise InputError(f"dropout {dropout}: a probability in [0, 1)")
    if dropout and model != "svgnet":
        raise InputError(f"dropout: the {model} model has none to set")
    if frame is not None and frame not in FRAMES:
        raise InputError(f"unknown frame {frame!r} (one of {', '.join(FRAMES)})")
    if split_by not in SPLIT_BY:
        raise InputError(f"unknown split rule {split_by!r} (one of {', '.join(SPLIT_BY)})")
    if resample_smooth is not None and not 0 <= resample_smooth <= 20:
        raise InputError(f"resample smoothing {resample_smooth}: between 0 and 20 box units")
    if resample_smooth_jitter is not None and not 0 <= resample_smooth_jitter < 1:
        raise InputError(f"resample smoothing jitter {resample_smooth_jitter}: a fraction in [0, 1)")
    if resample_weight_jitter is not None and not 0 <= resample_weight_jitter <= MAX_WEIGHT:
        raise InputError(f"resample weight jitter {resample_weight_jitter}: between 0 and {MAX_WEIGHT} box units")
    if resample is not None and not 8 <= resample <= 256:
        raise InputError(f"resample {resample}: between 8 and 256 points, or 0 (off)")
    if not 1 <= max_paths <= 256:
        raise InputError(f"max paths {max_paths}: between 1 and 256 rows")
    if (epochs is not None and epochs < 1) or batch_size < 1 or patience < 1 or lr <= 0 or lr_decay_every <= 0:
        raise InputError("epochs, batch size and patience must be at least 1, lr and lr decay period positive")
    chars = CLASS_SETS[classes]
    out = Path(out)
    checkpoint.claim_run_folder(out, resume=resume, overwrite=overwrite)
    dc = SvgConfig(max_paths=max_paths, fit="viewbox", raster=raster if model == "resnet18" else 0,
                   canonical=canonical and model == "svgnet")
    tc = TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed, max_minutes=max_minutes,
                     patience=patience, lr_decay_every=lr_decay_every, schedule=schedule, ema=ema,
                     warmup=warmup)
    jitter = AffineJitter() if augment else None
    dev = pick_device(device)
    gen = seed_everything(seed)

    workers = workers or os.cpu_count() or 1
    g = load_glyphs(glyphs, dc, chars, cache_dir, workers=workers)
    for _, reason in g.failures:
        log(f"warning: {reason} (skipped)")
    _log_left_out(g, classes, log)
    if model == "svgnet":  # the raster is drawn from the whole outline
        cut = cut_warning(g.cut(resample is not None), len(g), "glyphs", max_paths,
                          f"--max-paths {2 * max_paths} keeps more")
        if cut is not None:
            log(cut)

    def fits(state: dict) -> str | None:
        x = state["extra"]
        same = (x.get("task") == "classify" and x.get("model") == model and x.get("classes") == classes
                and x.get("augment") == (jitter.describe() if jitter else None)
                and Resampling.stored(x) == rule and x.get("frame", "viewbox") == frame
                and x.get("resample_smooth_jitter", 0.0) == smooth_jitter
                and x.get("resample_weight_jitter", 0.0) == weight_jitter
                and state["data_config"] == dc and (model != "svgnet" or state["model_config"] == mc))
        return None if same else "a run of other settings"

    last = out / "last.pt"
    state = checkpoint.load(last, map_location=dev) if resume and last.exists() else None

    def default(given, key: str, new, before):
        """A setting as given; else a resumed run's own (``before``: what runs stored without
        it used); else today's default ``new``."""
        if given is not None:
            return given
        return state["extra"].get(key, before) if state is not None else new

    frame = default(frame, "frame", "em", "viewbox")
    rule = None
    if resample is not None:
        rule = Resampling(resample, default(resample_start, "resample_start", "top-left", "first"),
                          float(default(resample_smooth, "resample_smooth", SMOOTH, 0.0)))
    # None until the split is known: a new run's default depends on its training families.
    smooth_jitter = (default(resample_smooth_jitter, "resample_smooth_jitter", None, 0.0)
                     if rule is not None and jitter is not None else 0.0)
    weight_jitter = float(default(resample_weight_jitter, "resample_weight_jitter", 0.0, 0.0)
                          if rule is not None and jitter is not None else 0.0)
    if arg_embedding is None:
        arg_embedding = state["model_config"].arg_embedding if state is not None and model == "svgnet" else "linear"
    if dropout is None:
        dropout = state["model_config"].dropout if state is not None and model == "svgnet" else 0.0
    mc = sized(preset, max_commands=dc.max_commands,
               **{"arg_embedding": arg_embedding, "dropout": float(dropout), **(model_overrides or {})})
    if state is not None:  # the stored split decides the training data
        why = fits(state)
        if why is not None:
            raise InputError(f"{last}: {why}; use another --out or no --resume")
        split = state["extra"]["split"]
        split_by = state["extra"].get("split_by", "family")
    else:
        split = (split_families(g.family_counts(), seed, by=split_by) if split_file is None
                 else _given_split(split_file, g.family_counts(), split_by, log))
    pos = {k: g.select(split[k], synthetic=k == "train") for k in SPLITS}
    sizes = {k: g.describe(pos[k]) for k in SPLITS}
    for k in SPLITS:
        s = sizes[k]
        fake = f" ({s['synthetic_fonts']} of them synthetic)" if s["synthetic_fonts"] else ""
        log(f"{k}: {s['families']} families, {s['fonts']} fonts{fake}, {s['glyphs']:,} glyphs: {', '.join(split[k])}")
    fake = g.synthetic_count(set(split["val"]) | set(split["test"]))
    if fake:
        log(f"note: {fake:,} glyphs of synthetic faces in the val and test families left out: "
            "they are validated and tested on real fonts only")
    if not len(pos["train"]):
        raise InputError("no training glyphs: the stored split's train families are not in GLYPHS")
    if smooth_jitter is None:
        smooth_jitter = default_jitter(sizes["train"]["families"])
        if not smooth_jitter:
            log(f"note: no smoothing jitter: {sizes['train']['families']} training families vary the detail of "
                f"their strokes themselves; --resample-smooth-jitter sets one")
    smooth_jitter = float(smooth_jitter)

    keys = model_keys(model)
    train_loader = loader(g, pos["train"], keys, batch_size, shuffle=True, gen=gen, augment=jitter,
                          resample=rule, remember=True, frame=frame, smooth_jitter=smooth_jitter,
                          weight_jitter=weight_jitter, log=log, workers=workers)
    val_loader = (loader(g, pos["val"], keys, max(batch_size, 256), shuffle=False, resample=rule, remember=True,
                         frame=frame, log=log, workers=workers) if len(pos["val"]) else None)
    net = build_classifier(model, mc, len(chars))
    if init_encoder is not None:
        if model != "svgnet":
            raise InputError(f"--init-encoder: the {model} model has no scene encoder")
        if not resume or not last.exists():  # a resumed run has its own weights
            checkpoint.load_scene_encoder(net, str(init_encoder), freeze=False)
            log(f"scene encoder initialized from {init_encoder}")
    elif model == "svgnet" and preset == "paper" and not warmup and state is None:
        log("note: from a random start the paper preset stays near chance without a warmup: "
            "--warmup 500 trains it (README, \"The paper preset trains now\")")
    net = net.to(dev)
    n_params = sum(p.numel() for p in net.parameters())
    log(f"{model} classifier: {n_params:,} parameters on {dev}; {len(chars)} classes ({classes})")
    out.mkdir(parents=True, exist_ok=True)
    svgkit.write_atomic(out / "split.json", json.dumps({"seed": seed, "classes": classes, "split": split,
                                                        "sizes": sizes}, indent=2))
    split_rule = (f"by font family{' and name root' if split_by == 'root' else ''}; test >= "
                  f"{TEST_SHARE:.0%}, val >= {VAL_SHARE:.0%} of the glyphs, seeded shuffle")
    if state is not None:  # the rule of the split it keeps
        split_rule = state["extra"].get("split_rule", split_rule)
    elif split_file is not None:
        split_rule = (f"given by {split_file} (the families it does not list train, their near relatives "
                      "of its val and test families left out)")
    extra = {"task": "classify", "model": model, "classes": classes, "chars": chars, "split": split,
             "augment": jitter.describe() if jitter else None, "resample": resample, "frame": frame,
             "resample_start": rule.start if rule else None, "resample_smooth": rule.smooth if rule else None,
             "resample_smooth_jitter": smooth_jitter, "resample_weight_jitter": weight_jitter,
             "init_encoder": str(init_encoder) if init_encoder is not None else None,
             "split_seed": seed, "split_by": split_by, "split_rule": split_rule}

    def step(m: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict]:
        logits = m(batch).float()                                             # [B, C]
        loss = torch.nn.functional.cross_entropy(logits, batch["label"])
        return loss, {"accuracy": (logits.argmax(-1) == batch["label"]).float().mean().detach()}

    def validate(m: torch.nn.Module) -> dict:
        y, p, val_loss = predict(m, val_loader, dev)
        return {"loss": val_loss, "accuracy": float((y == p).mean()) if len(y) else None}

    task = Task(model=net, batches=train_loader, step=step, validate=validate if val_loader is not None else None,
                score="accuracy", higher_is_better=True, tiebreak="loss", fits=fits, default_epochs=30,
                saved=dict(model_config=mc, data_config=dc, model_kind=f"{model}-classifier", extra=extra))
    run = fit(task, out, tc, resume=resume, overwrite=overwrite, log=log)
    return {"model": model, "classes": classes, "augment": augment, "resample": resample, "frame": frame,
            "best_val_accuracy": run.best,
            "best_epoch": run.best_epoch, "stopped": run.stopped, "epochs": run.epochs,
            "epoch_s": float(np.mean(run.epoch_seconds)) if run.epoch_seconds else None, "parameters": n_params,
            "device": str(dev), "split": sizes, "failures": len(g.failures), "left_out": len(g.left_out),
            "out": str(out)}


def _log_left_out(g: Glyphs, classes: str, log) -> None:
    """One line for characters outside the class set (expected), warnings for unlabelled files."""
    outside = [f for f, r in g.left_out if "not in the class set" in r]
    unlabelled = [(f, r) for f, r in g.left_out if "not in the class set" not in r]
    if outside:
        log(f"{len(outside):,} glyphs of characters outside the class set {classes!r} left out")
    for f, r in unlabelled[:10]:
        log(f"warning: {f}: {r} (left out)")
    if len(unlabelled) > 10:
        log(f"warning: {len(unlabelled) - 10:,} more files without labels left out")


# -- evaluation ----------------------------------------------------------------------------

def load_classifier(path: str | os.PathLike, device: str | torch.device = "cpu"):
    """A classifier checkpoint -> (model in eval mode, state). Raises InputError naming the file."""
    def build(state: dict) -> torch.nn.Module:
        x = state["extra"]
        if x.get("task") != "classify":
            raise InputError(f"{path}: not a classifier checkpoint (made by svgnet classify train)")
        return build_classifier(x["model"], state["model_config"], len(x["chars"]))

    return checkpoint.load_model(path, device, build)


def evaluate_classifier(glyphs, checkpoint_path: str | os.PathLike, split: str | None = None, *,
                        n_views: int = 1, groups: dict[str, str] | None = None, device: str | None = None,
                        batch_size: int = 256, cache_dir: str | os.PathLike | None = None, workers: int | None = None,
                        log=print) -> dict:
    """Accuracy of a classifier checkpoint on any glyph folder, or on one of its stored splits.

    Parameters
    ----------
    split : None (the default): every family in ``glyphs`` that the checkpoint did not train
        on (fonts it never saw; a warning names the trained families skipped, a note the
        ones that are its validation families, which picked ``best.pt``). "test", "val" or
        "train": the families of that split stored in the checkpoint.
    n_views : 1 (the default): each glyph as it is. 2..7: its class probabilities averaged
        over that many test-time views (:func:`~svgnet.glyphs.data.views`: slanted, widened,
        narrowed; the outline moved exactly, the raster warped once with its frame).
    groups : family -> group (:func:`~svgnet.glyphs.report.read_groups`): adds ``per_group``
        (:func:`~svgnet.glyphs.report.by_group`).
    workers : processes that build the tensor cache and resample the outlines not kept yet;
        None: every core.

    Returns
    -------
    dict : ``accuracy`` (0..1), ``n`` (glyphs), ``per_class`` ({char: {"accuracy", "n",
        "top_confusion"}}), ``per_family`` ({family: {"accuracy", "n"}}), ``confusions`` (see
        :func:`confusions`), ``model``, ``classes``, ``split`` ("unseen" when None was given), ``families``/``fonts`` (counts) and
        ``family_names``, ``skipped_trained`` (trained families in ``glyphs`` left out;
        only for "unseen"), ``failures``.

    Raises
    ------
    InputError : not a classifier checkpoint, an unknown split, GLYPHS holds only families the
        checkpoint trained on (split None), or none of the split's families (the messages
        name them).
    """
    if split is not None and split not in SPLITS:
        raise InputError(f"unknown split {split!r} (one of {', '.join(SPLITS)})")
    try:
        chosen_views = views(n_views)  # before any work: the bound is views'
    except ValueError as e:
        raise InputError(str(e)) from None
    dev = pick_device(device)
    net, state = load_classifier(checkpoint_path, dev)
    x = state["extra"]
    chars = x["chars"]
    workers = workers or os.cpu_count() or 1
    g = load_glyphs(glyphs, state["data_config"], chars, cache_dir, workers=workers)
    for _, reason in g.failures:
        log(f"warning: {reason} (skipped)")
    present = set(g.families)
    trained = set(x["split"]["train"])
    if x.get("split_by", "family") == "root":  # a near relative of a trained family is not unseen
        roots = {family_root(f) for f in trained}
        trained |= {f for f in present if family_root(f) in roots}
    skipped: list[str] = []
    if split is None:
        skipped = sorted(present & trained)
        chosen = present - trained
        if not chosen:
            raise InputError(f"GLYPHS holds only families the checkpoint trained on ({', '.join(skipped)}): "
                             "nothing unseen to evaluate (--split train scores them)")
        if skipped:
            log(f"warning: {len(skipped)} families in GLYPHS were trained on (or share a name root with one), "
                f"left out: {', '.join(skipped)}")
        held = sorted(chosen & set(x["split"]["val"]))
        if held:
            log(f"note: {len(held)} of the families evaluated are the checkpoint's validation families "
                f"(they picked best.pt): {', '.join(held)}")
    else:
        stored = set(x["split"][split])
        unknown = sorted(present - {f for k in SPLITS for f in x["split"][k]})
        if unknown:
            log(f"warning: {len(unknown)} families in GLYPHS are in no split of the checkpoint, left out: "
                + ", ".join(unknown))
        if not stored & present:
            raise InputError(f"GLYPHS holds none of the checkpoint's {split} families "
                             f"({', '.join(sorted(stored))}); found {', '.join(sorted(present))}")
        missing = sorted(stored - present)
        if missing:
            log(f"warning: {split} families not in GLYPHS: {', '.join(missing)}")
        chosen = stored & present
    pos = g.select(chosen)
    fake = g.synthetic_count(chosen)
    if fake:
        log(f"note: {fake:,} glyphs of synthetic faces (svgkit fonts --decorate) left out: evaluation reads real fonts")
    if not len(pos):
        raise InputError(f"{', '.join(map(str, glyphs)) if isinstance(glyphs, (list, tuple)) else glyphs}: "
                         "the families chosen have synthetic faces only; evaluation reads real fonts")
    if x["model"] == "svgnet":  # of the glyphs evaluated, not of the whole folder
        cut = cut_warning(g.cut(Resampling.stored(x) is not None, pos), len(pos), "glyphs",
                          state["data_config"].max_paths, "a classifier trained with a larger --max-paths keeps more")
        if cut is not None:
            log(cut)

    keys, rule, frame = model_keys(x["model"]), Resampling.stored(x), x.get("frame", "viewbox")
    if n_views == 1:  # the glyphs as they are: what validation measured in training
        read = loader(g, pos, keys, batch_size, shuffle=False, resample=rule, frame=frame, log=log, workers=workers)
        y, p, loss = predict(net, read, dev)
    else:
        reads = view_loaders(g, pos, keys, batch_size, chosen_views, rule, frame, log, workers)
        y, p, loss = view_probabilities(net, reads, dev)
    per_class = {}
    for c_idx, c in enumerate(chars):
        m = y == c_idx
        if m.any():
            wrong = Counter(p[m & (p != c_idx)].tolist()).most_common(1)
            per_class[c] = {"accuracy": float((p[m] == c_idx).mean()), "n": int(m.sum()),
                            "top_confusion": chars[wrong[0][0]] if wrong else None}
    fam = np.array([g.families[i] for i in pos])
    per_family = {f: {"accuracy": float((y[fam == f] == p[fam == f]).mean()), "n": int((fam == f).sum())}
                  for f in sorted(chosen)}
    size = g.describe(pos)
    out = {"model": x["model"], "checkpoint": str(checkpoint_path), "epoch": state["epoch"],
           "classes": x["classes"], "n_classes": len(chars), "split": split or "unseen",
           "accuracy": float((y == p).mean()), "n": int(len(y)), "loss": loss, "views": n_views,
           "families": size["families"], "fonts": size["fonts"], "family_names": sorted(chosen),
           "per_class": per_class, "per_family": per_family, "confusions": confusions(y, p, chars),
           "failures": len(g.failures)}
    if groups is not None:
        out["per_group"] = by_group(per_family, groups)
    if split is None:
        out["skipped_trained"] = skipped
    return out
