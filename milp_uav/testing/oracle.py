"""Brute-force oracles for tiny instances, sharing no code with the routers or the clustering.

Routing. :func:`check_route_set` follows a route set through a
:class:`~milp_uav.problems.routing.RoutingInstance` with its own arithmetic (the
conventions of the instance's documentation: a vehicle leaves the depot at ``ready[0]``
after ``service[0]``, service at j starts at max(arrival, ``ready[j]``) and by
``due[j]``, lasts ``service[j]``; back at the depot by ``horizon``; the resource of every
arc, the one back to the depot included, within ``capacity``; the cost of every arc plus
``fixed_vehicle_cost`` per vehicle used). :func:`routing_optimum` enumerates every
elementary route (depth first, each order of each subset, cut only where no extension
can become feasible: a missed due time, a start after the horizon, a resource already
above the capacity, none of which assumes the triangle inequality), keeps the cheapest
order of each customer set, then finds the best partition by dynamic programming over
subsets and over the number of routes: in P4's lexicographic order (most customers
served, then fewest vehicles, then least cost) or, for ``'cost'`` instances, least cost
with every customer served, within the fleet limit either way.

Least-energy speeds. When the instance carries ``speeds`` (each leg's speed a decision
between v_min and v_max, formulations/speed.md), a route keeps its windows at v_max (the
``travel_time`` matrix) and costs the matrices' sum (each arc at the free speed) plus the
extra energy of its least-energy speeds. The oracle finds those by its own route:
the power curve of eq. 13 written out from the raw constants, the free speed by a grid
and golden-section search of P(v)/v on [v_min, v_max], and the least-energy profile as
the greatest convex minorant of the points (cumulative distance, flight time available)
from the origin, each hull segment flown at max(v_free, its distance / its time)
(:func:`least_flight_energy`). Only the distances, the five power-curve constants and
the speed box are read from ``instance.speeds``; none of its methods is called.

Clustering. :func:`check_clustering` verifies a clustering from the positions alone;
:func:`continuous_clustering_optimum` gives the fewest CHs that can serve the sensors
when a CH may stand anywhere (a group of sensors fits one CH iff it has at most F
members and its smallest enclosing circle has radius at most d_th), with a lower bound
on the sum of squared distances at that count (each group's centroid);
:func:`site_clustering_optimum` gives the exact optimum (fewest CHs, then least sum of
squared distances) when CHs may only stand on given sites, by trying every site subset
in increasing size with an optimal capacitated assignment (the Hungarian algorithm on
sites repeated F times).

Nothing here imports the package's routers, models, solver wrappers or evaluation
functions: a defect there cannot hide itself here.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.problems.routing import RoutingInstance

# Slack on times and resources: absolute, plus a relative part for large limits (J).
ABS_SLACK = 1e-6
REL_SLACK = 1e-9
# The largest instance the routing oracle accepts (its work grows like n! and 3^n).
MAX_ORACLE_CUSTOMERS = 8


def slack(limit: float) -> float:
    """How far a time or resource may exceed its limit before it counts as a violation."""
    return ABS_SLACK + REL_SLACK * abs(limit)


# -- least-energy speeds -------------------------------------------------------------------

# Golden-section search: stop when the bracket is this narrow (m/s).
_GOLDEN_TOL = 1e-11


def power_curve_w(v: float, constants: tuple[float, float, float, float, float]) -> float:
    """Eq. 13 written out: blade profile, induced (its textbook form) and parasite power."""
    blade, tip, induced, v0, parasite = constants
    root = math.sqrt(1.0 + v**4 / (4.0 * v0**4)) - v**2 / (2.0 * v0**2)
    return blade * (1.0 + 3.0 * v * v / (tip * tip)) + induced * math.sqrt(root) + parasite * v**3


def free_speed(
    constants: tuple[float, float, float, float, float], slowest: float, fastest: float
) -> float:
    """The speed of [slowest, fastest] with the least energy per metre P(v) / v.

    A grid of 2,001 speeds finds the bracket, golden-section search refines it (P(v) / v
    is unimodal where P is convex, which the speed floor guarantees).
    """
    if fastest - slowest < 1e-12:
        return slowest
    grid = np.linspace(slowest, fastest, 2001)
    per_m = [power_curve_w(float(v), constants) / float(v) for v in grid]
    k = int(np.argmin(per_m))
    lo, hi = float(grid[max(k - 1, 0)]), float(grid[min(k + 1, len(grid) - 1)])
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = power_curve_w(a, constants) / a, power_curve_w(b, constants) / b
    while hi - lo > _GOLDEN_TOL:
        if fa <= fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = power_curve_w(a, constants) / a
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = power_curve_w(b, constants) / b
    best = (lo + hi) / 2.0
    ends = [(power_curve_w(v, constants) / v, v) for v in (slowest, best, fastest)]
    return min(ends)[1]


_cached_free_speed = functools.lru_cache(maxsize=64)(free_speed)


def least_flight_energy(
    distances: NDArray[np.float64] | list[float],
    available: NDArray[np.float64] | list[float],
    constants: tuple[float, float, float, float, float],
    v_free: float,
    v_max: float,
) -> float:
    """Least flight energy of legs in order whose cumulative flight time by the end of leg i
    may be ``available[i]`` (the caller checks the route keeps its rows at v_max).

    The cumulative time T(x) after x metres is the greatest convex minorant of the points
    (X_i, A_i) from (0, 0), its slopes capped at 1 / v_free: each segment of the lower hull
    is flown at max(v_free, its metres / its seconds). Each A_i is first raised to at least
    X_i / v_max, so a route kept within the tolerance at v_max has a profile.
    """
    x = np.concatenate([[0.0], np.cumsum(np.asarray(distances, dtype=float))])
    a = np.concatenate([[0.0], np.asarray(available, dtype=float)])
    a = np.maximum(a, x / v_max)
    hull: list[tuple[float, float]] = []
    for point in zip(x.tolist(), a.tolist(), strict=True):
        while len(hull) >= 2:
            (x1, a1), (x2, a2) = hull[-2], hull[-1]
            if (x2 - x1) * (point[1] - a1) - (a2 - a1) * (point[0] - x1) > 0:
                break
            hull.pop()  # on or above the chord from hull[-2] to the point
        hull.append(point)
    energy = 0.0
    for (x1, a1), (x2, a2) in itertools.pairwise(hull):
        metres = x2 - x1
        if metres <= 0.0:
            continue
        speed = min(v_max, max(v_free, metres / (a2 - a1)))
        energy += metres * power_curve_w(speed, constants) / speed
    return energy


@dataclass(frozen=True)
class _Speeds:
    """What the oracle reads of ``instance.speeds``: the raw data, and its own free speed."""

    distance: NDArray[np.float64]
    constants: tuple[float, float, float, float, float]
    v_max: float
    v_free: float
    free_per_m: float

    @classmethod
    def of(cls, instance: RoutingInstance) -> _Speeds | None:
        speeds = instance.speeds
        if speeds is None:
            return None
        if np.any(instance.ready[1:] > instance.ready[0]):
            raise ValueError("per-leg speeds with earliest times: the oracle assumes none")
        c = speeds.model.curve
        constants = (
            float(c.blade_w),
            float(c.tip_speed_mps),
            float(c.induced_w),
            float(c.induced_velocity_mps),
            float(c.parasite_w_s3pm3),
        )
        v_min, v_max = float(speeds.model.min_speed_mps), float(speeds.model.max_speed_mps)
        v_free = _cached_free_speed(constants, v_min, v_max)
        free_per_m = power_curve_w(v_free, constants) / v_free
        return cls(np.asarray(speeds.distance, dtype=float), constants, v_max, v_free, free_per_m)

    def extra(self, instance: RoutingInstance, route: tuple[int, ...]) -> float:
        """The route's least flight energy less its flight energy at the free speed."""
        nodes = (0, *route, 0)
        legs = [float(self.distance[i, j]) for i, j in itertools.pairwise(nodes)]
        available = []
        collected = float(instance.service[0])
        for j in route:
            available.append(float(instance.due[j]) - float(instance.ready[0]) - collected)
            collected += float(instance.service[j])
        available.append(float(instance.horizon) - float(instance.ready[0]) - collected)
        flight = least_flight_energy(legs, available, self.constants, self.v_free, self.v_max)
        return max(0.0, flight - self.free_per_m * sum(legs))


