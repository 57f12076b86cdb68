"""Instances small enough to check by hand: a P2 instance (export and formulation tests)
and two customers beside a depot (the heuristic routers' tests)."""

from __future__ import annotations

import numpy as np

from milp_uav.problems.clustering import ClusteringInstance
from milp_uav.problems.routing import RoutingInstance


def tiny_instance() -> ClusteringInstance:
    """Three sensors, two sites, capacity 2: sensor 0 reaches site 0 only, 2 site 1 only."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    sites = np.array([[0.0, 0.0], [2.0, 0.0]])
    pairs = np.array([[0, 0], [1, 0], [1, 1], [2, 1]])
    cost = np.array([0.0, 1.0, 1.0, 0.0])
    return ClusteringInstance(points, np.ones(3), sites, 2.0, pairs, cost, name="tiny")


def two_customers(cost_between: float, **kw: object) -> RoutingInstance:
    """Two customers next to the depot; ``cost_between`` prices the arcs between them.

    The resource (the travel time) is 1 on every arc: a node demand of 1 at each node,
    the depot included, so PyVRP gets it as a load.
    """
    travel = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]], dtype=float)
    cost = np.array([[0, 1, 1], [1, 0, cost_between], [1, cost_between, 0]], dtype=float)
    args: dict[str, object] = dict(
        name="toy",
        travel_time=travel,
        cost=cost,
        resource=travel,
        capacity=10.0,
        ready=np.zeros(3),
        due=np.full(3, 10.0),
        service=np.zeros(3),
        horizon=10.0,
    )
    args.update(kw)
    return RoutingInstance(**args)  # type: ignore[arg-type]
