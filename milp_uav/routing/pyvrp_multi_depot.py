"""P4 over several depots (multi-dock) by PyVRP's iterated local search.

:func:`solve_pyvrp_multi_depot` routes a
:class:`~milp_uav.problems.depots.MultiDepotInstance` in one PyVRP model with a depot per
dock and a vehicle type per depot (starting and ending there); which depot serves a
customer is the search's decision. Everything else is the single-depot router's
(:mod:`milp_uav.routing.pyvrp_router`): the same integer data
(:func:`~milp_uav.routing.pyvrp_router.pyvrp_data` over the depots and the customers),
the same mappings (the battery as PyVRP's maximum distance when the cost is the
resource; a node demand otherwise), the same seed, limits and termination, and the same
lexicographic objective (a prize per customer, a fixed cost per vehicle). Scaling over
several depots is :mod:`milp_uav.routing.depot_scaling`.

Depots and vehicles
-------------------
Depot d gets as many vehicles as its limit (``instance.vehicles_per_depot``), never more
than the customers it may serve. A customer its depot does not reach (or that rounding
loses from there) is barred from its vehicles by a routing profile of that depot in
which every edge into the customer arrives after the horizon. A depot's service time is
folded into its outgoing travel (the vehicle serves the depot before it leaves).

PyVRP has no limit on the vehicles of all types together: when the whole fleet's limit
``max_vehicles`` is below the vehicles modelled and PyVRP's routes exceed it, the routes
serving the most customers (then the cheapest) are kept, and with time left PyVRP runs
again from them, each depot's vehicles cut to those kept (``details["fleet_limit_phase"]``:
the routes dropped, the second run's record): a repair, not an optimum under the limit.

The ``'load'`` mapping (a node demand) needs every depot's arcs in to use the same
resource.

Speeds
------
With per-leg speeds, the fixed-speed restriction is solved
(:meth:`~milp_uav.problems.depots.MultiDepotInstance.at_fixed_speed`) and the routes are
evaluated there; re-timing is left to the caller.

Warm start
----------
Routes given as (depot, customers) become the initial solution when PyVRP finds them
feasible in its integer model (``details["warm_start"]``); a route with a customer its
depot may not serve, or beyond the depot's vehicles, is left out. Without one the search
starts from the empty route set, as for one depot. With few vehicles per depot, PyVRP's
search can stay on the depots it filled first (2 docks with one UAV each: 3 CHs served
where 4 can be, in tests/routing/test_multi_depot_pyvrp.py; OR-Tools serves the 4).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.routing import RoutingInstance
from milp_uav.routing.base import MultiDepotSolution
from milp_uav.routing.depot_scaling import (
    DepotRun,
    DepotScaledInstance,
    as_routing_instance,
    scale_depot_instance,
)
from milp_uav.routing.pyvrp_router import (
    MAX_OBJECTIVE,
    PyvrpData,
    PyvrpOptions,
    PyvrpOutcome,
    _column_demand,
    _import_pyvrp,
    build_model,
    choose_mapping,
    pyvrp_data,
    run_pyvrp,
)


def solve_pyvrp_multi_depot(
    instance: MultiDepotInstance,
    options: PyvrpOptions | None = None,
    warm_start: list[DepotRoute] | None = None,
) -> MultiDepotSolution:
    """Route ``instance`` from its depots with PyVRP (module docstring).

    Returns routes as (depot, customer nodes of ``instance``), evaluated on the instance
    solved (the fixed-speed restriction when ``instance.speeds`` is set; re-timing is the
    caller's). Never raises for a search that finds nothing: the result then has no
    routes, status ``NONE`` and a message saying why. Raises :class:`InputError` when
    PyVRP is not installed or cannot express the instance, or for scales set in
    ``options`` that overflow; :class:`KeyboardInterrupt` on Ctrl-C.
    """
    opts = options if options is not None else PyvrpOptions()
    pyvrp_module = _import_pyvrp()
    began = time.perf_counter()
    solved = instance.at_fixed_speed()
    folded = _depot_service_folded(as_routing_instance(solved), solved.n_depots)
    nodes = [*solved.depots, *solved.customers]
    mapping = choose_mapping(folded, nodes)
    if mapping == "load":
        _check_depot_demands(folded, solved.n_depots)
    cost_field = "resource_scale" if mapping == "distance" else "cost_scale"
    scaled = scale_depot_instance(
        solved,
        lambda _, nodes, n_vehicles, scales: pyvrp_data(folded, nodes, mapping, n_vehicles, scales),
        opts,
        "PyvrpOptions",
        MAX_OBJECTIVE,
        cost_field,
    )
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "mapping": mapping,
        "scaled_objective": None,
        "iterations": 0,
        **scaled.record(cost_field),
        "seed": opts.seed,
        "max_iterations": opts.max_iterations,
        "deterministic": False,
        "pyvrp_warnings": [],
        "speeds": None if instance.speeds is None else "fixed at v_max; re-timing is the caller's",
    }
    run = DepotRun(scaled, "pyvrp", "PyVRP", began, opts.time_limit_s, details)
    done = run.early_exit()
    if done is not None:
        return done
    return _search(pyvrp_module, run, opts, warm_start)


def _depot_service_folded(flat: RoutingInstance, n_depots: int) -> RoutingInstance:
    """The instance with each depot's service moved onto its outgoing travel (exact: a
    route counts the depot's service once, before it leaves)."""
    service = flat.service.copy()
    travel = flat.travel_time.copy()
    travel[:n_depots] += service[:n_depots, None]
    np.fill_diagonal(travel, 0.0)
    service[:n_depots] = 0.0
    return dataclasses.replace(flat, travel_time=travel, service=service)


def _check_depot_demands(flat: RoutingInstance, n_depots: int) -> None:
    """InputError unless the arcs into every depot use the same resource (the ``'load'``
    mapping takes it off the capacity once per route, whatever the depot)."""
    into = {round(_column_demand(flat.resource, d), 9) for d in range(n_depots)}
    if len(into) > 1:
        raise InputError(
            f"PyVRP cannot express the instance {flat.name!r}: its resource is a node demand "
            "but the depots' differ; use the OR-Tools router"
        )


def _search(
    pyvrp_module: Any,
    run: DepotRun[PyvrpData],
    opts: PyvrpOptions,
    warm_start: list[DepotRoute] | None,
) -> MultiDepotSolution:
    """Build the PyVRP model of the scaled instance, run it, hand the routes to ``run``
    (within the fleet limit: module docstring)."""
    scaled, details = run.scaled, run.details
    vehicle_cost, prize, _ = scaled.weights()
    details.update(
        vehicle_cost_scaled=vehicle_cost,
        prize_scaled=prize,
        model_vehicles=scaled.n_vehicles,
        capacity_scaled=scaled.model.capacity,
    )
    search, routes, record = _run(pyvrp_module, scaled, opts, details, warm_start)
    if record is not None:
        details["warm_start"] = record
    if routes is None:
        return run.finish(
            [],
            search.termination,
            found=False,
            message="PyVRP found no feasible solution",
            notes=search.notes,
        )
    notes = list(search.notes)
    if scaled.max_active is not None and len(routes) > scaled.max_active:
        routes, note = _within_fleet(pyvrp_module, run, opts, routes)
        notes.append(note)
    return run.finish(routes, search.termination, notes=notes)


def _run(
    pyvrp_module: Any,
    scaled: DepotScaledInstance[PyvrpData],
    opts: PyvrpOptions,
    details: dict[str, Any],
    start: list[DepotRoute] | None,
) -> tuple[PyvrpOutcome, list[DepotRoute] | None, dict[str, Any] | None]:
    """One PyVRP run over the scaled instance (from the routes ``start`` when PyVRP finds
    them feasible): the outcome, its routes (instance nodes) and what the start used."""
    data, n_depots = scaled.model, scaled.instance.n_depots
    vehicle_cost, prize, _ = scaled.weights()
    customers = range(n_depots, len(data.nodes))
    barred = [[k for k in customers if k not in set(a)] for a in scaled.allowed]
    model = build_model(
        pyvrp_module,
        scaled.instance,
        data,
        list(scaled.vehicles),
        vehicle_cost,
        prize,
        scaled.lexicographic,
        barred if any(barred) else None,
    )
    problem = model.data()
    initial = record = None
    if start:
        initial, record = _initial_solution(pyvrp_module, problem, scaled, start)
    search = run_pyvrp(pyvrp_module, problem, opts, scaled.lexicographic, details, initial)
    if search.routes is None:
        return search, None, record
    routes = [(d, tuple(data.nodes[k] for k in route)) for d, route in search.routes]
    return search, routes, record


def _within_fleet(
    pyvrp_module: Any, run: DepotRun[PyvrpData], opts: PyvrpOptions, routes: list[DepotRoute]
) -> tuple[list[DepotRoute], str]:
    """Routes within the fleet limit, and a note saying how they were made.

    The ``max_active`` routes serving the most customers (then the cheapest) are kept;
    with time left, PyVRP then runs again from them with each depot's vehicles cut to
    those kept (a fleet within the limit), to serve customers the dropped routes had.
    """
    scaled = run.scaled
    instance, limit = scaled.instance, scaled.max_active
    assert limit is not None

    def rank(r: DepotRoute) -> tuple[int, float]:
        return -len(r[1]), evaluate_depot_routes(instance, [r]).cost

    kept = sorted(routes, key=rank)[:limit]
    phase: dict[str, Any] = {"routes_dropped": len(routes) - len(kept)}
    run.details["fleet_limit_phase"] = phase
    note = f"{phase['routes_dropped']} routes dropped to keep the fleet limit {limit}"
    left_s = opts.time_limit_s - (time.perf_counter() - run.started)
    if left_s <= 0.0:
        return kept, note
    fleet = tuple(sum(1 for d, _ in kept if d == depot) for depot in instance.depots)
    narrowed = dataclasses.replace(scaled, vehicles=fleet, max_active=None)
    again = dataclasses.replace(opts, time_limit_s=left_s)
    _, routes_again, _ = _run(pyvrp_module, narrowed, again, phase, kept)
    if routes_again is None:
        return kept, note

    def lex(rs: list[DepotRoute]) -> tuple[int, int, float]:
        v = evaluate_depot_routes(instance, rs)
        return -v.served, v.vehicles, v.cost

    if lex(routes_again) < lex(kept):
        return routes_again, note + ", then PyVRP ran again within it"
    return kept, note


def _initial_solution(
    pyvrp_module: Any,
    problem: Any,
    scaled: DepotScaledInstance[PyvrpData],
    warm_start: list[DepotRoute],
) -> tuple[Any, dict[str, Any]]:
    """The warm start as a PyVRP solution (None if PyVRP finds it infeasible), and what
    was used."""
    n_depots = scaled.instance.n_depots
    model_of = {j: k for k, j in enumerate(scaled.model.nodes) if k >= n_depots}
    allowed = [set(a) for a in scaled.allowed]
    # vehicle types are added depot by depot, skipping depots without vehicles
    type_of: dict[int, int] = {}
    for d, count in enumerate(scaled.vehicles):
        if count:
            type_of[d] = len(type_of)
    left = list(scaled.vehicles)
    routes: list[Any] = []
    for depot, route in warm_start:
        ks = [model_of.get(int(j), -1) for j in route]
        if (
            not ks
            or depot not in type_of
            or not left[depot]
            or any(k not in allowed[depot] for k in ks)
            or len(routes) == scaled.used_at_most
        ):
            continue
        left[depot] -= 1
        routes.append(pyvrp_module.Route(problem, [k - n_depots for k in ks], type_of[depot]))
    record: dict[str, Any] = {"routes_given": len(warm_start), "routes_used": len(routes)}
    initial = pyvrp_module.Solution(problem, routes) if routes else None
    if initial is not None and not initial.is_feasible():
        initial = None
    record["accepted"] = initial is not None
    return initial, record
