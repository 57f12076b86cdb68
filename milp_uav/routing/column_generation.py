"""Column generation for P4 where routes are too many to list: a lower bound and a solution.

The LP relaxation of the set-partitioning master (``formulations/p4-set-partitioning.md``)
is solved over a restricted set of routes; new routes are priced with the duals by a
resource-constrained shortest-path labelling (time and resource; elementary, or
ng-route relaxed). Each complete pricing gives a valid bound on the master LP and
hence on P4 (Lasdon's bound z + K min(0, min reduced cost) for the served and energy
levels, Farley's z / (1 - min reduced cost) for the fleet level); a pricing stopped by
its label budget or the deadline gives none. An integer solution comes from each
level's final restricted master solved as a MILP. A level is proven only when its
integer value meets its bound; the result says which levels are.

Every objective and fleet limit is supported: P4's lexicographic order (the served
level is priced too unless every customer can have a vehicle of its own) and 'cost'
instances (every customer served: the Solomon convention), with or without
``max_vehicles``. When the first master has no feasible point (a customer with no
feasible route of its own, or a fleet limit), a phase I with one artificial column per
customer finds one or proves, by a complete pricing, that there is none.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.models.p4_set_partitioning import sp_matrices
from milp_uav.problems.routing import (
    FEASIBILITY_TOL,
    RoutingInstance,
    evaluate_routes,
    served_alone,
    unreachable_customers,
)
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution, nothing_to_route
from milp_uav.routing.labelling import NEGATIVE, LabellingData, PricingResult, price_routes
from milp_uav.routing.lexicographic import (
    LevelKind,
    LevelOutcome,
    LevelTargets,
    Routes,
    RunClock,
    finish_unservable,
    solve_levels,
    time_left,
)
from milp_uav.routing.route_master import LevelSpec
from milp_uav.solve import LpMaster, SolverOptions, solve_compiled


@dataclass(frozen=True)
class ColumnGenerationOptions(SolverOptions):
    """The solver settings of the integer masters (``time_limit_s``: everything), the
    per-pricing label budget and the ng-neighbourhood size (None: elementary)."""

    ng_size: int | None = 8
    max_labels: int = 300_000
    columns_per_iteration: int = 60
    integer_master_share: float = 0.3  # of a level's time, for its final MILP
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ng_size is not None and self.ng_size < 1:
            raise InputError(f"ng_size: must be >= 1 or None, got {self.ng_size}")
        if self.max_labels < 100:
            raise InputError(f"max_labels: must be >= 100, got {self.max_labels}")


# a stopped pricing returns its keep best routes out of this many times keep, elementary first
_STOPPED_POOL = 4
_Label = tuple[float, float, float, int, int, int]  # time, resource, cost, memory, node, parent
_EPS = 1e-9


def _enter_front(
    labels: list[_Label], alive: list[bool], fronts: dict[int, list[int]], label: _Label
) -> bool:
    """Add a label unless one at its node dominates it; retire those it dominates."""
    sj, rj, cj, mj, j, _ = label
    front = fronts[j]
    for o in front:
        lo = labels[o]
        if lo[0] <= sj + _EPS and lo[1] <= rj + _EPS and lo[2] <= cj + _EPS and lo[3] & ~mj == 0:
            return False
    keep = []
    for o in front:
        lo = labels[o]
        if sj <= lo[0] + _EPS and rj <= lo[1] + _EPS and cj <= lo[2] + _EPS and mj & ~lo[3] == 0:
            alive[o] = False
        else:
            keep.append(o)
    labels.append(label)
    alive.append(True)
    keep.append(len(labels) - 1)
    fronts[j] = keep
    return True


def price(
    instance: RoutingInstance,
    customers: list[int],
    duals: dict[int, float],
    *,
    vehicle_cost: float,
    arc_costs: bool,
    ng: dict[int, int] | None,
    max_labels: int,
    keep: int,
    deadline: float = math.inf,
) -> PricingResult:
    """Routes of least reduced cost: vehicle_cost + arc costs (if ``arc_costs``) - duals.

    The compiled labelling of :mod:`milp_uav.routing.labelling` (every arc allowed, no
    cuts), with the semantics of :func:`price_reference`, except that its completion
    bounds report a positive least reduced cost only as positive (every bound here uses
    min(0, it)); elementary pricing (``ng`` None) of more than 64 customers, beyond its
    one-word memories, is left to the latter.
    """
    if ng is None and len(customers) > 64:
        return price_reference(
            instance,
            customers,
            duals,
            vehicle_cost=vehicle_cost,
            arc_costs=arc_costs,
            ng=ng,
            max_labels=max_labels,
            keep=keep,
            deadline=deadline,
        )
    sets = None if ng is None else {j: [k for k in customers if ng[j] >> k & 1] for j in customers}
    data = LabellingData.of(instance, customers, None, neighbourhoods=sets)
    n = instance.n_nodes
    prizes = np.zeros(n)
    for j, value in duals.items():
        prizes[j] = value
    arc = (instance.cost if arc_costs else np.zeros((n, n))) - prizes[None, :]
    arc[0, :] += vehicle_cost
    priced = price_routes(
        data,
        arc,
        np.ones((n, n), dtype=bool),
        np.zeros((0, 3), dtype=np.int32),
        np.zeros(0),
        max_labels=max_labels,
        keep=_STOPPED_POOL * keep,
        deadline=deadline,
    )
    routes = priced.routes
    if priced.min_reduced_cost is None:
        # a stopped labelling's most negative routes are often ng-cycles, which the
        # integer master cannot use: the elementary ones go first
        routes = sorted(routes, key=lambda item: not _elementary(item[0]))
    return replace(priced, routes=routes[:keep])


def price_reference(
    instance: RoutingInstance,
    customers: list[int],
    duals: dict[int, float],
    *,
    vehicle_cost: float,
    arc_costs: bool,
    ng: dict[int, int] | None,
    max_labels: int,
    keep: int,
    deadline: float = math.inf,
) -> PricingResult:
    """:func:`price` in pure Python: the reference the compiled labelling is tested
    against, and elementary pricing of any number of customers.

    A forward labelling over (time, resource, reduced cost, memory): the memory is the set
    of customers visited (elementary) or, with ``ng`` (each customer's ng-neighbourhood as
    a bit mask), the ng-memory, which allows cycles that leave the neighbourhood and so
    relaxes elementarity (a valid relaxation for the bound). Labels are pruned by the
    latest start and the least resource back (shortest paths, so no triangle inequality
    is assumed); a label closes into a route by the direct arc to the depot only when
    that arc keeps the horizon and the capacity. A label dominates another at the same
    customer if it is no later, has used no more resource, has no larger reduced cost
    and its memory is a subset. ``min_reduced_cost`` is exact only when the labelling
    finished within ``max_labels`` and the deadline (otherwise None).
    """
    latest = instance.latest_start
    tt, svc, ready = instance.travel_time, instance.service, instance.ready
    res, cost = instance.resource, instance.cost
    back = instance.resources_to_depot
    cap = instance.capacity + FEASIBILITY_TOL
    horizon = instance.horizon + FEASIBILITY_TOL
    # label: (time, resource, reduced cost, memory, node, parent)
    labels: list[_Label] = [(float(ready[0]), 0.0, vehicle_cost, 0, 0, -1)]
    alive = [True]
    fronts: dict[int, list[int]] = {j: [] for j in customers}
    queue = [0]
    closed: list[tuple[float, int]] = []
    complete = True
    while queue and complete:
        nxt: list[int] = []
        for lid in queue:
            if not alive[lid]:
                continue
            if time.perf_counter() > deadline or len(labels) > max_labels:
                complete = False
                break
            t, r, c, mem, node, _ = labels[lid]
            leave = t + svc[node]
            for j in customers:
                if mem >> j & 1:
                    continue
                sj = max(leave + tt[node, j], ready[j])
                if sj > latest[j] + FEASIBILITY_TOL:
                    continue
                rj = r + res[node, j]
                if rj + back[j] > cap:
                    continue
                cj = c - duals.get(j, 0.0) + (cost[node, j] if arc_costs else 0.0)
                mj = ((mem & ng[j]) if ng is not None else mem) | (1 << j)
                label = (sj, rj, cj, mj, j, lid)
                if not _enter_front(labels, alive, fronts, label):
                    continue
                new = len(labels) - 1
                nxt.append(new)
                if rj + res[j, 0] <= cap and sj + svc[j] + tt[j, 0] <= horizon:
                    closed.append((cj + (cost[j, 0] if arc_costs else 0.0), new))
        queue = nxt
    closed.sort()
    out: list[tuple[tuple[int, ...], float]] = []
    seen: set[tuple[int, ...]] = set()
    for rc, lid in closed:
        if rc >= NEGATIVE or len(out) >= keep:
            break
        path = []
        while lid > 0:
            path.append(labels[lid][4])
            lid = labels[lid][5]
        route = tuple(reversed(path))
        if route not in seen:
            seen.add(route)
            out.append((route, rc))
    best = closed[0][0] if closed else math.inf
    return PricingResult(out, best if complete else None, len(labels))


def ng_neighbourhoods(instance: RoutingInstance, customers: list[int], size: int) -> dict[int, int]:
    """Each customer's ng-set: itself and its size - 1 nearest customers (by travel time)."""
    out = {}
    for j in customers:
        others = sorted((instance.travel_time[j, k], k) for k in customers if k != j)
        mask = 1 << j
        for _, k in others[: size - 1]:
            mask |= 1 << k
        out[j] = mask
    return out


