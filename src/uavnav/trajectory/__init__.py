"""Trajectories: smooth, flat-output references through waypoints (minimum snap and kin)."""
