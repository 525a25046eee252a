"""Glyphs for classification: the labelled files, the class sets and the split by font family.

**Inputs.** One SVG per glyph whose root carries ``data-char`` (the label) and
``data-font-family`` / ``data-font-style`` (the split key), as :mod:`svgkit.datasets.fonts` writes
them. Files go through the cache (:class:`svgnet.cache.CachedSamples`, :data:`svgnet.drawings.DRAWINGS`) with an
:class:`~svgnet.config.SvgConfig` (``fit="viewbox"``: the glyph's advance box fills the
100-unit square, so size and baseline are kept and ``o`` is smaller than ``O``). Files that
cannot be read (not SVG, no geometry) are skipped and listed; files without the attributes
or whose character is not in the class set are left out and counted.

**Classes.** ``"all"``: ``0-9 a-z A-Z`` (62, the order of the logits); ``"upper"``:
``A-Z`` (26).

**Split by font family** (:func:`split_families`). Test fonts are never seen in training:
all styles of a family (Bold, Italic, Condensed...) go to the same split, and by default
(``by="root"``) so do its near relatives, the families whose names share a root
(:func:`family_root`: the first word of the name, so Noto Sans, Noto Sans Display and Noto
Serif are one group, Roboto, Roboto Slab and Roboto Mono another, PT Sans and PT Serif,
Source Sans 3 and Source Serif 4; plus :data:`RELATED`, the designs published again under
other names: TeX Gyre and GNU FreeFont from URW's fonts, Carlito from Lato, Arimo, Tinos and
Cousine as Liberation). ``by="family"`` groups the names only (the rule before). The groups,
sorted by key, are shuffled with ``random.Random(seed)``; walking that order, a group goes to
**test** while test holds less than 15 % of the glyphs, then to **val** while val holds less
than 15 %, and the rest to **train** (each split gets at least one group, so at least 3 are
needed). Shares are of glyphs, not of families, because families differ in size (one face or
eight). The split is stored in the checkpoint and ``eval`` uses it, so a test family can never
be one the model trained on, whatever folder is evaluated. A family is its name as the font's
``name`` table gives it, so the same family from two sources (a Debian package and
``@fontsource``) is one family.

**Frames** (``FRAMES``). ``"viewbox"``: the coordinates as cached, the file's viewBox (the
advance box ``advance x (ascender - descender)``, grown where an outline overhangs) filling the
square. Fonts disagree widely on ``ascender - descender`` (1.00 em for URW's Nimbus Roman, 1.34
em for TeX Gyre Termes, a copy of the same design), so in that frame one letter comes in many
sizes and heights. ``"em"`` (:func:`em_maps`; the outlines, and the raster warped alike): one
em is ``EM_BOX`` units, the origin a quarter em above the baseline at the middle of the
advance, the same for every font (the default of ``svgnet classify train``).
It needs the files' ``data-units-per-em``, ``data-ascender`` and ``data-advance`` (svgkit fonts
writes them); a glyph without them stays in the viewBox frame.

**Augmentation** (:class:`AffineJitter`, training only): each training sample is drawn
through its own random linear map of the 100-unit box about its centre (slant, aspect,
scale, a small rotation), the things fonts vary while letters stay the same: the
outline's coordinates (``path_args``) and, for the raster model, the ink image alike.
Validation and evaluation see the glyphs as they are.
"""

from __future__ import annotations

import math
import os
import random
import re
import string
import time
import unicodedata
from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np
import torch

from svgkit import InputError

from ..cache import CachedSamples
from ..config import SvgConfig
from ..drawings import DRAWINGS, outline_cut
from ..drawings import KEYS as PATH_KEYS
from ..engine.loop import collate
from .resample import Resampled, Resampling, pad_rows

#: Class sets: the characters, in the order of the logits.
CLASS_SETS = {"all": string.digits + string.ascii_lowercase + string.ascii_uppercase,
              "upper": string.ascii_uppercase}
