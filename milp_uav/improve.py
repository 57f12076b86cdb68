"""Route-aware clustering: cluster, route, move the CH sites along the routes, re-route, ...

A monotone local search over CH sites (members fixed). Each round moves every routed CH
within its members' range to shorten its route (the cone program of
:mod:`milp_uav.clustering.route_relocation`; CHs on no route move towards the dock), keeps
the move only if the same routes, re-evaluated on an instance built afresh, are feasible
and no worse in P4's order, then re-routes the moved sites (warm-started from those
routes) and keeps the better of the two route sets. With ``merge``, a round also tries
one UAV fewer: two routes flown as one, or else one route's CHs inserted into the
others, the receiving routes' sites moved to fit (formulations/p2-route-relocation.md).
With ``regroup``, a round in which none of that improved the plan solves the joint model
of :mod:`milp_uav.joint` over the sensors of two routes, or else three (their CH sites,
members and routes chosen afresh, fewest UAVs then least energy), for the groups holding
at most :data:`REGROUP_MAX_SENSORS` sensors: the members and the number of CHs can change.
The loop stops at the first round that does not improve the plan lexicographically
(more sensors served, else fewer UAVs, else less energy by more than ``min_gain``), at
``max_rounds``, or when the wall-time budget runs out. Every plan is re-evaluated with
:func:`~milp_uav.problems.routing.evaluate_routes`, and the plan returned is never worse
than the first one.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from milp_uav.clustering.relocation import moved_record
from milp_uav.clustering.route_relocation import (
    RouteTimes,
    SiteRegion,
    move_along_routes,
    refuse_several_docks,
    route_lengths,
    route_sites,
    route_times,
)
from milp_uav.defaults import DEFAULT_ROUTER
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.objective import LexValue
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.routing import RoutingInstance, evaluate_routes
from milp_uav.problems.uav import field_routing_instance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing import route
from milp_uav.routing.base import RoutingSolution
from milp_uav.scenario import Scenario
from milp_uav.work import note_cap_hit

DEFAULT_MAX_ROUNDS = 10
DEFAULT_BUDGET_S = 120.0
# A round improves the plan only if it saves more than this share of the energy
# (or serves more CHs, or flies fewer UAVs): smaller gains are the cone solver's noise.
DEFAULT_MIN_GAIN = 1e-6
# No cone program may run beyond this, whatever the budget left.
MOVE_TIME_LIMIT_S = 30.0
# Emptying a route: the routes tried (least collection time first) and, per CH, the
# cheapest insertion places whose cone program is solved (each one takes 0.05-0.2 s).
ROUTES_EMPTIED = 3
INSERTIONS_TRIED = 4
# Regrouping two routes, or else three: the joint model is exact but grows fast with the
# sensors (15 sensors and 104-128 sites took 1.6-17.6 s, benchmarks/route_aware); groups
# holding more are not tried.
REGROUP_SIZES = (2, 3)
REGROUP_MAX_SENSORS = 24
REGROUP_TIME_LIMIT_S = 20.0


@dataclass(frozen=True)
class Round:
    """One round of the loop: the plan kept after it (CHs served, UAVs, energy), its time.

    ``candidate`` is what the round found (None if it found nothing), ``improved`` whether
    that became the plan, ``note`` what happened; ``sensors_served`` is what the loop
    ranks by (regrouping changes the number of CHs).
    """

    round: int
    served: int
    uavs: int
    energy_j: float
    elapsed_s: float
    improved: bool
    note: str
    candidate: LexValue | None = None
    sensors_served: int = 0

    @property
    def value(self) -> LexValue:
        return LexValue.of(self.served, self.uavs, self.energy_j)

    @property
    def ranked(self) -> LexValue:
        """The value the loop ranks plans by: sensors served, UAVs, energy."""
        return LexValue.of(self.sensors_served, self.uavs, self.energy_j)

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "candidate"}
        out["energy_j"] = float(self.energy_j)
        if self.candidate is not None:
            c = self.candidate
            out["candidate"] = {"served": c.served, "uavs": c.uavs, "energy_j": float(c.energy_j)}
        return out


@dataclass(frozen=True)
class ImprovedPlan:
    """The best plan the loop found: sites, routing instance and routes, and its history."""

    clustering: Clustering
    instance: RoutingInstance
    solution: RoutingSolution
    history: tuple[Round, ...]
    stopped: str

    @property
    def start(self) -> LexValue:
        return self.history[0].value

    @property
    def best(self) -> LexValue:
        return self.solution.lex


@dataclass
class _Plan:
    clustering: Clustering
    instance: RoutingInstance
    solution: RoutingSolution


@dataclass(frozen=True)
class _Budget:
    started: float
    budget_s: float
    routing_time_limit_s: float | None

    def left(self) -> float:
        return self.budget_s - (time.perf_counter() - self.started)

    def routing_limit(self) -> float:
        left = max(self.left(), 0.1)
        limit = self.routing_time_limit_s
        return left if limit is None else min(limit, left)


def plan_value(clustering: Clustering, solution: RoutingSolution) -> LexValue:
    """Plans of different CHs in P4's order: sensors served (not CHs: their number is the
    clustering's, which regrouping changes), then UAVs, then energy."""
    served = {j - 1 for r in solution.routes for j in r}
    sensors = sum(len(clustering.members(c)) for c in served)
    return LexValue.of(sensors, solution.value.vehicles, float(solution.value.cost))


