"""SVG-Net speed: training samples/s, inference latency at batch 1, throughput at batch 64.

The batches are real scenes (``--scenes``, default examples/scenes, read through the sample
reader and repeated to the batch size), so the padding is what training sees: map paths use
2-16 of their 16 command slots, scenes 6-16 of their 16 agent slots. ``--synthetic`` instead
fills every slot (the worst case, the old benchmark's batches). Training is forward + backward
+ AdamW step (fused, as the training loop steps) at batch 32; each number is the best and the median
of ``--repeat`` rounds.

``--baseline-tree DIR`` times another checkout's model code on the same batches in the same
process, round for round interleaved with this tree's (so a busy machine slows both alike),
e.g. the model before packing::

    git worktree add --detach /tmp/old b20b543~1
    .venv/bin/python benchmarks/model_speed.py --threads 1 2 --baseline-tree /tmp/old

Other runs::

    .venv/bin/python benchmarks/model_speed.py [--device cuda] [--threads 1 2] [--amp]
    .venv/bin/python benchmarks/model_speed.py --threads 1 --presets cpu --path-encoder raster --synthetic
    .venv/bin/python benchmarks/model_speed.py --threads 1 --model mlp
    .venv/bin/python benchmarks/model_speed.py --threads 2 --presets cpu --scenes S/train --max-paths 64 32
    .venv/bin/python benchmarks/model_speed.py --threads 1 --presets paper --profile   # where the time goes
    .venv/bin/python benchmarks/model_speed.py --threads 1 2 --presets cpu --modes 6 --tta   # mirror averaging's cost
    .venv/bin/python benchmarks/model_speed.py --threads 1 2 --flops   # the float32 ceiling of this machine

``--amp`` runs forward and backward under bfloat16 autocast (on a CPU with AMX, oneDNN's
bf16 matrix units), as training does on CUDA. ``--compile`` times inference through
``torch.compile(model, dynamic=True)`` (fused elementwise work; the packing's sizes stay
data-dependent); training is timed eagerly either way. ``--tta`` adds a row per model with
inference through test-time mirror averaging (``svgnet eval|predict --tta``: twice the batch,
and for ``--modes`` > 1 the modes' matching), timed in the same rounds.

``--flops`` adds the ceiling these figures meet: the floating-point operations of one training
sample (forward + backward at batch 32) and of one batch-1 forward, counted by
``torch.utils.flop_counter`` (matrix multiplies only, so a lower bound: the attention's
softmax and the elementwise work are left out), beside this machine's float32 matrix-multiply
rate at the same thread count (the best of square products of 1024 and 2048, the sizes where a
CPU's BLAS comes nearest its peak). Their quotient is the most samples/s, and the least
latency, that any implementation of the same model could reach here in float32.
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def project_loss():
    """svgnet's training loss; its module moved with the package layout, and a
    ``--baseline-tree`` checkout may have the older one."""
    for name in ("svgnet.trajectories.losses", "svgnet.losses"):
        try:
            return importlib.import_module(name).loss
        except ImportError:
            continue
    raise ImportError("no svgnet loss module")


def scene_batches(folder: str, sizes: list[int], max_paths: int | None = None) -> dict[int, dict]:
    """Real scenes -> {size: batch}, the scenes repeated in turn up to each size; ``max_paths``:
    the nearest map paths kept (``svgnet train --max-paths``; None: the default)."""
    from svgnet.config import DataConfig
    from svgnet.trajectories.scenes import read_sample

    files = sorted(Path(folder).glob("*.svg"))[:max(sizes)]  # enough for the largest batch
    if not files:
        raise SystemExit(f"no scene SVGs in {folder}")
    dc = DataConfig() if max_paths is None else DataConfig(max_paths=max_paths)
    samples = [{k: torch.from_numpy(v) for k, v in read_sample(f, dc)[0].items()} for f in files]
    return {b: {k: torch.stack([samples[i % len(samples)][k] for i in range(b)]) for k in samples[0]}
            for b in sizes}


def synthetic_batch(b: int, raster: int = 0) -> dict:
    """Every path, command and agent slot real (the padding-free worst case)."""
    from svgnet.config import DataConfig

    dc = DataConfig()
    g = torch.Generator().manual_seed(0)
    P, S, T, N, H = dc.max_paths, dc.max_commands, dc.t_obs, dc.max_agents, dc.t_pred
    out = {
        "path_cmd": torch.randint(0, 3, (b, P, S), generator=g), "path_args": torch.randn(b, P, S, 4, 2, generator=g) * 20,
        "path_arg_mask": torch.ones(b, P, S, 4, dtype=torch.bool), "path_cmd_mask": torch.ones(b, P, S, dtype=torch.bool),
        "path_mask": torch.ones(b, P, dtype=torch.bool), "path_kind": torch.zeros(b, P, dtype=torch.long),
        "hist": torch.randn(b, T, 2, generator=g), "hist_mask": torch.ones(b, T, dtype=torch.bool),
        "agents": torch.randn(b, N, T, 2, generator=g), "agents_mask": torch.ones(b, N, T, dtype=torch.bool),
        "agents_valid": torch.ones(b, N, dtype=torch.bool),
        "future": torch.randn(b, H, 2, generator=g), "future_mask": torch.ones(b, H, dtype=torch.bool),
    }
    if raster:
        out["raster"] = torch.randint(0, 256, (b, 3, raster, raster), dtype=torch.uint8, generator=g)
    return out


def sync(device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def rounds(fn, device, repeat: int, calls: int, warmup: int) -> list[float]:
    """Seconds per call of ``fn``, one value per round of ``calls`` calls, after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeat):
        sync(device)
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        sync(device)
        out.append((time.perf_counter() - t) / calls)
    return out


