"""Obstacle detection from the vertical flow: the float and integer models, their scoring, and synthetic ground-vehicle scenes."""
