"""Dataset converters: Argoverse 1 and 2 to scene SVGs, and a SUMO-simulated Argoverse 1 dataset."""