@dataclass(frozen=True)
class RouteCheck:
    """One route followed through the instance by the oracle's own arithmetic."""

    route: tuple[int, ...]
    starts: tuple[float, ...]
    return_time: float
    resource: float
    cost: float
    problems: tuple[str, ...]
    margin: float  # least slack to any limit (negative: violated)


@dataclass(frozen=True)
class RouteSetCheck:
    """A route set's value (served, vehicles, cost) and everything wrong with it."""

    served: int
    vehicles: int
    cost: float
    problems: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        return not self.problems


def check_route(instance: RoutingInstance, route: tuple[int, ...]) -> RouteCheck:
    """Start times, return, resource, cost and violations of one route (depot excluded)."""
    travel, res, arc_cost = instance.travel_time, instance.resource, instance.cost
    ready, due, service = instance.ready, instance.due, instance.service
    problems: list[str] = []
    n = instance.n_nodes
    time_now = float(ready[0])
    used = 0.0
    total = float(instance.fixed_vehicle_cost) if route else 0.0
    margin = math.inf
    starts: list[float] = []
    last = 0
    for j in route:
        if not 1 <= j < n:
            problems.append(f"node {j} is not a customer")
            return RouteCheck(
                route, tuple(starts), math.nan, math.nan, math.nan, tuple(problems), -1
            )
        arrive = time_now + float(service[last]) + float(travel[last, j])
        begin = max(arrive, float(ready[j]))
        margin = min(margin, float(due[j]) - begin)
        if begin > due[j] + slack(due[j]):
            problems.append(f"customer {j}: service starts at {begin:.9g}, due {due[j]:.9g}")
        used += float(res[last, j])
        total += float(arc_cost[last, j])
        starts.append(begin)
        time_now = begin
        last = j
    back = time_now
    if route:
        back = time_now + float(service[last]) + float(travel[last, 0])
        used += float(res[last, 0])
        total += float(arc_cost[last, 0])
    if back > instance.horizon + slack(instance.horizon):
        problems.append(f"back at {back:.9g}, horizon {instance.horizon:.9g}")
    speeds = _Speeds.of(instance)
    if speeds is not None and route and not problems:  # times at v_max, energy at the least
        extra = speeds.extra(instance, route)
        used += extra
        total += extra
    margin = min(margin, instance.horizon - back, instance.capacity - used)
    if used > instance.capacity + slack(instance.capacity):
        problems.append(f"uses {used:.9g} of the capacity {instance.capacity:.9g}")
    return RouteCheck(route, tuple(starts), back, used, total, tuple(problems), margin)