def route_cost(instance: RoutingInstance, route: tuple[int, ...]) -> float:
    """The route's cost: the fixed vehicle cost and its arcs'."""
    nodes = (0, *route, 0)
    return instance.fixed_vehicle_cost + float(
        sum(instance.cost[a, b] for a, b in itertools.pairwise(nodes))
    )


def _elementary(route: tuple[int, ...]) -> bool:
    return len(set(route)) == len(route)


@dataclass
class LpBound:
    """The outcome of pricing one level's master LP."""

    bound: float | None  # valid for every integer solution of the level (its own sense)
    lp_value: float | None
    converged: bool
    infeasible: bool  # proven: the level's master has no feasible point at all
    timed_out: bool  # stopped by the deadline before converging
    columns: list[tuple[int, ...]]
    iterations: int


class _Master:
    """The restricted master LP of one level, with phase I artificials."""

    def __init__(self, spec: LevelSpec, customers: list[int], log: bool) -> None:
        self.spec = spec
        self.row_of = {j: k for k, j in enumerate(customers)}
        self.n = len(customers)
        lower = [1.0 if spec.partition else -math.inf] * self.n
        upper = [1.0] * self.n
        self.fleet_row = self.served_row = None
        if spec.vehicle_cap is not None:
            self.fleet_row = len(lower)
            lower.append(-math.inf)
            upper.append(float(spec.vehicle_cap))
        if spec.min_served is not None:
            self.served_row = len(lower)
            lower.append(float(spec.min_served))
            upper.append(math.inf)
        self.lp = LpMaster(lower, upper, log=log)
        self.columns: list[tuple[int, ...]] = []
        self.costs: list[float] = []
        # one artificial per customer (covers it, counts as served, no vehicle): phase I
        self.artificials = [
            self.lp.add_column(0.0, *self._entries((j,), vehicle=False), upper=0.0)
            for j in customers
        ]

    def _entries(
        self, route: tuple[int, ...], vehicle: bool = True
    ) -> tuple[list[int], list[float]]:
        counts: dict[int, int] = {}
        for j in route:
            counts[j] = counts.get(j, 0) + 1
        rows = [self.row_of[j] for j in counts]
        values = [float(c) for c in counts.values()]
        if self.fleet_row is not None and vehicle:
            rows.append(self.fleet_row)
            values.append(1.0)
        if self.served_row is not None:
            rows.append(self.served_row)
            values.append(float(len(route)))
        return rows, values

    def objective(self, route: tuple[int, ...], cost: float) -> float:
        name = self.spec.name
        return -float(len(route)) if name == "served" else 1.0 if name == "fleet" else cost

    def add(self, route: tuple[int, ...], cost: float, phase_one: bool) -> None:
        self.lp.add_column(0.0 if phase_one else self.objective(route, cost), *self._entries(route))
        self.columns.append(route)
        self.costs.append(cost)

    def set_phase(self, phase_one: bool) -> None:
        start = len(self.artificials)
        for k, (route, cost) in enumerate(zip(self.columns, self.costs, strict=True)):
            self.lp.set_cost(start + k, 0.0 if phase_one else self.objective(route, cost))
        for a in self.artificials:
            self.lp.set_cost(a, 1.0 if phase_one else 0.0)
            self.lp.set_upper(a, math.inf if phase_one else 0.0)

    def pricing_terms(self, duals: Any, phase_one: bool) -> tuple[dict[int, float], float]:
        """Per-customer prizes and the vehicle's fixed term of the reduced cost."""
        mu = float(duals[self.fleet_row]) if self.fleet_row is not None else 0.0
        sigma = float(duals[self.served_row]) if self.served_row is not None else 0.0
        profit = 1.0 if (self.spec.name == "served" and not phase_one) else 0.0
        prizes = {j: float(duals[k]) + sigma + profit for j, k in self.row_of.items()}
        return prizes, -mu


