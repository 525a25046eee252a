"""``svgnet export`` and ``svgnet predict --onnx``: the ONNX graph run by onnxruntime predicts
what the torch model predicts (within 1e-4 m) on real scenes of every padding and batch size,
and bad files are one clear line."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("onnxruntime")  # the onnx extra (svgnet[onnx]); svgnet[test] includes it
pytest.importorskip("onnxscript")

import torch  # noqa: E402
from click.testing import CliRunner  # noqa: E402

import svgkit  # noqa: E402
import svgkit.scenes  # noqa: E402
from cli.svgnet import main  # noqa: E402
from svgnet.config import PRESETS, DataConfig, ModelConfig  # noqa: E402
from svgnet.model import SVGNet  # noqa: E402
from svgnet.trajectories.export import INSTALL_HINT, example_batch, export, load_onnx  # noqa: E402
from svgnet.trajectories.scenes import read_sample  # noqa: E402
from svgnet.trajectories.train import load_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "examples" / "model" / "svgnet-sim.pt"
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.svg"))
TOL_M = 1e-4


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    """The bundled model exported through the command line: (file, eager model)."""
    out = tmp_path_factory.mktemp("onnx") / "svgnet-sim.onnx"
    r = cli("export", BUNDLED, "-o", out)
    assert r.exit_code == 0, r.output
    result = json.loads(r.output.strip().splitlines()[-1])
    assert result["outputs"] == ["traj", "attention", "bezier"] and result["max_abs_diff_m"] < TOL_M
    return out, load_model(BUNDLED)[0]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A freshly initialized cpu-preset model with K = 6, exported through the library."""
    torch.manual_seed(0)
    mc = ModelConfig(**PRESETS["cpu"], modes=6)
    model = SVGNet(mc).eval()
    out = tmp_path_factory.mktemp("onnx") / "fresh.onnx"
    result = export(None, out, model=model, state={"model_kind": "svgnet", "model_config": mc,
                                                   "data_config": DataConfig()})
    assert result["outputs"] == ["traj", "logits", "attention"]
    return out, model


def scene_batches(dc: DataConfig) -> list[dict[str, torch.Tensor]]:
    """Batches of the example scenes: each alone, all four, 9 (repeated), and all four with
    fewer real paths, commands and agents (other paddings of the same grid)."""
    arrays = [read_sample(p, dc, future=False)[0] for p in SCENES]

    def stack(rows):
        return {k: torch.from_numpy(np.stack([a[k] for a in rows])) for k in rows[0]}

    batches = [stack([a]) for a in arrays] + [stack(arrays), stack((arrays * 3)[:9])]
    fewer = stack(arrays)
    fewer["path_mask"][0, 3:] = False                    # scene 0: 3 paths
    fewer["path_cmd_mask"][1, :, 2:] = False             # scene 1: at most 2 commands a path
    fewer["path_cmd"][1, :, 2:] = 4
    fewer["agents_valid"][2] = False                     # scene 2: no other agent
    fewer["path_mask"][3] = False                        # scene 3: no map at all
    return batches + [fewer]


def compare(path: Path, model, batches) -> float:
    runner, state = load_onnx(path)
    worst = 0.0
    with torch.no_grad():
        for b in batches:
            want, got = model(b), runner(b)
            assert got.traj.shape == want.traj.shape
            worst = max(worst, float((got.traj - want.traj).abs().max()))
            for name in ("logits", "attention", "bezier"):
                w, g = getattr(want, name), getattr(got, name)
                assert (w is None) == (g is None)
                if w is not None:  # control points are metres, as the trajectory: the 1e-4 m
                    torch.testing.assert_close(g, w, atol=TOL_M if name == "bezier" else 1e-5, rtol=0)
            assert (got.n_paths, got.n_agents) == (want.n_paths, want.n_agents)
    assert worst < TOL_M
    return worst


def test_bundled_model_equals_eager_on_scenes(bundled):
    path, model = bundled
    _, state = load_onnx(path)
    compare(path, model, scene_batches(state["data_config"]))


def test_fresh_k6_model_equals_eager(fresh):
    path, model = fresh
    synthetic = [example_batch(DataConfig(), model.config.n_path_kinds, batch=n, seed=n) for n in (1, 2, 17)]
    compare(path, model, scene_batches(DataConfig()) + synthetic)


