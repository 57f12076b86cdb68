"""Move CH sites along fixed routes: the shortest routes with every member kept in range.

Given a clustering and routes (sequences of CH indices from the dock and back), each
routed CH c moves within the intersection of its members' discs of radius d_th (and the
area) so that the total flown distance is least, while every route keeps its deadlines
and its mission time at the UAV's speed v (equations RR.1-RR.6 of
``formulations/p2-clustering.md``):

    min  sum_legs l_e + sum_{c unrouted} ||q_c - dock||                         (RR.1)
    s.t. ||q_a(e) - q_b(e)|| <= l_e                        every leg e          (RR.2)
         ||q_c - q_s|| <= d_th                              s member of c        (RR.3)
         0 <= q_c <= (W, H)                                                      (RR.4)
         (sum of l_e up to stop i) / v + (collection up to i) <= T_i  every stop (RR.5)
         (sum of l_e of route r) / v + (collection of r) <= T_F       every route (RR.6)

a second-order cone program (cvxpy, Clarabel). Collection time above a CH does not
depend on its site, so the time rows are linear in the leg lengths. CHs on no route
move towards the dock (the same program: its terms are separate). The battery needs no
row: each route's length can only shrink (the old sites are feasible and the program
separates by route), and so does its energy.

:func:`move_along_routes` returns the new clustering only if, re-evaluated on a freshly
built routing instance, the routes are feasible and no worse in P4's order; otherwise
the old sites, with the reason in the record.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.relocation import (
    CONE_TIME_LIMIT_S,
    member_lists,
    moved_record,
    solve_cone,
)
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.objective import LexValue
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.problems.routing import RoutingInstance, evaluate_routes
from milp_uav.problems.uav import field_routing_instance
from milp_uav.quiet_imports import import_cvxpy
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario

MOVE_CHS = ("none", "dock", "routes", "dock+routes")
# the modes that run the route-aware loop
LOOP_MOVES = ("routes", "dock+routes")
DEFAULT_MOVE_CHS = "none"
# The program's limits are tightened by this share, so that its answer (exact to the
# solver's tolerance) keeps the true limits; the pull-back below handles the rest.
MARGIN = 1e-7
# Routes as CH indices (0-based positions in the clustering), dock excluded.
ChRoutes = Sequence[Sequence[int]]


def check_move_chs(
    move_chs: str,
    scenario: Scenario,
    improve_options: dict[str, object] | None = None,
    *,
    several_docks: bool = False,
) -> None:
    """Refuse, in one line, a mode not in ``MOVE_CHS`` or one the scenario cannot take;
    ``several_docks``: the caller runs the loop dock by dock (milp_uav.improve_docks)."""
    if move_chs not in MOVE_CHS:
        raise InputError(f"move CHs: {move_chs!r} not understood; use one of {', '.join(MOVE_CHS)}")
    if improve_options and move_chs not in LOOP_MOVES:
        raise InputError(
            f"move CHs: improvement options ({', '.join(improve_options)}) apply to "
            f"{' and '.join(repr(m) for m in LOOP_MOVES)} only, not to {move_chs!r}"
        )
    if move_chs in LOOP_MOVES and scenario.uav.hover_radius_m > 0:
        raise InputError(
            "move CHs along the routes: needs hover points directly above the CHs "
            f"(uav.hover_radius_m = 0, not {scenario.uav.hover_radius_m:g})"
        )
    if move_chs in LOOP_MOVES and not several_docks:
        refuse_several_docks("move CHs along the routes", scenario.field.n_docks)


def refuse_several_docks(step: str, n_docks: int) -> None:
    """One line for a step that moves CHs along routes of one dock only (the routes'
    lengths and times are measured from it)."""
    if n_docks > 1:
        raise InputError(
            f"{step}: plans from one dock only; the scenario has {n_docks} docks "
            "(use --move-chs none or dock)"
        )


@dataclass(frozen=True)
class RouteTimes:
    """What the time rows need: per CH its collection time and latest end of collection
    (its deadline), the mission time T_F and the UAV's speed (s, m/s)."""

    service_s: NDArray[np.float64]
    latest_completion_s: NDArray[np.float64]
    horizon_s: float
    speed_mps: float


