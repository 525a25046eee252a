"""Scene SVGs -> fixed-shape samples in the focal frame: the cache's reader and the uncached dataset.

Every SVG comes in through svgkit: ``svgkit.flatten`` (the compiled walker: geometry,
ids, classes and data, exactly as ``svgkit.load`` gives them, for scenes whose sheets cannot
change geometry) or else ``svgkit.load`` parses it, ``svgkit.scenes.from_drawing`` reads the
tracks, the map rows are packed by svgkit's tensor packing. No parser of svgnet's own.

Frames (see :mod:`svgkit.scenes.frames`). The **focal frame**: origin at the focal agent's last
observed position, +x along its heading, +y to its left, metres. A scene's SVG user space
is the focal frame with y flipped, so map geometry is mapped by ``(x, y) -> (x, -y)``;
tracks are mapped from their exact city coordinates (metadata, 6 decimals) through
``scene.city_to_svg`` and the same flip.

Shape letters: ``P`` map rows (``cfg.max_paths``), ``S`` commands per row
(``cfg.max_commands``), ``T`` observed steps (``cfg.t_obs``), ``N`` other agents
(``cfg.max_agents``), ``H`` future steps (``cfg.t_pred``), ``B`` batch.

A sample (:func:`load_sample`), focal frame, metres:

=================  ===================  ==================================================
key                shape, dtype         meaning
=================  ===================  ==================================================
``path_cmd``       [P, S] int64         svgkit command ids (M=0 L=1 C=2 Z=3); END=4 pads
``path_args``      [P, S, 4, 2] f32     slots start, control 1, control 2, end; 0 unused
``path_arg_mask``  [P, S, 4] bool       which slots a command uses
``path_cmd_mask``  [P, S] bool          real commands (not END)
``path_mask``      [P] bool             rows that hold a map path
``path_kind``      [P] int64            index into ``config.PATH_KINDS`` (0 on padding)
``hist``           [T, 2] f32           focal agent's last T observed frames; hist[-1] = 0
``hist_mask``      [T] bool             frames where the focal agent was seen
``agents``         [N, T, 2] f32        other agents on the same frames, nearest first
``agents_mask``    [N, T] bool          frames where each agent was seen
``agents_valid``   [N] bool             rows that hold an agent
``future``         [H, 2] f32           focal agent's next H frames (0 when unknown)
``future_mask``    [H] bool             frames with ground truth (all False: test split)
``raster``         [3, R, R] uint8      only when ``cfg.raster`` = R > 0: the same map
                                        paths rendered by cairosvg (RGB, SVG y-down)
=================  ===================  ==================================================

Masked entries are 0 (``path_cmd`` padding is END, svgkit's pad token). Map rows are the
map paths nearest to the origin (distance of their nearest point) within
``cfg.path_radius``, nearest first; a path longer than S commands takes several
consecutive rows (svgkit splits it), and rows beyond P are dropped. Other agents are the
``cfg.max_agents`` tracks seen in the observed window nearest to the origin at the last
observed frame (at their last observed position when absent from it). All tracks are
aligned on the scene's frame index (``data-frame-timestamps``), not on time.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, replace

import numpy as np
import torch

import svgkit
import svgkit.scenes
from svgkit import FlatDrawing, rasterize
from svgkit.scenes import TRACK_NUMBERS

from ..cache import Reader, sample_files
from ..config import PATH_KINDS, DataConfig
from ..drawings import KEYS as PATH_KEYS
from ..drawings import path_arrays, path_fields

_KIND_INDEX = {k: i for i, k in enumerate(PATH_KINDS)}
_FLIP = svgkit.Affine(1.0, 0.0, 0.0, -1.0, 0.0, 0.0)  # SVG user space <-> focal frame
#: read_sample tries svgkit.flatten before svgkit.load (False: always load; for
#: differential tests and benchmarks).
FLAT = True
#: Paths whose geometry read_sample never reads (the tracks: their numbers are metadata), so
#: svgkit.flatten leaves their path data unparsed.
_NO_GEOMETRY = ("agent",)

#: The sample's tensor keys, in order (``raster`` follows when the config asks for it).
KEYS = PATH_KEYS + ("hist", "hist_mask", "agents", "agents_mask", "agents_valid", "future", "future_mask")


def sample_fields(cfg: DataConfig) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of every sample key for ``cfg`` (see the module docstring)."""
    P, S, T, N, H = cfg.max_paths, cfg.max_commands, cfg.t_obs, cfg.max_agents, cfg.t_pred
    f32, b = np.dtype(np.float32), np.dtype(bool)
    return {
        **path_fields(P, S),
        "hist": ((T, 2), f32), "hist_mask": ((T,), b),
        "agents": ((N, T, 2), f32), "agents_mask": ((N, T), b), "agents_valid": ((N,), b),
        "future": ((H, 2), f32), "future_mask": ((H,), b),
        **({"raster": ((3, cfg.raster, cfg.raster), np.dtype(np.uint8))} if cfg.raster else {}),
    }


