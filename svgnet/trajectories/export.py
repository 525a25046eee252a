"""``svgnet export``: a trajectory checkpoint -> an ONNX file that ``svgnet predict --onnx`` runs
with onnxruntime, no checkpoint and no torch model code needed.

The graph is the model's forward through ``torch.onnx.export(..., dynamo=True)`` (torch.export
then onnxscript): its inputs are the sample tensors the model reads, positional, in the
order of :data:`svgnet.trajectories.scenes.KEYS` (``raster`` last), each ``[B, ...]`` with the
batch dimension dynamic and the others fixed by the data config; its outputs are ``traj``
[B, K, H, 2] (focal frame, metres), then ``logits`` [B, K] when K > 1, ``attention``
[B, P + N + 1] when the model has a decoder transformer and ``bezier`` [B, K, 3G + 1, 2]
when it predicts Bézier futures (see :class:`svgnet.model.Prediction`). The packing of the real paths, commands and agents stays
data-dependent in the graph (tests/test_packing.py): one file serves every batch.

What predict needs besides the graph travels in the file's ``metadata_props`` under the key
``svgnet`` (JSON): the model kind and configs, the data config it reads scenes with, the
token layout (``n_paths``, ``n_agents``) and the input and output names.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import logging
import os
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from svgkit import InputError, UnsupportedError

from ..config import DataConfig, ModelConfig
from ..engine.checkpoint import config_dict, config_from_dict, readable_file
from ..model import Prediction
from .scenes import sample_fields
from .tta import trained_mirror

#: The message for a missing onnx extra (the optional-extra rule: name the extra).
INSTALL_HINT = "install the onnx extra: pip install 'svgnet[onnx]'"
#: The metadata_props key and the layout version of its JSON.
METADATA_KEY = "svgnet"
FORMAT = 1
#: Inputs are never the ground truth.
_NOT_INPUTS = ("future", "future_mask")


class _Reads(dict):
    """A batch dict that records which keys the model reads."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.read: set[str] = set()

    def __getitem__(self, k):
        self.read.add(k)
        return super().__getitem__(k)


