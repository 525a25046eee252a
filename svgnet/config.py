"""Configuration dataclasses: what the data looks like, the model, and training.

The defaults are the paper's (Bahari et al. 2021, section IV and the supplementary):
T_obs = 20 observed steps, 30 predicted, d_m = 256, d_h = 40 (= 2 T_obs), d_z = 64,
d_f = 128, d_out = 60 (= 2 x 30), 4-layer 8-head transformers, ReLU.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

#: Map path kinds, in the order of the ``path_kind`` feature.
PATH_KINDS = ("centerline", "boundary", "crosswalk", "drivable_area")
#: ModelConfig.future values (:mod:`svgnet.model.future`).
FUTURES = ("points", "bezier")
#: ModelConfig.arg_embedding values (:mod:`svgnet.model.embedding`).
ARG_EMBEDDINGS = ("linear", "fourier", "quantized")


@dataclass(frozen=True)
class DataConfig:
    """How scene SVGs become tensors. All coordinates: focal frame, metres.

    t_obs, t_pred : observed and predicted steps (Argoverse 1: 20, 30; Argoverse 2: 50, 60).
    max_paths : map paths kept per scene (P), the nearest to the focal agent first.
    max_commands : commands per path row (S); longer paths are split by svgkit.
    max_agents : other agents kept (N), the nearest at the last observed step first.
    path_radius : map paths farther than this (metres) from the focal agent are dropped.
    raster : side in pixels of a cairosvg raster of those map paths (the square of half side
        ``path_radius`` around the focal agent, SVG y-down) stored as ``raster`` [3, R, R]
        uint8 for the rasterized-scene ablation; 0 (the default) stores none.
    """

    t_obs: int = 20
    t_pred: int = 30
    max_paths: int = 64
    max_commands: int = 16
    max_agents: int = 16
    path_radius: float = 60.0
    raster: int = 0

    def cache_key(self) -> str:
        """Changes whenever a field changes: part of the cache's identity."""
        d = asdict(self)
        if not d["raster"]:
            del d["raster"]  # added later: caches built before it existed stay valid
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SvgConfig:
    """How any SVG (an icon, a font glyph) becomes the scene encoder's tensors.

    The drawing is normalized (:meth:`svgkit.Drawing.normalized`, aspect kept) into a
    square of side ``box`` centred on the origin, so its coordinates span the same range as
    a scene's map paths in metres (``[-50, 50]`` for the default 100 against a 60 m path
    radius): a scene encoder pretrained on icons sees familiar numbers. SVG y-down.

    max_paths, max_commands : rows (P) and commands per row (S), as for scenes; longer
        paths are split into rows by svgkit. Keep ``max_commands`` equal to the scenes'
        (16) to transfer the encoder, whose position embedding has that size.
    fit : "viewbox" (the drawing's own frame: glyph size and baseline are kept) or
        "bbox" (the geometry's bounding box fills the square).
    raster : side in pixels of a cairosvg raster stored as ``raster`` [1, R, R] uint8 ink
        (the CNN baselines); 0 stores none.
    canonical : put the command rows in DeepSVG's canonical order first
        (:func:`svgkit.canonicalize`: closed contours clockwise from their top-left
        point, sorted), so two fonts' identical outlines give identical commands. The raster
        is drawn from the drawing as it is.
    """

    max_paths: int = 32
    max_commands: int = 16
    box: float = 100.0
    fit: str = "viewbox"
    raster: int = 0
    canonical: bool = False

    def cache_key(self) -> str:
        # "about": 2 since the reader records the paths each drawing had beyond max_paths rows;
        # a cache built before cannot say which drawings lost contours, so it is rebuilt.
        d = {**asdict(self), "about": 2}
        return "svg-" + hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]


