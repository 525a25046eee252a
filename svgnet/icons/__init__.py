"""Pretraining the scene encoder on icons: objective (loss, counts), geometry (Chamfer), pictures, pretrain."""
