"""An Argoverse 1.1-format forecasting dataset simulated with Eclipse SUMO: :func:`simulate`.

One module per job, in dependency order:

- :mod:`.process`: finding SUMO (the ``eclipse-sumo`` wheel or ``$SUMO_HOME``), running its tools;
- :mod:`.network`: the road networks (netgenerate) and the vehicle types;
- :mod:`.vectormap`: a network's Argoverse 1 vector-map XML;
- :mod:`.tracks`: SUMO's outputs -> smoothed tracks, candidate focal windows, the drawn scenes and
  their CSVs;
- :mod:`.simulate`: one run (randomTrips + sumo, its scene files and record) and the resumable,
  multi-process dataset (the module docstring there describes the data).
"""

from .network import NETWORKS, Network, build_network
from .process import SimulationError, Sumo, SumoNotInstalledError, find_sumo
from .simulate import FORMAT_VERSION, RunJob, run_simulation, simulate
from .tracks import AV_MAX_DISTANCE, FRAMES, HZ, MIN_PATH, OBSERVED, RADIUS
from .vectormap import vector_map

__all__ = ["AV_MAX_DISTANCE", "FORMAT_VERSION", "FRAMES", "HZ", "MIN_PATH", "NETWORKS", "OBSERVED", "RADIUS",
           "Network", "RunJob", "SimulationError", "Sumo", "SumoNotInstalledError", "build_network", "find_sumo",
           "run_simulation", "simulate", "vector_map"]