@dataclass(frozen=True)
class ModelConfig:
    """SVG-Net. Names follow the paper; see the module docstring for the defaults.

    d_m : width of the command embedding and of the per-path transformer (DeepSVG: 256).
    d_z : width of every latent the decoder relates (paths, agents, main agent).
    d_f : feed-forward width inside the decoder transformer.
    modes : K predicted trajectories (the paper: 1); K > 1 adds a probability per mode.
    inputs : which inputs the model sees (the paper's input ablation, Table II):
        "history", "history+scene" or "history+scene+agents".
    path_encoder : "transformer" (the paper), "mlp" (ablation: "MLP encoded paths") or
        "raster" (ablation: "Rasterized scene", a ResNet-18 over the map rendered by cairosvg;
        one scene token instead of one per path).
    raster : side in pixels of that raster, used only when path_encoder is "raster" (training
        then sets ``DataConfig.raster`` to it, so the cache stores rasters). Default: 64
        (1.9 m per pixel over the default 120 m square).
    history_encoder : "residual" (the paper) or "transformer" (ablation).
    shared_layers : ALBERT-style weight sharing across transformer layers (ablation).
    future : how the head gives each future (:mod:`svgnet.model.future`): "points" (the paper:
        t_pred x 2 free coordinates) or "bezier" (a C2 cubic spline of ``future_segments``
        Bézier segments from the current position, sampled at the t_pred steps). Default:
        "points". A checkpoint written before this field existed holds a "points" model.
    arg_embedding : how a command's 8 argument values enter the command embedding
        (:mod:`svgnet.model.embedding`): "linear" (one linear map of the coordinates),
        "fourier" (that plus a linear map of their sines and cosines at 6 octaves) or
        "quantized" (that plus DeepSVG's lookup table of 256 bins per value). Default:
        "linear"; checkpoints without the field hold a "linear" model.
    future_segments : Bézier segments of a "bezier" future, 1..t_pred. Default: 2 (1.5 s each
        for the 3 s of Argoverse 1: the predictions' jerk 1.06x the ground truth's on the
        simulated towns, where 3 segments left 2.5x; README "Smooth futures").
    """

    t_obs: int = 20
    t_pred: int = 30
    d_m: int = 256
    d_z: int = 64
    d_f: int = 128
    n_heads: int = 8
    n_layers_path: int = 4
    n_layers_dec: int = 4
    n_res_history: int = 4
    n_res_dec: int = 3
    speed_hidden: int = 64
    head_hidden: tuple[int, int] = (128, 128)
    n_path_kinds: int = len(PATH_KINDS)
    max_commands: int = 16
    modes: int = 1
    dropout: float = 0.0
    inputs: str = "history+scene+agents"
    path_encoder: str = "transformer"
    history_encoder: str = "residual"
    shared_layers: bool = False
    arg_embedding: str = "linear"
    raster: int = 64
    future: str = "points"
    future_segments: int = 2

    @property
    def d_h(self) -> int:
        return 2 * self.t_obs


PRESETS: dict[str, dict] = {
    # The paper's model.
    "paper": {},
    # A CPU-sized model: the same architecture, narrower and shallower (about 10x fewer
    # multiply-adds), for training in minutes on a laptop.
    "cpu": {"d_m": 64, "d_z": 64, "d_f": 128, "n_heads": 4, "n_layers_path": 2, "n_layers_dec": 2},
}


def sized(preset: str, **fields) -> ModelConfig:
    """A ModelConfig at the sizes of ``PRESETS[preset]``, with ``fields`` set over them: a field
    the preset also sets (a wider ``cpu`` model: ``d_m=128``) takes the value given here.
    Raises TypeError for a field ModelConfig does not have."""
    return ModelConfig(**{**PRESETS[preset], **fields})


#: TrainConfig.schedule's values.
SCHEDULES = ("auto", "step", "cosine")


