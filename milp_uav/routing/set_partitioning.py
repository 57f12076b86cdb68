"""Exact P4 at the paper's scale: enumerate the feasible routes, then set partitioning on HiGHS.

With the paper's deadlines and mission time a UAV route holds only a handful of CHs,
so every feasible route can be listed (:mod:`milp_uav.routing.enumerate`) and P4 solved
as a set-partitioning MILP over them, lexicographically by successive solves (most CHs
served, then fewest UAVs, then least energy). When the enumeration is complete the
result is a proven optimum of P4; when it hits its budget the routes are only a subset,
the MILP's solution is feasible but not proven, and the record says so (column
generation, :mod:`milp_uav.routing.column_generation`, gives a bound in that case).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

from milp_uav.errors import InputError
from milp_uav.models.p4_set_partitioning import (
    build_p4_sp_model,
    chosen_routes,
    start_from_routes,
    start_is_feasible,
)
from milp_uav.objective import relative_gap
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution, nothing_to_route
from milp_uav.routing.enumerate import (
    DEFAULT_MAX_ROUTES,
    DEFAULT_MAX_SECONDS,
    EnumerationBudget,
    RouteSet,
    enumerate_routes,
)
from milp_uav.routing.exact import LevelRecord
from milp_uav.solve import SolverOptions, solve, solve_lp


@dataclass(frozen=True)
class SetPartitioningOptions:
    """Budgets of the enumeration and limits of the MILP (``time_limit_s``: all levels)."""

    time_limit_s: float = 60.0
    max_routes: int = DEFAULT_MAX_ROUTES
    enumeration_seconds: float = DEFAULT_MAX_SECONDS
    mip_rel_gap: float = 1e-6
    threads: int | None = None
    log: bool = False
    highs_options: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (self.time_limit_s > 0 and math.isfinite(self.time_limit_s)):
            raise InputError(
                f"time limit: must be a positive number of seconds, got {self.time_limit_s!r}"
            )
        EnumerationBudget(self.max_routes, self.enumeration_seconds)  # validates the budget


def solve_set_partitioning(
    instance: RoutingInstance,
    options: SetPartitioningOptions | None = None,
    warm_start: RoutingSolution | None = None,
    route_set: RouteSet | None = None,
) -> RoutingSolution:
    """Enumerate routes (unless given) and solve the set-partitioning MILP level by level."""
    options = options or SetPartitioningOptions()
    start = time.perf_counter()
    if route_set is None:
        route_set = enumerate_routes(
            instance, EnumerationBudget(options.max_routes, options.enumeration_seconds)
        )
    deadline = time.perf_counter() + options.time_limit_s
    details: dict[str, Any] = {
        "routes": len(route_set),
        "enumeration_complete": route_set.complete,
        "enumeration_s": round(route_set.seconds, 3),
        "enumeration_stop": route_set.stop_reason,
        "labels": route_set.labels_created,
        "unreachable": {str(j): r for j, r in route_set.unreachable.items()},
    }
    routes, costs = list(route_set.routes), list(route_set.costs)
    if warm_start is not None and warm_start.value.feasible:
        # an incomplete enumeration may miss the warm start's routes: list them, so the
        # result is never worse than the warm start and the start bounds every level
        details["warm_start_routes_added"] = _add_routes(instance, routes, costs, warm_start.routes)
    reachable = sorted({j for r in routes for j in r})
    incumbent = (
        list(warm_start.routes) if warm_start is not None and warm_start.value.feasible else None
    )

    def run(model: Any, start_routes: Any, method: str) -> SolveInfo:
        solver_options = SolverOptions(
            time_limit_s=max(deadline - time.perf_counter(), 0.5),
            mip_rel_gap=options.mip_rel_gap,
            threads=options.threads,
            log=options.log,
            highs_options=options.highs_options,
        )
        if method.endswith("served") or not start_routes:
            ws = start_from_routes(model, start_routes) if start_routes else None
            return solve(model, solver_options, warm_start=ws, method=method)
        return solve_with_column_elimination(model, start_routes, solver_options, method, details)

    if instance.objective == "cost":
        missing = sorted(set(instance.customers) - set(reachable))
        if missing:
            info = SolveInfo(
                "highs-sp",
                Termination.INFEASIBLE,
                SolutionStatus.NONE,
                runtime_s=time.perf_counter() - start,
                details=details,
                message=f"infeasible because customers {missing[:10]} are on no "
                "feasible route" + ("" if route_set.complete else " found within the budget"),
            )
            return RoutingSolution.of(instance, [], info)
    if not routes:
        return nothing_to_route(instance, "highs-sp", start, details)

    levels: list[LevelRecord] = []
    if instance.objective == "cost":
        model = build_p4_sp_model(
            routes,
            costs,
            partition=True,
            objective="total_cost",
            name=instance.name,
            fleet_limit=instance.max_vehicles,
        )
    else:
        if instance.max_vehicles is None or instance.max_vehicles >= len(reachable):
            served_target = len(reachable)
            levels.append(LevelRecord("served", float(served_target), float(served_target), None))
        else:
            model = build_p4_sp_model(
                routes,
                costs,
                objective="served",
                name=instance.name,
                fleet_limit=instance.max_vehicles,
            )
            info = run(model, incumbent, "highs-sp-served")
            if not info.has_solution:
                return _finish(
                    instance,
                    [],
                    [*levels, LevelRecord("served", None, None, info)],
                    start,
                    details,
                    route_set.complete,
                    options,
                )
            incumbent = chosen_routes(model)
            served_target = round(info.objective or 0)
            bound = math.floor(info.best_bound + 1e-6) if info.best_bound is not None else None
            levels.append(LevelRecord("served", float(served_target), bound, info))
        everyone = served_target == len(reachable)
        model = build_p4_sp_model(
            routes,
            costs,
            partition=everyone,
            objective="fleet",
            min_served=None if everyone else served_target,
            name=instance.name,
            fleet_limit=instance.max_vehicles,
        )
        info = run(model, incumbent, "highs-sp-fleet")
        if not info.has_solution:
            return _finish(
                instance,
                incumbent or [],
                [*levels, LevelRecord("vehicles", None, None, info)],
                start,
                details,
                route_set.complete,
                options,
            )
        incumbent = chosen_routes(model)
        fleet_target = round(info.objective or 0)
        incumbent = _cheapest(
            instance,
            [incumbent, warm_start.routes if warm_start else None],
            served_target,
            fleet_target,
        )
        bound = math.ceil(info.best_bound - 1e-6) if info.best_bound is not None else None
        levels.append(LevelRecord("vehicles", float(fleet_target), bound, info))
        model = build_p4_sp_model(
            routes,
            costs,
            partition=everyone,
            objective="total_cost",
            min_served=None if everyone else served_target,
            max_vehicles=fleet_target,
            name=instance.name,
            fleet_limit=instance.max_vehicles,
        )
    info = run(model, incumbent, "highs-sp-cost")
    if info.has_solution:
        incumbent = chosen_routes(model)
    levels.append(LevelRecord("cost", info.objective, info.best_bound, info))
    return _finish(instance, incumbent or [], levels, start, details, route_set.complete, options)


def _add_routes(
    instance: RoutingInstance,
    routes: list[tuple[int, ...]],
    costs: list[float],
    extra: Any,
) -> int:
    """Add feasible routes whose customer set is not listed, or cheaper orders of one that is."""
    from milp_uav.problems.routing import evaluate_routes

    index = {frozenset(r): k for k, r in enumerate(routes)}
    added = 0
    for route in extra:
        value = evaluate_routes(instance, [tuple(route)])
        if not value.feasible:
            continue
        k = index.get(frozenset(route))
        if k is None:
            index[frozenset(route)] = len(routes)
            routes.append(tuple(route))
            costs.append(float(value.cost))
            added += 1
        elif value.cost < costs[k] - 1e-9 * max(1.0, abs(costs[k])):
            routes[k], costs[k] = tuple(route), float(value.cost)
    return added


def _cheapest(
    instance: RoutingInstance, candidates: list[Any], served: int, vehicles: int
) -> list[tuple[int, ...]]:
    """The cheapest candidate route set that serves ``served`` with at most ``vehicles``."""
    from milp_uav.problems.routing import evaluate_routes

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
    model: Any,
    incumbent: list[tuple[int, ...]],
    options: SolverOptions,
    method: str,
    details: dict[str, Any],
) -> SolveInfo:
    """Solve a minimisation level, first removing routes that cannot beat the incumbent.

    With the LP optimum z and reduced costs d (duals y), any integer solution x costs at
    least z + d_k for every route k it flies with d_k >= 0 (c x >= y b + d x, and the
    routes at their upper bound only add). A route with z + d_k above the incumbent's
    value U cannot be in any solution that is at least as good, so it is fixed to 0;
    the optimum and the bound of what remains are the optimum and a bound of the whole
    model. If the objective is integral and ceil(z) reaches U, the incumbent is optimal
    without any branching.
    """
    import pyomo.environ as pyo

    start = time.perf_counter()
    ws = start_from_routes(model, incumbent)
    objective = next(model.component_data_objects(pyo.Objective, active=True))
    # a start that is not a feasible point (a route not listed, a CH left out of a
    # partition) bounds nothing: its value must not prove or eliminate anything
    upper = _value_of(model, objective, ws) if start_is_feasible(model, incumbent) else None
    lp = solve_lp(model, options)
    name = method.rsplit("-", 1)[-1]
    record: dict[str, Any] = {"lp_bound": lp.info.objective, "incumbent": upper}
    if not lp.info.has_solution or upper is None:
        details[f"elimination_{name}"] = record
        remaining = max(options.time_limit_s - (time.perf_counter() - start), 0.5)
        return solve(model, replace(options, time_limit_s=remaining), warm_start=ws, method=method)
    z = float(lp.info.objective or 0.0)
    integral = all(abs(c - round(c)) < 1e-9 for c in _objective_coefficients(model, objective))
    if integral and math.ceil(z - 1e-6) >= round(upper):
        record["proven_by_lp"] = True
        details[f"elimination_{name}"] = record
        for var, value in ws:
            var.set_value(value)
        return SolveInfo(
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
    slack = 1e-7 * max(1.0, abs(upper))
    removed = 0
    for k in model.ROUTES:
        d = lp.reduced_costs.get(model.use[k], 0.0)
        if d >= 0 and z + d > upper + slack:
            model.use[k].fix(0)
            removed += 1
    record.update({"routes_removed": removed, "routes_kept": len(model.ROUTES) - removed})
    details[f"elimination_{name}"] = record
    # the LP and the elimination count against the same time limit as the MILP
    remaining = max(options.time_limit_s - (time.perf_counter() - start), 0.5)
    info = solve(model, replace(options, time_limit_s=remaining), warm_start=ws, method=method)
    bound = info.best_bound
    if bound is not None:
        bound = max(bound, z)
    return SolveInfo(
        info.method,
        info.termination,
        info.status,
        info.objective,
        bound,
        relative_gap(info.objective, bound),
        time.perf_counter() - start,
        info.time_limit_s,
        info.message,
        {**info.details, "lp_bound": z},
    )


def _objective_coefficients(model: Any, objective: Any) -> list[float]:
    from pyomo.repn import generate_standard_repn

    repn = generate_standard_repn(objective.expr, compute_values=True)
    return [float(c) for c in repn.linear_coefs]


def _value_of(model: Any, objective: Any, start: list[tuple[Any, float]]) -> float | None:
    """The objective's value at a start (None without one)."""
    import pyomo.environ as pyo

    if not any(v > 0.5 for _, v in start):
        return None
    saved = [(var, var.value) for var, _ in start]
    for var, value in start:
        var.set_value(value)
    try:
        return float(pyo.value(objective.expr))
    finally:
        for var, value in saved:
            var.set_value(value)


