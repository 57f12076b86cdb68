"""Routers that plan at one speed, on an instance whose legs' speeds are decisions.

Only set partitioning (and ``exact`` where it takes that path) prices a route at its
least-energy speeds. Every other router solves the fixed-speed restriction (every leg at
the maximum speed, :meth:`~milp_uav.problems.routing.RoutingInstance.at_fixed_speed`),
whose routes are all feasible with per-leg speeds at no more energy; each route is then
flown at its least-energy speeds (re-timed). What the router proved was about the
restriction, so the record keeps it under ``details["fixed_speed"]`` (its objective,
bound, termination and, for the exact routers, its lexicographic levels) and reports no
bound: the restriction's level bounds are no bounds with speeds (it may serve fewer CHs,
its least energy is higher).

A CH the restriction cannot serve at all (its round trip at v_max beyond the battery) may
still be served alone at lower speeds: under P4's order, each such CH is given its own
route while the fleet allows (``details["lone_routes_added"]``), since serving one more
CH outranks any cost.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from milp_uav.problems.routing import RoutingInstance, evaluate_route
from milp_uav.result import SolutionStatus, Termination
from milp_uav.routing.base import RoutingSolution

# What an exact router records of its lexicographic levels (milp_uav.routing.lexicographic).
_RESTRICTION_KEYS = ("levels", "gap_level")


def solved_on_restriction(
    instance: RoutingInstance,
    warm_start: RoutingSolution | None,
    solve: Callable[[RoutingInstance, RoutingSolution | None], RoutingSolution],
) -> RoutingSolution:
    """``solve`` run on the fixed-speed restriction (the warm start re-evaluated there), its
    routes then re-timed on ``instance``."""
    restriction = instance.at_fixed_speed()
    start = (
        None
        if warm_start is None
        else RoutingSolution.of(restriction, warm_start.routes, warm_start.info)
    )
    return retimed(instance, solve(restriction, start))


def retimed(instance: RoutingInstance, fixed: RoutingSolution) -> RoutingSolution:
    """The fixed-speed solution's routes flown at their least-energy speeds on ``instance``."""
    info = fixed.info
    lone = _lone_routes(instance, fixed.routes) if instance.objective == "lexicographic" else ()
    solution = RoutingSolution.of(instance, (*fixed.routes, *lone), fixed.info)
    has_solution = info.has_solution or bool(lone)
    note = "routes planned with every leg at v_max, then flown at their least-energy speeds"
    # an optimum or an infeasibility proven for the restriction proves neither here: a
    # 'cost' instance the restriction cannot serve may be served at lower speeds' energy
    proven = info.termination in (Termination.OPTIMAL, Termination.INFEASIBLE)
    # the restriction's levels and open level move under fixed_speed: not this instance's
    kept = {k: v for k, v in info.details.items() if k not in _RESTRICTION_KEYS}
    restriction_levels = {k: info.details[k] for k in _RESTRICTION_KEYS if k in info.details}
    record = dataclasses.replace(
        info,
        termination=Termination.COMPLETED if proven else info.termination,
        status=SolutionStatus.FEASIBLE if has_solution else info.status,
        objective=float(solution.value.cost) if has_solution else None,
        best_bound=None,
        gap=None,
        message=(info.message + "; " if info.message else "") + note,
        details={
            **kept,
            "speeds": "re-timed",
            "lone_routes_added": len(lone),
            "fixed_speed": {
                "objective": info.objective,
                "best_bound": info.best_bound,
                "termination": info.termination.value,
                **restriction_levels,
            },
        },
    )
    return dataclasses.replace(solution, info=record)


def _lone_routes(
    instance: RoutingInstance, routes: tuple[tuple[int, ...], ...]
) -> tuple[tuple[int, ...], ...]:
    """Unserved customers that one vehicle serves alone at least-energy speeds, in order,
    while the fleet has a vehicle to spare."""
    served = {j for r in routes for j in r}
    used = sum(1 for r in routes if r)
    spare = None if instance.max_vehicles is None else instance.max_vehicles - used
    out: list[tuple[int, ...]] = []
    for j in instance.customers:
        if spare is not None and len(out) >= spare:
            break
        if j not in served and evaluate_route(instance, (j,)).feasible:
            out.append((j,))
    return tuple(out)
