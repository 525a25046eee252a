"""SVG-Net speed: training samples/s, inference latency at batch 1, throughput at batch 64.

Runs on synthetic batches of the data config's shapes (the model's cost does not depend on
the values), for the ``paper`` and ``cpu`` presets, on the automatically picked device
(or --device); ``--model`` and ``--path-encoder`` pick a baseline or an ablation row. Run:

    .venv/bin/python benchmarks/model_speed.py [--device cuda] [--threads N]
    .venv/bin/python benchmarks/model_speed.py --threads 1 --presets cpu --path-encoder raster
    .venv/bin/python benchmarks/model_speed.py --threads 1 --model mlp
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import torch

from svgnet.config import PRESETS, DataConfig, ModelConfig
from svgnet.device import pick_device
from svgnet.losses import loss as loss_fn
from svgnet.model import MODELS, build_model
from svgnet.model.path_encoder import PATH_ENCODERS


def batch(dc: DataConfig, b: int, device) -> dict:
    g = torch.Generator().manual_seed(0)
    P, S, T, N, H = dc.max_paths, dc.max_commands, dc.t_obs, dc.max_agents, dc.t_pred
    cmd = torch.randint(0, 3, (b, P, S), generator=g)
    out = {
        "path_cmd": cmd, "path_args": torch.randn(b, P, S, 4, 2, generator=g) * 20,
        "path_arg_mask": torch.ones(b, P, S, 4, dtype=torch.bool), "path_cmd_mask": torch.ones(b, P, S, dtype=torch.bool),
        "path_mask": torch.ones(b, P, dtype=torch.bool), "path_kind": torch.zeros(b, P, dtype=torch.long),
        "hist": torch.randn(b, T, 2, generator=g), "hist_mask": torch.ones(b, T, dtype=torch.bool),
        "agents": torch.randn(b, N, T, 2, generator=g), "agents_mask": torch.ones(b, N, T, dtype=torch.bool),
        "agents_valid": torch.ones(b, N, dtype=torch.bool),
        "future": torch.randn(b, H, 2, generator=g), "future_mask": torch.ones(b, H, dtype=torch.bool),
    }
    if dc.raster:
        out["raster"] = torch.randint(0, 256, (b, 3, dc.raster, dc.raster), dtype=torch.uint8, generator=g)
    return {k: v.to(device) for k, v in out.items()}


def sync(device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def timed(fn, device, repeat: int, warmup: int) -> float:
    """Seconds per call of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    sync(device)
    t = time.perf_counter()
    for _ in range(repeat):
        fn()
    sync(device)
    return (time.perf_counter() - t) / repeat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default=None)
    ap.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    ap.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--model", choices=sorted(MODELS), default="svgnet")
    ap.add_argument("--path-encoder", choices=sorted(PATH_ENCODERS), default="transformer",
                    help="SVG-Net's scene encoder (raster: ResNet-18 over a ModelConfig.raster-pixel image)")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    dev = pick_device(args.device)
    mc0 = replace(ModelConfig(), path_encoder=args.path_encoder)
    dc = replace(DataConfig(), raster=mc0.raster if args.path_encoder == "raster" else 0)
    print(f"device {dev}, torch {torch.__version__}, {torch.get_num_threads()} CPU threads; "
          f"{args.model}, path encoder {args.path_encoder}; P={dc.max_paths} S={dc.max_commands} "
          f"N={dc.max_agents}" + (f" raster {dc.raster}" if dc.raster else ""))
    for preset in args.presets:
        mc = replace(mc0, **PRESETS[preset])
        model = build_model(args.model, mc).to(dev)
        n = sum(p.numel() for p in model.parameters())
        opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
        b32 = batch(dc, 32, dev)
        amp = dev.type == "cuda"
        for i in range(2 + 5):
            if i == 2:
                sync(dev)
                t = time.perf_counter()
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=amp):
                l, _ = loss_fn(model(b32), b32)
            opt.zero_grad()
            l.backward()
            opt.step()
        sync(dev)
        train_sps = 5 * 32 / (time.perf_counter() - t)
        model.eval()
        with torch.no_grad():
            b1, b64 = batch(dc, 1, dev), batch(dc, 64, dev)
            lat = timed(lambda: model(b1), dev, repeat=20, warmup=3) * 1e3
            thr = 64 / timed(lambda: model(b64), dev, repeat=3, warmup=1)
        print(f"{preset:6s} {n:>10,} params: train {train_sps:8.1f} samples/s (batch 32), "
              f"latency {lat:7.2f} ms (batch 1), inference {thr:8.1f} scenes/s (batch 64)")


if __name__ == "__main__":
    main()