def _value(plan: _Plan) -> LexValue:
    return plan_value(plan.clustering, plan.solution)


def ch_routes(solution: RoutingSolution) -> list[list[int]]:
    """A UAV solution's routes as CH indices (node j is CH j - 1)."""
    return [[int(j) - 1 for j in r] for r in solution.routes]


def improve_plan(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    router: str = DEFAULT_ROUTER,
    *,
    routing_time_limit_s: float | None = None,
    routing_options: dict[str, Any] | None = None,
    max_rounds: int = DEFAULT_MAX_ROUNDS,
    budget_s: float = DEFAULT_BUDGET_S,
    min_gain: float = DEFAULT_MIN_GAIN,
    merge: bool = True,
    regroup: bool = True,
    initial: RoutingSolution | None = None,
) -> ImprovedPlan:
    """Route the clustering with ``router``, then move and re-route while the plan improves.

    ``routing_time_limit_s`` bounds each routing (within what the budget leaves);
    ``budget_s`` bounds the whole loop, the first routing included (a routing under way
    stops at it, the plan so far is kept); ``merge`` also tries, each round, to fly two
    routes as one with their CHs moved to fit (one UAV fewer); ``regroup`` lets a round
    that found nothing else re-plan two routes' sensors jointly (see the module);
    ``initial`` replaces the first routing.
    """
    _validate(max_rounds, budget_s, min_gain)
    if scenario.uav.hover_radius_m > 0:
        raise InputError(
            "improvement loop: needs hover points directly above the CHs "
            f"(uav.hover_radius_m = 0, not {scenario.uav.hover_radius_m:g})"
        )
    refuse_several_docks("improvement loop", field.n_docks)
    clock = _Budget(time.perf_counter(), budget_s, routing_time_limit_s)
    options = dict(routing_options or {})
    instance = field_routing_instance(scenario, field, clustering)
    if initial is None:
        initial = route(instance, router, time_limit_s=clock.routing_limit(), **options)
    else:
        initial = RoutingSolution.of(instance, initial.routes, initial.info)
    plan = _Plan(clustering, instance, initial)
    history = [_round(0, plan, clock, True, f"routed by {router}")]
    stopped = f"{max_rounds} rounds done"
    if not initial.value.feasible:
        stopped = "the first routes are infeasible on the exact model"
    for k in range(1, max_rounds + 1):
        if not initial.value.feasible:
            break
        if clock.left() <= 0:
            stopped = f"the budget of {budget_s:g} s ran out"
            note_cap_hit("route-aware loop")
            break
        found, note = _one_round(scenario, field, plan, router, options, clock, merge)
        improved = found is not None and _value(found).better_than(
            _value(plan), energy_rel_tol=min_gain
        )
        if regroup and not improved and clock.left() > 0:
            grouped, group_note = _regrouped(
                scenario, field, plan, router, options, clock, min_gain
            )
            note = f"{note}; {group_note}"
            if grouped is not None and _value(grouped).better_than(
                _value(plan), energy_rel_tol=min_gain
            ):
                found, improved = grouped, True
        if improved and found is not None:
            plan = found
        candidate = found.solution.lex if found is not None else None
        history.append(_round(k, plan, clock, improved, note, candidate))
        if not improved:
            stopped = f"round {k} did not improve the plan ({note})"
            break
    return _finish(scenario, field, clustering, plan, history, stopped, clock)


