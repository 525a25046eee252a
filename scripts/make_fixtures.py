"""Regenerate the real-data test fixtures in tests/fixtures/ from ../shared/data.

    .venv/bin/python scripts/make_fixtures.py [--shared ../shared/data] [--out tests/fixtures]

The tests must run on a bare clone, so the few real files they read ship with the
repository, small:

- ``argoverse1/``: the 5 ``forecasting_sample`` CSVs plus 4 of the ``extra_sequences``
  (``EXTRA``: the two with the longest, most irregular sampling, 14 and 16, and two small PIT
  ones), copied byte for byte, and both derived centerline maps **cropped** to the lanes that
  pass within ``CROP_M`` metres of some sequence's focal origin (the AGENT's position at the
  20th frame). Scenes keep map elements within 150 m of that origin, and a lane is kept or
  dropped whole, so every scene converts exactly as with the full city map. The lanes keep
  their order, ids and coordinates (floats written back with Python's exact repr).
- ``argoverse2/``: the forecasting scenario with its map, copied, and the two smallest sensor
  log maps (one MIA, one PIT) of the four, copied.

Each folder gets a ``LICENSE`` (CC BY-NC-SA 4.0; for Argoverse 1 also the Terms of Use) and a
``MANIFEST.md`` naming the source, what was taken, and a SHA-256 per file. Only the standard
library is used. The output is deterministic: run it twice, get the same bytes.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXTRA = ("14", "16", "36", "65")
CROP_M = 160.0  # the default scene radius, 150 m, plus the 10 m of the parked-AGENT lane lookup
OBSERVED = 20
AV2_SCENARIO = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
AV2_SENSOR_MAPS = ("3b3570b4-7b0b-3268-a571-b0889dbf40b6", "adcf7d18-0510-35b0-a2fa-b4cea13a6d76")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def focal_origin(path: Path) -> tuple[str, tuple[float, float]]:
    """(city, AGENT position at the last observed frame) of one AV1 sequence CSV."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    frames = sorted({float(r["TIMESTAMP"]) for r in rows})
    t = frames[OBSERVED - 1]
    (agent,) = [r for r in rows if r["OBJECT_TYPE"] == "AGENT" and float(r["TIMESTAMP"]) == t]
    return agent["CITY_NAME"], (float(agent["X"]), float(agent["Y"]))


def polyline_distance(xy: list[list[float]], p: tuple[float, float]) -> float:
    """Shortest distance from ``p`` to the polyline ``xy`` (segments, or the one point)."""
    if len(xy) == 1:
        return math.hypot(xy[0][0] - p[0], xy[0][1] - p[1])
    best = math.inf
    for (ax, ay), (bx, by) in zip(xy[:-1], xy[1:]):
        dx, dy = bx - ax, by - ay
        den = dx * dx + dy * dy
        t = 0.0 if den == 0 else min(1.0, max(0.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / den))
        best = min(best, math.hypot(ax + t * dx - p[0], ay + t * dy - p[1]))
    return best


def crop_centerlines(src: Path, dst: Path, origins: list[tuple[float, float]]) -> tuple[int, int]:
    j = json.loads(src.read_text())
    lanes = {k: v for k, v in j["lanes"].items()
             if any(polyline_distance(v, o) <= CROP_M for o in origins)}
    total = len(j["lanes"])
    j["lanes"] = lanes
    j["num_lanes"] = len(lanes)
    j["note"] = (f"{j.get('note', '')} -- TEST FIXTURE: cropped by scripts/make_fixtures.py to the "
                 f"{len(lanes)} of {total} lanes within {CROP_M:g} m of the fixture sequences' focal origins")
    dst.write_text(json.dumps(j, separators=(",", ":")))
    return len(lanes), total


def argoverse1(shared: Path, out: Path) -> list[str]:
    src = shared / "argoverse1"
    dst = out / "argoverse1"
    if dst.exists():
        shutil.rmtree(dst)
    seqs = [p for p in sorted((src / "forecasting_sample" / "data").glob("*.csv"))]
    seqs += [src / "extra_sequences" / f"{n}.csv" for n in EXTRA]
    origins: dict[str, list[tuple[float, float]]] = {}
    for p in seqs:
        q = dst / p.relative_to(src)
        q.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(p, q)
        city, o = focal_origin(p)
        origins.setdefault(city, []).append(o)
    shutil.copyfile(src / "forecasting_sample" / "Argoverse-Terms_of_Use.txt", dst / "Argoverse-Terms_of_Use.txt")
    lines = []
    for m in sorted((src / "derived_city_centerlines").glob("*_lane_centerlines.json")):
        city = m.name.split("_")[0]
        q = dst / "derived_city_centerlines" / m.name
        q.parent.mkdir(parents=True, exist_ok=True)
        kept, total = crop_centerlines(m, q, origins.get(city, []))
        lines.append(f"  `{m.name}` keeps {kept} of {total} lanes")
    return lines


