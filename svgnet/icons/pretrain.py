"""Pretraining SVG-Net's scene encoder on SVG icons: reconstruction, DeepSVG style.

The paper's transfer experiment (section IV, "Leveraging other SVG data"): the scene
encoder learns to reconstruct icons (:class:`~svgnet.model.reconstruct.SVGAutoencoder`),
then SVG-Net is trained for trajectories with that encoder copied in and frozen::

    svgnet pretrain icons/ --out runs/icons --preset cpu --max-minutes 12
    svgnet train scenes/train --val scenes/val --out runs/transfer --preset cpu \\
        --init-scene-encoder runs/icons/best.pt --freeze-scene-encoder

Letters: ``B`` icons in a batch, ``P`` path rows, ``S`` commands per row, ``R`` real rows
of a batch, ``N`` sampled points.

**Data.** Any folders of SVG files, each file one icon, through :class:`SceneDataset` with an
:class:`~svgnet.config.SvgConfig` (cached; files that fail are skipped and reported):
normalized into the square ``[-box/2, box/2]^2`` (box 100 by default), SVG y-down.

**Split** (by file, seeded): the files that loaded, in the dataset's order (sorted paths),
are permuted by ``numpy.random.default_rng(seed)``; the first ``max(1, round(n *
val_fraction))`` are held out. ``RUN/split.json`` lists the held-out files. A file that
starts (or stops) failing to load changes the split: compare runs on the stored list.

**Loss** (one function, :func:`loss`, for training and validation), over the real rows only
(``path_mask``; padding rows are ignored, and only real rows are encoded at all):

- command: cross-entropy of the 5 command ids over every one of the S positions of a real
  row, the END padding after its last command included (DeepSVG's loss, which also learns
  where a row stops), mean over those positions; weight ``LOSS_WEIGHTS["command"]`` = 1;
- arguments: smooth L1 (Huber, ``beta`` = 0.02 = 1 box unit of 100, quadratic below that
  and linear above: L1's precision on small errors without its kink at 0) between the
  predicted and true argument values in units of ``COORD_SCALE_M``, only on the slots the
  true command uses (``path_arg_mask``, svgkit.tensors.SLOTS), mean over those (x, y)
  values; weight ``LOSS_WEIGHTS["args"]`` = 10 (DeepSVG weighs its argument loss 2 against
  the command loss 1, but its argument loss is a 256-way cross-entropy of order 1 while an
  L1 of a few box units here is ~0.05: 10 brings the two to the same order).

**Metrics** on the held-out icons (:func:`evaluate`), box units where the box is 100:

- ``command_accuracy``: predicted command id == true id on the real commands (END not
  counted); ``command_accuracy_with_end`` counts the END padding of real rows too;
- ``argument_error``: mean Euclidean distance (x, y) between predicted and true slot points,
  on the slots the true command uses, where the predicted command is the true one;
- ``chamfer``: per icon, points sampled on the input's and on the reconstruction's geometry
  (:func:`icon_geometry`, :func:`sample_points`: 8 per segment, Bernstein evaluation of lines
  and cubics, closing lines included), then the symmetric mean nearest distance
  (:func:`chamfer`: the mean of the two one-way means); averaged over icons. Icons whose
  reconstruction draws nothing are counted in ``empty_reconstructions`` and left out
  (``chamfer`` is null, not NaN, in metrics.json when every one is empty).

Rows are read (:func:`row_geometry`) as SVG reads path data, row by row: the commands up
to the row's first END; each segment starts at the current point (the start slots, which path
data does not have, are used only for a row that does not begin with M). A Z is a line from
the current point to its end slot: the tensors store the subpath's start there, also in a
continuation row (a path longer than S commands goes on in the next row, which starts with an
M at the current point, so that row's own M is not where its Z must close to).

**Outputs** in ``RUN/``: ``log.csv`` (one row per epoch), ``last.pt`` after every epoch,
``best.pt`` whenever the validation loss improves, ``split.json``, ``metrics.json`` (the
best checkpoint's held-out metrics), and ``reconstructions/``: for ``reconstructions``
held-out icons evenly spread over the held-out list (so over the folders given, whose files
come one folder after the other) ``NN-NAME.svg`` and ``.png`` (input left in black,
reconstruction right in red, both as outlines in their 100-box frames) and ``overview.png``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader, Subset

import svgkit
from svgkit.errors import InputError
from svgkit.render import render_png
from svgkit.tensors import CMD_C, CMD_END, CMD_L, CMD_M, CMD_Z
from svgkit.files import write_atomic

from . import checkpoint
from .cache import scene_files
from .config import PRESETS, ModelConfig, SvgConfig, TrainConfig
from .data import SceneDataset, collate
from .device import pick_device
from .model.layers import COORD_SCALE_M
from .model.reconstruct import Reconstruction, SVGAutoencoder
from .progress import Progress, append_csv
from .svgdata import KEYS as PATH_KEYS
from .train import check_epoch, seed_everything, to_device

MODEL_KIND = "svg-autoencoder"
#: Weights of the two loss terms (see the module docstring).
LOSS_WEIGHTS = {"command": 1.0, "args": 10.0}
#: Smooth L1 threshold, in units of COORD_SCALE_M: 0.02 x 50 = 1 box unit (box 100).
SMOOTH_L1_BETA = 0.02
#: Points sampled per segment for the Chamfer distance.
POINTS_PER_SEGMENT = 8


# -- batches, loss, metrics ------------------------------------------------------------------

def pack_rows(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Only the real rows of a batch, as one icon: every key [B, P, ...] -> [1, R, ...].

    Exact, because the encoder and the decoder treat every row on its own; icons use a few of
    their P rows, so this saves most of the work.
    """
    rows = batch["path_mask"]                                                 # [B, P]
    return {k: batch[k][rows].unsqueeze(0) for k in PATH_KEYS}                # [1, R, ...]


