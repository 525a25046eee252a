"""The sample cache: scene SVGs (or any SVGs) parsed once into memory-mapped ``.npy`` shards.

Like black's cache, an entry is valid while its file's **(resolved path, mtime_ns, size)**
is unchanged, under a folder named by the config's ``cache_key()``; like nanoGPT's data, the
samples are flat fixed-shape arrays read through ``np.memmap``: epochs never parse XML,
RAM stays bounded (the OS pages the shards in and out), no pickles, no per-scene files.

Why no sha256 in the key: checking the cache would then read every file on every run
(a 200k-scene split is ~20 GB of XML), while a stat per file costs microseconds. A
changed stat means re-parsing that one file (milliseconds), so touching a file without
editing it costs one parse, never a wrong sample.

Layout::

    <data folder>/.svgnet-cache/<cfg key>/     (or <cache_dir>/<cfg key>-<data folder digest>/)
        manifest.json                          format, config, fields, shards, files
        shard-<token>/<field>.npy              one array per field, [rows, ...], np.lib.format
        .lock                                  held while a build runs (flock)

``manifest.json`` holds ``files``: for each resolved path its ``mtime_ns`` and ``size``,
and either ``shard`` + ``row`` plus what the reader said about the file (its ``about``: a
scene's ``scene_id`` and ``city``, a drawing's ``info``, the root's ``data-*`` attributes) or
``error`` (the reason it failed: failed files are remembered too, and re-tried once their
stat changes). Each shard holds up to :data:`SHARD_SIZE` samples.

The cache knows no task: a :class:`Reader` says what a sample is and how one file becomes
one (:data:`svgnet.trajectories.scenes.SCENES`: a scene's sample plus its ``origin`` [2]
and ``heading`` [] float64, city frame, metres / radians; :data:`svgnet.drawings.DRAWINGS`:
any SVG, icons and glyphs). ``path_cmd`` and ``path_kind`` are stored as uint8.

Invalidation is per file: a build re-parses only new or changed files and appends them
in new shards; rows of changed or deleted files become dead. When dead rows exceed
:data:`COMPACT_DEAD_SHARE` of all stored rows, or there are more than 8 shards beyond
the ``ceil(live / SHARD_SIZE)`` needed, live rows are copied into fresh full shards
(no re-parse). A different config or cache format gives
another folder or a rebuild. Shards are written in a temporary folder then renamed, and
the manifest last (temp file then ``os.replace``): a crash leaves the previous cache.

Damage: every build checks each shard's field files by their ``.npy`` header and size
(microseconds per shard): a missing, truncated or foreign file drops the shard, its files are
parsed again, and ``CacheIndex.repairs`` (``svgnet cache``: a warning line) says so.
``verify=True`` (``svgnet cache --verify``) also reads every float through for NaN or
infinite values (a flipped bit), which costs a full read of the cache. Readers check samples
finite when they parse them (:func:`svgnet.trajectories.scenes.check_sample`), so a sound
shard never holds a NaN.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import secrets
import shutil
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

import svgkit

#: 2: samples are checked finite when parsed (a format-1 cache may hold NaN rows: rebuilt).
FORMAT = 2
#: Samples per shard (about 190 MB of arrays at the default config).
SHARD_SIZE = 4096
#: Compact when this share of stored rows belongs to changed or deleted files.
COMPACT_DEAD_SHARE = 0.25
CACHE_FOLDER = ".svgnet-cache"
#: On-disk dtypes where they differ from the sample's (values fit: command ids 0..4, kinds 0..3).
_STORE_DTYPE = {"path_cmd": np.dtype(np.uint8), "path_kind": np.dtype(np.uint8)}


Fields = dict[str, tuple[tuple[int, ...], np.dtype]]


@dataclass(frozen=True)
class Reader:
    """One kind of file the cache holds: what its samples are and how one file becomes one.

    what : the files' name in messages ("scene": "DIR: no scene files (*.svg)").
    fields : config -> shape and dtype of every key of an item (what a dataset gives).
    read : (path, config) -> (arrays of ``fields`` and ``extra_fields``, about: a JSON-ready
        dict kept in the manifest). Raises any exception for a file it cannot read (the
        cache records the reason; it never stops a build). Module-level functions only: the
        build's worker processes receive the reader.
    extra_fields : config -> fields stored beside the item's and read by ``meta`` only
        (a scene's origin and heading).
    meta : (about, extras: {key: the file's row}, file) -> what :meth:`CachedSamples.meta`
        returns; None when the files have none.
    """

    what: str
    fields: Callable[[Any], Fields]
    read: Callable[[str, Any], tuple[dict[str, np.ndarray], dict]]
    extra_fields: Callable[[Any], Fields] | None = None
    meta: Callable[[dict, dict[str, np.ndarray], str], Any] | None = None


def store_fields(reader: Reader, cfg) -> Fields:
    """Shape (per sample) and on-disk dtype of every cached field."""
    out = {k: (shape, _STORE_DTYPE.get(k, dt)) for k, (shape, dt) in reader.fields(cfg).items()}
    if reader.extra_fields is not None:
        out.update(reader.extra_fields(cfg))
    return out


def _fields_json(reader: Reader, cfg) -> dict:
    return {k: {"shape": list(s), "dtype": dt.str} for k, (s, dt) in store_fields(reader, cfg).items()}


# -- files and folders ---------------------------------------------------------------------

def sample_files(files_or_folder) -> list[Path]:
    """Resolved SVG files: folders give every ``*.svg`` under them (not inside a cache)."""
    items = [files_or_folder] if isinstance(files_or_folder, (str, os.PathLike)) else list(files_or_folder)
    out, seen = [], set()
    for p in svgkit.find_svgs(items):
        r = p.resolve()
        if CACHE_FOLDER not in r.parts and r not in seen:
            seen.add(r)
            out.append(r)
    return out


def cache_folder(files: list[Path], cfg, cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache folder of these files under ``cfg``: one per (data folder, config key).

    The data folder is the files' deepest common folder.
    """
    key = cfg.cache_key()
    root = Path(os.path.commonpath([str(p.parent) for p in files]))
    if cache_dir is None:
        return root / CACHE_FOLDER / key
    return Path(cache_dir) / f"{key}-{hashlib.sha256(str(root).encode()).hexdigest()[:8]}"


def _stat(p: Path) -> tuple[int, int] | None:
    try:
        st = p.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


class _Lock:
    """An exclusive flock on ``<folder>/.lock`` while a build runs (no-op without fcntl).

    A lock file this user cannot write (another user's cache) is opened read-only, which
    flock accepts; one it cannot open at all is an InputError naming it.
    """

    def __init__(self, folder: Path):
        self.path = folder / ".lock"

    def __enter__(self):
        try:
            self.fh = open(self.path, "a")
        except PermissionError:
            try:
                self.fh = open(self.path, "r")
            except OSError as e:
                raise svgkit.InputError(f"{self.path}: cannot open the cache lock: {e.strerror or e} "
                                        "(another user's cache?); pass --cache-dir DIR, a folder of your own") from None
        except OSError as e:
            raise svgkit.InputError(f"{self.path}: cannot open the cache lock: {e.strerror or e}; "
                                    "pass --cache-dir DIR, a writable folder") from None
        try:
            import fcntl

            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except ImportError:
            pass
        return self

    def __exit__(self, *exc):
        self.fh.close()  # closing releases the lock


# -- the index -----------------------------------------------------------------------------

@dataclass
class CacheIndex:
    """Where each sample of a dataset lives in the cache.

    folder : the cache folder. files : the sample files, dataset order (failures left out).
    about : what the reader said about each file (a scene's ``scene_id`` and ``city``, a
        drawing's ``info``).
    shards : shard folder names; ``shard[i]``, ``row[i]`` locate sample i.
    failures : (file, reason) of the files that could not be read.
    parsed_files : the files this build parsed (new or changed); reused : how many files
        were taken from the cache as they were. compacted : the build rewrote the shards.
    repairs : one line per damaged shard this build found and rebuilt (its files re-parsed).
    """

    folder: Path
    reader: Reader
    cfg: Any
    files: list[str]
    shards: list[str]
    shard: np.ndarray
    row: np.ndarray
    about: list[dict] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)
    parsed_files: list[str] = field(default_factory=list)
    reused: int = 0
    compacted: bool = False
    repairs: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.files)

    def locate(self, i: int) -> tuple[int, int]:
        return int(self.shard[i]), int(self.row[i])

    def open(self) -> list[dict[str, np.memmap]]:
        """Every shard's fields as read-only memmaps, in ``shards`` order."""
        return [{k: np.load(self.folder / s / f"{k}.npy", mmap_mode="r") for k in store_fields(self.reader, self.cfg)}
                for s in self.shards]

    def extras(self, i: int) -> dict[str, np.ndarray]:
        """Sample i's row of each of the reader's ``extra_fields``."""
        s, r = self.locate(i)
        d = self.folder / self.shards[s]
        keys = self.reader.extra_fields(self.cfg) if self.reader.extra_fields is not None else {}
        return {k: np.load(d / f"{k}.npy", mmap_mode="r")[r] for k in keys}


# -- parsing (in worker processes when workers > 1) ----------------------------------------

_WORKER: dict = {}


def _init_worker(reader: Reader, cfg) -> None:
    _WORKER["reader"], _WORKER["cfg"] = reader, cfg
    _WORKER["fields"] = store_fields(reader, cfg)


def _parse(path: str):
    """(path, arrays in on-disk dtypes, manifest entry fields) or (path, None, reason)."""
    try:
        arrays, about = _WORKER["reader"].read(path, _WORKER["cfg"])
    except Exception as e:  # one bad file never stops the build
        return path, None, svgkit.describe_error(path, e)
    out = {k: np.asarray(arrays[k], dtype=dt) for k, (_, dt) in _WORKER["fields"].items()}
    return path, out, about


class _ShardWriter:
    """Fills memmapped shards of up to SHARD_SIZE rows, each in a temporary folder renamed when done."""

    def __init__(self, folder: Path, fields: dict, expected: int):
        self.folder, self.fields, self.left = folder, fields, expected
        self.done: dict[str, int] = {}  # shard name -> rows
        self.cur = None

    def _open(self) -> None:
        self.name = f"shard-{secrets.token_hex(6)}"
        self.tmp = Path(tempfile.mkdtemp(dir=self.folder, prefix=".tmp-shard-"))
        cap = max(1, min(SHARD_SIZE, self.left))
        self.cur = {k: np.lib.format.open_memmap(self.tmp / f"{k}.npy", mode="w+", dtype=dt, shape=(cap, *s))
                    for k, (s, dt) in self.fields.items()}
        self.cap, self.rows = cap, 0

    def add(self, arrays: dict[str, np.ndarray]) -> tuple[str, int]:
        if self.cur is None:
            self._open()
        for k, mm in self.cur.items():
            mm[self.rows] = arrays[k]
        where = (self.name, self.rows)
        self.rows += 1
        self.left -= 1
        if self.rows == self.cap:
            self.close()
        return where

    def skip(self) -> None:
        """One expected sample failed: the next shard can be smaller."""
        self.left -= 1

    def close(self) -> None:
        if self.cur is None:
            return
        for mm in self.cur.values():
            mm.flush()
        self.cur = None
        os.rename(self.tmp, self.folder / self.name)
        self.done[self.name] = self.rows

    def abort(self) -> None:
        if self.cur is not None:
            self.cur = None
            shutil.rmtree(self.tmp, ignore_errors=True)


def _results(todo: list[str], reader: Reader, cfg, workers: int):
    """Parse results in ``todo`` order, over a fork pool when workers > 1."""
    workers = max(1, min(workers, len(todo)))
    if workers == 1:
        _init_worker(reader, cfg)
        yield from map(_parse, todo)
        return
    # svgkit's pool: workers ignore Ctrl-C and the parent terminates them, so one Ctrl-C stops
    # the build at once without a traceback from each worker.
    with svgkit.worker_pool(workers, _init_worker, (reader, cfg)) as pool:
        yield from pool.imap(_parse, todo, chunksize=8)


# -- building ------------------------------------------------------------------------------

def _read_manifest(folder: Path, reader: Reader, cfg) -> dict | None:
    try:
        m = json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    if (m.get("format") != FORMAT or m.get("key") != cfg.cache_key() or m.get("fields") != _fields_json(reader, cfg)
            or not all((folder / s).is_dir() for s in m.get("shards", {}))):
        return None
    return m


def _shard_problem(folder: Path, name: str, rows: int, fields: dict, verify: bool = False) -> str | None:
    """Why a shard cannot be used (a field file missing, truncated, of another shape or dtype;
    with ``verify`` also non-finite floats in it), or None when it is sound.

    Without ``verify`` only each file's header and size are read: microseconds per shard.
    """
    d = folder / name
    for k, (shape, dt) in fields.items():
        f = d / f"{k}.npy"
        try:
            with open(f, "rb") as fh:
                version = np.lib.format.read_magic(fh)
                read = {(1, 0): np.lib.format.read_array_header_1_0,
                        (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                if read is None:
                    return f"{k}.npy has .npy format {version}"
                fshape, fortran, fdt = read(fh)
                offset = fh.tell()
            size = f.stat().st_size
        except FileNotFoundError:
            return f"{k}.npy is missing"
        except (OSError, ValueError, SyntaxError, TypeError) as e:
            return f"{k}.npy is not a readable array ({type(e).__name__})"
        # A shard may have room beyond its rows (files that failed while it was filled).
        if len(fshape) != 1 + len(shape) or tuple(fshape[1:]) != tuple(shape) or fshape[0] < rows \
                or np.dtype(fdt) != dt or fortran:
            return f"{k}.npy holds {np.dtype(fdt)} {list(fshape)}, expected {dt} {[rows, *shape]}"
        want = offset + int(fshape[0]) * int(np.prod(shape, dtype=np.int64)) * dt.itemsize
        if size != want:
            return f"{k}.npy has {size:,} bytes, expected {want:,} (truncated or damaged)"
        if verify and np.issubdtype(dt, np.floating):
            a = np.load(f, mmap_mode="r")
            for i in range(0, rows, 256):  # the rows in use only
                if not np.isfinite(a[i:min(i + 256, rows)]).all():
                    return f"{k}.npy holds NaN or infinite values (row {i} onwards)"
    return None


def _compact(folder: Path, fields: dict, shards: dict[str, int], files: dict[str, dict]) -> dict[str, int]:
    """Copy every live row into fresh full shards, in path order; rewrites the entries' places."""
    live = sorted(p for p, e in files.items() if "shard" in e)
    old = {s: {k: np.load(folder / s / f"{k}.npy", mmap_mode="r") for k in fields} for s in shards}
    w = _ShardWriter(folder, fields, len(live))
    try:
        for p in live:
            e = files[p]
            src = old[e["shard"]]
            e["shard"], e["row"] = w.add({k: src[k][e["row"]] for k in fields})
        w.close()
    except BaseException:
        w.abort()
        raise
    return w.done


def build_cache(files, reader: Reader, cfg, cache_dir: str | os.PathLike | None = None,
                progress: Callable[[int], None] | None = None, workers: int = 1,
                on_total: Callable[[int], None] | None = None, verify: bool = False) -> CacheIndex:
    """Bring the cache of ``files`` under ``cfg`` up to date and index it.

    Parameters
    ----------
    files : SVG files and/or folders (every ``*.svg`` under them), or one of either.
    reader : what the files are (:class:`Reader`); cfg : its config, whose ``cache_key()``
        names the cache folder.
    cache_dir : root for caches; default ``<data folder>/.svgnet-cache`` (see
        :func:`cache_folder`).
    progress : called with the number of files just finished: once with the count taken
        from the cache, then 1 per parsed file. ``on_total`` once with the file count.
    workers : parsing processes (fork where available); 1 parses in this process.
    verify : also read every shard through and check its floats are finite (a bit flip on
        disk); without it each shard's files are checked by header and size only. A damaged
        shard is dropped and its files re-parsed; ``repairs`` says so.

    Returns
    -------
    CacheIndex : the samples in ``files`` order (sorted for a folder); files that failed
        are in ``failures`` with their reasons, never raised.

    Raises
    ------
    svgkit.InputError : an input does not exist, or the cache folder cannot be created or
        written (the message says to pass ``--cache-dir``).
    """
    paths = sample_files(files)
    if not paths:
        named = files if isinstance(files, (str, os.PathLike)) else ", ".join(map(str, files))
        raise svgkit.InputError(f"{named}: no {reader.what} files (*.svg)")
    folder = cache_folder(paths, cfg, cache_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise svgkit.InputError(f"{folder}: cannot create the cache folder: {e.strerror or e}; "
                                "pass --cache-dir DIR, a writable folder for the cache") from None
    if on_total is not None:
        on_total(len(paths))
    try:
        return _build(paths, folder, reader, cfg, progress, workers, verify)
    except (PermissionError, svgkit.OutputError) as e:
        raise svgkit.InputError(f"{folder}: cannot write the cache: {e.strerror or e}"
                                f"{f' ({e.filename})' if e.filename else ''}; "
                                "pass --cache-dir DIR, a writable folder for the cache") from None


def _build(paths: list[Path], folder: Path, reader: Reader, cfg, progress, workers: int, verify: bool
           ) -> CacheIndex:
    fields = store_fields(reader, cfg)
    repairs: list[str] = []
    with _Lock(folder):
        m = _read_manifest(folder, reader, cfg)
        shards: dict[str, int] = dict(m["shards"]) if m else {}
        old_files: dict[str, dict] = m["files"] if m else {}
        for name, rows in list(shards.items()):
            why = _shard_problem(folder, name, rows, fields, verify)
            if why is not None:
                lost = [p for p, e in old_files.items() if e.get("shard") == name]
                repairs.append(f"{folder / name}: damaged cache shard ({why}): dropped, its "
                               f"{len(lost)} files parsed again")
                del shards[name]
                old_files = {p: e for p, e in old_files.items() if e.get("shard") != name}
        entries: dict[str, dict] = {}
        todo: list[str] = []
        for p in paths:
            name, st = str(p), _stat(p)
            e = old_files.get(name)
            if st is None:
                entries[name] = {"mtime_ns": -1, "size": -1, "error": f"{name}: cannot read"}
            elif e is not None and (e["mtime_ns"], e["size"]) == st:
                entries[name] = e
            else:
                entries[name] = {"mtime_ns": st[0], "size": st[1]}
                todo.append(name)
        reused = len(paths) - len(todo)
        # Entries of files this build was not asked about stay while their files do.
        for name, e in old_files.items():
            if name not in entries and _stat(Path(name)) == (e["mtime_ns"], e["size"]):
                entries[name] = e
        if progress is not None and reused:
            progress(reused)
        w = _ShardWriter(folder, fields, len(todo))
        try:
            for name, arrays, about in _results(todo, reader, cfg, workers):
                e = entries[name]
                if arrays is None:
                    e["error"] = about
                    w.skip()
                else:
                    e["shard"], e["row"] = w.add(arrays)
                    e.update(about)
                if progress is not None:
                    progress(1)
            w.close()
        except BaseException:
            w.abort()
            raise
        shards.update(w.done)
        live = sum("shard" in e for e in entries.values())
        stored = sum(shards.values())
        compacted = False
        if stored and ((stored - live) > COMPACT_DEAD_SHARE * stored
                       or len(shards) > math.ceil(live / SHARD_SIZE) + 8):
            shards = _compact(folder, fields, shards, entries)
            compacted = True
        used = {e["shard"] for e in entries.values() if "shard" in e}
        shards = {s: n for s, n in shards.items() if s in used}
        svgkit.write_atomic(folder / "manifest.json", json.dumps({
            "format": FORMAT, "key": cfg.cache_key(), "config": asdict(cfg), "fields": _fields_json(reader, cfg),
            "shard_size": SHARD_SIZE, "shards": shards, "files": entries,
        }, separators=(",", ":")))
        # Shards no longer referenced (and temporaries of a crashed build) go last.
        for d in folder.iterdir():
            if d.is_dir() and d.name not in shards and (d.name.startswith("shard-") or d.name.startswith(".tmp-")):
                shutil.rmtree(d, ignore_errors=True)

    order = list(shards)
    pos = {s: i for i, s in enumerate(order)}
    ok = [str(p) for p in paths if "shard" in entries[str(p)]]
    return CacheIndex(
        folder=folder, reader=reader, cfg=cfg, files=ok, shards=order,
        shard=np.array([pos[entries[p]["shard"]] for p in ok], dtype=np.int64),
        row=np.array([entries[p]["row"] for p in ok], dtype=np.int64),
        about=[{k: v for k, v in entries[p].items() if k not in _PLACE} for p in ok],
        failures=[(str(p), entries[str(p)]["error"]) for p in paths if "error" in entries[str(p)]],
        parsed_files=todo, reused=reused, compacted=compacted, repairs=repairs,
    )


#: Manifest entry keys that place a file (the rest is the reader's ``about``).
_PLACE = ("mtime_ns", "size", "shard", "row")


# -- the dataset ---------------------------------------------------------------------------

class CachedSamples(torch.utils.data.Dataset):
    """Samples of SVG files (scenes, icons, glyphs) as a torch Dataset, read from the cache.

    The cache is built (or brought up to date) when the dataset is made; after that no
    XML is parsed: ``__getitem__`` copies one row out of each field's memory-mapped shard.

    Parameters
    ----------
    files_or_folder : a folder (every ``*.svg`` under it), one file, or a list of both.
    reader : what the files are (:class:`Reader`). cfg : its config; its ``cache_key()``
        names the cache folder.
    cache_dir : where caches live; default ``<data folder>/.svgnet-cache/``.
    workers : processes for building the cache. progress : see :func:`build_cache`.

    Items are dicts of torch tensors with the keys, shapes and dtypes of ``reader.fields``;
    use :func:`svgnet.engine.loop.collate` as the DataLoader's ``collate_fn``. Files that
    failed are skipped and listed in ``failures`` as ``(file, reason)``; ``about(i)`` is what
    the reader said about item i, ``meta(i)`` its reader's metadata (a scene's
    :class:`~svgnet.trajectories.scenes.SampleMeta`).
    """

    def __init__(self, files_or_folder, reader: Reader, cfg, cache_dir: str | os.PathLike | None = None,
                 workers: int = 1, progress=None):
        self.reader, self.cfg = reader, cfg
        self.index = build_cache(files_or_folder, reader, cfg, cache_dir, progress=progress, workers=workers)
        self.failures = self.index.failures
        self.repairs = self.index.repairs  # damaged cache shards this build found and rebuilt
        self._dtypes = {k: dt for k, (_, dt) in reader.fields(cfg).items()}
        self._views: list[dict[str, np.ndarray]] | None = None

    def __len__(self) -> int:
        return len(self.index)

    def _shards(self) -> list[dict[str, np.ndarray]]:
        if self._views is None:
            # Plain ndarray views of the memmaps: the same pages, cheaper to index.
            self._views = [{k: v.view(np.ndarray) for k, v in s.items()} for s in self.index.open()]
        return self._views

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"index {i} out of range for {len(self)} samples")
        shard, row = self.index.locate(i)
        arrays = self._shards()[shard]
        return {k: torch.from_numpy(arrays[k][row].astype(dt)) for k, dt in self._dtypes.items()}

    def about(self, i: int) -> dict:
        """What the reader said about item i (a drawing's ``info``: its root ``data-*`` attributes)."""
        return self.index.about[i]

    def meta(self, i: int):
        """Item i's metadata from its reader (a scene's id, file, city, focal origin and heading).

        Raises TypeError when the reader has none (drawings: see :meth:`about`).
        """
        if self.reader.meta is None:
            raise TypeError(f"{self.reader.what} samples have no meta(); see about()")
        return self.reader.meta(self.index.about[i], self.index.extras(i), self.index.files[i])

    def __getstate__(self):
        # Memmaps are reopened in each process (a pickled memmap would copy the data).
        state = self.__dict__.copy()
        state["_views"] = None
        return state


# -- the CLI's entry point -----------------------------------------------------------------

@dataclass
class CacheReport(svgkit.Report):
    """A :class:`svgkit.Report` of a cache build: done = parsed now, skipped = up to date."""

    cache_dir: str = ""
    samples: int = 0
    repairs: list[str] = field(default_factory=list)

    def summary(self) -> str:
        fixed = f"; rebuilt {len(self.repairs)} damaged shard(s)" if self.repairs else ""
        return f"{super().summary()}; {self.samples:,} samples in {self.cache_dir}{fixed}"

    def as_dict(self) -> dict:
        d = super().as_dict()
        d.update(cache_dir=self.cache_dir, samples=self.samples, repairs=self.repairs)
        return d


def cache_command(data, reader: Reader, cfg, workers: int = 1, progress: Callable[[int], None] | None = None,
                  cache_dir: str | os.PathLike | None = None,
                  on_total: Callable[[int], None] | None = None, verify: bool = False) -> CacheReport:
    """``svgnet cache DATA``: build or update the cache of a folder (or files); returns its report.

    ``done``: files parsed now; ``skipped``: files already cached ("up to date");
    ``failed``: files that cannot be read, also those remembered from an earlier build,
    so the exit code stays 1 while any file is broken.
    """
    index = build_cache(data, reader, cfg, cache_dir, progress=progress, workers=workers, on_total=on_total,
                        verify=verify)
    fresh = set(index.parsed_files)
    return CacheReport(
        done=[f for f in index.files if f in fresh],
        skipped=[(f, "up to date") for f in index.files if f not in fresh],
        failed=sorted(index.failures), verb="cached", cache_dir=str(index.folder), samples=len(index),
        repairs=index.repairs,
    )
