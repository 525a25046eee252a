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
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ...files import Report, worker_pool
from ...errors import InputError, SvgkitError, UnsupportedError, printable
from ...files import write_atomic

FORMAT_VERSION = 1          # bump when the same arguments would give different files
HZ = 10                     # frames per second (SUMO --step-length 0.1)
FRAMES, OBSERVED = 50, 20   # 5 s scenes: 2 s observed, 3 s future
EPOCH = 315_970_000.0       # TIMESTAMP = EPOCH + RUN_OFFSET * run + simulation time (like AV1's)
RUN_OFFSET = 100_000.0
RADIUS = 100.0              # OTHERS within this distance (m) of the agent
AV_MAX_DISTANCE = 50.0      # the AV is at most this far from the agent at the last observed frame
WARMUP = 60.0               # simulated seconds before recording (an initial population fills the net)
MIN_COLLECT = 30.0          # recorded seconds per run, at least
SCENES_PER_SECOND = 4.0     # scenes drawn per recorded simulation second (sets the run length)
STRIDE = 5                  # candidate window starts every 0.5 s
TURN_DEGREES = 30.0         # heading change over the future that counts as a turn
SPEED_CHANGE = 3.0          # |speed change| (m/s) over the future that counts as one
MIN_PATH = 10.0             # the agent moves at least this far (m) over the 5 s
MAX_STEP = 5.0              # a larger jump in 0.1 s (a teleport) splits a track
SMOOTHING = 3.0             # Gaussian sigma (frames) over positions: rounds polyline corners and
                            # SUMO's constant-rate lateral moves, as a tracker's output would be
QUOTAS = (("turn", 0.40), ("lane_change", 0.25), ("speed_change", 0.20), ("other", 0.15))
MIN_SUMO = (1, 24)          # the first release that writes its outputs as CSV (--output.format)
INSTALL_HINT = "install the sumo extra: pip install 'svgnet[sumo]' (the eclipse-sumo wheel) or set SUMO_HOME"

_CITY = re.compile(r"[A-Za-z0-9]+")

# Vehicle types: a passenger-car mix with a little spread in speed, acceleration and lane-change
# eagerness. SUMO draws each vehicle's type and speed factor from its seeded generator.
VTYPES = """<additional>
    <vTypeDistribution id="mix">
        <vType id="car" probability="0.60" accel="2.6" decel="4.5" sigma="0.5" length="4.6" minGap="2.5" speedFactor="normc(1.0,0.1,0.6,1.4)" lcSpeedGain="1.0"/>
        <vType id="sporty" probability="0.20" accel="3.4" decel="5.0" sigma="0.4" length="4.3" minGap="2.0" speedFactor="normc(1.12,0.08,0.6,1.4)" lcSpeedGain="2.0" lcAssertive="1.5"/>
        <vType id="calm" probability="0.15" accel="1.8" decel="4.0" sigma="0.6" length="5.0" minGap="3.0" speedFactor="normc(0.9,0.08,0.6,1.4)" lcSpeedGain="0.6"/>
        <vType id="van" probability="0.05" accel="1.6" decel="4.0" sigma="0.5" length="7.0" minGap="3.0" maxSpeed="25" speedFactor="normc(0.92,0.06,0.6,1.4)"/>
    </vTypeDistribution>
</additional>
"""


@dataclass(frozen=True)
class Network:
    """One kind of network: how netgenerate builds it and how much traffic it gets."""

    name: str
    city: str                       # default CITY_NAME (the random network adds the seed)
    map_id: int
    netgenerate: tuple[str, ...]
    seeded: bool                    # the geometry depends on the seed (only the random network)
    period: float                   # mean seconds between departures (randomTrips -p)
    initial: int                    # vehicles placed on the network at t = 0
    fringe_factor: float


_COMMON = ("-L", "2", "--turn-lanes", "1", "--turn-lanes.length", "40", "--no-turnarounds",
           "--junctions.internal-link-detail", "20", "--default.junctions.radius", "8",
           "--junctions.limit-turn-speed", "3.5",
           "--default.speed", "13.89", "--tls.default-type", "actuated")

