"""Plots of scenes and paths: `plot` (2D, dispatching 3D scenes to `plot3d`)."""