def _lp_bound(spec: LevelSpec, z: float, rc: float, kappa: float) -> float:
    """The bound on the level's LP optimum from one complete pricing (min reduced cost rc).

    Masters are minimisations (the served level minimises minus the customers served).
    Lasdon: z* >= z + kappa min(0, rc), kappa bounding the routes flown; Farley for the
    fleet level (every column costs 1): z* >= z / (1 - min(0, rc)). The served bound is
    returned as an upper bound on customers served.
    """
    rc = min(rc, 0.0)
    if spec.name == "fleet":
        return z / (1.0 - rc)
    lasdon = z + kappa * rc
    return -lasdon if spec.name == "served" else lasdon


def price_level(
    instance: RoutingInstance,
    customers: list[int],
    spec: LevelSpec,
    pool: dict[tuple[int, ...], float],
    ng: dict[int, int] | None,
    options: ColumnGenerationOptions,
    deadline: float,
) -> LpBound:
    """Column generation on one level's master LP, to a valid bound if the time allows.

    ``pool`` seeds the master with known feasible routes and receives the generated ones.
    """
    master = _Master(spec, customers, options.log)
    for route, cost in pool.items():
        master.add(route, cost, phase_one=False)
    status, z, _, _ = master.lp.solve(max(time_left(deadline), 0.1))
    phase_one = z is None and status in ("kInfeasible", "kUnboundedOrInfeasible")
    if phase_one:
        master.set_phase(True)
    kappa = float(
        len(customers) if spec.vehicle_cap is None else min(spec.vehicle_cap, len(customers))
    )
    in_master = set(master.columns)
    bound: float | None = None
    lp_value: float | None = None
    converged = infeasible = False
    iterations = 0
    vehicle_base = (
        1.0
        if spec.name == "fleet"
        else (instance.fixed_vehicle_cost if spec.name == "cost" else 0.0)
    )
    while time_left(deadline) > 0:
        iterations += 1
        status, z, _, duals = master.lp.solve(max(time_left(deadline), 0.1))
        if z is None:
            break
        prizes, vehicle_term = master.pricing_terms(duals, phase_one)
        priced = price(
            instance,
            customers,
            prizes,
            vehicle_cost=vehicle_term + (0.0 if phase_one else vehicle_base),
            arc_costs=spec.name == "cost" and not phase_one,
            ng=ng,
            max_labels=options.max_labels,
            keep=options.columns_per_iteration,
            deadline=deadline,
        )
        complete = priced.min_reduced_cost is not None
        new = [r for r, _ in priced.routes if r not in in_master]
        if phase_one:
            if z <= 1e-9:  # the artificials are out: a feasible master, on to phase II
                phase_one = False
                master.set_phase(False)
                continue
            if not new:
                # no column of negative reduced cost and artificials still needed: the
                # (relaxed) master, hence the level, has no feasible point
                infeasible = complete and z > 1e-6
                break
        else:
            lp_value = z
            if complete:
                assert priced.min_reduced_cost is not None
                candidate = _lp_bound(spec, z, priced.min_reduced_cost, kappa)
                better = spec.name == "served"
                bound = (
                    candidate
                    if bound is None
                    else (min(bound, candidate) if better else max(bound, candidate))
                )
            if not new:
                converged = complete
                break
        for route in new:
            cost = pool.setdefault(route, route_cost(instance, route))
            master.add(route, cost, phase_one)
            in_master.add(route)
    if converged and lp_value is not None:
        exact = -lp_value if spec.name == "served" else lp_value
        if bound is None:
            bound = exact
        else:
            bound = min(bound, exact) if spec.name == "served" else max(bound, exact)
    timed_out = not (converged or infeasible) and time_left(deadline) <= 0
    return LpBound(bound, lp_value, converged, infeasible, timed_out, master.columns, iterations)


