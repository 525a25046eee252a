"""svgnet.trajectories.scenes and svgnet.cache on scenes converted from the real Argoverse 1 sample sequences."""

from __future__ import annotations

import math
import mmap
import os
import pickle
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

import svgkit
from svgkit.datasets import convert
from svgkit.scenes import scene as sc
from svgkit.tensors import CMD_END, SLOTS
from svgnet import cache as svgcache
from svgnet.cache import CachedSamples
from svgnet.config import PATH_KINDS, DataConfig
from svgnet.engine.loop import collate
from svgnet.trajectories.scenes import KEYS, SCENES, load_sample, read_sample, sample_fields
from conftest import AV1

CFG = DataConfig()


@pytest.fixture(scope="session")
def scenes_dir(tmp_path_factory) -> Path:
    """The 5 real AV1 sequences converted into scene SVGs (once per session)."""
    out = tmp_path_factory.mktemp("scenes")
    report = convert.run(AV1 / "forecasting_sample" / "data", out, maps=AV1 / "derived_city_centerlines")
    assert not report.failed and len(report.done) == 5
    return out


@pytest.fixture(scope="session")
def scene_files(scenes_dir) -> list[Path]:
    return sorted(scenes_dir.glob("*.svg"))


@pytest.fixture(scope="session")
def samples(scene_files) -> dict[Path, tuple[dict, object]]:
    return {p: read_sample(p, CFG) for p in scene_files}


@pytest.fixture
def data_dir(scene_files, tmp_path) -> Path:
    """A private copy of the scene files, free to touch and break."""
    d = tmp_path / "data"
    d.mkdir()
    for p in scene_files:
        shutil.copy2(p, d / p.name)
    return d


def to_focal(xy: np.ndarray, scene: sc.Scene) -> np.ndarray:
    """City -> focal frame by hand: R(-heading) (xy - origin)."""
    c, s = math.cos(scene.heading), math.sin(scene.heading)
    d = np.asarray(xy, dtype=np.float64) - np.asarray(scene.origin)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


# -- samples -------------------------------------------------------------------------------

def test_keys_shapes_dtypes(samples):
    fields = sample_fields(CFG)
    for arrays, _ in samples.values():
        assert tuple(arrays) == KEYS
        for k, v in arrays.items():
            assert (v.shape, v.dtype) == fields[k], k
        assert arrays["path_kind"].max() < len(PATH_KINDS)


def test_history_ends_at_origin_and_heads_along_x(samples):
    for arrays, meta in samples.values():
        h, m = arrays["hist"], arrays["hist_mask"]
        assert m.all()
        np.testing.assert_allclose(h[-1], 0.0, atol=1e-6)
        step = np.diff(h[-4:], axis=0).mean(axis=0)  # the last 3 steps
        assert step[0] > 0 and abs(step[1]) < 0.3 * step[0], (meta.scene_id, step)
        assert (h[:-1, 0] < 0.5).all()  # the past lies behind


def test_future_continues_the_history(samples):
    for arrays, meta in samples.values():
        assert arrays["future_mask"].all()
        f0 = arrays["future"][0]
        steps = np.hypot(*np.diff(arrays["hist"][-6:], axis=0).T)
        assert f0[0] > 0 and np.hypot(*f0) <= 2 * steps.max(), (meta.scene_id, f0, steps)
        # and the whole future is a smooth track: no jump larger than 3 m between frames
        assert np.hypot(*np.diff(arrays["future"], axis=0).T).max() < 3.0


def test_tracks_match_the_city_coordinates(scene_files, samples):
    for p in scene_files:
        arrays, meta = samples[p]
        scene = sc.read(p, future=True)
        focal = scene.focal
        np.testing.assert_allclose(arrays["hist"], to_focal(focal.xy[:20], scene), atol=1e-4)
        np.testing.assert_allclose(arrays["future"], to_focal(focal.xy[20:50], scene), atol=1e-4)
        # the metadata maps back to the city frame
        np.testing.assert_allclose(meta.to_city(arrays["hist"]), focal.xy[:20], atol=1e-4)
        assert meta.scene_id == scene.scene_id == p.stem and meta.path == str(p) and meta.city == scene.city


