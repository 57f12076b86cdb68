"""The joint model of small fields: CH sites, members and routes chosen together, exactly.

For fields of tens of sensors: candidate CH sites (a grid, the sensors, and any sites
given, e.g. those of a plan to compare), every feasible route over them enumerated (the
cheapest order per subset of sites), then the set-partitioning model of
:mod:`milp_uav.models.p1_joint` solved lexicographically: fewest UAVs, then least energy,
with every sensor served by a visited site within range and at most F sensors per site
(``formulations/p1-joint.md``). Its optimum is proven when the enumeration completed and
both levels were solved to optimality, and it is the optimum over those candidate sites:
a plan whose CH sites are among them (the route-aware loop's, when given) can be no
better, which is how the loop's distance from the joint optimum is measured.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.models.p1_joint import assignment_of, build_p1_joint_model, flown_routes
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.routing import evaluate_routes
from milp_uav.problems.uav import instance_from_clustering, uav_routing_instance
from milp_uav.records import cluster_heads_of, route_records
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes
from milp_uav.scenario import Scenario
from milp_uav.solution import SolutionDocument
from milp_uav.solve import SolverOptions, solve

DEFAULT_GRID_STEP_M = 100.0
DEFAULT_MAX_ROUTES = 200_000
# HiGHS's presolve took 8 of 9.6 s on 8 sensors and about 11,800 routes (1.8 s in all
# without it), and 1.6-2 times as long on 15 sensors and 4,000 routes, for the same optima.
JOINT_HIGHS_OPTIONS = {"presolve": "off"}
# Beyond this many candidate sites the enumeration is hopeless: refused with advice.
MAX_SITES = 2_000


@dataclass(frozen=True)
class JointPlan:
    """The joint model's plan: the visited sites as CHs with their members, the routes (CH
    indices), its UAVs and energy (re-evaluated), whether it is proven, and the records."""

    clustering: Clustering
    routes: tuple[tuple[int, ...], ...]
    uavs: int
    energy_j: float
    proven: bool
    message: str
    info: SolveInfo
    candidate_sites: int
    routes_enumerated: int


def candidate_sites(
    scenario: Scenario,
    field: SensorField,
    grid_step_m: float = DEFAULT_GRID_STEP_M,
    extra: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Cell centres of a grid of step ``grid_step_m``, the sensors and ``extra`` sites,
    inside the area, each within range of some sensor; duplicates dropped."""
    if not grid_step_m > 0:
        raise InputError(f"joint model: grid step must be > 0 m, got {grid_step_m!r}")
    xs = np.arange(grid_step_m / 2, field.width_m, grid_step_m)
    ys = np.arange(grid_step_m / 2, field.height_m, grid_step_m)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    sensors = np.asarray(field.sensors, dtype=float).reshape(-1, 2)
    more = np.zeros((0, 2)) if extra is None else np.asarray(extra, dtype=float).reshape(-1, 2)
    sites: NDArray[np.float64] = np.unique(np.round(np.vstack([grid, sensors, more]), 9), axis=0)
    near = _pairs(sensors, sites, scenario.cluster.range_m)
    sites = sites[np.unique(near[:, 1])]
    if len(sites) > MAX_SITES:
        raise InputError(
            f"joint model: {len(sites)} candidate sites, more than {MAX_SITES}; "
            "use a coarser grid step or a smaller field"
        )
    return sites


def _pairs(sensors: NDArray[np.float64], sites: NDArray[np.float64], range_m: float) -> NDArray:
    d = np.linalg.norm(sensors[:, None, :] - sites[None, :, :], axis=2)
    return np.argwhere(d <= range_m).astype(np.int64)


def joint_optimum(
    scenario: Scenario,
    field: SensorField,
    sites: NDArray[np.float64],
    *,
    time_limit_s: float = 120.0,
    max_routes: int = DEFAULT_MAX_ROUTES,
) -> JointPlan:
    """The least-UAV, then least-energy plan over the candidate ``sites`` (see the module)."""
    plan, reason = find_joint_plan(
        scenario, field, sites, time_limit_s=time_limit_s, max_routes=max_routes
    )
    if plan is None:
        raise InputError(f"joint model: {reason}")
    return plan


def find_joint_plan(
    scenario: Scenario,
    field: SensorField,
    sites: NDArray[np.float64],
    *,
    time_limit_s: float = 120.0,
    max_routes: int = DEFAULT_MAX_ROUTES,
    start: JointStart | None = None,
) -> tuple[JointPlan | None, str]:
    """:func:`joint_optimum`, or (None, why) when no plan was found within the limits.

    ``start``, a known plan over the sites, is given to the first level as its MIP start
    (a time-limited solve then always has a plan); the second level starts from the
    first's plan."""
    refuse_unfixed_collections(field)
    began = time.perf_counter()
    sensors = np.asarray(field.sensors, dtype=float).reshape(-1, 2)
    pairs = _pairs(sensors, sites, scenario.cluster.range_m)
    instance = uav_routing_instance(scenario, sites)
    budget = EnumerationBudget(max_routes=max_routes, max_seconds=max(time_limit_s / 2, 1.0))
    listed = enumerate_routes(instance, budget)
    routes = [tuple(j - 1 for j in r) for r in listed.routes]
    if not routes:
        return None, "no candidate site can be reached by any route"
    capacity = scenario.cluster.capacity
    costs = [float(c) for c in listed.costs]
    fleet_model = build_p1_joint_model(routes, costs, pairs, len(sensors), capacity)
    left = time_limit_s - (time.perf_counter() - began)
    known = _start_values(fleet_model, routes, start) if start is not None else None
    fleet = solve(fleet_model, _options(left / 2), warm_start=known)
    if not fleet.has_solution or fleet.objective is None:
        return None, f"no plan serves every sensor ({fleet.termination.value})"
    uavs = round(fleet.objective)
    energy_model = build_p1_joint_model(
        routes, costs, pairs, len(sensors), capacity, objective="energy", max_vehicles=uavs
    )
    left = time_limit_s - (time.perf_counter() - began)
    first = _solved_values(fleet_model, energy_model)
    info = solve(energy_model, _options(left), warm_start=first)
    if not info.has_solution:  # the fleet level's plan is a plan of the energy level
        energy_model, info = fleet_model, fleet
    plan = _plan(scenario, sensors, sites, energy_model, listed.complete, fleet, info, began)
    return plan, plan.message


