"""The convert batch job: detection, parallel workers, resume, shards, reports, bad files."""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner

from cli.svgkit import main
from svgkit.datasets import convert
from svgkit.scenes import scene as sc
from conftest import AV1


@pytest.fixture
def src(tmp_path):
    d = tmp_path / "av1" / "val" / "data"
    d.mkdir(parents=True)
    for p in sorted((AV1 / "forecasting_sample" / "data").glob("*.csv")):
        shutil.copy(p, d / p.name)
    (d / "broken.csv").write_text("TIMESTAMP,TRACK_ID,X\n1,2,3\n")
    maps = tmp_path / "av1" / "map_files"
    maps.mkdir()
    for p in (AV1 / "derived_city_centerlines").glob("*.json"):
        shutil.copy(p, maps / p.name)
    return tmp_path / "av1"


def test_convert_finds_maps_runs_in_parallel_and_reports(src, tmp_path):
    out = tmp_path / "out"
    report = convert.run(src, out, workers=2)
    assert len(report.done) == 5 and [f[0].endswith("broken.csv") for f in report.failed] == [True]
    assert "missing columns" in report.failed[0][1] and "broken.csv" in report.failed[0][1]
    assert sorted(p.name for p in (out / "val" / "data").iterdir()) == [f"{s}.svg" for s in (2645, 3700, 3828, 3861, 4791)]
    body = json.loads((out / "convert-report.json").read_text())
    assert body["dataset"] == "argoverse1" and len(body["failed"]) == 1
    assert not list(out.rglob("*.tmp"))  # nothing half-written


def test_resume_skips_up_to_date_and_redoes_changed(src, tmp_path):
    out = tmp_path / "out"
    convert.run(src, out)
    again = convert.run(src, out)
    assert len(again.skipped) == 5 and not again.done
    # Another radius is another dataset: nothing is up to date.
    wider = convert.run(src, out, radius=60.0)
    assert len(wider.done) == 5
    assert sc.read(out / "val" / "data" / "2645.svg").radius == 60.0
    (src / "val" / "data" / "3700.csv").touch()
    partial = convert.run(src, out, radius=60.0)
    assert partial.done == [str(src / "val" / "data" / "3700.csv")]


def test_shards_partition_the_inputs(src, tmp_path):
    names = []
    for i in range(3):
        r = convert.run(src, tmp_path / "out", shard=(i, 3), report_path=tmp_path / f"r{i}.json")
        names += r.done + [f[0] for f in r.failed]
    assert sorted(names) == sorted(str(p) for p in (src / "val" / "data").glob("*.csv"))


def test_cli_convert_and_inspect(src, tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["convert", "argoverse", str(src), str(out), "--workers", "2"])
    assert r.exit_code == 1 and "5 converted, 1 failed" in r.output and "broken.csv" in r.output
    assert "Traceback" not in r.output
    r = CliRunner().invoke(main, ["inspect", "--json", str(out / "val" / "data" / "2645.svg")])
    obj = json.loads(r.output.splitlines()[0])
    assert obj["scene_id"] == "2645" and obj["city"] == "MIA" and obj["observed_frames"] == 20
    agent = [a for a in obj["agents"] if a["role"] == "focal"][0]
    assert len(agent["xy"]) == len(agent["timestamps"]) == 50 and agent["object_type"] == "AGENT"
    assert all({"id", "turn_direction", "is_intersection", "has_traffic_control", "points"} <= set(la) for la in obj["lanes"])


def test_missing_maps_is_a_clear_error(tmp_path):
    d = tmp_path / "flat"
    d.mkdir()
    shutil.copy(next((AV1 / "extra_sequences").glob("*.csv")), d)
    r = CliRunner().invoke(main, ["convert", "argoverse", str(d), str(tmp_path / "o")])
    assert r.exit_code == 1 and "no Argoverse 1 city maps" in r.output and "Traceback" not in r.output