def import_tree(tree: str | None):
    """(build_model, ModelConfig, PRESETS, loss) of the svgnet in checkout ``tree`` (None: the
    one on sys.path), imported beside this one: its modules are moved out of ``sys.modules``
    under their own references, so two versions of the model run in one process."""
    if tree is None:
        from svgnet.config import PRESETS, ModelConfig
        from svgnet.model import build_model

        return build_model, ModelConfig, PRESETS, project_loss()
    from _trees import other_svgnet

    with other_svgnet(tree):
        config = importlib.import_module("svgnet.config")
        build = importlib.import_module("svgnet.model").build_model
        loss = project_loss()
    return build, config.ModelConfig, config.PRESETS, loss


def adamw(model, dev) -> torch.optim.AdamW:
    """The optimizer of svgnet.engine.loop: AdamW with its fused kernel on the CPU and CUDA."""
    return torch.optim.AdamW(model.parameters(), lr=1e-4, fused=dev.type in ("cpu", "cuda") or None)


class Bench:
    """One model (a code version and a preset) and its timed calls."""

    def __init__(self, code, preset: str, args, batches: dict[int, dict], dev, tta: bool = False):
        build, ModelConfig, PRESETS, self.loss = code
        torch.manual_seed(0)
        mc = replace(ModelConfig(), path_encoder=args.path_encoder, modes=args.modes, **PRESETS[preset])
        self.model = build(args.model, mc).to(dev)
        self.params = sum(p.numel() for p in self.model.parameters())
        self.opt = adamw(self.model, dev)
        self.batches, self.dev = batches, dev
        self.amp = args.amp or dev.type == "cuda"
        self.calls = 2 if preset == "paper" else 6
        self.infer_model = self.model
        if args.compile:  # inference only: torch.compile with the packing's data-dependent sizes
            torch._dynamo.config.capture_dynamic_output_shape_ops = True
            self.infer_model = torch.compile(self.model, dynamic=True)
        if tta:
            from svgnet.trajectories.tta import MirrorAveraged

            self.infer_model = MirrorAveraged(self.infer_model)

    def step(self) -> None:
        b = self.batches[32]
        self.model.train()
        with torch.autocast(self.dev.type, dtype=torch.bfloat16, enabled=self.amp):
            total, _ = self.loss(self.model(b), b)
        self.opt.zero_grad()
        total.backward()
        self.opt.step()

    def infer(self, b: int):
        self.model.eval()
        with torch.no_grad(), torch.autocast(self.dev.type, dtype=torch.bfloat16, enabled=self.amp):
            return self.infer_model(self.batches[b])

    def round(self, warmup: bool) -> tuple[float, float, float]:
        """One timing round -> (training samples/s, batch-1 latency ms, batch-64 scenes/s)."""
        train = 32 / rounds(self.step, self.dev, 1, self.calls, warmup=2 if warmup else 0)[0]
        lat = rounds(lambda: self.infer(1), self.dev, 1, 10, warmup=3 if warmup else 1)[0] * 1e3
        thr = 64 / rounds(lambda: self.infer(64), self.dev, 1, 1, warmup=1 if warmup else 0)[0]
        return train, lat, thr


def bench_device(args) -> torch.device:
    """``--device``, else the device training would pick (svgnet.engine.device.pick_device)."""
    from svgnet.engine.device import pick_device

    return pick_device(args.device)


