"""Glyph classification: SVG-Net without agents vs ResNet-18 on rasters of the same glyphs.

The paper's section V experiment (SVG-Net 72.2 %, ResNet-18 73.0 %)::

    svgkit fonts /usr/share/fonts -o glyphs/
    svgnet classify train glyphs/ --out runs/cls-svgnet --model svgnet --max-minutes 10
    svgnet classify train glyphs/ --out runs/cls-resnet --model resnet18 --max-minutes 10
    svgnet classify eval glyphs/ --checkpoint runs/cls-svgnet/best.pt [--json]

**Inputs.** One SVG per glyph whose root carries ``data-char`` (the label) and
``data-font-family`` / ``data-font-style`` (the split key), as :mod:`svgkit.datasets.fonts` writes
them. Files go through :class:`svgnet.data.SceneDataset` with an
:class:`~svgnet.config.SvgConfig` (``fit="viewbox"``: the glyph's advance box fills the
100-unit square, so size and baseline are kept and ``o`` is smaller than ``O``). Files that
cannot be read (not SVG, no geometry) are skipped and listed; files without the attributes
or whose character is not in the class set are left out and counted.

**Classes.** ``"all"``: ``0-9 a-z A-Z`` (62, the order of the logits); ``"upper"``:
``A-Z`` (26).

**Split by font family** (:func:`split_families`). Test fonts are never seen in training:
all styles of a family (Bold, Italic, Condensed...) go to the same split. The families,
sorted by name, are shuffled with ``random.Random(seed)``; walking that order, a family
goes to **test** while test holds less than 15 % of the glyphs, then to **val** while val
holds less than 15 %, and the rest to **train** (each split gets at least one family, so at
least 3 are needed). Shares are of glyphs, not of families, because families differ in
size (one face or eight). The split is stored in the checkpoint and ``eval`` uses it, so a
test family can never be one the model trained on, whatever folder is evaluated.

**Training.** AdamW, cross-entropy, the paper's step decay (x0.9 every 2.5 epochs); the
validation accuracy every epoch; ``OUT/log.csv``, ``OUT/split.json``, ``OUT/last.pt``
after every epoch and ``OUT/best.pt`` when the validation accuracy improves.
"""

from __future__ import annotations

import json
import math
import os
import random
import string
import time
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from svgkit.errors import InputError

from . import checkpoint
from .cache import SceneDataset
from .config import PRESETS, ModelConfig, SvgConfig, TrainConfig
from .data import collate
from .device import pick_device
from .model.classifier import CLASSIFIERS, build_classifier
from .progress import Progress, append_csv
from .svgdata import KEYS as PATH_KEYS
from .train import check_epoch, seed_everything, step_decay, to_device

#: Class sets: the characters, in the order of the logits.
CLASS_SETS = {"all": string.digits + string.ascii_lowercase + string.ascii_uppercase,
              "upper": string.ascii_uppercase}
#: Share of the glyphs that the test and the validation families hold (at least).
TEST_SHARE, VAL_SHARE = 0.15, 0.15
SPLITS = ("train", "val", "test")
#: Groups of look-alike characters whose confusion matrix is reported.
GROUPS = {"o/O/0": "oO0", "l/I/1": "lI1"}
#: Letters whose lower and upper case differ mainly in size (c/C, o/O, ...).
CASE_LETTERS = "cosuvwxz"


# -- the glyphs ----------------------------------------------------------------------------

@dataclass
class Glyphs:
    """The usable glyphs of a folder: the dataset, and each item's label and font.

    index : dataset rows kept (in the class set, with a family). labels : class index of
        each kept row. families, styles : of each kept row. chars : the class set.
    failures : (file, reason) of files that could not be read. left_out : files read
        but not used, with the reason (no ``data-char``/``data-font-family``, or a
        character outside the class set), as (file, reason).
    """

    dataset: SceneDataset
    chars: str
    index: np.ndarray
    labels: np.ndarray
    families: list[str]
    styles: list[str]
    failures: list[tuple[str, str]]
    left_out: list[tuple[str, str]]

    def __len__(self) -> int:
        return len(self.index)

    def family_counts(self) -> dict[str, int]:
        return dict(Counter(self.families))

    def select(self, families) -> np.ndarray:
        """Positions (into ``index``) of the glyphs of these families."""
        keep = set(families)
        return np.array([i for i, f in enumerate(self.families) if f in keep], dtype=np.int64)

    def describe(self, positions: np.ndarray) -> dict:
        """Families, fonts (family + style) and glyphs among these positions."""
        fam = {self.families[i] for i in positions}
        fonts = {(self.families[i], self.styles[i]) for i in positions}
        return {"families": len(fam), "fonts": len(fonts), "glyphs": int(len(positions))}


