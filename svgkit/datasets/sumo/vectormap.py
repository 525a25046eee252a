"""The Argoverse 1 vector-map XML of a SUMO network (``pruned_argoverse_<CITY>_<ID>_vector_map.xml``)."""

from __future__ import annotations

from pathlib import Path

from ...xmlwrite import Raw, element, start_tag
from .network import intersections
from .process import Sumo, sumolib_of

_TURN = {"l": "LEFT", "L": "LEFT", "r": "RIGHT", "R": "RIGHT"}


def _coordinate(v: float) -> Raw:
    """Metres as Python's round-trip repr, point kept (``180.0``): the spelling the map files
    have always had (a change would change every simulated dataset's bytes)."""
    return Raw(repr(float(v)))


def _tag(k: str, v) -> str:
    """An OSM-style ``<tag k=... v=.../>``; values as Python prints them (``True``, ``None``, ids)."""
    return element("tag", {"k": k, "v": str(v)})


def vector_map(net_path: Path, sumo: Sumo) -> tuple[str, dict[str, int], dict]:
    """The Argoverse 1 vector-map XML for a SUMO network, the SUMO lane -> lane_id table, counts.

    One ``way`` per lane of a normal edge and per internal (junction) lane, its centerline the
    lane's SUMO shape. ``turn_direction`` comes from the connection an internal lane belongs to
    (SUMO ``dir`` l/L -> LEFT, r/R -> RIGHT, else NONE), ``is_intersection`` marks the internal
    lanes of junctions where three or more edges meet, ``has_traffic_control`` the lanes whose
    connections a traffic light controls (the approach lane and the junction lanes), neighbours
    are the lanes of the same edge (index + 1 is the left one), predecessors and successors
    follow the connections (through the junction lanes).
    """
    sumolib = sumolib_of(sumo)
    net = sumolib.net.readNet(str(net_path), withInternal=True)
    lanes = [lane for edge in net.getEdges(withInternal=True) for lane in edge.getLanes()]
    lanes.sort(key=lambda lane: (lane.getEdge().getFunction() == "internal", lane.getID()))
    ids = {lane.getID(): 1_000_000 + i for i, lane in enumerate(lanes)}
    crossing = {n.getID() for n in intersections(net)}

    turn: dict[str, str] = {}
    controlled: set[str] = set()
    succ: dict[str, list[int]] = {k: [] for k in ids}
    pred: dict[str, list[int]] = {k: [] for k in ids}
    for lane in lanes:
        lid = lane.getID()
        for c in lane.getOutgoing():
            nxt = c.getViaLaneID() or c.getToLane().getID()
            if nxt not in ids:
                continue
            if ids[nxt] not in succ[lid]:
                succ[lid].append(ids[nxt])
            if ids[lid] not in pred[nxt]:
                pred[nxt].append(ids[lid])
            if lid.startswith(":"):
                continue
            # Follow the connection through its junction lanes: they share its direction and light.
            if c.getTLSID():
                controlled.add(lid)
            via, seen = c.getViaLaneID(), set()
            while via and via in ids and via not in seen:
                seen.add(via)
                turn[via] = _TURN.get(c.getDirection(), "NONE")
                if c.getTLSID():
                    controlled.add(via)
                outs = net.getLane(via).getOutgoing()
                via = outs[0].getViaLaneID() if outs else ""

    def junction_of(lane_id: str) -> str:
        return lane_id[1:].rsplit("_", 2)[0]

    lines = ['<?xml version="1.0" ?>', "<ArgoverseVectorMap>"]
    node = 0
    ways: list[str] = []
    counts = {"lanes": 0, "junction_lanes": 0, "intersection_lanes": 0, "traffic_controlled_lanes": 0,
              "left_turn_lanes": 0, "right_turn_lanes": 0}
    for lane in lanes:
        lid = lane.getID()
        internal = lid.startswith(":")
        refs = []
        for x, y in lane.getShape():
            lines.append("  " + element("node", {"id": node, "x": _coordinate(x), "y": _coordinate(y)}))
            refs.append(node)
            node += 1
        edge_lanes = lane.getEdge().getLanes()
        i = lane.getIndex()
        left = ids[edge_lanes[i + 1].getID()] if i + 1 < len(edge_lanes) else None
        right = ids[edge_lanes[i - 1].getID()] if i > 0 else None
        is_int = internal and junction_of(lid) in crossing
        td = turn.get(lid, "NONE")
        tags = [("has_traffic_control", lid in controlled), ("turn_direction", td), ("is_intersection", is_int),
                ("l_neighbor_id", left), ("r_neighbor_id", right)]
        ways.append("  " + start_tag("way", {"lane_id": ids[lid]}))
        ways += [f"    {_tag(k, v)}" for k, v in tags]
        ways += ["    " + element("nd", {"ref": r}) for r in refs]
        ways += [f"    {_tag('predecessor', p)}" for p in pred[lid]]
        ways += [f"    {_tag('successor', s)}" for s in succ[lid]]
        ways.append("  </way>")
        counts["junction_lanes" if internal else "lanes"] += 1
        counts["intersection_lanes"] += is_int
        counts["traffic_controlled_lanes"] += lid in controlled
        counts["left_turn_lanes"] += td == "LEFT"
        counts["right_turn_lanes"] += td == "RIGHT"
    counts["intersections"] = len(crossing)
    counts["traffic_lights"] = len(net.getTrafficLights())
    lines.extend(ways)
    lines.append("</ArgoverseVectorMap>\n")
    return "\n".join(lines), ids, counts
