"""Argoverse 2 motion-forecasting scenarios -> svgkit scenes (scene format v1, :mod:`svgkit.scenes.scene`).

An Argoverse 2 scenario is a folder with ``scenario_<id>.parquet`` (every track, one row
per track and timestep, 10 Hz, timesteps 0-49 observed and 50-109 future) and
``log_map_archive_<id>.json`` (the local vector map). Both are in the city frame, metres.

- :func:`read_scenario` reads and checks the parquet (with pyarrow) into a :class:`Scenario`;
- :func:`read_map` reads a log map JSON into :class:`~svgkit.scenes.scene.MapElement` s;
- :func:`convert` builds the :class:`~svgkit.scenes.scene.Scene` of one scenario;
- :func:`find_scenarios` lists the scenarios of a folder tree with their maps.

Time: ``start_timestamp`` is nanoseconds (stored as float64 in the parquet); frame
``k`` is at ``start_timestamp / 1e9 + k / 10`` seconds, computed in that order in float64
(the Unix-epoch seconds keep about 0.1 microsecond resolution there).

Everything that is wrong with an input file raises :class:`svgkit.errors.InputError` with
a message that names the file and the problem. That includes a scenario whose future is cut
short (the focal track lacks some of timesteps 50-109): it would be evaluated at the wrong
horizon, so it is refused rather than converted with a misleading future.
"""

from __future__ import annotations

import json
import math
import os
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import require
from ..errors import InputError
from ..scenes.scene import MapElement, Scene, Track
from ..scenes.spatial import PolylineIndex

__all__ = ["Scenario", "read_scenario", "read_map", "convert", "find_scenarios",
           "OBSERVED_FRAMES", "FUTURE_FRAMES", "DATASET"]

DATASET = "argoverse2"
#: Timesteps 0..49 are the observation window (5 s at 10 Hz); 50.. are the future.
OBSERVED_FRAMES = 50
#: Timesteps 50..109 are the future (6 s); a scenario has all of them for the focal track, or none.
FUTURE_FRAMES = 60
#: Points of a centerline derived from the lane boundaries (av2's NUM_CENTERLINE_INTERP_PTS).
CENTERLINE_POINTS = 10

# Column -> kind; "float" accepts any integer or floating type.
_REQUIRED = {
    "observed": "bool", "track_id": "str", "object_type": "str", "timestep": "int",
    "position_x": "float", "position_y": "float", "heading": "float",
    "scenario_id": "str", "start_timestamp": "float", "focal_track_id": "str", "city": "str",
}
# Kept per track when present: which tracks are scored (0 fragment, 1 unscored, 2 scored, 3 focal).
_OPTIONAL = {"object_category": "int"}
_CONSTANT = ("scenario_id", "start_timestamp", "focal_track_id", "city")


@dataclass
class Scenario:
    """One checked Argoverse 2 scenario.

    Attributes
    ----------
    path : the parquet file.
    scenario_id, city, focal_track_id : from the parquet's constant columns.
    start_timestamp_ns : float, nanoseconds (Unix epoch), as stored (float64).
    frame_timestamps : (F,) float64 seconds, frame ``k`` at ``start_ns / 1e9 + k / 10``;
        F = last timestep + 1 (110 with the future, 50 without).
    tracks : in order of first appearance in the file; each sorted by timestep, ``xy``
        city frame (metres), ``timestamps`` seconds, ``observed`` its rows with
        ``observed`` True (they are its first rows: observed == timestep < 50 is checked),
        ``role`` focal / av (track ``"AV"``) / other, ``object_type`` the AV2 type string.
    origin : the focal track's position at timestep 49, city frame, metres.
    heading : the focal track's ``heading`` at timestep 49, radians, city frame, CCW from +x.
    has_future : the file has rows with timestep >= 50.
    """

    path: Path
    scenario_id: str
    city: str
    focal_track_id: str
    start_timestamp_ns: float
    frame_timestamps: np.ndarray
    tracks: list[Track]
    origin: tuple[float, float]
    heading: float
    has_future: bool


# -- the scenario parquet -------------------------------------------------------------------

