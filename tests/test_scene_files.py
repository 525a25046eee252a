"""svgnet.trajectories.scenes.SceneFiles: training straight from scene SVG files, no cache."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch

from svgkit.datasets import convert
from svgnet.cache import CachedSamples
from svgnet.config import DataConfig
from svgnet.engine.loop import collate
from svgnet.trajectories.scenes import SCENES, SceneFiles
from conftest import AV1


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("scene-files")
    report = convert.run(AV1 / "forecasting_sample" / "data", out, maps=AV1 / "derived_city_centerlines")
    assert not report.failed and len(report.done) == 5
    return out


def test_items_equal_the_cache_items(scenes, tmp_path):
    cfg = DataConfig()
    files = SceneFiles(scenes, cfg)
    cached = CachedSamples(scenes, SCENES, cfg, cache_dir=tmp_path)
    assert len(files) == len(cached) == 5
    at = {f: i for i, f in enumerate(files.files)}
    for j, f in enumerate(cached.index.files):
        a, b = files[at[str(f)]], cached[j]
        assert a.keys() == b.keys()
        for k in a:
            assert a[k].dtype == b[k].dtype and torch.equal(a[k], b[k]), k
        assert files.meta(at[str(f)]).origin == cached.meta(j).origin
    assert not list(scenes.rglob("*.npy"))  # nothing was written beside the data


def test_an_unreadable_scene_is_skipped_with_one_warning(scenes, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(scenes, data, ignore=shutil.ignore_patterns("*.json"))
    (data / "broken.svg").write_text("<svg")
    said: list[str] = []
    ds = SceneFiles(data, DataConfig(), warn=said.append)
    assert len(ds) == 6
    loader = torch.utils.data.DataLoader(ds, batch_size=3, collate_fn=collate)
    sizes = [b["hist"].shape[0] for b in loader] + [b["hist"].shape[0] for b in loader]
    assert sorted(sizes) == [2, 2, 3, 3]  # the broken file is left out of its batch, both epochs
    assert len(said) == 1 and "broken.svg" in said[0] and said[0].startswith("warning: skipped")
    assert ds.failures[0][0].endswith("broken.svg")


def test_svgnet_train_reads_the_svg_files_without_a_cache(scenes, tmp_path):
    import json

    from click.testing import CliRunner

    from cli.svgnet import main

    data = tmp_path / "data"
    shutil.copytree(scenes, data, ignore=shutil.ignore_patterns("*.json"))
    run = tmp_path / "run"
    r = CliRunner().invoke(main, ["train", str(data), "--val", str(data), "--out", str(run), "--preset", "cpu",
                                  "--epochs", "1", "--batch-size", "2", "--no-cache", "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output
    assert (run / "best.pt").is_file() and (run / "last.pt").is_file()
    assert json.loads(r.stdout.strip().splitlines()[-1])["score"] == "FDE"
    assert not [p for p in data.rglob("*") if p.is_dir()]  # no cache folder beside the data


def _same_batch(a, b) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape and torch.equal(a[k], b[k]), k


def test_a_batch_crosses_processes_as_one_block(scenes):
    """collate's Batch: one buffer, its tensors views of it; a DataLoader worker's batches
    equal the in-process ones, and a batch pickles as one shared block (or, once a key is
    replaced, as a plain dict)."""
    import io
    import pickle
    from multiprocessing.reduction import ForkingPickler

    from svgnet.engine.loop import Batch

    ds = SceneFiles(scenes, DataConfig())
    here = collate([ds[i] for i in range(len(ds))])
    assert isinstance(here, Batch)
    assert len({v.untyped_storage().data_ptr() for v in here.values()}) == 1
    loader = torch.utils.data.DataLoader(ds, batch_size=len(ds), collate_fn=collate, num_workers=1)
    (there,) = list(loader)
    assert isinstance(there, Batch) and there["hist"].is_shared()
    _same_batch(here, there)

    def round_trip(b):
        buf = io.BytesIO()
        ForkingPickler(buf, pickle.HIGHEST_PROTOCOL).dump(b)
        return pickle.loads(buf.getvalue())

    _same_batch(round_trip(here), here)
    edited = collate([ds[i] for i in range(2)])
    edited["hist"] = edited["hist"] * 2  # no longer a view of the buffer
    back = round_trip(edited)
    assert type(back) is dict
    _same_batch(back, edited)
