"""``svgnet predict``: run a checkpoint on scene SVGs and write the prediction into them.

For each scene the K predicted futures (city frame, metres) and their probabilities go
into the file's ``<g id="predictions">`` layer (a model of Bézier futures, ``ModelConfig.future``,
draws each as its cubic curves there: ``d="M x0 y0 C ..."``; the JSON result carries each
mode's ``xy`` and that same ``path`` string), and the decoder's attention of the focal
agent becomes ``data-attention`` on the map elements and agents it attended to (weights
normalized to sum to 1 over the real tokens), so ``svgkit render`` draws the paper's
qualitative figures. A model over the rasterized scene has one scene token, whose weight
belongs to no map element: only the agents' attention is written then. The file is
rewritten atomically (or written to ``out``).

With ``onnx=`` (a file of ``svgnet export``) the same scenes go through onnxruntime instead
of torch: the file carries the data config and the model kind, so no checkpoint is read,
and the written scenes equal the checkpoint's within 1e-4 m (tests/test_onnx.py).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

import svgkit
import svgkit.scenes
from svgkit import InputError, Report, describe_error, find_svgs

from ..engine.device import pick_device
from .scenes import read_sample
from .train import load_model
from .tta import MirrorAveraged, with_tta


@torch.no_grad()
def predict_file(path: Path, model, state: dict, device: torch.device, out: Path | None = None) -> dict:
    """Predict one scene and write it back; returns the JSON-ready result."""
    dc = state["data_config"]
    drawing = svgkit.load(path)  # once: for the model's sample and for writing the prediction back
    arrays, meta = read_sample(path, dc, future=False, drawing=drawing)
    batch = {k: torch.from_numpy(np.asarray(v))[None].to(device) for k, v in arrays.items()}
    pred = model(batch)
    traj = pred.traj[0].float().cpu().numpy()  # [K, H, 2] focal frame
    probs = pred.probs[0].float().cpu().numpy() if pred.probs is not None else np.ones(len(traj)) / len(traj)
    city = meta.to_city(traj)  # [K, H, 2]
    bezier = meta.to_city(pred.bezier[0].float().cpu().numpy()) if pred.bezier is not None else None  # [K, C, 2]
    if not (np.isfinite(city).all() and np.isfinite(probs).all()
            and (bezier is None or np.isfinite(bezier).all())):
        # Never written into the scene (it would read "Mnan nan..."): the file stays as it was.
        raise InputError(f"{path}: the model predicted NaN or infinite positions; the file was not written")
    scene = svgkit.scenes.from_drawing(drawing, future=True)
    scene.predictions = svgkit.scenes.Prediction(city, probs, model=f"{state['model_kind']}", bezier=bezier)
    if pred.attention is not None:
        parts = pred.split_attention()
        per_path = state["model_config"].path_encoder != "raster"  # a raster: one weight, no map element's
        pa = parts["paths"][0].cpu().numpy() if per_path else np.zeros(0)
        aa = parts["agents"][0].cpu().numpy() if "agents" in parts else np.zeros(0)
        if not (np.isfinite(pa).all() and np.isfinite(aa).all()):
            raise InputError(f"{path}: the model's attention is NaN or infinite; the file was not written")
        by_id: dict[str, float] = {}
        for pid, w in zip(meta.path_ids, pa):
            by_id[pid] = by_id.get(pid, 0.0) + float(w)  # a long path split into rows: one weight
        for m in scene.map:
            if m.id in by_id:
                m.attention = by_id[m.id]
        scene.attention = {tid: float(w) for tid, w in zip(meta.agent_ids, aa)}
    target = out / path.name if out is not None else path
    svgkit.scenes.write(scene, target)
    return {"scene_id": meta.scene_id, "file": str(target), "modes": [
        {"probability": float(p), "xy": c.tolist(), "path": scene.predictions.path_data(k)}
        for k, (p, c) in enumerate(zip(probs, city))]}


def predict(files, checkpoint_path: str | os.PathLike | None, *, out: str | os.PathLike | None = None,
            png: bool = False, device: str | None = None, on_result=None,
            onnx: str | os.PathLike | None = None, tta: str = "auto") -> Report:
    """Predict every scene in ``files`` (files or folders); one bad file never stops the rest.

    ``onnx``: run this ``svgnet export`` file with onnxruntime (on the CPU) instead of
    ``checkpoint_path``. ``tta``: test-time mirror averaging (:mod:`svgnet.trajectories.tta`;
    "auto": for a model trained on mirrored scenes); each result says ``"tta"``.
    """
    if onnx is not None:
        from .export import load_onnx

        dev = torch.device("cpu")
        model, state = load_onnx(onnx)
    else:
        dev = pick_device(device)
        model, state = load_model(checkpoint_path, dev)
    model = with_tta(model, state, tta, str(onnx if onnx is not None else checkpoint_path))
    averaged = isinstance(model, MirrorAveraged)
    paths = find_svgs(files)
    out_dir = Path(out) if out is not None else None
    report = Report(verb="predicted")
    for p in paths:
        try:
            result = predict_file(p, model, state, dev, out_dir)
            result["tta"] = "mirror" if averaged else "off"
            if png:
                from svgkit.scenes import render_scene

                png_path = Path(result["file"]).with_suffix(".png")
                render_scene(result["file"], png_path)
                result["png"] = str(png_path)
        except Exception as e:
            report.failed.append((str(p), describe_error(str(p), e)))
            continue
        report.done.append(str(p))
        if on_result is not None:
            on_result(result)
    return report
