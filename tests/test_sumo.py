"""svgkit.datasets.sumo: an Argoverse 1.1-format dataset simulated with SUMO (skipped without SUMO).

Small datasets (20 scenes, runs of 10-20 scenes on the 5 x 5 grid) keep this module fast.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import process_stat

pytest.importorskip("sumo", reason="SUMO is not installed (pip install 'svgnet[sumo]')")

from svgkit.datasets import sumo as sim  # noqa: E402
from svgkit.errors import InputError  # noqa: E402

HEADER = "TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME"
TRACK_ID = re.compile(r"00000000-0000-0000-0000-\d{12}")
MAP_NAME = re.compile(r"pruned_argoverse_([A-Za-z0-9]+)_(\d+)_vector_map\.xml")
TAGS = {"has_traffic_control", "turn_direction", "is_intersection", "l_neighbor_id", "r_neighbor_id",
        "predecessor", "successor"}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    base = tmp_path_factory.mktemp("sumo")
    a = base / "a"
    report = sim.simulate(a, 20, "grid", seed=0, run_scenes=20)
    return base, a, report


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def read_scene(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def read_map(path: Path) -> tuple[dict[str, tuple[float, float]], dict[int, dict]]:
    from lxml import etree

    root = etree.parse(str(path)).getroot()
    assert root.tag == "ArgoverseVectorMap"
    nodes = {n.get("id"): (float(n.get("x")), float(n.get("y"))) for n in root.findall("node")}
    lanes = {}
    for way in root.findall("way"):
        tags: dict[str, list[str]] = {}
        for t in way.findall("tag"):
            tags.setdefault(t.get("k"), []).append(t.get("v"))
        refs = [nd.get("ref") for nd in way.findall("nd")]
        lanes[int(way.get("lane_id"))] = {"tags": tags, "xy": np.array([nodes[r] for r in refs])}
    return nodes, lanes


def near_centerline(points: np.ndarray, lanes: dict[int, dict]) -> np.ndarray:
    """Distance from each point to the nearest centerline segment."""
    a = np.concatenate([v["xy"][:-1] for v in lanes.values()])
    b = np.concatenate([v["xy"][1:] for v in lanes.values()])
    ab = b - a
    out = []
    for p in points:
        t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
        out.append(np.hypot(*(a + t[:, None] * ab - p).T).min())
    return np.array(out)


def test_report_and_layout(data):
    _, a, report = data
    assert report.failed == []
    assert len(report.done) == 20 and not report.skipped
    assert sorted(int(Path(p).stem) for p in report.done) == list(range(1, 21))
    assert sorted(p.name for p in (a / "map_files").iterdir()) == ["pruned_argoverse_SUMOGRID_10001_vector_map.xml"]
    meta = json.loads((a / "simulation.json").read_text())
    assert meta["complete"] is True
    assert meta["parameters"]["seed"] == 0 and meta["parameters"]["network"] == "grid"
    assert meta["parameters"]["sumo_version"]
    assert meta["stats"]["scenes"] == 20
    assert report.stats == meta["stats"]
    assert (a / "sumo" / "grid.net.xml").exists()


def test_csv_format(data):
    _, a, _ = data
    map_city = MAP_NAME.fullmatch(next((a / "map_files").iterdir()).name).group(1)
    for path in sorted((a / "data").glob("*.csv")):
        assert path.read_text().splitlines()[0] == HEADER
        rows = read_scene(path)
        ts = np.array([float(r["TIMESTAMP"]) for r in rows])
        assert (np.diff(ts) >= 0).all(), "rows ordered by timestamp"
        frames = np.unique(ts)
        assert len(frames) == 50
        assert np.allclose(np.diff(frames), 0.1, atol=1e-6)
        assert {r["CITY_NAME"] for r in rows} == {map_city}
        assert all(TRACK_ID.fullmatch(r["TRACK_ID"]) for r in rows)
        assert {r["OBJECT_TYPE"] for r in rows} <= {"AGENT", "AV", "OTHERS"}
        by_type: dict[str, set[str]] = {}
        for r in rows:
            by_type.setdefault(r["OBJECT_TYPE"], set()).add(r["TRACK_ID"])
        assert len(by_type["AGENT"]) == 1 and len(by_type["AV"]) == 1
        assert not by_type["AGENT"] & by_type["AV"]
        agent = np.array([(float(r["X"]), float(r["Y"])) for r in rows if r["OBJECT_TYPE"] == "AGENT"])
        av = np.array([(float(r["X"]), float(r["Y"])) for r in rows if r["OBJECT_TYPE"] == "AV"])
        assert len(agent) == 50 and len(av) == 50
        assert np.hypot(*(agent[19] - av[19])) <= sim.AV_MAX_DISTANCE + 1e-6
        assert np.hypot(*np.diff(agent, axis=0).T).sum() >= sim.MIN_PATH - 0.01, "the agent moves"
        # OTHERS only where they are within the radius of the agent; one row per track and frame
        at = {f: agent[i] for i, f in enumerate(frames)}
        for r in rows:
            if r["OBJECT_TYPE"] == "OTHERS":
                p = np.array([float(r["X"]), float(r["Y"])])
                assert np.hypot(*(p - at[float(r["TIMESTAMP"])])) <= sim.RADIUS + 1e-3
        keys = [(r["TIMESTAMP"], r["TRACK_ID"]) for r in rows]
        assert len(keys) == len(set(keys))


def test_vector_map(data):
    _, a, _ = data
    nodes, lanes = read_map(next((a / "map_files").iterdir()))
    assert len(lanes) > 500 and len(nodes) > 2 * len(lanes)
    turns = {"LEFT": 0, "RIGHT": 0, "NONE": 0}
    flags = {"is_intersection": 0, "has_traffic_control": 0}
    for lid, lane in lanes.items():
        tags = lane["tags"]
        assert set(tags) <= TAGS
        for k in ("has_traffic_control", "turn_direction", "is_intersection", "l_neighbor_id", "r_neighbor_id"):
            assert len(tags[k]) == 1, (lid, k)
        assert len(lane["xy"]) >= 2
        turns[tags["turn_direction"][0]] += 1
        for k in flags:
            assert tags[k][0] in ("True", "False")
            flags[k] += tags[k][0] == "True"
        for k in ("l_neighbor_id", "r_neighbor_id"):
            v = tags[k][0]
            assert v == "None" or int(v) in lanes
        for p in tags.get("successor", []):
            assert lid in [int(q) for q in lanes[int(p)]["tags"].get("predecessor", [])]
        for p in tags.get("predecessor", []):
            assert lid in [int(q) for q in lanes[int(p)]["tags"].get("successor", [])]
    assert turns["LEFT"] > 20 and turns["RIGHT"] > 20 and turns["NONE"] > 100
    assert flags["is_intersection"] > 50 and flags["has_traffic_control"] > 20
    assert sum("successor" in v["tags"] for v in lanes.values()) > 0.8 * len(lanes)
    # an intersection lane connects two normal lanes (possibly through another junction lane)
    inter = [v for v in lanes.values() if v["tags"]["is_intersection"] == ["True"]]
    assert all("predecessor" in v["tags"] and "successor" in v["tags"] for v in inter)
    # neighbours are symmetric: my left neighbour has me as its right neighbour
    for lid, lane in lanes.items():
        left = lane["tags"]["l_neighbor_id"][0]
        if left != "None":
            assert lanes[int(left)]["tags"]["r_neighbor_id"] == [str(lid)]


def test_agents_drive_on_lanes(data):
    _, a, _ = data
    _, lanes = read_map(next((a / "map_files").iterdir()))
    for path in sorted((a / "data").glob("*.csv"))[:10]:
        agent = np.array([(float(r["X"]), float(r["Y"])) for r in read_scene(path) if r["OBJECT_TYPE"] == "AGENT"])
        d = near_centerline(agent[::3], lanes)
        assert d.max() < 2.5, (path.name, d.max())   # lanes are 3.2 m wide


def test_statistics(data):
    _, a, _ = data
    meta = json.loads((a / "simulation.json").read_text())
    stats = meta["stats"]
    assert stats["share_turn_or_lane_change"] >= 0.5
    assert stats["cv_fde_3s_mean"] >= 3.0
    # recompute the constant-velocity error at 3 s from the files themselves
    fde = []
    for path in sorted((a / "data").glob("*.csv")):
        xy = np.array([(float(r["X"]), float(r["Y"])) for r in read_scene(path) if r["OBJECT_TYPE"] == "AGENT"])
        pred = xy[19] + 30 * (xy[19] - xy[18])
        fde.append(np.hypot(*(pred - xy[49])))
    assert np.mean(fde) >= 3.0
    assert abs(np.mean(fde) - stats["cv_fde_3s_mean"]) < 0.05
    records = json.loads((a / "sumo" / "runs" / "run-000000.json").read_text())["scenes"]
    assert [r["seq_id"] for r in records] == list(range(1, 21))
    assert {r["category"] for r in records} <= {"turn", "lane_change", "speed_change", "other"}


def test_deterministic_and_seeded(data):
    base, a, _ = data
    b = base / "b"
    sim.simulate(b, 20, "grid", seed=0, run_scenes=20)
    assert files(a) == files(b)
    c = base / "c"
    sim.simulate(c, 20, "grid", seed=1, run_scenes=20)
    fa, fc = files(a), files(c)
    assert fa.keys() == fc.keys()
    differ = [k for k in fa if k.startswith("data/") and fa[k] != fc[k]]
    assert len(differ) == 20
    # the grid's geometry does not depend on the seed: the map is the same
    assert fa["map_files/pruned_argoverse_SUMOGRID_10001_vector_map.xml"] == \
        fc["map_files/pruned_argoverse_SUMOGRID_10001_vector_map.xml"]


def test_resume_skips_existing(data):
    _, a, _ = data
    before = {p: p.stat().st_mtime_ns for p in (a / "data").glob("*.csv")}
    # What a worker SIGKILLed mid-write left goes; what is not of this dataset's files stays.
    stale = [a / "data" / ".7.csv.k1ll3d.tmp", a / "sumo" / "runs" / ".run-000000.json.k1ll3d.tmp"]
    other = a / "data" / ".notes.txt.k1ll3d.tmp"
    for p in [*stale, other]:
        p.write_text("half")
    calls = []
    report = sim.simulate(a, 20, "grid", seed=0, run_scenes=20, progress=calls.append)
    assert report.done == [] and len(report.skipped) == 20 and not report.failed
    assert sum(calls) == 20
    assert {p: p.stat().st_mtime_ns for p in (a / "data").glob("*.csv")} == before
    assert not any(p.exists() for p in stale) and other.exists()
    other.unlink()
    with pytest.raises(InputError, match="other parameters"):
        sim.simulate(a, 20, "grid", seed=5, run_scenes=20)


def test_runs_work_in_a_scratch_folder_that_goes_with_the_call(tmp_path, monkeypatch):
    """Each run's temporary folder is inside one of the call's own, removed when the call ends
    (a worker the pool had to SIGKILL cannot remove its folder itself)."""
    import sys
    import tempfile

    module = sys.modules["svgkit.datasets.sumo.simulate"]
    seen = []

    def stopped_in_the_middle(job, sumo, folder):
        seen.append((job.scratch, folder))
        (folder / "fcd.csv").write_text("half")
        raise sim.SimulationError("sumo failed (exit -9)")

    monkeypatch.setattr(module, "_simulate_run", stopped_in_the_middle)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    report = sim.simulate(tmp_path / "out", 6, "grid", seed=0, run_scenes=3)
    assert len(report.failed) == 2 and len(seen) == 2
    assert {scratch for scratch, _ in seen} == {str(seen[0][1].parent)}
    assert Path(seen[0][0]).parent == tmp_path / "tmp" and list((tmp_path / "tmp").iterdir()) == []


def test_a_tool_never_outlives_its_caller(tmp_path):
    """A process SIGKILLed while it runs a SUMO tool (a simulate worker past its grace period)
    takes the tool with it (Linux)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux's")
    pid_file = tmp_path / "tool.pid"
    caller = subprocess.Popen([sys.executable, "-c", (
        "import sys; from pathlib import Path; from svgkit.datasets.sumo.process import Sumo, run_tool; "
        "run_tool(['sh', '-c', 'echo $$ > tool.pid; exec sleep 60'], Sumo(Path('.'), '1.24'), Path(sys.argv[1]), 'x')"),
        str(tmp_path)], cwd=Path(__file__).resolve().parents[1])
    try:
        for _ in range(300):
            if pid_file.exists() and pid_file.read_text().strip():
                break
            time.sleep(0.05)
        tool = int(pid_file.read_text())
        caller.send_signal(signal.SIGKILL)
        caller.wait(10)

        deadline = time.monotonic() + 5
        while process_stat(tool) is not None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_stat(tool) is None, "the tool outlived the process that ran it"
    finally:
        caller.kill()
        if pid_file.exists() and pid_file.read_text().strip():
            try:
                os.kill(int(pid_file.read_text()), signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_runs_in_parallel_and_prefixes(data):
    """Scene n depends on (network, seed, run_scenes, n) only: not on workers, not on the count."""
    base, _, _ = data
    d, e = base / "d", base / "e"
    report = sim.simulate(d, 20, "grid", seed=3, run_scenes=10, workers=2)
    assert len(report.done) == 20 and not report.failed
    sim.simulate(e, 12, "grid", seed=3, run_scenes=10)
    fd, fe = files(d), files(e)
    scenes_e = {k for k in fe if k.startswith("data/")}
    assert len(scenes_e) == 12
    assert all(fd[k] == fe[k] for k in scenes_e)
    assert json.loads(fd["simulation.json"])["stats"]["scenes"] == 20


def test_reads_as_argoverse1(data):
    """The repository's Argoverse 1 converter reads the files like real data."""
    pytest.importorskip("pyarrow")
    from svgkit.datasets import argoverse1

    _, a, _ = data
    maps = {c: argoverse1.load_city_map(p) for c, p in argoverse1.find_maps(a / "map_files").items()}
    assert list(maps) == ["SUMOGRID"]
    for path in sorted((a / "data").glob("*.csv"))[:5]:
        scene = argoverse1.convert(path, maps)
        assert len(scene.frame_timestamps) == 50
        assert sum(t.role == "focal" for t in scene.tracks) == 1
        assert scene.map


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="network"):
        sim.simulate(tmp_path, 5, "hexagon")
    with pytest.raises(ValueError, match="city"):
        sim.simulate(tmp_path, 5, city="SUMO_GRID")
    with pytest.raises(ValueError, match="scenes"):
        sim.simulate(tmp_path, 0)


def test_without_sumo(tmp_path, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "sumo", None)
    monkeypatch.delenv("SUMO_HOME", raising=False)
    with pytest.raises(sim.SumoNotInstalledError, match=r"pip install 'svgnet\[sumo\]'"):
        sim.simulate(tmp_path, 5)