def _validate(max_rounds: int, budget_s: float, min_gain: float) -> None:
    if isinstance(max_rounds, bool) or not isinstance(max_rounds, int) or max_rounds < 0:
        raise InputError(f"improvement rounds: expected an integer >= 0, got {max_rounds!r}")
    if not (isinstance(budget_s, int | float) and math.isfinite(budget_s) and budget_s > 0):
        raise InputError(f"improvement budget: expected a number of seconds > 0, got {budget_s!r}")
    if not (isinstance(min_gain, int | float) and 0 <= min_gain < 1):
        raise InputError(f"improvement min_gain: expected a share in [0, 1), got {min_gain!r}")


def _one_round(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
    merge: bool,
) -> tuple[_Plan | None, str]:
    """The sites moved along the routes and re-routed, then (``merge``) two routes joined
    into one; the best plan found, or None."""
    along, note = _moved_along(scenario, field, plan, router, options, clock)
    if not merge or clock.left() <= 0:
        return along, note
    improved = along is not None and _value(along).better_than(_value(plan))
    base = along if along is not None and improved else plan
    merged, merge_note = _merged(scenario, field, base, router, options, clock)
    if merged is None and clock.left() > 0:
        merged, empty_note = _emptied(scenario, field, base, router, options, clock)
        merge_note = f"{merge_note}; {empty_note}"
    note = f"{note}; {merge_note}"
    if merged is not None and (along is None or _value(merged).better_than(_value(along))):
        return merged, note
    return along, note


def _moved_along(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
) -> tuple[_Plan | None, str]:
    """Move the sites along the plan's routes, re-route them; the better plan, or None."""
    limit = min(MOVE_TIME_LIMIT_S, max(clock.left(), 0.1))
    move = move_along_routes(scenario, field, plan.clustering, ch_routes(plan.solution), limit)
    if not move.accepted:
        return None, move.message
    instance = field_routing_instance(scenario, field, move.clustering)
    kept_info = SolveInfo(
        f"{plan.solution.info.method}, CHs moved along its routes",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        runtime_s=plan.solution.info.runtime_s,
        message="the previous routes over the moved CH sites",
    )
    kept = RoutingSolution.of(instance, plan.solution.routes, kept_info)
    kept = dataclasses.replace(kept, info=dataclasses.replace(kept_info, objective=kept.value.cost))
    best, note = _rerouted(instance, kept, router, options, clock)
    return _Plan(move.clustering, instance, best), move.message + note


def _rerouted(
    instance: RoutingInstance,
    kept: RoutingSolution,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
) -> tuple[RoutingSolution, str]:
    """The router's routes over the instance if no worse than ``kept`` (its warm start)."""
    if clock.left() <= 0:
        return kept, "; routes kept"
    again = route(instance, router, time_limit_s=clock.routing_limit(), warm_start=kept, **options)
    # as good is enough: the router's record (a proof, a bound) then holds for the plan
    if again.value.feasible and not kept.lex.better_than(again.lex, energy_rel_tol=0.0):
        return again, f"; re-routed by {router}"
    return kept, "; routes kept"


