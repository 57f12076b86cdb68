"""The whole job: scenario -> field -> clustering -> routing instance -> router -> document."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

from milp_uav.clustering import DEFAULT_CLUSTERING, cluster
from milp_uav.clustering.relocation import move_chs_towards_dock
from milp_uav.clustering.route_relocation import DEFAULT_MOVE_CHS, LOOP_MOVES, check_move_chs
from milp_uav.departures import Departures, stagger_departures
from milp_uav.errors import InputError
from milp_uav.field import SensorField, generate_field
from milp_uav.improve import improve_plan
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance, unreachable_customers
from milp_uav.problems.uav import field_multi_depot_instance, field_routing_instance
from milp_uav.progress import spinner
from milp_uav.records import cluster_heads_of, route_records
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing import DEFAULT_ROUTER, route
from milp_uav.routing.base import MultiDepotSolution, RoutingSolution
from milp_uav.routing.hover import RangeResult, route_with_hover_range
from milp_uav.routing.multi_depot import route_from_depots
from milp_uav.scenario import Scenario
from milp_uav.solution import RouteRecord, SolutionDocument, Unvisited


@dataclass(frozen=True)
class PipelineResult:
    scenario: Scenario
    field: SensorField
    clustering: Clustering
    document: SolutionDocument
    timings_s: dict[str, float] = dataclasses.field(default_factory=dict)
    instance: RoutingInstance | None = None
    routing: RoutingSolution | None = None
    stages: tuple[Any, ...] = ()  # the best plan's stages (milp_uav.planner.Stage)
    # several docks: the multi-depot instance and routes (instance and routing are None)
    depot_instance: MultiDepotInstance | None = None
    depot_routing: MultiDepotSolution | None = None


def depot_route_records(
    instance: MultiDepotInstance, routes: list[DepotRoute] | tuple[DepotRoute, ...]
) -> list[RouteRecord]:
    """Route records of routes from several docks: each one's dock, CHs, times and energy."""
    records = []
    for uav, (depot, nodes) in enumerate((d, r) for d, r in routes if r):
        view = instance.view(depot, nodes)
        (record,) = route_records(view, [tuple(range(1, len(nodes) + 1))])
        records.append(dataclasses.replace(record, uav=uav, dock=int(depot)))
    return records


def depot_unvisited_records(
    instance: MultiDepotInstance, solution: MultiDepotSolution, router: str
) -> list[Unvisited]:
    """Every CH the routes from the docks leave out, and why."""
    served = {j for _, r in solution.routes for j in r}
    reached = {j for c in solution.components for j in c.customers}
    limits = [
        f"{what} of {v} UAVs"
        for what, v in (
            ("the fleet limit", instance.max_vehicles),
            ("the limit per dock", instance.max_vehicles_per_depot),
        )
        if v is not None
    ]
    out = []
    for j in instance.customers:
        if j in served:
            continue
        if j not in reached:
            reason = "no dock reaches it and returns within the deadline, mission time and battery"
        else:
            reason = f"not served by {router}" + (
                f" within {' and '.join(limits)}" if limits else ""
            )
        out.append(Unvisited(int(instance.labels[j]), reason))
    return out


def range_route_records(clustering: Clustering, ranged: RangeResult) -> list[RouteRecord]:
    """Route records with each route's own optimised hover points and exact timeline."""
    records = []
    for uav, (route_nodes, plan) in enumerate(zip(ranged.routes, ranged.plans, strict=True)):
        records.append(
            RouteRecord(
                uav=uav,
                dock=ranged.docks[uav],
                chs=tuple(int(j) - 1 for j in route_nodes),
                hover_points=tuple((float(x), float(y)) for x, y in plan.points),
                completion_times_s=tuple(float(t) for t in plan.completion_s),
                return_time_s=float(plan.return_s),
                energy_j=float(plan.energy_j),
            )
        )
    return records


def unvisited_records(
    instance: RoutingInstance, solution: RoutingSolution, router: str
) -> list[Unvisited]:
    """Every CH the routes leave out, with the reason (unreachable, or left by the router)."""
    served = {j for r in solution.routes for j in r}
    unreachable = unreachable_customers(instance)
    out = []
    for j in instance.customers:
        if j in served:
            continue
        reason = unreachable.get(j)
        if reason is None:
            limit = instance.max_vehicles
            reason = f"not served by {router}" + (
                f" within the fleet limit of {limit} UAVs" if limit is not None else ""
            )
        out.append(Unvisited(int(instance.labels[j]), reason))
    return out


