"""From SUMO's outputs to scenes: reading the floating-car data, lane changes and statistics,
smoothing the tracks, the candidate focal windows and their categories, drawing scenes with
quotas, and each scene's Argoverse 1 CSV."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .process import SimulationError

HZ = 10                     # frames per second (SUMO --step-length 0.1)
FRAMES, OBSERVED = 50, 20   # 5 s scenes: 2 s observed, 3 s future
EPOCH = 315_970_000.0       # TIMESTAMP = EPOCH + RUN_OFFSET * run + simulation time (like AV1's)
RUN_OFFSET = 100_000.0
RADIUS = 100.0              # OTHERS within this distance (m) of the agent
AV_MAX_DISTANCE = 50.0      # the AV is at most this far from the agent at the last observed frame
STRIDE = 5                  # candidate window starts every 0.5 s
TURN_DEGREES = 30.0         # heading change over the future that counts as a turn
SPEED_CHANGE = 3.0          # |speed change| (m/s) over the future that counts as one
MIN_PATH = 10.0             # the agent moves at least this far (m) over the 5 s
MAX_STEP = 5.0              # a larger jump in 0.1 s (a teleport) splits a track
SMOOTHING = 3.0             # Gaussian sigma (frames) over positions: rounds polyline corners and
                            # SUMO's constant-rate lateral moves, as a tracker's output would be
QUOTAS = (("turn", 0.40), ("lane_change", 0.25), ("speed_change", 0.20), ("other", 0.15))


def read_fcd(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        header = fh.readline().strip().split(";")
    want = {"timestep_time": "t", "vehicle_id": "vid", "vehicle_x": "x", "vehicle_y": "y",
            "vehicle_angle": "angle", "vehicle_speed": "speed"}
    missing = [c for c in want if c not in header]
    if missing:
        raise SimulationError(f"{path}: FCD output without columns {', '.join(missing)}")
    cols = [header.index(c) for c in want]
    try:
        data = np.loadtxt(path, delimiter=";", skiprows=1, usecols=cols, dtype=np.float64, ndmin=2)
    except ValueError:  # a step without vehicles writes a row of empty fields: read them as NaN
        data = np.genfromtxt(path, delimiter=";", skip_header=1, usecols=cols, dtype=np.float64)
        data = np.atleast_2d(data)
    data = data[np.isfinite(data).all(axis=1)] if data.size else np.zeros((0, len(cols)))
    out = {name: data[:, i] for i, name in enumerate(want.values())}
    out["frame"] = np.rint(out.pop("t") * HZ).astype(np.int64)
    out["vid"] = out["vid"].astype(np.int64)
    return out


def read_lane_changes(path: Path) -> dict[int, np.ndarray]:
    import csv

    by_vehicle: dict[int, list[int]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh, delimiter=";"):
            try:
                vid, t = int(row["change_id"]), float(row["change_time"])
            except (KeyError, TypeError, ValueError):
                continue
            by_vehicle.setdefault(vid, []).append(round(t * HZ))
    return {k: np.array(sorted(v), dtype=np.int64) for k, v in by_vehicle.items()}


def read_statistics(path: Path) -> dict:
    """The deterministic parts of SUMO's statistic output (no wall-clock performance data)."""
    from lxml import etree

    root = etree.parse(str(path)).getroot()
    keep = {"vehicles": ("loaded", "inserted", "running", "waiting"),
            "teleports": ("total", "jam", "yield", "wrongLane"),
            "safety": ("collisions", "emergencyStops", "emergencyBraking"),
            "vehicleTripStatistics": ("count", "routeLength", "speed", "duration", "waitingTime", "timeLoss")}
    out: dict[str, dict[str, float]] = {}
    for tag, attrs in keep.items():
        el = root.find(tag)
        if el is not None:
            out[tag] = {a: float(el.get(a)) for a in attrs if el.get(a) is not None}
    return out


