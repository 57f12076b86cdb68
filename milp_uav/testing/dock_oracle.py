"""Brute-force oracle of routing from several docks, sharing no code with the package's.

A :class:`~milp_uav.problems.depots.MultiDepotInstance` has its docks as nodes
``0..n_depots-1`` and its CHs after them. Only its raw arrays and limits are read
(``n_depots``, ``travel_time``, ``resource``, ``cost``, ``ready``, ``due``, ``service``,
``horizon``, ``capacity``, ``max_vehicles``, ``max_vehicles_per_depot``,
``fixed_vehicle_cost``); none of its methods (views, reachability, evaluation) is called,
nor anything of :mod:`milp_uav.routing`.

Conventions, as the instance documents them for each dock: a UAV leaves its dock d at
``ready[d]`` after ``service[d]``, starts its collection at CH j at max(arrival,
``ready[j]``) and by ``due[j]``, collects for ``service[j]``, and is back at d (its own
dock) by ``horizon``; the resource of every arc, the one back included, stays within
``capacity``; a route costs its arcs plus ``fixed_vehicle_cost``.

- :func:`check_dock_route` follows one (dock, CHs) route by that arithmetic;
- :func:`check_dock_routes` judges a route set: each route from a dock and feasible, each
  CH at most once, the fleet limit over all docks and per dock, and every CH of a route
  *reachable* from its dock (its own round trip from there feasible): the package keeps
  to reachable CHs, exact in the UAV instances, whose times and energies obey the
  triangle inequality (:func:`dock_optimum` counts the feasible routes that break it);
- :func:`dock_optimum` lists every feasible (dock, CH subset, order) route, keeps the
  cheapest order of each (dock, subset), packs them by dynamic programming over CH
  subsets per dock (exactly k routes from the dock, k up to its limit) and then over the
  docks (the UAVs flown so far, up to the fleet limit), and takes P4's lexicographic
  optimum: most CHs served, then fewest UAVs, then least energy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from milp_uav.testing.oracle import slack

# The largest instance the oracle accepts (its work grows like D n! and D 3^n).
MAX_DOCK_ORACLE_CHS = 8

DockRoute = tuple[int, tuple[int, ...]]


@dataclass(frozen=True)
class DockRouteCheck:
    """One route from its dock followed by the oracle's own arithmetic."""

    dock: int
    route: tuple[int, ...]
    starts: tuple[float, ...]
    return_time: float
    resource: float
    cost: float
    problems: tuple[str, ...]
    margin: float  # least slack to any limit (negative: violated)


@dataclass(frozen=True)
class DockSetCheck:
    """A route set's value (served, UAVs, energy), UAVs per dock, and everything wrong."""

    served: int
    vehicles: int
    cost: float
    per_dock: tuple[int, ...]
    problems: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        return not self.problems


@dataclass(frozen=True)
class _Arrays:
    """The raw data of the instance, as plain floats (the oracle reads nothing else)."""

    docks: int
    nodes: int
    travel: np.ndarray
    resource: np.ndarray
    cost: np.ndarray
    ready: np.ndarray
    due: np.ndarray
    service: np.ndarray
    horizon: float
    capacity: float
    fixed: float
    fleet: int | None
    per_dock: int | None

    @classmethod
    def of(cls, instance: Any) -> _Arrays:
        if getattr(instance, "speeds", None) is not None:
            raise ValueError("per-leg speeds with several docks: the dock oracle assumes none")
        if instance.objective != "lexicographic":
            raise ValueError("several docks: the dock oracle handles the lexicographic objective")
        travel = np.array(instance.travel_time, dtype=float)
        return cls(
            int(instance.n_depots),
            int(travel.shape[0]),
            travel,
            np.array(instance.resource, dtype=float),
            np.array(instance.cost, dtype=float),
            np.array(instance.ready, dtype=float),
            np.array(instance.due, dtype=float),
            np.array(instance.service, dtype=float),
            float(instance.horizon),
            float(instance.capacity),
            float(instance.fixed_vehicle_cost),
            None if instance.max_vehicles is None else int(instance.max_vehicles),
            None
            if instance.max_vehicles_per_depot is None
            else int(instance.max_vehicles_per_depot),
        )

    def follow(self, dock: int, route: tuple[int, ...]) -> DockRouteCheck:
        problems: list[str] = []
        now = float(self.ready[dock])
        used = 0.0
        total = self.fixed if route else 0.0
        margin = math.inf
        starts: list[float] = []
        last = dock
        for j in route:
            arrive = now + float(self.service[last]) + float(self.travel[last, j])
            begin = max(arrive, float(self.ready[j]))
            due = float(self.due[j])
            margin = min(margin, due - begin)
            if begin > due + slack(due):
                problems.append(f"CH {j}: collection starts at {begin:.9g}, due {due:.9g}")
            used += float(self.resource[last, j])
            total += float(self.cost[last, j])
            starts.append(begin)
            now = begin
            last = j
        back = now
        if route:
            back = now + float(self.service[last]) + float(self.travel[last, dock])
            used += float(self.resource[last, dock])
            total += float(self.cost[last, dock])
        if back > self.horizon + slack(self.horizon):
            problems.append(f"back at dock {dock} at {back:.9g}, horizon {self.horizon:.9g}")
        if used > self.capacity + slack(self.capacity):
            problems.append(f"uses {used:.9g} of the battery {self.capacity:.9g}")
        margin = min(margin, self.horizon - back, self.capacity - used)
        return DockRouteCheck(
            dock, route, tuple(starts), back, used, total, tuple(problems), margin
        )

    def reachable(self, dock: int) -> frozenset[int]:
        """The CHs whose own round trip from ``dock`` is feasible."""
        return frozenset(
            j for j in range(self.docks, self.nodes) if not self.follow(dock, (j,)).problems
        )