@dataclass(frozen=True)
class SampleMeta:
    """What a sample needs besides its tensors.

    scene_id, path : the scene's id and its file.
    city : the dataset's city name ("" when unknown).
    origin : (x, y) city frame, metres: the focal agent's last observed position.
    heading : radians, counter-clockwise from the city +x axis: the focal frame's +x.
    path_ids, agent_ids : the map element id of each path row and the track id of each
        agent slot (for attention); empty when read back from the cache.
    """

    scene_id: str
    path: str
    city: str
    origin: tuple[float, float]
    heading: float
    path_ids: tuple[str, ...] = ()
    agent_ids: tuple[str, ...] = ()

    def to_city(self, xy: np.ndarray) -> np.ndarray:
        """Focal-frame points ``[..., 2]`` (metres) -> city frame (metres), e.g. predictions.

        >>> m = SampleMeta("s", "s.svg", "", (10.0, 5.0), math.pi / 2)
        >>> m.to_city(np.array([[1.0, 0.0], [0.0, 0.0]])).round(9).tolist()
        [[10.0, 6.0], [10.0, 5.0]]
        """
        xy = np.asarray(xy, dtype=np.float64)
        c, s = math.cos(self.heading), math.sin(self.heading)
        x, y = xy[..., 0], xy[..., 1]
        return np.stack([self.origin[0] + c * x - s * y, self.origin[1] + s * x + c * y], axis=-1)


def _map_rows(d, cfg: DataConfig) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """The nearest map paths as command tensors in the focal frame with their kinds, and each row's element id.

    ``d`` is the scene's Drawing or its :class:`svgkit.FlatDrawing` (the same
    geometry): for a flat one, Paths are made only for the selected rows.
    """
    P, S = cfg.max_paths, cfg.max_commands
    if isinstance(d, FlatDrawing):
        # The same selection; the rows packed straight from the flat arrays (Paths are
        # made only for the raster, or where to_tensors must raise).
        chosen = _nearest_flat(d, cfg)
        datas = [d.datas[i] for i in chosen]
        nearby = d.drawing(chosen) if cfg.raster else None
        t = d.to_tensors(P, S, chosen)
    else:
        maps = [p for p in d.paths if "map" in p.classes and p.data.get("kind") in _KIND_INDEX]
        if maps:
            # Nearest point of every path to the origin (SVG user space and the focal frame
            # differ by a flip: the same distances), one reduceat over all points.
            pts = np.concatenate([sp.points.reshape(-1, 2) for p in maps for sp in p.subpaths])
            counts = np.array([sum(sp.points.shape[0] * 4 for sp in p.subpaths) for p in maps])
            d2 = np.einsum("ij,ij->i", pts, pts)
            near = np.sqrt(np.minimum.reduceat(d2, np.cumsum(counts) - counts))
            order = np.argsort(near, kind="stable")
            order = order[near[order] <= cfg.path_radius][:P]
            maps = [maps[i] for i in order]
        nearby = replace(d, paths=maps, warnings=[])
        t = nearby.to_tensors(max_paths=P, max_commands=S)
        datas = [p.data for p in maps]
    # SVG user space -> focal frame, (x, y) -> (x, -y): exact, and cheaper on the tensor; only
    # the used slots, so the unused ones stay +0.0 (no -0.0 to clean up in path_arrays).
    y = t.args[..., 1]
    np.negative(y, out=y, where=t.arg_mask)
    extra = {"raster": _raster(nearby, cfg)} if cfg.raster else {}
    kind = np.zeros(P, dtype=np.int64)
    rows = t.path_mask
    kind[rows] = [_KIND_INDEX[datas[i]["kind"]] for i in t.path_index[rows].tolist()]
    ids = tuple(datas[i].get("id", "") for i in t.path_index[rows].tolist())
    return ids, {**path_arrays(t, kind, clean=True), **extra}


def _nearest_flat(f: FlatDrawing, cfg: DataConfig) -> list[int]:
    """_map_rows' selection on a FlatDrawing: the indices of the same paths in the same
    order (the same per-point squared distances, minimum per path, square root, stable
    sort)."""
    kinds, classes = _KIND_INDEX, f.classes
    sel = [i for i, dt in enumerate(f.datas) if dt.get("kind") in kinds and "map" in classes[i]]
    return f.nearest(sel, cfg.path_radius, cfg.max_paths)


