"""Argoverse 1.1 motion forecasting -> scene SVGs.

Sequences are CSVs with the header ``TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME``
(seconds, UUID strings, ``AGENT`` | ``AV`` | ``OTHERS``, city-frame metres, ``PIT`` |
``MIA``), one row per (timestamp, track). Frames are the sorted distinct timestamps; the
first 20 are observed, the next 30 the future (test files hold only the 20). Real
timestamps are kept as they are: they are not always 0.1 s apart.

A sequence of any other length (e.g. 35 frames: a future cut short) is refused, and so is
a 50-frame sequence whose AGENT lacks future frames: a short future would be evaluated as if
it were the 3 s one (its last point scored as the final position), so it is better not
converted than converted misleadingly.

City maps come from the official vector-map XML
(``pruned_argoverse_<CITY>_<ID>_vector_map.xml``: ``node`` elements with x/y, ``way``
elements with ``lane_id``, ``tag`` k/v pairs and ``nd`` refs) or from a centerline JSON
``{"city_name", "lanes": {"<lane_id>": [[x, y], ...]}}`` (``<CITY>_<ID>_lane_centerlines.json``),
which has no lane attributes.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from . import require
from ..errors import InputError, printable
from ..scenes.frames import heading_from_track
from ..scenes.scene import MapElement, Scene, Track
from ..scenes.spatial import PolylineIndex

OBSERVED = 20
FUTURE = 30
COLUMNS = ("TIMESTAMP", "TRACK_ID", "OBJECT_TYPE", "X", "Y", "CITY_NAME")
ROLE = {"AGENT": "focal", "AV": "av"}

_XML_NAME = re.compile(r"pruned_argoverse_([A-Za-z0-9]+)_(\d+)_vector_map\.xml$")
_JSON_NAME = re.compile(r"([A-Za-z0-9]+)_(\d+)_lane_centerlines\.json$")


@dataclass
class CityMap:
    """One city's lane centerlines and their spatial index. ``source`` is the file read."""

    city: str
    lanes: list[MapElement]
    index: PolylineIndex
    source: Path

    def within(self, center: tuple[float, float], radius: float) -> list[MapElement]:
        return [self.lanes[i] for i in self.index.query(center, radius)]


def _tag_bool(v: str | None) -> bool | None:
    if v is None or v == "None":
        return None
    return v.strip().lower() == "true"


def read_vector_map_xml(path: Path, city: str) -> list[MapElement]:
    """Lanes of an official Argoverse 1 vector map (``ArgoverseVectorMap`` XML), city frame, metres."""
    from lxml import etree

    nodes: dict[str, tuple[float, float]] = {}
    lanes: list[MapElement] = []
    try:
        for _, el in etree.iterparse(str(path), events=("end",), tag=("node", "way"),
                                     resolve_entities=False, no_network=True, huge_tree=True):
            if el.tag == "node":
                x, y = float(el.get("x")), float(el.get("y"))
                if not (math.isfinite(x) and math.isfinite(y)):
                    raise InputError(f"{path}: node {printable(el.get('id'))} has a non-finite position "
                                     f"({x}, {y}) (line {el.sourceline})")
                nodes[el.get("id")] = (x, y)
            else:
                tags: dict[str, list[str]] = {}
                refs = []
                for child in el:
                    if child.tag == "tag":
                        tags.setdefault(child.get("k"), []).append(child.get("v"))
                    elif child.tag == "nd":
                        refs.append(child.get("ref"))
                lane_id = el.get("lane_id")
                if lane_id is None or len(refs) < 1:
                    raise InputError(f"{path}: <way> without lane_id or nodes (line {el.sourceline})")
                one = {k: v[0] for k, v in tags.items()}
                nb = {k: (None if one.get(k) in (None, "None") else one[k]) for k in ("l_neighbor_id", "r_neighbor_id")}
                turn = one.get("turn_direction")
                lanes.append(MapElement(
                    id=lane_id, kind="centerline", xy=np.array([nodes[r] for r in refs], dtype=np.float64),
                    turn_direction=None if turn is None else turn.upper(),
                    is_intersection=_tag_bool(one.get("is_intersection")),
                    has_traffic_control=_tag_bool(one.get("has_traffic_control")),
                    predecessors=tuple(v for v in tags.get("predecessor", []) if v != "None"),
                    successors=tuple(v for v in tags.get("successor", []) if v != "None"),
                    left_neighbor=nb["l_neighbor_id"], right_neighbor=nb["r_neighbor_id"],
                ))
                el.clear()
    except etree.XMLSyntaxError as e:
        raise InputError(f"{path}: not a well-formed vector map: {e}") from None
    except KeyError as e:
        raise InputError(f"{path}: a way refers to node {e} that is not defined") from None
    except (TypeError, ValueError) as e:
        raise InputError(f"{path}: bad node coordinates: {e}") from None
    if not lanes:
        raise InputError(f"{path}: no lanes (<way lane_id=...>) in the vector map")
    return lanes