#: Share of the glyphs that the test and the validation families hold (at least).
TEST_SHARE, VAL_SHARE = 0.15, 0.15
SPLITS = ("train", "val", "test")


@dataclass
class Glyphs:
    """The usable glyphs of a folder: the dataset, and each item's label and font.

    index : dataset rows kept (in the class set, with a family). labels : class index of
        each kept row. families, styles : of each kept row. chars : the class set.
    synthetic : [len(index)] bool, the rows of synthetic faces (``data-synthetic``, written by
        ``svgkit fonts --decorate``): trained on, never counted in the split's shares, never
        validated or evaluated on.
    failures : (file, reason) of files that could not be read. left_out : files read
        but not used, with the reason (no ``data-char``/``data-font-family``, or a
        character outside the class set), as (file, reason).
    """

    dataset: CachedSamples
    chars: str
    index: np.ndarray
    labels: np.ndarray
    families: list[str]
    styles: list[str]
    failures: list[tuple[str, str]]
    left_out: list[tuple[str, str]]
    synthetic: np.ndarray

    def cut(self, resampled: bool, positions: np.ndarray | None = None) -> list[str]:
        """Files of the kept glyphs (those at ``positions``; default: all) whose outline lost
        contours to the ``max_paths`` rows, read as cached or ``resampled`` (one row per
        contour); the raster has every contour."""
        p, ds = self.dataset.cfg.max_paths, self.dataset
        rows = self.index if positions is None else self.index[positions]
        return [ds.index.files[i] for i in rows if outline_cut(ds.about(i), p, resampled)]

    def __len__(self) -> int:
        return len(self.index)

    def family_counts(self) -> dict[str, int]:
        """Glyphs per family, of the real faces only (the shares the split is made of)."""
        return dict(Counter(f for f, fake in zip(self.families, self.synthetic) if not fake))

    def select(self, families, synthetic: bool = False) -> np.ndarray:
        """Positions (into ``index``) of the glyphs of these families, the synthetic faces'
        too when ``synthetic`` (training only)."""
        keep = set(families)
        return np.array([i for i, f in enumerate(self.families) if f in keep and (synthetic or not self.synthetic[i])],
                        dtype=np.int64)

    def synthetic_count(self, families) -> int:
        """Glyphs of synthetic faces among these families (what :meth:`select` leaves out)."""
        keep = set(families)
        return sum(fake for f, fake in zip(self.families, self.synthetic) if f in keep)

    def describe(self, positions: np.ndarray) -> dict:
        """Families, fonts (family + style) and glyphs among these positions, and how many of
        the fonts are synthetic."""
        fam = {self.families[i] for i in positions}
        fonts = {(self.families[i], self.styles[i]) for i in positions}
        fake = {(self.families[i], self.styles[i]) for i in positions if self.synthetic[i]}
        return {"families": len(fam), "fonts": len(fonts), "glyphs": int(len(positions)), "synthetic_fonts": len(fake)}


def load_glyphs(glyphs, cfg: SvgConfig, chars: str, cache_dir: str | os.PathLike | None = None,
                progress=None, workers: int = 1) -> Glyphs:
    """Glyph SVGs (files and/or folders) -> :class:`Glyphs` for the class set ``chars``; the
    tensor cache built (or brought up to date) in ``workers`` processes.

    Raises
    ------
    InputError : an input does not exist, a folder holds no SVG file, or no file is a
        usable glyph (the message gives the first reasons).
    """
    items = [glyphs] if isinstance(glyphs, (str, os.PathLike)) else list(glyphs)
    if not items:
        raise InputError("no glyph files or folders given")
    ds = CachedSamples(items, DRAWINGS, cfg, cache_dir=cache_dir, progress=progress, workers=workers)
    lookup = {c: i for i, c in enumerate(chars)}
    index, labels, families, styles, left_out, synthetic = [], [], [], [], [], []
    for i in range(len(ds)):
        about = ds.about(i)
        info = about["info"]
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
            synthetic.append(bool(info.get("synthetic")))
    g = Glyphs(ds, chars, np.array(index, dtype=np.int64), np.array(labels, dtype=np.int64), families, styles,
               list(ds.failures), left_out, np.array(synthetic, dtype=bool))
    if not len(g):
        reasons = [r for _, r in (g.failures + g.left_out)[:3]]
        raise InputError(f"{', '.join(map(str, items))}: no usable glyphs ({len(ds.failures)} unreadable, "
                         f"{len(left_out)} without a label in the class set)"
                         + (": " + "; ".join(reasons) if reasons else ""))
    return g