#: Raster channel (R, G, B) and stroke width in metres of each map kind: one colour channel per
#: kind so the CNN can tell them apart; drivable area filled.
_RASTER_STYLE = {
    "centerline": svgkit.PathStyle(fill="none", stroke="#ff0000", stroke_width=1.0),
    "boundary": svgkit.PathStyle(fill="none", stroke="#00ff00", stroke_width=0.5),
    "crosswalk": svgkit.PathStyle(fill="#0000ff"),
    "drivable_area": svgkit.PathStyle(fill="#000080"),
}
_RASTER_ORDER = ("drivable_area", "crosswalk", "boundary", "centerline")  # painted bottom to top


def _raster(nearby: svgkit.Drawing, cfg: DataConfig) -> np.ndarray:
    """The map paths rasterized: [3, R, R] uint8, SVG user space (focal frame, y down),
    the square of half side ``cfg.path_radius`` around the focal agent, black background.

    One merged path per kind keeps cairosvg's per-element cost out of it (~5x faster than
    rendering each map element with its own style).
    """
    r = cfg.path_radius
    merged = [svgkit.Path([sp for p in nearby.paths if p.data.get("kind") == kind for sp in p.subpaths],
                          _RASTER_STYLE[kind]) for kind in _RASTER_ORDER]
    square = svgkit.Drawing([p for p in merged if p.subpaths], (-r, -r, 2 * r, 2 * r), cfg.raster, cfg.raster)
    rgb = rasterize(square.to_svg(precision=2), cfg.raster, background="black")
    return np.ascontiguousarray(rgb.transpose(2, 0, 1))


def read_sample(path: str | os.PathLike, cfg: DataConfig, future: bool = True,
                drawing: svgkit.Drawing | None = None) -> tuple[dict[str, np.ndarray], SampleMeta]:
    """One scene file -> (sample arrays, metadata); see the module docstring for the arrays.

    Parameters
    ----------
    path : a scene SVG (see :mod:`svgkit.scenes`).
    future : read the ground truth (``future``, ``future_mask``); without it, or in a
        test-split scene, they are zeros and False.
    drawing : ``svgkit.load(path)`` when the caller has it already (predict reads the
        scene once for the sample and for writing the prediction back).

    Raises
    ------
    svgkit.InputError : naming the file: not SVG, not a scene, no focal track, or fewer
        observed focal frames than ``cfg.t_obs``.
    """
    name = str(path)
    d = drawing
    if d is None:
        # The fast path: the scene's geometry and attributes straight from the bytes, no
        # styles, Paths only for the map rows kept (svgkit.flatten); a document
        # outside its subset (or one it cannot read) goes through svgkit.load.
        try:
            d = svgkit.flatten(path, numeric=TRACK_NUMBERS, skip=_NO_GEOMETRY) if FLAT else None
            if d is not None and len(d.skipped) and any("map" in d.classes[i] for i in d.skipped.tolist()):
                d = svgkit.flatten(path, numeric=TRACK_NUMBERS)  # a map path of that class: its geometry counts
        except svgkit.SvgkitError:
            d = None
        if d is None:
            d = svgkit.load(path)
    scene = svgkit.scenes.from_drawing(d, future=future, maps=False, tracks=False)
    table = svgkit.scenes.track_table(d, future)  # every track point at once, no Track objects
    focal = next((k for k, role in enumerate(table.roles) if role == "focal"), None)
    if focal is None:
        raise svgkit.InputError(f"{name}: no focal track")
    T, H, N = cfg.t_obs, cfg.t_pred, cfg.max_agents
    F = scene.observed_frames
    start = F - T  # the history window: frames start .. F - 1
    w = svgkit.scenes.track_windows(table, scene.frame_timestamps, _FLIP @ scene.city_to_svg, focal, F, T, H, N)
    if start < 0 or w.n_obs < T:
        raise svgkit.InputError(f"{name}: the focal track has {w.n_obs} observed frames; "
                                f"the data config needs t_obs = {T}")
    if not future:
        w.future[:], w.future_mask[:] = 0.0, False

    path_ids, out = _map_rows(d, cfg)
    out.update(hist=w.hist, hist_mask=w.hist_mask, agents=w.agents, agents_mask=w.agents_mask,
               agents_valid=w.agents_mask.any(axis=1), future=w.future, future_mask=w.future_mask)
    meta = SampleMeta(scene.scene_id, name, scene.city, (float(scene.origin[0]), float(scene.origin[1])),
                      float(scene.heading), path_ids, tuple(table.ids[k] for k in w.agents_track))
    arrays = {k: out[k] for k in sample_fields(cfg)}
    check_sample(arrays, name)
    return arrays, meta


#: Focal-frame coordinates beyond this (metres) are no road scene: a corrupt number that would
#: overflow float32 losses (squares of 1e19 are infinite) is refused with the file's name.
MAX_ABS_M = 1e6