def load_glyphs(glyphs, cfg: SvgConfig, chars: str, cache_dir: str | os.PathLike | None = None,
                progress=None) -> Glyphs:
    """Glyph SVGs (files and/or folders) -> :class:`Glyphs` for the class set ``chars``.

    Raises
    ------
    InputError : an input does not exist, a folder holds no SVG file, or no file is a
        usable glyph (the message gives the first reasons).
    """
    items = [glyphs] if isinstance(glyphs, (str, os.PathLike)) else list(glyphs)
    if not items:
        raise InputError("no glyph files or folders given")
    ds = SceneDataset(items, cfg, cache_dir=cache_dir, progress=progress)
    lookup = {c: i for i, c in enumerate(chars)}
    index, labels, families, styles, left_out = [], [], [], [], []
    for i in range(len(ds)):
        info = ds.info(i)
        c, fam = info.get("char"), info.get("font-family")
        if c is None or not fam:
            left_out.append((ds.index.files[i], "no data-char or data-font-family on the root"))
        elif c not in lookup:
            left_out.append((ds.index.files[i], f"character {c!r} is not in the class set"))
        else:
            index.append(i)
            labels.append(lookup[c])
            families.append(fam)
            styles.append(info.get("font-style", ""))
    g = Glyphs(ds, chars, np.array(index, dtype=np.int64), np.array(labels, dtype=np.int64), families, styles,
               list(ds.failures), left_out)
    if not len(g):
        reasons = [r for _, r in (g.failures + g.left_out)[:3]]
        raise InputError(f"{', '.join(map(str, items))}: no usable glyphs ({len(ds.failures)} unreadable, "
                         f"{len(left_out)} without a label in the class set)"
                         + (": " + "; ".join(reasons) if reasons else ""))
    return g


def split_families(counts: dict[str, int], seed: int = 0, test_share: float = TEST_SHARE,
                   val_share: float = VAL_SHARE) -> dict[str, list[str]]:
    """Families -> ``{"train": [...], "val": [...], "test": [...]}`` (each sorted).

    ``counts``: glyphs per family. The rule is the module docstring's: shuffle the sorted
    names with ``seed``; test takes families while it holds less than ``test_share`` of
    the glyphs, then val while it holds less than ``val_share``, train the rest; each
    split keeps at least one family.

    >>> s = split_families({"A": 10, "B": 10, "C": 10}, seed=0)
    >>> sorted(len(v) for v in s.values())
    [1, 1, 1]
    >>> split_families({"A": 10, "B": 10})
    Traceback (most recent call last):
    ...
    svgkit.errors.InputError: 2 font families (A, B): a split by family needs at least 3 (train, val, test)
    """
    names = sorted(counts)
    if len(names) < 3:
        raise InputError(f"{len(names)} font families ({', '.join(names)}): a split by family needs "
                         "at least 3 (train, val, test)")
    order = names[:]
    random.Random(seed).shuffle(order)
    total = sum(counts.values())
    out: dict[str, list[str]] = {"train": [], "val": [], "test": []}
    held = {"val": 0, "test": 0}
    for k, fam in enumerate(order):
        after = len(order) - k - 1  # families still to place after this one
        if held["test"] < test_share * total and after >= 1 + (not out["val"]):
            split = "test"  # ... leaving at least one for val (unless it has one) and one for train
        elif held["val"] < val_share * total and after >= 1:
            split = "val"
        else:
            split = "train"
        out[split].append(fam)
        if split in held:
            held[split] += counts[fam]
    return {k: sorted(v) for k, v in out.items()}