def test_agents_nearest_first_aligned_on_frames(scene_files, samples):
    for p in scene_files:
        arrays, _ = samples[p]
        scene = sc.read(p)
        frames = scene.frame_timestamps
        others = [t for t in scene.tracks if t.role != "focal" and t.observed > 0]
        valid = arrays["agents_valid"]
        assert valid.sum() == min(CFG.max_agents, len(others))
        assert (valid[: valid.sum()]).all()  # valid rows first
        last = np.array([a[np.nonzero(m)[0][-1]] for a, m in zip(arrays["agents"], arrays["agents_mask"]) if m.any()])
        dist = np.hypot(*last.T)
        assert (np.diff(dist) >= 0).all()
        # every kept agent is one track, on its frames
        by_start = {}
        for t in others:
            idx = np.searchsorted(frames, t.timestamps)
            by_start[t.track_id] = (idx, to_focal(t.xy, scene))
        for a, m in zip(arrays["agents"][valid], arrays["agents_mask"][valid]):
            match = [tid for tid, (idx, xy) in by_start.items()
                     if np.array_equal(np.nonzero(m)[0], idx) and np.allclose(a[m], xy, atol=1e-4)]
            assert len(match) == 1
        # the nearest track of all is the first row
        far = {tid: np.hypot(*xy[-1]) for tid, (_, xy) in by_start.items()}
        assert math.isclose(dist[0], min(far.values()), abs_tol=1e-4)


def test_agents_truncated(scene_files, samples):
    small = replace(CFG, max_agents=3)
    for p in scene_files:
        full = samples[p][0]
        few = load_sample(p, small)
        assert few["agents"].shape == (3, CFG.t_obs, 2)
        np.testing.assert_array_equal(few["agents"], full["agents"][:3])
        np.testing.assert_array_equal(few["agents_mask"], full["agents_mask"][:3])


def row_distance(arrays) -> np.ndarray:
    """Nearest used point of each valid row to the origin."""
    pts = np.where(arrays["path_arg_mask"][..., None], arrays["path_args"], np.inf)
    d = np.hypot(pts[..., 0], pts[..., 1]).reshape(len(pts), -1).min(axis=1)
    return d[arrays["path_mask"]]


def test_paths_nearest_first_within_radius(scene_files, samples):
    for p in scene_files:
        arrays, _ = samples[p]
        scene = sc.read(p)
        near = sorted(np.hypot(*to_focal(m.xy, scene).T).min() for m in scene.map)
        within = [d for d in near if d <= CFG.path_radius]
        n = arrays["path_mask"].sum()
        assert n == min(CFG.max_paths, len(within)) and arrays["path_mask"][:n].all()
        d = row_distance(arrays)
        assert (np.diff(d) >= 0).all() and d.max() <= CFG.path_radius
        np.testing.assert_allclose(d, within[:n], atol=1e-3)
        assert (arrays["path_kind"][:n] == PATH_KINDS.index("centerline")).all()  # AV1: lanes only


def test_paths_truncated_and_split(scene_files, samples):
    p = scene_files[0]
    full = samples[p][0]
    few = load_sample(p, replace(CFG, max_paths=5))
    np.testing.assert_array_equal(few["path_args"], full["path_args"][:5])
    np.testing.assert_array_equal(few["path_cmd"], full["path_cmd"][:5])
    # Rows of 4 commands: a 10-point lane takes 3 rows (M + 3 L, then M + 3 L, then M + 3 L).
    split = load_sample(p, replace(CFG, max_commands=4))
    assert split["path_mask"].all()
    first = full["path_args"][0][full["path_arg_mask"][0][:, 3], 3]
    got = split["path_args"][:3, :, 3].reshape(-1, 2)
    got = got[split["path_arg_mask"][:3, :, 3].reshape(-1)]
    # each continuation row repeats the previous row's last point as its M
    np.testing.assert_allclose(np.unique(got, axis=0), np.unique(first, axis=0), atol=1e-6)