def measure(args, batches: dict[int, dict], threads: int, codes: dict) -> list[dict]:
    """Every preset of every code version at ``threads`` CPU threads, rounds interleaved."""
    torch.set_num_threads(threads)
    dev = bench_device(args)
    batches = {b: {k: v.to(dev) for k, v in batch.items()} for b, batch in batches.items()}
    rows = []
    for preset in args.presets:
        benches = {name: Bench(code, preset, args, batches, dev) for name, code in codes.items()}
        if args.tta:
            benches.update({f"{name}+tta": Bench(code, preset, args, batches, dev, tta=True)
                            for name, code in codes.items()})
        got = {name: [] for name in benches}
        for r in range(args.repeat):
            for name, bench in benches.items():
                got[name].append(bench.round(warmup=r == 0))
        for name, values in got.items():
            train, lat, thr = zip(*values)
            rows.append(dict(code=name, preset=preset, threads=threads, params=benches[name].params,
                             train_best=max(train), train_median=statistics.median(train),
                             latency_best=min(lat), latency_median=statistics.median(lat),
                             infer_best=max(thr), infer_median=statistics.median(thr)))
    return rows


def profile(args, batches: dict[int, dict], threads: int) -> None:
    """torch.profiler tables of one training step and one batch-1 forward, per preset."""
    from torch.profiler import ProfilerActivity, profile as prof

    from svgnet.config import PRESETS, ModelConfig
    from svgnet.model import build_model

    torch.set_num_threads(threads)
    loss_fn = project_loss()
    for preset in args.presets:
        torch.manual_seed(0)
        model = build_model(args.model, replace(ModelConfig(), path_encoder=args.path_encoder, **PRESETS[preset]))
        opt = adamw(model, torch.device("cpu"))
        b32 = batches[32]

        def step():
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.amp):
                total, _ = loss_fn(model(b32), b32)
            opt.zero_grad()
            total.backward()
            opt.step()

        for _ in range(2):
            step()
        with prof(activities=[ProfilerActivity.CPU]) as p:
            for _ in range(2):
                step()
        print(f"\n== {preset}: training step, batch 32, {threads} thread(s) (2 steps)")
        print(p.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.profile_rows))
        model.eval()
        with torch.no_grad():
            for _ in range(3):
                model(batches[1])
            with prof(activities=[ProfilerActivity.CPU]) as p:
                for _ in range(10):
                    model(batches[1])
        print(f"\n== {preset}: inference, batch 1, {threads} thread(s) (10 calls)")
        print(p.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.profile_rows))


def model_flops(args, batches: dict[int, dict], preset: str) -> tuple[float, float]:
    """(training FLOP per sample at batch 32, forward FLOP at batch 1) of this tree's model:
    the matrix multiplies that torch.utils.flop_counter counts."""
    from torch.utils.flop_counter import FlopCounterMode

    build, ModelConfig, PRESETS, loss = import_tree(None)
    torch.manual_seed(0)
    model = build(args.model, replace(ModelConfig(), path_encoder=args.path_encoder, modes=args.modes,
                                      **PRESETS[preset]))
    b32 = batches[32]
    with FlopCounterMode(display=False) as train:
        total, _ = loss(model(b32), b32)
        total.backward()
    model.eval()
    with torch.no_grad(), FlopCounterMode(display=False) as infer:
        model(batches[1])
    return train.get_total_flops() / 32, float(infer.get_total_flops())


