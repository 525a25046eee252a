"""Argoverse 1 sequences -> scene SVGs -> back, on the real data in tests/fixtures/argoverse1
(and, marked ``full_data``, on the full set in ../shared/data/argoverse1 when it is there)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import svgkit
from svgkit.scenes import scene as sc
from svgkit.datasets import argoverse1 as av1
from conftest import AV1, SHARED_DATA, full_data_params

CENTERLINES = AV1 / "derived_city_centerlines"
FULL = SHARED_DATA / "argoverse1"


def _load_maps(folder: Path) -> dict:
    return {c: av1.load_city_map(p) for c, p in av1.find_maps(folder).items()}


@pytest.fixture(scope="module")
def maps():
    return _load_maps(CENTERLINES)


@pytest.fixture(scope="module")
def full_maps():
    """The whole derived city maps of ../shared/data (the fixtures hold crops of them)."""
    return _load_maps(FULL / "derived_city_centerlines")


def csv_tracks(path: Path) -> dict[str, tuple[list[float], list[tuple[float, float]], str]]:
    out: dict = {}
    with open(path) as fh:
        for row in csv.DictReader(fh):
            ts, xy, _ = out.setdefault(row["TRACK_ID"], ([], [], row["OBJECT_TYPE"]))
            ts.append(float(row["TIMESTAMP"]))
            xy.append((float(row["X"]), float(row["Y"])))
    return out


SEQUENCES = sorted(AV1.rglob("*.csv"))


def test_fixture_sequences(maps):
    # The 5 of the official forecasting sample and 4 more: both cities, irregular sampling.
    assert [p.stem for p in SEQUENCES] == ["14", "16", "36", "65", "2645", "3700", "3828", "3861", "4791"]
    assert set(maps) == {"MIA", "PIT"}
    assert {av1.convert(p, maps).city for p in SEQUENCES} == {"MIA", "PIT"}


@pytest.mark.parametrize("path", full_data_params(SEQUENCES, FULL, "**/*.csv", AV1))
def test_round_trip_every_track_exactly(path, request, tmp_path):
    # The fixture sequences with the fixture maps; the rest of the full set with the full maps.
    maps = request.getfixturevalue("full_maps" if request.node.get_closest_marker("full_data") else "maps")
    scene = av1.convert(path, maps)
    out = tmp_path / "s.svg"
    sc.write(scene, out)
    back = sc.read(out, future=True)
    expected = csv_tracks(path)
    got = {t.track_id: t for t in back.tracks}
    assert set(got) == set(expected)
    for tid, (ts, xy, otype) in expected.items():
        order = np.argsort(ts, kind="stable")
        t = got[tid]
        assert t.object_type == otype
        np.testing.assert_allclose(t.timestamps, np.array(ts)[order], rtol=0, atol=1e-6)
        np.testing.assert_allclose(t.xy, np.array(xy)[order], rtol=0, atol=1e-4)
    assert back.scene_id == path.stem and back.dataset == "argoverse1" and back.observed_frames == 20
    focal = back.focal
    assert focal.observed == 20 and len(focal.timestamps) == 50
    # The lanes the map holds within the radius, by brute force over the whole city map.
    city = maps[back.city]
    o = np.array(back.origin)
    want = set()
    for lane in city.lanes:
        a, b = lane.xy[:-1], lane.xy[1:]
        ab = b - a
        t_ = np.clip(((o - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
        if (np.hypot(*(a + t_[:, None] * ab - o).T) <= scene.radius).any():
            want.add(lane.id)
    lanes = {m.id: m for m in back.lanes()}
    assert set(lanes) == want
    for lane in city.lanes:
        if lane.id in lanes:
            np.testing.assert_allclose(lanes[lane.id].xy, lane.xy, atol=2e-4)


@pytest.mark.full_data
@pytest.mark.skipif(not FULL.is_dir(), reason=f"optional full data set {FULL} not present")
def test_cropped_fixture_maps_convert_as_the_full_maps(maps, full_maps):
    # The fixture maps are crops (scripts/make_fixtures.py): each fixture scene must come out the
    # same with them as with the whole city map, lane for lane.
    for path in SEQUENCES:
        a, b = av1.convert(path, maps), av1.convert(path, full_maps)
        assert [m.id for m in a.map] == [m.id for m in b.map] and a.heading == b.heading, path.name
        assert len(a.map) > 10, path.name
        for m, n in zip(a.map, b.map):
            np.testing.assert_array_equal(m.xy, n.xy)


def test_observed_only_read_has_no_future(maps, tmp_path):
    out = tmp_path / "s.svg"
    sc.write(av1.convert(SEQUENCES[0], maps), out)
    s = sc.read(out)
    assert all(t.future == 0 for t in s.tracks) and len(s.frame_timestamps) == 20
    assert s.focal.xy.shape == (20, 2)


def test_scene_file_is_valid_svg_in_the_focal_frame(maps, tmp_path):
    out = tmp_path / "s.svg"
    scene = av1.convert(SEQUENCES[0], maps)
    sc.write(scene, out)
    root = etree.parse(str(out)).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    d = svgkit.load(out)
    svgkit.check_normalized(d)
    focal = [p for p in d.paths if "focal" in p.classes and "observed" in p.classes][0]
    end = focal.subpaths[0].points[-1, 3]
    np.testing.assert_allclose(end, [0, 0], atol=1e-4)  # origin at the last observed position
    # Heading along +x: the history comes from the left (negative x).
    start = focal.subpaths[0].points[0, 0]
    assert start[0] < -1 and abs(start[1]) < abs(start[0])


def test_scene_renders_with_map_and_agent_pixels(maps, tmp_path):
    from conftest import pixels

    out = tmp_path / "s.svg"
    sc.write(av1.convert(SEQUENCES[0], maps), out)
    img = pixels(out.read_bytes(), size=800)
    blue = (np.abs(img.astype(int) - [0x1c, 0x7e, 0xd6]).max(axis=-1) < 40)
    ys, xs = np.nonzero(blue)
    assert len(xs) > 10, "focal history not drawn"
    assert xs.mean() < 400 and abs(ys.mean() - 400) < 20  # left of centre, on the centre line
    grey = (img < 235).all(axis=-1) & ~blue
    assert grey.mean() > 0.005, "no map drawn"


def _write_csv(path: Path, rows: list[list]) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["TIMESTAMP", "TRACK_ID", "OBJECT_TYPE", "X", "Y", "CITY_NAME"])
        w.writerows(rows)
    return path


def _rows(n: int = 50, city: str = "PIT", agent: bool = True) -> list[list]:
    rows = []
    for i in range(n):
        t = 315970000.0 + 0.1 * i
        if agent:
            rows.append([t, "a", "AGENT", 2661.0 + i, 1145.0, city])
        rows.append([t, "b", "AV", 2600.0 + i, 1140.0, city])
    return rows


def test_test_split_without_future_converts(maps, tmp_path):
    s = av1.convert(_write_csv(tmp_path / "t.csv", _rows(20)), maps)
    assert not s.has_future and s.focal.observed == 20 and s.focal.future == 0
    out = tmp_path / "t.svg"
    sc.write(s, out)
    assert not sc.read(out, future=True).has_future


@pytest.mark.parametrize("make, match", [
    (lambda p: _write_csv(p, _rows(city="NYC")), "no map for city 'NYC'"),
    (lambda p: _write_csv(p, _rows(agent=False)), "no AGENT"),
    (lambda p: _write_csv(p, _rows(15)), "15 frames"),
    (lambda p: _write_csv(p, [r for r in _rows() if not (r[2] == "AGENT" and r[0] < 315970000.5)]), "of 20 observed"),
    (lambda p: _write_csv(p, _rows()[:10] + [[315970009.0, "a", "AGENT", "nan", 1.0, "PIT"]] + _rows()[10:]), "NaN"),
    (lambda p: (p.write_text("TIMESTAMP,TRACK_ID,X,Y\n1,a,2,3\n"), p)[1], "missing columns OBJECT_TYPE, CITY_NAME"),
    (lambda p: (p.write_bytes(b""), p)[1], "not a readable|no rows"),
    (lambda p: (p.write_bytes(b"\x00\xff garbage \x01\n\x02"), p)[1], "not a readable|missing columns"),
])
def test_bad_sequences_name_the_file_and_problem(make, match, maps, tmp_path):
    path = make(tmp_path / "bad.csv")
    with pytest.raises(svgkit.InputError, match=match) as e:
        av1.convert(path, maps)
    assert "bad.csv" in str(e.value)


def test_official_vector_map_xml(tmp_path):
    xml = tmp_path / "pruned_argoverse_TST_1_vector_map.xml"
    xml.write_text("""<?xml version="1.0" ?>
<ArgoverseVectorMap>
  <node id="0" x="0.0" y="0.0"/><node id="1" x="10.0" y="0.0"/><node id="2" x="20.0" y="5.0"/>
  <way lane_id="7">
    <tag k="has_traffic_control" v="True"/><tag k="turn_direction" v="LEFT"/>
    <tag k="is_intersection" v="True"/><tag k="l_neighbor_id" v="None"/><tag k="r_neighbor_id" v="8"/>
    <nd ref="0"/><nd ref="1"/><nd ref="2"/>
    <tag k="predecessor" v="5"/><tag k="predecessor" v="6"/><tag k="successor" v="9"/>
  </way>
</ArgoverseVectorMap>""")
    found = av1.find_maps(tmp_path)
    assert found == {"TST": xml}
    m = av1.load_city_map(xml)
    (lane,) = m.lanes
    assert (lane.id, lane.turn_direction, lane.is_intersection, lane.has_traffic_control) == ("7", "LEFT", True, True)
    assert (lane.predecessors, lane.successors, lane.left_neighbor, lane.right_neighbor) == (("5", "6"), ("9",), None, "8")
    np.testing.assert_array_equal(lane.xy, [[0, 0], [10, 0], [20, 5]])
