"""uavnav: from a 3D occupancy grid to a flyable quadrotor trajectory, learned by deep Q-learning.

Pipeline: map -> mdp -> learn -> plan (waypoints) -> trajectory -> flight -> report.
"""

__version__ = "0.1.0"