def _merged(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
) -> tuple[_Plan | None, str]:
    """One UAV fewer: two routes flown as one, their CHs moved to make it fit (RR.1-RR.6
    on the joined route); the least-energy such plan, re-routed. None if no pair fits."""
    routes = ch_routes(plan.solution)
    if len(routes) < 2:
        return None, "one route: nothing to merge"
    region = SiteRegion(
        np.asarray(field.sensors, dtype=float),
        plan.clustering,
        scenario.cluster.range_m,
        (field.width_m, field.height_m),
    )
    times = route_times(plan.instance, scenario.uav.speed_mps)
    best: _Plan | None = None
    for a, b in _merge_pairs(routes, times):
        if clock.left() <= 0:
            break
        joined = routes[a] + routes[b]
        limit = min(MOVE_TIME_LIMIT_S, max(clock.left(), 0.1))
        sites = route_sites(region, joined, field.dock, times, limit)
        if sites is None:
            continue
        positions = plan.clustering.ch_positions.copy()
        positions[joined] = sites
        others = [r for k, r in enumerate(routes) if k not in (a, b)]
        found = _moved_plan(
            scenario,
            field,
            plan,
            positions,
            [*others, joined],
            "routes merged, CHs moved",
            f"routes {a} and {b} flown as one, their CHs moved to fit",
        )
        if found.solution.value.feasible and (
            best is None or _value(found).better_than(_value(best))
        ):
            best = found
    if best is None:
        return None, "no two routes fit into one"
    solution, note = _rerouted(best.instance, best.solution, router, options, clock)
    return _Plan(best.clustering, best.instance, solution), "two routes merged" + note


def _moved_plan(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    positions: Any,
    routes: list[list[int]],
    method: str,
    message: str,
) -> _Plan:
    """The plan's clustering with its CHs at ``positions``, flown by ``routes`` (CH
    indices), evaluated on an instance built afresh; its record says what was done."""
    c = plan.clustering
    moved = Clustering(positions, c.assignment, c.method, c.info)
    instance = field_routing_instance(scenario, field, moved)
    info = SolveInfo(method, Termination.COMPLETED, SolutionStatus.FEASIBLE, message=message)
    found = RoutingSolution.of(instance, [tuple(j + 1 for j in r) for r in routes], info)
    info = dataclasses.replace(info, objective=found.value.cost)
    return _Plan(moved, instance, dataclasses.replace(found, info=info))


def _emptied(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
) -> tuple[_Plan | None, str]:
    """One UAV fewer: one route's CHs inserted, one at a time, into the other routes, each
    receiving route's CHs moved to make it fit (RR.1-RR.6 on it); the routes with the least
    collection time are tried first, each CH at the :data:`INSERTIONS_TRIED` cheapest
    places (added length over the current sites). The first such plan that is feasible
    on the exact model (battery too), re-routed; None if no route can be emptied."""
    routes = ch_routes(plan.solution)
    if len(routes) < 2:
        return None, "one route: nothing to empty"
    sensors = np.asarray(field.sensors, dtype=float)
    area = (field.width_m, field.height_m)
    times = route_times(plan.instance, scenario.uav.speed_mps)
    service = [float(times.service_s[r].sum()) for r in routes]
    for emptied in sorted(range(len(routes)), key=lambda k: (service[k], k))[:ROUTES_EMPTIED]:
        positions = plan.clustering.ch_positions.copy()
        others = [list(r) for k, r in enumerate(routes) if k != emptied]
        for c in routes[emptied]:
            if clock.left() <= 0:
                return None, "no route emptied in the time left"
            sites = Clustering(positions, plan.clustering.assignment, plan.clustering.method)
            region = SiteRegion(sensors, sites, scenario.cluster.range_m, area)
            placed = _insert(region, others, c, field.dock, times, clock)
            if placed is None:
                break
            q, route_chs, new_sites = placed
            others[q] = route_chs
            positions[route_chs] = new_sites
        else:
            found = _moved_plan(
                scenario,
                field,
                plan,
                positions,
                others,
                "route emptied, CHs moved",
                f"route {emptied}'s CHs flown by the other routes, their CHs moved to fit",
            )
            if not found.solution.value.feasible:
                continue
            solution, note = _rerouted(found.instance, found.solution, router, options, clock)
            kept = _Plan(found.clustering, found.instance, solution)
            return kept, f"route {emptied} emptied" + note
    return None, "no route's CHs fit into the others"