#: How :func:`split_families` groups families: ``root`` (near relatives together), ``family``.
SPLIT_BY = ("root", "family")

#: Roots of designs published again under other names -> the root they go with. URW's base 35
#: (Nimbus, C059, P052, Z003, D050000L, URW Bookman/Gothic) were extended as TeX Gyre and as
#: GNU FreeFont (FreeSans from Nimbus Sans, FreeSerif from Nimbus Roman, FreeMono from Nimbus
#: Mono); Carlito is Lato, Caladea is Cambo; Arimo, Tinos and Cousine are the Liberation designs;
#: Libertinus is Linux Libertine. Clones of a design that share no outlines (Liberation Serif and
#: Nimbus Roman are both Times-metric) are different designs and stay apart.
RELATED = {"nimbus": "urw", "c059": "urw", "p052": "urw", "z003": "urw", "d050000l": "urw", "standard": "urw",
           "tex": "urw", "freesans": "urw", "freeserif": "urw", "freemono": "urw",
           "carlito": "lato", "caladea": "cambo", "arimo": "liberation", "tinos": "liberation",
           "cousine": "liberation", "libertinus": "linux"}


def family_root(family: str) -> str:
    """The key that keeps a family's near relatives in its split: the first word of its name
    (lower case, accents and punctuation dropped), mapped through :data:`RELATED`.

    The first word, not the name minus a list of words like Sans, Serif, Display, Mono, Slab,
    Text, SC, Condensed, Flex and numbers: such a list is never complete (Source Code Pro,
    Noto Sans Display, Exo 2, Fira Code, IBM Plex Sans Condensed), and a family that shares
    its first word with an unrelated one (Red Hat and Red Rose) only makes a larger group,
    while a missed relative would put one design on both sides of the split.

    Examples
    --------
    >>> [family_root(f) for f in ("Noto Sans", "Noto Sans Display", "Roboto Slab", "PT Serif", "Source Sans 3")]
    ['noto', 'noto', 'roboto', 'pt', 'source']
    >>> family_root("TeX Gyre Termes"), family_root("Nimbus Roman"), family_root("Arimo")
    ('urw', 'urw', 'liberation')
    >>> family_root("  "), family_root("Zilla-Slab")
    ('', 'zilla')
    """
    text = unicodedata.normalize("NFKD", family).encode("ascii", "ignore").decode().lower()
    words = re.findall(r"[a-z0-9]+", text.replace("-", " "))
    first = words[0] if words else ""
    return RELATED.get(first, first)