NETWORKS: dict[str, Network] = {
    "grid": Network("grid", "SUMOGRID", 10001,
                    ("--grid", "--grid.number", "5", "--grid.length", "180", "--grid.attach-length", "100"),
                    seeded=False, period=0.7, initial=150, fringe_factor=5.0),
    "spider": Network("spider", "SUMOSPIDER", 10002,
                      ("--spider", "--spider.arm-number", "6", "--spider.circle-number", "4",
                       "--spider.space-radius", "130", "--spider.omit-center"),
                      seeded=False, period=0.6, initial=150, fringe_factor=5.0),
    "random": Network("random", "SUMORAND", 10003,
                      ("--rand", "--rand.iterations", "40", "--rand.min-distance", "120",
                       "--rand.max-distance", "220", "--rand.min-angle", "45", "--rand.connectivity", "0.95",
                       "--rand.neighbor-dist5", "0", "--rand.neighbor-dist6", "0"),
                      seeded=True, period=0.8, initial=150, fringe_factor=3.0),
}


class SumoNotInstalledError(UnsupportedError):
    """SUMO (its binaries and tools) cannot be found."""


class SimulationError(SvgkitError):
    """A SUMO tool failed; the message holds the end of its error output."""


# --------------------------------------------------------------------------------------------
# Finding SUMO


@dataclass(frozen=True)
class Sumo:
    home: Path
    version: str

    def bin(self, name: str) -> str:
        return str(self.home / "bin" / name)

    @property
    def tools(self) -> Path:
        return self.home / "tools"

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["SUMO_HOME"] = str(self.home)
        return env


def find_sumo() -> Sumo:
    """The ``eclipse-sumo`` wheel, else ``$SUMO_HOME``. Raises :class:`SumoNotInstalledError`."""
    home: Path | None = None
    version = ""
    try:
        import sumo  # the eclipse-sumo wheel: binaries in sumo/bin, tools in sumo/tools

        home = Path(sumo.SUMO_HOME)
        version = str(getattr(sumo, "__version__", ""))
    except ImportError:
        if os.environ.get("SUMO_HOME"):
            home = Path(os.environ["SUMO_HOME"])
    if home is None or not (home / "bin" / "sumo").exists() or not (home / "tools" / "randomTrips.py").exists():
        where = f" (looked in {home})" if home is not None else ""
        raise SumoNotInstalledError(f"SUMO is not installed{where}: {INSTALL_HINT}")
    if not version or version == "0.0.0":
        out = subprocess.run([str(home / "bin" / "sumo"), "--version"], capture_output=True, text=True)
        m = re.search(r"sumo (?:Version )?v?(\S+)", out.stdout)
        version = m.group(1) if m else "unknown"
    parts = re.match(r"(\d+)\.(\d+)", version)
    if parts and (int(parts.group(1)), int(parts.group(2))) < MIN_SUMO:
        raise SumoNotInstalledError(f"SUMO {version} in {home} is too old: this needs {MIN_SUMO[0]}.{MIN_SUMO[1]} "
                                    f"or newer (CSV outputs); {INSTALL_HINT}")
    return Sumo(home, version)


def _sumolib(sumo: Sumo):
    """Import sumolib: an installed one, else the copy in SUMO's tools folder."""
    try:
        import sumolib  # noqa: F401
        import sumolib.net
    except ImportError:
        sys.path.append(str(sumo.tools))
        try:
            import sumolib  # noqa: F401
            import sumolib.net
        except ImportError as e:
            raise SumoNotInstalledError(f"sumolib not found in {sumo.tools}: {INSTALL_HINT}") from e
        finally:
            sys.path.remove(str(sumo.tools))
    return sumolib


def _run_tool(cmd: list[str], sumo: Sumo, cwd: Path, what: str) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, cwd=cwd, env=sumo.env(), capture_output=True, text=True)
    if out.returncode != 0:
        tail = "\n".join((out.stderr or out.stdout).strip().splitlines()[-8:])
        raise SimulationError(f"{what} failed (exit {out.returncode}): {tail}")
    return out


def _seeds(seed: int, *key: int, n: int = 1) -> list[int]:
    """Independent non-negative 31-bit seeds derived from ``seed`` and ``key``."""
    state = np.random.SeedSequence([seed % 2**32, *key]).generate_state(n)
    return [int(s) % 2**31 for s in state]