def _smooth(v: np.ndarray, first: np.ndarray, last: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of ``v`` within each continuous track (rows ``first[i]..last[i]``),
    with point reflection at the track ends so that motion at constant velocity is unchanged."""
    if sigma <= 0 or not len(v):
        return v
    half = int(math.ceil(3 * sigma))
    w = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    w /= w.sum()
    i = np.arange(len(v))
    out = np.zeros_like(v)
    for k, wk in zip(range(-half, half + 1), w):
        j = i + k
        lo, hi = j < first, j > last
        jr = np.where(lo, 2 * first - j, np.where(hi, 2 * last - j, j))
        jr = np.clip(jr, first, last)      # tracks shorter than the kernel
        anchor = np.where(lo, first, last)
        val = np.where(lo | hi, 2 * v[anchor] - v[jr], v[jr])
        out += wk * val
    return out


@dataclass
class Tracks:
    """FCD rows sorted by vehicle then frame (positions smoothed), and an index by frame.

    A *segment* is a stretch of one vehicle's rows without a missing frame or a jump (teleport).
    """

    vid: np.ndarray
    frame: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    seg_first: np.ndarray     # per row: the first row of its segment
    seg_last: np.ndarray      # per row: the last row of its segment
    by_frame: np.ndarray      # row indices sorted by frame, then vehicle
    frame_start: np.ndarray   # by_frame[frame_start[f - f_min]:frame_start[f - f_min + 1]] are frame f
    f_min: int

    @classmethod
    def of(cls, fcd: dict[str, np.ndarray], sigma: float = SMOOTHING) -> Tracks:
        order = np.lexsort((fcd["frame"], fcd["vid"]))
        c = {k: v[order] for k, v in fcd.items()}
        n = len(c["vid"])
        step = np.hypot(np.diff(c["x"]), np.diff(c["y"]))
        cont = (c["vid"][1:] == c["vid"][:-1]) & (np.diff(c["frame"]) == 1) & (step < MAX_STEP)
        breaks = np.flatnonzero(~cont)
        seg = np.concatenate([[0], np.cumsum(~cont)]) if n else np.zeros(0, np.int64)
        firsts = np.concatenate([[0], breaks + 1]) if n else np.zeros(0, np.int64)
        lasts = np.concatenate([breaks, [n - 1]]) if n else np.zeros(0, np.int64)
        seg_first, seg_last = firsts[seg], lasts[seg]
        x = _smooth(c["x"], seg_first, seg_last, sigma)
        y = _smooth(c["y"], seg_first, seg_last, sigma)
        by_frame = np.lexsort((c["vid"], c["frame"]))
        f = c["frame"][by_frame]
        f_min = int(f[0]) if n else 0
        f_max = int(f[-1]) if n else -1
        starts = np.searchsorted(f, np.arange(f_min, f_max + 2))
        return cls(c["vid"], c["frame"], x, y, c["angle"], c["speed"], seg_first, seg_last,
                   by_frame, starts, f_min)

    def rows_between(self, f0: int, f1: int) -> np.ndarray:
        """Row indices of frames f0 .. f1 - 1, by frame."""
        a = np.clip(f0 - self.f_min, 0, len(self.frame_start) - 1)
        b = np.clip(f1 - self.f_min, 0, len(self.frame_start) - 1)
        return self.by_frame[self.frame_start[a]:self.frame_start[b]]


def candidates(tr: Tracks, lane_changes: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
    """Every 5 s window (start every 0.5 s) inside one segment of a vehicle's track, with features."""
    n = len(tr.vid)
    offset = np.arange(n) - tr.seg_first
    start = np.flatnonzero((offset % STRIDE == 0) & (tr.seg_last - np.arange(n) >= FRAMES - 1))
    if not len(start):
        return {"start": start}
    i18, i19, i49 = start + OBSERVED - 2, start + OBSERVED - 1, start + FRAMES - 1
    path = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(tr.x), np.diff(tr.y)))])
    travelled = path[i49] - path[start]
    dtheta = (tr.angle[i49] - tr.angle[i19] + 180.0) % 360.0 - 180.0   # SUMO: degrees, clockwise
    dv = tr.speed[i49] - tr.speed[i19]
    vx, vy = tr.x[i19] - tr.x[i18], tr.y[i19] - tr.y[i18]
    horizon = FRAMES - OBSERVED
    cv_fde = np.hypot(tr.x[i19] + horizon * vx - tr.x[i49], tr.y[i19] + horizon * vy - tr.y[i49])
    # a lane change in the future: SUMO logged one for this vehicle in frames (f19, f49]
    big = np.int64(1) << 32
    events = np.sort(np.concatenate([np.int64(v) * big + f for v, f in lane_changes.items()]
                                    or [np.zeros(0, np.int64)]))
    key = tr.vid[start] * big
    lc = np.searchsorted(events, key + tr.frame[i49], side="right") > \
        np.searchsorted(events, key + tr.frame[i19], side="right")
    turn = np.abs(dtheta) >= TURN_DEGREES
    speed = np.abs(dv) >= SPEED_CHANGE
    category = np.where(turn, 0, np.where(lc, 1, np.where(speed, 2, 3)))
    keep = travelled >= MIN_PATH
    return {"start": start[keep], "category": category[keep], "dtheta": dtheta[keep], "dv": dv[keep],
            "cv_fde": cv_fde[keep], "lane_change": lc[keep], "travelled": travelled[keep]}