@dataclass(frozen=True)
class TrainConfig:
    """Optimization, the same for every task (:func:`svgnet.engine.loop.fit`). The paper: AdamW,
    lr 1e-4 decayed by 0.9 every 2.5 epochs, batch 32, 20 epochs.

    epochs : epochs to train. None: with ``max_minutes``, until the budget runs out or the
        score has not improved for ``patience`` epochs; without it, the task's default (20
        for trajectories, the paper's). Default: None.
    max_minutes : training time budget; the epoch in progress ends there. Default: none.
    patience : epochs without improvement that end a budget-driven run (``epochs=None``).
        Default: 5.
    grad_clip : gradient norm clipping threshold. Default: 5.0.
    lr_decay, lr_decay_every : lr x ``lr_decay`` every ``lr_decay_every`` epochs (1.0: constant),
        the ``step`` schedule.
    schedule : "step": the paper's step decay; "cosine": from ``lr`` down to 1 % of it along a
        half cosine over the run, its steps when ``epochs`` is set, else the ``max_minutes``
        budget's time (so a budget-driven run anneals just as its time runs out, whatever the
        machine's pace); "auto": cosine for a budget-driven run (``epochs=None`` and
        ``max_minutes``), step otherwise. Default: "auto".
    ema : decay per step of the exponential moving average of the weights that validation,
        the score, best.pt and last.pt's ``model`` use (:class:`svgnet.engine.ema.Ema`;
        0: none, the weights as trained). Default: 0.999 (an average over ~1,000 steps).
    warmup : steps over which the lr rises linearly from ``lr / warmup`` to the schedule's
        value (DeepSVG trains its transformers so: 500 steps at lr 1e-3); 0: none. Default: 0.
    """

    epochs: int | None = None
    batch_size: int = 32
    lr: float = 1e-4
    lr_decay: float = 0.9
    lr_decay_every: float = 2.5
    weight_decay: float = 1e-2
    seed: int = 0
    max_minutes: float | None = None
    patience: int = 5
    grad_clip: float = 5.0
    schedule: str = "auto"
    ema: float = 0.999
    warmup: int = 0
    extra: dict = field(default_factory=dict)


# -- validation ------------------------------------------------------------------------------
#
# Configs come from the command line and from checkpoints (files anyone can hand over): a
# string where an int belongs, a negative width or a size that would allocate gigabytes must
# be a one-line error, not a traceback or an out-of-memory kill. ``check_config`` is called by
# training before anything is built and by :func:`svgnet.engine.checkpoint.load` on every stored config.

#: Upper bounds far above any sensible model or scene, low enough that nothing they allow
#: allocates more than a few hundred MB.
LIMITS = {
    "width": 16384,        # d_m, d_z, d_f, speed_hidden, head_hidden
    "layers": 64,          # transformer / residual layers
    "steps": 10000,        # t_obs, t_pred
    "modes": 64,
    "rows": 4096,          # max_paths
    "commands": 1024,      # max_commands
    "agents": 4096,
    "raster": 1024,
    "kinds": 256,
}
#: A sample (every field of one scene or SVG) larger than this is refused.
MAX_SAMPLE_BYTES = 64 * 2**20

_ALLOWED = {
    "inputs": ("history", "history+scene", "history+scene+agents"),
    "path_encoder": ("transformer", "mlp", "raster"),
    "history_encoder": ("residual", "transformer"),
    "arg_embedding": ARG_EMBEDDINGS,
    "future": FUTURES,
    "fit": ("viewbox", "bbox"),
}

_RANGES: dict[str, tuple[float, float]] = {
    "t_obs": (1, LIMITS["steps"]), "t_pred": (1, LIMITS["steps"]),
    "d_m": (1, LIMITS["width"]), "d_z": (1, LIMITS["width"]), "d_f": (1, LIMITS["width"]),
    "speed_hidden": (1, LIMITS["width"]), "n_heads": (1, LIMITS["width"]),
    "n_layers_path": (0, LIMITS["layers"]), "n_layers_dec": (0, LIMITS["layers"]),
    "n_res_history": (0, LIMITS["layers"]), "n_res_dec": (0, LIMITS["layers"]),
    "n_path_kinds": (1, LIMITS["kinds"]), "max_commands": (1, LIMITS["commands"]),
    "modes": (1, LIMITS["modes"]), "max_paths": (1, LIMITS["rows"]), "max_agents": (0, LIMITS["agents"]),
    "future_segments": (1, LIMITS["steps"]),
    "epochs": (1, 10**7), "batch_size": (1, 2**20), "patience": (1, 10**7), "warmup": (0, 10**9),
}


def _type_ok(value, annotation: str) -> bool:
    a = annotation.replace(" ", "")
    if a in ("float|None", "int|None"):
        return value is None or _type_ok(value, a[:-5])
    if a == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if a == "float":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if a == "bool":
        return isinstance(value, bool)
    if a == "str":
        return isinstance(value, str)
    if a == "dict":
        return isinstance(value, dict)
    if a.startswith("tuple[int"):
        return isinstance(value, tuple) and all(_type_ok(v, "int") for v in value)
    return True