def _kind_ok(typ, kind: str) -> bool:
    import pyarrow as pa

    if pa.types.is_dictionary(typ):
        typ = typ.value_type
    if kind == "bool":
        return pa.types.is_boolean(typ)
    if kind == "int":
        return pa.types.is_integer(typ)
    if kind == "float":
        return pa.types.is_integer(typ) or pa.types.is_floating(typ)
    return pa.types.is_string(typ) or pa.types.is_large_string(typ)


def _to_numpy(col, kind: str) -> np.ndarray:
    import pyarrow as pa

    if pa.types.is_dictionary(col.type):
        col = col.cast(col.type.value_type)
    a = col.to_numpy()
    if kind == "float":
        return a.astype(np.float64, copy=False)
    if kind == "int":
        return a.astype(np.int64, copy=False)
    if kind == "bool":
        return a.astype(bool, copy=False)
    return a  # object array of str


def read_scenario(path: str | os.PathLike) -> Scenario:
    """Read and check an Argoverse 2 scenario parquet.

    Parameters
    ----------
    path : ``scenario_<id>.parquet``.

    Returns
    -------
    Scenario : tracks in the city frame (metres), timestamps in seconds (see the module
        docstring for the conversion from the nanosecond ``start_timestamp``).

    Raises
    ------
    InputError
        Naming the file: it cannot be read, is empty, truncated or not a parquet file;
        required columns are missing (all are listed) or have the wrong type or nulls;
        positions are NaN or infinite; the scenario-level columns (scenario_id,
        start_timestamp, focal_track_id, city) are not constant; a track has a timestep
        twice or a negative one; ``observed`` disagrees with ``timestep < 50``; the focal
        track is missing, lacks one of the 50 observed frames or has no finite heading at
        timestep 49.
    """
    pq = require("pyarrow.parquet", "datasets")

    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    if size == 0:
        raise InputError(f"{path}: corrupt or not a parquet file: the file is empty")
    try:
        pf = pq.ParquetFile(path)
        names = pf.schema_arrow.names
        missing = [c for c in _REQUIRED if c not in names]
        if missing:
            raise InputError(f"{path}: missing columns {', '.join(missing)}")
        optional = [c for c in _OPTIONAL if c in names]
        table = pf.read(columns=list(_REQUIRED) + optional)
        if table.num_rows == 0:
            raise InputError(f"{path}: no rows")
        cols: dict[str, np.ndarray] = {}
        for c, kind in _REQUIRED.items():
            col = table.column(c)
            if not _kind_ok(col.type, kind):
                raise InputError(f"{path}: column {c} has type {col.type}, expected {kind}")
            if col.null_count:
                raise InputError(f"{path}: column {c} has {col.null_count} null values")
            cols[c] = _to_numpy(col, kind)
        for c in optional:
            col = table.column(c)
            if _kind_ok(col.type, _OPTIONAL[c]) and not col.null_count:
                cols[c] = _to_numpy(col, _OPTIONAL[c])
    except InputError:
        raise
    except Exception as e:  # noqa: BLE001 - pyarrow reports damaged files with many types
        # (ArrowInvalid, OSError, ArrowException on bad UTF-8...); all mean "cannot decode".
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"{path}: corrupt or not a parquet file: {reason}") from None

    if not np.isfinite(cols["start_timestamp"]).all():
        raise InputError(f"{path}: start_timestamp is NaN or infinite")
    for c in _CONSTANT:
        v = cols[c]
        if not (v == v[0]).all():
            raise InputError(f"{path}: column {c} is not constant ({len(set(v.tolist()))} different values)")
    scenario_id, city = str(cols["scenario_id"][0]), str(cols["city"][0])
    focal_id = str(cols["focal_track_id"][0])
    start_ns = float(cols["start_timestamp"][0])

    tid, step, obs = cols["track_id"], cols["timestep"], cols["observed"]
    xy = np.stack([cols["position_x"], cols["position_y"]], axis=1)
    heading = cols["heading"]

    bad = ~np.isfinite(xy).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{path}: {int(bad.sum())} rows with NaN or infinite positions "
                         f"(first: track {tid[i]}, timestep {step[i]})")
    if step.min() < 0:
        i = int(np.argmin(step))
        raise InputError(f"{path}: negative timestep {step[i]} (track {tid[i]})")
    wrong = obs != (step < OBSERVED_FRAMES)
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        raise InputError(f"{path}: observed disagrees with timestep < {OBSERVED_FRAMES} on "
                         f"{int(wrong.sum())} rows (first: track {tid[i]}, timestep {step[i]}, "
                         f"observed {bool(obs[i])})")

    # Group rows by track (in order of first appearance), each track by timestep.
    uniq, first, code = np.unique(tid, return_index=True, return_inverse=True)
    rank = np.empty(len(uniq), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(uniq))
    group = rank[code.reshape(-1)]
    order = np.lexsort((step, group))
    group, step_s, obs_s, xy_s = group[order], step[order], obs[order], xy[order]
    dup = (group[1:] == group[:-1]) & (step_s[1:] == step_s[:-1])
    if dup.any():
        i = int(order[int(np.flatnonzero(dup)[0])])
        raise InputError(f"{path}: track {tid[i]} has more than one row for timestep {step[i]}")

    focal_rows = np.flatnonzero(tid == focal_id)
    if len(focal_rows) == 0:
        raise InputError(f"{path}: focal track {focal_id} is not in the file")
    focal_steps = step[focal_rows]
    n_obs = int((focal_steps < OBSERVED_FRAMES).sum())
    if n_obs != OBSERVED_FRAMES:
        raise InputError(f"{path}: focal track {focal_id} has {n_obs} of {OBSERVED_FRAMES} observed frames")
    if (step >= OBSERVED_FRAMES).any():
        n_future = int((focal_steps >= OBSERVED_FRAMES).sum())
        if n_future != FUTURE_FRAMES or int(step.max()) != OBSERVED_FRAMES + FUTURE_FRAMES - 1:
            raise InputError(
                f"{path}: focal track {focal_id} has {n_future} future frames and the last timestep is "
                f"{int(step.max())}; a scenario has {FUTURE_FRAMES} (timesteps {OBSERVED_FRAMES}-"
                f"{OBSERVED_FRAMES + FUTURE_FRAMES - 1}) or none (test split). A partial future would be "
                "evaluated at the wrong horizon, so it is not converted")
    last = int(focal_rows[np.flatnonzero(focal_steps == OBSERVED_FRAMES - 1)[0]])
    h = float(heading[last])
    if not math.isfinite(h):
        raise InputError(f"{path}: focal track {focal_id} has heading {h} at timestep {OBSERVED_FRAMES - 1}")

    # Seconds: start_ns / 1e9 + step / 10, in this order (see the module docstring).
    start_s = start_ns / 1e9
    ts_s = start_s + step_s.astype(np.float64) / 10
    n_frames = int(step.max()) + 1
    frames = start_s + np.arange(n_frames, dtype=np.float64) / 10

    bounds = np.flatnonzero(np.diff(group)) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [len(group)]])
    otype = cols["object_type"][order]
    category = cols["object_category"][order] if "object_category" in cols else None
    tid_s = tid[order]
    tracks = []
    for a, b in zip(starts.tolist(), ends.tolist()):
        track_id = str(tid_s[a])
        role = "focal" if track_id == focal_id else "av" if track_id == "AV" else "other"
        tracks.append(Track(track_id=track_id, object_type=str(otype[a]), role=role,
                            timestamps=ts_s[a:b].copy(), xy=xy_s[a:b].copy(),
                            observed=int(obs_s[a:b].sum()),
                            attrs={} if category is None else {"object_category": str(int(category[a]))}))
    return Scenario(path=path, scenario_id=scenario_id, city=city, focal_track_id=focal_id,
                    start_timestamp_ns=start_ns, frame_timestamps=frames, tracks=tracks,
                    origin=(float(xy[last, 0]), float(xy[last, 1])), heading=h,
                    has_future=bool((step >= OBSERVED_FRAMES).any()))


