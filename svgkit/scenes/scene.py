"""Driving scenes as SVG files: the scene format (version 1), writing and reading.

One scene is one standalone SVG that a browser shows and that :func:`svgkit.load` reads
like any other drawing. The file is the dataset: map, every track, the frame and the
ground truth are in it.

Frame (see :mod:`svgkit.scenes.frames`): SVG user space is the focal agent's frame in metres
with y flipped: the origin is the focal agent's last observed position, +x its heading,
up on screen its left. ``data-city-to-svg`` on the root holds the affine map from the
dataset's city frame. The layers are written in city coordinates inside groups whose
``transform`` is that map, so any SVG reader (svgkit, a browser) places them in the
focal frame, while the file's numbers stay the dataset's own.

Layout::

    <svg viewBox="-R -R 2R 2R" data-svgnet-scene="1" data-scene-id=... data-dataset=...
         data-city=... data-observed-frames=... data-frame-timestamps="t0 t1 ..."
         data-city-to-svg="a b c d e f" data-origin="x y" data-heading=... data-radius=...
         data-has-future="true|false">
      <style>...</style>
      <g id="map" transform="matrix(city-to-svg)">
                            one <path class="map KIND"> per map element (Line commands),
                            data-id, data-kind (centerline | boundary | crosswalk |
                            drivable_area), and for lanes data-turn-direction,
                            data-is-intersection, data-has-traffic-control,
                            data-predecessors, data-successors, data-left-neighbor,
                            data-right-neighbor, data-attr-* (other source attributes)
      <g id="agents">       one <path class="agent observed ROLE"> per track with observed
                            frames: data-track-id, data-object-type, data-role (focal | av |
                            other), data-observed (frames), data-timestamps (seconds) and
                            data-city-xy ("x0 y0 x1 y1 ...", city frame, metres), and
                            data-attr-* (other source attributes)
      <g id="ground-truth"> the future, one <path class="agent future ROLE"> per track with
                            future frames, the same attributes: read only on request
      <g id="predictions">  optional: <path class="prediction" data-mode data-probability
                            data-city-xy>, its d the polyline through them or, for a
                            model of Bézier futures, those cubic curves; and
                            data-attention on map/agent paths (0..1)
    </svg>

Frames are split into observed and future by frame index over the sequence's sorted
distinct timestamps (Argoverse 1: 20 + 30, Argoverse 2: 50 + 60), not by time: real
Argoverse 1 timestamps are not always 0.1 s apart. Timestamps and city coordinates in
the metadata have 6 decimals (they come back to within 5e-7 s and 5e-7 m); track paths
draw exactly those numbers, map paths have 4 decimals (0.1 mm).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .. import accel
from ..errors import InputError
from .frames import city_to_svg
from .spatial import concat_ranges
from ..transform import Affine
from ..xmlwrite import attr, escape_text, exact, fixed, raw_attr

FORMAT_VERSION = "1"
ROLES = ("focal", "av", "other")
MAP_KINDS = ("drivable_area", "crosswalk", "boundary", "centerline")


@dataclass
class Track:
    """One agent's track.

    timestamps : (T,) float64 seconds, increasing.
    xy : (T, 2) float64, city frame, metres.
    observed : how many of the first frames lie in the observation window.
    attrs : other per-track attributes of the source (Argoverse 2 ``object_category``...).
    """

    track_id: str
    object_type: str
    role: str
    timestamps: np.ndarray
    xy: np.ndarray
    observed: int
    attrs: dict[str, str] = field(default_factory=dict)

    @property
    def future(self) -> int:
        return len(self.timestamps) - self.observed


@dataclass
class MapElement:
    """A lane centerline, lane boundary, crosswalk or drivable area; xy (N, 2) city frame, metres.

    Lane attributes are None where the source does not have them (the derived Argoverse 1
    centerlines carry none).
    """

    id: str
    kind: str
    xy: np.ndarray
    closed: bool = False
    turn_direction: str | None = None
    is_intersection: bool | None = None
    has_traffic_control: bool | None = None
    predecessors: tuple[str, ...] = ()
    successors: tuple[str, ...] = ()
    left_neighbor: str | None = None
    right_neighbor: str | None = None
    attrs: dict[str, str] = field(default_factory=dict)
    attention: float | None = None
    # The element's SVG text, made once: a city map's lanes recur in thousands of scenes.
    _svg: str | None = field(default=None, init=False, repr=False, compare=False)


@dataclass
class Prediction:
    """K predicted futures of the focal agent: xy (K, H, 2) city frame, probabilities (K,).

    bezier : (K, 3G + 1, 2) city frame, or None: the same futures as chains of G cubic Bézier
        segments from the current position (points 3g .. 3g + 3 are segment g's), for a model
        that predicts them; the file's ``d`` then draws those curves (``data-city-xy`` keeps
        the sampled points, which is what :func:`read` returns; ``bezier`` is not read back).
    """

    xy: np.ndarray
    probabilities: np.ndarray
    model: str = ""
    bezier: np.ndarray | None = None

    def path_data(self, k: int) -> str:
        """Mode k's ``d`` in the scene file (city frame, metres, :data:`META_DECIMALS`): the
        polyline ``M x0 y0 x1 y1 ...`` through xy[k], or with ``bezier`` the curve
        ``M p0 C p1 p2 p3 C p4 p5 p6 ...``."""
        if self.bezier is None:
            return "M" + fixed(self.xy[k], META_DECIMALS)
        b = np.asarray(self.bezier[k], dtype=np.float64)
        return "M" + fixed(b[0], META_DECIMALS) + "".join(
            " C" + fixed(b[i: i + 3], META_DECIMALS) for i in range(1, len(b) - 2, 3))


@dataclass
class Scene:
    """One driving scene. ``frame_timestamps`` holds every frame of the sequence (seconds);
    the first ``observed_frames`` are the observation window.

    ``origin`` (city frame, metres) and ``heading`` (radians, CCW from city +x) define the
    focal frame; :meth:`from_tracks` derives them from the focal track.
    """

    scene_id: str
    dataset: str
    city: str
    observed_frames: int
    frame_timestamps: np.ndarray
    tracks: list[Track]
    map: list[MapElement]
    origin: tuple[float, float]
    heading: float
    radius: float
    has_future: bool = True
    predictions: Prediction | None = None
    attention: dict[str, float] = field(default_factory=dict)

    @property
    def focal(self) -> Track:
        for t in self.tracks:
            if t.role == "focal":
                return t
        raise InputError(f"scene {self.scene_id}: no focal track")

    @property
    def city_to_svg(self) -> Affine:
        return city_to_svg(self.origin, self.heading)

    def lanes(self) -> list[MapElement]:
        return [m for m in self.map if m.kind == "centerline"]


# -- writing --------------------------------------------------------------------------------

_STYLE = """
  .map { fill: none; stroke-linecap: round; stroke-linejoin: round }
  .drivable_area { fill: #eef0f2; stroke: none }
  .crosswalk { fill: #d9dde1; stroke: #c3c8cd; stroke-width: 0.1 }
  .boundary { stroke: #9aa5b1; stroke-width: 0.15 }
  .centerline { stroke: #bcc3ca; stroke-width: 0.25; stroke-dasharray: 1.5 1 }
  .agent { fill: none; stroke-linecap: round; stroke-linejoin: round }
  .observed.other { stroke: #7b8794; stroke-width: 0.6 }
  .observed.av { stroke: #2f9e44; stroke-width: 0.8 }
  .observed.focal { stroke: #1c7ed6; stroke-width: 1.0 }
  .future { stroke: #e03131; stroke-width: 0.5; stroke-dasharray: 1 0.6; opacity: 0.8 }
  .future.other, .future.av { stroke: #f59f9f; stroke-width: 0.3 }
  .prediction { fill: none; stroke: #f08c00; stroke-width: 0.6 }
"""


#: Decimals of the metadata numbers (timestamps, city positions, predictions): micrometres and
#: microseconds, finer than any sensor (they come back to within 5e-7 m and 5e-7 s), and twice
#: as fast to write as the 17-digit round-trip repr.
META_DECIMALS = 6
#: Decimals of map path data: 0.1 mm.
MAP_DECIMALS = 4


def _geometry(xy: np.ndarray, closed: bool = False) -> str:
    """Path data: ``M`` then every point (extra pairs after M are line-tos), :data:`MAP_DECIMALS`.

    A single point becomes a zero-length line so the path keeps a segment.
    """
    if len(xy) == 1:
        xy = np.repeat(xy, 2, axis=0)
    return "M" + fixed(xy, MAP_DECIMALS) + ("Z" if closed else "")


def _bool(v: bool | None) -> str | None:
    return None if v is None else ("true" if v else "false")


def _map_path(m: MapElement) -> str:
    """A map element in city coordinates (the map group carries the city -> SVG transform)."""
    if m._svg is not None and m.attention is None:
        return m._svg
    a = [attr("class", f"map {m.kind}"), attr("data-id", m.id), attr("data-kind", m.kind)]
    for name, v in (("data-turn-direction", m.turn_direction),
                    ("data-is-intersection", _bool(m.is_intersection)),
                    ("data-has-traffic-control", _bool(m.has_traffic_control)),
                    ("data-left-neighbor", m.left_neighbor), ("data-right-neighbor", m.right_neighbor)):
        if v is not None:
            a.append(attr(name, v))
    if m.predecessors:
        a.append(attr("data-predecessors", " ".join(m.predecessors)))
    if m.successors:
        a.append(attr("data-successors", " ".join(m.successors)))
    for k, v in m.attrs.items():
        a.append(attr(f"data-attr-{k}", v))
    if len(m.xy) == 1:
        a.append(raw_attr("data-points", "1"))  # drawn as a zero-length line; one point in truth
    if m.attention is not None:
        return f'<path{"".join(a)}{raw_attr("data-attention", exact(m.attention))} d="{_geometry(m.xy, m.closed)}"/>'
    m._svg = f'<path{"".join(a)} d="{_geometry(m.xy, m.closed)}"/>'
    return m._svg


def _track_attrs(tr: Track) -> tuple[str, str]:
    """The attributes a track's observed and future paths share, escaped once for both: those
    before the number lists and those after them (``data-attr-*``)."""
    head = (attr("data-track-id", tr.track_id) + attr("data-object-type", tr.object_type)
            + attr("data-role", tr.role) + raw_attr("data-observed", tr.observed))
    return head, "".join(attr(f"data-attr-{k}", v) for k, v in tr.attrs.items())


def _track_path(tr: Track, part: str, shared: tuple[str, str], attention: float | None) -> str | None:
    """A track's observed or future frames; the geometry is the city positions themselves."""
    sl = slice(0, tr.observed) if part == "observed" else slice(tr.observed, None)
    xy, ts = tr.xy[sl], tr.timestamps[sl]
    if len(ts) == 0:
        return None
    city_xy = fixed(xy, META_DECIMALS)
    head, tail = shared
    extra = raw_attr("data-attention", exact(attention)) if attention is not None and part == "observed" else ""
    d = f"M{city_xy} {city_xy}" if len(ts) == 1 else f"M{city_xy}"
    return (f'<path{attr("class", f"agent {part} {tr.role}")}{head}'
            f'{raw_attr("data-timestamps", fixed(ts, META_DECIMALS))}{raw_attr("data-city-xy", city_xy)}'
            f'{tail}{extra} d="{d}"/>')


def to_svg(scene: Scene) -> str:
    """The scene as SVG text in the format of the module docstring."""
    t = scene.city_to_svg
    r = scene.radius
    matrix = " ".join(exact(v) for v in t)
    root = [
        '<svg xmlns="http://www.w3.org/2000/svg"',
        f' viewBox="{exact(-r)} {exact(-r)} {exact(2 * r)} {exact(2 * r)}" width="800" height="800"',
        attr("data-svgnet-scene", FORMAT_VERSION), attr("data-scene-id", scene.scene_id),
        attr("data-dataset", scene.dataset), attr("data-city", scene.city),
        raw_attr("data-observed-frames", scene.observed_frames),
        raw_attr("data-frame-timestamps", fixed(scene.frame_timestamps, META_DECIMALS)),
        raw_attr("data-city-to-svg", matrix),
        raw_attr("data-origin", f"{exact(scene.origin[0])} {exact(scene.origin[1])}"),
        raw_attr("data-heading", exact(scene.heading)), raw_attr("data-radius", exact(r)),
        raw_attr("data-has-future", "true" if scene.has_future else "false"), ">",
    ]
    # Map and tracks are written in city coordinates under the city -> SVG transform, so a
    # lane's text is made once per city and a track's geometry is its metadata text.
    city = f' transform="matrix({matrix})"'
    title = escape_text(f"{scene.dataset} {scene.city} {scene.scene_id}", "title")
    out = ["".join(root), f"<title>{title}</title>",
           f"<style>{_STYLE}</style>", f'<g id="map"{city}>']
    order = {k: i for i, k in enumerate(MAP_KINDS)}
    out.extend(_map_path(m) for m in sorted(scene.map, key=lambda m: order.get(m.kind, len(order))))
    out.append(f'</g>\n<g id="agents"{city}>')
    role_order = {"other": 0, "av": 1, "focal": 2}  # the focal track is drawn last, on top
    tracks = sorted(scene.tracks, key=lambda tr: role_order.get(tr.role, 0))
    shared = [_track_attrs(tr) for tr in tracks]
    for tr, sh in zip(tracks, shared):
        p = _track_path(tr, "observed", sh, scene.attention.get(tr.track_id))
        if p:
            out.append(p)
    out.append(f'</g>\n<g id="ground-truth" class="ground-truth"{city}>')
    for tr, sh in zip(tracks, shared):
        p = _track_path(tr, "future", sh, None)
        if p:
            out.append(p)
    out.append("</g>")
    if scene.predictions is not None:
        pr = scene.predictions
        out.append(f'<g id="predictions"{attr("data-model", pr.model)}{city}>')
        for k, (xy, p) in enumerate(zip(pr.xy, pr.probabilities)):
            cxy = fixed(xy, META_DECIMALS)
            d = f"M{cxy}" if pr.bezier is None else pr.path_data(k)
            out.append(f'<path class="prediction"{raw_attr("data-mode", k)}{raw_attr("data-probability", exact(p))}'
                       f'{raw_attr("data-city-xy", cxy)} d="{d}"/>')
        out.append("</g>")
    out.append("</svg>\n")
    return "\n".join(out)


def write(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene file atomically."""
    from ..files import write_atomic

    write_atomic(path, to_svg(scene))


# -- reading --------------------------------------------------------------------------------

def _floats(text: str | None) -> np.ndarray:
    if not text:
        return np.zeros(0)
    return np.array(text.split(), dtype=np.float64)


def _xy(text: str | None) -> np.ndarray:
    if not text:
        return np.zeros((0, 2))
    return np.array(text.split(), dtype=np.float64).reshape(-1, 2)


def _opt_bool(v: str | None) -> bool | None:
    return None if v is None else v == "true"


def _finite(values, source, what: str):
    """``values`` (a number or an array) when every one is finite; else InputError naming the
    file and the field: a NaN or an infinity read here would spread into every tensor, loss
    and metric downstream, so the reader is where it stops."""
    a = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(a)
    if bad.any():
        first = a.ravel()[int(np.argmax(bad.ravel()))]
        where = f" (value {int(np.argmax(bad.ravel())) + 1} of {a.size})" if a.size > 1 else ""
        raise InputError(f"{source}: {what} holds {float(first)!r}{where}: positions, times and numbers "
                         "must be finite")
    return values


def is_scene(drawing) -> bool:
    return "svgnet-scene" in drawing.data


def is_scene_file(path: str | os.PathLike) -> bool:
    """Cheap test on the file's head: does its root carry ``data-svgnet-scene``?"""
    try:
        with open(path, "rb") as fh:
            head = fh.read(16384)
    except OSError:
        return False
    root = head.find(b"<svg")
    return root >= 0 and b"data-svgnet-scene=" in head[root:head.find(b">", root) + 1 or None]


#: The data-* number lists of track paths that a FlatDrawing may hold parsed (timestamps, city xy).
TRACK_NUMBERS = ("timestamps", "city-xy")


def _no_numbers(p):
    return None, None


def _path_items(d, only: str | None = None):
    """(classes, data, p) per path with ``subpaths_of(p)`` and ``track_numbers(p)``: ``d`` a
    Drawing, or a :class:`svgkit.ingest.FlatDrawing` whose subpaths are made only when asked
    for and whose track number lists may be parsed already (``(timestamps, xy)``, each
    finite, or None: parse the text). ``only``: just the paths of that class."""
    if not hasattr(d, "datas"):
        return ((p.classes, p.data, p) for p in d.paths if only is None or only in p.classes), \
            (lambda p: p.subpaths), _no_numbers
    if only is None:
        items = zip(d.classes, d.datas, range(len(d.datas)))
    else:  # one comprehension over the classes: a scene's map and track paths are passed over fast
        items = [(c, d.datas[i], i) for i, c in enumerate(d.classes) if only in c]
    if d.numeric != TRACK_NUMBERS:
        return items, d.subpaths, _no_numbers
    nums, spans = d.numbers, d.numspans

    def track_numbers(i):
        s = spans[i]
        if s is None:
            return None, None
        a, b, c, e = s
        return (nums[a:b] if a >= 0 else None), (nums[c:e].reshape(-1, 2) if c >= 0 and (e - c) % 2 == 0 else None)

    return items, d.subpaths, track_numbers


def from_drawing(d, future: bool = False, maps: bool = True, tracks: bool = True) -> Scene:
    """Build a Scene from a loaded scene drawing; the ground-truth future only if ``future``,
    the map elements only if ``maps`` (a model reads the map from the drawing's paths), the
    tracks only if ``tracks`` (:func:`track_table` reads them as one table).

    ``d`` is a :class:`~svgkit.drawing.Drawing` or what :func:`svgkit.ingest.flatten` gives
    for the same file (the same Scene)."""
    meta = d.data
    version = meta.get("svgnet-scene")
    if version is None:
        raise InputError(f"{d.source}: not a scene file (no data-svgnet-scene on the root)")
    if version != FORMAT_VERSION:
        raise InputError(f"{d.source}: scene format version {version!r}; this svgkit reads {FORMAT_VERSION!r}")
    src = d.source
    try:
        matrix = _finite(_floats(meta["city-to-svg"]), src, "data-city-to-svg")
        t = Affine(*(float(v) for v in matrix))
        to_city = t.inverse()
        origin = tuple(float(v) for v in _finite(_floats(meta["origin"]), src, "data-origin"))
        if len(origin) != 2:
            raise InputError(f"{src}: data-origin has {len(origin)} numbers, expected 2")
        want_tracks = tracks
        tracks: dict[str, Track] = {}
        elements: list[MapElement] = []
        pred_xy, pred_p = [], []
        attention: dict[str, float] = {}
        # Without maps and tracks only the predictions are left to read.
        items, subpaths_of, track_numbers = _path_items(d, None if maps or want_tracks else "prediction")
        for cls, data, p in items:
            if "map" in cls:
                if not maps:
                    continue
                sp = subpaths_of(p)[0]
                xy = to_city.apply(np.concatenate([sp.points[:1, 0], sp.points[:, 3]]))
                if data.get("points") == "1":
                    xy = xy[:1]
                _finite(xy, src, f"map element {data.get('id', '?')}: the path data")
                att = data.get("attention")
                elements.append(MapElement(
                    id=data["id"], kind=data["kind"], xy=xy, closed=sp.closed,
                    turn_direction=data.get("turn-direction"),
                    is_intersection=_opt_bool(data.get("is-intersection")),
                    has_traffic_control=_opt_bool(data.get("has-traffic-control")),
                    predecessors=tuple(data.get("predecessors", "").split()),
                    successors=tuple(data.get("successors", "").split()),
                    left_neighbor=data.get("left-neighbor"), right_neighbor=data.get("right-neighbor"),
                    attrs={k[5:]: v for k, v in data.items() if k.startswith("attr-")},
                    attention=_finite(float(att), src, f"map element {data['id']}: data-attention")
                    if att is not None else None,
                ))
            elif "agent" in cls:
                if not want_tracks:
                    continue
                part = "future" if "future" in cls else "observed"
                if part == "future" and not future:
                    continue
                tid = data["track-id"]
                ts, xy = track_numbers(p)  # parsed and finite already, or None
                ts_text, xy_text = ts is None, xy is None
                if ts_text:
                    ts = _floats(data.get("timestamps"))
                if xy_text:
                    xy = _xy(data.get("city-xy"))
                if len(ts) != len(xy):
                    raise InputError(f"{src}: track {tid}: {len(ts)} timestamps but {len(xy)} positions")
                if ts_text:
                    _finite(ts, src, f"track {tid} ({part}): data-timestamps")
                if xy_text:
                    _finite(xy, src, f"track {tid} ({part}): data-city-xy")
                if "attention" in data:
                    attention[tid] = _finite(float(data["attention"]), src, f"track {tid}: data-attention")
                tr = tracks.get(tid)
                if tr is None:  # the track's first part: its arrays as read, no copy (nothing writes into them)
                    tracks[tid] = Track(tid, data.get("object-type", ""), data.get("role", "other"), ts, xy,
                                        int(data.get("observed", 0)),
                                        {k[5:]: v for k, v in data.items() if k.startswith("attr-")})
                elif part == "observed":
                    tr.timestamps, tr.xy = np.concatenate([ts, tr.timestamps]), np.concatenate([xy, tr.xy])
                else:
                    tr.timestamps, tr.xy = np.concatenate([tr.timestamps, ts]), np.concatenate([tr.xy, xy])
            elif "prediction" in cls:
                mode = data.get("mode", len(pred_xy))
                pred_xy.append(_finite(_xy(data.get("city-xy")), src, f"prediction {mode}: data-city-xy"))
                pred_p.append(_finite(float(data.get("probability", "nan")), src,
                                      f"prediction {mode}: data-probability"))
        predictions = None
        if pred_xy:
            predictions = Prediction(np.stack(pred_xy), np.array(pred_p))
        frames = _finite(_floats(meta.get("frame-timestamps")), src, "data-frame-timestamps")
        observed_frames = int(meta["observed-frames"])
        if not future:
            frames = frames[:observed_frames]
        heading = _finite(float(meta["heading"]), src, "data-heading")
        _check_frame(t, city_to_svg(origin, heading), src)
        return Scene(
            scene_id=meta["scene-id"], dataset=meta.get("dataset", ""), city=meta.get("city", ""),
            observed_frames=observed_frames, frame_timestamps=frames,
            tracks=list(tracks.values()), map=elements, origin=(origin[0], origin[1]),
            heading=heading,
            radius=_finite(float(meta["radius"]), src, "data-radius"),
            has_future=meta.get("has-future") == "true", predictions=predictions, attention=attention,
        )
    except (KeyError, ValueError, IndexError, ZeroDivisionError) as e:
        raise InputError(f"{src}: broken scene metadata: {type(e).__name__}: {e}") from None


#: How far the stored city -> SVG map may be from the one its origin and heading give: the
#: rotation part (unitless) and the translation (metres); the writer stores both exactly.
FRAME_TOLERANCE = (1e-6, 1e-3)


def _check_frame(stored: Affine, expected: Affine, src) -> None:
    """Raise InputError unless ``data-city-to-svg`` is the map of ``data-origin`` and
    ``data-heading``: the map's city coordinates are read through the first, the tracks'
    focal frame is made from the other two, and where they differ every sample of the scene
    would put the roads and the agents in different places."""
    rot, shift = FRAME_TOLERANCE
    if (max(abs(a - b) for a, b in zip(stored[:4], expected[:4])) > rot
            or max(abs(a - b) for a, b in zip(stored[4:], expected[4:])) > shift):
        raise InputError(f"{src}: data-city-to-svg ({' '.join(f'{v:.6g}' for v in stored)}) is not the map of "
                         f"data-origin and data-heading ({' '.join(f'{v:.6g}' for v in expected)}): the map and "
                         f"the tracks would disagree")


@dataclass
class TrackTable:
    """Every track point of a scene in one table: the points of track 0, then of track 1...

    ids, roles : per track, in order of first appearance in the file (``Scene.tracks``' order).
    track : [n] int64, the track of each point.
    timestamps : [n] float64 seconds; xy : [n, 2] float64 city frame, metres. Per track, the
        points in the order :class:`Track` holds them (observed part, then future).
    """

    ids: list[str]
    roles: list[str]
    track: np.ndarray
    timestamps: np.ndarray
    xy: np.ndarray


def track_table(d, future: bool = False) -> TrackTable:
    """The tracks of ``from_drawing(d, future, maps=False)`` as one :class:`TrackTable`.

    For a :class:`svgkit.ingest.FlatDrawing` whose track numbers the core parsed, built
    from its number buffer without a :class:`Track` per track; any other drawing, or a
    track part out of the ordinary (unparsed or mismatched number lists, an attention
    value, a non-numeric ``data-observed``), goes through :func:`from_drawing`, which reads
    it or raises its error.
    """
    fast = _flat_track_table(d, future) if getattr(d, "numeric", None) == TRACK_NUMBERS else None
    if fast is not None:
        return fast
    tracks = from_drawing(d, future=future, maps=False).tracks
    n = [len(t.timestamps) for t in tracks]
    return TrackTable([t.track_id for t in tracks], [t.role for t in tracks],
                      np.repeat(np.arange(len(tracks), dtype=np.int64), n),
                      np.concatenate([t.timestamps for t in tracks]) if tracks else np.zeros(0),
                      np.concatenate([t.xy for t in tracks]) if tracks else np.zeros((0, 2)))


def _flat_track_table(d, future: bool) -> TrackTable | None:
    """The table from a FlatDrawing's number buffer, or None for a track part out of the
    ordinary; the compiled core's ``track_table_flat`` gives the same (it may also answer
    None where this would not, for input it leaves to the reference)."""
    fast = getattr(accel.core, "track_table_flat", None)
    if fast is not None:
        got = fast(d.classes, d.datas, d.numspans, d.numbers, future)
        if got is None:
            return None
        ids, roles, track, ts, xy = got
        return TrackTable(ids, roles, np.frombuffer(track, np.int64), np.frombuffer(ts, np.float64),
                          np.frombuffer(xy, np.float64).reshape(-1, 2))
    return _flat_track_table_reference(d, future)


def _flat_track_table_reference(d, future: bool) -> TrackTable | None:
    index: dict[str, int] = {}
    roles: list[str] = []
    parts = []  # (track, order key, ts slice, xy slice)
    spans, classes, datas = d.numspans, d.classes, d.datas
    for i in [i for i, cls in enumerate(classes) if "agent" in cls]:  # a comprehension: map paths skipped fast
        cls, data = classes[i], datas[i]
        if "map" in cls:
            continue
        is_future = "future" in cls
        if is_future and not future:
            continue
        s = spans[i]
        tid = data.get("track-id")
        if s is None or tid is None or "attention" in data:
            return None
        a, b, c, e = s
        if a < 0 or c < 0 or 2 * (b - a) != e - c:
            return None
        k = index.get(tid)
        if k is None:
            if not data.get("observed", "0").isdigit():
                return None
            k = index[tid] = len(roles)
            roles.append(data.get("role", "other"))
            key = 0
        else:  # from_drawing prepends a later observed part and appends a later future one
            key = i if is_future else -i
        parts.append((k, key, a, b, c, e))
    if not parts:
        return TrackTable([], [], np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)))
    parts.sort(key=lambda q: (q[0], q[1]))
    k, _, a, b, c, e = np.array(parts, dtype=np.int64).T
    nums = d.numbers
    n = b - a
    # The spans' numbers gathered by one index array each (a slice per part costs more).
    return TrackTable(list(index), roles, np.repeat(k, n), nums[concat_ranges(a, n)],
                      nums[concat_ranges(c, 2 * n)].reshape(-1, 2))



def read(path: str | os.PathLike, future: bool = False) -> Scene:
    """Read a scene file through :func:`svgkit.load`. The ground truth is read only with ``future=True``.

    Raises InputError naming the file when it is not a (readable) scene.
    """
    from ..reader import load

    return from_drawing(load(path), future=future)


def inspect_dict(scene: Scene) -> dict:
    """The JSON object of ``svgkit inspect --json`` (city frame, metres, seconds)."""
    return {
        "scene_id": scene.scene_id,
        "dataset": scene.dataset,
        "city": scene.city,
        "observed_frames": scene.observed_frames,
        "has_future": scene.has_future,
        "origin": list(scene.origin),
        "heading": scene.heading,
        "agents": [{
            "track_id": t.track_id, "object_type": t.object_type, "role": t.role,
            "observed": t.observed, "timestamps": t.timestamps.tolist(), "xy": t.xy.tolist(),
        } for t in scene.tracks],
        "lanes": [{
            "id": m.id, "turn_direction": m.turn_direction, "is_intersection": m.is_intersection,
            "has_traffic_control": m.has_traffic_control, "points": int(len(m.xy)),
            "predecessors": list(m.predecessors), "successors": list(m.successors),
        } for m in scene.lanes()],
        "map_elements": {k: sum(m.kind == k for m in scene.map) for k in MAP_KINDS},
    }
