"""Random seeded UAV missions over several docks and a brute-force oracle for them.

The oracle shares no code with the routers: it follows each route through the raw
matrices itself, lists every route from every dock, and tries every way of splitting a
subset of the CHs into routes, each from one dock.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from milp_uav.problems.depots import MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.uav import uav_multi_depot_instance
from milp_uav.scenario import Scenario

# tight deadlines, a small battery, a fleet limit, one UAV per dock
REGIMES = [
    [],
    ["mission.deadline_s=90"],
    ["uav.battery_mah=1200"],
    ["mission.deadline_s=100", "uav.battery_mah=1500", "mission.max_uavs=2"],
    ["mission.max_uavs_per_dock=1"],
]
TOL = 1e-6
Route = tuple[int, tuple[int, ...]]  # (dock, CH nodes)
Best = tuple[float, tuple[int, ...]]  # (cost, order)


def multi_dock(seed: int, n_chs: int, n_docks: int, regime: list[str]) -> MultiDepotInstance:
    """``n_chs`` CHs uniform in the 5 x 5 km field, ``n_docks`` docks uniform in its middle."""
    rng = np.random.default_rng([seed, n_chs, n_docks])
    docks = rng.uniform(1000, 4000, size=(n_docks, 2)).round(1)
    scenario = Scenario().with_overrides([f"field.docks={docks.tolist()}", *regime])
    chs = rng.uniform(0, 5000, size=(n_chs, 2))
    return uav_multi_depot_instance(scenario, chs, name=f"multi-{seed}-{n_chs}-{n_docks}")


# -- the oracle --------------------------------------------------------------------------


def route_cost(md: MultiDepotInstance, dock: int, route: tuple[int, ...]) -> float | None:
    """The route's cost from ``dock`` if it keeps every window, the horizon and the
    battery, else None (followed through the raw matrices)."""
    t, used, cost, prev = float(md.ready[dock]), 0.0, float(md.fixed_vehicle_cost), dock
    for j in route:
        t = max(t + md.service[prev] + md.travel_time[prev, j], md.ready[j])
        if t > md.due[j] + TOL:
            return None
        used += md.resource[prev, j]
        cost += md.cost[prev, j]
        prev = j
    back = t + md.service[prev] + md.travel_time[prev, dock]
    used += md.resource[prev, dock]
    cost += md.cost[prev, dock]
    if back > md.horizon + TOL or used > md.capacity + TOL:
        return None
    return cost


def best_routes(md: MultiDepotInstance) -> dict[tuple[int, frozenset[int]], Best]:
    """The cheapest order of each set of CHs on one route from each dock, and its cost."""
    best: dict[tuple[int, frozenset[int]], Best] = {}
    chs = list(range(md.n_depots, md.n_nodes))
    for dock in range(md.n_depots):
        for k in range(1, len(chs) + 1):
            for order in itertools.permutations(chs, k):
                c = route_cost(md, dock, order)
                key = (dock, frozenset(order))
                if c is not None and c < best.get(key, (math.inf, ()))[0]:
                    best[key] = (c, order)
    return best


def partitions(items: list[int]) -> list[list[list[int]]]:
    """Every split of a subset of ``items`` into blocks (the rest unserved)."""
    if not items:
        return [[]]
    first, rest = items[0], items[1:]
    out = []
    for p in partitions(rest):
        out.append(p)  # first unserved
        out.append([[first], *p])
        for i in range(len(p)):
            out.append([*p[:i], [first, *p[i]], *p[i + 1 :]])
    return out


def oracle(md: MultiDepotInstance) -> tuple[tuple[int, int, float], list[Route]]:
    """The lexicographic optimum (served, vehicles, cost) over every split and dock choice,
    and its routes."""
    best = best_routes(md)
    per_dock = md.max_vehicles_per_depot
    fleet = md.max_vehicles
    top: tuple[tuple[int, int, float], list[Route]] = ((0, 0, 0.0), [])
    for blocks in partitions(list(range(md.n_depots, md.n_nodes))):
        sets = [frozenset(b) for b in blocks]
        if fleet is not None and len(sets) > fleet:
            continue
        for docks in itertools.product(range(md.n_depots), repeat=len(sets)):
            if per_dock is not None and any(docks.count(d) > per_dock for d in set(docks)):
                continue
            found = [best.get((d, s)) for d, s in zip(docks, sets, strict=True)]
            chosen = [b for b in found if b is not None]
            if len(chosen) < len(found):
                continue
            value = (sum(map(len, sets)), len(sets), float(sum(c for c, _ in chosen)))
            (s0, v0, c0), _ = top
            if (-value[0], value[1], value[2]) < (-s0, v0, c0):
                top = value, [(d, r) for d, (_, r) in zip(docks, chosen, strict=True)]
    return top


def check_routes(md: MultiDepotInstance, routes: tuple[tuple[int, tuple[int, ...]], ...]) -> None:
    """Feasible on the float instance, each dock reaching each of its CHs alone, limits kept."""
    assert evaluate_depot_routes(md, routes).feasible
    for dock, route in routes:
        assert set(route) <= set(md.reachable_from(dock).tolist())
        assert route_cost(md, dock, route) is not None  # the oracle's own check agrees
    counts = [sum(1 for d, _ in routes if d == dock) for dock in md.depots]
    if md.max_vehicles_per_depot is not None:
        assert max(counts) <= md.max_vehicles_per_depot
    if md.max_vehicles is not None:
        assert len(routes) <= md.max_vehicles


def detour_only() -> MultiDepotInstance:
    """Two depots 0 and 1, CHs 2 and 3 (every arc 1 time unit, unless said). The arc 0 -> 3
    takes 100 > due 10: CH 3 is not reachable from depot 0, yet 0 -> 2 -> 3 -> 0 keeps
    every window (the matrix breaks the triangle inequality) at cost 3. Depot 1 is 5 from
    everything: its route 1 -> 2 -> 3 -> 1 costs 11, the least of those depot 0 may not
    serve 3 on."""
    t = np.ones((4, 4)) - np.eye(4)
    t[0, 3] = 100.0
    t[1, :] = t[:, 1] = 5.0
    t[1, 1] = t[0, 1] = t[1, 0] = 0.0
    return MultiDepotInstance(
        name="detour-only",
        n_depots=2,
        travel_time=t,
        cost=t,
        resource=t,
        capacity=1000.0,
        ready=np.zeros(4),
        due=np.array([50.0, 50.0, 10.0, 10.0]),
        service=np.zeros(4),
        horizon=50.0,
    )


def idle_dock() -> MultiDepotInstance:
    """Docks at the centre and in a corner of the 5 x 5 km field, four CHs 300 m around
    the centre and a deadline of 100 s: the corner dock (3.5 km, 118 s away) reaches none."""
    scenario = Scenario().with_overrides(
        ["field.docks=[[2500.0, 2500.0], [0.0, 0.0]]", "mission.deadline_s=100"]
    )
    chs = np.array([[2800, 2500], [2500, 2800], [2200, 2500], [2500, 2200]], dtype=float)
    return uav_multi_depot_instance(scenario, chs, name="idle-dock")