def run_pipeline(
    scenario: Scenario,
    clustering_method: str = DEFAULT_CLUSTERING,
    router: str = DEFAULT_ROUTER,
    *,
    routing_time_limit_s: float | None = None,
    clustering_options: dict[str, Any] | None = None,
    routing_options: dict[str, Any] | None = None,
    move_chs: str = DEFAULT_MOVE_CHS,
    improve_options: dict[str, Any] | None = None,
    field: SensorField | None = None,
    field_notes: tuple[str, ...] | list[str] = (),
) -> PipelineResult:
    """Field -> clustering -> routing -> solution document, with a solve record per stage.

    ``move_chs`` and ``improve_options``: :data:`route_relocation.MOVE_CHS`, :func:`improve_plan`.
    ``field``: a field of the user's (:func:`milp_uav.sensor_files.read_sensor_file`, whose
    scenario must be the one given; a CH then holds its members' packets and has the least
    of their deadlines); default the scenario's generated field. ``field_notes`` go to the
    document's notes first.
    """
    check_move_chs(move_chs, scenario, improve_options, several_docks=True)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    sensor_field = generate_field(scenario) if field is None else checked_field(scenario, field)
    timings["field"] = time.perf_counter() - start
    start = time.perf_counter()
    with spinner(f"clustering {sensor_field.n_sensors} sensors ({clustering_method})"):
        clustering = cluster(
            scenario, sensor_field, clustering_method, **(clustering_options or {})
        )
    if move_chs in ("dock", "dock+routes"):
        clustering = move_chs_towards_dock(scenario, sensor_field, clustering)
    timings["clustering"] = time.perf_counter() - start
    start = time.perf_counter()
    if scenario.field.n_docks > 1:
        result = _routed_from_docks(
            scenario,
            sensor_field,
            clustering,
            router,
            routing_time_limit_s,
            routing_options,
            list(field_notes),
            timings["field"],
            (improve_options or {}) if move_chs in LOOP_MOVES else None,
        )
    else:
        notes = list(field_notes)
        clustering, instance, solution, records = _routed_from_the_dock(
            scenario,
            sensor_field,
            clustering,
            router,
            move_chs,
            {"routing_time_limit_s": routing_time_limit_s, "routing_options": routing_options},
            improve_options,
            notes,
        )
        result = plan_result(
            scenario,
            sensor_field,
            clustering,
            instance,
            solution,
            records,
            router,
            notes=notes,
            field_s=timings["field"],
        )
    timings["routing"] = time.perf_counter() - start
    result.timings_s.update(timings)
    return result


def _routed_from_the_dock(
    scenario: Scenario,
    sensor_field: SensorField,
    clustering: Clustering,
    router: str,
    move_chs: str,
    limits: dict[str, Any],
    improve_options: dict[str, Any] | None,
    notes: list[str],
) -> tuple[Clustering, RoutingInstance, RoutingSolution, list[RouteRecord]]:
    """The one-dock routing stage: hover points within range, the route-aware loop, or the
    router alone (``limits``: the routing time limit and options); appends its notes.
    Returns the (possibly moved) clustering, its instance, the routes and their records."""
    time_limit_s, options = limits["routing_time_limit_s"], limits["routing_options"] or {}
    instance = field_routing_instance(scenario, sensor_field, clustering)
    range_mode = scenario.uav.hover_radius_m > 0
    label = f"routing UAVs over {clustering.n_chs} CHs ({router}"
    with spinner(label + (", hover points within range)" if range_mode else ")")):
        if range_mode:
            ranged = route_with_hover_range(
                scenario, clustering.ch_positions, router, time_limit_s=time_limit_s, **options
            )
            notes.append(
                f"hover points optimised within {scenario.uav.hover_radius_m:g} m of each CH "
                f"(Algorithm 1 (Range)); {ranged.rounds} re-routing rounds; the router's own "
                "record is for the hover points it was given"
            )
            assert isinstance(ranged.solution, RoutingSolution)  # one dock
            return clustering, instance, ranged.solution, range_route_records(clustering, ranged)
        if move_chs in LOOP_MOVES:
            plan = improve_plan(
                scenario, sensor_field, clustering, router, **limits, **(improve_options or {})
            )
            notes.append(f"CH sites moved along the routes: {plan.stopped}")
            return (
                plan.clustering,
                plan.instance,
                plan.solution,
                route_records(plan.instance, plan.solution.routes),
            )
        solution = route(instance, router, time_limit_s=time_limit_s, **options)
        return clustering, instance, solution, route_records(instance, solution.routes)