# --------------------------------------------------------------------------------------------
# The network and its Argoverse vector map


def _strip_header(xml: str) -> str:
    """Drop SUMO's leading comment (generation date, temporary paths) so files are reproducible."""
    return re.sub(r"^(<\?xml[^>]*\?>\s*)<!--.*?-->\s*", r"\1", xml, count=1, flags=re.S)


def _intersections(net) -> list:
    """Junctions where three or more edges come in or go out (not turn-lane splits or dead ends)."""
    return [n for n in net.getNodes()
            if n.getType() != "internal" and max(len(n.getIncoming()), len(n.getOutgoing())) >= 3]


def build_network(spec: Network, seed: int, folder: Path, sumo: Sumo) -> Path:
    """Run netgenerate twice (the second time with traffic lights at a seeded half of the
    intersections) into ``folder``; returns the ``.net.xml`` (header comment removed)."""
    sumolib = _sumolib(sumo)
    net_seed = seed if spec.seeded else 0
    base = [sumo.bin("netgenerate"), *spec.netgenerate, *_COMMON, "--seed", str(net_seed),
            "--xml-validation", "never"]
    first = folder / "pass1.net.xml"
    _run_tool([*base, "-o", str(first)], sumo, folder, "netgenerate")
    net = sumolib.net.readNet(str(first))
    ids = sorted(n.getID() for n in _intersections(net))
    rng = np.random.default_rng(_seeds(net_seed, 7)[0])
    tls = sorted(rng.choice(ids, size=max(1, round(len(ids) / 2)), replace=False).tolist()) if ids else []
    final = folder / f"{spec.name}.net.xml"
    cmd = [*base, "-o", str(final)]
    if tls:
        cmd += ["--tls.set", ",".join(tls)]
    _run_tool(cmd, sumo, folder, "netgenerate")
    final.write_text(_strip_header(final.read_text()))
    first.unlink()
    return final


_TURN = {"l": "LEFT", "L": "LEFT", "r": "RIGHT", "R": "RIGHT"}


