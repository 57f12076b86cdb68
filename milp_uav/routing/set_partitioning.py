"""Exact P4 at the paper's scale: enumerate the feasible routes, then set partitioning on HiGHS.

With the paper's deadlines and mission time a UAV route holds only a handful of CHs,
so every feasible route can be listed (:mod:`milp_uav.routing.enumerate`) and P4 solved
as a set-partitioning MILP over them, lexicographically by successive solves (most CHs
served, then fewest UAVs, then least energy). When the enumeration is complete the
result is a proven optimum of P4. When it hits its budget the routes are only a subset:
the MILP's solution is feasible, its bounds are those of the subset and prove nothing,
so the time left goes to column generation's LP bounds
(:mod:`milp_uav.routing.column_generation`), which are valid for all routes; a level is
proven only if such a bound meets its value, and the record says which levels are.

The time limit bounds everything: the enumeration gets at most half of it, then the
levels share what is left. The model is built directly in matrix form
(:func:`~milp_uav.models.p4_set_partitioning.sp_matrices`): a Pyomo model of a few
hundred thousand routes takes longer to build than many time limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from milp_uav.models.p4_set_partitioning import n_cover_rows, sp_matrices
from milp_uav.objective import relative_gap
from milp_uav.problems.routing import (
    RoutingInstance,
    evaluate_route,
    evaluate_routes,
    unreachable_customers,
)
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution, nothing_to_route
from milp_uav.routing.enumerate import (
    DEFAULT_MAX_ROUTES,
    DEFAULT_MAX_SECONDS,
    EnumerationBudget,
    RouteSet,
    enumerate_routes,
    work_budget,
)
from milp_uav.routing.lexicographic import (
    MIN_LEVEL_S,
    LevelKind,
    LevelOutcome,
    LevelRecord,
    LevelTargets,
    Routes,
    RunClock,
    finish_levels,
    finish_unservable,
    solve_levels,
    time_left,
)
from milp_uav.routing.sp_cuts import TightenedLp, tighten_with_subset_rows
from milp_uav.solve import CompiledModel, SolverOptions, solve_compiled, solve_lp_compiled
from milp_uav.work import active_work

# Share of the time limit the enumeration may use; the levels get the rest.
ENUMERATION_SHARE = 0.5
# HiGHS 1.16's MIP presolve does not check the time limit on wide set-partitioning
# models (measured on C101, 25 customers: 86 s for a 10 s limit at 82,505 routes), nor
# does its feasibility-jump heuristic on wider ones (210 s at 209,138 routes).
# Share of the time after an incomplete enumeration kept for column generation's bounds.
BOUND_SHARE = 1 / 3
LARGE_MODEL_COLUMNS = 25_000
HUGE_MODEL_COLUMNS = 100_000
# Of a minimisation level's time, the share its LP may spend on subset-row cuts.
SUBSET_ROW_SHARE = 0.3


@dataclass(frozen=True)
class SetPartitioningOptions(SolverOptions):
    """The solver settings (``time_limit_s``: everything) and the enumeration's budgets."""

    max_routes: int = DEFAULT_MAX_ROUTES
    enumeration_seconds: float = DEFAULT_MAX_SECONDS

    def __post_init__(self) -> None:
        super().__post_init__()
        EnumerationBudget(self.max_routes, self.enumeration_seconds)  # validates the budget


@dataclass
class _Columns:
    """The route list of the master, indexed by customer set."""

    routes: list[tuple[int, ...]]
    costs: list[float]

    def __post_init__(self) -> None:
        self.index = {frozenset(r): k for k, r in enumerate(self.routes)}

    def add(self, instance: RoutingInstance, extra: Any) -> int:
        """Add feasible routes of a customer set not listed, or cheaper orders of one that is."""
        added = 0
        for route in extra:
            value = evaluate_route(instance, tuple(route))  # alone, not as a route set
            if not value.feasible:
                continue
            k = self.index.get(frozenset(route))
            if k is None:
                self.index[frozenset(route)] = len(self.routes)
                self.routes.append(tuple(route))
                self.costs.append(float(value.cost))
                added += 1
            elif value.cost < self.costs[k] - 1e-9 * max(1.0, abs(self.costs[k])):
                self.routes[k], self.costs[k] = tuple(route), float(value.cost)
        return added

    def vector(self, routes: Any) -> np.ndarray | None:
        """The 0/1 column vector of a route set, None if one of its routes is not listed."""
        x = np.zeros(len(self.routes))
        for r in routes or []:
            k = self.index.get(frozenset(r))
            if k is None:
                return None
            x[k] = 1.0
        return x