def check_dock_route(instance: Any, dock: int, route: tuple[int, ...]) -> DockRouteCheck:
    """Start times, return, energy, cost and violations of one route from ``dock``."""
    data = _Arrays.of(instance)
    route = tuple(int(j) for j in route)
    if not 0 <= dock < data.docks:
        return DockRouteCheck(
            dock, route, (), math.nan, math.nan, math.nan, (f"node {dock} is not a dock",), -1.0
        )
    wrong = [j for j in route if not data.docks <= j < data.nodes]
    if wrong:
        return DockRouteCheck(
            dock, route, (), math.nan, math.nan, math.nan, (f"node {wrong[0]} is not a CH",), -1.0
        )
    return data.follow(dock, route)


def check_dock_routes(
    instance: Any, routes: list[DockRoute] | tuple[DockRoute, ...]
) -> DockSetCheck:
    """Every route from a dock, feasible and over CHs reachable from it; each CH at most
    once; the fleet limits over all docks and per dock."""
    data = _Arrays.of(instance)
    problems: list[str] = []
    seen: set[int] = set()
    per_dock = [0] * data.docks
    cost = 0.0
    vehicles = 0
    reach: dict[int, frozenset[int]] = {}
    for k, (dock, route) in enumerate(routes):
        dock, route = int(dock), tuple(int(j) for j in route)
        if not route:
            continue
        vehicles += 1
        rc = check_dock_route(instance, dock, route)
        problems += [f"route {k} (dock {dock}): {p}" for p in rc.problems]
        if 0 <= dock < data.docks:
            per_dock[dock] += 1
            if dock not in reach:
                reach[dock] = data.reachable(dock)
            far = [j for j in route if data.docks <= j < data.nodes and j not in reach[dock]]
            if far:
                problems.append(
                    f"route {k} (dock {dock}): CHs {far} not reachable from dock {dock}"
                )
        for j in route:
            if j in seen:
                problems.append(f"CH {j} served twice")
            seen.add(j)
        cost += rc.cost
    if data.fleet is not None and vehicles > data.fleet:
        problems.append(f"{vehicles} UAVs, fleet limit {data.fleet}")
    if data.per_dock is not None:
        for dock, count in enumerate(per_dock):
            if count > data.per_dock:
                problems.append(f"dock {dock}: {count} UAVs, limit per dock {data.per_dock}")
    served = len({j for j in seen if data.docks <= j < data.nodes})
    return DockSetCheck(served, vehicles, cost, tuple(per_dock), tuple(problems))


@dataclass(frozen=True)
class DockOptimum:
    """The lexicographic optimum of a tiny multi-dock instance and how it was found."""

    served: int
    vehicles: int
    cost: float
    routes: tuple[DockRoute, ...]
    routes_enumerated: int  # feasible (dock, order) routes
    detour_routes: int  # feasible routes through a CH not reachable alone from their dock
    components: int  # docks linked by CHs both reach (docks that reach none left out)
    coupled: int  # components of several docks
    margin: float  # least slack of the optimal routes (tiny: a tolerance tie)


def _dock_routes(data: _Arrays, dock: int) -> tuple[dict[int, tuple[float, tuple[int, ...]]], int]:
    """The cheapest feasible order from ``dock`` of each CH set (bit i: CH docks + i), and
    how many orders are feasible; cut only where no extension can become feasible."""
    best: dict[int, tuple[float, tuple[int, ...]]] = {}
    count = 0
    chs = range(data.docks, data.nodes)

    def extend(
        route: tuple[int, ...], mask: int, last: int, at: float, used: float, cost: float
    ) -> None:
        nonlocal count
        for j in chs:
            bit = 1 << (j - data.docks)
            if mask & bit:
                continue
            begin = max(
                at + float(data.service[last]) + float(data.travel[last, j]), float(data.ready[j])
            )
            if begin > data.due[j] + slack(float(data.due[j])):
                continue  # later CHs only start later
            if begin + float(data.service[j]) > data.horizon + slack(data.horizon):
                continue
            load = used + float(data.resource[last, j])
            if load > data.capacity + slack(data.capacity):
                continue  # energies are non-negative: only more is spent later
            spent = cost + float(data.cost[last, j])
            back = begin + float(data.service[j]) + float(data.travel[j, dock])
            load_back = load + float(data.resource[j, dock])
            if back <= data.horizon + slack(data.horizon) and load_back <= data.capacity + slack(
                data.capacity
            ):
                count += 1
                total = spent + float(data.cost[j, dock]) + data.fixed
                if mask | bit not in best or total < best[mask | bit][0]:
                    best[mask | bit] = (total, (*route, j))
            extend((*route, j), mask | bit, j, begin, load, spent)

    extend((), 0, dock, float(data.ready[dock]), 0.0, 0.0)
    return best, count