# -- the log map JSON -----------------------------------------------------------------------

def _polyline(points, what: str) -> np.ndarray:
    """[{x, y, z}, ...] -> (N, 3) float64 (z 0 where absent)."""
    if not isinstance(points, list) or not points:
        raise ValueError(f"{what}: expected a non-empty list of points")
    a = np.array([(p["x"], p["y"], p.get("z", 0.0)) for p in points], dtype=np.float64)
    if not np.isfinite(a).all():
        raise ValueError(f"{what}: NaN or infinite coordinates")
    return a


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points equally spaced by chordal arc length along a polyline ((M, D), M >= 2).

    The same piecewise-linear resampling as av2's ``interp_arc``; repeated consecutive
    points are dropped first, so a zero-length piece never divides by zero.
    """
    keep = np.concatenate([[True], (np.diff(points, axis=0) != 0).any(axis=1)])
    p = points[keep]
    if len(p) == 1:
        return np.repeat(p, n, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    cum /= cum[-1]
    s = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(s, cum, p[:, k]) for k in range(p.shape[1])], axis=1)


def lane_centerline(left: np.ndarray, right: np.ndarray, n: int = CENTERLINE_POINTS) -> np.ndarray:
    """The centerline of a lane from its boundaries, as av2's
    ``ArgoverseStaticMap.get_lane_segment_centerline`` computes it.

    Both boundaries ((M, D) and (N, D), city frame, metres; av2 uses x, y, z) are
    resampled to ``n`` points equally spaced by arc length and averaged pointwise. A
    boundary of one point (a cul-de-sac) is a pivot: the midpoints between it and every
    point of the other boundary. Returns (n, D) (or (max(M, N), D) for a pivot).
    """
    if len(left) == 1:
        return (left[0] + right) / 2.0
    if len(right) == 1:
        return (right[0] + left) / 2.0
    return (_resample(left, n) + _resample(right, n)) / 2.0


def _ids(v, what: str) -> tuple[str, ...]:
    if v is None:
        return ()
    if not isinstance(v, list):
        raise ValueError(f"{what}: expected a list of ids")
    return tuple(str(i) for i in v)


def _opt_id(v) -> str | None:
    return None if v is None else str(v)


def _entries(data: dict, key: str, required: bool) -> list[tuple[str, dict]]:
    if key not in data:
        if required:
            raise ValueError(f"missing key {key!r}")
        return []
    d = data[key]
    if not isinstance(d, dict):
        raise ValueError(f"{key}: expected an object keyed by id")
    return list(d.items())


def read_map(path: str | os.PathLike) -> list[MapElement]:
    """Read an Argoverse 2 log map (``log_map_archive_*.json``) into map elements.

    Every coordinate is city frame, metres; z is dropped (used only to resample derived
    centerlines by 3D arc length, as av2 does).

    Returns
    -------
    list of MapElement, in this order:

    - ``kind="centerline"``, id the lane id: ``centerline`` where the map has it, else the
      midpoint of the boundaries (:func:`lane_centerline`, 10 points); lane attributes
      ``is_intersection``, ``predecessors``/``successors`` (str ids), ``left_neighbor``/
      ``right_neighbor`` (str or None), ``turn_direction=None`` and
      ``has_traffic_control=None`` (AV2 has neither), ``attrs={"lane_type", "left_mark",
      "right_mark"}``;
    - ``kind="boundary"``, ids ``"<lane>-left"`` and ``"<lane>-right"``,
      ``attrs={"mark_type": ...}``;
    - ``kind="crosswalk"``, closed: edge1[0], edge1[1], edge2[1], edge2[0];
    - ``kind="drivable_area"``, closed (a repeated last vertex is dropped).

    Raises
    ------
    InputError
        Naming the file: it cannot be read, is not JSON, lacks ``lane_segments`` or
        ``drivable_areas``, or an entry is malformed (the entry is named).
        ``pedestrian_crossings`` may be absent, as av2 allows.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError
        raise InputError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: not an Argoverse 2 map (the JSON root is not an object)")

    centerlines: list[MapElement] = []
    boundaries: list[MapElement] = []
    crosswalks: list[MapElement] = []
    areas: list[MapElement] = []
    where = ""
    try:
        lanes = _entries(data, "lane_segments", True)
        das = _entries(data, "drivable_areas", True)
        pcs = _entries(data, "pedestrian_crossings", False)
        for key, ls in lanes:
            where = f"lane_segments[{key!r}]"
            lid = str(ls["id"])
            left = _polyline(ls["left_lane_boundary"], "left_lane_boundary")
            right = _polyline(ls["right_lane_boundary"], "right_lane_boundary")
            cl = ls.get("centerline")
            center = _polyline(cl, "centerline") if cl else lane_centerline(left, right)
            is_int = ls["is_intersection"]
            if not isinstance(is_int, bool):
                raise ValueError(f"is_intersection is {is_int!r}, expected true or false")
            lmark, rmark = str(ls["left_lane_mark_type"]), str(ls["right_lane_mark_type"])
            centerlines.append(MapElement(
                id=lid, kind="centerline", xy=np.ascontiguousarray(center[:, :2]),
                turn_direction=None, is_intersection=is_int, has_traffic_control=None,
                predecessors=_ids(ls.get("predecessors"), "predecessors"),
                successors=_ids(ls.get("successors"), "successors"),
                left_neighbor=_opt_id(ls.get("left_neighbor_id")),
                right_neighbor=_opt_id(ls.get("right_neighbor_id")),
                attrs={"lane_type": str(ls["lane_type"]), "left_mark": lmark, "right_mark": rmark},
            ))
            boundaries.append(MapElement(id=f"{lid}-left", kind="boundary",
                                         xy=np.ascontiguousarray(left[:, :2]), attrs={"mark_type": lmark}))
            boundaries.append(MapElement(id=f"{lid}-right", kind="boundary",
                                         xy=np.ascontiguousarray(right[:, :2]), attrs={"mark_type": rmark}))
        for key, pc in pcs:
            where = f"pedestrian_crossings[{key!r}]"
            e1, e2 = _polyline(pc["edge1"], "edge1"), _polyline(pc["edge2"], "edge2")
            if len(e1) != 2 or len(e2) != 2:
                raise ValueError(f"edges have {len(e1)} and {len(e2)} points, expected 2 each")
            ring = np.stack([e1[0], e1[1], e2[1], e2[0]])[:, :2]
            crosswalks.append(MapElement(id=str(pc["id"]), kind="crosswalk", xy=ring, closed=True))
        for key, da in das:
            where = f"drivable_areas[{key!r}]"
            ring = _polyline(da["area_boundary"], "area_boundary")[:, :2]
            if len(ring) > 1 and (ring[0] == ring[-1]).all():
                ring = ring[:-1]
            areas.append(MapElement(id=str(da["id"]), kind="drivable_area",
                                    xy=np.ascontiguousarray(ring), closed=True))
    except KeyError as e:
        raise InputError(f"{path}: {where + ': ' if where else ''}missing key {e}") from None
    except (ValueError, TypeError, AttributeError) as e:
        raise InputError(f"{path}: {where + ': ' if where else ''}{e}") from None
    return centerlines + boundaries + crosswalks + areas