def split_families(counts: dict[str, int], seed: int = 0, test_share: float = TEST_SHARE,
                   val_share: float = VAL_SHARE, by: str = "root") -> dict[str, list[str]]:
    """Families -> ``{"train": [...], "val": [...], "test": [...]}`` (each sorted).

    ``counts``: glyphs per family. The rule is the module docstring's: group the families
    (``by="root"``: by :func:`family_root`; ``"family"``: each on its own), shuffle the sorted
    group keys with ``seed``; test takes groups while it holds less than ``test_share`` of
    the glyphs, then val while it holds less than ``val_share``, train the rest; each
    split keeps at least one group.

    >>> s = split_families({"A": 10, "B": 10, "C": 10}, seed=0)
    >>> sorted(len(v) for v in s.values())
    [1, 1, 1]
    >>> split_families({"Noto Sans": 10, "Noto Serif": 10, "Lato": 10}, by="family")["train"]
    ['Noto Sans']
    >>> split_families({"Noto Sans": 10, "Noto Serif": 10, "Lato": 10})
    Traceback (most recent call last):
    ...
    svgkit.errors.InputError: 3 font families in 2 groups of related names (lato: Lato; noto: Noto Sans, Noto Serif): a split by family needs at least 3 (train, val, test); --split-by family splits by the names alone
    """
    if by not in SPLIT_BY:
        raise InputError(f"unknown split rule {by!r} (one of {', '.join(SPLIT_BY)})")
    groups: dict[str, list[str]] = {}
    for fam in sorted(counts):
        groups.setdefault(family_root(fam) if by == "root" else fam, []).append(fam)
    names = sorted(groups)
    if len(names) < 3:
        if by == "family":
            raise InputError(f"{len(names)} font families ({', '.join(names)}): a split by family needs "
                             "at least 3 (train, val, test)")
        shown = "; ".join(f"{k}: {', '.join(v)}" for k, v in sorted(groups.items()))
        raise InputError(f"{len(counts)} font families in {len(names)} groups of related names ({shown}): a split "
                         "by family needs at least 3 (train, val, test); --split-by family splits by the names alone")
    order = names[:]
    random.Random(seed).shuffle(order)
    total = sum(counts.values())
    out: dict[str, list[str]] = {"train": [], "val": [], "test": []}
    held = {"val": 0, "test": 0}
    for k, key in enumerate(order):
        after = len(order) - k - 1  # groups still to place after this one
        if held["test"] < test_share * total and after >= 1 + (not out["val"]):
            split = "test"  # ... leaving at least one for val (unless it has one) and one for train
        elif held["val"] < val_share * total and after >= 1:
            split = "val"
        else:
            split = "train"
        out[split].extend(groups[key])
        if split in held:
            held[split] += sum(counts[f] for f in groups[key])
    return {k: sorted(v) for k, v in out.items()}


def split_from(fixed: dict[str, list[str]], counts: dict[str, int], by: str = "root"
               ) -> tuple[dict[str, list[str]], list[str]]:
    """The families of ``counts`` placed as a given split places them (another run's, to compare
    runs on one benchmark while the training corpus grows): a family it lists goes to its split,
    one it does not list trains, unless a val or test family is its near relative (the same
    :func:`family_root` with ``by="root"``, the same name with ``"family"``): then it is left out,
    so no design is on both sides. Returns the split (each sorted; listed families without
    glyphs here dropped) and the families left out.

    >>> split_from({"train": ["Lato"], "val": ["Inter"], "test": ["Noto Sans"]},
    ...            {"Lato": 1, "Inter": 1, "Noto Sans": 1, "Noto Serif": 1, "Caveat": 1})
    ({'train': ['Caveat', 'Lato'], 'val': ['Inter'], 'test': ['Noto Sans']}, ['Noto Serif'])

    Raises
    ------
    InputError : a split without families here, or a family listed in two splits.
    """
    if by not in SPLIT_BY:
        raise InputError(f"unknown split rule {by!r} (one of {', '.join(SPLIT_BY)})")
    where: dict[str, str] = {}
    for k in SPLITS:
        for fam in fixed.get(k, ()):
            if where.setdefault(fam, k) != k:
                raise InputError(f"the given split lists {fam!r} in both {where[fam]} and {k}")
    key = family_root if by == "root" else (lambda f: f)
    held = {key(f) for f, k in where.items() if k != "train"}
    out: dict[str, list[str]] = {k: [] for k in SPLITS}
    left = []
    for fam in sorted(counts):
        if fam in where:
            out[where[fam]].append(fam)
        elif key(fam) in held:
            left.append(fam)
        else:
            out["train"].append(fam)
    empty = [k for k in SPLITS if not out[k]]
    if empty:
        raise InputError(f"the given split leaves no family of these glyphs in {' or '.join(empty)}")
    return out, left