def _packings(
    routes: dict[int, tuple[float, tuple[int, ...]]], n: int, limit: int
) -> list[dict[int, tuple[float, int]]]:
    """by_count[k][mask]: least cost of covering mask with exactly k of the routes, and the
    route holding mask's lowest CH (each packing built once, that route last)."""
    by_count: list[dict[int, tuple[float, int]]] = [{0: (0.0, 0)}]
    for _ in range(limit):
        previous = by_count[-1]
        layer: dict[int, tuple[float, int]] = {}
        for mask in range(1, 1 << n):
            low = mask & -mask
            sub = mask
            while sub:
                if sub & low and sub in routes and mask ^ sub in previous:
                    total = previous[mask ^ sub][0] + routes[sub][0]
                    if mask not in layer or total < layer[mask][0]:
                        layer[mask] = (total, sub)
                sub = (sub - 1) & mask
        if not layer:
            break
        by_count.append(layer)
    return by_count


def _components(data: _Arrays, reach: list[frozenset[int]]) -> tuple[int, int]:
    """(components, coupled ones): docks linked, directly or not, by a CH both reach."""
    groups: list[tuple[set[int], set[int]]] = []  # (docks, CHs)
    for d in range(data.docks):
        if not reach[d]:
            continue
        docks, chs = {d}, set(reach[d])
        for group in [g for g in groups if g[1] & chs]:
            groups.remove(group)
            docks |= group[0]
            chs |= group[1]
        groups.append((docks, chs))
    return len(groups), sum(1 for docks, _ in groups if len(docks) > 1)


def dock_optimum(instance: Any) -> DockOptimum:
    """The optimum of a tiny multi-dock instance by exhaustive enumeration (module docstring)."""
    data = _Arrays.of(instance)
    n = data.nodes - data.docks
    if n > MAX_DOCK_ORACLE_CHS:
        raise ValueError(f"{n} CHs: the dock oracle handles at most {MAX_DOCK_ORACLE_CHS}")
    fleet = n if data.fleet is None else min(n, data.fleet)
    per_dock_limit = fleet if data.per_dock is None else min(fleet, data.per_dock)
    routes: list[dict[int, tuple[float, tuple[int, ...]]]] = []
    packings: list[list[dict[int, tuple[float, int]]]] = []
    enumerated = detours = 0
    reach = [data.reachable(d) for d in range(data.docks)]
    for d in range(data.docks):
        found, count = _dock_routes(data, d)
        enumerated += count
        detours += sum(1 for _, order in found.values() if any(j not in reach[d] for j in order))
        routes.append(found)
        packings.append(_packings(found, n, per_dock_limit))
    # over the docks in turn: (CHs covered, UAVs so far) -> least cost, and how it was built
    states: dict[tuple[int, int], float] = {(0, 0): 0.0}
    history: list[dict[tuple[int, int], tuple[tuple[int, int], int, int]]] = []
    full = (1 << n) - 1
    for d in range(data.docks):
        after: dict[tuple[int, int], float] = {}
        came: dict[tuple[int, int], tuple[tuple[int, int], int, int]] = {}
        for (mask, used), cost in states.items():
            free = full & ~mask
            sub = free
            while True:
                for k, layer in enumerate(packings[d]):
                    if used + k > fleet or sub not in layer:
                        continue
                    key = (mask | sub, used + k)
                    total = cost + layer[sub][0]
                    if key not in after or total < after[key]:
                        after[key] = total
                        came[key] = ((mask, used), k, sub)
                if sub == 0:
                    break
                sub = (sub - 1) & free
        states = after
        history.append(came)
    best_key = min(states, key=lambda s: (-bin(s[0]).count("1"), s[1], states[s]))
    chosen: list[DockRoute] = []
    key = best_key
    for d in reversed(range(data.docks)):
        previous, k, sub = history[d][key]
        layers = packings[d]
        while k > 0:
            last = layers[k][sub][1]
            chosen.append((d, routes[d][last][1]))
            sub ^= last
            k -= 1
        key = previous
    chosen.reverse()
    margin = min((data.follow(d, r).margin for d, r in chosen), default=math.inf)
    components, coupled = _components(data, reach)
    return DockOptimum(
        bin(best_key[0]).count("1"),
        best_key[1],
        states[best_key],
        tuple(chosen),
        enumerated,
        detours,
        components,
        coupled,
        margin,
    )