def scene_rows(tr: Tracks, i0: int) -> tuple[int, np.ndarray, np.ndarray] | None:
    """(AV vehicle, row indices, roles) of the scene whose agent window starts at row ``i0``;
    None when no vehicle qualifies as the AV."""
    agent = int(tr.vid[i0])
    f0 = int(tr.frame[i0])
    rows = tr.rows_between(f0, f0 + FRAMES)
    rel = tr.frame[rows] - f0
    d = np.hypot(tr.x[rows] - tr.x[i0 + rel], tr.y[rows] - tr.y[i0 + rel])
    vids = tr.vid[rows]
    u, counts = np.unique(vids, return_counts=True)
    full = set(u[counts == FRAMES].tolist()) - {agent}
    at_obs = (rel == OBSERVED - 1) & np.isin(vids, list(full)) & (d <= AV_MAX_DISTANCE)
    if not at_obs.any():
        return None
    cand = np.flatnonzero(at_obs)
    best = cand[np.lexsort((vids[cand], d[cand]))[0]]   # nearest; ties by vehicle id
    av = int(vids[best])
    role = np.where(vids == agent, 0, np.where(vids == av, 1, 2))
    keep = (role < 2) | (d <= RADIUS)
    rows, role = rows[keep], role[keep]
    order = np.lexsort((tr.vid[rows], role, tr.frame[rows]))
    return av, rows[order], role[order]


_ROLE_NAMES = ("AGENT", "AV", "OTHERS")


def scene_csv(tr: Tracks, rows: np.ndarray, roles: np.ndarray, city: str, run: int) -> str:
    base = EPOCH + RUN_OFFSET * run
    ts = {int(f): f"{base + f / HZ:.1f}" for f in np.unique(tr.frame[rows])}
    tid = {int(v): f"00000000-0000-0000-0000-{int(v):012d}" for v in np.unique(tr.vid[rows])}
    lines = ["TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME"]
    for f, v, r, x, y in zip(tr.frame[rows].tolist(), tr.vid[rows].tolist(), roles.tolist(),
                             tr.x[rows].tolist(), tr.y[rows].tolist()):
        lines.append(f"{ts[f]},{tid[v]},{_ROLE_NAMES[r]},{x:.6f},{y:.6f},{city}")
    return "\n".join(lines) + "\n"


def select(tr: Tracks, cand: dict[str, np.ndarray], count: int, rng: np.random.Generator) -> list[dict]:
    """Draw ``count`` scenes: category quotas, random order within a category, one vehicle's
    windows never overlapping, an AV required. Returns scene records in a random order."""
    chosen: list[dict] = []
    used: dict[int, list[int]] = {}
    tried: set[int] = set()
    n_cat = len(QUOTAS)
    order = [rng.permutation(np.flatnonzero(cand["category"] == c)) for c in range(n_cat)] \
        if len(cand["start"]) else [np.zeros(0, np.int64)] * n_cat
    targets = [int(round(count * share)) for _, share in QUOTAS]
    targets[-1] = count - sum(targets[:-1])

    def take(j: int) -> bool:
        i0 = int(cand["start"][j])
        v, f0 = int(tr.vid[i0]), int(tr.frame[i0])
        if any(abs(f0 - g) < FRAMES for g in used.get(v, ())):
            return False
        got = scene_rows(tr, i0)
        if got is None:
            return False
        av, rows, roles = got
        used.setdefault(v, []).append(f0)
        chosen.append({"j": j, "i0": i0, "agent": v, "av": av, "f0": f0, "rows": rows, "roles": roles})
        return True

    carry = 0
    for c in range(n_cat):        # a category short of candidates passes its quota on
        want, got = targets[c] + carry, 0
        for j in order[c]:
            if got >= want:
                break
            tried.add(int(j))
            got += take(int(j))
        carry = want - got
    if carry:                     # still short: anything left, in a random order
        for j in rng.permutation(len(cand["start"])):
            if carry <= 0:
                break
            if int(j) not in tried:
                carry -= take(int(j))
    perm = rng.permutation(len(chosen))
    return [chosen[i] for i in perm]


SELECTION = (
    f"Candidate focal windows: every vehicle, {FRAMES} frames ({FRAMES // HZ} s at {HZ} Hz) starting every "
    f"{STRIDE / HZ} s inside its continuous track (a gap or a jump over {MAX_STEP} m in 0.1 s splits it), "
    f"travelling at least {MIN_PATH} m. Each is put in the first category it fits: 'turn' (|heading change| "
    f">= {TURN_DEGREES} deg between the last observed and the last future frame), 'lane_change' (SUMO "
    f"records a lane change in the {(FRAMES - OBSERVED) / HZ} s future), 'speed_change' (|speed change| >= "
    f"{SPEED_CHANGE} m/s over the future), 'other'. Per run, scenes are drawn in a seeded random order with "
    f"quotas " + ", ".join(f"{n} {int(s * 100)} %" for n, s in QUOTAS) + " (a category short of candidates "
    f"passes its quota on); a vehicle is never the agent of two overlapping windows; a window needs an AV: "
    f"the vehicle present in all {FRAMES} frames nearest to the agent at the last observed frame, within "
    f"{AV_MAX_DISTANCE} m. OTHERS: every other vehicle at the frames where it is within {RADIUS} m of the "
    f"agent. cv_fde: constant-velocity extrapolation from the last two observed positions, error at 3 s.")