class LabelledRows(torch.utils.data.Dataset):
    """Rows of the cached glyphs with their labels, only the keys a model reads."""

    def __init__(self, ds: CachedSamples, rows: np.ndarray, labels: np.ndarray, keys: tuple[str, ...]):
        self.ds, self.rows, self.labels, self.keys = ds, rows, labels, keys

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        item = self.ds[int(self.rows[i])]
        out = {k: item[k] for k in self.keys}
        out["label"] = torch.tensor(int(self.labels[i]))
        return out


@dataclass(frozen=True)
class AffineJitter:
    """A random linear map per sample, about the box centre (the origin of the normalized
    glyph, :mod:`svgnet.drawings`; user units, SVG y-down: ``x' = x - shear * y`` moves the
    top of a glyph to the right for a positive ``shear``, as an italic leans).

    ``M = scale * Rot(angle) @ [[1, -shear], [0, 1]] @ diag(aspect, 1 / aspect)`` with, per sample,
    ``shear ~ U(-shear, shear)``, ``log(aspect) ~ U(-log(1 + aspect), log(1 + aspect))``,
    ``log(scale) ~ U(-log(1 + scale), log(1 + scale))``, ``angle ~ U(-rotate, rotate)`` degrees.
    No reflection (the determinant stays positive), so the canonical contour direction is kept.

    shear : largest slant (0.25: about 14 degrees). aspect : largest relative stretch of the
        width against the height. scale : largest relative size change. rotate : degrees.
    """

    shear: float = 0.25
    aspect: float = 0.2
    scale: float = 0.1
    rotate: float = 5.0

    def matrix(self, gen: torch.Generator | None = None) -> torch.Tensor:
        """One random map [2, 2] (acts on column vectors ``(x, y)``)."""
        u = (torch.rand(4, generator=gen) * 2 - 1).tolist()                  # 4 in [-1, 1)
        sh = u[0] * self.shear
        a = math.exp(u[1] * math.log1p(self.aspect))
        s = math.exp(u[2] * math.log1p(self.scale))
        t = math.radians(u[3] * self.rotate)
        c, n = math.cos(t), math.sin(t)
        # Rot(t) @ [[1, -sh], [0, 1]] @ diag(a, 1/a), written out: one tensor per glyph, not five.
        return torch.tensor([[s * c * a, -s * (c * sh + n) / a], [s * n * a, s * (c - n * sh) / a]])

    def describe(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class View:
    """One fixed map for every item (test-time views, :func:`views`), in the place of an
    :class:`AffineJitter`'s random one: the same path through :class:`Augmented`, so a raster
    is still warped once, by its frame and the view together."""

    m: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))

    def matrix(self, gen: torch.Generator | None = None) -> torch.Tensor:
        return torch.tensor(self.m)


#: The most test-time views :func:`views` gives.
MAX_VIEWS = 7


def views(n: int) -> list[View]:
    """``n`` test-time views: the glyph as it is, then slanted both ways, then widened and
    narrowed, then both slants again at twice the angle; each at half the training jitter's
    largest slant and stretch (the middle of what training showed). 1 <= n <= MAX_VIEWS."""
    if not 1 <= n <= MAX_VIEWS:
        raise ValueError(f"views: {n}; 1 to {MAX_VIEWS}")
    j = AffineJitter()
    sh, a = j.shear / 2, math.sqrt(1 + j.aspect)
    maps = [((1.0, 0.0), (0.0, 1.0)), ((1.0, -sh), (0.0, 1.0)), ((1.0, sh), (0.0, 1.0)),
            ((a, 0.0), (0.0, 1 / a)), ((1 / a, 0.0), (0.0, a)), ((1.0, -2 * sh), (0.0, 1.0)),
            ((1.0, 2 * sh), (0.0, 1.0))]
    return [View(m) for m in maps[:n]]