class OnnxGraph(torch.nn.Module):
    """The exported module: positional sample tensors -> (traj, [logits], [attention], [bezier])."""

    def __init__(self, model: torch.nn.Module, inputs: list[str], logits: bool, attention: bool,
                 bezier: bool = False):
        super().__init__()
        self.model, self.inputs, self.logits, self.attention = model, inputs, logits, attention
        self.bezier = bezier

    def forward(self, *xs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        pred = self.model(dict(zip(self.inputs, xs)))
        out = [pred.traj]                                                     # [B, K, H, 2]
        if self.logits:
            out.append(pred.logits)                                           # [B, K]
        if self.attention:
            out.append(pred.attention)                                        # [B, P + N + 1]
        if self.bezier:
            out.append(pred.bezier)                                           # [B, K, C, 2]
        return tuple(out)


def example_batch(dc: DataConfig, n_path_kinds: int, batch: int = 3, seed: int = 0) -> dict[str, torch.Tensor]:
    """A synthetic batch of ``batch`` samples of ``dc``'s shapes, with every padding pattern the
    packing groups (rows of 0..S real commands, agents missing frames, empty rows): what the
    exporter traces. Focal frame, metres."""
    g = torch.Generator().manual_seed(seed)
    out = {}
    for k, (shape, dtype) in sample_fields(dc).items():
        if k in _NOT_INPUTS:
            continue
        if dtype == np.bool_:
            out[k] = torch.rand((batch, *shape), generator=g) > 0.3
        elif dtype == np.uint8:
            out[k] = torch.randint(0, 256, (batch, *shape), generator=g, dtype=torch.uint8)
        elif np.issubdtype(dtype, np.integer):
            out[k] = torch.zeros((batch, *shape), dtype=torch.long)
        else:
            out[k] = torch.randn((batch, *shape), generator=g) * 20
    P, S = dc.max_paths, dc.max_commands
    extent = torch.randint(0, S + 1, (batch, P), generator=g)                 # real commands per row
    cmd_mask = torch.arange(S) < extent.unsqueeze(-1)                         # [B, P, S]
    out["path_cmd_mask"] = cmd_mask
    out["path_cmd"] = torch.where(cmd_mask, torch.randint(0, 4, (batch, P, S), generator=g), 4)
    out["path_arg_mask"] = out["path_arg_mask"] & cmd_mask.unsqueeze(-1)
    out["path_mask"] = extent > 0
    out["path_kind"] = torch.randint(0, max(n_path_kinds, 1), (batch, P), generator=g)
    out["hist_mask"][:, -1] = True
    out["agents_valid"] = out["agents_valid"] & out["agents_mask"].any(-1)
    return out


def _model_state(checkpoint_path) -> tuple[torch.nn.Module, dict]:
    from .train import load_model

    return load_model(checkpoint_path, "cpu")


def export(checkpoint_path: str | os.PathLike, out: str | os.PathLike, *, opset: int | None = None,
           model: torch.nn.Module | None = None, state: dict | None = None) -> dict:
    """Export a trajectory checkpoint (or ``model`` with its checkpoint-style ``state``) to ONNX.

    The file is written atomically; it is then run once through onnxruntime (when installed)
    on a synthetic batch and compared with the eager model.

    Returns
    -------
    dict : ``file``, ``inputs``, ``outputs``, ``bytes``, and ``max_abs_diff_m`` (onnxruntime
        against eager on that batch, metres; None without onnxruntime).

    Raises
    ------
    svgkit.InputError : a bad checkpoint (naming it), or the onnx extra is missing.
    """
    if importlib.util.find_spec("onnxscript") is None:  # the dynamo exporter's op library
        raise InputError(INSTALL_HINT)
    if model is None:
        model, state = _model_state(checkpoint_path)
    model = model.eval().cpu()
    mc: ModelConfig = state["model_config"]
    dc: DataConfig = state["data_config"]
    full = example_batch(dc, mc.n_path_kinds)
    probe = _Reads(full)
    with torch.no_grad():
        pred: Prediction = model(probe)
    inputs = [k for k in full if k in probe.read]                            # KEYS order
    graph = OnnxGraph(model, inputs, pred.logits is not None, pred.attention is not None,
                      pred.bezier is not None).eval()
    outputs = (["traj"] + (["logits"] if graph.logits else []) + (["attention"] if graph.attention else [])
               + (["bezier"] if graph.bezier else []))
    args = tuple(full[k] for k in inputs)
    batch_dim = torch.export.Dim("batch", min=1, max=1 << 16)
    target = Path(out)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    noisy = logging.getLogger("torch.onnx")
    level = noisy.level
    noisy.setLevel(logging.ERROR)  # "torchvision is not installed. Skipping torchvision::nms", ...
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()):  # "Skipping constant folding for op Split"
            warnings.simplefilter("ignore")
            try:
                program = torch.onnx.export(graph, args, dynamo=True, opset_version=opset, input_names=inputs,
                                            output_names=outputs,
                                            dynamic_shapes=(tuple({0: batch_dim} for _ in inputs),), verbose=False)
            except Exception as e:  # the exporter's errors are pages long; their summary line says what failed
                raise UnsupportedError(f"{checkpoint_path or 'the model'}: the ONNX exporter cannot convert this "
                                       f"{state['model_kind']!r} model: {_summary(e)}") from None
        meta = {
            "format": FORMAT,
            "model_kind": state["model_kind"],
            "model_config": config_dict(mc),
            "data_config": config_dict(dc),
            "modes": int(pred.traj.shape[1]),
            "n_paths": int(pred.n_paths),
            "n_agents": int(pred.n_agents),
            "inputs": inputs,
            "outputs": outputs,
            "checkpoint": str(checkpoint_path) if checkpoint_path is not None else None,
            "epoch": state.get("epoch"),
            "mirror": trained_mirror(state),  # for predict --tta auto
        }
        program.model.metadata_props[METADATA_KEY] = json.dumps(meta)
        target.parent.mkdir(parents=True, exist_ok=True)
        program.save(str(tmp))
        os.replace(tmp, target)
    finally:
        noisy.setLevel(level)
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    result = {"file": str(target), "inputs": inputs, "outputs": outputs, "bytes": target.stat().st_size,
              "max_abs_diff_m": None}
    try:
        runner, _ = load_onnx(target)
    except InputError:
        return result  # exported; onnxruntime is not installed to check it
    with torch.no_grad():
        want = model(full).traj
    result["max_abs_diff_m"] = float((runner(full).traj - want).abs().max())
    return result


