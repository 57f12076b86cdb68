"""P4 over several depots (multi-dock) by Google OR-Tools' routing library.

:func:`solve_ortools_multi_depot` routes a
:class:`~milp_uav.problems.depots.MultiDepotInstance` in one OR-Tools model: each vehicle
starts and ends at its own depot (``RoutingIndexManager(n, vehicles, starts, ends)``),
and which depot serves a customer is the search's decision. Everything else is the
single-depot router's (:mod:`milp_uav.routing.ortools_router`): the same integer data
(:func:`~milp_uav.routing.ortools_router.integer_data` over the depots and the
customers), the same dimensions (time with windows and the horizon, the resource with
the capacity), the same metaheuristics, limits, termination and Ctrl-C handling, and the
same lexicographic objective (a penalty per unserved customer, a fixed cost per vehicle
used, whose weights order served, vehicles, cost). Scaling over several depots is
:mod:`milp_uav.routing.depot_scaling`.

Depots and vehicles
-------------------
Depot d gets as many vehicles as its limit (``instance.vehicles_per_depot``), and never
more than the customers it may serve; its vehicles may serve only the customers reachable
from it (``reachable_from``) and not lost to rounding from there
(``SetAllowedVehiclesForIndex``). When the whole fleet's limit ``max_vehicles`` is below
the vehicles modelled, it caps the vehicles used (``SetMaximumNumberOfActiveVehicles``).

Speeds
------
With per-leg speeds (``instance.speeds``), the router solves the fixed-speed restriction
(:meth:`~milp_uav.problems.depots.MultiDepotInstance.at_fixed_speed`: every leg at the
maximum speed) and its routes are evaluated there; flying them at their least-energy
speeds (re-timing) is left to the caller: ``evaluate_depot_routes`` on the instance with
speeds prices each route at its least-energy speeds.

Warm start
----------
Routes given as (depot, customers) are put on that depot's vehicles in order and the
search starts from them; a route with a customer its depot may not serve, beyond the
depot's vehicles or the fleet limit, is left out, and a start the integer model refuses
(rounding is stricter than the float instance) is dropped with a note
(``details["warm_start"]``).

Determinism
-----------
As for one depot: a run bounded by ``solution_limit`` (reached before ``time_limit_s``)
gives the same routes on any machine. With one depot the model is the single-depot
router's, node for node, and so are its routes.
"""

from __future__ import annotations

import time
from typing import Any

from milp_uav.problems.depots import DepotRoute, MultiDepotInstance
from milp_uav.result import Termination
from milp_uav.routing.base import MultiDepotSolution
from milp_uav.routing.depot_scaling import (
    DepotRun,
    DepotScaledInstance,
    scale_depot_instance,
)
from milp_uav.routing.ortools_router import (
    MAX_OBJECTIVE,
    IntegerData,
    OrToolsOptions,
    _require_ortools,
    integer_data,
    routing_model,
    run_search,
    search_parameters,
    vehicle_routes,
)


def solve_ortools_multi_depot(
    instance: MultiDepotInstance,
    options: OrToolsOptions | None = None,
    warm_start: list[DepotRoute] | None = None,
    *,
    metaheuristic: str = "tabu",
) -> MultiDepotSolution:
    """Route ``instance`` from its depots with an OR-Tools metaheuristic (module docstring).

    Returns routes as (depot, customer nodes of ``instance``), evaluated on the instance
    solved (the fixed-speed restriction when ``instance.speeds`` is set; re-timing is the
    caller's). Never raises for a search that finds nothing: the result then has no
    routes, status ``NONE`` and a message saying why. Raises :class:`InputError` for an
    unknown ``metaheuristic`` or scales set in ``options`` that overflow the integers, and
    :class:`KeyboardInterrupt` on Ctrl-C.
    """
    _require_ortools(metaheuristic)
    opts = options if options is not None else OrToolsOptions()
    began = time.perf_counter()
    solved = instance.at_fixed_speed()
    scaled = scale_depot_instance(solved, integer_data, opts, "OrToolsOptions", MAX_OBJECTIVE)
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "ortools_status": None,
        "scaled_objective": None,
        **scaled.record(),
        "first_solution": opts.first_solution,
        "solution_limit": opts.solution_limit,
        "deterministic": opts.solution_limit is not None,
        "speeds": None if instance.speeds is None else "fixed at v_max; re-timing is the caller's",
    }
    run = DepotRun(
        scaled, f"ortools-{metaheuristic}", "OR-Tools", began, opts.time_limit_s, details
    )
    done = run.early_exit()
    if done is not None:
        return done
    if len(scaled.model.nodes) == solved.n_depots + 1:
        # One customer: alone from its cheapest depot is optimal (a local search would
        # find no move and run to its time limit).
        return run.finish(
            [_cheapest_lone_route(scaled)],
            Termination.COMPLETED,
            message="one customer, served alone",
        )
    return _search(run, metaheuristic, opts, warm_start)