def map_item(item: dict[str, torch.Tensor], m: torch.Tensor, t: torch.Tensor) -> dict[str, torch.Tensor]:
    """``item`` (a sample's tensors, not modified) moved by ``x -> m x + t`` (``m`` [2, 2], ``t``
    [2] box units): the outline's used argument slots exactly (padding stays zero), the raster
    by one warp."""
    batch = {k: item[k].unsqueeze(0) for k in ("path_args", "path_arg_mask", "raster") if k in item}
    moved = map_batch(batch, m.unsqueeze(0), t.unsqueeze(0))
    return {**item, **{k: moved[k][0] for k in batch}}


def map_batch(batch: dict[str, torch.Tensor], m: torch.Tensor, t: torch.Tensor) -> dict[str, torch.Tensor]:
    """:func:`map_item` for a batch (not modified), sample b by ``m[b]`` [B, 2, 2] and ``t[b]`` [B, 2]."""
    out = dict(batch)
    if "path_args" in batch:
        args = batch["path_args"]                                             # [B, P, S, 4, 2]
        mapped = (torch.einsum("bpskj,bij->bpski", args, m.to(args.dtype))
                  + t.to(args.dtype)[:, None, None, None, :])                 # [B, P, S, 4, 2]
        out["path_args"] = torch.where(batch["path_arg_mask"].unsqueeze(-1), mapped, torch.zeros_like(args))
    if "raster" in batch:
        out["raster"] = warp_rasters(batch["raster"], m, t)
    return out


def warp_raster(raster: torch.Tensor, m: torch.Tensor, t: torch.Tensor, half: float = 50.0) -> torch.Tensor:
    """An ink image [1, R, R] uint8 of the square ``[-half, half]^2`` moved as its outline is by
    ``x -> m x + t`` (``m`` [2, 2], ``t`` [2] in box units, SVG y-down); no ink comes from outside."""
    return warp_rasters(raster.unsqueeze(0), m.unsqueeze(0), t.unsqueeze(0), half)[0]


def warp_rasters(rasters: torch.Tensor, m: torch.Tensor, t: torch.Tensor, half: float = 50.0) -> torch.Tensor:
    """:func:`warp_raster` for a batch: ``rasters`` [B, 1, R, R], ``m`` [B, 2, 2], ``t`` [B, 2]."""
    img = rasters.float()                                                     # [B, 1, R, R]
    # Output pixel p takes the input at M^-1 (p - t) (grid coordinates in [-1, 1], y down like
    # the box, so the raster moves exactly as the outline does).
    inv = torch.linalg.inv(m.float())                                         # [B, 2, 2]
    theta = torch.cat([inv, -(inv @ t.float().unsqueeze(-1)) / half], 2)      # [B, 2, 3]
    grid = torch.nn.functional.affine_grid(theta, list(img.shape), align_corners=False)
    warped = torch.nn.functional.grid_sample(img, grid, align_corners=False)  # [B, 1, R, R]
    return warped.round().clamp(0, 255).to(torch.uint8)


class Augmented(torch.utils.data.Dataset):
    """A dataset whose every item draws a fresh random map from ``jitter`` (training only),
    with ``frames`` [n, 3] (:func:`em_maps`) item i's frame map first, in the same warp. The
    item comes back unmoved, its map as ``AFFINE`` [2, 3] (``m | t``); :class:`Collate` moves
    a whole batch at once (one warp of all its rasters, one product of all its coordinates:
    per glyph those small tensor operations, with the padding, took a third of a training step)."""

    def __init__(self, items: torch.utils.data.Dataset, jitter: AffineJitter, frames: np.ndarray | None = None):
        self.items, self.jitter = items, jitter
        self.frames = None if frames is None else torch.as_tensor(frames, dtype=torch.float32)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        m = self.jitter.matrix()                                              # [2, 2]
        if self.frames is None:
            affine = torch.cat([m, torch.zeros(2, 1)], 1)
        else:  # x -> m (a x + d)
            a, dx, dy = self.frames[i]
            affine = torch.cat([m * a, (m @ torch.stack([dx, dy])).unsqueeze(1)], 1)
        return {**self.items[i], AFFINE: affine}