def _summary(e: BaseException) -> str:
    """The first cause line of a torch.onnx exporter error ("No ONNX function found for ...")."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    causes = [ln for ln in lines if ln.startswith("<class '")]
    line = causes[0].split(">: ", 1)[-1] if causes else (lines[0] if lines else type(e).__name__)
    return line[:300]


class OnnxModel:
    """An exported model in an onnxruntime session, called like the torch model:
    ``runner(batch) -> Prediction`` (torch tensors on the CPU)."""

    def __init__(self, session, meta: dict):
        self.session, self.meta = session, meta
        self.inputs, self.outputs = meta["inputs"], meta["outputs"]

    def __call__(self, batch: dict[str, torch.Tensor]) -> Prediction:
        feed = {k: np.ascontiguousarray(batch[k].cpu().numpy()) for k in self.inputs}
        got = dict(zip(self.outputs, self.session.run(self.outputs, feed)))
        t = {k: torch.from_numpy(v) for k, v in got.items()}
        return Prediction(t["traj"], t.get("logits"), t.get("attention"), self.meta["n_paths"], self.meta["n_agents"],
                          t.get("bezier"))


def load_onnx(path: str | os.PathLike, threads: int | None = None, spin: bool = True) -> tuple[OnnxModel, dict]:
    """An exported file in an onnxruntime session: ``(runner, state)``, where ``state`` has the
    checkpoint's ``model_kind``, ``model_config`` and ``data_config`` (dataclasses).

    threads : the session's intra-op threads (default: onnxruntime's, one per core).
    spin : let those threads busy-wait between runs (onnxruntime's default); False when the
        cores are shared with other work (a benchmark timing torch in the same process).

    Raises
    ------
    svgkit.InputError : one line naming the file: missing, empty, not ONNX, no svgnet metadata,
        or graph inputs that do not fit its data config; or the onnx extra is missing.
    """
    try:
        import onnxruntime as ort
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    p = readable_file(path, "ONNX model")
    opts = ort.SessionOptions()
    opts.log_severity_level = 3  # errors only: no warnings about unused initializers on stderr
    if threads is not None:
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
    if not spin:
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        session = ort.InferenceSession(str(p), opts, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own types for damaged or foreign files
        text = str(e).strip().splitlines()[0][:200] if str(e).strip() else type(e).__name__
        raise InputError(f"{p}: not a readable ONNX model: {text}") from None
    raw = session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)
    if raw is None:
        raise InputError(f"{p}: not an svgnet export (no {METADATA_KEY!r} metadata; make one with `svgnet export`)")
    try:
        meta = json.loads(raw)
        if meta.get("format") != FORMAT:
            raise InputError(f"metadata format {meta.get('format')!r}, expected {FORMAT}")
        state = {"model_kind": str(meta["model_kind"]),
                 "model_config": config_from_dict(ModelConfig, meta["model_config"]),
                 "data_config": config_from_dict(DataConfig, meta["data_config"]),
                 "extra": {"mirror": float(meta.get("mirror", 0.0))}}  # files before it: none
        for k in ("n_paths", "n_agents", "modes"):
            int(meta[k])
        inputs, outputs = list(meta["inputs"]), list(meta["outputs"])
    except InputError as e:
        raise InputError(f"{p}: damaged svgnet metadata: {e}") from None
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{p}: damaged svgnet metadata: {type(e).__name__}: {e}") from None
    check_graph(p, session, state, inputs, outputs)
    return OnnxModel(session, meta), state


def check_graph(p: Path, session, state: dict, inputs: list[str], outputs: list[str]) -> None:
    """InputError naming the file when the graph's inputs or outputs are not those its metadata
    (and its data config's shapes) describe."""
    mc, dc = state["model_config"], state["data_config"]
    differ = [f"{k} {getattr(mc, k)} vs {getattr(dc, k)}" for k in ("t_obs", "t_pred", "max_commands")
              if getattr(mc, k) != getattr(dc, k)]
    if differ:
        raise InputError(f"{p}: its model and data configs disagree ({', '.join(differ)})")
    fields = sample_fields(dc)
    graph_in = {i.name: i.shape for i in session.get_inputs()}
    if sorted(graph_in) != sorted(inputs) or not set(inputs) <= set(fields):
        raise InputError(f"{p}: its graph inputs {sorted(graph_in)} are not the model's inputs {sorted(inputs)}")
    for k in inputs:
        want, have = list(fields[k][0]), list(graph_in[k][1:])
        if have != want:
            raise InputError(f"{p}: a model of another data config: input {k} is {have} per sample in the graph, "
                             f"{want} for its data config {asdict(dc)}")
    graph_out = [o.name for o in session.get_outputs()]
    if graph_out != outputs or outputs[:1] != ["traj"]:
        raise InputError(f"{p}: its graph outputs {graph_out} are not {outputs}")


__all__ = ["INSTALL_HINT", "OnnxModel", "example_batch", "export", "load_onnx"]
