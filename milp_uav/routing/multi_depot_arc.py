"""Router ``milp`` on a coupled dock component: the depot-indexed arc MILP on HiGHS.

The levels of P4 in turn on :func:`milp_uav.models.p4_arc_depots.build_md_arc_model`
(formulations/multi-dock.md, "The coupled arc model"): most CHs served (settled without a
solve when no fleet limit can bind: every CH of the component reaches some dock alone),
then fewest vehicles with that many served, then least energy with both fixed; once every
reachable CH is served the later levels partition them ([MD.arc.once] with = 1). The first
level is warm-started from the assign-then-route heuristic [MD.assign] with OR-Tools'
greedy descent (it stops at its first local optimum, well inside the short budget), each
later level from the previous one's routes. The levels share one time limit; each records
HiGHS's own termination, bound and proof, joined as the coupled set partitioning joins its
levels.

Least-energy speeds (``instance.speeds``) are refused in one line: the arc model prices
each arc at one speed, and its proof would be about the fixed-speed restriction only;
``exact`` and ``sp`` price every route at its own speeds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from milp_uav.errors import InputError
from milp_uav.models.p4_arc_depots import (
    build_md_arc_model,
    dock_arc_data,
    md_routes_from_model,
    md_start_values,
)
from milp_uav.options import options_object
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.result import SolveInfo
from milp_uav.routing.base import DepotComponent
from milp_uav.routing.exact import ArcMilpOptions
from milp_uav.routing.lexicographic import MIN_LEVEL_S, LevelKind, LevelRecord, time_left
from milp_uav.routing.multi_depot_master import DEFAULT_COUPLED_TIME_S, levels_info
from milp_uav.solve import solve

# the warm start's share of the time limit, and its most (as route() gives 'milp')
WARM_START_TIME_S = 2.0
WARM_START_SHARE = 0.1
_OBJECTIVES = {
    LevelKind.SERVED: "served",
    LevelKind.VEHICLES: "fleet",
    LevelKind.COST: "total_cost",
}


def solve_coupled_arc_milp(
    instance: MultiDepotInstance,
    component_depots: tuple[int, ...],
    component_customers: tuple[int, ...],
    time_limit_s: float | None,
    options: dict[str, Any],
    assigned_then_routed: Callable[[str, float], list[DepotRoute]],
) -> tuple[list[DepotRoute], SolveInfo]:
    """The component's routes (nodes of ``instance``) and the record of its levels.

    ``options``: the fields of :class:`~milp_uav.routing.exact.ArcMilpOptions`;
    ``time_limit_s`` (None: the coupled default) bounds the warm start and every level;
    ``assigned_then_routed(router, seconds)``: the component's assign-then-route plan
    [MD.assign] (the caller's, :mod:`milp_uav.routing.multi_depot`), the warm start.
    """
    if instance.speeds is not None:
        raise InputError(
            "router 'milp' with docks sharing CHs: least-energy speeds are not modelled; "
            "use 'exact' or 'sp'"
        )
    started = time.perf_counter()
    limit = time_limit_s if time_limit_s is not None else DEFAULT_COUPLED_TIME_S
    arc_options = options_object(
        ArcMilpOptions, "router 'milp'", {**options, "time_limit_s": limit}
    )
    deadline = started + limit
    component = DepotComponent(tuple(component_depots), tuple(component_customers))
    docks = dock_arc_data(instance, component.depots, component.customers)
    reachable = sorted({dock.whole(k) for dock in docks for k in dock.data.customers})
    details: dict[str, Any] = {
        "depots": list(component.depots),
        "arcs": sum(len(dock.data.arcs) for dock in docks),
        "reachable": len(reachable),
    }
    warm = assigned_then_routed("greedy", min(WARM_START_TIME_S, WARM_START_SHARE * limit))
    incumbent = warm if evaluate_depot_routes(instance, warm).feasible else []
    levels: list[LevelRecord] = []
    if not reachable:  # no route from any dock: nothing to serve, proven
        levels = [LevelRecord(k, 0.0, 0.0, None, 0.0, True) for k in LevelKind]
    served = _settled_served(instance, reachable)
    if served is not None and reachable:
        levels.append(LevelRecord(LevelKind.SERVED, float(served), float(served), None, 0.0, True))
    kinds = [k for k in LevelKind if reachable and (k is not LevelKind.SERVED or served is None)]
    vehicles: int | None = None
    for kind in kinds:
        if time_left(deadline) < MIN_LEVEL_S:
            break
        everyone = served == len(reachable)
        model = build_md_arc_model(
            instance,
            docks,
            objective=_OBJECTIVES[kind],
            min_served=None if served is None or everyone else served,
            max_vehicles=vehicles,
            partition=served is not None and everyone,
            fleet_rows=arc_options.fleet_rows,
            two_cycle_rows=arc_options.two_cycle_rows,
        )
        info, routes = _solve_level(model, arc_options, kind, deadline, incumbent)
        if routes is not None:
            incumbent = routes
        value = _level_value(kind, instance, info, routes)
        earlier = all(lv.proven for lv in levels)
        levels.append(
            LevelRecord(
                kind,
                value,
                kind.integral_bound(info.best_bound),
                info.termination,
                info.runtime_s,
                bool(earlier and value is not None and info.proven_optimal),
            )
        )
        if value is None:
            break
        if kind is LevelKind.SERVED:
            served = round(value)
        elif kind is LevelKind.VEHICLES:
            vehicles = round(value)
    result = evaluate_depot_routes(instance, incumbent)
    info = levels_info(
        arc_options.method_name("arc-depots"), result, levels, started, limit, details, ""
    )
    return incumbent, info


def _settled_served(instance: MultiDepotInstance, reachable: list[int]) -> int | None:
    """Every CH served when each can have a vehicle of its own: no fleet limit binds (each
    CH of a component reaches some dock alone, [MD.reach])."""
    n = len(reachable)
    limits = (instance.max_vehicles, instance.max_vehicles_per_depot)
    return n if all(v is None or v >= n for v in limits) else None


def _solve_level(
    model: Any,
    options: ArcMilpOptions,
    kind: LevelKind,
    deadline: float,
    incumbent: list[DepotRoute],
) -> tuple[SolveInfo, list[DepotRoute] | None]:
    start = md_start_values(model, incumbent) if incumbent else None
    info = solve(
        model,
        options.for_solve(max(time_left(deadline), MIN_LEVEL_S)),
        warm_start=start,
        method=f"highs-arc-depots-{kind.value}",
    )
    return info, md_routes_from_model(model) if info.has_solution else None


def _level_value(
    kind: LevelKind,
    instance: MultiDepotInstance,
    info: SolveInfo,
    routes: list[DepotRoute] | None,
) -> float | None:
    """The level's value of the routes found (None: no solution at this level)."""
    if routes is None:
        return None
    value = evaluate_depot_routes(instance, routes)
    if kind is LevelKind.SERVED:
        return float(value.served)
    if kind is LevelKind.VEHICLES:
        return float(value.vehicles)
    return float(value.cost)
