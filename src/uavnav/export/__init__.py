"""Exports of a solved trajectory: sampled CSV, Crazyswarm polynomial CSV, QGC missions."""