@dataclass(frozen=True)
class SiteRegion:
    """Where each CH may lie: within ``range_m`` of each member, inside the area."""

    sensors: NDArray[np.float64]
    clustering: Clustering
    range_m: float
    area: tuple[float, float]

    def contains(self, c: int, point: NDArray[np.float64]) -> bool:
        members = self.sensors[self.clustering.members(c)]
        far = float(np.max(np.linalg.norm(members - point, axis=1))) if len(members) else 0.0
        x, y = float(point[0]), float(point[1])
        return far <= self.range_m and 0 <= x <= self.area[0] and 0 <= y <= self.area[1]


@dataclass(frozen=True)
class _Legs:
    """Every leg of the routes as a linear map of the sites: its vector is S q + offset."""

    select: NDArray[np.float64]  # (n_legs, K): +1 at the leg's end CH, -1 at its start
    offset: NDArray[np.float64]  # (n_legs, 2): the dock's part of the leg vector
    upto: NDArray[np.float64]  # (n_stops, n_legs): legs flown up to each stop
    whole: NDArray[np.float64]  # (n_routes, n_legs): legs of each route
    stops: NDArray[np.int64]  # CH of each stop
    collected_s: NDArray[np.float64]  # collection time up to and including each stop
    route_service_s: NDArray[np.float64]  # collection time of each route


def _legs(
    routes: ChRoutes, n_chs: int, dock: NDArray[np.float64], service: NDArray[np.float64]
) -> _Legs:
    flying = [[int(c) for c in r] for r in routes if len(r)]
    n_legs = sum(len(r) + 1 for r in flying)
    n_stops = sum(len(r) for r in flying)
    select = np.zeros((n_legs, n_chs))
    offset = np.zeros((n_legs, 2))
    upto = np.zeros((n_stops, n_legs))
    whole = np.zeros((len(flying), n_legs))
    collected = np.zeros(n_stops)
    e = s = 0
    for r, chs in enumerate(flying):
        first, spent = e, 0.0
        for i in range(len(chs) + 1):
            if i < len(chs):
                select[e, chs[i]] += 1.0
            else:
                offset[e] += dock
            if i > 0:
                select[e, chs[i - 1]] -= 1.0
            else:
                offset[e] -= dock
            if i < len(chs):
                spent += float(service[chs[i]])
                upto[s, first : e + 1] = 1.0
                collected[s] = spent
                s += 1
            e += 1
        whole[r, first:e] = 1.0
    stops = np.array([c for r in flying for c in r], dtype=np.int64)
    route_service = np.array([float(np.sum(service[r])) for r in flying])
    return _Legs(select, offset, upto, whole, stops, collected, route_service)


def route_lengths(
    positions: NDArray[np.float64], routes: ChRoutes, dock: tuple[float, float]
) -> NDArray[np.float64]:
    """Flown distance of each non-empty route over the given sites, m."""
    legs = _legs(routes, len(positions), np.asarray(dock, dtype=float), np.zeros(len(positions)))
    return np.asarray(legs.whole @ _leg_lengths(legs, positions), dtype=float)


