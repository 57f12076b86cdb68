"""Exact P4 with the arc-based MILP on HiGHS: lexicographic by successive solves.

Level 1 serves the most customers (skipped when it is trivially every reachable one:
with no fleet limit, each reachable customer could have a vehicle of its own); level 2
uses the fewest vehicles among those; level 3 spends the least energy with that fleet.
Each level is warm-started from the previous level's solution (and level 1 from an
optional heuristic solution). The whole run shares one time limit; if a level stops on
it, the later levels fix the best value found so far, and the result says at which
level the gap is open. The levels are run by :mod:`milp_uav.routing.lexicographic`;
this module solves one level of the arc model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from milp_uav.models.p4_arc import (
    arc_model_data,
    build_p4_arc_model,
    routes_from_model,
    start_values,
)
from milp_uav.problems.routing import RoutingInstance, served_alone
from milp_uav.result import SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution, nothing_to_route
from milp_uav.routing.lexicographic import (
    MIN_LEVEL_S,
    LevelKind,
    LevelOutcome,
    LevelTargets,
    Routes,
    RunClock,
    finish_unservable,
    solve_levels,
    time_left,
)
from milp_uav.solve import SolverOptions, solve


@dataclass(frozen=True)
class ArcMilpOptions(SolverOptions):
    """The solver settings (``time_limit_s`` bounds all levels together) and model options."""

    fleet_rows: bool = True
    two_cycle_rows: bool = True


def solve_arc_milp(
    instance: RoutingInstance,
    options: ArcMilpOptions | None = None,
    warm_start: RoutingSolution | None = None,
    *,
    started: float | None = None,
) -> RoutingSolution:
    """Solve the instance with the arc MILP; never raises on limits or infeasibility.

    ``started``: when the caller's clock started (its warm start counts against the limit).
    """
    options = options or ArcMilpOptions()
    clock = RunClock.start(options.time_limit_s, started)
    data = arc_model_data(instance)
    details: dict[str, Any] = {
        "arcs": len(data.arcs),
        "arcs_total": data.arcs_total,
        "arcs_removed_time": data.arcs_removed_time,
        "arcs_removed_resource": data.arcs_removed_resource,
        "unreachable": {str(j): r for j, r in data.unreachable.items()},
    }
    if instance.objective == "cost" and data.unreachable:
        return finish_unservable(
            instance,
            list(data.unreachable),
            method=options.method_name("arc"),
            clock=clock,
            details=details,
        )
    if not data.customers:
        return nothing_to_route(instance, options.method_name("arc"), clock.started, details)
    incumbent = (
        list(warm_start.routes) if warm_start is not None and warm_start.value.feasible else None
    )
    return solve_levels(
        instance,
        _ArcLevels(instance, options, data),
        incumbent,
        method=options.method_name("arc"),
        clock=clock,
        details=details,
        # a 'cost' instance's one level always runs (a short solve of it may still prove it)
        min_level_s=None if instance.objective == "cost" else MIN_LEVEL_S,
    )


class _ArcLevels:
    """One level of the arc model, warm-started from the incumbent (a :class:`LevelSolve`)."""

    def __init__(self, instance: RoutingInstance, options: ArcMilpOptions, data: Any) -> None:
        self.instance = instance
        self.options = options
        self.data = data

    def build(self, kind: LevelKind, targets: LevelTargets) -> Any:
        return build_p4_arc_model(
            self.instance,
            objective=_OBJECTIVES[kind],
            min_served=targets.served,
            max_vehicles=targets.vehicles,
            fleet_rows=self.options.fleet_rows,
            two_cycle_rows=self.options.two_cycle_rows,
            data=self.data,
        )

    def run(self, model: Any, routes: Routes | None, kind: LevelKind, deadline: float) -> SolveInfo:
        ws = start_values(model, self.instance, routes) if routes is not None else None
        return solve(
            model,
            self.options.for_solve(max(time_left(deadline), MIN_LEVEL_S)),
            warm_start=ws,
            method=_METHODS[kind],
        )

    def settled(
        self, kind: LevelKind, targets: LevelTargets, incumbent: Routes | None
    ) -> LevelOutcome | None:
        """Most customers served is trivially all of them when each can have a vehicle of its
        own (no binding fleet limit, every customer's own route feasible)."""
        reachable = len(self.data.customers)
        limit = self.instance.max_vehicles
        if kind is not LevelKind.SERVED or (limit is not None and limit < reachable):
            return None
        if not set(self.data.customers) <= served_alone(self.instance):
            return None
        if incumbent is not None and sum(len(r) for r in incumbent) < reachable:
            incumbent = None  # it does not reach level 1's optimum: no use as a start below
        return LevelOutcome(float(reachable), float(reachable), incumbent, None, proven=True)

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        model = self.build(kind, targets)
        info = self.run(model, incumbent, kind, deadline)
        if self.instance.objective == "cost" and info.termination is Termination.INFEASIBLE:
            # every customer must be served and the model (all of P4, nothing restricted) says no
            return LevelOutcome(None, None, [], info, infeasible=True)
        if not info.has_solution:
            value = info.objective if kind is LevelKind.COST else None
            return LevelOutcome(value, info.best_bound, incumbent, info)
        value = info.objective if kind is LevelKind.COST else float(round(info.objective or 0))
        routes = routes_from_model(model)
        return LevelOutcome(value, info.best_bound, routes, info, proven=info.proven_optimal)


_OBJECTIVES = {
    LevelKind.SERVED: "served",
    LevelKind.VEHICLES: "fleet",
    LevelKind.COST: "total_cost",
}
_METHODS = {
    LevelKind.SERVED: "highs-arc-served",
    LevelKind.VEHICLES: "highs-arc-fleet",
    LevelKind.COST: "highs-arc-cost",
}