#: The key of an :class:`Augmented` item's map, taken out by :class:`Collate`.
AFFINE = "affine"


class Collate:
    """The glyph loader's ``collate``: items whose path keys hold fewer than ``rows`` rows (a
    :class:`~svgnet.glyphs.resample.Resampled` item as kept) padded back to ``rows`` in one
    operation per key, the batch stacked, and moved by its items' ``AFFINE`` maps if any."""

    def __init__(self, rows: int):
        self.rows = rows

    def __call__(self, items: list[dict[str, torch.Tensor]]):
        short = [k for k in PATH_KEYS if k in items[0] and any(len(x[k]) < self.rows for x in items)]
        batch = collate([{k: v for k, v in x.items() if k not in short} for x in items])
        for k in short:
            batch[k] = pad_rows([x[k] for x in items], self.rows, k)
        if AFFINE in batch:
            affine = batch.pop(AFFINE)                                        # [B, 2, 3]
            batch.update(map_batch(batch, affine[:, :, :2], affine[:, :, 2]))
        return batch


#: The frames the outline coordinates can be read in (see the module docstring).
FRAMES = ("viewbox", "em")
#: One em in box units in the "em" frame (cap height about 56, the box 100).
EM_BOX = 80.0
_VIEWBOX = re.compile(rb'viewBox="([^"]+)"')


def em_maps(g: Glyphs, positions: np.ndarray, box: float = 100.0) -> np.ndarray:
    """(scale, dx, dy) [n, 3] per glyph at ``positions``: ``em = scale * box_xy + (dx, dy)`` maps
    the cached coordinates (the file's viewBox centred in the square of side ``box``) to the
    "em" frame; (1, 0, 0) for a glyph whose file lacks the metrics or the viewBox."""
    out = np.tile(np.array([1.0, 0.0, 0.0]), (len(positions), 1))
    for k, i in enumerate(g.index[positions]):
        info = g.dataset.about(int(i))["info"]
        try:
            upm, asc, adv = (float(info[a]) for a in ("units-per-em", "ascender", "advance"))
            with open(g.dataset.index.files[int(i)], "rb") as f:
                vx, vy, vw, vh = (float(v) for v in _VIEWBOX.search(f.read(4096)).group(1).replace(b",", b" ").split())
        except (KeyError, ValueError, AttributeError, OSError):
            continue
        if upm <= 0 or max(vw, vh) <= 0:
            continue
        s = box / max(vw, vh)  # svgkit.Drawing.normalized: box = s * (xy - viewBox centre)
        e = EM_BOX / upm
        out[k] = (e / s, e * (vx + vw / 2 - adv / 2), e * (vy + vh / 2 - asc) + EM_BOX / 4)
    return out


class Framed(torch.utils.data.Dataset):
    """A dataset whose outline coordinates (and raster) go through one (scale, dx, dy) map per
    item; each mapped item kept in memory when ``keep`` (validation rasters: a warp per glyph
    per epoch otherwise)."""

    def __init__(self, items: torch.utils.data.Dataset, maps: np.ndarray, keep: bool = False):
        self.items, self.maps = items, torch.as_tensor(maps, dtype=torch.float32)
        self.kept: dict[int, dict[str, torch.Tensor]] | None = {} if keep else None

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if self.kept is not None and i in self.kept:
            return self.kept[i]
        a, dx, dy = self.maps[i]
        item = map_item(self.items[i], a * torch.eye(2), torch.stack([dx, dy]))
        if self.kept is not None:
            self.kept[i] = item
        return item