def test_cli_predict_onnx_writes_the_checkpoints_predictions(bundled, tmp_path):
    path, _ = bundled
    a, b = tmp_path / "onnx", tmp_path / "torch"
    r = cli("predict", *SCENES, "--onnx", path, "--out", a)
    assert r.exit_code == 0, r.output
    assert cli("predict", *SCENES, "--checkpoint", BUNDLED, "--out", b).exit_code == 0
    for s in SCENES:
        x, y = svgkit.scenes.read(a / s.name), svgkit.scenes.read(b / s.name)
        assert np.abs(x.predictions.xy - y.predictions.xy).max() < TOL_M
        np.testing.assert_allclose(x.predictions.probabilities, y.predictions.probabilities, atol=1e-6)
        assert x.attention.keys() == y.attention.keys()
        assert all(abs(x.attention[k] - y.attention[k]) < 1e-5 for k in x.attention)
        assert [m.attention for m in x.map] == pytest.approx([m.attention for m in y.map], abs=1e-5)


def _edit_metadata(src: Path, dst: Path, edit) -> Path:
    import onnx

    m = onnx.load(str(src))
    props = {p.key: p.value for p in m.metadata_props}
    del m.metadata_props[:]
    for k, v in edit(props).items():
        m.metadata_props.add(key=k, value=v)
    onnx.save(m, str(dst))
    return dst


def _other_data_config(props):
    meta = json.loads(props["svgnet"])
    meta["data_config"]["max_paths"] = 32
    return {**props, "svgnet": json.dumps(meta)}


@pytest.mark.parametrize("case, message", [
    ("missing", "no such ONNX model"),
    ("empty", "the file is empty"),
    ("corrupt", "not a readable ONNX model"),
    ("truncated", "not a readable ONNX model"),
    ("no-metadata", "not an svgnet export"),
    ("bad-metadata", "damaged svgnet metadata"),
    ("other-data-config", "a model of another data config: input path_cmd is [64, 16] per sample in the graph, [32, 16]"),
])
def test_bad_onnx_files_are_one_line_naming_the_file(bundled, tmp_path, case, message):
    good, _ = bundled
    f = tmp_path / f"{case}.onnx"
    if case == "empty":
        f.write_bytes(b"")
    elif case == "corrupt":
        f.write_bytes(b"<svg>not onnx</svg>")
    elif case == "truncated":
        f.write_bytes(good.read_bytes()[:5000])
    elif case == "no-metadata":
        _edit_metadata(good, f, lambda p: {})
    elif case == "bad-metadata":
        _edit_metadata(good, f, lambda p: {**p, "svgnet": "{not json"})
    elif case == "other-data-config":
        _edit_metadata(good, f, _other_data_config)
    with pytest.raises(svgkit.InputError, match=str(f).replace(".", r"\.")) as e:
        load_onnx(f)
    assert message in str(e.value) and "\n" not in str(e.value)
    r = cli("predict", SCENES[0], "--onnx", f, "--out", tmp_path / "out")
    assert r.exit_code == 1 and r.output.strip() == f"error: {e.value}" and "Traceback" not in r.output


def test_without_onnxruntime_the_error_names_the_extra(bundled, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "onnxruntime", None)   # import onnxruntime -> ImportError
    monkeypatch.setitem(sys.modules, "onnxscript", None)
    with pytest.raises(svgkit.InputError, match=r"install the onnx extra: pip install 'svgnet\[onnx\]'"):
        load_onnx(bundled[0])
    r = cli("predict", SCENES[0], "--onnx", bundled[0], "--out", tmp_path)
    assert r.exit_code == 1 and r.output.strip() == f"error: {INSTALL_HINT}"
    r = cli("export", BUNDLED, "-o", tmp_path / "m.onnx")
    assert r.exit_code == 1 and r.output.strip() == f"error: {INSTALL_HINT}"


def test_checkpoint_and_onnx_together_is_a_usage_error(bundled, tmp_path):
    r = cli("predict", SCENES[0], "--onnx", bundled[0], "--checkpoint", BUNDLED, "--out", tmp_path)
    assert r.exit_code == 2 and "not both" in r.output


def test_an_exporter_failure_is_one_line(monkeypatch, tmp_path):
    """The exporter's pages-long errors become their summary line (the MLP baseline's stable
    sort, aten.sort.stable, has no ONNX function in torch 2.13: it fails this way)."""
    def fail(*a, **kw):
        raise RuntimeError("Failed to convert the exported program to an ONNX model.\n\n## Exception summary\n\n"
                           "<class 'torch.onnx._internal.exporter._errors.DispatchError'>: No ONNX function "
                           "found for aten.sort.stable\n(Refer to the full stack trace above.)")

    monkeypatch.setattr(torch.onnx, "export", fail)
    r = cli("export", BUNDLED, "-o", tmp_path / "m.onnx")
    assert r.exit_code == 1 and r.output.strip() == (
        f"error: {BUNDLED}: the ONNX exporter cannot convert this 'svgnet' model: "
        "No ONNX function found for aten.sort.stable")
    assert not list(tmp_path.iterdir())                                       # nothing half-written
