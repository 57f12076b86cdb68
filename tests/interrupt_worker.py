"""Run one router on a long search, for the Ctrl-C tests: ``python interrupt_worker.py ROUTER``.

Prints ``searching`` just before the search starts, then ``interrupted`` if the search
raised KeyboardInterrupt, or ``finished`` if it ran to its 60 s limit.
"""

from __future__ import annotations

import sys

import numpy as np

from milp_uav.problems.routing import RoutingInstance
from milp_uav.routing import route


def long_instance(n: int = 120, seed: int = 0) -> RoutingInstance:
    """A random CVRP of n customers that no metaheuristic finishes within a minute."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 1000, (n + 1, 2))
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    return RoutingInstance(
        name="long",
        travel_time=distance / 10,
        cost=distance,
        resource=distance,
        capacity=3000.0,
        ready=np.zeros(n + 1),
        due=np.full(n + 1, 1e4),
        service=np.zeros(n + 1),
        horizon=1e4,
        coordinates=points,
    )


if __name__ == "__main__":
    instance = long_instance()
    print("searching", flush=True)
    try:
        route(instance, sys.argv[1], time_limit_s=60.0)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    else:
        print("finished", flush=True)