def gemm_rate(threads: int, repeat: int) -> float:
    """This machine's float32 matrix-multiply rate (FLOP/s) at ``threads`` threads: the best
    of ``repeat`` rounds of square products of 1024 and 2048."""
    torch.set_num_threads(threads)
    best = 0.0
    for n in (1024, 2048):
        a, b = torch.randn(n, n), torch.randn(n, n)
        calls = max(1, 2 ** 31 // n ** 3)
        for s in rounds(lambda: torch.mm(a, b), torch.device("cpu"), repeat, calls, warmup=1):
            best = max(best, 2 * n ** 3 / s)
    return best


def print_flops(rows: list[dict], flops: dict[str, tuple[float, float]], rates: dict[int, float]) -> None:
    print("\nthe float32 ceiling (matrix multiplies only; rate: the best square sgemm at that thread count)")
    print(f"{'preset':6s} {'thr':>3s} | {'GFLOP/sample':>12s} {'GFLOP b1':>8s} | {'GFLOP/s':>7s} | "
          f"{'ceiling samples/s':>17s} {'measured':>8s} {'of ceiling':>10s} | {'floor ms (b1)':>13s} {'measured':>8s}")
    for r in rows:
        if r["code"] != "this tree":
            continue
        train, infer = flops[r["preset"]]
        rate = rates[r["threads"]]
        ceiling = rate / train
        print(f"{r['preset']:6s} {r['threads']:3d} | {train / 1e9:12.3f} {infer / 1e9:8.3f} | {rate / 1e9:7.1f} | "
              f"{ceiling:17,.0f} {r['train_best']:8.1f} {r['train_best'] / ceiling:10.0%} | "
              f"{infer / rate * 1e3:13.2f} {r['latency_best']:8.2f}")


def print_rows(rows: list[dict]) -> None:
    print(f"{'code':14s} {'preset':6s} {'paths':>5s} {'thr':>3s} {'params':>10s} | {'train samples/s':>17s} | "
          f"{'latency ms (b1)':>17s} | {'infer scenes/s (b64)':>20s}")
    print(f"{'':14s} {'':6s} {'':>5s} {'':>3s} {'':>10s} | {'best':>8s} {'median':>8s} | {'best':>8s} {'median':>8s} | "
          f"{'best':>9s} {'median':>10s}")
    for r in rows:
        print(f"{r['code']:14s} {r['preset']:6s} {r['paths']:5d} {r['threads']:3d} {r['params']:10,} | {r['train_best']:8.1f} "
              f"{r['train_median']:8.1f} | {r['latency_best']:8.2f} {r['latency_median']:8.2f} | "
              f"{r['infer_best']:9.1f} {r['infer_median']:10.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default=None, help="cpu or cuda (default: cuda when there is one)")
    ap.add_argument("--threads", type=int, nargs="+", default=[torch.get_num_threads()],
                    help="torch CPU thread counts to run, one after the other")
    ap.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--model", default="svgnet", help="svgnet, lstm or mlp")
    ap.add_argument("--path-encoder", default="transformer",
                    help="SVG-Net's scene encoder: transformer, mlp or raster (implies --synthetic)")
    ap.add_argument("--scenes", default=str(ROOT / "examples" / "scenes"), metavar="DIR",
                    help="scene SVGs the batches are made of")
    ap.add_argument("--synthetic", action="store_true", help="batches with every slot real instead")
    ap.add_argument("--max-paths", type=int, nargs="+", default=[None], metavar="P",
                    help="map paths kept per scene, nearest first (svgnet train --max-paths), one row each "
                         "(default: the data config's)")
    ap.add_argument("--repeat", type=int, default=5,
                    help="timing rounds (interleaved across code versions); best and median are reported")
    ap.add_argument("--amp", action="store_true", help="bfloat16 autocast on the CPU too")
    ap.add_argument("--compile", action="store_true",
                    help="time inference through torch.compile(dynamic=True) (needs a C++ compiler; "
                         "the first call compiles for 20-80 s)")
    ap.add_argument("--baseline-tree", metavar="DIR", help="also time the svgnet of this checkout")
    ap.add_argument("--modes", type=int, default=1, help="K predicted trajectories (default 1)")
    ap.add_argument("--tta", action="store_true", help="also time inference with test-time mirror averaging")
    ap.add_argument("--profile", action="store_true", help="print torch.profiler tables instead of timing")
    ap.add_argument("--flops", action="store_true",
                    help="also count each model's FLOP and time this machine's sgemm rate: the float32 ceiling")
    ap.add_argument("--profile-rows", type=int, default=25)
    args = ap.parse_args()
    raster = 64 if args.path_encoder == "raster" else 0
    if args.flops and (len(args.max_paths) > 1 or bench_device(args).type != "cpu"):
        ap.error("--flops: one --max-paths, on the CPU")
    if (args.synthetic or raster) and args.max_paths != [None]:
        ap.error("--max-paths reads real scenes: not with --synthetic or the raster encoder")
    if args.synthetic or raster:
        batches = {b: synthetic_batch(b, raster) for b in (1, 32, 64)}
    else:
        batches = scene_batches(args.scenes, [1, 32, 64], args.max_paths[0])
    b32 = batches[32]
    real_cmd = (b32["path_cmd_mask"] & b32["path_mask"].unsqueeze(-1)).float().mean()
    real_agents = (b32["agents_valid"] & b32["agents_mask"].any(-1)).float().mean()
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; "
          f"{args.model}, path encoder {args.path_encoder}; batches: "
          f"{'synthetic' if args.synthetic or raster else args.scenes}, {100 * real_cmd:.0f}% of command slots "
          f"and {100 * real_agents:.0f}% of agent slots real" + (", bf16 autocast" if args.amp else ""))
    if args.profile:
        for n in args.threads:
            profile(args, batches, n)
        return
    codes = {"this tree": import_tree(None)}
    if args.baseline_tree:
        codes = {"baseline": import_tree(args.baseline_tree), **codes}
    from svgnet.config import DataConfig

    rows = []
    for k, max_paths in enumerate(args.max_paths):
        if k:
            batches = scene_batches(args.scenes, [1, 32, 64], max_paths)
        for n in args.threads:
            rows += [dict(r, paths=max_paths or DataConfig().max_paths) for r in measure(args, batches, n, codes)]
    print_rows(rows)
    if args.flops:
        flops = {preset: model_flops(args, batches, preset) for preset in args.presets}
        print_flops(rows, flops, {n: gemm_rate(n, args.repeat) for n in args.threads})


if __name__ == "__main__":
    main()