def _routed_from_docks(
    scenario: Scenario,
    sensor_field: SensorField,
    clustering: Clustering,
    router: str,
    time_limit_s: float | None,
    routing_options: dict[str, Any] | None,
    notes: list[str],
    field_s: float,
    loop: dict[str, Any] | None = None,
) -> PipelineResult:
    """The routing stage with several docks (:mod:`milp_uav.routing.multi_depot`); with
    ``loop`` (the options of :func:`improve_plan`), then the route-aware loop dock by dock
    (:mod:`milp_uav.improve_docks`)."""
    instance = field_multi_depot_instance(scenario, sensor_field, clustering)
    label = f"routing UAVs from {instance.n_depots} docks over {clustering.n_chs} CHs ({router}"
    if scenario.uav.hover_radius_m > 0:
        with spinner(label + ", hover points within range)"):
            ranged = route_with_hover_range(
                scenario,
                clustering.ch_positions,
                router,
                time_limit_s=time_limit_s,
                **(routing_options or {}),
            )
        notes.append(
            f"hover points optimised within {scenario.uav.hover_radius_m:g} m of each CH from "
            f"its route's dock (Algorithm 1 (Range)); {ranged.rounds} re-routing rounds; the "
            "router's own record is for the hover points it was given"
        )
        assert isinstance(ranged.solution, MultiDepotSolution)
        result = documented_plan(
            scenario,
            sensor_field,
            clustering,
            ranged.solution.info,
            range_route_records(clustering, ranged),
            depot_unvisited_records(instance, ranged.solution, router),
            ranged.solution.value.violations,
            notes=notes,
            field_s=field_s,
        )
        return dataclasses.replace(result, depot_instance=instance, depot_routing=ranged.solution)
    with spinner(label + ")"):
        solution = route_from_depots(
            instance, router, time_limit_s=time_limit_s, **(routing_options or {})
        )
    if loop is not None:
        from milp_uav.improve_docks import improve_from_docks

        with spinner("moving CHs along their routes and re-routing, dock by dock"):
            better = improve_from_docks(
                scenario,
                sensor_field,
                clustering,
                instance,
                solution,
                router,
                routing_time_limit_s=time_limit_s,
                routing_options=routing_options,
                **loop,
            )
        clustering, instance, solution = better.clustering, better.instance, better.solution
        notes.append(f"CH sites moved along the routes: {better.message}")
    records = depot_route_records(instance, solution.routes)
    result = documented_plan(
        scenario,
        sensor_field,
        clustering,
        solution.info,
        records,
        depot_unvisited_records(instance, solution, router),
        solution.value.violations,
        notes=notes,
        field_s=field_s,
    )
    return dataclasses.replace(result, depot_instance=instance, depot_routing=solution)


def plan_result(
    scenario: Scenario,
    sensor_field: SensorField,
    clustering: Clustering,
    instance: RoutingInstance,
    solution: RoutingSolution,
    records: list[RouteRecord],
    router: str,
    *,
    notes: list[str] | None = None,
    field_s: float = 0.0,
) -> PipelineResult:
    """The document of a clustering and its routes: departures staggered (P1.d), a solve
    record per stage, unvisited CHs listed."""
    result = documented_plan(
        scenario,
        sensor_field,
        clustering,
        solution.info,
        records,
        unvisited_records(instance, solution, router),
        solution.value.violations,
        notes=notes,
        field_s=field_s,
    )
    return dataclasses.replace(result, instance=instance, routing=solution)


