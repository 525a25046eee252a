"""``svgkit convert argoverse``: a folder of Argoverse 1 or 2 data -> one scene SVG per sequence.

A batch job in the sense of :mod:`svgkit.files`:

- **auto-detects** the dataset: ``*.parquet`` scenarios are Argoverse 2, ``*.csv``
  sequences Argoverse 1 (layouts ``train/data``, ``val/data``, ``test_obs/data`` or flat);
  a folder that holds both is refused (convert each dataset's folder on its own);
- **maps**: Argoverse 1 city maps are found in ``--maps`` and in ``map_files`` folders
  next to or inside the source, and each is read the first time a sequence of its city
  needs it, so a damaged map only fails its own city's sequences (with a message naming
  the map file); Argoverse 2 maps sit beside each scenario;
- **parallel** over ``workers`` processes;
- **interruptible**: one Ctrl-C stops the job and every worker at once (see
  :mod:`svgkit.files`); finished outputs stay, nothing half-written is left, and running
  the same command again resumes;
- **resumable**: an output whose ``data-converter-key`` matches this run's settings and
  that is newer than its input is skipped as up to date;
- **shardable**: ``shard=(i, n)`` takes every n-th input from the i-th (0-based) of the
  sorted list, so a cluster job array can split the work;
- **atomic**: each file is written to a temporary name and renamed;
- ends with a :class:`~svgkit.files.Report`, also written as JSON.

Output names: ``OUT/<folder of the input, relative to SRC>/<scene id>.svg``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import require
from ..files import Report, check_output_folder, describe_error, remove_temporaries, worker_pool, write_atomic
from ..errors import InputError, OutputError
from ..scenes.scene import FORMAT_VERSION, to_svg

CONVERTER_VERSION = "1"
_KEY = re.compile(rb'data-converter-key="([0-9a-f]+)"')


@dataclass(frozen=True)
class Job:
    """One input: the sequence (CSV) or scenario (parquet), its map for AV2, and the output."""

    src: Path
    dst: Path
    map_path: Path | None = None


def _iter_av1_csvs(src: Path):
    return (p for p in src.rglob("*.csv") if "map_files" not in p.relative_to(src).parts)


def _av1_csvs(src: Path) -> list[Path]:
    return sorted(_iter_av1_csvs(src))


def detect(src: Path) -> str:
    """``"argoverse2"`` if the folder holds scenario parquet files, ``"argoverse1"`` for CSVs.

    Raises InputError for a folder with neither, or with both (converting only one kind
    would silently leave the other out).
    """
    if src.is_file():
        return "argoverse2" if src.suffix == ".parquet" else "argoverse1"
    parquet = next(src.rglob("*.parquet"), None)
    csv = next(_iter_av1_csvs(src), None)
    if parquet is not None and csv is not None:
        raise InputError(f"{src}: holds both Argoverse 2 scenarios (*.parquet, e.g. {parquet}) and Argoverse 1 "
                         f"sequences (*.csv, e.g. {csv}); convert each dataset's folder separately")
    if parquet is not None:
        return "argoverse2"
    if csv is not None:
        return "argoverse1"
    raise InputError(f"{src}: no Argoverse data found (no *.csv sequences, no *.parquet scenarios)")


def _jobs(src: Path, out: Path, kind: str) -> list[Job]:
    base = src if src.is_dir() else src.parent
    if kind == "argoverse1":
        files = [src] if src.is_file() else _av1_csvs(src)
        return [Job(p, out / p.parent.relative_to(base) / f"{p.stem}.svg") for p in files]
    from .argoverse2 import find_scenarios

    pairs = [(src, None)] if src.is_file() else find_scenarios(src)
    jobs = []
    for parquet, map_path in pairs:
        scene_id = parquet.stem.removeprefix("scenario_")
        # A scenario lives in its own folder: name the output after it, one level up.
        rel = parquet.parent.parent.relative_to(base) if parquet.parent != base else Path()
        jobs.append(Job(parquet, out / rel / f"{scene_id}.svg", map_path))
    return jobs


def _settings_key(kind: str, radius: float, maps: dict[str, Path]) -> str:
    """What makes an output up to date besides its input: format, converter, radius, map files."""
    h = hashlib.sha256(f"{FORMAT_VERSION}|{CONVERTER_VERSION}|{kind}|{radius!r}".encode())
    for city in sorted(maps):
        st = maps[city].stat()
        h.update(f"|{city}|{maps[city].resolve()}|{st.st_size}|{st.st_mtime_ns}".encode())
    return h.hexdigest()[:16]


def _up_to_date(job: Job, key: str) -> bool:
    try:
        if job.dst.stat().st_mtime_ns < job.src.stat().st_mtime_ns:
            return False
        with open(job.dst, "rb") as fh:
            m = _KEY.search(fh.read(16384))
    except OSError:
        return False
    return m is not None and m.group(1).decode() == key


# Worker state: set by the initializer in each worker (and in the parent for one worker).
_STATE: dict = {}


def _init(kind: str, radius: float, key: str, map_files: dict[str, Path]) -> None:
    if _STATE.get("key") == key:
        return
    _STATE.update(kind=kind, radius=radius, key=key, maps={})
    if kind == "argoverse1":
        from .argoverse1 import LazyMaps

        _STATE["maps"] = LazyMaps(map_files)  # each city read on first use


def _convert_one(job: Job) -> tuple[str, str, str]:
    try:
        if _STATE["kind"] == "argoverse1":
            from .argoverse1 import convert as convert_av1

            scene = convert_av1(job.src, _STATE["maps"], _STATE["radius"])
        else:
            from .argoverse2 import convert as convert_av2

            scene = convert_av2(job.src, job.map_path, _STATE["radius"])
        text = to_svg(scene)
        # The key goes on the root element, where _up_to_date looks for it.
        text = text.replace("<svg ", f'<svg data-converter-key="{_STATE["key"]}" ', 1)
        write_atomic(job.dst, text)
    except Exception as e:  # one bad input never stops the batch
        return "failed", str(job.src), describe_error(str(job.src), e)
    return "done", str(job.src), ""


def _collect(report: Report, result: tuple[str, str, str], progress: Callable[[int], None] | None) -> None:
    status, name, msg = result
    (report.done.append(name) if status == "done" else report.failed.append((name, msg)))
    if progress is not None:
        progress(1)


def _chunksize(n: int, workers: int) -> int:
    """Big enough to keep the queue overhead small, small enough that the workers share the
    work evenly and that an interrupt loses little."""
    return max(1, min(16, n // (4 * workers)))


def run(src: str | os.PathLike, out: str | os.PathLike, *, maps: str | os.PathLike | None = None,
        radius: float = 150.0, workers: int = 1, shard: tuple[int, int] = (0, 1), force: bool = False,
        report_path: str | os.PathLike | None = None,
        progress: Callable[[int], None] | None = None, on_total: Callable[[int], None] | None = None) -> Report:
    """Convert every sequence under ``src`` into scene SVGs under ``out``; see the module docstring.

    Parameters
    ----------
    maps : folder with Argoverse 1 city maps (vector-map XML or centerline JSON).
    radius : map elements within this many metres of the focal agent's last observed
        position are kept. Default 150 m: 6 s of motion at 25 m/s (90 km/h).
    shard : (i, n), 0 <= i < n.
    progress : called with 1 per finished input; ``on_total`` once with the input count.
    """
    src, out = Path(src), Path(out)
    if not src.exists():
        raise InputError(f"{src}: no such file or folder")
    i, n = shard
    if not (n >= 1 and 0 <= i < n):
        raise InputError(f"shard {i}/{n}: need 0 <= i < n")
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"radius {radius!r}: must be a positive number of metres")
    kind = detect(src)
    require("pyarrow", "datasets", load=False)  # once, before any work: not once per failed input
    map_files: dict[str, Path] = {}
    if kind == "argoverse1":
        from .argoverse1 import find_maps

        folders = [Path(maps)] if maps else []
        folders += [src / "map_files", src.parent / "map_files", src.parent.parent / "map_files"]
        map_files = find_maps(*folders)
        if not map_files:
            raise InputError(f"{src}: no Argoverse 1 city maps found; pass --maps DIR with "
                             "pruned_argoverse_<CITY>_<ID>_vector_map.xml or <CITY>_<ID>_lane_centerlines.json")
    check_output_folder(out)
    if report_path is not None and Path(report_path).is_dir():
        raise OutputError(f"{report_path}: is a folder; name the report file to write")
    jobs = _jobs(src, out, kind)[i::n]
    key = _settings_key(kind, radius, map_files)
    # What a killed run (SIGKILL, power loss: no clean-up possible) left of this shard's outputs.
    remove_temporaries(job.dst for job in jobs)
    report = Report(verb="converted")
    todo = []
    for job in jobs:
        if not force and _up_to_date(job, key):
            report.skipped.append((str(job.src), "up to date"))
        else:
            todo.append(job)
    if on_total is not None:
        on_total(len(jobs))
    if progress is not None and report.skipped:
        progress(len(report.skipped))
    if todo:
        workers = max(1, min(workers, len(todo)))
        try:
            if workers == 1:
                _init(kind, radius, key, map_files)
                for job in todo:
                    _collect(report, _convert_one(job), progress)
            else:
                with worker_pool(workers, _init, (kind, radius, key, map_files)) as pool:
                    for result in pool.imap_unordered(_convert_one, todo, chunksize=_chunksize(len(todo), workers)):
                        _collect(report, result, progress)
        except BaseException:  # KeyboardInterrupt above all: the workers are stopped already
            remove_temporaries(job.dst for job in todo)
            raise
    report.done.sort()
    report.failed.sort()
    if report_path is None:
        suffix = f"-shard-{i}-of-{n}" if n > 1 else ""
        report_path = out / f"convert-report{suffix}.json"
    body = report.as_dict()
    body.update(dataset=kind, radius=radius, shard=[i, n], maps={c: str(p) for c, p in map_files.items()})
    write_atomic(report_path, json.dumps(body, indent=1))
    return report