def _options(seconds: float) -> SolverOptions:
    return SolverOptions(time_limit_s=max(seconds, 1.0), highs_options=JOINT_HIGHS_OPTIONS)


@dataclass(frozen=True)
class JointStart:
    """A known plan over the candidate sites: its routes (tuples of site indices) and each
    sensor's site."""

    routes: tuple[tuple[int, ...], ...]
    site_of: tuple[int, ...]


def _start_values(
    model: Any, routes: list[tuple[int, ...]], start: JointStart
) -> list[tuple[Any, float]]:
    """The start as values of the model's variables; its routes are matched to the
    enumerated ones by their sets of sites (one cheapest order is enumerated per set)."""
    by_sites = {frozenset(r): k for k, r in enumerate(routes)}
    flown = {by_sites.get(frozenset(r)) for r in start.routes}
    values = [(model.fly[k], 1.0 if k in flown else 0.0) for k in model.ROUTES]
    values += [(model.assign[i, j], float(start.site_of[i] == j)) for i, j in model.PAIRS]
    visited = {j for r in start.routes for j in r}
    values += [(model.visit[j], float(j in visited)) for j in model.SITES]
    return values


def _solved_values(solved: Any, model: Any) -> list[tuple[Any, float]]:
    """The first level's plan as a start of the second (the same variables)."""
    values = [(model.fly[k], float(round(solved.fly[k].value or 0.0))) for k in model.ROUTES]
    values += [
        (model.assign[i, j], float(round(solved.assign[i, j].value or 0.0))) for i, j in model.PAIRS
    ]
    values += [(model.visit[j], float(round(solved.visit[j].value or 0.0))) for j in model.SITES]
    return values


def refuse_unfixed_collections(field: SensorField) -> None:
    """The joint model fixes each site's collection (time, hover energy) before its members
    are chosen: it cannot model per-sensor packets or deadlines, nor several docks."""
    if field.packets is not None or field.deadlines_s is not None:
        raise InputError(
            "joint model: the field has per-sensor packets or deadlines; a site's "
            "collection would depend on its members, which the model does not express"
        )
    if field.n_docks > 1:
        raise InputError(f"joint model: plans from one dock only; the field has {field.n_docks}")


def _plan(
    scenario: Scenario,
    sensors: NDArray[np.float64],
    sites: NDArray[np.float64],
    model: object,
    complete: bool,
    fleet: SolveInfo,
    info: SolveInfo,
    began: float,
) -> JointPlan:
    """The solved model as a clustering (visited sites only) and routes over it."""
    flown = flown_routes(model)
    at_site = assignment_of(model, len(sensors))
    used = sorted({j for r in flown for j in r})
    index = {j: c for c, j in enumerate(used)}
    assignment = np.array([index.get(int(j), -1) for j in at_site], dtype=np.int64)
    proven = complete and fleet.proven_optimal and info.proven_optimal
    record = SolveInfo(
        "joint",
        Termination.OPTIMAL if proven else Termination.COMPLETED,
        SolutionStatus.OPTIMAL if proven else SolutionStatus.FEASIBLE,
        objective=info.objective,
        best_bound=info.best_bound if complete else None,
        runtime_s=time.perf_counter() - began,
        message="" if complete else "route enumeration incomplete: not a proof",
        details={"fleet": fleet.to_dict(), "energy": info.to_dict(), "sites": len(sites)},
    )
    clustering = Clustering(sites[used], assignment, "joint", record)
    ch_routes = tuple(tuple(index[j] for j in r) for r in flown)
    value = evaluate_routes(
        instance_from_clustering(scenario, clustering), [tuple(c + 1 for c in r) for r in ch_routes]
    )
    message = "proven over the candidate sites" if proven else "not proven"
    n_routes = len(model._routes)  # type: ignore[attr-defined]
    return JointPlan(
        clustering,
        ch_routes,
        value.vehicles,
        float(value.cost),
        proven,
        message,
        record,
        len(sites),
        n_routes,
    )


def joint_document(scenario: Scenario, field: SensorField, plan: JointPlan) -> SolutionDocument:
    """The joint plan as a solution document, for the independent checker."""
    instance = instance_from_clustering(scenario, plan.clustering)
    routes = [tuple(c + 1 for c in r) for r in plan.routes]
    records = route_records(instance, routes)
    value = evaluate_routes(instance, routes)
    routing = SolveInfo(
        "joint",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        objective=float(value.cost),
        message=plan.message,
    )
    return SolutionDocument.build(
        scenario,
        field.sensors,
        cluster_heads=cluster_heads_of(plan.clustering),
        routes=records,
        solver={"clustering": plan.info, "routing": routing},
        field_source="generated",
    )