class _Items(torch.utils.data.Dataset):
    """Rows of a SceneDataset with their labels, only the keys a model reads."""

    def __init__(self, ds: SceneDataset, rows: np.ndarray, labels: np.ndarray, keys: tuple[str, ...]):
        self.ds, self.rows, self.labels, self.keys = ds, rows, labels, keys

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        item = self.ds[int(self.rows[i])]
        out = {k: item[k] for k in self.keys}
        out["label"] = torch.tensor(int(self.labels[i]))
        return out


def _loader(g: Glyphs, positions: np.ndarray, keys, batch_size: int, shuffle: bool, gen=None):
    items = _Items(g.dataset, g.index[positions], g.labels[positions], keys)
    return torch.utils.data.DataLoader(items, batch_size=batch_size, shuffle=shuffle, generator=gen,
                                       collate_fn=collate, drop_last=shuffle and len(items) > batch_size)


def _keys(kind: str) -> tuple[str, ...]:
    return ("raster",) if kind == "resnet18" else PATH_KEYS


@torch.no_grad()
def predict(model: torch.nn.Module, loader, device: torch.device) -> tuple[np.ndarray, np.ndarray, float]:
    """(true labels, predicted labels, mean cross-entropy) over a loader."""
    model.eval()
    ys, ps, total = [], [], 0.0
    for batch in loader:
        batch = to_device(batch, device)
        logits = model(batch).float()                                         # [B, C]
        total += float(torch.nn.functional.cross_entropy(logits, batch["label"], reduction="sum"))
        ys.append(batch["label"].cpu().numpy())
        ps.append(logits.argmax(-1).cpu().numpy())
    y = np.concatenate(ys) if ys else np.zeros(0, dtype=np.int64)
    p = np.concatenate(ps) if ps else np.zeros(0, dtype=np.int64)
    return y, p, total / max(len(y), 1)


# -- training ------------------------------------------------------------------------------