def test_map_rows_are_in_the_focal_frame(scene_files, samples):
    for p in scene_files:
        arrays, _ = samples[p]
        scene = sc.read(p)
        lanes = sorted(scene.map, key=lambda m: np.hypot(*to_focal(m.xy, scene).T).min())
        lane = to_focal(lanes[0].xy, scene)
        row = arrays["path_args"][0][arrays["path_arg_mask"][0][:, 3], 3]  # the end points: M, L, L, ...
        np.testing.assert_allclose(row, lane, atol=2e-4)  # the drawn geometry has 4 decimals


def test_masked_entries_are_zero(samples):
    for arrays, _ in samples.values():
        a = arrays
        assert (a["hist"][~a["hist_mask"]] == 0).all()
        assert (a["future"][~a["future_mask"]] == 0).all()
        assert (a["agents"][~a["agents_mask"]] == 0).all()
        assert not a["agents_mask"][~a["agents_valid"]].any()
        assert (a["path_args"][~a["path_arg_mask"]] == 0).all()
        assert (a["path_cmd"][~a["path_cmd_mask"]] == CMD_END).all()
        assert not a["path_cmd_mask"][~a["path_mask"]].any()
        assert (a["path_kind"][~a["path_mask"]] == 0).all()
        np.testing.assert_array_equal(a["path_arg_mask"], SLOTS[a["path_cmd"]])


def test_without_future(scene_files):
    a = load_sample(scene_files[0], CFG, future=False)
    assert not a["future_mask"].any() and (a["future"] == 0).all() and a["hist_mask"].all()


def test_errors_name_the_file(scene_files, tmp_path):
    text = scene_files[0].read_text()
    no_focal = tmp_path / "no-focal.svg"
    no_focal.write_text(text.replace('data-role="focal"', 'data-role="other"'))
    with pytest.raises(svgkit.InputError, match="no-focal.svg: no focal track"):
        load_sample(no_focal, CFG)
    with pytest.raises(svgkit.InputError, match=f"{scene_files[0].name}.*t_obs = 25"):
        load_sample(scene_files[0], replace(CFG, t_obs=25))
    plain = tmp_path / "plain.svg"
    plain.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><path d="M0 0H5"/></svg>')
    with pytest.raises(svgkit.InputError, match="plain.svg.*not a scene"):
        load_sample(plain, CFG)


# -- the cache -----------------------------------------------------------------------------

def assert_same(item: dict[str, torch.Tensor], arrays: dict[str, np.ndarray]) -> None:
    assert tuple(item) == KEYS
    for k in KEYS:
        assert item[k].dtype == torch.from_numpy(arrays[k]).dtype, k
        np.testing.assert_array_equal(item[k].numpy(), arrays[k], err_msg=k)


def test_dataset_matches_load_sample_and_reads_without_parsing(data_dir, monkeypatch):
    ds = CachedSamples(data_dir, SCENES, CFG)
    assert len(ds) == 5 and ds.index.folder == data_dir / ".svgnet-cache" / CFG.cache_key()
    expected = [load_sample(p, CFG) for p in sorted(data_dir.glob("*.svg"))]

    def no_parsing(*a, **k):
        raise AssertionError("svgkit.load called")

    monkeypatch.setattr(svgkit, "load", no_parsing)
    again = CachedSamples(data_dir, SCENES, CFG)
    assert again.index.parsed_files == [] and again.index.reused == 5
    for i, arrays in enumerate(expected):
        assert_same(again[i], arrays)
    m = again.meta(0)
    assert m.scene_id == sorted(data_dir.glob("*.svg"))[0].stem and m.city in ("MIA", "PIT")
    with pytest.raises(IndexError):
        again[5]