def _insert(
    region: SiteRegion,
    routes: list[list[int]],
    c: int,
    dock: tuple[float, float],
    times: RouteTimes,
    clock: _Budget,
) -> tuple[int, list[int], Any] | None:
    """CH ``c`` put into one of ``routes`` at one of its cheapest places with that route's
    sites moved to fit: (route, its CHs, their sites), or None."""
    positions = region.clustering.ch_positions
    lengths = route_lengths(positions, routes, dock)
    places = []
    for q, chs in enumerate(routes):
        if float(times.service_s[chs].sum() + times.service_s[c]) >= times.horizon_s:
            continue
        for at in range(len(chs) + 1):
            longer = [*chs[:at], c, *chs[at:]]
            added = float(route_lengths(positions, [longer], dock)[0]) - float(lengths[q])
            places.append((added, q, at, longer))
    for _added, q, _at, longer in sorted(places, key=lambda p: p[:3])[:INSERTIONS_TRIED]:
        if clock.left() <= 0:
            return None
        limit = min(MOVE_TIME_LIMIT_S, max(clock.left(), 0.1))
        sites = route_sites(region, longer, dock, times, limit)
        if sites is not None:
            return q, longer, sites
    return None


def _merge_pairs(routes: list[list[int]], times: RouteTimes) -> list[tuple[int, int]]:
    """Ordered pairs of routes worth joining: their collections alone fit in T_F; the
    pairs with the least collection time first."""
    service = [float(times.service_s[r].sum()) for r in routes]
    pairs = [
        (a, b)
        for a in range(len(routes))
        for b in range(len(routes))
        if a != b and service[a] + service[b] < times.horizon_s
    ]
    return sorted(pairs, key=lambda p: service[p[0]] + service[p[1]])