def _cheapest_lone_route(scaled: DepotScaledInstance[IntegerData]) -> DepotRoute:
    """The one model customer, from the depot whose round trip costs least (float)."""
    instance, nodes = scaled.instance, scaled.model.nodes
    j = nodes[-1]
    depots = [d for d in instance.depots if scaled.allowed[d]]
    best = min(depots, key=lambda d: (instance.cost[d, j] + instance.cost[j, d], d))
    return best, (j,)


def _search(
    run: DepotRun[IntegerData],
    metaheuristic: str,
    opts: OrToolsOptions,
    warm_start: list[DepotRoute] | None,
) -> MultiDepotSolution:
    """Search the OR-Tools model of the scaled instance and hand the routes to ``run``."""
    scaled, details = run.scaled, run.details
    nodes, starts = scaled.model.nodes, scaled.starts
    vehicle_cost, penalty, _ = scaled.weights()
    details.update(
        vehicle_cost_scaled=vehicle_cost, penalty_scaled=penalty, model_vehicles=len(starts)
    )
    manager, routing = routing_model(
        scaled.model,
        starts,
        vehicle_cost,
        penalty if scaled.lexicographic else None,
        scaled.allowed_vehicles(),
        scaled.max_active,
        scaled.instance.n_depots,
    )
    params = search_parameters(metaheuristic, opts)
    initial = None
    notes = []
    if warm_start:
        routing.CloseModelWithParameters(params)
        initial, record = _initial_assignment(routing, manager, scaled, warm_start)
        details["warm_start"] = record
        if initial is None:
            notes.append("no route of the warm start fits the integer model; searched without it")
    search = run_search(routing, params, opts, initial)
    details.update(
        ortools_status=search.status_name, solutions=search.solutions, search_s=search.search_s
    )
    if search.assignment is None:
        return run.finish(
            [],
            search.termination,
            found=False,
            message=f"OR-Tools found no solution ({search.status_name})",
            notes=notes,
        )
    details["scaled_objective"] = int(search.assignment.ObjectiveValue())
    routes = [
        (nodes[starts[v]], tuple(nodes[k] for k in route))
        for v, route in vehicle_routes(manager, routing, search.assignment)
    ]
    return run.finish(routes, search.termination, notes=notes)


def _initial_assignment(
    routing: Any,
    manager: Any,
    scaled: DepotScaledInstance[IntegerData],
    warm_start: list[DepotRoute],
) -> tuple[Any, dict[str, Any]]:
    """The warm start as an OR-Tools assignment (None if refused), and what was used."""
    model_of = {j: k for k, j in enumerate(scaled.model.nodes) if k >= scaled.instance.n_depots}
    allowed = [set(a) for a in scaled.allowed]
    free = {d: [v for v, s in enumerate(scaled.starts) if s == d] for d in scaled.instance.depots}
    per_vehicle: list[list[int]] = [[] for _ in scaled.starts]
    used = 0
    for depot, route in warm_start:
        ks = [model_of.get(int(j), -1) for j in route]
        if (
            not ks
            or depot not in free
            or not free[depot]
            or any(k not in allowed[depot] for k in ks)
            or used == scaled.used_at_most
        ):
            continue
        per_vehicle[free[depot].pop(0)] = [manager.NodeToIndex(k) for k in ks]
        used += 1
    record: dict[str, Any] = {"routes_given": len(warm_start), "routes_used": used}
    initial = routing.ReadAssignmentFromRoutes(per_vehicle, True) if used else None
    record["accepted"] = initial is not None
    return initial, record