def test_touching_a_file_invalidates_it(data_dir):
    build = svgcache.build_cache(data_dir, SCENES, CFG)
    assert len(build.parsed_files) == 5
    p = sorted(data_dir.glob("*.svg"))[2]
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    again = svgcache.build_cache(data_dir, SCENES, CFG)
    assert again.parsed_files == [str(p.resolve())] and again.reused == 4
    ds = CachedSamples(data_dir, SCENES, CFG)
    assert ds.index.parsed_files == []
    assert_same(ds[2], load_sample(p, CFG))
    # An edit (new size) too.
    p.write_text(p.read_text().replace('data-scene-id="', 'data-scene-id="x', 1))
    third = svgcache.build_cache(data_dir, SCENES, CFG)
    assert third.parsed_files == [str(p.resolve())] and third.about[2]["scene_id"] == "x" + p.stem


def test_changes_compact_without_parsing(data_dir, monkeypatch):
    svgcache.build_cache(data_dir, SCENES, CFG)
    files = sorted(data_dir.glob("*.svg"))
    for p in files[:2]:
        st = p.stat()
        os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    files[4].unlink()
    index = svgcache.build_cache(data_dir, SCENES, CFG)  # 3 dead rows of 7: compacted
    assert index.compacted and len(index.shards) == 1 and len(index) == 4
    assert sorted(d.name for d in index.folder.iterdir() if d.is_dir()) == index.shards
    ds = CachedSamples(data_dir, SCENES, CFG)
    for i, p in enumerate(files[:4]):
        assert_same(ds[i], load_sample(p, CFG))


def test_another_config_another_key(data_dir):
    a = svgcache.build_cache(data_dir, SCENES, CFG)
    other = replace(CFG, max_paths=8)
    b = svgcache.build_cache(data_dir, SCENES, other)
    assert a.folder != b.folder and b.folder.name == other.cache_key() != CFG.cache_key()
    assert len(b.parsed_files) == 5
    assert CachedSamples(data_dir, SCENES, other)[0]["path_cmd"].shape == (8, CFG.max_commands)
    assert svgcache.build_cache(data_dir, SCENES, CFG).parsed_files == []  # the first cache is still there
    elsewhere = svgcache.build_cache(data_dir, SCENES, CFG, cache_dir=data_dir.parent / "caches")
    assert elsewhere.folder.parent == data_dir.parent / "caches" and len(elsewhere.parsed_files) == 5