def argoverse2(shared: Path, out: Path) -> None:
    src = shared / "argoverse2"
    dst = out / "argoverse2"
    if dst.exists():
        shutil.rmtree(dst)
    files = sorted((src / "forecasting_scenarios" / AV2_SCENARIO).iterdir())
    for log in AV2_SENSOR_MAPS:
        files += sorted((src / "sensor_log_maps" / log).glob("log_map_archive_*.json"))
    for p in files:
        q = dst / p.relative_to(src)
        q.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(p, q)


TERMS = """Argoverse data is licensed under **CC BY-NC-SA 4.0**
(https://creativecommons.org/licenses/by-nc-sa/4.0/): non-commercial use only, share-alike,
attribution "© 2018-2019 Argo AI, LLC". These fixtures are derived from it (copied, or cropped
for the Argoverse 1 maps) and keep that licence; it does not change the licence of the code in
this repository (MIT)."""


def manifest(folder: Path, title: str, body: str) -> None:
    sums = "\n".join(f"| `{p.relative_to(folder)}` | {p.stat().st_size:,} | `{sha256(p)}` |"
                     for p in sorted(folder.rglob("*")) if p.is_file() and p.name not in ("MANIFEST.md", "LICENSE"))
    (folder / "LICENSE").write_text(f"{title}: licence\n\n{TERMS}\n")
    (folder / "MANIFEST.md").write_text(
        f"# {title}\n\n{body}\n\n## Licence\n\n{TERMS}\n\n"
        f"## Files\n\nWritten by `scripts/make_fixtures.py` from `../shared/data`; do not edit by hand.\n\n"
        f"| file | bytes | SHA-256 |\n|---|---|---|\n{sums}\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=REPO.parent / "shared" / "data")
    ap.add_argument("--out", type=Path, default=REPO / "tests" / "fixtures")
    a = ap.parse_args()
    crops = argoverse1(a.shared, a.out)
    argoverse2(a.shared, a.out)
    manifest(a.out / "argoverse1", "Argoverse 1.1 motion-forecasting test fixtures",
             "Real Argoverse 1.1 data, a subset of `../shared/data/argoverse1` (see its MANIFEST.md for the\n"
             "upstream source: github.com/ChenChenGith/argoverse-api-ccuse). The Terms of Use that shipped\n"
             "with the official forecasting sample are beside this file.\n\n"
             f"- `forecasting_sample/data/`: the 5 sequences of the official forecasting sample, unchanged;\n"
             f"- `extra_sequences/`: {', '.join(n + '.csv' for n in EXTRA)}, unchanged (14 and 16 have the longest,\n"
             f"  most irregular sampling: 8.68 s and 9.06 s spans, gaps up to 0.31 s);\n"
             f"- `derived_city_centerlines/`: both maps cropped to the lanes passing within {CROP_M:g} m of a\n"
             "  fixture sequence's focal origin (its AGENT at frame 20; scenes keep 150 m, so they convert as\n"
             "  with the full map), lane order, ids and coordinates unchanged:\n" + ";\n".join(crops) + ".")
    manifest(a.out / "argoverse2", "Argoverse 2 test fixtures",
             "Real Argoverse 2 data, copied unchanged from `../shared/data/argoverse2` (upstream:\n"
             "github.com/argoverse/av2-api test data; see that folder's MANIFEST.md): the one forecasting\n"
             f"scenario `{AV2_SCENARIO}` with its map, and 2 of the 4 sensor log maps\n"
             "(the smallest MIA and the smallest PIT one).")
    total = sum(p.stat().st_size for d in ("argoverse1", "argoverse2") for p in (a.out / d).rglob("*") if p.is_file())
    print(f"wrote {a.out}/argoverse1 and argoverse2: {total:,} bytes")


if __name__ == "__main__":
    main()
