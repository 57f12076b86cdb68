"""Exhaustive search for tiny multi-depot instances, sharing no code with the routers: every
order of every subset of customers from every depot, then every packing of those routes."""

from __future__ import annotations

import itertools

import numpy as np

from milp_uav.problems.depots import MultiDepotInstance

TOL = 1e-7


def _route_cost(md: MultiDepotInstance, depot: int, order: tuple[int, ...]) -> float | None:
    """Cost of flying ``order`` from ``depot`` and back, None if infeasible (own arithmetic)."""
    t, used, cost, prev = 0.0, 0.0, 0.0, depot
    for j in order:
        t = max(t + md.service[prev] + md.travel_time[prev, j], md.ready[j])
        if t > md.due[j] + TOL:
            return None
        used += md.resource[prev, j]
        cost += md.cost[prev, j]
        prev = j
    back = t + md.service[prev] + md.travel_time[prev, depot]
    used += md.resource[prev, depot]
    cost += md.cost[prev, depot]
    if back > md.horizon + TOL or used > md.capacity + TOL:
        return None
    return cost


def brute_force(md: MultiDepotInstance) -> tuple[int, int, float]:
    """The lexicographic optimum (most served, fewest vehicles, least cost) by listing every
    route from every depot and every packing of them."""
    customers = list(md.customers)
    best_col: dict[tuple[int, frozenset[int]], float] = {}
    for depot in md.depots:
        for size in range(1, len(customers) + 1):
            for order in itertools.permutations(customers, size):
                c = _route_cost(md, depot, order)
                key = (depot, frozenset(order))
                if c is not None and c < best_col.get(key, np.inf):
                    best_col[key] = c
    columns = list(best_col.items())
    best = (0, 0, 0.0)

    def better(a: tuple[int, int, float], b: tuple[int, int, float]) -> bool:
        return (a[0], -a[1], -a[2]) > (b[0], -b[1], -b[2] + 1e-9)

    def search(
        k: int, used: frozenset[int], per: dict[int, int], value: tuple[int, int, float]
    ) -> None:
        nonlocal best
        if better(value, best):
            best = value
        for i in range(k, len(columns)):
            (depot, subset), c = columns[i]
            if subset & used:
                continue
            if md.max_vehicles is not None and value[1] + 1 > md.max_vehicles:
                continue
            limit = md.max_vehicles_per_depot
            if limit is not None and per.get(depot, 0) + 1 > limit:
                continue
            search(
                i + 1,
                used | subset,
                {**per, depot: per.get(depot, 0) + 1},
                (value[0] + len(subset), value[1] + 1, value[2] + c),
            )

    search(0, frozenset(), {}, best)
    return best