def read_centerline_json(path: Path) -> tuple[str, list[MapElement]]:
    """Lanes of a centerline JSON (no attributes: they are None), city frame, metres."""
    try:
        j = json.loads(path.read_text())
        city = str(j.get("city_name") or _JSON_NAME.search(path.name).group(1))
        lanes = [MapElement(id=str(k), kind="centerline", xy=np.asarray(v, dtype=np.float64).reshape(-1, 2))
                 for k, v in j["lanes"].items()]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        raise InputError(f"{path}: not a lane centerline JSON: {type(e).__name__}: {printable(e, limit=200)}") from None
    for lane in lanes:
        if len(lane.xy) == 0:
            raise InputError(f"{path}: lane {printable(lane.id)} has no points")
        bad = ~np.isfinite(lane.xy).all(axis=1)
        if bad.any():
            raise InputError(f"{path}: lane {printable(lane.id)} has {int(bad.sum())} non-finite points "
                             f"(NaN or infinity; first at point {int(np.argmax(bad))})")
    if not lanes:
        raise InputError(f"{path}: no lanes in the centerline JSON")
    return city, lanes


def find_maps(*folders: Path) -> dict[str, Path]:
    """City code -> map file, from the vector-map XMLs and centerline JSONs in the folders.

    The official XML wins over a JSON for the same city (it has the lane attributes).
    """
    found: dict[str, Path] = {}
    for folder in folders:
        if folder is None or not folder.is_dir():
            continue
        for p in sorted(folder.rglob("*")):
            m = _XML_NAME.search(p.name)
            if m:
                found[m.group(1)] = p
        for p in sorted(folder.rglob("*_lane_centerlines.json")):
            m = _JSON_NAME.search(p.name)
            if m and m.group(1) not in found:
                found[m.group(1)] = p
    return found


def load_city_map(path: Path, city: str | None = None) -> CityMap:
    """Read one city map file (XML or JSON) and index it."""
    path = Path(path)
    if path.suffix == ".xml":
        m = _XML_NAME.search(path.name)
        city = city or (m.group(1) if m else path.stem)
        lanes = read_vector_map_xml(path, city)
    else:
        city, lanes = read_centerline_json(path)
    return CityMap(city, lanes, PolylineIndex([lane.xy for lane in lanes]), path)


class LazyMaps(Mapping):
    """City code -> :class:`CityMap`, each read from its file the first time a sequence needs it.

    So a corrupt or missing map only fails the sequences of its own city, and a city no
    sequence needs is never read. A map that cannot be read raises (each time it is asked
    for) an InputError that names the map file. ``files`` maps city codes to map files.
    """

    def __init__(self, files: dict[str, Path]) -> None:
        self.files = dict(files)
        self._loaded: dict[str, CityMap] = {}
        self._failed: dict[str, str] = {}

    def __getitem__(self, city: str) -> CityMap:
        if city in self._loaded:
            return self._loaded[city]
        if city not in self.files:
            raise KeyError(city)
        if city not in self._failed:
            try:
                self._loaded[city] = load_city_map(self.files[city], city)
                return self._loaded[city]
            except InputError as e:
                self._failed[city] = str(e)
            except Exception as e:  # whatever a damaged file makes the reader hit: blame the file
                self._failed[city] = (f"{self.files[city]}: cannot read the map: "
                                      f"{type(e).__name__}: {printable(e, limit=200)}")
        msg = self._failed[city]
        raise InputError(f"{msg} (the {city} city map)" if str(self.files[city]) in msg
                         else f"{self.files[city]}: {msg} (the {city} city map)")

    def __contains__(self, city: object) -> bool:
        return city in self.files

    def __iter__(self) -> Iterator[str]:
        return iter(self.files)

    def __len__(self) -> int:
        return len(self.files)