def check_route_set(
    instance: RoutingInstance, routes: tuple[tuple[int, ...], ...] | list[tuple[int, ...]]
) -> RouteSetCheck:
    """Each customer at most once (all of them for 'cost'), each route feasible, the fleet."""
    problems: list[str] = []
    seen: set[int] = set()
    cost = 0.0
    vehicles = 0
    for k, route in enumerate(routes):
        route = tuple(int(j) for j in route)
        if not route:
            continue
        vehicles += 1
        rc = check_route(instance, route)
        problems += [f"route {k}: {p}" for p in rc.problems]
        for j in route:
            if j in seen:
                problems.append(f"customer {j} served twice")
            seen.add(j)
        cost += rc.cost
    if instance.max_vehicles is not None and vehicles > instance.max_vehicles:
        problems.append(f"{vehicles} vehicles, fleet limit {instance.max_vehicles}")
    if instance.objective == "cost":
        missing = sorted(set(range(1, instance.n_nodes)) - seen)
        if missing:
            problems.append(f"customers not served: {missing}")
    return RouteSetCheck(len(seen), vehicles, cost, tuple(problems))


@dataclass(frozen=True)
class RoutingOptimum:
    """The best route set of a tiny instance; ``feasible`` is False for an infeasible 'cost' one."""

    feasible: bool
    served: int
    vehicles: int
    cost: float
    routes: tuple[tuple[int, ...], ...]
    routes_enumerated: int  # feasible elementary routes tried
    margin: float  # least slack of the optimal routes (tiny: a tolerance tie)