def solve_set_partitioning(
    instance: RoutingInstance,
    options: SetPartitioningOptions | None = None,
    warm_start: RoutingSolution | None = None,
    route_set: RouteSet | None = None,
    *,
    started: float | None = None,
) -> RoutingSolution:
    """Enumerate routes (unless given) and solve the set-partitioning MILP level by level.

    ``started``: when the caller's clock started (its warm start counts against the limit).
    """
    options = options or SetPartitioningOptions()
    clock = RunClock.start(options.time_limit_s, started)
    if route_set is None:
        seconds = ENUMERATION_SHARE * time_left(clock.deadline)
        if active_work() is None:  # a work limit counts labels instead
            seconds = min(options.enumeration_seconds, seconds)
        route_set = enumerate_routes(instance, work_budget(options.max_routes, seconds))
    details: dict[str, Any] = {
        "routes": len(route_set),
        "enumeration_complete": route_set.complete,
        "enumeration_s": round(route_set.seconds, 3),
        "enumeration_stop": route_set.stop_reason,
        "labels": route_set.labels_created,
        "unreachable": {str(j): r for j, r in route_set.unreachable.items()},
    }
    columns = _Columns(list(route_set.routes), [float(c) for c in route_set.costs])
    incumbent = (
        [tuple(r) for r in warm_start.routes]
        if warm_start is not None and warm_start.value.feasible
        else None
    )
    if incumbent is not None:
        # an incomplete enumeration may miss the warm start's routes: list them, so the
        # result is never worse than the warm start and the start bounds every level
        details["warm_start_routes_added"] = columns.add(instance, incumbent)
    return _solve_route_list(instance, columns, route_set, options, incumbent, clock, details)


def _solve_route_list(
    instance: RoutingInstance,
    columns: _Columns,
    route_set: RouteSet,
    options: SetPartitioningOptions,
    incumbent: Routes | None,
    clock: RunClock,
    details: dict[str, Any],
) -> RoutingSolution:
    """The levels over the listed routes; column generation's bounds if the list is partial."""
    complete = route_set.complete
    method = options.method_name("sp")
    message = (
        ""
        if complete
        else f"route enumeration incomplete ({route_set.stop_reason}): the levels' bounds "
        "come from column generation"
    )
    reachable = sorted({j for r in columns.routes for j in r})
    missing = sorted(set(instance.customers) - set(reachable))
    if instance.objective == "cost" and missing:
        not_proven = "" if complete else " found within the budget (not proven)"
        return finish_unservable(
            instance,
            missing,
            method=method,
            clock=clock,
            details=details,
            reason="are on no feasible route" + not_proven,
            proven=complete,
        )
    if not columns.routes:
        if complete:
            return nothing_to_route(instance, method, clock.started, details)
        return finish_levels(
            instance,
            incumbent or [],
            [],
            method=method,
            clock=clock,
            details=details,
            message=message,
        )
    solver = _Solver(instance, columns, options, details, reachable, complete)

    def revise(levels: list[LevelRecord], routes: Routes | None) -> list[LevelRecord]:
        # with per-leg speeds, column generation prices the free-speed relaxation: its
        # bounds hold for the speed model [SPEED.relax]
        relaxed = instance.with_free_speeds()
        return _bounds_by_column_generation(relaxed, levels, routes, clock.deadline, details)

    return solve_levels(
        instance,
        solver,
        incumbent,
        method=method,
        clock=clock,
        details=details,
        # an incomplete list needs column generation's bounds: keep a share of the time
        levels_deadline=None
        if complete
        else clock.deadline - BOUND_SHARE * time_left(clock.deadline),
        revise=None if complete else revise,
        message=message,
    )


