"""Resampled outlines kept on disk (svgnet.glyphs.stored): found again bit for bit, never stale,
never a crash when the store is damaged or cannot be written."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import svgnet.glyphs.resample as rs
import svgnet.glyphs.stored as stored
from svgnet.glyphs.resample import Resampled, Resampling
from svgnet.glyphs.stored import ResampleStore, item_key, rule_key
from test_classify import make_glyphs, run
from test_glyph_resample import CIRCLE_4, SQUARE_4, SQUARE_8, _item, _Items

RULE = Resampling(32, "top-left", 5.0)


@pytest.fixture(autouse=True)
def fresh_stores():
    """Each test opens its stores as a new process would (a process keeps one store per folder)."""
    stored._OPEN.clear()
    yield
    stored._OPEN.clear()


@pytest.fixture
def items(tmp_path):
    return _Items([_item(tmp_path, d, f"g{k}") for k, d in enumerate((SQUARE_4, SQUARE_8, CIRCLE_4,
                                                                      CIRCLE_4 + " M20 20 L30 25 L35 40"))])


def _all(ds: Resampled) -> list[dict[str, torch.Tensor]]:
    return [ds[i] for i in range(len(ds))]


def _equal(a: list[dict], b: list[dict]) -> None:
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            assert x[k].dtype == y[k].dtype and torch.equal(x[k], y[k]), k


def _no_resampling(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("resampled although the store holds it")
    monkeypatch.setattr(rs, "resample_levels", refuse)


@pytest.mark.parametrize("padded", [True, False])
def test_a_second_dataset_reads_every_item_from_the_store_to_the_bit(tmp_path, items, monkeypatch, padded):
    want = _all(Resampled(items, RULE, padded=padded))  # in memory only
    first = _all(Resampled(items, RULE, padded=padded, store=tmp_path / "cache"))
    _equal(first, want)
    chunks = list((tmp_path / "cache" / "resampled").glob("*/chunk-*"))
    assert len(chunks) == 1  # flushed once the last item was read
    _no_resampling(monkeypatch)
    stored._OPEN.clear()  # another process: read from the files
    for keep in (True, False):  # training keeps items in memory, evaluation does not
        _equal(_all(Resampled(items, RULE, keep=keep, padded=padded, store=tmp_path / "cache")), want)


def test_every_level_of_the_jitter_is_stored(tmp_path, items, monkeypatch):
    first = Resampled(items, RULE, jitter=0.4, weight=1.5, store=tmp_path / "c")
    _all(first)
    _no_resampling(monkeypatch)
    again = Resampled(items, RULE, jitter=0.4, weight=1.5, store=tmp_path / "c")
    assert len(again.store) == len(items)
    torch.manual_seed(0)
    for _ in range(3):
        _all(again)
    assert again.done.keys() == first.done.keys() and len(again.done) == 25 * len(items)
    for key, (P, kept) in first.done.items():
        _equal([rs._unpack(P, kept)], [rs._unpack(*again.done[key])])


def test_another_rule_or_outline_is_resampled_not_taken_from_the_store(tmp_path, items):
    _all(Resampled(items, RULE, store=tmp_path / "c"))
    assert rule_key(32, "top-left", [5.0], [0.0]) != rule_key(32, "top-left", [4.0], [0.0])
    other = Resampled(items, Resampling(32, "top-left", 3.0), store=tmp_path / "c")
    assert len(other.store) == 0
    _equal(_all(other), _all(Resampled(items, Resampling(32, "top-left", 3.0))))
    moved = {**items.items[0], "path_args": items.items[0]["path_args"] + 1.0}  # the same file in another frame
    assert item_key(moved) != item_key(items.items[0])
    ds = Resampled(_Items([moved]), RULE, store=tmp_path / "c")
    assert item_key(moved) not in ds.store.index
    _equal([ds[0]], [Resampled(_Items([moved]), RULE)[0]])


def test_a_damaged_chunk_is_skipped_with_a_line_and_resampled(tmp_path, items):
    want = _all(Resampled(items, RULE))
    _all(Resampled(items, RULE, store=tmp_path / "c"))
    (chunk,) = (tmp_path / "c" / "resampled").glob("*/chunk-*")
    args = chunk / "path_args.npy"
    args.write_bytes(args.read_bytes()[:200])  # truncated
    lines = []
    stored._OPEN.clear()  # another process
    ds = Resampled(items, RULE, store=tmp_path / "c", log=lines.append)
    assert len(ds.store) == 0 and len(lines) == 1 and str(chunk) in lines[0] and "unreadable" in lines[0]
    assert "removed" in lines[0] and not chunk.exists()  # said once, not at every run
    _equal(_all(ds), want)
    stored._OPEN.clear()
    lines.clear()
    again = Resampled(items, RULE, store=tmp_path / "c", log=lines.append)
    assert lines == [] and len(again.store) == len(items)


def test_a_store_that_cannot_be_written_says_so_once_and_the_items_still_come(tmp_path, items, monkeypatch):
    blocked = tmp_path / "c"
    blocked.write_text("a file where the cache folder should be")
    lines = []
    ds = Resampled(items, RULE, store=blocked, log=lines.append)
    monkeypatch.setattr(rs, "FILL_CHUNK", 1)
    assert ds.fill(2) == 0  # no pool for outlines that could not be kept
    _equal(_all(ds), _all(Resampled(items, RULE)))
    ds.store.add(b"\0" * 16, [ds.done[(0, 0)][1]])
    ds.store.flush()
    assert len(lines) == 1 and str(blocked) in lines[0] and "cannot keep" in lines[0]


def test_a_fill_stops_when_the_store_can_no_longer_be_written(tmp_path, items, monkeypatch):
    monkeypatch.setattr(rs, "FILL_CHUNK", 1)
    monkeypatch.setattr(stored, "CHUNK_ITEMS", 1)  # a chunk per glyph: the second write fails
    real_save, calls = np.save, []

    def save(path, a):
        calls.append(path)
        if len(calls) > len(stored._ARRAYS):
            raise OSError(28, "No space left on device")
        real_save(path, a)

    monkeypatch.setattr(stored.np, "save", save)
    lines = []
    ds = Resampled(items, RULE, store=tmp_path / "c", log=lines.append)
    assert ds.fill(2) == 2 and len(ds.store) == 1  # the pool stopped at the failed write
    assert len(lines) == 1 and "No space left" in lines[0]
    monkeypatch.setattr(stored.np, "save", real_save)
    _equal(_all(ds), _all(Resampled(items, RULE)))


def test_chunks_are_written_as_they_fill_and_an_interrupted_write_leaves_nothing(tmp_path, items, monkeypatch):
    monkeypatch.setattr(stored, "CHUNK_ITEMS", 2)
    ds = Resampled(items, RULE, store=tmp_path / "c")
    ds[0], ds[1]
    folder = ds.store.folder
    assert len(list(folder.glob("chunk-*"))) == 1  # two items: a chunk before the epoch ends
    real_save, calls = np.save, []

    def save(path, a):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        real_save(path, a)

    monkeypatch.setattr(stored.np, "save", save)
    ds[2]
    with pytest.raises(KeyboardInterrupt):
        ds[3]
    monkeypatch.setattr(stored.np, "save", real_save)
    assert len(list(folder.glob("chunk-*"))) == 1 and not list(folder.glob(".tmp-chunk-*"))
    assert len(ResampleStore(folder, 1)) == 2  # the whole chunk still serves


def test_many_chunks_are_merged_into_one_when_a_store_opens(tmp_path, items, monkeypatch):
    want = _all(Resampled(items, RULE))
    monkeypatch.setattr(stored, "CHUNK_ITEMS", 1)
    monkeypatch.setattr(stored, "MERGE_CHUNKS", 2)
    folder = Resampled(items, RULE, store=tmp_path / "c").store.folder
    _all(Resampled(items, RULE, store=tmp_path / "c"))
    assert len(list(folder.glob("chunk-*"))) == 4
    stored._OPEN.clear()  # another process
    ds = Resampled(items, RULE, store=tmp_path / "c")
    assert len(list(folder.glob("chunk-*"))) == 1 and len(ds.store) == 4
    _no_resampling(monkeypatch)
    _equal(_all(ds), want)


@pytest.mark.parametrize("jitter", [0.0, 0.4])
def test_worker_processes_fill_the_store_to_the_bit_before_the_first_read(tmp_path, items, monkeypatch, jitter):
    want = Resampled(items, RULE, jitter=jitter)
    _all(want)
    monkeypatch.setattr(rs, "FILL_CHUNK", 1)  # a pool even for four glyphs
    ds = Resampled(items, RULE, jitter=jitter, store=tmp_path / "c")
    assert ds.fill(2) == 4 and len(ds.store) == 4 and not ds.store.pending
    assert ds.fill(2) == 0  # nothing left to do
    _no_resampling(monkeypatch)
    torch.manual_seed(0)
    for _ in range(4 if jitter else 1):
        _all(ds)
    assert ds.done.keys() <= want.done.keys() and len(ds.done) >= len(items)
    for key, packed in ds.done.items():
        _equal([rs._unpack(*packed)], [rs._unpack(*want.done[key])])
    assert Resampled(items, RULE).fill(2) == 0  # no store: the epoch resamples as it reads


def test_a_second_run_on_the_same_folder_resamples_nothing(tmp_path, monkeypatch):
    data = make_glyphs(tmp_path / "glyphs", families=6)
    assert run("train", data, "--out", tmp_path / "a", "--epochs", 1, "--seed", 0).exit_code == 0
    first = run("eval", data, "--checkpoint", tmp_path / "a" / "best.pt", "--split", "test", "--json")
    _no_resampling(monkeypatch)
    stored._OPEN.clear()  # another process
    assert run("train", data, "--out", tmp_path / "b", "--epochs", 1, "--seed", 0).exit_code == 0
    again = run("eval", data, "--checkpoint", tmp_path / "a" / "best.pt", "--split", "test", "--json")
    assert again.exit_code == 0 and again.stdout == first.stdout