def solve_column_generation(
    instance: RoutingInstance,
    options: ColumnGenerationOptions | None = None,
    warm_start: RoutingSolution | None = None,
    *,
    started: float | None = None,
) -> RoutingSolution:
    """Column generation with a final integer master per level; see the module docstring.

    ``started``: when the caller's clock started (its warm start counts against the limit).
    """
    options = options or ColumnGenerationOptions()
    start = start_route_method(instance, options, warm_start, started, METHOD)
    if start.finished is not None:
        return start.finished
    clock, customers, details = start.clock, start.customers, start.details
    ng = ng_neighbourhoods(instance, customers, options.ng_size) if options.ng_size else None
    level_solve = _CgLevels(instance, customers, ng, options, details)
    incumbent = start.incumbent
    for r in incumbent or []:
        level_solve.pool[r] = route_cost(instance, r)
    details["columns"] = len(level_solve.pool)
    return solve_levels(
        instance,
        level_solve,
        incumbent,
        method=METHOD,
        clock=clock,
        details=details,
        min_level_s=None,
        share_time=True,
    )


METHOD = "cg"


@dataclass(frozen=True)
class RouteMethodStart:
    """The common start of a route-based method: its clock, the reachable customers, the
    details record, the warm start's routes; ``finished`` when nothing is left to solve."""

    clock: RunClock
    customers: list[int]
    details: dict[str, Any]
    incumbent: Routes | None
    finished: RoutingSolution | None = None