def train_classifier(glyphs, out: str | os.PathLike, *, model: str = "svgnet", classes: str = "all",
                     preset: str = "cpu", epochs: int = 30, batch_size: int = 64, lr: float = 1e-3,
                     max_minutes: float | None = None, seed: int = 0, raster: int = 64,
                     canonical: bool = True, resume: bool = False, device: str | None = None, cache_dir: str | os.PathLike | None = None,
                     model_overrides: dict | None = None, log=print) -> dict:
    """Train a glyph classifier on the train families; returns the run's summary.

    Parameters
    ----------
    glyphs : glyph SVG files and/or folders (see the module docstring).
    out : the run folder (log.csv, split.json, last.pt, best.pt).
    model : "svgnet" (:class:`~svgnet.model.classifier.GlyphClassifier`) or "resnet18"
        (:class:`~svgnet.model.classifier.RasterClassifier` on ``raster``-pixel images).
    classes : "all" (62) or "upper" (26). preset : ModelConfig preset of the svgnet model.
    canonical : feed the svgnet model the outlines in DeepSVG's canonical order
        (:class:`~svgnet.config.SvgConfig`); fonts disagree on where a contour starts.
    max_minutes : stop training after this long (the epoch in progress is validated and
        saved). resume : continue from ``out/last.pt`` with its stored split.

    Returns
    -------
    dict : ``best_val_accuracy``, ``epochs``, ``epoch_s`` (mean training seconds per epoch),
        ``parameters``, ``split`` (families/fonts/glyphs per split), ``failures``.

    Raises
    ------
    InputError : bad arguments, no usable glyphs, fewer than 3 families, or a resume from a
        run of other settings.
    """
    if model not in CLASSIFIERS:
        raise InputError(f"unknown model {model!r} (one of {', '.join(CLASSIFIERS)})")
    if classes not in CLASS_SETS:
        raise InputError(f"unknown class set {classes!r} (one of {', '.join(CLASS_SETS)})")
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    if epochs < 1 or batch_size < 1 or lr <= 0:
        raise InputError("epochs and batch size must be at least 1, lr positive")
    chars = CLASS_SETS[classes]
    out = Path(out)
    dc = SvgConfig(fit="viewbox", raster=raster if model == "resnet18" else 0, canonical=canonical and model == "svgnet")
    mc = replace(ModelConfig(max_commands=dc.max_commands), **PRESETS[preset], **(model_overrides or {}))
    tc = TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed, max_minutes=max_minutes)
    dev = pick_device(device)
    gen = seed_everything(seed)

    g = load_glyphs(glyphs, dc, chars, cache_dir)
    for _, reason in g.failures:
        log(f"warning: {reason} (skipped)")
    _log_left_out(g, classes, log)

    state = None
    if resume and (out / "last.pt").exists():
        state = checkpoint.load(out / "last.pt", map_location=dev)
        x = state["extra"]
        if (x.get("task") != "classify" or x.get("model") != model or x.get("classes") != classes
                or state["data_config"] != dc or (model == "svgnet" and state["model_config"] != mc)):
            raise InputError(f"{out / 'last.pt'}: a run of other settings; use another --out or no --resume")
        split = x["split"]
    else:
        split = split_families(g.family_counts(), seed)
    pos = {k: g.select(split[k]) for k in SPLITS}
    sizes = {k: g.describe(pos[k]) for k in SPLITS}
    for k in SPLITS:
        s = sizes[k]
        log(f"{k}: {s['families']} families, {s['fonts']} fonts, {s['glyphs']:,} glyphs: {', '.join(split[k])}")
    if not len(pos["train"]):
        raise InputError("no training glyphs: the stored split's train families are not in GLYPHS")

    keys = _keys(model)
    train_loader = _loader(g, pos["train"], keys, batch_size, shuffle=True, gen=gen)
    val_loader = _loader(g, pos["val"], keys, max(batch_size, 256), shuffle=False) if len(pos["val"]) else None
    net = build_classifier(model, mc, len(chars)).to(dev)
    n_params = sum(p.numel() for p in net.parameters())
    log(f"{model} classifier: {n_params:,} parameters on {dev}; {len(chars)} classes ({classes})")
    optimizer = torch.optim.AdamW(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    steps_per_epoch = max(1, len(train_loader))
    scheduler = step_decay(optimizer, tc, steps_per_epoch)
    start_epoch, best, epoch_times = 0, None, []
    if state is not None:
        net.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        start_epoch, best = state["epoch"], state["extra"].get("best")
        log(f"resumed from {out / 'last.pt'} at epoch {start_epoch}")

    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "log.csv"
    if state is None and log_path.exists():
        log_path.unlink()  # a fresh run: a fresh log
    (out / "split.json").write_text(json.dumps({"seed": seed, "classes": classes, "split": split,
                                                 "sizes": sizes}, indent=2))
    extra = {"task": "classify", "model": model, "classes": classes, "chars": chars, "split": split,
             "split_seed": seed, "split_rule": f"by font family; test >= {TEST_SHARE:.0%}, val >= "
                                               f"{VAL_SHARE:.0%} of the glyphs, seeded shuffle"}
    use_amp = dev.type == "cuda"
    deadline = time.monotonic() + max_minutes * 60 if max_minutes else None
    stopped, epoch = False, start_epoch
    for epoch in range(start_epoch, tc.epochs):
        net.train()
        bar = Progress(steps_per_epoch, f"epoch {epoch + 1}/{tc.epochs}")
        t0, seen, correct, running = time.monotonic(), 0, 0, 0.0
        for batch in train_loader:
            batch = to_device(batch, dev)
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=use_amp):
                logits = net(batch)                                           # [B, C]
            loss = torch.nn.functional.cross_entropy(logits.float(), batch["label"])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 5.0)
            optimizer.step()
            scheduler.step()
            n = len(batch["label"])
            running = 0.9 * running + 0.1 * loss.item() if seen else loss.item()
            seen += n
            correct += int((logits.argmax(-1) == batch["label"]).sum())
            bar.update(1, loss=running)
            if deadline is not None and time.monotonic() > deadline:
                stopped = True
                break
        bar.close()
        elapsed = time.monotonic() - t0
        epoch_times.append(elapsed)
        t1 = time.monotonic()
        y, p, val_loss = predict(net, val_loader, dev) if val_loader is not None else (None, None, float("nan"))
        val_acc = float((y == p).mean()) if y is not None and len(y) else float("nan")
        row = {"epoch": epoch + 1, "train_loss": running, "train_accuracy": correct / max(seen, 1),
               "val_loss": val_loss, "val_accuracy": val_acc, "lr": scheduler.get_last_lr()[0],
               "epoch_s": elapsed, "val_s": time.monotonic() - t1, "samples_per_s": seen / max(elapsed, 1e-9)}
        append_csv(log_path, row)
        log(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
        check_epoch(net, running, out, epoch)
        score = val_acc if not math.isnan(val_acc) else row["train_accuracy"]
        improved = best is None or score > best
        if improved:
            best = score
        common = dict(model=net, model_config=mc, data_config=dc, train_config=tc, optimizer=optimizer,
                      scheduler=scheduler, epoch=epoch + 1, metrics={"val_accuracy": val_acc, "val_loss": val_loss},
                      model_kind=f"{model}-classifier", extra={**extra, "best": best})
        checkpoint.save(out / "last.pt", **common)
        if improved:
            checkpoint.save(out / "best.pt", **common)
        if stopped:
            log(f"stopped after {max_minutes} minutes (--max-minutes)")
            break
    return {"model": model, "classes": classes, "best_val_accuracy": best, "epochs": epoch + 1,
            "epoch_s": float(np.mean(epoch_times)) if epoch_times else None, "parameters": n_params,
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


def evaluate_classifier(glyphs, checkpoint_path: str | os.PathLike, split: str = "test", *,
                        device: str | None = None, batch_size: int = 256,
                        cache_dir: str | os.PathLike | None = None, log=print) -> dict:
    """Accuracy of a classifier checkpoint on the glyphs of its stored ``split``'s families.

    Returns
    -------
    dict : ``accuracy`` (0..1), ``n`` (glyphs), ``per_class`` ({char: {"accuracy", "n",
        "top_confusion"}}), ``confusions`` (see :func:`confusions`), ``model``, ``classes``,
        ``split``, ``families``/``fonts`` (counts) and ``family_names``, ``failures``.

    Raises
    ------
    InputError : not a classifier checkpoint, an unknown split, or GLYPHS holds none of the
        split's families (the message names them).
    """
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r} (one of {', '.join(SPLITS)})")
    dev = pick_device(device)
    net, state = load_classifier(checkpoint_path, dev)
    x = state["extra"]
    chars = x["chars"]
    g = load_glyphs(glyphs, state["data_config"], chars, cache_dir)
    for _, reason in g.failures:
        log(f"warning: {reason} (skipped)")
    stored = set(x["split"][split])
    present = set(g.families)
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
    pos = g.select(stored)
    y, p, loss = predict(net, _loader(g, pos, _keys(x["model"]), batch_size, shuffle=False), dev)
    per_class = {}
    for c_idx, c in enumerate(chars):
        m = y == c_idx
        if m.any():
            wrong = Counter(p[m & (p != c_idx)].tolist()).most_common(1)
            per_class[c] = {"accuracy": float((p[m] == c_idx).mean()), "n": int(m.sum()),
                            "top_confusion": chars[wrong[0][0]] if wrong else None}
    size = g.describe(pos)
    return {"model": x["model"], "checkpoint": str(checkpoint_path), "epoch": state["epoch"],
            "classes": x["classes"], "n_classes": len(chars), "split": split,
            "accuracy": float((y == p).mean()), "n": int(len(y)), "loss": loss,
            "families": size["families"], "fonts": size["fonts"], "family_names": sorted(stored & present),
            "per_class": per_class, "confusions": confusions(y, p, chars), "failures": len(g.failures)}


def confusions(y: np.ndarray, p: np.ndarray, chars: str) -> dict:
    """The look-alike figures of true labels ``y`` and predictions ``p`` (indices into ``chars``).

    ``GROUPS`` (``"o/O/0"``, ``"l/I/1"``), where all their characters are classes:
    ``{"labels", "matrix"}`` with ``matrix[i][j]`` = glyphs of ``labels[i]`` predicted as
    ``labels[j]`` and a last column ``other`` (predicted as any other class).
    ``"case pairs"``: over the glyphs of the letters ``CASE_LETTERS`` in either case that
    were predicted as that letter in either case, ``accuracy`` = share with the right case
    (``n`` of them); ``case_only_errors`` = errors over all letters that only got the case
    wrong (``a`` for ``A``), and their share of all errors.

    >>> chars = "oO0"
    >>> confusions(np.array([0, 0, 1, 2]), np.array([0, 1, 1, 0]), chars)["o/O/0"]["matrix"]
    [[1, 1, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]]
    """
    out: dict = {}
    idx = {c: i for i, c in enumerate(chars)}
    for name, group in GROUPS.items():
        if not all(c in idx for c in group):
            continue
        m = []
        for a in group:
            ya = y == idx[a]
            row = [int((ya & (p == idx[b])).sum()) for b in group]
            m.append(row + [int(ya.sum()) - sum(row)])
        out[name] = {"labels": list(group) + ["other"], "matrix": m}
    letters = [c for c in CASE_LETTERS if c in idx and c.upper() in idx]
    if letters:
        n = right = 0
        for c in letters:
            for t, o in ((c, c.upper()), (c.upper(), c)):
                yt = y == idx[t]
                right += int((yt & (p == idx[t])).sum())
                n += int((yt & ((p == idx[t]) | (p == idx[o]))).sum())
        cy = np.array([chars[i] for i in y]) if len(y) else np.zeros(0, dtype="<U1")
        cp = np.array([chars[i] for i in p]) if len(p) else np.zeros(0, dtype="<U1")
        case_only = (cy != cp) & (np.char.lower(cy) == np.char.lower(cp))
        errors = int((y != p).sum())
        out["case pairs"] = {"letters": "".join(letters), "accuracy": right / n if n else None, "n": n,
                             "case_only_errors": int(case_only.sum()),
                             "case_only_share_of_errors": int(case_only.sum()) / errors if errors else 0.0}
    return out


def markdown(r: dict, worst: int = 10) -> str:
    """An evaluation result as Markdown: accuracy, the look-alike confusions, the worst classes."""
    lines = ["| model | classes | split | families | fonts | glyphs | accuracy |",
             "|---|---:|---|---:|---:|---:|---:|",
             f"| {r['model']} | {r['n_classes']} | {r['split']} | {r['families']} | {r['fonts']} | {r['n']:,} "
             f"| {r['accuracy']:.1%} |", ""]
    for name in GROUPS:
        if name not in r["confusions"]:
            continue
        c = r["confusions"][name]
        lines += [f"**{name}** (rows: true, columns: predicted)", "",
                  "| | " + " | ".join(c["labels"]) + " |", "|---|" + "---:|" * len(c["labels"])]
        lines += [f"| {a} | " + " | ".join(str(v) for v in row) + " |" for a, row in zip(c["labels"], c["matrix"])]
        lines.append("")
    cp = r["confusions"].get("case pairs")
    if cp:
        acc = "n/a" if cp["accuracy"] is None else f"{cp['accuracy']:.1%}"
        lines += [f"**case pairs** ({cp['letters']}): right case {acc} of {cp['n']} glyphs read as the right "
                  f"letter; {cp['case_only_errors']} case-only errors over all letters "
                  f"({cp['case_only_share_of_errors']:.0%} of all errors)", ""]
    rows = sorted(r["per_class"].items(), key=lambda kv: (kv[1]["accuracy"], kv[0]))[:worst]
    lines += [f"**worst {len(rows)} classes**", "", "| class | accuracy | n | most often read as |",
              "|---|---:|---:|---|"]
    lines += [f"| {c} | {v['accuracy']:.1%} | {v['n']} | {v['top_confusion'] or ''} |" for c, v in rows]
    return "\n".join(lines)