def loss(rec: Reconstruction, batch: dict[str, torch.Tensor], weights: dict[str, float] | None = None
         ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Reconstruction loss over the real rows; see the module docstring.

    rec : logits [B, P, S, 5], args [B, P, S, 4, 2] (units of COORD_SCALE_M); batch : path_cmd
    [B, P, S], path_args [B, P, S, 4, 2] (box units), path_arg_mask [B, P, S, 4], path_mask
    [B, P]. Returns (total, {"command": ..., "args": ...}, the parts detached).
    """
    w = {**LOSS_WEIGHTS, **(weights or {})}
    rows = batch["path_mask"]                                                 # [B, P]
    logits = rec.logits.float()[rows]                                         # [R, S, 5]
    ce = F.cross_entropy(logits.reshape(-1, logits.shape[-1]), batch["path_cmd"][rows].reshape(-1))
    used = batch["path_arg_mask"] & rows[..., None, None]                     # [B, P, S, 4]
    target = batch["path_args"].float() / COORD_SCALE_M                       # [B, P, S, 4, 2]
    err = F.smooth_l1_loss(rec.args.float(), target, beta=SMOOTH_L1_BETA, reduction="none")
    args = err[used].mean() if used.any() else err.sum() * 0.0                # [U, 2] -> []
    total = w["command"] * ce + w["args"] * args
    return total, {"command": ce.detach(), "args": args.detach()}


def command_counts(rec: Reconstruction, batch: dict[str, torch.Tensor], box: float = 100.0) -> dict[str, float]:
    """Sums for the command accuracy and the argument error of one batch (add them up, then
    divide: :func:`finish_counts`). Argument distances in box units where the box is 100."""
    rows = batch["path_mask"]                                                 # [B, P]
    true, pred = batch["path_cmd"], rec.commands                              # [B, P, S]
    real = batch["path_cmd_mask"] & rows.unsqueeze(-1)                        # [B, P, S]
    in_rows = rows.unsqueeze(-1).expand_as(true)                              # [B, P, S]
    right = pred == true                                                      # [B, P, S]
    slots = batch["path_arg_mask"] & (right & real).unsqueeze(-1)             # [B, P, S, 4]
    dist = ((rec.args.float() * COORD_SCALE_M - batch["path_args"].float()).norm(dim=-1)
            * (100.0 / box))                                                  # [B, P, S, 4]
    return {"right": float((right & real).sum()), "real": float(real.sum()),
            "right_end": float((right & in_rows).sum()), "positions": float(in_rows.sum()),
            "arg_err": float(dist[slots].sum()), "slots": float(slots.sum())}


def finish_counts(sums: dict[str, float]) -> dict[str, float]:
    """Summed :func:`command_counts` -> command_accuracy, command_accuracy_with_end, argument_error."""
    return {"command_accuracy": sums["right"] / max(sums["real"], 1),
            "command_accuracy_with_end": sums["right_end"] / max(sums["positions"], 1),
            "argument_error": sums["arg_err"] / max(sums["slots"], 1)}


# -- geometry: tensors -> subpaths -> points -------------------------------------------------

def row_geometry(commands, args) -> list[svgkit.Subpath]:
    """One row's commands [S] and args [S, 4, 2] (box units) -> its subpaths, read as SVG
    path data is: up to the first END, each segment from the current point. Z draws a line to
    its end slot (the subpath's start, which in a continuation row is not the row's M): a
    closed subpath when that is where the subpath began. A row not beginning with M starts
    at its first command's start slot.

    >>> import numpy as np
    >>> a = np.zeros((4, 4, 2)); a[0, 3] = (0, 0); a[1, 3] = (10, 0); a[2, 3] = (10, 10)
    >>> [(len(s), s.closed) for s in row_geometry([CMD_M, CMD_L, CMD_L, CMD_Z], a)]
    [(2, True)]
    >>> a[0, 3] = (5, 0)  # a continuation row: its M is the current point, Z goes to (0, 0)
    >>> [(len(s), s.closed, s.points[-1, 3].tolist()) for s in row_geometry([CMD_M, CMD_L, CMD_L, CMD_Z], a)]
    [(3, False, [0.0, 0.0])]
    >>> row_geometry([CMD_END, CMD_L], a)
    []
    """
    args = np.asarray(args, dtype=np.float64)
    subs: list[svgkit.Subpath] = []
    kinds: list[int] = []
    pts: list[np.ndarray] = []
    cur = start = None

    def flush(closed: bool) -> None:
        if kinds:
            subs.append(svgkit.Subpath(np.array(kinds, np.uint8), np.array(pts).reshape(-1, 4, 2), closed))
        kinds.clear()
        pts.clear()

    for c, a in zip([int(c) for c in commands], args):
        if c == CMD_END:
            break
        if c == CMD_M:
            flush(False)
            cur = start = a[3]
            continue
        if cur is None:
            cur = start = a[0]
        if c == CMD_L:
            kinds.append(svgkit.LINE)
            pts.append(np.array([cur, cur, a[3], a[3]]))
            cur = a[3]
        elif c == CMD_C:
            kinds.append(svgkit.CUBIC)
            pts.append(np.array([cur, a[1], a[2], a[3]]))
            cur = a[3]
        elif c == CMD_Z:
            if np.abs(a[3] - start).max() > 1e-6:
                kinds.append(svgkit.LINE)
                pts.append(np.array([cur, cur, a[3], a[3]]))
                flush(False)
            else:
                flush(True)
            cur = start = a[3]
    flush(False)
    return subs


def icon_geometry(commands, args, rows) -> list[svgkit.Subpath]:
    """An icon's rows: commands [P, S], args [P, S, 4, 2] (box units), rows [P] bool -> subpaths."""
    return [s for r in np.nonzero(np.asarray(rows))[0] for s in row_geometry(commands[r], args[r])]


def sample_points(subpaths: list[svgkit.Subpath], per_segment: int = POINTS_PER_SEGMENT) -> np.ndarray:
    """Points on every segment (and closing line): [N, 2], ``per_segment`` per segment at
    t = 0 .. 1 evenly (Bernstein form; a line is its cubic with controls at 1/3 and 2/3,
    so its points are evenly spaced). No subpaths -> [0, 2].

    >>> line = svgkit.Subpath(np.array([svgkit.LINE], np.uint8), np.array([[[0., 0], [0, 0], [3, 0], [3, 0]]]))
    >>> sample_points([line], per_segment=4)[:, 0].round(9).tolist()
    [0.0, 1.0, 2.0, 3.0]
    """
    segs = []
    for sp in subpaths:
        p = sp.points.astype(np.float64).copy()                               # [n, 4, 2]
        if sp.closed and np.linalg.norm(p[-1, 3] - p[0, 0]) > 1e-9:
            p = np.concatenate([p, np.array([[p[-1, 3], p[-1, 3], p[0, 0], p[0, 0]]])])
            kinds = np.concatenate([sp.kinds, [svgkit.LINE]])
        else:
            kinds = sp.kinds
        line = kinds == svgkit.LINE
        p[line, 1] = p[line, 0] + (p[line, 3] - p[line, 0]) / 3
        p[line, 2] = p[line, 0] + 2 * (p[line, 3] - p[line, 0]) / 3
        segs.append(p)
    if not segs:
        return np.zeros((0, 2))
    p = np.concatenate(segs)                                                  # [n, 4, 2]
    t = np.linspace(0.0, 1.0, per_segment)[:, None]                           # [k, 1]
    b = np.concatenate([(1 - t) ** 3, 3 * (1 - t) ** 2 * t, 3 * (1 - t) * t ** 2, t ** 3], axis=1)  # [k, 4]
    return np.einsum("kj,njd->nkd", b, p).reshape(-1, 2)                      # [n*k, 2]


def _nearest(a: np.ndarray, b: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """[N] distance from each point of a [N, 2] to its nearest point of b [M, 2]."""
    out = np.empty(len(a))
    for i in range(0, len(a), chunk):
        d = a[i:i + chunk, None, :] - b[None, :, :]                           # [c, M, 2]
        out[i:i + chunk] = np.sqrt(np.einsum("cmd,cmd->cm", d, d).min(axis=1))
    return out


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance of two point sets [N, 2], [M, 2]: the mean of (mean distance
    of a's points to their nearest in b) and (the same from b to a), in their units. NaN if
    either is empty.

    >>> a = np.array([[0.0, 0.0], [10.0, 0.0]])
    >>> chamfer(a, a), chamfer(a, a + [0.0, 1.0])
    (0.0, 1.0)
    """
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    return 0.5 * float(_nearest(a, b).mean() + _nearest(b, a).mean())


# -- evaluation and pictures -----------------------------------------------------------------

def _icon_rows(rec: Reconstruction, packed: dict, counts: list[int]):
    """Per icon of a packed batch: (true cmd, true args, predicted cmd, predicted args), numpy,
    args in box units, rows [r, ...]."""
    tc, ta = packed["path_cmd"][0].cpu().numpy(), packed["path_args"][0].cpu().numpy()
    pc, pa = rec.commands[0].cpu().numpy(), (rec.args[0].float() * COORD_SCALE_M).cpu().numpy()
    at = 0
    for n in counts:
        yield tc[at:at + n], ta[at:at + n], pc[at:at + n], pa[at:at + n]
        at += n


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
            for tc, ta, pc, pa in _icon_rows(rec, packed, counts):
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


_INPUT_STYLE = svgkit.PathStyle(fill="none", stroke="black", stroke_linejoin="round", stroke_linecap="round")
_RECON_STYLE = replace(_INPUT_STYLE, stroke="#c0392b")
_FRAME_STYLE = svgkit.PathStyle(fill="none", stroke="#bbbbbb")


def _moved(subs: list[svgkit.Subpath], dx: float, dy: float) -> list[svgkit.Subpath]:
    return [svgkit.Subpath(s.kinds, s.points + np.array([dx, dy]), s.closed) for s in subs]


def _pair_paths(inp: list[svgkit.Subpath], rec: list[svgkit.Subpath], box: float, dx: float, dy: float
                ) -> list[svgkit.Path]:
    """The input at (dx, dy) and its reconstruction one box and a margin to the right, each in a frame."""
    h, gap, w = box / 2, box * 0.1, box / 100
    frames = []
    for ox in (dx, dx + box + gap):
        c = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + [ox, dy]
        seg = np.stack([c, c, np.roll(c, -1, 0), np.roll(c, -1, 0)], axis=1)  # [4, 4, 2] lines
        frames.append(svgkit.Path([svgkit.Subpath(np.full(4, svgkit.LINE, np.uint8), seg, True)],
                                  replace(_FRAME_STYLE, stroke_width=0.5 * w)))
    return frames + [svgkit.Path(_moved(inp, dx, dy), replace(_INPUT_STYLE, stroke_width=0.8 * w)),
                     svgkit.Path(_moved(rec, dx + box + gap, dy), replace(_RECON_STYLE, stroke_width=0.8 * w))]


def _pairs_svg(pairs: list[tuple[list, list]], box: float, columns: int) -> str:
    """SVG text of input | reconstruction pairs on a grid of ``columns`` pairs per line."""
    gap = box * 0.1
    pw, ph = 2 * box + 3 * gap, box + 2 * gap                                 # one pair with margins
    paths = []
    for i, (inp, rec) in enumerate(pairs):
        r, c = divmod(i, columns)
        paths += _pair_paths(inp, rec, box, c * pw, r * ph)
    cols, lines = min(columns, len(pairs)), math.ceil(len(pairs) / columns)
    x0, y0 = -box / 2 - gap, -box / 2 - gap
    d = svgkit.Drawing(paths, (x0, y0, cols * pw, lines * ph), cols * pw * 2, lines * ph * 2)
    return d.to_svg(precision=3)


@torch.no_grad()
def write_reconstructions(model: SVGAutoencoder, dataset: SceneDataset, indices: list[int], folder: Path,
                          device: torch.device, box: float = 100.0) -> list[str]:
    """Pictures of input | reconstruction for dataset items ``indices`` (see the module
    docstring); returns the SVG files written."""
    model.eval()
    folder.mkdir(parents=True, exist_ok=True)
    written, pairs = [], []
    for k, i in enumerate(indices):
        batch = to_device(collate([dataset[i]]), device)
        packed = pack_rows(batch)
        rec = model(packed)
        tc, ta, pc, pa = next(_icon_rows(rec, packed, [int(packed["path_mask"].shape[1])]))
        every = np.ones(len(tc), dtype=bool)
        pair = (icon_geometry(tc, ta, every), icon_geometry(pc, pa, every))
        pairs.append(pair)
        name = folder / f"{k:02d}-{Path(dataset.index.files[i]).stem}"
        svg = _pairs_svg([pair], box, 1)
        write_atomic(name.with_suffix(".svg"), svg)
        write_atomic(name.with_suffix(".png"), render_png(svg, size=512, background="white"))
        written.append(str(name.with_suffix(".svg")))
    if pairs:
        write_atomic(folder / "overview.png", render_png(_pairs_svg(pairs, box, 4), size=1600, background="white"))
    return written


# -- the run -----------------------------------------------------------------------------------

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
    return replace(ModelConfig(max_commands=svg_config.max_commands), **PRESETS[preset])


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
             epochs: int = 50, batch_size: int = 32, lr: float = 1e-3, max_minutes: float | None = None,
             val_fraction: float = 0.1, seed: int = 0, reconstructions: int = 16, device: str | None = None,
             workers: int = 1, log=print) -> dict:
    """Pretrain the scene encoder on icon folders; returns the held-out metrics (see the module
    docstring for the data, split, loss, metrics and the files written under ``out``).

    Parameters
    ----------
    icons : a folder or file, or a list of them (every ``*.svg`` under a folder).
    out : the run folder. preset : "cpu" or "paper" (:data:`svgnet.config.PRESETS`): train
        SVG-Net with the same preset to transfer the encoder.
    max_minutes : stop training after this long (the epoch in progress ends there).
    val_fraction : share of the files held out (0 < f < 1). reconstructions : pictures written.
    workers : processes for building the cache.

    Raises
    ------
    svgkit.InputError : a folder without SVG files, no usable SVG, too few files to split,
        an unknown preset.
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
        n = len(scene_files(item))
        if n == 0:
            raise InputError(f"{item}: no SVG files (*.svg)")
        files += n
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dev = pick_device(device)
    gen = seed_everything(seed)

    bar = Progress(files, "caching")
    ds = SceneDataset(items, svg_config, workers=workers, progress=bar.update)
    bar.close()
    if ds.failures:
        log(f"{len(ds.failures):,} of {files:,} files skipped, e.g. {ds.failures[0][1]}")
    if len(ds) == 0:
        raise InputError(f"{', '.join(map(str, items))}: no usable SVG among {files:,} files"
                         + (f" (e.g. {ds.failures[0][1]})" if ds.failures else ""))
    if len(ds) < 2:
        raise InputError(f"{', '.join(map(str, items))}: {len(ds)} usable SVG; need 2 or more to hold some out")
    train_idx, val_idx = split_indices(len(ds), val_fraction, seed)
    write_atomic(out / "split.json", json.dumps({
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
    optimizer = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=TrainConfig.weight_decay)
    tc = TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed, max_minutes=max_minutes,
                     lr_decay=1.0)
    extra = {"decoder_layers": model.decoder_layers, "loss_weights": LOSS_WEIGHTS,
             "smooth_l1_beta": SMOOTH_L1_BETA, "split_seed": seed, "val_fraction": val_fraction}

    deadline = time.monotonic() + max_minutes * 60 if max_minutes else None
    best, best_epoch, epoch_seconds, stopped = None, 0, [], False
    for epoch in range(epochs):
        model.train()
        bar = Progress(len(train_loader), f"epoch {epoch + 1}/{epochs}")
        t0, running, parts_avg = time.monotonic(), None, {}
        for batch in train_loader:
            packed = pack_rows(to_device(batch, dev))
            value, parts = loss(model(packed), packed)
            optimizer.zero_grad(set_to_none=True)
            value.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)  # DeepSVG's grad_clip
            optimizer.step()
            running = value.item() if running is None else 0.9 * running + 0.1 * value.item()
            for k, v in parts.items():
                parts_avg[k] = float(v) if k not in parts_avg else 0.9 * parts_avg[k] + 0.1 * float(v)
            bar.update(1, loss=running)
            if deadline is not None and time.monotonic() > deadline:
                stopped = True
                break
        bar.close()
        epoch_seconds.append(time.monotonic() - t0)
        metrics = evaluate(model, val_loader, dev, svg_config.box, chamfer_too=False)
        row = {"epoch": epoch + 1, "train_loss": running, **{f"train_{k}": v for k, v in parts_avg.items()},
               "seconds": epoch_seconds[-1], **{f"val_{k}": v for k, v in metrics.items() if k != "icons"}}
        append_csv(out / "log.csv", row)
        log(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
        check_epoch(model, running, out, epoch)
        improved = best is None or metrics["loss"] < best
        if improved:
            best, best_epoch = metrics["loss"], epoch + 1
        common = dict(model=model, model_config=mc, data_config=svg_config, train_config=tc, optimizer=optimizer,
                      epoch=epoch + 1, metrics=metrics, model_kind=MODEL_KIND, extra={**extra, "best": best})
        checkpoint.save(out / "last.pt", **common)
        if improved:
            checkpoint.save(out / "best.pt", **common)
        if stopped:
            log(f"stopped after {max_minutes} minutes (max_minutes)")
            break

    model, _ = load_autoencoder(out / "best.pt", dev)
    final = evaluate(model, val_loader, dev, svg_config.box)
    shown = np.unique(np.linspace(0, len(val_idx) - 1, min(reconstructions, len(val_idx))).round().astype(int))
    pictures = write_reconstructions(model, ds, [val_idx[i] for i in shown], out / "reconstructions", dev,
                                     svg_config.box)
    whole = epoch_seconds[:-1] if stopped and len(epoch_seconds) > 1 else epoch_seconds  # a cut epoch is shorter
    result = {**final, "best_epoch": best_epoch, "epochs": len(epoch_seconds), "stopped_early": stopped,
              "seconds_per_epoch": float(np.mean(whole)) if whole else 0.0,
              "train_icons": len(train_idx), "val_icons": len(val_idx), "skipped_files": len(ds.failures),
              "parameters": n_params, "encoder_parameters": n_enc, "preset": preset,
              "checkpoint": str(out / "best.pt"), "reconstructions": len(pictures)}
    write_atomic(out / "metrics.json", json.dumps(result, indent=1))
    log(json.dumps(result))
    return result