def documented_plan(
    scenario: Scenario,
    sensor_field: SensorField,
    clustering: Clustering,
    info: SolveInfo,
    records: list[RouteRecord],
    unvisited: list[Unvisited],
    violations: tuple[str, ...],
    *,
    notes: list[str] | None = None,
    field_s: float = 0.0,
) -> PipelineResult:
    """The document of a plan from the router's record, routes and unvisited CHs."""
    notes = list(notes or [])
    assert clustering.info is not None
    departures = stagger_departures(scenario, clustering.ch_positions, records)
    records = [r for r in departures.routes if r.chs]
    routing_info = _with_departures(info, departures, records)
    if departures.message:
        notes.append(departures.message)
    solver = {
        "field": _field_info(scenario, sensor_field, field_s),
        "clustering": clustering.info,
        "routing": routing_info,
    }
    if violations:
        notes.append(
            "the router's solution is infeasible on the exact model: " + "; ".join(violations[:3])
        )
    doc = SolutionDocument.build(
        scenario,
        sensor_field.sensors,
        cluster_heads=cluster_heads_of(clustering),
        routes=records,
        unvisited=unvisited + [Unvisited(ch, departures.reason) for ch in departures.dropped],
        solver=solver,
        notes=notes,
        field_source="generated" if not sensor_field.source else "given",
        sensor_packets=sensor_field.packets,
        sensor_deadlines_s=sensor_field.deadlines_s,
        frame=sensor_field.frame,
    )
    return PipelineResult(scenario, sensor_field, clustering, doc, {})


def _field_info(scenario: Scenario, sensor_field: SensorField, runtime_s: float) -> SolveInfo:
    where = f"from {sensor_field.source}" if sensor_field.source else f"seed {scenario.seed}"
    return SolveInfo(
        "file" if sensor_field.source else "uniform",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        runtime_s=runtime_s,
        message=f"{sensor_field.n_sensors} sensors, {where}",
    )


def checked_field(scenario: Scenario, field: SensorField) -> SensorField:
    """The user's field, if the scenario describes it (size, area, dock) and the pipeline
    handles its per-sensor data with the scenario's options."""
    f = scenario.field
    if (field.n_sensors, field.width_m, field.height_m, field.docks) != (
        f.n_sensors,
        f.width_m,
        f.height_m,
        f.dock_positions,
    ):
        raise ValueError("the field's size, area or dock differ from the scenario's field group")
    own = field.packets is not None or field.deadlines_s is not None
    if own and (scenario.uav.hover_radius_m > 0 or scenario.uav.safety_distance_m > 0):
        raise InputError(
            f"{field.source or 'field'}: per-sensor packets or deadlines are not yet handled "
            "with uav.hover_radius_m > 0 or uav.safety_distance_m > 0; use --ch-data scenario "
            "--ch-deadline scenario, or set both to 0"
        )
    return field


def _with_departures(
    info: SolveInfo, departures: Departures, records: list[RouteRecord]
) -> SolveInfo:
    """The routing record after staggering: unchanged when only departures moved (waiting
    costs nothing, so the router's optimum of P4 without P1.d is one with it); when routes
    lost CHs, a feasible plan whose objective is its energy and whose bound is unknown (the
    router's bound was for its own routes' number of CHs and UAVs)."""
    if not departures.reshaped:
        return info
    proven = info.termination is Termination.OPTIMAL
    return dataclasses.replace(
        info,
        # the repair is a heuristic: what the router proved is no longer about these routes
        termination=Termination.COMPLETED if proven else info.termination,
        status=SolutionStatus.FEASIBLE,
        objective=float(sum(r.energy_j for r in records)),
        best_bound=None,
        gap=None,
        message=(info.message + "; " if info.message else "") + departures.message,
        details={**info.details, "router_objective": info.objective},
    )


def clustering_document(
    scenario: Scenario, sensor_field: SensorField, clustering: Clustering
) -> SolutionDocument:
    """A document holding a clustering only (no routing stage)."""
    assert clustering.info is not None
    return SolutionDocument.build(
        scenario,
        sensor_field.sensors,
        cluster_heads=cluster_heads_of(clustering),
        solver={"clustering": clustering.info},
        field_source="given" if sensor_field.source else None,
        sensor_packets=sensor_field.packets,
        sensor_deadlines_s=sensor_field.deadlines_s,
        frame=sensor_field.frame,
    )