def vector_map(net_path: Path, sumo: Sumo) -> tuple[str, dict[str, int], dict]:
    """The Argoverse 1 vector-map XML for a SUMO network, the SUMO lane -> lane_id table, counts.

    One ``way`` per lane of a normal edge and per internal (junction) lane, its centerline the
    lane's SUMO shape. ``turn_direction`` comes from the connection an internal lane belongs to
    (SUMO ``dir`` l/L -> LEFT, r/R -> RIGHT, else NONE), ``is_intersection`` marks the internal
    lanes of junctions where three or more edges meet, ``has_traffic_control`` the lanes whose
    connections a traffic light controls (the approach lane and the junction lanes), neighbours
    are the lanes of the same edge (index + 1 is the left one), predecessors and successors
    follow the connections (through the junction lanes).
    """
    sumolib = _sumolib(sumo)
    net = sumolib.net.readNet(str(net_path), withInternal=True)
    lanes = [lane for edge in net.getEdges(withInternal=True) for lane in edge.getLanes()]
    lanes.sort(key=lambda lane: (lane.getEdge().getFunction() == "internal", lane.getID()))
    ids = {lane.getID(): 1_000_000 + i for i, lane in enumerate(lanes)}
    crossing = {n.getID() for n in _intersections(net)}

    turn: dict[str, str] = {}
    controlled: set[str] = set()
    succ: dict[str, list[int]] = {k: [] for k in ids}
    pred: dict[str, list[int]] = {k: [] for k in ids}
    for lane in lanes:
        lid = lane.getID()
        for c in lane.getOutgoing():
            nxt = c.getViaLaneID() or c.getToLane().getID()
            if nxt not in ids:
                continue
            if ids[nxt] not in succ[lid]:
                succ[lid].append(ids[nxt])
            if ids[lid] not in pred[nxt]:
                pred[nxt].append(ids[lid])
            if lid.startswith(":"):
                continue
            # Follow the connection through its junction lanes: they share its direction and light.
            if c.getTLSID():
                controlled.add(lid)
            via, seen = c.getViaLaneID(), set()
            while via and via in ids and via not in seen:
                seen.add(via)
                turn[via] = _TURN.get(c.getDirection(), "NONE")
                if c.getTLSID():
                    controlled.add(via)
                outs = net.getLane(via).getOutgoing()
                via = outs[0].getViaLaneID() if outs else ""

    def junction_of(lane_id: str) -> str:
        return lane_id[1:].rsplit("_", 2)[0]

    lines = ['<?xml version="1.0" ?>', "<ArgoverseVectorMap>"]
    node = 0
    ways: list[str] = []
    counts = {"lanes": 0, "junction_lanes": 0, "intersection_lanes": 0, "traffic_controlled_lanes": 0,
              "left_turn_lanes": 0, "right_turn_lanes": 0}
    for lane in lanes:
        lid = lane.getID()
        internal = lid.startswith(":")
        refs = []
        for x, y in lane.getShape():
            lines.append(f'  <node id="{node}" x="{float(x)!r}" y="{float(y)!r}"/>')
            refs.append(node)
            node += 1
        edge_lanes = lane.getEdge().getLanes()
        i = lane.getIndex()
        left = ids[edge_lanes[i + 1].getID()] if i + 1 < len(edge_lanes) else None
        right = ids[edge_lanes[i - 1].getID()] if i > 0 else None
        is_int = internal and junction_of(lid) in crossing
        td = turn.get(lid, "NONE")
        w = [f'  <way lane_id="{ids[lid]}">',
             f'    <tag k="has_traffic_control" v="{lid in controlled}"/>',
             f'    <tag k="turn_direction" v="{td}"/>',
             f'    <tag k="is_intersection" v="{is_int}"/>',
             f'    <tag k="l_neighbor_id" v="{left}"/>',
             f'    <tag k="r_neighbor_id" v="{right}"/>']
        w += [f'    <nd ref="{r}"/>' for r in refs]
        w += [f'    <tag k="predecessor" v="{p}"/>' for p in pred[lid]]
        w += [f'    <tag k="successor" v="{s}"/>' for s in succ[lid]]
        w.append("  </way>")
        ways.extend(w)
        counts["junction_lanes" if internal else "lanes"] += 1
        counts["intersection_lanes"] += is_int
        counts["traffic_controlled_lanes"] += lid in controlled
        counts["left_turn_lanes"] += td == "LEFT"
        counts["right_turn_lanes"] += td == "RIGHT"
    counts["intersections"] = len(crossing)
    counts["traffic_lights"] = len(net.getTrafficLights())
    lines.extend(ways)
    lines.append("</ArgoverseVectorMap>\n")
    return "\n".join(lines), ids, counts


# --------------------------------------------------------------------------------------------
# One simulation run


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
    s_init, s_main, s_sumo = _seeds(job.seed, job.run, n=3)
    script = sumo.tools / "randomTrips.py"
    # (no -a: the vehicle types are all passenger cars, the default duarouter validates with)
    rt = [sys.executable, str(script), "-n", job.net_file, "--validate", "--min-distance", "300"]
    if '"--threads"' in script.read_text():   # SUMO >= 1.21 routes with half the CPUs unless told
        rt += ["--threads", "1"]
    _run_tool([*rt, "-o", "initial.trips.xml", "--seed", str(s_init), "-b", "0", "-e", "1",
               "-p", repr(1.0 / spec.initial), "--prefix", "1000000", "--random-departpos",
               "--trip-attributes", 'type="mix" departLane="free" departSpeed="desired"'],
              sumo, folder, "randomTrips.py")
    _run_tool([*rt, "-o", "flow.trips.xml", "--seed", str(s_main), "-b", "0", "-e", repr(end),
               "-p", repr(spec.period), "--binomial", "4", "--fringe-factor", repr(spec.fringe_factor),
               "--trip-attributes", 'type="mix" departLane="best" departSpeed="max"'],
              sumo, folder, "randomTrips.py")
    _run_tool([sumo.bin("sumo"), "-n", job.net_file, "-r", "initial.trips.xml,flow.trips.xml",
               "-a", job.vtypes_file, "--step-length", "0.1", "--seed", str(s_sumo),
               "--begin", "0", "--end", repr(end), "--lanechange.duration", "3",
               "--time-to-teleport", "120", "--ignore-route-errors", "true",
               "--fcd-output", "fcd.csv", "--fcd-output.attributes", "x,y,angle,speed",
               "--device.fcd.begin", repr(warmup), "--lanechange-output", "lanechanges.csv",
               "--statistic-output", "statistics.xml", "--precision", "4",
               "--no-step-log", "true", "--no-warnings", "true", "--duration-log.statistics", "true",
               "--xml-validation", "never"],
              sumo, folder, "sumo")
    return _read_fcd(folder / "fcd.csv"), _read_lane_changes(folder / "lanechanges.csv"), \
        _read_statistics(folder / "statistics.xml")