# -- map selection by radius ----------------------------------------------------------------

class _IndexedMap:
    """A map's elements and a PolylineIndex over them (closed rings include the closing edge)."""

    def __init__(self, elements: list[MapElement]) -> None:
        self.elements = elements
        lines = [np.concatenate([m.xy, m.xy[:1]]) if m.closed and len(m.xy) > 2 else m.xy
                 for m in elements]
        self.index = PolylineIndex(lines)
        self.closed = [i for i, m in enumerate(elements) if m.closed and len(m.xy) > 2]

    def near(self, center: tuple[float, float], radius: float) -> list[MapElement]:
        """Copies of the elements within ``radius`` metres of ``center`` (city frame): a
        polyline by its nearest point, a closed polygon also when it contains ``center``."""
        hit = set(self.index.query(center, radius).tolist())
        for i in self.closed:
            if i not in hit and _contains(self.elements[i].xy, center):
                hit.add(i)
        return [_copy(self.elements[i]) for i in sorted(hit)]


def _copy(m: MapElement) -> MapElement:
    """A copy that shares nothing mutable with the cached element (faster than dataclasses.replace)."""
    c = object.__new__(MapElement)
    c.__dict__.update(m.__dict__)
    c.xy = m.xy.copy()
    c.attrs = dict(m.attrs)
    return c