def start_route_method(
    instance: RoutingInstance,
    options: SolverOptions,
    warm_start: RoutingSolution | None,
    started: float | None,
    method: str,
) -> RouteMethodStart:
    """Unreachable customers set aside (a 'cost' instance with one is infeasible, one with
    none to serve is solved), the warm start kept if feasible."""
    clock = RunClock.start(options.time_limit_s, started)
    unreachable = unreachable_customers(instance)
    customers = [j for j in instance.customers if j not in unreachable]
    details: dict[str, Any] = {
        "unreachable": {str(j): r for j, r in unreachable.items()},
        "ng_size": getattr(options, "ng_size", None),
    }
    finished = None
    if instance.objective == "cost" and unreachable:
        details["columns"] = 0
        finished = finish_unservable(
            instance, list(unreachable), method=method, clock=clock, details=details
        )
    elif not customers:
        finished = nothing_to_route(instance, method, clock.started, details)
    incumbent = None
    if warm_start is not None and warm_start.value.feasible:
        incumbent = [tuple(r) for r in warm_start.routes]
    return RouteMethodStart(clock, customers, details, incumbent, finished)


def level_spec(
    instance: RoutingInstance, kind: LevelKind, targets: LevelTargets, n_customers: int
) -> LevelSpec:
    """The master of a level given the earlier levels' targets (``n_customers`` reachable)."""
    cap = instance.max_vehicles
    if instance.objective == "cost":
        return LevelSpec("cost", partition=True, vehicle_cap=cap)
    if kind is LevelKind.SERVED:
        return LevelSpec("served", partition=False, vehicle_cap=cap)
    everyone = targets.served == n_customers
    min_served = None if everyone else targets.served
    if kind is LevelKind.VEHICLES:
        return LevelSpec("fleet", everyone, min_served, cap)
    limit = targets.vehicles if targets.vehicles is not None else cap
    if cap is not None and limit is not None:
        limit = min(limit, cap)
    return LevelSpec("cost", everyone, min_served, limit)


class RoutePoolLevels:
    """What the route-based exact methods (column generation, branch-price-and-cut) share
    across levels: the reachable customers, a pool of every route known with its cost
    (each level's master starts from it) and the served level settled without a solve."""

    def __init__(
        self, instance: RoutingInstance, customers: list[int], details: dict[str, Any]
    ) -> None:
        self.instance = instance
        self.customers = customers
        self.details = details
        self.alone = served_alone(instance)
        self.pool: dict[tuple[int, ...], float] = {
            (j,): route_cost(instance, (j,)) for j in customers if j in self.alone
        }

    def settled(
        self, kind: LevelKind, targets: LevelTargets, incumbent: Routes | None
    ) -> LevelOutcome | None:
        """Most customers served is trivially all of them when each can have a vehicle of
        its own and the fleet limit does not bind."""
        n = len(self.customers)
        cap = self.instance.max_vehicles
        if kind is not LevelKind.SERVED or (cap is not None and cap < n):
            return None
        if not set(self.customers) <= self.alone:
            return None
        return LevelOutcome(float(n), float(n), incumbent, None, proven=True)


