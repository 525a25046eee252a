"""An Argoverse 1.1-format forecasting dataset simulated with Eclipse SUMO (see :mod:`.simulate`)."""

from .simulate import (AV_MAX_DISTANCE, FORMAT_VERSION, MIN_PATH, NETWORKS, RADIUS, Network, RunJob,
                       SimulationError, Sumo, SumoNotInstalledError, build_network, find_sumo, run_simulation,
                       simulate, vector_map)

__all__ = ["AV_MAX_DISTANCE", "FORMAT_VERSION", "MIN_PATH", "NETWORKS", "RADIUS", "Network", "RunJob",
           "SimulationError", "Sumo", "SumoNotInstalledError", "build_network", "find_sumo", "run_simulation",
           "simulate", "vector_map"]