def feasible_routes(
    instance: RoutingInstance,
) -> tuple[dict[int, tuple[float, tuple[int, ...]]], int]:
    """The cheapest feasible order of each customer set (bit mask); how many routes are feasible."""
    travel, res, arc_cost = instance.travel_time, instance.resource, instance.cost
    ready, due, service = instance.ready, instance.due, instance.service
    horizon, capacity = instance.horizon, instance.capacity
    fixed = float(instance.fixed_vehicle_cost)
    customers = range(1, instance.n_nodes)
    speeds = _Speeds.of(instance)  # None: a route's cost is the sum of its arcs
    best: dict[int, tuple[float, tuple[int, ...]]] = {}
    count = 0

    def extend(
        route: tuple[int, ...], mask: int, last: int, at: float, used: float, cost: float
    ) -> None:
        nonlocal count
        for j in customers:
            bit = 1 << (j - 1)
            if mask & bit:
                continue
            begin = max(at + service[last] + travel[last, j], ready[j])
            if begin > due[j] + slack(due[j]) or begin + service[j] > horizon + slack(horizon):
                continue  # later customers only start later
            load = used + res[last, j]
            if load > capacity + slack(capacity):
                continue  # resources are non-negative: only more is used later
            spent = cost + arc_cost[last, j]
            back = begin + service[j] + travel[j, 0]
            # the matrices' sums are the least energies: pruning on them stays exact
            extra = 0.0
            if speeds is not None and back <= horizon + slack(horizon):
                extra = speeds.extra(instance, (*route, j))
            load_back = load + res[j, 0] + extra
            if back <= horizon + slack(horizon) and load_back <= capacity + slack(capacity):
                count += 1
                total = float(spent + arc_cost[j, 0] + fixed + extra)
                if mask | bit not in best or total < best[mask | bit][0]:
                    best[mask | bit] = (total, (*route, j))
            extend((*route, j), mask | bit, j, float(begin), float(load), float(spent))

    extend((), 0, 0, float(ready[0]), 0.0, 0.0)
    return best, count


def routing_optimum(instance: RoutingInstance) -> RoutingOptimum:
    """The optimum of a tiny instance by exhaustive enumeration (see the module docstring)."""
    n = instance.n_nodes - 1
    if n > MAX_ORACLE_CUSTOMERS:
        raise ValueError(f"{n} customers: the oracle handles at most {MAX_ORACLE_CUSTOMERS}")
    routes, count = feasible_routes(instance)
    limit = n if instance.max_vehicles is None else min(n, instance.max_vehicles)
    # by_count[k][mask]: least cost of covering mask with exactly k routes, and the route
    # holding mask's lowest customer (each partition is built once, that route last)
    by_count: list[dict[int, tuple[float, int]]] = [{0: (0.0, 0)}]
    for k in range(1, limit + 1):
        previous = by_count[k - 1]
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
        by_count.append(layer)
    full = (1 << n) - 1
    if instance.objective == "cost":
        options = [(by_count[k][full][0], k) for k in range(limit + 1) if full in by_count[k]]
        if not options:
            return RoutingOptimum(False, 0, 0, math.nan, (), count, math.nan)
        cost, k = min(options)
        chosen = _rebuild(by_count, routes, full, k)
        return _optimum(instance, chosen, count)
    best: tuple[int, int, float, int] | None = None  # (-served, vehicles, cost, mask)
    for k in range(limit + 1):
        for mask, (cost, _) in by_count[k].items():
            key = (-bin(mask).count("1"), k, cost, mask)
            if best is None or key[:3] < best[:3]:
                best = key
    assert best is not None  # the empty route set is always there
    chosen = _rebuild(by_count, routes, best[3], best[1])
    return _optimum(instance, chosen, count)


