"""SVG-Net inference through onnxruntime (``svgnet export``) against torch eager, on the CPU.

Latency at batch 1 and throughput at batch 64 on real scenes (``--scenes``, default
examples/scenes, repeated to the batch size), for the bundled model and freshly initialized
``cpu`` and ``paper`` presets, each exported once. torch and onnxruntime get the same number
of threads (``--threads``: torch.set_num_threads and the session's intra-op threads); the two
are timed round for round interleaved, so a busy machine slows both alike, and each number
is the best of ``--repeat`` rounds. The largest difference of the two predictions (metres)
is printed beside them. onnxruntime's threads do not busy-wait between runs here
(``spin=False``): spinning, they took the cores from torch's threads in the same process
(torch's batch-1 latency at 2 threads went from ~3 to 244 ms). ::

    .venv/bin/python benchmarks/onnx_speed.py --threads 1 2 --repeat 5
    .venv/bin/python benchmarks/onnx_speed.py --models bundled --threads 2
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from model_speed import scene_batches  # noqa: E402


def build(name: str):
    """(model, checkpoint-style state) for ``bundled``, ``cpu`` or ``paper``."""
    from svgnet.config import PRESETS, DataConfig, ModelConfig
    from svgnet.model import SVGNet
    from svgnet.trajectories.train import load_model

    if name == "bundled":
        return load_model(ROOT / "examples" / "model" / "svgnet-sim.pt")
    torch.manual_seed(0)
    mc = ModelConfig(**PRESETS[name])
    return SVGNet(mc).eval(), {"model_kind": "svgnet", "model_config": mc, "data_config": DataConfig()}


def seconds_per_call(fn, batch, calls: int) -> float:
    fn(batch)  # warm
    t = time.perf_counter()
    for _ in range(calls):
        fn(batch)
    return (time.perf_counter() - t) / calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["bundled", "cpu", "paper"], choices=["bundled", "cpu", "paper"])
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenes", default=str(ROOT / "examples" / "scenes"))
    args = ap.parse_args()

    from svgnet.trajectories.export import export, load_onnx

    batches = scene_batches(args.scenes, [1, 64])
    print("| model | parameters | threads | batch 1: torch → onnxruntime (ms) | batch 64: torch → onnxruntime "
          "(scenes/s) | max diff (m) |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.models:
            model, state = build(name)
            path = Path(tmp) / f"{name}.onnx"
            t = time.perf_counter()
            export(None, path, model=model, state=state)
            print(f"<!-- {name}: exported in {time.perf_counter() - t:.1f} s, {path.stat().st_size:,} bytes -->",
                  file=sys.stderr)
            params = sum(p.numel() for p in model.parameters())
            for threads in args.threads:
                torch.set_num_threads(threads)
                runner, _ = load_onnx(path, threads=threads, spin=False)  # idle threads would slow torch
                with torch.no_grad():
                    diff = max(float((runner(b).traj - model(b).traj).abs().max()) for b in batches.values())
                best = {}
                for _ in range(args.repeat):
                    for kind, fn in (("torch", model), ("onnx", runner)):
                        with torch.no_grad():
                            for size, calls in ((1, 50), (64, 3)):
                                s = seconds_per_call(fn, batches[size], calls)
                                best[kind, size] = min(best.get((kind, size), s), s)
                print(f"| {name} | {params:,} | {threads} | {best['torch', 1] * 1e3:.1f} → {best['onnx', 1] * 1e3:.1f} "
                      f"| {64 / best['torch', 64]:,.0f} → {64 / best['onnx', 64]:,.0f} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main()
