"""Exhaustive search for tiny routing instances, independent of every router in the package.

Every elementary route (every order of every subset) is tried; then the best set of
disjoint routes is found by dynamic programming over subsets and route counts, in P4's
lexicographic order (most customers served, fewest vehicles, least cost) or, for 'cost'
instances, least cost with every customer served (within the fleet limit).
"""

from __future__ import annotations

import itertools

from milp_uav.problems.routing import RoutingInstance, evaluate_route


def best_route_per_subset(inst: RoutingInstance) -> dict[int, tuple[float, tuple[int, ...]]]:
    """For every subset (bit mask) some feasible order serves: the cheapest order's cost."""
    best: dict[int, tuple[float, tuple[int, ...]]] = {}
    customers = list(inst.customers)
    for size in range(1, len(customers) + 1):
        for subset in itertools.combinations(customers, size):
            mask = sum(1 << (j - 1) for j in subset)
            for order in itertools.permutations(subset):
                ev = evaluate_route(inst, order)
                if ev.feasible and (mask not in best or ev.cost < best[mask][0] - 1e-12):
                    best[mask] = (ev.cost, order)
    return best


def optimum(inst: RoutingInstance) -> tuple[int, int, float, list[tuple[int, ...]]]:
    """(served, vehicles, cost, routes) of the optimal route set.

    Lexicographic instances: most served, then fewest vehicles, then least cost; 'cost'
    instances: every customer served at least cost (vehicles only within the fleet
    limit; among equal costs, the fewest). Raises ValueError when a 'cost' instance has
    no feasible route set.
    """
    n = inst.n_nodes - 1
    routes = best_route_per_subset(inst)
    most = n if inst.max_vehicles is None else min(n, inst.max_vehicles)
    # cover[mask][v] = (cost, last route) of the cheapest partition of mask into v routes
    cover: list[dict[int, tuple[float, int]]] = [{} for _ in range(1 << n)]
    cover[0][0] = (0.0, 0)
    for mask in range(1, 1 << n):
        low = mask & -mask
        sub = mask
        while sub:
            if sub & low and sub in routes:
                for v, (c, _) in cover[mask ^ sub].items():
                    cand = c + routes[sub][0]
                    if v + 1 <= most and (v + 1 not in cover[mask] or cand < cover[mask][v + 1][0]):
                        cover[mask][v + 1] = (cand, sub)
            sub = (sub - 1) & mask
    if inst.objective == "cost":
        full = cover[(1 << n) - 1]
        if not full:
            raise ValueError("infeasible")
        mask, v = (1 << n) - 1, min(full, key=lambda k: (full[k][0], k))
    else:
        candidates = [(m, v) for m in range(1 << n) for v in cover[m]]
        mask, v = min(
            candidates, key=lambda mv: (-bin(mv[0]).count("1"), mv[1], cover[mv[0]][mv[1]][0])
        )
    served, vehicles, cost = bin(mask).count("1"), v, cover[mask][v][0]
    out = []
    while mask:
        sub = cover[mask][v][1]
        out.append(routes[sub][1])
        mask, v = mask ^ sub, v - 1
    return served, vehicles, float(cost), out
