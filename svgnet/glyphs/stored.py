"""Resampled outlines kept on disk: a glyph folder is resampled once, not once per run.

Resampling an outline (:func:`svgnet.glyphs.resample.resample_levels`) costs about 5 ms a glyph,
so the first epoch of a large folder is mostly resampling (155,682 training glyphs: 14 of a
30-minute budget), and every later run, resume and evaluation on the same folder paid it again.
:class:`ResampleStore` keeps each glyph's redrawn rows, all its levels, beside the tensor cache.

**Key.** An entry is found by the BLAKE2b digest of the item it was resampled from: its path
keys' bytes and shapes as they reach the resampler, so after the frame's map (the em frame is in
the key without being named). A changed file, another frame or another ``max_paths`` gives
another digest, never a stale entry. The rule (:class:`~svgnet.glyphs.resample.Resampling`),
the smoothing and weight levels and :data:`FORMAT` (bumped when the resampler's output changes)
name the store's folder.

Layout::

    <tensor cache folder>/resampled/<rule digest>/
        chunk-<token>/keys.npy       [n, 16] uint8, one digest per item
        chunk-<token>/offsets.npy    [n * levels + 1] int64: item j's level k is rows
                                     offsets[j * levels + k] : offsets[j * levels + k + 1]
        chunk-<token>/path_cmd.npy   [R, S] uint8, the redrawn rows end to end
        chunk-<token>/path_args.npy  [R, S, 4, 2] float32

The masks are not stored: a resampled row holds only ``M``, ``C`` and ``Z`` commands, whose
argument slots are fixed (:data:`SLOTS`). A chunk is written in a temporary folder and renamed,
so a crash or Ctrl-C leaves whole chunks only (the items since the last one are resampled again
next time). Chunks are memory-mapped, so a store serves its entries without holding them; one
store per folder serves every dataset of a process, and more than :data:`MERGE_CHUNKS` chunks are
merged into one when a store is opened. A chunk that cannot be read (truncated, foreign) is
removed with one line naming it, and its outlines resampled again; a store that cannot be
written says so once and the run goes on resampling in memory. Delete the folder to reclaim the
space.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import secrets
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from svgkit import CMD_C, CMD_END, CMD_M, CMD_Z

#: Bump when resample's output changes for the same input (old stores are then left unread).
FORMAT = 1
#: Items per chunk: a crash loses at most this many resamplings (about 20 s of work).
CHUNK_ITEMS = 4096
#: A store opened with more chunks than this rewrites them as one.
MERGE_CHUNKS = 8
#: A chunk being written; one older than STALE_S seconds was left by a killed run.
TMP_PREFIX, STALE_S = ".tmp-chunk-", 3600.0
#: The argument slots (start, control 1, control 2, end) each command of a resampled row fills.
SLOTS = np.zeros((CMD_END + 1, 4), bool)
SLOTS[CMD_M] = [False, False, False, True]
SLOTS[CMD_C] = True
SLOTS[CMD_Z] = [True, False, False, True]
#: What a chunk holds, with the dtypes on disk.
_ARRAYS = {"keys": np.uint8, "offsets": np.int64, "path_cmd": np.uint8, "path_args": np.float32}
#: The keys an item's digest reads.
_KEYED = ("path_cmd", "path_args", "path_mask")


def item_key(item: dict[str, torch.Tensor]) -> bytes:
    """The 16-byte digest that finds ``item``'s resampling: its outline as the resampler reads it."""
    h = hashlib.blake2b(digest_size=16)
    for k in _KEYED:
        a = item[k].numpy()
        h.update(f"{k}{a.dtype.str}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.digest()


def rule_key(segments: int, start: str, smooths: Sequence[float], weights: Sequence[float]) -> str:
    """The store folder's name for one rule and its levels."""
    spec = {"format": FORMAT, "segments": segments, "start": start, "smooths": [float(s) for s in smooths],
            "weights": [float(w) for w in weights]}
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


def rows_of(cmd: np.ndarray, args: np.ndarray) -> dict[str, torch.Tensor]:
    """A resampled item's path keys from its commands [r, S] and arguments [r, S, 4, 2], the masks
    as :func:`~svgnet.glyphs.resample.resample` sets them."""
    cmd = cmd.astype(np.int64)
    used = cmd != CMD_END
    return {"path_cmd": torch.from_numpy(cmd), "path_args": torch.from_numpy(np.array(args, np.float32)),
            "path_arg_mask": torch.from_numpy(SLOTS[cmd]), "path_cmd_mask": torch.from_numpy(used),
            "path_mask": torch.from_numpy(used.any(1))}


class ResampleStore:
    """Resampled items of one rule on disk (the module docstring): :meth:`get` finds an item's
    levels by its :func:`item_key`, :meth:`add` queues new ones and writes them a chunk at a
    time, :meth:`flush` writes what is queued (also at exit).

    folder : the store's folder (``<cache>/resampled/<rule_key>``). levels : items per key
        (smoothings x weights). log : where the one-line problems go.
    """

    def __init__(self, folder: str | os.PathLike, levels: int, log: Callable[[str], None] = print):
        self.folder, self.levels, self.log = Path(folder), levels, log
        self.index: dict[bytes, tuple[int, int]] = {}     # key -> (chunk, item)
        self.chunks: list[dict[str, np.ndarray]] = []
        self.pending: list[tuple[bytes, list[dict[str, torch.Tensor]]]] = []
        self.writable = True
        self._read()
        atexit.register(self.flush)  # a run that stops mid-epoch (budget, Ctrl-C) keeps what it resampled

    @classmethod
    def beside(cls, cache_folder: str | os.PathLike, segments: int, start: str, smooths: Sequence[float],
               weights: Sequence[float], log: Callable[[str], None] = print) -> ResampleStore:
        """The store of this rule beside a tensor cache (``CacheIndex.folder``): one per folder
        in a process, so training, validation and evaluation share its chunks."""
        folder = (Path(cache_folder) / "resampled" / rule_key(segments, start, smooths, weights)).resolve()
        levels = len(smooths) * len(weights)
        store = _OPEN.get(folder)
        if store is None or store.levels != levels:
            store = _OPEN[folder] = cls(folder, levels, log)
        return store

    def _read(self) -> None:
        if not self.folder.is_dir():
            return
        for d in self.folder.glob(TMP_PREFIX + "*"):  # left by a killed run (another's is younger)
            try:
                if time.time() - d.stat().st_mtime > STALE_S:
                    shutil.rmtree(d, ignore_errors=True)
            except OSError:
                pass
        found = sorted(self.folder.glob("chunk-*"))
        for d in found:
            try:
                self._open(d)
            except (OSError, ValueError, IndexError) as e:
                # Removed, not skipped run after run: its outlines are resampled into a new chunk.
                shutil.rmtree(d, ignore_errors=True)
                done = "skipped" if d.exists() else "removed"
                self.log(f"warning: {d}: unreadable resample chunk, {done} ({e}); its outlines are resampled again")
        if len(self.chunks) > MERGE_CHUNKS:
            self._merge(found)

    def _open(self, d: Path) -> None:
        """Map one chunk and index its keys; ValueError (or OSError) when it is not whole."""
        arrays = {k: np.load(d / f"{k}.npy", mmap_mode="r") for k in _ARRAYS}
        n = len(arrays["keys"])
        if arrays["keys"].shape != (n, 16) or arrays["offsets"].shape != (n * self.levels + 1,):
            raise ValueError(f"{n} keys against {len(arrays['offsets'])} offsets for {self.levels} levels")
        rows = int(arrays["offsets"][-1])
        if len(arrays["path_cmd"]) != rows or len(arrays["path_args"]) != rows:
            raise ValueError(f"its rows do not number the {rows} its offsets end at")
        c = len(self.chunks)
        self.chunks.append({k: v.view(np.ndarray) for k, v in arrays.items()})
        for j, key in enumerate(arrays["keys"]):
            self.index.setdefault(key.tobytes(), (c, j))

    def _merge(self, found: list[Path]) -> None:
        """Every entry as one chunk, the old chunks removed (a reader that mapped them keeps its
        pages); nothing changes if it cannot be written."""
        self.pending = [(key, self.get(key)) for key in self.index]
        old, self.chunks, self.index = self.chunks, [], {}
        if self.flush() is None:
            self.chunks, self.index = old, {}
            for c, arrays in enumerate(old):
                for j, key in enumerate(arrays["keys"]):
                    self.index.setdefault(key.tobytes(), (c, j))
            return
        for d in found:
            shutil.rmtree(d, ignore_errors=True)

    def __len__(self) -> int:
        return len(self.index)

    def probe(self) -> bool:
        """Whether chunks can be written (a temporary folder made and removed); says so once if not."""
        if self.writable:
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
                os.rmdir(tempfile.mkdtemp(dir=self.folder, prefix=TMP_PREFIX))
            except OSError as e:
                self._unwritable(e)
        return self.writable

    def _unwritable(self, e: Exception) -> None:
        self.writable = False
        why = getattr(e, "strerror", None) or e
        self.log(f"warning: {self.folder}: cannot keep resampled outlines there ({why}); "
                 "they are resampled again next run")

    def get(self, key: bytes) -> list[dict[str, torch.Tensor]] | None:
        """The stored levels of the item with this key, each only the rows in use; None if absent."""
        found = self.index.get(key)
        if found is None:
            return None
        arrays, j = self.chunks[found[0]], found[1]
        off = arrays["offsets"][j * self.levels:(j + 1) * self.levels + 1]
        return [rows_of(arrays["path_cmd"][a:b], arrays["path_args"][a:b]) for a, b in zip(off[:-1], off[1:])]

    def add(self, key: bytes, levels: list[dict[str, torch.Tensor]]) -> None:
        """Queue an item's levels (each with at least ``path_cmd`` and ``path_args``, only the rows
        in use); a full chunk is written at once."""
        if not self.writable:
            return
        self.pending.append((key, levels))
        if len(self.pending) >= CHUNK_ITEMS:
            self.flush()

    def flush(self) -> Path | None:
        """Write the queued items as one chunk (atomically: a temporary folder renamed); its
        folder, or None when nothing was written."""
        if not self.pending or not self.writable:
            return None
        pending, self.pending = self.pending, []
        flat = [lv for _, levels in pending for lv in levels]
        arrays = {"keys": np.frombuffer(b"".join(k for k, _ in pending), np.uint8).reshape(-1, 16),
                  "offsets": np.concatenate([[0], np.cumsum([len(lv["path_cmd"]) for lv in flat])]),
                  "path_cmd": torch.cat([lv["path_cmd"] for lv in flat]).numpy(),
                  "path_args": torch.cat([lv["path_args"] for lv in flat]).numpy()}
        tmp = final = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=self.folder, prefix=TMP_PREFIX))
            for k, dt in _ARRAYS.items():
                np.save(tmp / f"{k}.npy", arrays[k].astype(dt))
            final = self.folder / f"chunk-{secrets.token_hex(6)}"
            os.rename(tmp, final)
            tmp = None
            self._open(final)  # served from the mapped file from now on, not from memory
        except (OSError, ValueError) as e:
            final = None
            self._unwritable(e)
        finally:  # an interrupt too: no half-written chunk stays
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
        return final


#: The stores open in this process, by folder (:meth:`ResampleStore.beside`).
_OPEN: dict[Path, ResampleStore] = {}