def _leg_lengths(legs: _Legs, positions: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(np.linalg.norm(legs.select @ positions + legs.offset, axis=1), dtype=float)


def _times_kept(legs: _Legs, positions: NDArray[np.float64], times: RouteTimes) -> bool:
    """Every stop's deadline (RR.5) and every route's T_F (RR.6), without tolerance."""
    lengths = _leg_lengths(legs, positions)
    at_stop = legs.upto @ lengths / times.speed_mps + legs.collected_s
    back = legs.whole @ lengths / times.speed_mps + legs.route_service_s
    return bool(
        np.all(at_stop <= times.latest_completion_s[legs.stops]) and np.all(back <= times.horizon_s)
    )


def relocate_along_routes(
    region: SiteRegion,
    routes: ChRoutes,
    dock: tuple[float, float],
    times: RouteTimes,
    time_limit_s: float = CONE_TIME_LIMIT_S,
) -> NDArray[np.float64]:
    """The sites of the cone program RR.1-RR.6; CHs on no route move towards the dock.

    Each route's part of the answer is pulled back along the segment from its old sites
    (feasible, and the set is convex) by bisection wherever it breaks a constraint by
    round-off. Raises InputError if the solver fails.
    """
    cp = import_cvxpy()
    old = region.clustering.ch_positions
    k = len(old)
    d = np.asarray(dock, dtype=float)
    if k == 0:
        return old.copy()
    legs = _legs(routes, k, d, times.service_s)
    idle = np.setdiff1d(np.arange(k), legs.stops)
    # [snippet rr-program]
    q = cp.Variable((k, 2))
    cons = [q >= 0, q[:, 0] <= region.area[0], q[:, 1] <= region.area[1]]  # RR.4
    for c, index in enumerate(member_lists(region.clustering)):  # RR.3
        members = region.sensors[index]
        if len(members):
            row = cp.reshape(q[c], (1, 2), order="C")
            cons.append(cp.norm(members - row, 2, axis=1) <= region.range_m * (1 - MARGIN))
    objective = 0
    if len(legs.stops):
        length = cp.Variable(len(legs.select))
        v = times.speed_mps
        cons += [
            cp.norm(legs.select @ q + legs.offset, 2, axis=1) <= length,  # RR.2
            # RR.5, then RR.6
            legs.upto @ length / v
            <= times.latest_completion_s[legs.stops] * (1 - MARGIN) - legs.collected_s,
            legs.whole @ length / v <= times.horizon_s * (1 - MARGIN) - legs.route_service_s,
        ]
        objective = objective + cp.sum(length)
    if len(idle):
        objective = objective + cp.sum(cp.norm(q[idle, :] - d[None, :], 2, axis=1))
    problem = cp.Problem(cp.Minimize(objective), cons)  # RR.1
    # [end snippet]
    try:
        solve_cone(problem, max(float(time_limit_s), 0.1))
    except cp.error.SolverError as err:  # pragma: no cover - solver failure
        raise InputError(f"CH move along the routes: Clarabel failed: {err}") from None
    if problem.status not in ("optimal", "optimal_inaccurate") or q.value is None:
        raise InputError(
            f"CH move along the routes: the cone program ended with status {problem.status}"
        )
    return _pull_back(region, np.asarray(q.value, dtype=float), routes, d, times)


def _pull_back(
    region: SiteRegion,
    new: NDArray[np.float64],
    routes: ChRoutes,
    dock: NDArray[np.float64],
    times: RouteTimes,
) -> NDArray[np.float64]:
    """Each route's sites (and each idle CH) at the largest feasible step from the old ones."""
    old = region.clustering.ch_positions
    out = old.copy()
    groups = [[int(c) for c in r] for r in routes if len(r)]
    routed = {c for g in groups for c in g}
    groups += [[c] for c in range(len(old)) if c not in routed]
    for group in groups:
        on_route = group[0] in routed
        legs = _legs([group] if on_route else [], len(old), dock, times.service_s)

        def ok(step: float, group: list[int] = group, legs: _Legs = legs) -> bool:
            trial = out.copy()
            trial[group] = old[group] + step * (new[group] - old[group])
            inside = all(region.contains(c, trial[c]) for c in group)
            return inside and (not len(legs.stops) or _times_kept(legs, trial, times))

        if ok(1.0):
            out[group] = new[group]
            continue
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        out[group] = old[group] + lo * (new[group] - old[group])
    return out


@dataclass(frozen=True)
class RouteMove:
    """The outcome of :func:`move_along_routes`: the clustering to use and what happened.

    ``before`` and ``after`` are the routes' values in P4's order on the old and the new
    sites (``after`` is None when the program failed); ``clustering`` has the new sites
    only when ``accepted``.
    """

    clustering: Clustering
    accepted: bool
    message: str
    before: LexValue
    after: LexValue | None
    distance_before_m: float
    distance_after_m: float


def route_times(instance: RoutingInstance, speed_mps: float) -> RouteTimes:
    """The time data of a UAV routing instance (node j = CH j - 1), per CH."""
    service = np.asarray(instance.service[1:], dtype=float)
    return RouteTimes(
        service_s=service,
        latest_completion_s=np.asarray(instance.due[1:], dtype=float) + service,
        horizon_s=float(instance.horizon),
        speed_mps=float(speed_mps),
    )


def lex_value(instance: RoutingInstance, node_routes: ChRoutes) -> tuple[LexValue, bool]:
    """Routes (instance nodes) in P4's order, re-evaluated; and whether they are feasible."""
    value = evaluate_routes(instance, [tuple(int(j) for j in r) for r in node_routes if len(r)])
    return LexValue.of(value.served, value.vehicles, value.cost), value.feasible


def move_along_routes(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    routes: ChRoutes,
    time_limit_s: float = CONE_TIME_LIMIT_S,
) -> RouteMove:
    """Move the routed CHs to shorten their routes (RR.1-RR.6), the others towards the dock.

    ``routes`` hold CH indices (0-based). The move is kept only if the same routes,
    re-evaluated on a routing instance built afresh from the new sites, are feasible and
    no worse in P4's order than on the old ones; the clustering's record says what moved
    and by how much, or why nothing did.
    """
    if scenario.uav.hover_radius_m > 0:
        raise InputError(
            "move CHs along the routes: needs hover points directly above the CHs "
            f"(uav.hover_radius_m = 0, not {scenario.uav.hover_radius_m:g})"
        )
    refuse_several_docks("move CHs along the routes", field.n_docks)
    stops = [int(c) for r in routes for c in r]
    if any(not 0 <= c < clustering.n_chs for c in stops) or len(set(stops)) < len(stops):
        raise InputError(
            f"move CHs along the routes: routes must visit distinct CHs 0..{clustering.n_chs - 1}"
        )
    started = time.perf_counter()
    sensors = np.asarray(field.sensors, dtype=float)
    node_routes = [[int(c) + 1 for c in r] for r in routes if len(r)]
    old_instance = field_routing_instance(scenario, field, clustering)
    before, _ = lex_value(old_instance, node_routes)
    region = SiteRegion(
        sensors, clustering, scenario.cluster.range_m, (field.width_m, field.height_m)
    )
    times = route_times(old_instance, scenario.uav.speed_mps)
    distance_before = float(route_lengths(clustering.ch_positions, routes, field.dock).sum())
    try:
        moved = relocate_along_routes(region, routes, field.dock, times, time_limit_s)
    except InputError as err:
        return _kept(clustering, str(err), before, None, distance_before, started)
    candidate = Clustering(moved, clustering.assignment, clustering.method, clustering.info)
    after, feasible = lex_value(field_routing_instance(scenario, field, candidate), node_routes)
    distance_after = float(route_lengths(moved, routes, field.dock).sum())
    if not feasible or before.better_than(after):
        why = "infeasible on the re-built instance" if not feasible else "worse in P4's order"
        return _kept(clustering, f"new sites {why}", before, after, distance_before, started)
    record = moved_record(
        clustering,
        moved,
        "routes",
        time.perf_counter() - started,
        sensors,
        route_distance_before_m=distance_before,
        route_distance_after_m=distance_after,
    )
    result = Clustering(moved, clustering.assignment, clustering.method, record)
    message = f"routes shortened by {max(distance_before - distance_after, 0.0):.1f} m"
    return RouteMove(result, True, message, before, after, distance_before, distance_after)


def _kept(
    clustering: Clustering,
    why: str,
    before: LexValue,
    after: LexValue | None,
    distance_m: float,
    started: float,
) -> RouteMove:
    """The old sites, with the reason the move was refused in the record."""
    info = clustering.info
    details = dict(info.details) if info else {}
    details.update({"moved_chs": "none", "move_refused": why})
    record = (
        dataclasses.replace(info, details=details)
        if info is not None
        else SolveInfo(
            clustering.method,
            Termination.COMPLETED,
            SolutionStatus.FEASIBLE,
            runtime_s=time.perf_counter() - started,
            details=details,
        )
    )
    kept = Clustering(clustering.ch_positions, clustering.assignment, clustering.method, record)
    return RouteMove(kept, False, f"sites kept: {why}", before, after, distance_m, distance_m)


def route_sites(
    region: SiteRegion,
    chs: Sequence[int],
    dock: tuple[float, float],
    times: RouteTimes,
    time_limit_s: float = CONE_TIME_LIMIT_S,
) -> NDArray[np.float64] | None:
    """Sites of the CHs ``chs`` flown as one route in that order, shortest (RR.1-RR.6 on
    that route alone, the other CHs untouched); None if no sites keep its limits."""
    chs = [int(c) for c in chs]
    local = np.full(region.clustering.n_sensors, UNASSIGNED, dtype=np.int64)
    for i, c in enumerate(chs):
        local[region.clustering.members(c)] = i
    sub = Clustering(region.clustering.ch_positions[chs], local, region.clustering.method)
    sub_times = RouteTimes(
        times.service_s[chs], times.latest_completion_s[chs], times.horizon_s, times.speed_mps
    )
    sub_region = SiteRegion(region.sensors, sub, region.range_m, region.area)
    try:
        sites = relocate_along_routes(
            sub_region, [list(range(len(chs)))], dock, sub_times, time_limit_s
        )
    except InputError:
        return None
    legs = _legs([list(range(len(chs)))], len(chs), np.asarray(dock, float), sub_times.service_s)
    inside = all(sub_region.contains(i, sites[i]) for i in range(len(chs)))
    return sites if inside and _times_kept(legs, sites, sub_times) else None