class _Solver:
    """One level's MILP over one route list (a :class:`LevelSolve`).

    A level's bound counts only with a complete route list.
    """

    def __init__(
        self,
        instance: RoutingInstance,
        columns: _Columns,
        options: SetPartitioningOptions,
        details: dict[str, Any],
        reachable: list[int],
        complete: bool,
    ) -> None:
        self.instance = instance
        self.columns = columns
        self.options = options
        self.details = details
        self.reachable = reachable
        self.complete = complete
        # customers not provably unreachable: served <= these, even with an incomplete list
        self.n_candidates = len(instance.customers) - len(unreachable_customers(instance))

    def model(self, objective: str, **rows: Any) -> CompiledModel:
        return sp_matrices(
            self.columns.routes,
            self.columns.costs,
            objective=objective,
            fleet_limit=self.instance.max_vehicles,
            **rows,
        )

    def run(
        self, compiled: CompiledModel, incumbent: Any, method: str, deadline: float
    ) -> tuple[SolveInfo, list[tuple[int, ...]] | None]:
        options = self.options.for_solve(max(time_left(deadline), MIN_LEVEL_S))
        x = self.columns.vector(incumbent) if incumbent else None
        if method.endswith("served") or x is None:
            info, values = solve_compiled(
                compiled,
                _wide_model_options(options, len(compiled.columns)),
                warm_start=_start(x),
                method=method,
            )
        else:
            info, values = solve_with_column_elimination(compiled, x, options, method, self.details)
        chosen = (
            [self.columns.routes[k] for k in np.flatnonzero(values > 0.5)]
            if values is not None
            else None
        )
        return info, chosen

    def outcome(self, value: float | None, info: SolveInfo, routes: Routes | None) -> LevelOutcome:
        """The level's outcome: its bound and proof count only with a complete route list."""
        bound = info.best_bound if self.complete else None
        proven = self.complete and info.proven_optimal
        return LevelOutcome(value, bound, routes, info, proven=proven)

    def settled(
        self, kind: LevelKind, targets: LevelTargets, incumbent: Routes | None
    ) -> LevelOutcome | None:
        """Most customers served: trivially every reachable one when each has a route of
        its own and the fleet limit does not bind."""
        if kind is not LevelKind.SERVED:
            return None
        cap = self.instance.max_vehicles
        singles = all(frozenset((j,)) in self.columns.index for j in self.reachable)
        if not singles or (cap is not None and cap < len(self.reachable)):
            return None
        served = len(self.reachable)
        # served <= customers not provably unreachable; with a complete list, = reachable
        proven = self.complete or served == self.n_candidates
        bound = float(served) if proven else None
        return LevelOutcome(float(served), bound, incumbent, None, proven=proven)

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        if self.instance.objective == "cost":
            model = self.model("total_cost", partition=True)
            info, chosen = self.run(model, incumbent, "highs-sp-cost", deadline)
            if info.termination is Termination.INFEASIBLE and self.complete:
                # no partition of all customers into listed routes
                return LevelOutcome(None, None, [], info, infeasible=True, message=self.no_cover())
            return self.outcome(info.objective, info, chosen or incumbent)
        if kind is LevelKind.SERVED:
            return self.served_level(deadline, incumbent)
        everyone = targets.served == len(self.reachable)
        rows: dict[str, Any] = {
            "partition": everyone,
            "min_served": None if everyone else targets.served,
        }
        if kind is LevelKind.VEHICLES:
            info, chosen = self.run(
                self.model("fleet", **rows), incumbent, "highs-sp-fleet", deadline
            )
            if chosen is None:
                return self.outcome(None, info, incumbent)
            fleet = round(info.objective or 0)
            assert targets.served is not None
            routes = _cheapest(self.instance, [chosen, incumbent], targets.served, fleet)
            return self.outcome(float(fleet), info, routes)
        model = self.model("total_cost", max_vehicles=targets.vehicles, **rows)
        info, chosen = self.run(model, incumbent, "highs-sp-cost", deadline)
        return self.outcome(info.objective, info, chosen or incumbent)

    def served_level(self, deadline: float, incumbent: Routes | None) -> LevelOutcome:
        info, chosen = self.run(self.model("served"), incumbent, "highs-sp-served", deadline)
        if chosen is None:
            return self.outcome(None, info, incumbent)
        served = round(info.objective or 0)
        if not self.complete and served == self.n_candidates:
            return LevelOutcome(float(served), float(served), chosen, info, proven=True)
        return self.outcome(float(served), info, chosen)

    def no_cover(self) -> str:
        message = "infeasible: no set of feasible routes serves every customer"
        if self.instance.max_vehicles is not None:
            message += f" within the fleet limit of {self.instance.max_vehicles}"
        return message


