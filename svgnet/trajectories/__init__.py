"""Trajectory prediction on scene SVGs: samples (scenes.py), loss, metrics, baselines, train, evaluate, predict, ablate."""