def _read_fcd(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        header = fh.readline().strip().split(";")
    want = {"timestep_time": "t", "vehicle_id": "vid", "vehicle_x": "x", "vehicle_y": "y",
            "vehicle_angle": "angle", "vehicle_speed": "speed"}
    missing = [c for c in want if c not in header]
    if missing:
        raise SimulationError(f"{path}: FCD output without columns {', '.join(missing)}")
    cols = [header.index(c) for c in want]
    try:
        data = np.loadtxt(path, delimiter=";", skiprows=1, usecols=cols, dtype=np.float64, ndmin=2)
    except ValueError:  # a step without vehicles writes a row of empty fields: read them as NaN
        data = np.genfromtxt(path, delimiter=";", skip_header=1, usecols=cols, dtype=np.float64)
        data = np.atleast_2d(data)
    data = data[np.isfinite(data).all(axis=1)] if data.size else np.zeros((0, len(cols)))
    out = {name: data[:, i] for i, name in enumerate(want.values())}
    out["frame"] = np.rint(out.pop("t") * HZ).astype(np.int64)
    out["vid"] = out["vid"].astype(np.int64)
    return out


def _read_lane_changes(path: Path) -> dict[int, np.ndarray]:
    import csv

    by_vehicle: dict[int, list[int]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh, delimiter=";"):
            try:
                vid, t = int(row["change_id"]), float(row["change_time"])
            except (KeyError, TypeError, ValueError):
                continue
            by_vehicle.setdefault(vid, []).append(round(t * HZ))
    return {k: np.array(sorted(v), dtype=np.int64) for k, v in by_vehicle.items()}


def _read_statistics(path: Path) -> dict:
    """The deterministic parts of SUMO's statistic output (no wall-clock performance data)."""
    from lxml import etree

    root = etree.parse(str(path)).getroot()
    keep = {"vehicles": ("loaded", "inserted", "running", "waiting"),
            "teleports": ("total", "jam", "yield", "wrongLane"),
            "safety": ("collisions", "emergencyStops", "emergencyBraking"),
            "vehicleTripStatistics": ("count", "routeLength", "speed", "duration", "waitingTime", "timeLoss")}
    out: dict[str, dict[str, float]] = {}
    for tag, attrs in keep.items():
        el = root.find(tag)
        if el is not None:
            out[tag] = {a: float(el.get(a)) for a in attrs if el.get(a) is not None}
    return out


def _smooth(v: np.ndarray, first: np.ndarray, last: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of ``v`` within each continuous track (rows ``first[i]..last[i]``),
    with point reflection at the track ends so that motion at constant velocity is unchanged."""
    if sigma <= 0 or not len(v):
        return v
    half = int(math.ceil(3 * sigma))
    w = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    w /= w.sum()
    i = np.arange(len(v))
    out = np.zeros_like(v)
    for k, wk in zip(range(-half, half + 1), w):
        j = i + k
        lo, hi = j < first, j > last
        jr = np.where(lo, 2 * first - j, np.where(hi, 2 * last - j, j))
        jr = np.clip(jr, first, last)      # tracks shorter than the kernel
        anchor = np.where(lo, first, last)
        val = np.where(lo | hi, 2 * v[anchor] - v[jr], v[jr])
        out += wk * val
    return out


@dataclass
class _Tracks:
    """FCD rows sorted by vehicle then frame (positions smoothed), and an index by frame.

    A *segment* is a stretch of one vehicle's rows without a missing frame or a jump (teleport).
    """

    vid: np.ndarray
    frame: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    seg_first: np.ndarray     # per row: the first row of its segment
    seg_last: np.ndarray      # per row: the last row of its segment
    by_frame: np.ndarray      # row indices sorted by frame, then vehicle
    frame_start: np.ndarray   # by_frame[frame_start[f - f_min]:frame_start[f - f_min + 1]] are frame f
    f_min: int

    @classmethod
    def of(cls, fcd: dict[str, np.ndarray], sigma: float = SMOOTHING) -> _Tracks:
        order = np.lexsort((fcd["frame"], fcd["vid"]))
        c = {k: v[order] for k, v in fcd.items()}
        n = len(c["vid"])
        step = np.hypot(np.diff(c["x"]), np.diff(c["y"]))
        cont = (c["vid"][1:] == c["vid"][:-1]) & (np.diff(c["frame"]) == 1) & (step < MAX_STEP)
        breaks = np.flatnonzero(~cont)
        seg = np.concatenate([[0], np.cumsum(~cont)]) if n else np.zeros(0, np.int64)
        firsts = np.concatenate([[0], breaks + 1]) if n else np.zeros(0, np.int64)
        lasts = np.concatenate([breaks, [n - 1]]) if n else np.zeros(0, np.int64)
        seg_first, seg_last = firsts[seg], lasts[seg]
        x = _smooth(c["x"], seg_first, seg_last, sigma)
        y = _smooth(c["y"], seg_first, seg_last, sigma)
        by_frame = np.lexsort((c["vid"], c["frame"]))
        f = c["frame"][by_frame]
        f_min = int(f[0]) if n else 0
        f_max = int(f[-1]) if n else -1
        starts = np.searchsorted(f, np.arange(f_min, f_max + 2))
        return cls(c["vid"], c["frame"], x, y, c["angle"], c["speed"], seg_first, seg_last,
                   by_frame, starts, f_min)

    def rows_between(self, f0: int, f1: int) -> np.ndarray:
        """Row indices of frames f0 .. f1 - 1, by frame."""
        a = np.clip(f0 - self.f_min, 0, len(self.frame_start) - 1)
        b = np.clip(f1 - self.f_min, 0, len(self.frame_start) - 1)
        return self.by_frame[self.frame_start[a]:self.frame_start[b]]


def _candidates(tr: _Tracks, lane_changes: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
    """Every 5 s window (start every 0.5 s) inside one segment of a vehicle's track, with features."""
    n = len(tr.vid)
    offset = np.arange(n) - tr.seg_first
    start = np.flatnonzero((offset % STRIDE == 0) & (tr.seg_last - np.arange(n) >= FRAMES - 1))
    if not len(start):
        return {"start": start}
    i18, i19, i49 = start + OBSERVED - 2, start + OBSERVED - 1, start + FRAMES - 1
    path = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(tr.x), np.diff(tr.y)))])
    travelled = path[i49] - path[start]
    dtheta = (tr.angle[i49] - tr.angle[i19] + 180.0) % 360.0 - 180.0   # SUMO: degrees, clockwise
    dv = tr.speed[i49] - tr.speed[i19]
    vx, vy = tr.x[i19] - tr.x[i18], tr.y[i19] - tr.y[i18]
    horizon = FRAMES - OBSERVED
    cv_fde = np.hypot(tr.x[i19] + horizon * vx - tr.x[i49], tr.y[i19] + horizon * vy - tr.y[i49])
    # a lane change in the future: SUMO logged one for this vehicle in frames (f19, f49]
    big = np.int64(1) << 32
    events = np.sort(np.concatenate([np.int64(v) * big + f for v, f in lane_changes.items()]
                                    or [np.zeros(0, np.int64)]))
    key = tr.vid[start] * big
    lc = np.searchsorted(events, key + tr.frame[i49], side="right") > \
        np.searchsorted(events, key + tr.frame[i19], side="right")
    turn = np.abs(dtheta) >= TURN_DEGREES
    speed = np.abs(dv) >= SPEED_CHANGE
    category = np.where(turn, 0, np.where(lc, 1, np.where(speed, 2, 3)))
    keep = travelled >= MIN_PATH
    return {"start": start[keep], "category": category[keep], "dtheta": dtheta[keep], "dv": dv[keep],
            "cv_fde": cv_fde[keep], "lane_change": lc[keep], "travelled": travelled[keep]}