def read_sequence(path: Path) -> dict[str, np.ndarray]:
    """The CSV's columns, checked: numbers as float64 arrays; ``TRACK_ID``, ``OBJECT_TYPE`` and
    ``CITY_NAME`` as (codes [rows] int, values list) pairs under ``<name>`` and ``<name>_values``.

    Raises InputError naming the file and the problem.
    """
    cols = _read_plain(path)
    if cols is None:
        cols = _read_arrow(path)
    for c in _NUMBERS:
        bad = ~np.isfinite(cols[c])
        if bad.any():
            raise InputError(f"{path}: {int(bad.sum())} rows with a missing, NaN or infinite {c} "
                             f"(first at data row {int(np.argmax(bad)) + 1})")
    return cols


_NUMBERS = ("TIMESTAMP", "X", "Y")
_STRINGS = ("TRACK_ID", "OBJECT_TYPE", "CITY_NAME")


def _read_plain(path: Path) -> dict[str, np.ndarray] | None:
    """The compiled reader's columns (svgkit/_csv.c: the same numbers and codes as pyarrow's
    reading), or None for a file outside its plain case, which pyarrow then reads."""
    from .. import accel

    read = getattr(accel.core, "csv_columns", None)
    if read is None:
        return None
    try:
        data = Path(path).read_bytes()
    except OSError:
        return None  # pyarrow's reading words the error
    got = read(data, _NUMBERS, _STRINGS)
    if got is None:
        return None
    _rows, numbers, strings = got
    cols: dict = {c: np.frombuffer(numbers[c], np.float64) for c in _NUMBERS}
    for c in _STRINGS:
        codes, values = strings[c]
        cols[c], cols[c + "_values"] = np.frombuffer(codes, np.int64), values
    return cols


def _read_arrow(path: Path) -> dict[str, np.ndarray]:
    """read_sequence through pyarrow's CSV reader: the reference, and the reading of any file."""
    pa = require("pyarrow", "datasets")
    pacsv = require("pyarrow.csv", "datasets")

    strings = _STRINGS
    try:
        table = pacsv.read_csv(
            str(path),
            # One file is small: threads cost more than they save (workers parallelize files).
            read_options=pacsv.ReadOptions(use_threads=False),
            convert_options=pacsv.ConvertOptions(column_types={
                "TIMESTAMP": pa.float64(), "X": pa.float64(), "Y": pa.float64(),
                **{c: pa.dictionary(pa.int32(), pa.string()) for c in strings}}),
        )
        names = table.column_names
    except FileNotFoundError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}") from None
    except (pa.ArrowException, UnicodeDecodeError, ValueError, OSError) as e:
        first = (str(e).splitlines() or [type(e).__name__])[0]
        raise InputError(f"{path}: not a readable forecasting CSV: {first}") from None
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise InputError(f"{path}: missing columns {', '.join(missing)} (need {','.join(COLUMNS)})")
    if table.num_rows == 0:
        raise InputError(f"{path}: no rows")
    cols: dict = {c: table.column(c).to_numpy(zero_copy_only=False).astype(np.float64) for c in _NUMBERS}
    for c in strings:
        col = table.column(c)
        if col.null_count:
            raise InputError(f"{path}: {col.null_count} rows with an empty {c}")
        col = col.unify_dictionaries().combine_chunks() if col.num_chunks > 1 else col.chunk(0)
        cols[c] = col.indices.to_numpy(zero_copy_only=False).astype(np.int64)
        cols[c + "_values"] = col.dictionary.to_pylist()
    return cols


