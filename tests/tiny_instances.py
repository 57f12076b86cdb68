"""A P2 instance small enough to check by hand, shared by the export and formulation tests."""

from __future__ import annotations

import numpy as np

from milp_uav.problems.clustering import ClusteringInstance


def tiny_instance() -> ClusteringInstance:
    """Three sensors, two sites, capacity 2: sensor 0 reaches site 0 only, 2 site 1 only."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    sites = np.array([[0.0, 0.0], [2.0, 0.0]])
    pairs = np.array([[0, 0], [1, 0], [1, 1], [2, 1]])
    cost = np.array([0.0, 1.0, 1.0, 0.0])
    return ClusteringInstance(points, np.ones(3), sites, 2.0, pairs, cost, name="tiny")