def _regrouped(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    router: str,
    options: dict[str, Any],
    clock: _Budget,
    min_gain: float,
) -> tuple[_Plan | None, str]:
    """The sensors of two routes, or else three, re-planned by the joint model (sites,
    members and routes at once, over a grid of step d_th / 2, the sensors and the routes'
    own sites); within a size, the groups with the least collection time first (those
    likeliest to fit fewer UAVs). The first group that flies fewer UAVs or saves more
    than ``min_gain`` of its energy, re-routed; None if no group of at most
    :data:`REGROUP_MAX_SENSORS` sensors gains."""
    from milp_uav.joint import candidate_sites, find_joint_plan

    if field.packets is not None or field.deadlines_s is not None:
        return None, "not regrouped: the field's per-sensor packets or deadlines"
    routes = ch_routes(plan.solution)
    if len(routes) < 2:
        return None, "one route: nothing to regroup"
    members = [plan.clustering.members(c) for c in range(plan.clustering.n_chs)]
    held = [np.concatenate([members[c] for c in r]) for r in routes]
    energy = [float(evaluate_routes(plan.instance, [tuple(c + 1 for c in r)]).cost) for r in routes]
    times = route_times(plan.instance, scenario.uav.speed_mps)
    service = [float(times.service_s[r].sum()) for r in routes]
    groups = [
        sorted(
            (
                g
                for g in itertools.combinations(range(len(routes)), size)
                if sum(len(held[k]) for k in g) <= REGROUP_MAX_SENSORS
            ),
            key=lambda g: (sum(service[k] for k in g), g),
        )
        for size in REGROUP_SIZES
    ]
    listed = sum(len(g) for g in groups)
    if not listed:
        return None, f"no two routes hold at most {REGROUP_MAX_SENSORS} sensors: not regrouped"
    step = scenario.cluster.range_m / 2
    tried = 0
    for group in itertools.chain.from_iterable(groups):
        if clock.left() <= 0:
            break
        tried += 1
        chs = [routes[k] for k in group]
        sensors = np.sort(np.concatenate([held[k] for k in group]))
        part = SensorField(field.sensors[sensors], field.width_m, field.height_m, field.docks)
        own = plan.clustering.ch_positions[[c for r in chs for c in r]]
        sites = candidate_sites(scenario, part, step, own)
        start = _joint_start(plan.clustering, chs, sensors, sites)
        limit = min(REGROUP_TIME_LIMIT_S, max(clock.left(), 0.1))
        joint, _why = find_joint_plan(scenario, part, sites, time_limit_s=limit, start=start)
        before = LexValue.of(0, len(group), sum(energy[k] for k in group))
        if joint is None or not LexValue.of(0, joint.uavs, joint.energy_j).better_than(
            before, energy_rel_tol=min_gain
        ):
            continue
        found = _replaced(scenario, field, plan, routes, group, sensors, joint)
        if not found.solution.value.feasible:
            continue
        solution, note = _rerouted(found.instance, found.solution, router, options, clock)
        regrouped = f"routes {_listed(group)} regrouped ({tried} of {listed} groups tried)"
        return _Plan(found.clustering, found.instance, solution), regrouped + note
    return None, f"no group of routes regrouped better ({tried} of {listed} tried)"


def _listed(group: tuple[int, ...]) -> str:
    """0 and 1; 0, 1 and 3."""
    names = [str(k) for k in group]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _joint_start(clustering: Clustering, routes: list[list[int]], sensors: Any, sites: Any) -> Any:
    """The routes' own plan as a start of the joint model over ``sites`` (which hold their
    CH sites), or None if a site is not among them."""
    from milp_uav.joint import JointStart

    chs = [c for r in routes for c in r]
    gaps = np.linalg.norm(sites[None, :, :] - clustering.ch_positions[chs][:, None, :], axis=2)
    if not np.all(gaps.min(axis=1) <= 1e-6):
        return None
    site = dict(zip(chs, (int(j) for j in gaps.argmin(axis=1)), strict=True))
    return JointStart(
        tuple(tuple(site[c] for c in r) for r in routes),
        tuple(site[int(clustering.assignment[i])] for i in sensors),
    )


def _replaced(
    scenario: Scenario,
    field: SensorField,
    plan: _Plan,
    routes: list[list[int]],
    group: tuple[int, ...],
    sensors: Any,
    joint: Any,
) -> _Plan:
    """The plan with the CHs of the routes ``group`` replaced by the joint plan's over
    ``sensors`` (its sites, members and routes), evaluated on an instance built afresh."""
    c = plan.clustering
    dropped = {ch for k in group for ch in routes[k]}
    kept = [ch for ch in range(c.n_chs) if ch not in dropped]
    index = {ch: k for k, ch in enumerate(kept)}
    assignment = np.array([index.get(int(ch), -1) for ch in c.assignment], dtype=np.int64)
    assignment[sensors] = len(kept) + joint.clustering.assignment
    positions = np.vstack([c.ch_positions[kept], joint.clustering.ch_positions])
    moved = Clustering(positions, assignment, c.method, c.info)
    others = [[index[ch] for ch in r] for k, r in enumerate(routes) if k not in group]
    new = [[len(kept) + ch for ch in r] for r in joint.routes]
    instance = field_routing_instance(scenario, field, moved)
    message = f"the sensors of routes {_listed(group)} re-planned by the joint model"
    info = SolveInfo(
        "routes regrouped", Termination.COMPLETED, SolutionStatus.FEASIBLE, message=message
    )
    found = RoutingSolution.of(instance, [tuple(j + 1 for j in r) for r in others + new], info)
    info = dataclasses.replace(info, objective=found.value.cost)
    return _Plan(moved, instance, dataclasses.replace(found, info=info))