def _finish(
    instance: RoutingInstance,
    routes: list[tuple[int, ...]],
    levels: list[LevelRecord],
    start: float,
    details: dict[str, Any],
    complete: bool,
    options: SetPartitioningOptions,
) -> RoutingSolution:
    """One record for all levels; without a complete enumeration nothing is proven."""
    solution = RoutingSolution.of(
        instance, routes, SolveInfo("highs-sp", Termination.COMPLETED, SolutionStatus.NONE)
    )
    solved = [lv for lv in levels if lv.info is not None]
    all_optimal = all(lv.info.proven_optimal for lv in solved if lv.info is not None)
    open_level = next(
        (lv for lv in solved if lv.info is not None and not lv.info.proven_optimal), None
    )
    has = bool(solution.routes) or bool(levels and levels[-1].value is not None)
    terminations = [lv.info.termination for lv in solved if lv.info is not None]
    if Termination.INFEASIBLE in terminations:
        termination = Termination.INFEASIBLE
    elif all_optimal and complete:
        termination = Termination.OPTIMAL
    elif Termination.INTERRUPTED in terminations:
        termination = Termination.INTERRUPTED
    elif Termination.TIME_LIMIT in terminations:
        termination = Termination.TIME_LIMIT
    else:
        termination = Termination.COMPLETED  # optimal over an incomplete route set: not proven
    proven = termination is Termination.OPTIMAL
    objective = solution.value.cost if has else None
    cost_level = levels[-1] if levels and levels[-1].name == "cost" else None
    bound = cost_level.bound if proven and cost_level is not None else None
    if not complete:
        gap, gap_level = None, "enumeration"
    elif open_level is None:
        gap, gap_level = relative_gap(objective, bound), None
    else:
        gap_level = open_level.name
        gap = relative_gap(open_level.value, open_level.bound, maximise=open_level.name == "served")
        if open_level is cost_level:
            bound = cost_level.bound
    message = (
        ""
        if complete
        else (
            "route enumeration incomplete ("
            + str(details["enumeration_stop"])
            + "): the solution is feasible, optimality not proven"
        )
    )
    info = SolveInfo(
        method="highs-sp",
        termination=termination,
        status=SolutionStatus.OPTIMAL
        if proven
        else (SolutionStatus.FEASIBLE if has else SolutionStatus.NONE),
        objective=objective,
        best_bound=bound,
        gap=gap,
        runtime_s=time.perf_counter() - start,
        time_limit_s=options.time_limit_s,
        message=message,
        details={
            **details,
            "levels": {lv.name: lv.to_dict() for lv in levels},
            "gap_level": gap_level,
            "served": solution.value.served,
            "vehicles": solution.value.vehicles,
        },
    )
    return RoutingSolution(solution.routes, solution.value, info)