class _CgLevels(RoutePoolLevels):
    """One level priced to a bound, then its integer master (a :class:`LevelSolve`)."""

    def __init__(
        self,
        instance: RoutingInstance,
        customers: list[int],
        ng: dict[int, int] | None,
        options: ColumnGenerationOptions,
        details: dict[str, Any],
    ) -> None:
        super().__init__(instance, customers, details)
        self.ng = ng
        self.options = options

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        spec = level_spec(self.instance, kind, targets, len(self.customers))
        outcome = _level(
            self.instance,
            self.customers,
            spec,
            self.pool,
            self.ng,
            self.options,
            deadline,
            incumbent,
            self.details,
        )
        self.details["columns"] = len(self.pool)
        if outcome.routes is None:  # no integer solution: keep the incumbent
            return replace(outcome, routes=incumbent)
        return outcome


def _level(
    instance: RoutingInstance,
    customers: list[int],
    spec: LevelSpec,
    pool: dict[tuple[int, ...], float],
    ng: dict[int, int] | None,
    options: ColumnGenerationOptions,
    deadline: float,
    incumbent: list[tuple[int, ...]] | None,
    details: dict[str, Any],
) -> LevelOutcome:
    """Price one level's master LP to a bound, then solve its integer master."""
    start = time.perf_counter()
    reserve = options.integer_master_share * max(time_left(deadline), 0.0)
    lp = price_level(instance, customers, spec, pool, ng, options, deadline - reserve)
    details[f"cg_{spec.name}"] = {
        "iterations": lp.iterations,
        "lp_value": lp.lp_value,
        "lp_bound": lp.bound,
        "converged": lp.converged,
        "columns": len(lp.columns),
        "seconds": round(time.perf_counter() - start, 3),
    }
    if lp.infeasible:
        info = SolveInfo(f"cg-{spec.name}", Termination.INFEASIBLE, SolutionStatus.NONE)
        return LevelOutcome(None, None, [], info, infeasible=True)
    solver = options.for_solve(max(time_left(deadline), 0.1))
    routes, value, info = integer_master(
        instance, spec, pool, lp.columns, incumbent, solver, len(customers)
    )
    kind = spec.kind
    bound = kind.integral_bound(lp.bound)
    proven = kind.meets(value, bound)
    if proven:
        termination = Termination.OPTIMAL
    elif lp.timed_out or info.termination is Termination.TIME_LIMIT:
        termination = Termination.TIME_LIMIT
    else:
        termination = Termination.COMPLETED  # converged with an integrality gap, or a budget
    level_info = SolveInfo(
        f"cg-{spec.name}",
        termination,
        info.status if value is not None else SolutionStatus.NONE,
        value,
        bound,
        kind.gap(value, bound),
        time.perf_counter() - start,
    )
    return LevelOutcome(value, bound, routes, level_info, proven=proven)


def integer_master(
    instance: RoutingInstance,
    spec: LevelSpec,
    pool: dict[tuple[int, ...], float],
    columns: list[tuple[int, ...]],
    incumbent: list[tuple[int, ...]] | None,
    solver: SolverOptions,
    n_customers: int,
) -> tuple[list[tuple[int, ...]] | None, float | None, SolveInfo]:
    """The level's MILP over the elementary columns (and the incumbent's routes)."""
    elementary = list(dict.fromkeys([*(r for r in columns if _elementary(r)), *(incumbent or [])]))
    costs = [pool.setdefault(r, route_cost(instance, r)) for r in elementary]
    objective = {"served": "served", "fleet": "fleet", "cost": "total_cost"}[spec.name]
    compiled = sp_matrices(
        elementary,
        costs,
        partition=spec.partition,
        objective=objective,
        min_served=spec.min_served,
        fleet_limit=spec.vehicle_cap,
    )
    index = {r: k for k, r in enumerate(elementary)}
    ws = None
    if incumbent:
        cols = np.array(sorted(index[r] for r in incumbent), dtype=np.int32)
        ws = (cols, np.ones(len(cols)))
    info, values = solve_compiled(
        compiled,
        solver,
        warm_start=ws,
        method=f"cg-{spec.name}-integer-master",
    )
    routes = [elementary[k] for k in np.flatnonzero(values > 0.5)] if values is not None else None
    best = None
    for candidate in (routes, incumbent):
        if candidate is None:
            continue
        value = evaluate_routes(instance, candidate)
        if spec.admits(value, n_customers) and (
            best is None or spec.minimised(value) < spec.minimised(best[1])
        ):
            best = (list(candidate), value)
    if best is None:
        return None, None, info
    level_value = spec.level_value(best[1])
    return best[0], level_value, info