def _start(x: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    if x is None:
        return None
    return np.arange(len(x), dtype=np.int32), x


def _wide_model_options(options: SolverOptions, n_columns: int) -> SolverOptions:
    """Switch off the parts of HiGHS that ignore the time limit on wide models."""
    extra: dict[str, Any] = {}
    if n_columns > LARGE_MODEL_COLUMNS:
        extra["presolve"] = "off"
    if n_columns > HUGE_MODEL_COLUMNS:
        extra["mip_heuristic_run_feasibility_jump"] = False
    if not extra:
        return options
    return replace(options, highs_options={**extra, **options.highs_options})


def _cheapest(
    instance: RoutingInstance, candidates: list[Any], served: int, vehicles: int
) -> list[tuple[int, ...]]:
    """The cheapest candidate route set that serves ``served`` with at most ``vehicles``."""
    best: tuple[float, list[tuple[int, ...]]] | None = None
    for routes in candidates:
        if not routes:
            continue
        value = evaluate_routes(instance, list(routes))
        fits = value.feasible and value.served >= served and value.vehicles <= vehicles
        if fits and (best is None or value.cost < best[0]):
            best = (value.cost, [tuple(r) for r in routes])
    return best[1] if best is not None else [tuple(r) for r in candidates[0]]


def solve_with_column_elimination(
    compiled: CompiledModel,
    incumbent: np.ndarray,
    options: SolverOptions,
    method: str,
    details: dict[str, Any],
    *,
    subset_rows: bool = False,
) -> tuple[SolveInfo, np.ndarray | None]:
    """Solve a minimisation level, first removing routes that cannot beat the incumbent.

    With the LP optimum z and reduced costs d (duals y), any integer solution x costs at
    least z + d_k for every route k it flies with d_k >= 0 (c x >= y b + d x, and the
    routes at their upper bound only add). A route with z + d_k above the incumbent's
    value U cannot be in any solution that is at least as good, so it is removed; the
    optimum and the bound of what remains are the optimum and a bound of the whole
    model. If the objective is integral and ceil(z) reaches U, the incumbent is optimal
    without any branching. All of this needs z to be the LP's optimum: an LP stopped
    by its time limit (or any other non-optimal LP) proves and removes nothing.

    With ``subset_rows`` (a set-partitioning model whose routes are all listed), the LP
    is first tightened by subset-row cuts (:mod:`milp_uav.routing.sp_cuts`) in a share of
    the time; the cuts stay in the MILP. Valid inequalities keep every integer point, so
    the tighter LP's bound and reduced costs serve the same argument.
    """
    start = time.perf_counter()
    # a start that is not a feasible point (a CH left out of a partition, a level row
    # broken) bounds nothing: its value must not prove or eliminate anything
    feasible = compiled.is_feasible_point(incumbent)
    upper = float(compiled.cost @ incumbent + compiled.offset) if feasible else None
    name = method.rsplit("-", 1)[-1]
    record: dict[str, Any] = {"incumbent": upper}
    details[f"elimination_{name}"] = record

    def left() -> float:
        return max(options.time_limit_s - (time.perf_counter() - start), MIN_LEVEL_S)

    def plain() -> tuple[SolveInfo, np.ndarray | None]:
        return solve_compiled(
            compiled,
            _wide_model_options(replace(options, time_limit_s=left()), len(compiled.columns)),
            warm_start=_start(incumbent),
            method=method,
        )

    if upper is None:
        return plain()
    cost = compiled.cost
    integral = bool(np.all(np.abs(cost - np.round(cost)) < 1e-9))
    # an LP bound from which the incumbent is optimal without branching
    enough = round(upper) - 1.0 + 1e-6 if integral else None
    lp = _lp_bound(compiled, options, upper, enough, left, subset_rows=subset_rows)
    record.update(lp.record)
    z, d = lp.objective, lp.column_duals
    if z is None or d is None:
        record["lp_used"] = False
        return plain()
    if integral and math.ceil(z - 1e-6) >= round(upper):
        record["proven_by_lp"] = True
        info = SolveInfo(
            method,
            Termination.OPTIMAL,
            SolutionStatus.OPTIMAL,
            objective=upper,
            best_bound=upper,
            gap=0.0,
            runtime_s=time.perf_counter() - start,
            time_limit_s=options.time_limit_s,
            details={"lp_bound": z, "proven_by": "ceil of the LP bound"},
        )
        return info, incumbent
    slack = 1e-7 * max(1.0, abs(upper))
    removable = (d >= 0) & (z + d > upper + slack) & (incumbent < 0.5)
    keep = np.flatnonzero(~removable)
    record.update({"routes_removed": int(removable.sum()), "routes_kept": len(keep)})
    # with the cut rows, if any: every integer point meets them
    reduced = lp.compiled.subset(keep)
    # the LP and the elimination count against the same time limit as the MILP
    sub_options = _wide_model_options(replace(options, time_limit_s=left()), len(keep))
    info, sub_values = solve_compiled(
        reduced,
        sub_options,
        warm_start=(np.arange(len(keep), dtype=np.int32), incumbent[keep]),
        method=method,
    )
    values = None
    if sub_values is not None:
        values = np.zeros(len(compiled.columns))
        values[keep] = sub_values
    bound = info.best_bound
    if bound is not None:
        bound = max(bound, z)
    info = replace(
        info,
        best_bound=bound,
        gap=relative_gap(info.objective, bound),
        runtime_s=time.perf_counter() - start,
        details={**info.details, "lp_bound": z},
    )
    return info, values


def _lp_bound(
    compiled: CompiledModel,
    options: SolverOptions,
    upper: float,
    enough: float | None,
    left: Callable[[], float],
    *,
    subset_rows: bool,
) -> TightenedLp:
    """The level's LP bound and reduced costs, tightened by subset-row cuts if asked."""
    if subset_rows and n_cover_rows(compiled):
        return tighten_with_subset_rows(
            compiled, options, upper=upper, enough=enough, seconds=SUBSET_ROW_SHARE * left()
        )
    lp = solve_lp_compiled(compiled, options)
    record = {"lp_bound": lp.info.objective, "lp_termination": lp.info.termination.value}
    if lp.info.termination is not Termination.OPTIMAL or lp.col_duals is None:
        return TightenedLp(compiled, None, None, record=record)
    return TightenedLp(compiled, float(lp.info.objective or 0.0), lp.col_duals, record=record)


def _bounds_by_column_generation(
    instance: RoutingInstance,
    levels: list[LevelRecord],
    incumbent: Routes | None,
    deadline: float,
    details: dict[str, Any],
) -> list[LevelRecord]:
    """Valid bounds for the levels of an incomplete enumeration, in the time left.

    Column generation prices over all routes, so its bound (from a complete pricing
    only) holds for P4, where the MILP's bound over the listed routes does not. Levels
    are bounded in order until one stays open (its gap is the one reported).
    """
    from milp_uav.routing.column_generation import (
        ColumnGenerationOptions,
        level_spec,
        ng_neighbourhoods,
        price_level,
    )

    unreachable = unreachable_customers(instance)
    customers = [j for j in instance.customers if j not in unreachable]
    if not customers or time_left(deadline) < MIN_LEVEL_S:
        return levels
    options = ColumnGenerationOptions(time_limit_s=max(time_left(deadline), 0.1))
    ng = ng_neighbourhoods(instance, customers, options.ng_size or len(customers))
    pool: dict[tuple[int, ...], float] = {}
    for r in incumbent or []:
        pool[tuple(r)] = float(evaluate_route(instance, tuple(r)).cost)
    for j in customers:
        value = evaluate_route(instance, (j,))
        if value.feasible:
            pool[(j,)] = float(value.cost)
    out: list[LevelRecord] = []
    targets = LevelTargets()
    for level in levels:
        proven_before = all(lv.proven for lv in out)
        if level.proven or level.value is None or not proven_before:
            out.append(level)
            if level.value is not None:
                targets = targets.after(level.kind, level.value)
            continue
        spec = level_spec(instance, level.kind, targets, len(customers))
        lp = price_level(instance, customers, spec, pool, ng, options, deadline)
        bound = level.kind.integral_bound(lp.bound)
        proven = level.kind.meets(level.value, bound)
        out.append(replace(level, bound=bound, proven=proven))
        details[f"cg_bound_{level.name}"] = {"bound": bound, "converged": lp.converged}
        targets = targets.after(level.kind, level.value)
        if not proven or time_left(deadline) < MIN_LEVEL_S:
            out += levels[len(out) :]
            break
    return out
