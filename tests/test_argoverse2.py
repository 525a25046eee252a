"""Argoverse 2 scenario -> scene SVG, checked against the real sample data in tests/fixtures/argoverse2
(the sensor-log maps also on the rest of ../shared/data/argoverse2, marked ``full_data``, when there)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import pyarrow as pa  # a dependency of svgkit's converters, not an extra
import pyarrow.parquet as pq

import svgkit
from svgkit.scenes import scene as S
from svgkit.datasets import argoverse2 as av2
from svgkit.errors import InputError
from conftest import AV2 as DATA, SHARED_DATA, full_data_params

PARQUETS = sorted(DATA.glob("forecasting_scenarios/*/scenario_*.parquet"))
SENSOR_MAPS = sorted(DATA.glob("sensor_log_maps/*/log_map_archive_*.json"))
SENSOR_MAP_GLOB = "sensor_log_maps/*/log_map_archive_*.json"


def test_fixture_files():
    assert len(PARQUETS) == 1 and len(SENSOR_MAPS) == 2
    assert {p.name.split("____")[1].split("_")[0] for p in SENSOR_MAPS} == {"MIA", "PIT"}


@pytest.fixture(scope="module")
def parquet() -> Path:
    assert PARQUETS, f"no scenario parquet under {DATA}"
    return PARQUETS[0]


@pytest.fixture(scope="module")
def map_json(parquet) -> Path:
    (m,) = parquet.parent.glob("log_map_archive_*.json")
    return m


@pytest.fixture(scope="module")
def table(parquet):
    return pq.read_table(parquet)


@pytest.fixture(scope="module")
def rows(table) -> dict[str, np.ndarray]:
    return {c: table.column(c).to_numpy() for c in table.column_names}


@pytest.fixture(scope="module")
def scene(parquet):
    return av2.convert(parquet)


@pytest.fixture(scope="module")
def svg_file(scene, tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("av2") / "scene.svg"
    S.write(scene, p)
    return p


def _expected_tracks(rows) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """track id -> (timesteps, seconds, city xy), sorted by timestep, straight from the parquet."""
    out = {}
    for tid in np.unique(rows["track_id"]):
        sel = np.flatnonzero(rows["track_id"] == tid)
        sel = sel[np.argsort(rows["timestep"][sel])]
        steps = rows["timestep"][sel]
        secs = np.array([rows["start_timestamp"][i] / 1e9 + s / 10 for i, s in zip(sel, steps)])
        xy = np.stack([rows["position_x"][sel], rows["position_y"][sel]], axis=1)
        out[str(tid)] = (steps, secs, xy)
    return out


# -- the scene and its file -----------------------------------------------------------------

def test_scene_metadata(scene, rows):
    focal = str(rows["focal_track_id"][0])
    assert scene.dataset == "argoverse2"
    assert scene.scene_id == str(rows["scenario_id"][0]) == "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
    assert scene.city == "austin"
    assert scene.observed_frames == 50
    assert scene.has_future
    assert len(scene.frame_timestamps) == 110
    assert scene.frame_timestamps[0] == rows["start_timestamp"][0] / 1e9
    assert np.allclose(np.diff(scene.frame_timestamps), 0.1, atol=1e-6)
    at49 = np.flatnonzero((rows["track_id"] == focal) & (rows["timestep"] == 49))[0]
    assert scene.origin == (rows["position_x"][at49], rows["position_y"][at49])
    assert scene.heading == rows["heading"][at49]
    roles = {t.track_id: t.role for t in scene.tracks}
    assert roles[focal] == "focal" and roles["AV"] == "av"
    assert sum(r == "focal" for r in roles.values()) == 1 and sum(r == "av" for r in roles.values()) == 1


def test_round_trip_matches_parquet(svg_file, rows):
    back = S.read(svg_file, future=True)
    want = _expected_tracks(rows)
    assert {t.track_id for t in back.tracks} == set(want)
    assert len(back.frame_timestamps) == 110
    types = {str(t): str(o) for t, o in zip(rows["track_id"], rows["object_type"])}
    for tr in back.tracks:
        steps, secs, xy = want[tr.track_id]
        assert len(tr.timestamps) == len(steps)
        np.testing.assert_allclose(tr.timestamps, secs, rtol=0, atol=1e-6)
        np.testing.assert_allclose(tr.xy, xy, rtol=0, atol=1e-4)
        np.testing.assert_allclose(tr.timestamps, back.frame_timestamps[steps], rtol=0, atol=1e-6)
        assert tr.observed == int((steps < 50).sum())
        assert tr.object_type == types[tr.track_id]
    assert back.focal.track_id == str(rows["focal_track_id"][0])


def test_observed_only_read_has_no_future(svg_file, rows):
    back = S.read(svg_file, future=False)
    assert len(back.frame_timestamps) == 50
    last_observed = back.frame_timestamps[-1]
    want = _expected_tracks(rows)
    assert {t.track_id for t in back.tracks} == {k for k, (s, _, _) in want.items() if (s < 50).any()}
    for tr in back.tracks:
        assert tr.future == 0 and len(tr.timestamps) == tr.observed > 0
        assert (tr.timestamps <= last_observed + 1e-6).all()
    assert len(back.focal.timestamps) == 50


def test_svg_is_xml_and_loads(svg_file):
    from lxml import etree as lxml_etree
    root = lxml_etree.parse(str(svg_file)).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert root.get("data-dataset") == "argoverse2"
    d = svgkit.load(svg_file)
    assert S.is_scene(d)
    assert len(d.paths) > 100


# -- the map --------------------------------------------------------------------------------

def _distance(xy: np.ndarray, p: np.ndarray, closed: bool) -> float:
    """Brute force: point to polyline (or ring) distance; 0 inside a closed ring."""
    pts = np.concatenate([xy, xy[:1]]) if closed else xy
    if len(pts) == 1:
        return float(np.hypot(*(pts[0] - p)))
    a, b = pts[:-1], pts[1:]
    ab = b - a
    L = (ab * ab).sum(1)
    t = np.clip(((p - a) * ab).sum(1) / np.where(L > 0, L, 1), 0, 1)
    d = float(np.sqrt((((a + t[:, None] * ab) - p) ** 2).sum(1)).min())
    if closed:
        inside = False
        for (x1, y1), (x2, y2) in zip(pts[:-1], pts[1:]):
            if (y1 > p[1]) != (y2 > p[1]) and p[0] < x1 + (p[1] - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
        if inside:
            return 0.0
    return d


@pytest.mark.parametrize("radius", [15.0, 40.0, 150.0])
def test_map_within_radius_matches_brute_force(parquet, map_json, tmp_path, radius):
    sc = av2.convert(parquet, radius=radius)
    out = tmp_path / "s.svg"
    S.write(sc, out)
    back = S.read(out)
    origin = np.array(sc.origin)
    full = av2.read_map(map_json)
    want = {(m.kind, m.id): len(m.xy) for m in full if _distance(m.xy, origin, m.closed) <= radius}
    got = {(m.kind, m.id): len(m.xy) for m in back.map}
    assert got == want
    lanes_want = {k[1]: n for k, n in want.items() if k[0] == "centerline"}
    assert {m.id: len(m.xy) for m in back.lanes()} == lanes_want
    if radius < 100:
        assert len(want) < len(full)  # the radius really selects


def test_lane_attributes_round_trip(svg_file, map_json):
    raw = json.loads(map_json.read_text())["lane_segments"]
    back = S.read(svg_file)
    assert back.lanes()
    for m in back.lanes():
        ls = raw[m.id]
        assert m.is_intersection is ls["is_intersection"]
        assert m.predecessors == tuple(str(i) for i in ls["predecessors"])
        assert m.successors == tuple(str(i) for i in ls["successors"])
        assert m.left_neighbor == (None if ls["left_neighbor_id"] is None else str(ls["left_neighbor_id"]))
        assert m.right_neighbor == (None if ls["right_neighbor_id"] is None else str(ls["right_neighbor_id"]))
        assert m.turn_direction is None and m.has_traffic_control is None
        assert m.attrs == {"lane_type": ls["lane_type"], "left_mark": ls["left_lane_mark_type"],
                           "right_mark": ls["right_lane_mark_type"]}
    kinds = {m.kind for m in back.map}
    assert kinds == {"centerline", "boundary", "crosswalk", "drivable_area"}
    for m in back.map:
        if m.kind == "boundary":
            lane, side = m.id.rsplit("-", 1)
            assert m.attrs == {"mark_type": raw[lane][f"{side}_lane_mark_type"]}
        assert m.closed == (m.kind in ("crosswalk", "drivable_area"))


def test_forecasting_map_centerlines_and_crosswalks_verbatim(map_json):
    raw = json.loads(map_json.read_text())
    els = {(m.kind, m.id): m for m in av2.read_map(map_json)}
    for lid, ls in raw["lane_segments"].items():
        want = np.array([(p["x"], p["y"]) for p in ls["centerline"]])
        np.testing.assert_array_equal(els["centerline", lid].xy, want)
        np.testing.assert_array_equal(els["boundary", f"{lid}-left"].xy,
                                      [(p["x"], p["y"]) for p in ls["left_lane_boundary"]])
    for cid, pc in raw["pedestrian_crossings"].items():
        e1, e2 = pc["edge1"], pc["edge2"]
        want = [(q["x"], q["y"]) for q in (e1[0], e1[1], e2[1], e2[0])]
        np.testing.assert_array_equal(els["crosswalk", cid].xy, want)
        assert els["crosswalk", cid].closed


def _at_fraction(poly: np.ndarray, f: float) -> np.ndarray:
    """The point a fraction ``f`` of the way along ``poly`` by arc length (plain loop)."""
    seg = [float(np.linalg.norm(poly[i + 1] - poly[i])) for i in range(len(poly) - 1)]
    target, run = f * sum(seg), 0.0
    for i, s in enumerate(seg):
        if s > 0 and run + s >= target - 1e-12:
            return poly[i] + (poly[i + 1] - poly[i]) * min(1.0, max(0.0, (target - run) / s))
        run += s
    return poly[-1]


@pytest.mark.parametrize("path", full_data_params(SENSOR_MAPS, SHARED_DATA / "argoverse2", SENSOR_MAP_GLOB, DATA,
                                                  name=lambda p: p.parent.name[:8]))
def test_sensor_map_centerlines_are_boundary_midpoints(path):
    raw = json.loads(path.read_text())
    assert not any("centerline" in ls for ls in raw["lane_segments"].values())
    lanes = {m.id: m for m in av2.read_map(path) if m.kind == "centerline"}
    assert len(lanes) == len(raw["lane_segments"])
    for lid, ls in raw["lane_segments"].items():
        L = np.array([(p["x"], p["y"], p["z"]) for p in ls["left_lane_boundary"]])
        R = np.array([(p["x"], p["y"], p["z"]) for p in ls["right_lane_boundary"]])
        c = lanes[lid].xy
        assert c.shape == (10, 2)
        for k, f in enumerate(np.linspace(0, 1, 10)):
            left, right = _at_fraction(L, f)[:2], _at_fraction(R, f)[:2]
            np.testing.assert_allclose(c[k], (left + right) / 2, rtol=0, atol=1e-9)
            # between the boundaries: no farther from either than half its rung
            half = np.linalg.norm(left - right) / 2 + 1e-9
            assert _distance(L[:, :2], c[k], False) <= half
            assert _distance(R[:, :2], c[k], False) <= half


def test_lane_centerline_pivot_and_repeated_points():
    left = np.array([[0.0, 1.0]])
    right = np.array([[0.0, -1.0], [5.0, -1.0], [10.0, -1.0]])
    np.testing.assert_array_equal(av2.lane_centerline(left, right), [[0, 0], [2.5, 0], [5, 0]])
    left = np.array([[0.0, 1.0], [0.0, 1.0], [10.0, 1.0], [10.0, 1.0]])
    right = np.array([[0.0, -1.0], [10.0, -1.0]])
    c = av2.lane_centerline(left, right)
    assert np.isfinite(c).all() and c.shape == (10, 2)
    np.testing.assert_allclose(c, np.stack([np.linspace(0, 10, 10), np.zeros(10)], 1), atol=1e-12)


def test_cached_map_elements_are_not_shared(parquet):
    a, b = av2.convert(parquet), av2.convert(parquet)
    a.map[0].xy[0] = (1e9, 1e9)
    a.map[0].attrs["x"] = "y"
    assert b.map[0].xy[0, 0] != 1e9 and "x" not in b.map[0].attrs


# -- finding scenarios ----------------------------------------------------------------------

def test_find_scenarios(parquet, map_json, tmp_path):
    assert av2.find_scenarios(DATA) == [(parquet, map_json)]
    lone = tmp_path / "lone" / "scenario_lone.parquet"
    lone.parent.mkdir()
    lone.write_bytes(parquet.read_bytes())
    assert av2.find_scenarios(tmp_path) == [(lone, None)]
    with pytest.raises(InputError, match="scenario_lone.parquet: no map beside it"):
        av2.convert(lone)
    with pytest.raises(InputError, match="no such file"):
        av2.find_scenarios(tmp_path / "absent")


# -- bad inputs -----------------------------------------------------------------------------

def _bad(path: Path, match: str) -> InputError:
    with pytest.raises(InputError) as e:
        av2.convert(path)
    assert path.name in str(e.value)
    assert match in str(e.value), str(e.value)
    return e.value


def _with_map(tmp_path: Path, map_json: Path, name: str = "scenario_bad.parquet") -> Path:
    (tmp_path / map_json.name).write_bytes(map_json.read_bytes())
    return tmp_path / name


def test_empty_file(tmp_path, map_json):
    p = _with_map(tmp_path, map_json)
    p.write_bytes(b"")
    _bad(p, "corrupt or not a parquet file")


def test_random_bytes(tmp_path, map_json):
    p = _with_map(tmp_path, map_json)
    p.write_bytes(np.random.default_rng(0).bytes(5000))
    _bad(p, "corrupt or not a parquet file")


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.99])
def test_truncated_file(tmp_path, map_json, parquet, keep):
    p = _with_map(tmp_path, map_json)
    data = parquet.read_bytes()
    p.write_bytes(data[: int(len(data) * keep)])
    _bad(p, "corrupt or not a parquet file")


def test_missing_columns(tmp_path, map_json, table):
    p = _with_map(tmp_path, map_json)
    pq.write_table(table.drop_columns(["position_x", "heading"]), p)
    _bad(p, "missing columns position_x, heading")


def test_focal_track_missing(tmp_path, map_json, table, rows):
    import pyarrow.compute as pc

    focal = str(rows["focal_track_id"][0])
    p = _with_map(tmp_path, map_json)
    pq.write_table(table.filter(pc.not_equal(table["track_id"], focal)), p)
    _bad(p, f"focal track {focal} is not in the file")


def test_focal_track_partly_observed(tmp_path, map_json, table, rows):
    import pyarrow.compute as pc

    focal = str(rows["focal_track_id"][0])
    p = _with_map(tmp_path, map_json)
    drop = pc.and_(pc.equal(table["track_id"], focal), pc.less(table["timestep"], 38))
    pq.write_table(table.filter(pc.invert(drop)), p)
    _bad(p, f"focal track {focal} has 12 of 50 observed frames")


def test_nan_position(tmp_path, map_json, table):
    x = table.column("position_x").to_numpy().copy()
    x[7] = np.nan
    p = _with_map(tmp_path, map_json)
    pq.write_table(table.set_column(table.schema.get_field_index("position_x"), "position_x", pa.array(x)), p)
    _bad(p, "1 rows with NaN or infinite positions")


def test_duplicate_rows(tmp_path, map_json, table):
    p = _with_map(tmp_path, map_json)
    pq.write_table(pa.concat_tables([table, table.slice(3, 1)]), p)
    _bad(p, "more than one row for timestep")


def test_bad_maps(tmp_path, parquet, map_json):
    p = tmp_path / parquet.name
    p.write_bytes(parquet.read_bytes())
    m = tmp_path / map_json.name
    raw = json.loads(map_json.read_text())
    cases = [
        (b"{not json", "not valid JSON"),
        (b"[]", "the JSON root is not an object"),
        (json.dumps({"drivable_areas": {}}).encode(), "missing key 'lane_segments'"),
    ]
    lid = next(iter(raw["lane_segments"]))
    broken = json.loads(json.dumps(raw))
    del broken["lane_segments"][lid]["right_lane_boundary"]
    cases.append((json.dumps(broken).encode(), f"lane_segments['{lid}']: missing key 'right_lane_boundary'"))
    broken = json.loads(json.dumps(raw))
    broken["lane_segments"][lid]["left_lane_boundary"][0]["x"] = "east"
    cases.append((json.dumps(broken).encode(), f"lane_segments['{lid}']"))
    for data, match in cases:
        m.write_bytes(data)
        av2._CACHE.clear()
        with pytest.raises(InputError) as e:
            av2.convert(p)
        assert m.name in str(e.value) and match in str(e.value), str(e.value)
    with pytest.raises(InputError, match="cannot read"):
        av2.convert(p, tmp_path / "log_map_archive_absent.json")


def test_bad_radius(parquet):
    for r in (0, -1, math.nan, math.inf):
        with pytest.raises(ValueError):
            av2.convert(parquet, radius=r)