def _rebuild(
    by_count: list[dict[int, tuple[float, int]]],
    routes: dict[int, tuple[float, tuple[int, ...]]],
    mask: int,
    k: int,
) -> tuple[tuple[int, ...], ...]:
    out = []
    while k > 0:
        last = by_count[k][mask][1]
        out.append(routes[last][1])
        mask ^= last
        k -= 1
    return tuple(out)


def _optimum(
    instance: RoutingInstance, chosen: tuple[tuple[int, ...], ...], count: int
) -> RoutingOptimum:
    value = check_route_set(instance, chosen)
    margin = min((check_route(instance, r).margin for r in chosen), default=math.inf)
    return RoutingOptimum(True, value.served, value.vehicles, value.cost, chosen, count, margin)


# -- clustering ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ClusteringOptimum:
    """Fewest CHs, the sum of squared distances (exact, or a lower bound) and the groups."""

    count: int
    sum_squared: float
    sum_squared_exact: bool  # False: ``sum_squared`` is a lower bound
    groups: tuple[tuple[int, ...], ...]


def enclosing_radius(points: NDArray[np.float64]) -> float:
    """Radius of the smallest circle containing the points (brute force over pairs and triples)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) <= 1:
        return 0.0
    best = math.inf
    for a, b in itertools.combinations(range(len(pts)), 2):
        centre = (pts[a] + pts[b]) / 2
        r = float(np.max(np.linalg.norm(pts - centre, axis=1)))
        best = min(best, r)
    for a, b, c in itertools.combinations(range(len(pts)), 3):
        centre = _circumcentre(pts[a], pts[b], pts[c])
        if centre is not None:
            best = min(best, float(np.max(np.linalg.norm(pts - centre, axis=1))))
    return best


def _circumcentre(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    d = 2 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    if abs(d) < 1e-12:
        return None
    sa, sb, sc = a @ a, b @ b, c @ c
    x = (sa * (b[1] - c[1]) + sb * (c[1] - a[1]) + sc * (a[1] - b[1])) / d
    y = (sa * (c[0] - b[0]) + sb * (a[0] - c[0]) + sc * (b[0] - a[0])) / d
    return np.array([x, y])


def continuous_clustering_optimum(
    sensors: NDArray[np.float64], range_m: float, capacity: int
) -> ClusteringOptimum:
    """Fewest CHs anywhere (exact); a lower bound on the squared distances at that count."""
    pts = np.asarray(sensors, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n > 12:
        raise ValueError(f"{n} sensors: the clustering oracle handles at most 12")
    fits: dict[int, float] = {}  # group mask -> squared distances to its centroid
    for mask in range(1, 1 << n):
        members = [i for i in range(n) if mask >> i & 1]
        if len(members) > capacity:
            continue
        group = pts[members]
        if enclosing_radius(group) <= range_m * (1 + 1e-9):
            fits[mask] = float(((group - group.mean(axis=0)) ** 2).sum())
    best: dict[int, tuple[int, float, int]] = {0: (0, 0.0, 0)}  # mask -> (count, sum, last group)
    for mask in range(1, 1 << n):
        low = mask & -mask
        sub = mask
        choice: tuple[int, float, int] | None = None
        while sub:
            if sub & low and sub in fits:
                count, total, _ = best[mask ^ sub]
                cand = (count + 1, total + fits[sub], sub)
                if choice is None or cand[:2] < choice[:2]:
                    choice = cand
            sub = (sub - 1) & mask
        assert choice is not None  # a single sensor always fits
        best[mask] = choice
    full = (1 << n) - 1
    groups = []
    mask = full
    while mask:
        sub = best[mask][2]
        groups.append(tuple(i for i in range(n) if sub >> i & 1))
        mask ^= sub
    count, total, _ = best[full]
    return ClusteringOptimum(count, total, False, tuple(groups))


def site_clustering_optimum(
    sensors: NDArray[np.float64], sites: NDArray[np.float64], range_m: float, capacity: int
) -> ClusteringOptimum:
    """Fewest CHs on the given sites, then least sum of squared distances (exact)."""
    from scipy.optimize import linear_sum_assignment

    pts = np.asarray(sensors, dtype=float).reshape(-1, 2)
    cand = np.asarray(sites, dtype=float).reshape(-1, 2)
    n = len(pts)
    d2 = ((pts[:, None, :] - cand[None, :, :]) ** 2).sum(axis=2)
    allowed = np.sqrt(d2) <= range_m * (1 + 1e-9)
    big = 1e6 * (1.0 + float(d2.max(initial=0.0)))
    copies = min(capacity, n)
    for k in range(1, len(cand) + 1):
        best: tuple[float, tuple[int, ...], NDArray[np.int64]] | None = None
        if k * copies < n:
            continue  # too few places for every sensor
        for chosen in itertools.combinations(range(len(cand)), k):
            if not allowed[:, chosen].any(axis=1).all():
                continue
            cols = np.repeat(np.array(chosen), copies)
            matrix = np.where(allowed[:, cols], d2[:, cols], big)
            rows, picked = linear_sum_assignment(matrix)
            if len(rows) < n or matrix[rows, picked].max() >= big:
                continue
            total = float(matrix[rows, picked].sum())
            if best is None or total < best[0]:
                best = (total, chosen, cols[picked])
        if best is not None:
            total, chosen, of_sensor = best
            groups = tuple(tuple(int(i) for i in np.flatnonzero(of_sensor == s)) for s in chosen)
            return ClusteringOptimum(k, total, True, groups)
    raise ValueError("no site subset serves every sensor")


def check_clustering(
    sensors: NDArray[np.float64],
    ch_positions: NDArray[np.float64],
    assignment: NDArray[np.int64],
    range_m: float,
    capacity: int,
    area: tuple[float, float],
) -> list[str]:
    """What is wrong with a clustering: unassigned sensors, range, capacity, CHs off the area."""
    pts = np.asarray(sensors, dtype=float).reshape(-1, 2)
    chs = np.asarray(ch_positions, dtype=float).reshape(-1, 2)
    owner = np.asarray(assignment).ravel()
    problems = []
    if len(owner) != len(pts):
        return [f"{len(owner)} assignments for {len(pts)} sensors"]
    for i, c in enumerate(owner):
        if not 0 <= c < len(chs):
            problems.append(f"sensor {i} has no CH (assigned to {int(c)})")
            continue
        d = float(np.hypot(*(pts[i] - chs[c])))
        if d > range_m * (1 + 1e-9) + 1e-6:
            problems.append(f"sensor {i} is {d:.6f} m from its CH {int(c)}, range {range_m:g} m")
    sizes = np.bincount(owner[(owner >= 0) & (owner < len(chs))], minlength=len(chs))
    for full in np.flatnonzero(sizes > capacity):
        problems.append(f"CH {int(full)} has {int(sizes[full])} members, capacity {capacity}")
    for k, (x, y) in enumerate(chs):
        if not (-1e-6 <= x <= area[0] + 1e-6 and -1e-6 <= y <= area[1] + 1e-6):
            problems.append(f"CH {k} at ({x:g}, {y:g}) lies outside the area")
    return problems


def sum_squared_distances(
    sensors: NDArray[np.float64], ch_positions: NDArray[np.float64], assignment: NDArray[np.int64]
) -> float:
    """Sum over assigned sensors of the squared distance to their CH."""
    pts = np.asarray(sensors, dtype=float).reshape(-1, 2)
    chs = np.asarray(ch_positions, dtype=float).reshape(-1, 2)
    owner = np.asarray(assignment).ravel()
    ok = (owner >= 0) & (owner < len(chs))
    return float(((pts[ok] - chs[owner[ok]]) ** 2).sum())
