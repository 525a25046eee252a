"""A trajectory-forecasting dataset in the Argoverse 1.1 format, simulated with Eclipse SUMO.

:func:`simulate` builds a road network with ``netgenerate`` (a grid, a spider web or a random
network; two lanes per edge plus a left-turn lane over the last 40 m before each junction,
actuated traffic lights at a seeded half of the intersections, priority rules at the others),
draws random trips with ``randomTrips.py`` (an initial population plus a stream of departures,
four vehicle types with a spread of speeds), runs ``sumo`` at 10 Hz (``--step-length 0.1``,
LC2013 lane changing with 3 s manoeuvres) and cuts 5 s scenes out of its floating-car data::

    OUT/data/<seq_id>.csv        TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME; 50 frames at 10 Hz
    OUT/map_files/pruned_argoverse_<CITY>_<ID>_vector_map.xml    the official AV1 vector-map XML
    OUT/simulation.json          parameters, SUMO version, how agents were chosen, statistics
    OUT/sumo/                    the network, the vehicle types, lane ids, one JSON per run

Each scene has one ``AGENT`` (the focal vehicle: all 50 frames, at least 10 m travelled), one
``AV`` (of the vehicles present in all 50 frames, the nearest to the agent at the last observed
frame, at most 50 m away) and ``OTHERS``: every other vehicle at the frames where it is within
100 m of the agent (so their tracks may be partial). Focal windows are drawn per category -- a
junction turn (heading change of 30 degrees or more over the 3 s future), a lane change in the
future, a speed change of 3 m/s or more, anything else -- with quotas of 40/25/20/15 %; a vehicle
is never the agent of two overlapping windows. Positions are SUMO's (front bumper, on the lane
centerline but during lane changes) smoothed with a 0.3 s Gaussian, which rounds the corners of
SUMO's polyline lanes and its constant-rate lateral moves the way a tracker's output would be.

Scenes come from simulation *runs* of ``run_scenes`` scenes each; run ``k`` has its own seeds
(drawn from ``seed`` and ``k``), so scene ``n`` depends only on ``(network, seed, city,
run_scenes, n)``, never on how many scenes were asked for or on ``workers``, and the same
arguments give byte-identical files. Runs are independent: ``workers`` runs them in parallel
processes. A re-run skips the files that exist (runs whose files all exist are not simulated
again); ``simulation.json`` refuses a folder made with other parameters.

SUMO is optional: ``pip install 'svgnet[sumo]'`` (the ``eclipse-sumo`` wheel), or a SUMO
installation named by ``SUMO_HOME``. This module imports nothing from it until it runs.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ...errors import InputError, SvgkitError, printable
from ...files import Report, check_output_folder, remove_temporaries, worker_pool, write_atomic
from .network import NETGENERATE_COMMON, NETWORKS, VTYPES, build_network
from .process import SimulationError, Sumo, find_sumo, run_tool, seeds
from .tracks import (EPOCH, FRAMES, HZ, OBSERVED, QUOTAS, RUN_OFFSET, SELECTION, SPEED_CHANGE, TURN_DEGREES, Tracks,
                     candidates, read_fcd, read_lane_changes, read_statistics, scene_csv, select)
from .vectormap import vector_map

FORMAT_VERSION = 1          # bump when the same arguments would give different files
WARMUP = 60.0               # simulated seconds before recording (an initial population fills the net)
MIN_COLLECT = 30.0          # recorded seconds per run, at least
SCENES_PER_SECOND = 4.0     # scenes drawn per recorded simulation second (sets the run length)

_CITY = re.compile(r"[A-Za-z0-9]+")


@dataclass(frozen=True)
class RunJob:
    """Everything one run needs (picklable, for worker processes)."""

    out: str
    run: int
    seed: int
    network: str
    city: str
    net_file: str
    vtypes_file: str
    run_scenes: int
    write: int          # how many of the run's scenes to write (the last run may be partial)
    scratch: str | None = None  # the folder its temporary files go in (None: the system's)


def run_seconds(run_scenes: int) -> tuple[float, float]:
    """(warm-up, recorded) simulated seconds of a run drawing ``run_scenes`` scenes."""
    return WARMUP, max(MIN_COLLECT, math.ceil(run_scenes / SCENES_PER_SECOND))


def _scene_path(out: Path, seq: int) -> Path:
    return out / "data" / f"{seq}.csv"


def _run_meta_path(out: Path, run: int) -> Path:
    return out / "sumo" / "runs" / f"run-{run:06d}.json"


def _simulate_run(job: RunJob, sumo: Sumo, folder: Path) -> tuple[dict[str, np.ndarray], dict[int, np.ndarray], dict]:
    """randomTrips + sumo for one run; returns the FCD columns, lane-change frames per vehicle, stats."""
    spec = NETWORKS[job.network]
    warmup, collect = run_seconds(job.run_scenes)
    end = warmup + collect
    s_init, s_main, s_sumo = seeds(job.seed, job.run, n=3)
    script = sumo.tools / "randomTrips.py"
    # (no -a: the vehicle types are all passenger cars, the default duarouter validates with)
    rt = [sys.executable, str(script), "-n", job.net_file, "--validate", "--min-distance", "300"]
    if '"--threads"' in script.read_text():   # SUMO >= 1.21 routes with half the CPUs unless told
        rt += ["--threads", "1"]
    run_tool([*rt, "-o", "initial.trips.xml", "--seed", str(s_init), "-b", "0", "-e", "1",
               "-p", repr(1.0 / spec.initial), "--prefix", "1000000", "--random-departpos",
               "--trip-attributes", 'type="mix" departLane="free" departSpeed="desired"'],
              sumo, folder, "randomTrips.py")
    run_tool([*rt, "-o", "flow.trips.xml", "--seed", str(s_main), "-b", "0", "-e", repr(end),
               "-p", repr(spec.period), "--binomial", "4", "--fringe-factor", repr(spec.fringe_factor),
               "--trip-attributes", 'type="mix" departLane="best" departSpeed="max"'],
              sumo, folder, "randomTrips.py")
    run_tool([sumo.bin("sumo"), "-n", job.net_file, "-r", "initial.trips.xml,flow.trips.xml",
               "-a", job.vtypes_file, "--step-length", "0.1", "--seed", str(s_sumo),
               "--begin", "0", "--end", repr(end), "--lanechange.duration", "3",
               "--time-to-teleport", "120", "--ignore-route-errors", "true",
               "--fcd-output", "fcd.csv", "--fcd-output.attributes", "x,y,angle,speed",
               "--device.fcd.begin", repr(warmup), "--lanechange-output", "lanechanges.csv",
               "--statistic-output", "statistics.xml", "--precision", "4",
               "--no-step-log", "true", "--no-warnings", "true", "--duration-log.statistics", "true",
               "--xml-validation", "never"],
              sumo, folder, "sumo")
    return read_fcd(folder / "fcd.csv"), read_lane_changes(folder / "lanechanges.csv"), \
        read_statistics(folder / "statistics.xml")



def run_simulation(job: RunJob, progress: Callable[[int], None] | None = None) -> dict:
    """Simulate one run and write its scene files (skipping existing ones) and its JSON record.

    Returns ``{"run", "written": [paths], "skipped": [paths], "record": {...}}``.
    """
    sumo = find_sumo()
    out = Path(job.out)
    first_seq = job.run * job.run_scenes + 1
    with tempfile.TemporaryDirectory(prefix=f"svgkit-sumo-{job.run}-", dir=job.scratch) as tmp:
        fcd, lane_changes, stats = _simulate_run(job, sumo, Path(tmp))
    tr = Tracks.of(fcd)
    frames = max(1, int(tr.frame.max()) - int(tr.frame.min()) + 1) if len(tr.frame) else 1
    stats["recorded"] = {"vehicles_mean": round(len(tr.frame) / frames, 1),
                         "speed_mean": round(float(tr.speed.mean()), 3) if len(tr.speed) else 0.0,
                         "stopped_share": round(float((tr.speed < 0.5).mean()), 4) if len(tr.speed) else 0.0,
                         "lane_changes": int(sum(len(v) for v in lane_changes.values()))}
    cand = candidates(tr, lane_changes)
    rng = np.random.default_rng(seeds(job.seed, job.run, 1)[0])
    scenes = select(tr, cand, job.run_scenes, rng)
    if len(scenes) < job.run_scenes:
        raise SimulationError(f"run {job.run}: only {len(scenes)} of {job.run_scenes} scenes could be drawn "
                              f"from {len(cand['start'])} candidate windows")
    written, skipped, records = [], [], []
    for k, s in enumerate(scenes):
        seq = first_seq + k
        j = s["j"]
        records.append({
            "seq_id": seq, "agent": int(s["agent"]), "av": int(s["av"]), "start": round(s["f0"] / HZ, 1),
            "category": QUOTAS[int(cand["category"][j])][0],
            "turn_degrees": round(float(-cand["dtheta"][j]), 2),   # counter-clockwise positive (left)
            "lane_change": bool(cand["lane_change"][j]), "speed_change": round(float(cand["dv"][j]), 3),
            "cv_fde": round(float(cand["cv_fde"][j]), 4), "travelled": round(float(cand["travelled"][j]), 3),
            "tracks": int(len(np.unique(tr.vid[s["rows"]]))), "rows": int(len(s["rows"])),
        })
        if k >= job.write:
            continue
        path = _scene_path(out, seq)
        if path.exists():
            skipped.append(str(path))
        else:
            write_atomic(path, scene_csv(tr, s["rows"], s["roles"], job.city, job.run))
            written.append(str(path))
        if progress is not None:
            progress(1)
    warmup, collect = run_seconds(job.run_scenes)
    record = {"run": job.run, "seeds": dict(zip(("initial_trips", "trips", "sumo"), seeds(job.seed, job.run, n=3))),
              "simulated_seconds": warmup + collect, "recorded_from": warmup,
              "candidate_windows": int(len(cand["start"])), "sumo_statistics": stats, "scenes": records}
    write_atomic(_run_meta_path(out, job.run), json.dumps(record, indent=1) + "\n")
    return {"run": job.run, "written": written, "skipped": skipped, "record": record}


def _run_in_worker(job: RunJob) -> tuple[RunJob, dict | None, str | None]:
    """One run in a worker process: (job, result, None) or (job, None, the failure's message)."""
    try:
        return job, run_simulation(job), None
    except Exception as e:  # one failed run never stops the others
        return job, None, _failure_message(e)


def _failure_message(e: BaseException) -> str:
    return str(e) if isinstance(e, SvgkitError) else f"internal error: {type(e).__name__}: {printable(e, limit=500)}"


# --------------------------------------------------------------------------------------------
# The dataset


def _summary(records: list[dict]) -> dict:
    if not records:
        return {"scenes": 0}
    cat = [r["category"] for r in records]
    turn = np.array([abs(r["turn_degrees"]) >= TURN_DEGREES for r in records])
    lc = np.array([r["lane_change"] for r in records])
    fde = np.array([r["cv_fde"] for r in records])
    n = len(records)
    return {
        "scenes": n,
        "categories": {name: sum(c == name for c in cat) for name, _ in QUOTAS},
        "share_turn": round(float(turn.mean()), 4),
        "share_left_turn": round(float(np.mean([r["turn_degrees"] >= TURN_DEGREES for r in records])), 4),
        "share_right_turn": round(float(np.mean([r["turn_degrees"] <= -TURN_DEGREES for r in records])), 4),
        "share_lane_change": round(float(lc.mean()), 4),
        "share_turn_or_lane_change": round(float((turn | lc).mean()), 4),
        "share_speed_change": round(float(np.mean([abs(r["speed_change"]) >= SPEED_CHANGE for r in records])), 4),
        "cv_fde_3s_mean": round(float(fde.mean()), 4),
        "cv_fde_3s_median": round(float(np.median(fde)), 4),
        "cv_fde_3s_over_2m": round(float((fde > 2.0).mean()), 4),
        "tracks_per_scene_mean": round(float(np.mean([r["tracks"] for r in records])), 2),
        "rows_per_scene_mean": round(float(np.mean([r["rows"] for r in records])), 1),
    }


def simulate(out: str | os.PathLike, scenes: int, network: str = "grid", seed: int = 0, *,
             city: str | None = None, workers: int = 1, progress: Callable[[int], None] | None = None,
             run_scenes: int = 1000) -> Report:
    """Simulate an Argoverse 1.1-format forecasting dataset of ``scenes`` scenes into ``out``.

    ``network``: ``grid`` (5 x 5 junctions, 180 m blocks), ``spider`` (6 arms, 4 rings) or
    ``random`` (netgenerate ``--rand``; its geometry depends on ``seed``). ``city``: the
    CITY_NAME and map name (letters and digits; default ``SUMOGRID``, ``SUMOSPIDER``,
    ``SUMORAND<seed>``). ``workers``: simulation runs in parallel processes. ``progress`` is
    called with the number of scenes handled (written or skipped) as they finish.
    ``run_scenes``: scenes drawn from each simulation run (its length follows: about
    ``run_scenes / 4`` recorded seconds, 30 at least, after a 60 s warm-up); smaller runs cost
    more warm-up per scene but give more independent traffic; it is part of what defines the data.

    Returns a :class:`~svgkit.files.Report` of the scene files (``done``: written, ``skipped``:
    existing files, ``failed``: runs that failed, with SUMO's message); ``report.stats`` holds
    the dataset statistics also written to ``simulation.json``. Raises
    :class:`SumoNotInstalledError` without SUMO, :class:`~svgkit.errors.InputError` when ``out``
    holds a dataset made with other parameters, ValueError for bad arguments.
    """
    if network not in NETWORKS:
        raise ValueError(f"network must be one of {', '.join(NETWORKS)}, not {network!r}")
    if not isinstance(scenes, int) or scenes < 1:
        raise ValueError(f"scenes must be a positive integer, not {scenes!r}")
    if not isinstance(run_scenes, int) or run_scenes < 1:
        raise ValueError(f"run_scenes must be a positive integer, not {run_scenes!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, not {workers!r}")
    if not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    spec = NETWORKS[network]
    city = city if city is not None else spec.city + (str(seed) if spec.seeded else "")
    if not _CITY.fullmatch(city):
        raise ValueError(f"city must be letters and digits only (it is part of the map file name), not {city!r}")
    sumo = find_sumo()
    out = Path(out)
    check_output_folder(out)  # a file in the way or a read-only folder: say so before simulating
    params = {"network": network, "seed": seed, "city": city, "run_scenes": run_scenes,
              "format_version": FORMAT_VERSION, "sumo_version": sumo.version}
    manifest = out / "simulation.json"
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())["parameters"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise InputError(f"{manifest}: unreadable ({e}); use an empty folder") from None
        diff = {k: (old.get(k), v) for k, v in params.items() if old.get(k) != v}
        if diff:
            what = ", ".join(f"{k} {a!r} (asked {b!r})" for k, (a, b) in diff.items())
            raise InputError(f"{out}: holds a dataset made with other parameters: {what}; use another folder")

    runs = math.ceil(scenes / run_scenes)
    report = Report(verb="written")
    # The network, its vector map and the vehicle types: built once, shared by every run.
    sumo_dir = out / "sumo"
    net_file = sumo_dir / f"{network}.net.xml"
    vtypes_file = sumo_dir / "vtypes.add.xml"
    map_file = out / "map_files" / f"pruned_argoverse_{city}_{spec.map_id}_vector_map.xml"
    with tempfile.TemporaryDirectory(prefix="svgkit-sumo-net-") as tmp:
        built = build_network(spec, seed, Path(tmp), sumo)
        net_text = built.read_text()
        if not net_file.exists() or net_file.read_text() != net_text:
            write_atomic(net_file, net_text)
    if not vtypes_file.exists() or vtypes_file.read_text() != VTYPES:
        write_atomic(vtypes_file, VTYPES)
    map_xml, lane_ids, counts = vector_map(net_file, sumo)
    if not map_file.exists():
        write_atomic(map_file, map_xml)
    if not (sumo_dir / "lane_ids.json").exists():
        write_atomic(sumo_dir / "lane_ids.json", json.dumps(lane_ids, indent=0, sort_keys=True) + "\n")
    info = {"generator": "svgkit.datasets.sumo", "format": "Argoverse 1.1 motion forecasting",
            "parameters": params, "scenes": scenes}

    # What a worker killed mid-write (no clean-up possible) left of this dataset's files.
    outputs = [*(_scene_path(out, s) for s in range(1, scenes + 1)), *(_run_meta_path(out, k) for k in range(runs))]
    remove_temporaries(outputs)
    jobs = []
    records: dict[int, dict] = {}
    for k in range(runs):
        n_write = min(run_scenes, scenes - k * run_scenes)
        seqs = range(k * run_scenes + 1, k * run_scenes + n_write + 1)
        meta = _run_meta_path(out, k)
        if meta.exists() and all(_scene_path(out, s).exists() for s in seqs):
            try:
                records[k] = json.loads(meta.read_text())
                report.skipped.extend((str(_scene_path(out, s)), "exists") for s in seqs)
                if progress is not None:
                    progress(len(seqs))
                continue
            except (OSError, ValueError):
                pass
        jobs.append(RunJob(str(out), k, seed, network, city, str(net_file.resolve()),
                           str(vtypes_file.resolve()), run_scenes, n_write))
    if jobs:  # state the parameters first: an interrupted job is resumed only with the same ones
        write_atomic(manifest, json.dumps({**info, "complete": False}, indent=1) + "\n")

    def finished(res: dict) -> None:
        records[res["run"]] = res["record"]
        report.done.extend(res["written"])
        report.skipped.extend((p, "exists") for p in res["skipped"])

    def failed(job: RunJob, msg: str) -> None:
        first, last = job.run * run_scenes + 1, job.run * run_scenes + job.write
        report.failed.append((f"run {job.run} (scenes {first}-{last})", msg))

    # Every run's temporary folder goes inside one of this call's own, which goes when the call
    # ends however it ends: a worker the pool had to kill cannot remove its folder itself.
    # (A killed worker's SUMO may still be dying as it goes: then what it writes stays in /tmp.)
    with tempfile.TemporaryDirectory(prefix="svgkit-sumo-runs-", ignore_cleanup_errors=True) as scratch:
        jobs = [replace(job, scratch=scratch) for job in jobs]
        if workers == 1 or len(jobs) <= 1:
            for job in jobs:
                try:
                    finished(run_simulation(job, progress))
                except Exception as e:  # one failed run never stops the others
                    failed(job, _failure_message(e))
        else:
            # Workers ignore Ctrl-C (and so do their SUMO processes); the parent terminates them,
            # which kills SUMO and removes the temporary files (svgkit.files.worker_pool). A
            # worker it had to kill takes its SUMO with it (run_tool); its files go with the
            # scratch folder and remove_temporaries.
            try:
                with worker_pool(min(workers, len(jobs)), method="spawn") as pool:
                    for job, res, msg in pool.imap_unordered(_run_in_worker, jobs):
                        if res is None:
                            failed(job, msg)
                            continue
                        finished(res)
                        if progress is not None:
                            progress(len(res["written"]) + len(res["skipped"]))
            except BaseException:
                remove_temporaries(outputs)
                raise
    report.done.sort(key=lambda p: int(Path(p).stem))
    report.skipped.sort(key=lambda s: int(Path(s[0]).stem))

    produced = [r for k in sorted(records) for r in records[k]["scenes"] if r["seq_id"] <= scenes]
    stats = _summary(produced)
    warmup, collect = run_seconds(run_scenes)
    full = {
        **info, "complete": not report.failed,
        "network": {"kind": network, "file": f"sumo/{net_file.name}",
                    "map_file": f"map_files/{map_file.name}", "city": city, "map_id": spec.map_id,
                    "netgenerate": [*spec.netgenerate, *NETGENERATE_COMMON, "--seed", str(seed if spec.seeded else 0)],
                    "traffic_lights_at": "a seeded half of the intersections (netgenerate --tls.set)",
                    **counts},
        "traffic": {"vehicle_types": f"sumo/{vtypes_file.name}", "departure_period": spec.period,
                    "binomial": 4, "initial_vehicles": spec.initial, "fringe_factor": spec.fringe_factor,
                    "min_trip_distance": 300, "step_length": 1 / HZ, "lane_change_duration": 3,
                    "warmup_seconds": warmup, "recorded_seconds_per_run": collect},
        "frames": {"rate_hz": HZ, "observed": OBSERVED, "future": FRAMES - OBSERVED,
                   "timestamp": f"{EPOCH} + {RUN_OFFSET} * run + simulation time (s)"},
        "runs": [{"run": k, "scenes": [k * run_scenes + 1, min((k + 1) * run_scenes, scenes)],
                  "seeds": records[k]["seeds"], "candidate_windows": records[k]["candidate_windows"],
                  "sumo_statistics": records[k]["sumo_statistics"]} for k in sorted(records)],
        "failed_runs": [list(f) for f in report.failed],
        "selection": SELECTION,
        "stats": stats,
    }
    write_atomic(manifest, json.dumps(full, indent=1) + "\n")
    report.stats = stats  # type: ignore[attr-defined]
    return report