def config_problems(cfg) -> list[str]:
    """What is wrong with a config (DataConfig, SvgConfig, ModelConfig, TrainConfig): [] when nothing."""
    import dataclasses
    import math

    name = type(cfg).__name__
    out: list[str] = []
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if not _type_ok(v, str(f.type)):
            out.append(f"{name}.{f.name} is {v!r} ({type(v).__name__}), expected {f.type}")
            continue
        if isinstance(v, float) and not math.isfinite(v):
            out.append(f"{name}.{f.name} is {v!r}, expected a finite number")
        elif f.name in _RANGES and isinstance(v, int):
            lo, hi = _RANGES[f.name]
            if not lo <= v <= hi:
                out.append(f"{name}.{f.name} is {v}, expected {lo}..{hi}")
        elif f.name in _ALLOWED and v not in _ALLOWED[f.name]:
            out.append(f"{name}.{f.name} is {v!r}, expected one of {', '.join(_ALLOWED[f.name])}")
    if out:
        return out
    if isinstance(cfg, ModelConfig):
        if any(not 1 <= h <= LIMITS["width"] for h in cfg.head_hidden) or not 1 <= len(cfg.head_hidden) <= 8:
            out.append(f"{name}.head_hidden is {list(cfg.head_hidden)}, expected 1..8 widths of 1..{LIMITS['width']}")
        if not 0.0 <= cfg.dropout < 1.0:
            out.append(f"{name}.dropout is {cfg.dropout}, expected 0 <= dropout < 1")
        if not 1 <= cfg.raster <= LIMITS["raster"]:
            out.append(f"{name}.raster is {cfg.raster}, expected 1..{LIMITS['raster']}")
        if cfg.future_segments > cfg.t_pred:
            out.append(f"{name}.future_segments is {cfg.future_segments}, expected at most t_pred = {cfg.t_pred}")
        for w in ("d_m", "d_z"):
            if getattr(cfg, w) % cfg.n_heads:
                out.append(f"{name}.{w} = {getattr(cfg, w)} is not divisible by n_heads = {cfg.n_heads}")
    elif isinstance(cfg, (DataConfig, SvgConfig)):
        if not 0 <= cfg.raster <= LIMITS["raster"]:
            out.append(f"{name}.raster is {cfg.raster}, expected 0..{LIMITS['raster']}")
        size = cfg.path_radius if isinstance(cfg, DataConfig) else cfg.box
        if not size > 0:
            out.append(f"{name}.{'path_radius' if isinstance(cfg, DataConfig) else 'box'} is {size}, expected > 0")
        if not out:
            if isinstance(cfg, DataConfig):
                from .trajectories.scenes import sample_fields as fields_of
            else:
                from .drawings import svg_fields as fields_of
            import numpy as np

            nbytes = sum(int(np.prod(s)) * dt.itemsize for s, dt in fields_of(cfg).values())
            if nbytes > MAX_SAMPLE_BYTES:
                out.append(f"{name} makes samples of {nbytes / 2**20:,.0f} MiB (at most "
                           f"{MAX_SAMPLE_BYTES // 2**20} MiB): max_paths {cfg.max_paths}, max_commands "
                           f"{cfg.max_commands}" + (f", max_agents {cfg.max_agents}" if isinstance(cfg, DataConfig) else ""))
    elif isinstance(cfg, TrainConfig):
        for k in ("lr", "lr_decay", "lr_decay_every", "grad_clip"):
            if not getattr(cfg, k) > 0:
                out.append(f"{name}.{k} is {getattr(cfg, k)}, expected > 0")
        if cfg.weight_decay < 0:
            out.append(f"{name}.weight_decay is {cfg.weight_decay}, expected >= 0")
        if cfg.schedule not in SCHEDULES:
            out.append(f"{name}.schedule is {cfg.schedule!r}, expected one of {', '.join(SCHEDULES)}")
        if not 0 <= cfg.ema < 1:
            out.append(f"{name}.ema is {cfg.ema}, expected 0 <= ema < 1")
        if cfg.max_minutes is not None and not cfg.max_minutes > 0:
            out.append(f"{name}.max_minutes is {cfg.max_minutes}, expected > 0")
    return out


def check_config(cfg, where: str = "") -> None:
    """Raise svgkit.InputError (prefixed with ``where``) when :func:`config_problems` finds anything."""
    problems = config_problems(cfg)
    if problems:
        from svgkit import InputError

        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise InputError(f"{where}{': ' if where else ''}{problems[0]}{more}")