def check_sample(arrays: dict[str, np.ndarray], name: str) -> None:
    """Raise svgkit.InputError naming the file and the field when a float array of a sample
    holds a NaN, an infinity or a coordinate beyond :data:`MAX_ABS_M` (the last line of
    defence: svgkit's scene reader refuses non-finite metadata before this)."""
    for k, a in arrays.items():
        if a.dtype.kind != "f" or not a.size:
            continue
        if np.abs(a).max() <= MAX_ABS_M:  # one pass: False for a NaN and an infinity too
            continue
        bad = ~np.isfinite(a)
        if bad.any():
            raise svgkit.InputError(f"{name}: the sample's {k} holds {int(bad.sum())} NaN or infinite values")
        big = np.abs(a) > MAX_ABS_M
        if big.any():
            raise svgkit.InputError(f"{name}: the sample's {k} holds a coordinate of {float(a[big].flat[0]):.4g} m "
                                    f"(beyond {MAX_ABS_M:.0e} m from the focal agent: a corrupt number?)")


def load_sample(path: str | os.PathLike, cfg: DataConfig, future: bool = True) -> dict[str, np.ndarray]:
    """One scene file -> sample arrays (the keys of the module docstring, focal frame, metres).

    The metadata (scene id, file, origin and heading to map predictions back to the city
    frame) comes from :func:`read_sample`. Raises svgkit.InputError naming the file.
    """
    return read_sample(path, cfg, future)[0]


class SceneFiles(torch.utils.data.Dataset):
    """Scene SVGs as a torch Dataset read straight from the files: no cache, each item parsed
    by :func:`read_sample` when it is asked for (in the DataLoader's workers).

    The files are the dataset: nothing is built first and nothing is written. A scene that
    cannot be read gives ``None`` (which :func:`svgnet.engine.loop.collate` leaves out) and
    one warning per process naming the file, as it is met; the cache
    (:class:`svgnet.cache.CachedSamples` with :data:`SCENES`) finds them all up front instead
    and lists them in ``failures``. Items and ``meta(i)`` as the cached samples'.
    """

    def __init__(self, files_or_folder, cfg: DataConfig, warn=None):
        self.cfg = cfg
        self.files = [str(p) for p in sample_files(files_or_folder)]
        self.failures: list[tuple[str, str]] = []  # (file, reason), as met in this process
        self.repairs: list[str] = []
        self._warn = warn

    def __len__(self) -> int:
        return len(self.files)

    def _read(self, i: int):
        name = self.files[i]
        try:
            return read_sample(name, self.cfg)
        except svgkit.SvgkitError as e:
            if not any(f == name for f, _ in self.failures):
                self.failures.append((name, str(e)))
                msg = f"warning: skipped {e}" if name in str(e) else f"warning: skipped {name}: {e}"
                (self._warn or (lambda m: print(m, file=sys.stderr)))(msg)
            return None

    def __getitem__(self, i: int) -> dict[str, torch.Tensor] | None:
        if not -len(self) <= i < len(self):
            raise IndexError(f"index {i} out of range for {len(self)} scenes")
        got = self._read(i)
        return None if got is None else {k: torch.from_numpy(v) for k, v in got[0].items()}

    def meta(self, i: int) -> SampleMeta:
        """Item i's scene id, file, city, and focal origin and heading (city frame); parses the file."""
        got = self._read(i)
        if got is None:
            raise svgkit.InputError(dict(self.failures)[self.files[i]])
        return got[1]


def _read_entry(path: str, cfg: DataConfig) -> tuple[dict[str, np.ndarray], dict]:
    """The cache's reading of one scene: the sample, its origin and heading, and its id and city."""
    arrays, meta = read_sample(path, cfg, future=True)
    arrays["origin"] = np.array(meta.origin)
    arrays["heading"] = np.array(meta.heading)
    return arrays, {"scene_id": meta.scene_id, "city": meta.city}


def _extra_fields(cfg: DataConfig) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    return {"origin": ((2,), np.dtype(np.float64)), "heading": ((), np.dtype(np.float64))}


def _meta(about: dict, extras: dict[str, np.ndarray], path: str) -> SampleMeta:
    origin = extras["origin"]
    return SampleMeta(about.get("scene_id", ""), path, about.get("city", ""), (float(origin[0]), float(origin[1])),
                      float(extras["heading"]))


#: Scenes in the cache (:class:`svgnet.cache.CachedSamples`): items with the keys of
#: :func:`sample_fields`, ``meta(i)`` a :class:`SampleMeta` (without path and agent ids).
SCENES = Reader("scene", sample_fields, _read_entry, _extra_fields, _meta)
