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
        (:func:`svgkit.canonical.canonicalize`: closed contours clockwise from their top-left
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
        return "svg-" + hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:12]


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
    raster: int = 64

    @property
    def d_h(self) -> int:
        return 2 * self.t_obs

    @property
    def d_out(self) -> int:
        return 2 * self.t_pred


PRESETS: dict[str, dict] = {
    # The paper's model.
    "paper": {},
    # A CPU-sized model: the same architecture, narrower and shallower (about 10x fewer
    # multiply-adds), for training in minutes on a laptop.
    "cpu": {"d_m": 64, "d_z": 64, "d_f": 128, "n_heads": 4, "n_layers_path": 2, "n_layers_dec": 2},
}


@dataclass(frozen=True)
class TrainConfig:
    """Optimization (the paper: AdamW, lr 1e-4 decayed by 0.9 every 2.5 epochs, batch 32, 20 epochs)."""

    epochs: int = 20
    batch_size: int = 32
    lr: float = 1e-4
    lr_decay: float = 0.9
    lr_decay_every: float = 2.5
    weight_decay: float = 1e-2
    seed: int = 0
    max_minutes: float | None = None
    extra: dict = field(default_factory=dict)