def _scene_rows(tr: _Tracks, i0: int) -> tuple[int, np.ndarray, np.ndarray] | None:
    """(AV vehicle, row indices, roles) of the scene whose agent window starts at row ``i0``;
    None when no vehicle qualifies as the AV."""
    agent = int(tr.vid[i0])
    f0 = int(tr.frame[i0])
    rows = tr.rows_between(f0, f0 + FRAMES)
    rel = tr.frame[rows] - f0
    d = np.hypot(tr.x[rows] - tr.x[i0 + rel], tr.y[rows] - tr.y[i0 + rel])
    vids = tr.vid[rows]
    u, counts = np.unique(vids, return_counts=True)
    full = set(u[counts == FRAMES].tolist()) - {agent}
    at_obs = (rel == OBSERVED - 1) & np.isin(vids, list(full)) & (d <= AV_MAX_DISTANCE)
    if not at_obs.any():
        return None
    cand = np.flatnonzero(at_obs)
    best = cand[np.lexsort((vids[cand], d[cand]))[0]]   # nearest; ties by vehicle id
    av = int(vids[best])
    role = np.where(vids == agent, 0, np.where(vids == av, 1, 2))
    keep = (role < 2) | (d <= RADIUS)
    rows, role = rows[keep], role[keep]
    order = np.lexsort((tr.vid[rows], role, tr.frame[rows]))
    return av, rows[order], role[order]


