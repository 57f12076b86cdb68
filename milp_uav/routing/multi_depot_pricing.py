"""Column generation over every dock of a coupled component, each dock priced on its view.

``formulations/multi-dock.md`` ("Column generation priced per dock"). The routers ``bpc``
and ``cg`` solve a coupled component (docks sharing CHs) this way, and ``exact`` does
when the enumeration of every dock's routes is incomplete. Level by level under P4's
lexicographic order (served, vehicles, cost):

- the master LP over (dock, route) columns: each customer at most (or exactly) once, the
  whole fleet, each dock's fleet, the earlier levels [MD.cg.master];
- each dock's routes priced by the compiled ng-route labelling
  (:mod:`milp_uav.routing.labelling`) on that dock's view, the customers' duals mapped to
  the view's nodes, the whole fleet's and the dock's fleet duals on the arcs out of the
  dock [MD.cg.price];
- at every round whose pricing completed at every dock, a bound on the level: Lasdon's
  (the rows' dual value plus each dock's least reduced cost times the most routes the
  dock can fly), and Farley's at the vehicles level [MD.cg.bound]. A round stopped by
  the deadline or a label budget at any dock gives none; the best earlier one stays;
- an incumbent from the master over the elementary columns generated, as a MILP;
- when a gap is left, per dock every elementary route whose reduced cost fits in the
  gap (at the duals of the best bound) is enumerated, and the set-partitioning master
  over them and the incumbent proves the level, when the enumeration completes within
  its budget [MD.cg.enum].

There is no branching across docks: a level the enumeration cannot close keeps its
bound and its gap, and is never called optimal.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.routing import FEASIBILITY_TOL, RoutingInstance
from milp_uav.result import SolveInfo, Termination
from milp_uav.routing.column_generation import route_cost
from milp_uav.routing.labelling import LabellingData, completion_bounds, price_routes
from milp_uav.routing.lexicographic import (
    MIN_LEVEL_S,
    LevelKind,
    LevelRecord,
    LevelTargets,
    time_left,
)
from milp_uav.routing.multi_depot_master import (
    CoupledMaster,
    DepotColumns,
    coupled_master,
    levels_info,
    lex_text,
)
from milp_uav.routing.route_master import LevelSpec, rows_dual_value
from milp_uav.routing.set_partitioning import SetPartitioningOptions
from milp_uav.solve import LpMaster, SolverOptions
from milp_uav.work import note_cap_hit

# the enumeration looks at the clock every this many labels
_CLOCK_EVERY = 1000
_TOL = 1e-7  # slack on reduced costs compared with a threshold


@dataclass(frozen=True)
class DockPricingOptions(SolverOptions):
    """Settings of the per-dock column generation (``time_limit_s``: the component).

    ``ng_size``: the ng-neighbourhoods of the pricing (None: elementary, views of at most
    64 customers); ``max_labels``: one dock's pricing budget (hitting it gives no bound
    that round); ``columns_per_dock``: routes taken per dock and round; ``max_routes``:
    the reduced-cost enumeration's budget over all docks; ``integer_master_share``: of
    a level's time, kept for its integer master and enumeration.
    """

    ng_size: int | None = 8
    max_labels: int = 2_000_000
    columns_per_dock: int = 60
    max_routes: int = 200_000
    integer_master_share: float = 0.4

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ng_size is not None and not 1 <= self.ng_size <= 64:
            raise InputError(f"ng_size: must be between 1 and 64 or None, got {self.ng_size}")
        for name in ("max_labels", "columns_per_dock", "max_routes"):
            if getattr(self, name) < 1:
                raise InputError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if not 0.0 < self.integer_master_share < 1.0:
            raise InputError(
                f"integer_master_share: must be in (0, 1), got {self.integer_master_share}"
            )


@dataclass
class _Dock:
    """One dock's view over the component's customers it reaches, and its pricing data."""

    depot: int
    nodes: NDArray[np.intp]  # view node k is instance node nodes[k] (nodes[0]: the dock)
    view: RoutingInstance
    data: LabellingData
    limit: float  # the most routes of this dock in any solution of the component
    position: dict[int, int] = field(default_factory=dict)  # instance node -> view node

    def __post_init__(self) -> None:
        self.position = {int(j): k for k, j in enumerate(self.nodes)}

    def local(self, route: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(self.position[j] for j in route)

    def of_view(self, route: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(int(self.nodes[k]) for k in route)


def _docks(
    instance: MultiDepotInstance,
    depots: tuple[int, ...],
    customers: tuple[int, ...],
    ng: int | None,
) -> list[_Dock]:
    inside = set(customers)
    out = []
    for d in depots:
        mine = np.array([j for j in instance.reachable_from(d).tolist() if j in inside], np.intp)
        view = instance.view(d, mine)
        data = LabellingData.of(view, range(1, view.n_nodes), ng)
        limits = [len(mine)]
        if instance.vehicles_per_depot is not None:
            limits.append(instance.vehicles_per_depot)
        nodes = np.concatenate([[d], mine]).astype(np.intp)
        out.append(_Dock(d, nodes, view, data, float(min(limits))))
    return out


def _arc_objective(view: RoutingInstance, name: str) -> NDArray[np.float64]:
    """A level's column cost split over a route's arcs in a view (as the route master's)."""
    n = view.n_nodes
    out = np.zeros((n, n))
    if name == "cost":
        out += view.cost
        out[0, 1:] += view.fixed_vehicle_cost
    elif name == "fleet":
        out[0, 1:] += 1.0
    else:  # served: minimise minus the customers served
        out[:, 1:] -= 1.0
    return out


class _PricedMaster:
    """The restricted master LP of one level over (dock, route) columns [MD.cg.master]."""

    def __init__(
        self, docks: list[_Dock], customers: tuple[int, ...], spec: LevelSpec, log: bool
    ) -> None:
        self.spec = spec
        self.docks = docks
        self.row_of = {j: k for k, j in enumerate(customers)}
        lower = [1.0 if spec.partition else -math.inf] * len(customers)
        upper = [1.0] * len(customers)
        self.fleet_row = len(lower)
        lower.append(-math.inf)
        upper.append(math.inf if spec.vehicle_cap is None else float(spec.vehicle_cap))
        self.dock_rows = list(range(len(lower), len(lower) + len(docks)))
        for dock in docks:
            lower.append(-math.inf)
            upper.append(dock.limit)
        self.served_row: int | None = None
        if spec.min_served is not None:
            self.served_row = len(lower)
            lower.append(float(spec.min_served))
            upper.append(math.inf)
        self.lower, self.upper = lower, upper
        self.lp = LpMaster(lower, upper, log=log)
        self.columns: set[tuple[int, tuple[int, ...]]] = set()
        self.bases = [_arc_objective(dock.view, spec.name) for dock in docks]

    def add(self, k: int, route: tuple[int, ...], cost: float) -> None:
        """Route ``route`` (instance nodes) of dock index ``k`` as a column."""
        if (k, route) in self.columns:
            return
        counts: dict[int, float] = {}
        for j in route:
            counts[self.row_of[j]] = counts.get(self.row_of[j], 0.0) + 1.0
        rows, values = list(counts), list(counts.values())
        rows += [self.fleet_row, self.dock_rows[k]]
        values += [1.0, 1.0]
        if self.served_row is not None:
            rows.append(self.served_row)
            values.append(float(len(route)))
        name = self.spec.name
        objective = -float(len(route)) if name == "served" else 1.0 if name == "fleet" else cost
        self.lp.add_column(objective, rows, values)
        self.columns.add((k, route))

    def solve(self, seconds: float) -> tuple[float, NDArray[np.float64]] | None:
        """The LP optimum and the row duals (None when the LP is not solved)."""
        # HiGHS's clock adds up every run of the master: the limit is on this run alone
        _status, z, _x, y = self.lp.solve(self.lp.run_time_s + max(seconds, 0.01))
        if z is None:
            return None
        return float(z), np.asarray(y, dtype=float)

    def dual_value(self, duals: NDArray[np.float64], z: float) -> float:
        """The rows' dual value: each row's active side times its dual (z, the LP value,
        where a dual has the sign of an infinite side: noise of the LP's tolerances)."""
        total = rows_dual_value(duals, self.lower, self.upper)
        return z if total is None else total

    def arc_reduced(self, k: int, duals: NDArray[np.float64]) -> NDArray[np.float64]:
        """Dock ``k``'s arc reduced costs in its view [MD.cg.price]: c - A^T y, each visit
        to a customer taking its dual (and the served row's), each route the whole
        fleet's and the dock's fleet duals."""
        dock = self.docks[k]
        prize = np.zeros(dock.view.n_nodes)
        prize[1:] = [duals[self.row_of[int(j)]] for j in dock.nodes[1:]]
        if self.served_row is not None:
            prize[1:] += duals[self.served_row]
        arc = self.bases[k] - prize[None, :]
        arc[0, 1:] -= duals[self.fleet_row] + duals[self.dock_rows[k]]
        return arc

    def kappa(self, k: int) -> float:
        """The most routes dock ``k`` flies in any solution of the level (Lasdon's factor)."""
        cap = self.spec.vehicle_cap
        limit = self.docks[k].limit
        return float(limit if cap is None else min(limit, cap))


@dataclass
class _Lagrangian:
    """A bound from one completely priced round and the duals it came from [MD.cg.bound]."""

    lasdon: float  # rows' dual value + sum over docks of kappa_d min(0, rc_d)
    bound: float  # the best of Lasdon's and (vehicles level) Farley's
    duals: NDArray[np.float64]
    least: list[float]  # per dock: min(0, its least reduced cost)


def _bound(master: _PricedMaster, z_dual: float, least: list[float]) -> tuple[float, float]:
    """Lasdon's bound, and the best of it and Farley's at the vehicles level [MD.cg.bound].

    For any integer solution x of the level and duals y of the rows (signs of the
    minimisation: y <= 0 on a <= row), c x = y A x + sum_r rc_r x_r >= y b + sum_d
    kappa_d min(0, rc_d): y A x >= y b row by row, and dock d flies at most kappa_d
    routes, each of reduced cost at least rc_d. At the vehicles level every column costs
    1, so y / (1 - min_d min(0, rc_d)) is dual feasible (Farley): the LP, hence every
    solution, needs at least y b / (1 - min rc)."""
    lasdon = z_dual + sum(master.kappa(k) * m for k, m in enumerate(least))
    if master.spec.name != "fleet":
        return lasdon, lasdon
    farley = z_dual / (1.0 - min(least, default=0.0))
    return lasdon, max(lasdon, farley)


@dataclass
class _Run:
    """What the levels share: the instance, docks, the pool of every column generated."""

    instance: MultiDepotInstance
    customers: tuple[int, ...]
    docks: list[_Dock]
    options: DockPricingOptions
    details: dict[str, Any]
    pool: dict[tuple[int, tuple[int, ...]], float] = field(default_factory=dict)  # (k, route)

    def offer_routes(self, routes: list[DepotRoute]) -> None:
        """Feasible routes of the whole instance's nodes into the pool."""
        index = {dock.depot: k for k, dock in enumerate(self.docks)}
        for d, r in routes:
            if not r or d not in index:
                continue
            dock = self.docks[index[d]]
            if not all(j in dock.position and j != dock.depot for j in r):
                continue
            value = evaluate_depot_routes(self.instance, [(d, r)])
            if value.feasible:
                key = (index[d], tuple(r))
                self.pool[key] = min(self.pool.get(key, math.inf), float(value.cost))


def solve_coupled_by_pricing(
    instance: MultiDepotInstance,
    depots: tuple[int, ...],
    customers: tuple[int, ...],
    router: str,
    time_limit_s: float,
    options: dict[str, Any],
    start_routes: list[DepotRoute],
    *,
    started: float | None = None,
    note: str = "",
) -> tuple[list[DepotRoute], SolveInfo]:
    """The coupled component (``depots``, ``customers``) by column generation priced per
    dock, level by level (module docstring), from ``start_routes``; ``time_limit_s``
    counts from ``started`` (default: now)."""
    started = time.perf_counter() if started is None else started
    known = set(DockPricingOptions.__dataclass_fields__) - {"time_limit_s"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise InputError(
            f"several depots: option {unknown[0]!r} is not taken by the per-dock pricing"
        )
    settings = DockPricingOptions(**{**options, "time_limit_s": time_limit_s})
    deadline = started + time_limit_s
    docks = _docks(instance, depots, customers, settings.ng_size)
    details: dict[str, Any] = {
        "depots": list(depots),
        "start": lex_text(evaluate_depot_routes(instance, start_routes)),
    }
    run = _Run(instance, customers, docks, settings, details)
    incumbent = [r for r in start_routes if r[1]]
    run.offer_routes(incumbent)
    levels: list[LevelRecord] = []
    targets = LevelTargets()
    kinds = list(LevelKind)
    for index, kind in enumerate(kinds):
        record, routes = _settled(run, kind, incumbent)
        if record is None:
            if time_left(deadline) < MIN_LEVEL_S:
                break
            until = time.perf_counter() + time_left(deadline) / (len(kinds) - index)
            record, routes = _priced_level(run, _spec(run, kind, targets), until, incumbent)
        earlier = all(lv.proven for lv in levels)
        levels.append(
            LevelRecord(
                record.kind,
                record.value,
                record.bound,
                record.termination,
                record.runtime_s,
                bool(earlier and record.proven),
            )
        )
        incumbent = routes
        if record.value is None:
            break
        targets = targets.after(kind, record.value)
    details["columns"] = len(run.pool)
    value = evaluate_depot_routes(instance, incumbent)
    notes = [note] if note else []
    if not all(lv.proven for lv in levels) or len(levels) < len(kinds):
        notes.append("no branching across docks: the bound is the priced root's")
    if any(lv.termination is Termination.TIME_LIMIT for lv in levels):
        # its rounds and shares are timed: under a work limit that is not reproducible
        note_cap_hit(f"column generation priced per dock ({router}) stopped by its time limit")
    info = levels_info(
        f"{router}-docks", value, levels, started, time_limit_s, details, "; ".join(notes)
    )
    return incumbent, info


def _settled(
    run: _Run, kind: LevelKind, incumbent: list[DepotRoute]
) -> tuple[LevelRecord | None, list[DepotRoute]]:
    """Every customer served when no fleet limit binds: each is reachable from some dock
    on its own (the views hold those only), so each can have a vehicle of its own."""
    instance = run.instance
    limited = instance.max_vehicles is not None or instance.max_vehicles_per_depot is not None
    if kind is not LevelKind.SERVED or limited:
        return None, incumbent
    n = len(run.customers)
    if sum(len(r) for _, r in incumbent) < n:
        first: dict[int, int] = {}
        for dock in run.docks:
            for j in dock.nodes[1:].tolist():
                first.setdefault(j, dock.depot)
        incumbent = [(first[j], (j,)) for j in run.customers]
        run.offer_routes(incumbent)
    return LevelRecord(kind, float(n), float(n), None, 0.0, True), incumbent


def _spec(run: _Run, kind: LevelKind, targets: LevelTargets) -> LevelSpec:
    """The master of a level given the earlier levels' values."""
    cap = run.instance.max_vehicles
    if kind is LevelKind.SERVED:
        return LevelSpec("served", partition=False, vehicle_cap=cap)
    assert targets.served is not None
    everyone = targets.served == len(run.customers)
    min_served = None if everyone else targets.served
    if kind is LevelKind.VEHICLES:
        return LevelSpec("fleet", everyone, min_served, cap)
    limit = targets.vehicles if cap is None else min(cap, targets.vehicles or cap)
    return LevelSpec("cost", everyone, min_served, limit)


def _price_round(
    master: _PricedMaster, duals: NDArray[np.float64], run: _Run, deadline: float
) -> tuple[list[tuple[int, tuple[int, ...]]], list[float] | None]:
    """Each dock priced at the duals [MD.cg.price]: new columns (instance nodes) and, when
    every dock's labelling completed, each dock's min(0, least reduced cost)."""
    new: list[tuple[int, tuple[int, ...]]] = []
    least: list[float] | None = []
    empty = np.zeros((0, 3), dtype=np.int32)
    for k, dock in enumerate(master.docks):
        n = dock.view.n_nodes
        if n <= 1:
            if least is not None:
                least.append(0.0)
            continue
        priced = price_routes(
            dock.data,
            master.arc_reduced(k, duals),
            np.ones((n, n), dtype=bool),
            empty,
            np.zeros(0),
            max_labels=run.options.max_labels,
            keep=run.options.columns_per_dock,
            deadline=deadline,
        )
        for route, _rc in priced.routes:
            column = (k, dock.of_view(route))
            if column not in master.columns:
                new.append(column)
        if priced.min_reduced_cost is None:
            least = None
        elif least is not None:
            least.append(min(priced.min_reduced_cost, 0.0))
    return new, least


def _priced_level(
    run: _Run, spec: LevelSpec, deadline: float, incumbent: list[DepotRoute]
) -> tuple[LevelRecord, list[DepotRoute]]:
    """One level: the master priced to a bound, its integer master, then the reduced-cost
    enumeration where a gap is left. Values in the master's minimising sense inside."""
    start = time.perf_counter()
    kind = spec.kind
    reserve = run.options.integer_master_share * max(time_left(deadline), 0.0)
    master = _PricedMaster(run.docks, run.customers, spec, run.options.log)
    for (k, route), cost in run.pool.items():
        master.add(k, route, cost)
    best: _Lagrangian | None = None
    lp_value: float | None = None
    converged = False
    rounds = 0
    stop = "time limit"
    while time_left(deadline - reserve) > 0:
        solved = master.solve(time_left(deadline - reserve))
        if solved is None:
            stop = "master LP not solved"
            break
        z, duals = solved
        lp_value = z
        rounds += 1
        new, least = _price_round(master, duals, run, deadline - reserve)
        if least is not None:
            lasdon, candidate = _bound(master, master.dual_value(duals, z), least)
            if best is None or candidate > best.bound:
                best = _Lagrangian(lasdon, candidate, duals, least)
            elif lasdon > best.lasdon:  # the enumeration's thresholds shrink with Lasdon's
                best = _Lagrangian(lasdon, best.bound, duals, least)
        if not new:
            converged = least is not None
            stop = "converged" if converged else "a pricing stopped (time or label budget)"
            break
        for k, route in new:
            cost = route_cost(run.docks[k].view, run.docks[k].local(route))
            run.pool.setdefault((k, route), cost)
            master.add(k, route, run.pool[(k, route)])
    bound: float | None = None if best is None else best.bound
    if converged and lp_value is not None:
        bound = lp_value if bound is None else max(bound, lp_value)
    record: dict[str, Any] = {
        "rounds": rounds,
        "lp_value": lp_value,
        "lp_bound": bound,
        "stop": stop,
        "columns": len(master.columns),
        "lp_seconds": round(time.perf_counter() - start, 3),
    }
    run.details[f"priced_{spec.name}"] = record
    routes = _integer_master(run, spec, incumbent, _midpoint(deadline), record)
    value = spec.minimised(evaluate_depot_routes(run.instance, routes))
    record["integer_master_value"] = spec.level_value(evaluate_depot_routes(run.instance, routes))
    proven = _meets(kind, value, bound)
    if not proven and best is not None and time_left(deadline) > MIN_LEVEL_S:
        routes, value, bound, proven = _enumerated(
            run, spec, master, best, routes, value, bound, deadline, record
        )
    sign = -1.0 if spec.name == "served" else 1.0
    own_bound = kind.integral_bound(None if bound is None else sign * bound)
    if proven:
        termination = Termination.OPTIMAL
    elif time_left(deadline) <= 0 or stop == "time limit":
        termination = Termination.TIME_LIMIT
    else:
        termination = Termination.COMPLETED
    level = LevelRecord(
        kind, sign * value, own_bound, termination, time.perf_counter() - start, proven
    )
    return level, routes


def _midpoint(deadline: float) -> float:
    """Half the time to the deadline: the integer master's share, the enumeration's rest."""
    return time.perf_counter() + max(time_left(deadline), 0.0) / 2


def _meets(kind: LevelKind, value: float, bound: float | None) -> bool:
    """Whether a bound (minimising sense) proves a value (minimising sense)."""
    if bound is None:
        return False
    sign = -1.0 if kind is LevelKind.SERVED else 1.0
    return kind.meets(sign * value, kind.integral_bound(sign * bound))


def _integer_master(
    run: _Run,
    spec: LevelSpec,
    incumbent: list[DepotRoute],
    deadline: float,
    record: dict[str, Any],
) -> list[DepotRoute]:
    """The best of the incumbent and the set-partitioning master over the elementary
    columns generated, as a MILP (no bound: the columns are a restriction)."""
    elementary = [(k, r) for k, r in run.pool if len(set(r)) == len(r)]
    chosen, _info = _solve_sp(run, spec, elementary, incumbent, deadline, "integer", False)
    record["integer_master_columns"] = len(elementary)
    return _better(run, spec, chosen, incumbent)


def _solve_sp(
    run: _Run,
    spec: LevelSpec,
    columns: list[tuple[int, tuple[int, ...]]],
    incumbent: list[DepotRoute],
    deadline: float,
    name: str,
    complete: bool,
) -> tuple[list[DepotRoute] | None, SolveInfo | None]:
    """The level's set-partitioning master [MD.sp] over (dock index, route) columns and
    the incumbent, solved by the coupled set partitioning's own solve."""
    if time_left(deadline) <= MIN_LEVEL_S:
        return None, None
    depot_columns = DepotColumns(
        [r for _, r in columns],
        [run.docks[k].depot for k, _ in columns],
        [run.pool[c] for c in columns],
        complete,
    )
    depot_columns.add(run.instance, incumbent)
    if not depot_columns.routes:
        return None, None
    options = SetPartitioningOptions(
        time_limit_s=max(time_left(deadline), MIN_LEVEL_S),
        mip_rel_gap=run.options.mip_rel_gap,
        threads=run.options.threads,
    )
    sp = CoupledMaster(run.instance, depot_columns, options, deadline, incumbent, run.details)
    objective = {"served": "served", "fleet": "fleet", "cost": "total_cost"}[spec.name]
    rows: dict[str, Any] = {"partition": spec.partition, "min_served": spec.min_served}
    if spec.name == "cost":
        rows["max_vehicles"] = spec.vehicle_cap
    compiled = coupled_master(run.instance, depot_columns, objective, **rows)
    info, chosen = sp.solve(compiled, f"highs-md-{name}-{spec.name}")
    return chosen, info


def _better(
    run: _Run, spec: LevelSpec, chosen: list[DepotRoute] | None, incumbent: list[DepotRoute]
) -> list[DepotRoute]:
    """The chosen routes if they solve the level better than the incumbent."""
    if chosen is None:
        return incumbent
    n = len(run.customers)
    new = evaluate_depot_routes(run.instance, chosen)
    old = evaluate_depot_routes(run.instance, incumbent)
    if not spec.admits(new, n):
        return incumbent
    if spec.admits(old, n) and spec.minimised(old) <= spec.minimised(new) + 1e-9:
        return incumbent
    return chosen


def _enumerated(
    run: _Run,
    spec: LevelSpec,
    master: _PricedMaster,
    best: _Lagrangian,
    routes: list[DepotRoute],
    value: float,
    bound: float | None,
    deadline: float,
    record: dict[str, Any],
) -> tuple[list[DepotRoute], float, float | None, bool]:
    """Close the gap by the routes that can be in a better solution [MD.cg.enum].

    A solution x better than the incumbent's value U (by one on the integral levels)
    flying route r of dock d has, at the duals of the best Lasdon bound L, a value at
    least L + rc_r - min(0, rc_d) (its other routes' reduced costs at least their docks'
    least): so rc_r <= U' - L + min(0, rc_d), U' = U - 1 or U. When every dock's routes
    under that threshold are listed, the master over them and the incumbent is exact:
    its optimum is the level's and its bound one."""
    target = value if spec.name == "cost" else value - 1.0
    thresholds = [target - best.lasdon + m for m in best.least]
    found: list[tuple[int, tuple[int, ...]]] = []
    complete = True
    budget = run.options.max_routes
    stop = _midpoint(deadline)
    for k, dock in enumerate(run.docks):
        if dock.view.n_nodes <= 1 or thresholds[k] < best.least[k] - _TOL:
            continue  # no route of the dock costs less than its least reduced cost
        listed, whole = enumerate_below(
            dock.view,
            dock.data,
            master.arc_reduced(k, best.duals),
            thresholds[k] + _TOL * max(1.0, abs(target)),
            budget - len(found),
            stop,
        )
        complete &= whole
        for route in listed:
            column = (k, dock.of_view(route))
            run.pool.setdefault(column, route_cost(dock.view, route))
            found.append(column)
        if not complete:
            break
    record["enumerated"] = len(found)
    record["enumeration_complete"] = complete
    if not complete:
        return routes, value, bound, False
    chosen, info = _solve_sp(run, spec, found, routes, deadline, "enumerated", True)
    routes = _better(run, spec, chosen, routes)
    value = spec.minimised(evaluate_depot_routes(run.instance, routes))
    if info is None:
        return routes, value, bound, False
    sign = -1.0 if spec.name == "served" else 1.0
    exact = info.objective if info.proven_optimal else info.best_bound
    if exact is not None:  # the master's optimum or bound, no better than the incumbent
        bound = max(bound if bound is not None else -math.inf, min(sign * exact, value))
    return routes, value, bound, _meets(spec.kind, value, bound)


def enumerate_below(
    view: RoutingInstance,
    data: LabellingData,
    arc_reduced: NDArray[np.float64],
    threshold: float,
    max_routes: int,
    deadline: float,
) -> tuple[list[tuple[int, ...]], bool]:
    """Every elementary route of the view (one order per customer set, the least reduced
    cost's) whose reduced cost, the sum of ``arc_reduced`` over its arcs, is at most
    ``threshold``; and whether the list is complete (not stopped by ``max_routes`` or the
    deadline).

    The labels of :func:`milp_uav.routing.enumerate.enumerate_routes` (customers visited,
    last one, start, resource, reduced cost; dominance only between labels of the same
    set and last customer), pruned by the windows, the battery and the completion bounds
    of the compiled labelling (no way back from a label costs less than its bound)."""
    n = view.n_nodes
    allowed = np.ones((n, n), dtype=bool)
    completion, t0, per_bucket = completion_bounds(data, arc_reduced, allowed)
    last_bucket = completion.shape[1] - 1
    latest = view.latest_start + FEASIBILITY_TOL
    back = view.resources_to_depot
    cap = view.capacity + FEASIBILITY_TOL
    horizon = view.horizon + FEASIBILITY_TOL
    tt, svc, ready, res = view.travel_time, view.service, view.ready, view.resource
    arc = arc_reduced
    customers = range(1, n)

    def hopeless(j: int, s: float, c: float) -> bool:
        bucket = min(max(int((s - t0) * per_bucket), 0), last_bucket)
        return c + completion[j, bucket] > threshold

    Label = tuple[float, float, float, tuple[int, ...]]  # start, resource, reduced cost, path
    level: dict[tuple[int, int], list[Label]] = {}
    leave0 = float(ready[0] + svc[0])
    for j in customers:
        s = max(leave0 + tt[0, j], ready[j])
        if s > latest[j] or res[0, j] + back[j] > cap or hopeless(j, s, arc[0, j]):
            continue
        level[(1 << j, j)] = [(s, float(res[0, j]), float(arc[0, j]), (j,))]
    best: dict[int, tuple[float, tuple[int, ...]]] = {}
    seen = 0
    while level:
        for (mask, last), front in level.items():
            for s, r, c, path in front:
                if r + res[last, 0] > cap or s + svc[last] + tt[last, 0] > horizon:
                    continue
                total = c + arc[last, 0]
                if total <= threshold and (mask not in best or total < best[mask][0]):
                    best[mask] = (total, path)
        if len(best) > max_routes:
            return [], False
        nxt: dict[tuple[int, int], list[Label]] = {}
        for (mask, last), front in level.items():
            for s, r, c, path in front:
                seen += 1
                if seen % _CLOCK_EVERY == 0 and time.perf_counter() > deadline:
                    return [], False
                leave = s + svc[last]
                for j in customers:
                    if mask >> j & 1:
                        continue
                    sj = max(leave + tt[last, j], ready[j])
                    rj = r + res[last, j]
                    if sj > latest[j] or rj + back[j] > cap:
                        continue
                    cj = c + arc[last, j]
                    if hopeless(j, sj, cj):
                        continue
                    key = (mask | 1 << j, j)
                    target = nxt.setdefault(key, [])
                    if any(
                        a[0] <= sj + FEASIBILITY_TOL
                        and a[1] <= rj + FEASIBILITY_TOL
                        and a[2] <= cj + 1e-12
                        for a in target
                    ):
                        continue
                    target[:] = [
                        a
                        for a in target
                        if not (
                            sj <= a[0] + FEASIBILITY_TOL
                            and rj <= a[1] + FEASIBILITY_TOL
                            and cj <= a[2] + 1e-12
                        )
                    ]
                    target.append((sj, rj, cj, (*path, j)))
        level = nxt
    return [path for _, path in best.values()], True