def _round(
    k: int,
    plan: _Plan,
    clock: _Budget,
    improved: bool,
    note: str,
    candidate: LexValue | None = None,
) -> Round:
    value = plan.solution.value
    elapsed = time.perf_counter() - clock.started
    sensors = _value(plan).served
    return Round(
        k,
        value.served,
        value.vehicles,
        float(value.cost),
        elapsed,
        bool(improved),
        note,
        candidate,
        sensors,
    )


def loop_mode(start: Clustering) -> str:
    """'routes', or 'dock+routes' when the start had moved towards the dock (the distances
    in the record are then from there)."""
    before = start.info.details.get("moved_chs", "none") if start.info else "none"
    return "dock+routes" if before == "dock" else "routes"


def _finish(
    scenario: Scenario,
    field: SensorField,
    start: Clustering,
    plan: _Plan,
    history: list[Round],
    stopped: str,
    clock: _Budget,
) -> ImprovedPlan:
    """The plan with records saying what moved (from the start sites) and the history."""
    rounds = [r.to_dict() for r in history]
    seconds = time.perf_counter() - clock.started
    routes = ch_routes(plan.solution)
    loop: dict[str, float | int | str] = {
        "rounds_improved": sum(1 for r in history[1:] if r.improved),
        "route_distance_m": float(
            route_lengths(plan.clustering.ch_positions, routes, field.dock).sum()
        ),
        "improvement_stopped": stopped,
    }
    if plan.clustering is start:  # nothing moved: the start's record, and why
        base = start.info or moved_record(start, start.ch_positions, "none", 0.0, field.sensors)
        # the record says what moved whatever the start's method recorded
        moved = {"moved_chs": base.details.get("moved_chs", "none")}
        record = dataclasses.replace(base, details={**moved, **base.details, **loop})
    elif _same_members(start, plan.clustering):
        record = moved_record(
            start,
            plan.clustering.ch_positions,
            loop_mode(start),
            seconds,
            np.asarray(field.sensors, dtype=float),
            **loop,
        )
    else:
        record = regrouped_record(start, plan.clustering, seconds, field, **loop)
    clustering = Clustering(
        plan.clustering.ch_positions, plan.clustering.assignment, start.method, record
    )
    info = plan.solution.info
    info = dataclasses.replace(
        info,
        details={**info.details, "improvement_history": rounds, "improvement_stopped": stopped},
    )
    solution = dataclasses.replace(plan.solution, info=info)
    return ImprovedPlan(clustering, plan.instance, solution, tuple(history), stopped)


def _same_members(start: Clustering, now: Clustering) -> bool:
    return start.n_chs == now.n_chs and bool(np.array_equal(start.assignment, now.assignment))


def regrouped_record(
    start: Clustering, now: Clustering, seconds: float, field: SensorField, **loop: object
) -> SolveInfo:
    """The record of a plan whose members were regrouped: the start method's claims (its
    CH count, proof and bound) no longer describe these CHs, so none is kept."""
    details: dict[str, object] = {
        "start_method": start.method,
        "start_chs": start.n_chs,
        "start_termination": start.info.termination.value if start.info else "none",
        "moved_chs": "regrouped",
        "sum_squared_distances_m2": now.sum_squared_distances(
            np.asarray(field.sensors, dtype=float)
        ),
        **loop,
    }
    runtime = (start.info.runtime_s if start.info else 0.0) + seconds
    return SolveInfo(
        start.method,
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        objective=float(now.n_chs),
        runtime_s=runtime,
        message=(
            f"{start.n_chs} CHs by {start.method}, then moved along the routes and "
            f"regrouped with them: {now.n_chs} CHs, members changed (no bound kept)"
        ),
        details=details,
    )
