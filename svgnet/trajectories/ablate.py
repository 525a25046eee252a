"""The paper's ablations as configs (Tables II and III): train and evaluate chosen rows.

Each row is a named set of ModelConfig overrides trained by the same loop on the same
data and budget, then evaluated on the validation scenes; the table goes to
``OUT/ablation.md`` (and ``OUT/ablation.json``). The rasterized-scene row trains on rasters
of the same map paths (``ModelConfig.raster`` pixels, cached beside the path tensors).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from svgkit import InputError, write_atomic

from ..config import DataConfig, TrainConfig
from ..engine.checkpoint import claim_run_folder
from .evaluate import evaluate, markdown
from .train import train

#: Row name -> ModelConfig overrides.
ROWS: dict[str, dict] = {
    # Table II: inputs.
    "history": {"inputs": "history"},
    "history+scene": {"inputs": "history+scene"},
    "history+scene+agents": {"inputs": "history+scene+agents"},
    # Table III: encoders.
    "raster-resnet18": {"path_encoder": "raster"},
    "mlp-path-encoder": {"path_encoder": "mlp"},
    "transformer-history": {"history_encoder": "transformer"},
    "shared-layers": {"shared_layers": True},
}
DEFAULT_ROWS = ("history", "history+scene", "history+scene+agents")


def ablate(data: str | os.PathLike, val: str | os.PathLike, out: str | os.PathLike, *,
           rows: tuple[str, ...] = DEFAULT_ROWS, preset: str = "cpu", model_overrides: dict | None = None,
           data_config: DataConfig | None = None, train_config: TrainConfig | None = None,
           mirror: float | None = None, overwrite: bool = False, log=print) -> list[dict]:
    """Train and evaluate each row; returns the result rows (also written under ``out``).

    ``model_overrides`` apply to every row under the row's own (a row's choice wins); what
    neither sets is what :func:`~svgnet.trajectories.train.train` gives an SVG-Net (its
    future: Bézier; ``mirror`` None: its share of mirrored scenes, and so its mirror-averaged
    evaluation). A row folder that holds a run is refused before any row trains, unless
    ``overwrite``."""
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        raise InputError(f"unknown ablation rows {unknown}; choose from {', '.join(ROWS)}")
    out = Path(out)
    runs = {name: out / name.replace("+", "_") for name in rows}
    for run in runs.values():
        claim_run_folder(run, overwrite=overwrite)
    results = []
    for name, run in runs.items():
        log(f"== {name}")
        train(data, run, val=val, preset=preset, model_overrides={**(model_overrides or {}), **ROWS[name]},
              data_config=data_config, train_config=train_config, mirror=mirror, overwrite=overwrite, log=log)
        r = evaluate(val, checkpoint_path=run / "best.pt")
        r["model"] = name
        results.append(r)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "ablation.md", markdown(results) + "\n")
        write_atomic(out / "ablation.json", json.dumps(results, indent=1))
    return results