def convert(path: Path, maps: dict[str, CityMap], radius: float = 150.0) -> Scene:
    """One Argoverse 1 sequence CSV -> Scene (map elements within ``radius`` m of the focal agent)."""
    path = Path(path)
    cols = read_sequence(path)
    ts = cols["TIMESTAMP"]
    frames = np.unique(ts)  # sorted distinct timestamps: the frame index is the rank
    if len(frames) not in (OBSERVED, OBSERVED + FUTURE):
        short = len(frames) < OBSERVED
        raise InputError(
            f"{path}: {len(frames)} frames; an Argoverse 1 sequence has {OBSERVED + FUTURE} ({OBSERVED} observed + "
            f"{FUTURE} future) or {OBSERVED} (test split, observed only)"
            + ("" if short else f"; a {'cut-short' if len(frames) < OBSERVED + FUTURE else 'longer'} future "
                                "would be evaluated at the wrong horizon, so it is not converted"))
    cities = sorted({cols["CITY_NAME_values"][k] for k in np.unique(cols["CITY_NAME"]).tolist()})
    if len(cities) != 1:
        raise InputError(f"{path}: rows from several cities ({', '.join(cities)})")
    city = cities[0]
    if city not in maps:
        known = ", ".join(sorted(maps)) or "none"
        raise InputError(f"{path}: no map for city '{printable(city)}' (maps found for: {known}); pass --maps DIR")
    try:
        city_map = maps[city]  # read here, on first use, when maps is a LazyMaps
    except InputError as e:
        raise InputError(f"{e}, needed by {path}") from None
    frame_of = np.searchsorted(frames, ts)
    track_codes = cols["TRACK_ID"]
    track_names = cols["TRACK_ID_values"]
    type_codes, type_names = cols["OBJECT_TYPE"], cols["OBJECT_TYPE_values"]
    xy_all = np.stack([cols["X"], cols["Y"]], axis=1)
    order = np.lexsort((frame_of, track_codes))  # by track, then by frame
    codes, frames_sorted = track_codes[order], frame_of[order]
    dup = (codes[1:] == codes[:-1]) & (frames_sorted[1:] == frames_sorted[:-1])
    if dup.any():
        raise InputError(f"{path}: track {track_names[codes[int(np.argmax(dup))]]} has two rows for one timestamp")
    # Whole-array work per sequence, then one small object per track.
    starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
    observed = np.add.reduceat((frames_sorted < OBSERVED).astype(np.int64), starts)
    ts_sorted, xy_sorted = ts[order], xy_all[order]
    bounds = starts.tolist() + [len(order)]
    tids = codes[starts].tolist()
    otypes = type_codes[order[starts]].tolist()
    tracks: list[Track] = []
    for k, n_obs in enumerate(observed.tolist()):
        a, b = bounds[k], bounds[k + 1]
        otype = type_names[otypes[k]]
        tracks.append(Track(track_id=track_names[tids[k]], object_type=otype, role=ROLE.get(otype, "other"),
                            timestamps=ts_sorted[a:b], xy=xy_sorted[a:b], observed=n_obs))
    focal = [t for t in tracks if t.role == "focal"]
    if len(focal) != 1:
        raise InputError(f"{path}: {'no AGENT track' if not focal else f'{len(focal)} AGENT tracks'}")
    agent = focal[0]
    if agent.observed < OBSERVED:
        raise InputError(f"{path}: the AGENT has {agent.observed} of {OBSERVED} observed frames")
    if len(frames) > OBSERVED and agent.future != FUTURE:
        raise InputError(f"{path}: the AGENT has {agent.future} of {FUTURE} future frames; a partial future "
                         "would be evaluated at the wrong horizon, so it is not converted")
    obs_xy = agent.xy[: agent.observed]
    origin = (float(obs_xy[-1, 0]), float(obs_xy[-1, 1]))
    heading = heading_from_track(obs_xy)
    if heading is None:
        heading = _lane_heading(city_map, origin)
    # Others first, the focal track last: the order the file draws them in.
    tracks.sort(key=lambda t: (t.role == "focal", t.role == "av"))
    return Scene(
        scene_id=path.stem, dataset="argoverse1", city=city, observed_frames=OBSERVED,
        frame_timestamps=frames, tracks=tracks, map=city_map.within(origin, radius),
        origin=origin, heading=heading, radius=radius, has_future=len(frames) > OBSERVED,
    )


def _lane_heading(city_map: CityMap, origin: tuple[float, float]) -> float:
    """A parked AGENT has no heading from its positions: take the nearest lane's direction."""
    near = city_map.index.query(origin, 10.0)
    if len(near) == 0:
        return 0.0
    p = np.asarray(origin)
    best, best_d = 0.0, np.inf
    for i in near:
        xy = city_map.lanes[i].xy
        if len(xy) < 2:
            continue
        mids = (xy[1:] + xy[:-1]) / 2
        j = int(np.argmin(np.hypot(*(mids - p).T)))
        d = float(np.hypot(*(mids[j] - p)))
        if d < best_d:
            dx, dy = xy[j + 1] - xy[j]
            best, best_d = float(np.arctan2(dy, dx)), d
    return best
