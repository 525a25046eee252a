"""The road networks (netgenerate) and the vehicle types of a simulated dataset."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .process import Sumo, run_tool, seeds, sumolib_of

# Vehicle types: a passenger-car mix with a little spread in speed, acceleration and lane-change
# eagerness. SUMO draws each vehicle's type and speed factor from its seeded generator.
VTYPES = """<additional>
    <vTypeDistribution id="mix">
        <vType id="car" probability="0.60" accel="2.6" decel="4.5" sigma="0.5" length="4.6" minGap="2.5" speedFactor="normc(1.0,0.1,0.6,1.4)" lcSpeedGain="1.0"/>
        <vType id="sporty" probability="0.20" accel="3.4" decel="5.0" sigma="0.4" length="4.3" minGap="2.0" speedFactor="normc(1.12,0.08,0.6,1.4)" lcSpeedGain="2.0" lcAssertive="1.5"/>
        <vType id="calm" probability="0.15" accel="1.8" decel="4.0" sigma="0.6" length="5.0" minGap="3.0" speedFactor="normc(0.9,0.08,0.6,1.4)" lcSpeedGain="0.6"/>
        <vType id="van" probability="0.05" accel="1.6" decel="4.0" sigma="0.5" length="7.0" minGap="3.0" maxSpeed="25" speedFactor="normc(0.92,0.06,0.6,1.4)"/>
    </vTypeDistribution>
</additional>
"""


@dataclass(frozen=True)
class Network:
    """One kind of network: how netgenerate builds it and how much traffic it gets."""

    name: str
    city: str                       # default CITY_NAME (the random network adds the seed)
    map_id: int
    netgenerate: tuple[str, ...]
    seeded: bool                    # the geometry depends on the seed (only the random network)
    period: float                   # mean seconds between departures (randomTrips -p)
    initial: int                    # vehicles placed on the network at t = 0
    fringe_factor: float


NETGENERATE_COMMON = ("-L", "2", "--turn-lanes", "1", "--turn-lanes.length", "40", "--no-turnarounds",
           "--junctions.internal-link-detail", "20", "--default.junctions.radius", "8",
           "--junctions.limit-turn-speed", "3.5",
           "--default.speed", "13.89", "--tls.default-type", "actuated")

NETWORKS: dict[str, Network] = {
    "grid": Network("grid", "SUMOGRID", 10001,
                    ("--grid", "--grid.number", "5", "--grid.length", "180", "--grid.attach-length", "100"),
                    seeded=False, period=0.7, initial=150, fringe_factor=5.0),
    "spider": Network("spider", "SUMOSPIDER", 10002,
                      ("--spider", "--spider.arm-number", "6", "--spider.circle-number", "4",
                       "--spider.space-radius", "130", "--spider.omit-center"),
                      seeded=False, period=0.6, initial=150, fringe_factor=5.0),
    "random": Network("random", "SUMORAND", 10003,
                      ("--rand", "--rand.iterations", "40", "--rand.min-distance", "120",
                       "--rand.max-distance", "220", "--rand.min-angle", "45", "--rand.connectivity", "0.95",
                       "--rand.neighbor-dist5", "0", "--rand.neighbor-dist6", "0"),
                      seeded=True, period=0.8, initial=150, fringe_factor=3.0),
}



def _strip_header(xml: str) -> str:
    """Drop SUMO's leading comment (generation date, temporary paths) so files are reproducible."""
    return re.sub(r"^(<\?xml[^>]*\?>\s*)<!--.*?-->\s*", r"\1", xml, count=1, flags=re.S)


def intersections(net) -> list:
    """Junctions where three or more edges come in or go out (not turn-lane splits or dead ends)."""
    return [n for n in net.getNodes()
            if n.getType() != "internal" and max(len(n.getIncoming()), len(n.getOutgoing())) >= 3]


def build_network(spec: Network, seed: int, folder: Path, sumo: Sumo) -> Path:
    """Run netgenerate twice (the second time with traffic lights at a seeded half of the
    intersections) into ``folder``; returns the ``.net.xml`` (header comment removed)."""
    sumolib = sumolib_of(sumo)
    net_seed = seed if spec.seeded else 0
    base = [sumo.bin("netgenerate"), *spec.netgenerate, *NETGENERATE_COMMON, "--seed", str(net_seed),
            "--xml-validation", "never"]
    first = folder / "pass1.net.xml"
    run_tool([*base, "-o", str(first)], sumo, folder, "netgenerate")
    net = sumolib.net.readNet(str(first))
    ids = sorted(n.getID() for n in intersections(net))
    rng = np.random.default_rng(seeds(net_seed, 7)[0])
    tls = sorted(rng.choice(ids, size=max(1, round(len(ids) / 2)), replace=False).tolist()) if ids else []
    final = folder / f"{spec.name}.net.xml"
    cmd = [*base, "-o", str(final)]
    if tls:
        cmd += ["--tls.set", ",".join(tls)]
    run_tool(cmd, sumo, folder, "netgenerate")
    final.write_text(_strip_header(final.read_text()))
    first.unlink()
    return final