def _contains(ring: np.ndarray, p: tuple[float, float]) -> bool:
    """Even-odd point-in-polygon test."""
    x, y = p
    xi, yi = ring[:, 0], ring[:, 1]
    xj, yj = np.roll(xi, 1), np.roll(yi, 1)
    crosses = (yi > y) != (yj > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = xi + (y - yi) * (xj - xi) / (yj - yi)
    return bool(np.count_nonzero(crosses & (x < xc)) % 2)


_CACHE: OrderedDict[tuple, _IndexedMap] = OrderedDict()
_CACHE_SIZE = 16


def _indexed_map(path: Path) -> _IndexedMap:
    """The map of ``path`` with its index, cached per file (path, mtime, size) per process."""
    try:
        st = path.stat()
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    key = (os.path.realpath(path), st.st_mtime_ns, st.st_size)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    m = _IndexedMap(read_map(path))
    _CACHE[key] = m
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return m


# -- scenes ---------------------------------------------------------------------------------

def _map_beside(scenario: Path, scenario_id: str | None) -> Path:
    """The ``log_map_archive_*.json`` in the scenario's folder: the only one, or the one
    named for the scenario id. InputError naming the scenario file otherwise."""
    found = sorted(scenario.parent.glob("log_map_archive_*.json"))
    if len(found) == 1:
        return found[0]
    if scenario_id is not None:
        own = scenario.parent / f"log_map_archive_{scenario_id}.json"
        if own in found:
            return own
    if not found:
        raise InputError(f"{scenario}: no map beside it (no log_map_archive_*.json in {scenario.parent})")
    raise InputError(f"{scenario}: {len(found)} log_map_archive_*.json files beside it and none is "
                     f"log_map_archive_{scenario_id}.json; pass the map explicitly")


def _id_from_name(p: Path) -> str | None:
    stem = p.stem
    return stem[len("scenario_"):] if stem.startswith("scenario_") else None


def convert(scenario_path: str | os.PathLike, map_path: str | os.PathLike | None = None,
            radius: float = 150.0) -> Scene:
    """Build the scene of one Argoverse 2 scenario.

    Parameters
    ----------
    scenario_path : ``scenario_<id>.parquet``.
    map_path : the log map JSON; by default the ``log_map_archive_*.json`` in the same folder.
    radius : metres; the map elements within this distance of the origin are kept
        (by true point-to-polyline distance; a closed polygon also when it contains the origin).

    Returns
    -------
    Scene
        ``dataset="argoverse2"``, ``scene_id`` the scenario id, ``observed_frames=50``,
        ``frame_timestamps`` seconds (``start_ns / 1e9 + step / 10``), tracks and map in the
        city frame (metres); ``origin`` the focal position at timestep 49 and ``heading`` the
        focal ``heading`` there (radians, CCW from city +x); ``has_future`` when the file
        has timesteps >= 50.

    Raises
    ------
    InputError
        As :func:`read_scenario` and :func:`read_map`, and when no map is given and none
        is beside the scenario (the message names the scenario file).
    ValueError
        ``radius`` is not a positive finite number.
    """
    radius = float(radius)
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number of metres, not {radius}")
    sc = read_scenario(scenario_path)
    mp = Path(map_path) if map_path is not None else _map_beside(sc.path, sc.scenario_id)
    elements = _indexed_map(mp).near(sc.origin, radius)
    return Scene(scene_id=sc.scenario_id, dataset=DATASET, city=sc.city,
                 observed_frames=OBSERVED_FRAMES, frame_timestamps=sc.frame_timestamps,
                 tracks=sc.tracks, map=elements, origin=sc.origin, heading=sc.heading,
                 radius=radius, has_future=sc.has_future)


def find_scenarios(root: str | os.PathLike) -> list[tuple[Path, Path | None]]:
    """Every ``scenario_*.parquet`` under ``root`` (sorted) with the map it goes with.

    The map is the ``log_map_archive_*.json`` in the parquet's folder (the only one there,
    or ``log_map_archive_<id>.json``). Where there is none (or no unambiguous one) the map
    is None, so that a batch job reports it: ``convert(parquet, None)`` then raises
    InputError naming the parquet. Raises InputError when ``root`` does not exist.
    """
    root = Path(root)
    if not root.exists():
        raise InputError(f"{root}: no such file or folder")
    files = [root] if root.is_file() else sorted(p for p in root.rglob("scenario_*.parquet") if p.is_file())
    out: list[tuple[Path, Path | None]] = []
    for p in files:
        try:
            m: Path | None = _map_beside(p, _id_from_name(p))
        except InputError:
            m = None
        out.append((p, m))
    return out