_ROLE_NAMES = ("AGENT", "AV", "OTHERS")


def _scene_csv(tr: _Tracks, rows: np.ndarray, roles: np.ndarray, city: str, run: int) -> str:
    base = EPOCH + RUN_OFFSET * run
    ts = {int(f): f"{base + f / HZ:.1f}" for f in np.unique(tr.frame[rows])}
    tid = {int(v): f"00000000-0000-0000-0000-{int(v):012d}" for v in np.unique(tr.vid[rows])}
    lines = ["TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME"]
    for f, v, r, x, y in zip(tr.frame[rows].tolist(), tr.vid[rows].tolist(), roles.tolist(),
                             tr.x[rows].tolist(), tr.y[rows].tolist()):
        lines.append(f"{ts[f]},{tid[v]},{_ROLE_NAMES[r]},{x:.6f},{y:.6f},{city}")
    return "\n".join(lines) + "\n"


def _select(tr: _Tracks, cand: dict[str, np.ndarray], count: int, rng: np.random.Generator) -> list[dict]:
    """Draw ``count`` scenes: category quotas, random order within a category, one vehicle's
    windows never overlapping, an AV required. Returns scene records in a random order."""
    chosen: list[dict] = []
    used: dict[int, list[int]] = {}
    tried: set[int] = set()
    n_cat = len(QUOTAS)
    order = [rng.permutation(np.flatnonzero(cand["category"] == c)) for c in range(n_cat)] \
        if len(cand["start"]) else [np.zeros(0, np.int64)] * n_cat
    targets = [int(round(count * share)) for _, share in QUOTAS]
    targets[-1] = count - sum(targets[:-1])

    def take(j: int) -> bool:
        i0 = int(cand["start"][j])
        v, f0 = int(tr.vid[i0]), int(tr.frame[i0])
        if any(abs(f0 - g) < FRAMES for g in used.get(v, ())):
            return False
        got = _scene_rows(tr, i0)
        if got is None:
            return False
        av, rows, roles = got
        used.setdefault(v, []).append(f0)
        chosen.append({"j": j, "i0": i0, "agent": v, "av": av, "f0": f0, "rows": rows, "roles": roles})
        return True

    carry = 0
    for c in range(n_cat):        # a category short of candidates passes its quota on
        want, got = targets[c] + carry, 0
        for j in order[c]:
            if got >= want:
                break
            tried.add(int(j))
            got += take(int(j))
        carry = want - got
    if carry:                     # still short: anything left, in a random order
        for j in rng.permutation(len(cand["start"])):
            if carry <= 0:
                break
            if int(j) not in tried:
                carry -= take(int(j))
    perm = rng.permutation(len(chosen))
    return [chosen[i] for i in perm]