def _items(g: Glyphs, positions: np.ndarray, keys, moved: bool, resample: Resampling | None, remember: bool,
           frame: str, smooth_jitter: float = 0.0, weight_jitter: float = 0.0, log=print, workers: int = 1):
    """The glyphs at ``positions`` up to (not including) the per-item map: ``(dataset, frames)``,
    ``frames`` the em maps still to apply (a raster that ``moved``, an :class:`Augmented`,
    will warp: one warp for both), else None. Resampled outlines are also kept on disk beside
    the tensor cache (:mod:`svgnet.glyphs.stored`), ``log`` told if they cannot be; those it
    lacks are resampled first in ``workers`` processes (one: as the epoch reads them)."""
    items = LabelledRows(g.dataset, g.index[positions], g.labels[positions], keys)
    frames = em_maps(g, positions) if frame == "em" else None
    resampled = resample is not None and "path_args" in keys
    # Outlines map exactly, so they take the frame first and are resampled in it; a raster is
    # warped once, by the frame and the jitter together (each warp blurs it).
    if frames is not None and (not moved or "path_args" in keys):
        # Kept where nothing after it changes or keeps the items: a raster read every epoch.
        items, frames = Framed(items, frames, keep=remember and not moved and not resampled), None
    if resampled:
        items = Resampled(items, resample, keep=remember, jitter=smooth_jitter if moved else 0.0,
                          weight=weight_jitter if moved else 0.0, padded=False, store=g.dataset.index.folder, log=log)
        t = time.perf_counter()
        n = items.fill(workers)
        if n:
            log(f"resampled {n:,} outlines in {workers} processes ({time.perf_counter() - t:.0f} s); "
                f"{g.dataset.index.folder / 'resampled'} keeps them for the next run")
    return items, frames


def _loader(g: Glyphs, items, batch_size: int, shuffle: bool, gen=None):
    return torch.utils.data.DataLoader(items, batch_size=batch_size, shuffle=shuffle, generator=gen,
                                       collate_fn=Collate(g.dataset.cfg.max_paths),
                                       drop_last=shuffle and len(items) > batch_size)


def loader(g: Glyphs, positions: np.ndarray, keys, batch_size: int, shuffle: bool, gen=None,
           augment: AffineJitter | View | None = None, resample: Resampling | None = None, remember: bool = False,
           frame: str = "viewbox", smooth_jitter: float = 0.0, weight_jitter: float = 0.0, log=print,
           workers: int = 1):
    """A DataLoader of the glyphs at ``positions`` (into ``g.index``) with the keys a model reads
    and ``label``; ``resample``: outlines redrawn in evenly spaced cubics by that rule
    (:class:`svgnet.glyphs.resample.Resampling`; kept in memory when ``remember``: data read
    every epoch, so are framed items that nothing changes after); ``augment``: then each item
    through its own random map (for training), and its smoothing spread by ``smooth_jitter``
    and its weight by ``weight_jitter`` box units (:class:`~svgnet.glyphs.resample.Resampled`),
    or a :class:`View`'s fixed map; ``frame``: the outlines in that frame (``FRAMES``); ``log``:
    where a problem keeping the resampled outlines on disk is told; ``workers``: processes that
    resample the outlines not kept yet before the first batch (one: as the batches are read)."""
    items, frames = _items(g, positions, keys, augment is not None, resample, remember, frame, smooth_jitter,
                           weight_jitter, log, workers)
    if augment is not None:
        items = Augmented(items, augment, frames)
    return _loader(g, items, batch_size, shuffle, gen)


def view_loaders(g: Glyphs, positions: np.ndarray, keys, batch_size: int, chosen: list[View],
                 resample: Resampling | None = None, frame: str = "viewbox", log=print, workers: int = 1):
    """One loader per test-time view (:func:`views`) of the same glyphs in the same order,
    over one set of items: each outline is read and resampled once for all the views (the
    views move the resampled cubics, which map exactly), each raster warped once per view."""
    items, frames = _items(g, positions, keys, True, resample, True, frame, log=log, workers=workers)
    return [_loader(g, Augmented(items, view, frames), batch_size, False) for view in chosen]


def model_keys(kind: str) -> tuple[str, ...]:
    """The item keys a classifier of this kind reads."""
    return ("raster",) if kind == "resnet18" else PATH_KEYS