def test_corrupt_file_is_a_failure_and_skipped(data_dir):
    (data_dir / "broken.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1')
    (data_dir / "sub").mkdir()
    (data_dir / "sub" / "drawing.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>')
    report = svgcache.cache_command(data_dir, SCENES, CFG, workers=1)
    assert report.exit_code == 1 and len(report.done) == 5 and report.samples == 5
    failed = dict(report.failed)
    assert set(failed) == {str(data_dir / "broken.svg"), str(data_dir / "sub" / "drawing.svg")}
    assert "broken.svg" in failed[str(data_dir / "broken.svg")] and "XML" in failed[str(data_dir / "broken.svg")]
    assert "not a scene" in failed[str(data_dir / "sub" / "drawing.svg")]
    ds = CachedSamples(data_dir, SCENES, CFG)
    assert len(ds) == 5 and len(ds.failures) == 2 and ds.index.parsed_files == []  # failures are remembered
    assert all("broken" not in f for f in ds.index.files)
    again = svgcache.cache_command(data_dir, SCENES, CFG)
    assert len(again.skipped) == 5 and len(again.failed) == 2 and "5 samples" in again.summary()


def test_parallel_build_and_progress(data_dir, tmp_path):
    ticks: list[int] = []
    par = svgcache.build_cache(data_dir, SCENES, CFG, cache_dir=tmp_path / "par", workers=2, progress=ticks.append)
    assert sum(ticks) == 5 and len(par) == 5
    ser = CachedSamples(data_dir, SCENES, CFG, cache_dir=tmp_path / "ser")
    pards = CachedSamples(data_dir, SCENES, CFG, cache_dir=tmp_path / "par")
    assert pards.index.parsed_files == []
    for i in range(5):
        for k in KEYS:
            assert torch.equal(ser[i][k], pards[i][k])
    ticks.clear()
    svgcache.build_cache(data_dir, SCENES, CFG, cache_dir=tmp_path / "par", progress=ticks.append)
    assert ticks == [5]


def test_memmap_backed_and_bounded(data_dir):
    ds = CachedSamples(data_dir, SCENES, CFG)
    shards = ds.index.open()
    assert all(isinstance(v, np.memmap) for s in shards for v in s.values())
    view = ds._shards()[0]["path_args"]
    base = view
    while not isinstance(base, mmap.mmap) and getattr(base, "base", None) is not None:
        base = base.base
    assert isinstance(base, mmap.mmap)
    # one file per field per shard, no per-scene files, no pickles
    names = {f.name for f in ds.index.folder.rglob("*") if f.is_file()}
    assert names == {f"{k}.npy" for k in svgcache.store_fields(SCENES, CFG)} | {"manifest.json", ".lock"}
    # a pickled dataset (DataLoader workers under spawn) carries no sample data
    assert len(pickle.dumps(ds)) < 20_000
    # items are writable copies, not views into the cache
    item = ds[0]
    item["hist"] += 1
    assert_same(ds[0], load_sample(ds.index.files[0], CFG))


def test_dataloader_batches(data_dir):
    ds = CachedSamples(data_dir, SCENES, CFG)
    dl = torch.utils.data.DataLoader(ds, batch_size=2, shuffle=True, collate_fn=collate, num_workers=0)
    batches = list(dl)
    assert [b["hist"].shape[0] for b in batches] == [2, 2, 1]
    b = batches[0]
    fields = sample_fields(CFG)
    assert tuple(b) == KEYS
    for k, (shape, dt) in fields.items():
        assert tuple(b[k].shape) == (2, *shape) and b[k].dtype == torch.from_numpy(np.zeros(0, dt)).dtype


def test_missing_input_and_empty_folder(tmp_path):
    with pytest.raises(svgkit.InputError, match="no such file"):
        svgcache.build_cache(tmp_path / "nope", SCENES, CFG)
    with pytest.raises(svgkit.InputError, match="no scene files"):
        CachedSamples(tmp_path, SCENES, CFG)


# -- the rasterized scene (the raster + ResNet-18 ablation's input) ------------------------

def test_raster_draws_the_centerlines_around_the_focal_agent(scene_files, samples):
    cfg = replace(CFG, raster=64)
    p = scene_files[0]
    arrays, _ = read_sample(p, cfg)
    r = arrays["raster"]
    assert r.shape == (3, 64, 64) and r.dtype == np.uint8
    assert set(arrays) == set(KEYS) | {"raster"}
    assert r[0].max() > 100 and r[0].mean() > 1  # centerlines in red (1 m lines, 1.9 m pixels)
    # The focal agent drives on a lane: some centerline passes within 3 m (~1.6 px) of the centre.
    assert r[0, 30:34, 30:34].max() > 0
    # Map paths in the raster = the paths the encoder sees: nothing drawn outside them.
    again = read_sample(p, replace(cfg, max_paths=1))[0]["raster"]
    assert again[0].sum() < r[0].sum()


def test_raster_field_only_changes_the_key_when_used():
    assert DataConfig().cache_key() == DataConfig(raster=0).cache_key() != DataConfig(raster=32).cache_key()
    assert "raster" not in sample_fields(CFG) and sample_fields(replace(CFG, raster=8))["raster"][0] == (3, 8, 8)