def run_simulation(job: RunJob, progress: Callable[[int], None] | None = None) -> dict:
    """Simulate one run and write its scene files (skipping existing ones) and its JSON record.

    Returns ``{"run", "written": [paths], "skipped": [paths], "record": {...}}``.
    """
    sumo = find_sumo()
    out = Path(job.out)
    first_seq = job.run * job.run_scenes + 1
    with tempfile.TemporaryDirectory(prefix=f"svgkit-sumo-{job.run}-") as tmp:
        fcd, lane_changes, stats = _simulate_run(job, sumo, Path(tmp))
    tr = _Tracks.of(fcd)
    frames = max(1, int(tr.frame.max()) - int(tr.frame.min()) + 1) if len(tr.frame) else 1
    stats["recorded"] = {"vehicles_mean": round(len(tr.frame) / frames, 1),
                         "speed_mean": round(float(tr.speed.mean()), 3) if len(tr.speed) else 0.0,
                         "stopped_share": round(float((tr.speed < 0.5).mean()), 4) if len(tr.speed) else 0.0,
                         "lane_changes": int(sum(len(v) for v in lane_changes.values()))}
    cand = _candidates(tr, lane_changes)
    rng = np.random.default_rng(_seeds(job.seed, job.run, 1)[0])
    scenes = _select(tr, cand, job.run_scenes, rng)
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
            write_atomic(path, _scene_csv(tr, s["rows"], s["roles"], job.city, job.run))
            written.append(str(path))
        if progress is not None:
            progress(1)
    warmup, collect = run_seconds(job.run_scenes)
    record = {"run": job.run, "seeds": dict(zip(("initial_trips", "trips", "sumo"), _seeds(job.seed, job.run, n=3))),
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


SELECTION = (
    f"Candidate focal windows: every vehicle, {FRAMES} frames ({FRAMES // HZ} s at {HZ} Hz) starting every "
    f"{STRIDE / HZ} s inside its continuous track (a gap or a jump over {MAX_STEP} m in 0.1 s splits it), "
    f"travelling at least {MIN_PATH} m. Each is put in the first category it fits: 'turn' (|heading change| "
    f">= {TURN_DEGREES} deg between the last observed and the last future frame), 'lane_change' (SUMO "
    f"records a lane change in the {(FRAMES - OBSERVED) / HZ} s future), 'speed_change' (|speed change| >= "
    f"{SPEED_CHANGE} m/s over the future), 'other'. Per run, scenes are drawn in a seeded random order with "
    f"quotas " + ", ".join(f"{n} {int(s * 100)} %" for n, s in QUOTAS) + " (a category short of candidates "
    f"passes its quota on); a vehicle is never the agent of two overlapping windows; a window needs an AV: "
    f"the vehicle present in all {FRAMES} frames nearest to the agent at the last observed frame, within "
    f"{AV_MAX_DISTANCE} m. OTHERS: every other vehicle at the frames where it is within {RADIUS} m of the "
    f"agent. cv_fde: constant-velocity extrapolation from the last two observed positions, error at 3 s.")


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
    from ...files import check_output_folder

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

    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            try:
                finished(run_simulation(job, progress))
            except Exception as e:  # one failed run never stops the others
                failed(job, _failure_message(e))
    else:
        # Workers ignore Ctrl-C (and so do their SUMO processes); the parent terminates them,
        # which kills SUMO and removes the temporary files (svgkit.files.worker_pool).
        with worker_pool(min(workers, len(jobs)), method="spawn") as pool:
            for job, res, msg in pool.imap_unordered(_run_in_worker, jobs):
                if res is None:
                    failed(job, msg)
                    continue
                finished(res)
                if progress is not None:
                    progress(len(res["written"]) + len(res["skipped"]))
    report.done.sort(key=lambda p: int(Path(p).stem))
    report.skipped.sort(key=lambda s: int(Path(s[0]).stem))

    produced = [r for k in sorted(records) for r in records[k]["scenes"] if r["seq_id"] <= scenes]
    stats = _summary(produced)
    warmup, collect = run_seconds(run_scenes)
    full = {
        **info, "complete": not report.failed,
        "network": {"kind": network, "file": f"sumo/{net_file.name}",
                    "map_file": f"map_files/{map_file.name}", "city": city, "map_id": spec.map_id,
                    "netgenerate": [*spec.netgenerate, *_COMMON, "--seed", str(seed if spec.seeded else 0)],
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
