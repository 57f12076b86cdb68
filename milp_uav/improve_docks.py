"""The route-aware loop with several docks: one loop per dock over the CHs its UAVs serve.

Routes from different docks share nothing (each UAV leaves and lands at its own dock),
so a plan from several docks improves dock by dock: the CHs that dock d's routes visit,
with their members, form a one-dock plan from d, which :func:`~milp_uav.improve.improve_plan`
improves (sites moved along the routes, routes merged or emptied, small groups of routes
regrouped, re-routed) with those routes as its first routing. Each dock's loop is
monotone and, since every CH of its plan is served, never flies more UAVs from that dock,
so the fleet limits (per dock and in all) still hold. The docks' plans are put back
together with the CHs no dock serves (unchanged), re-evaluated on a multi-depot instance
built afresh, and kept only if no worse than the plan given in the loop's order.

Within a dock's loop, which dock serves a CH is fixed. Once the sites have moved, the
joined sites are routed again from every dock (the router decides each CH's dock afresh,
a moved site may now be cheaper from another dock) in the time the loops leave of the
budget; those routes replace the joined ones only if they are better in the loop's order.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from milp_uav.clustering.relocation import moved_record
from milp_uav.field import SensorField
from milp_uav.improve import (
    DEFAULT_BUDGET_S,
    ImprovedPlan,
    improve_plan,
    loop_mode,
    plan_value,
    regrouped_record,
)
from milp_uav.objective import LexValue
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.uav import field_multi_depot_instance, field_routing_instance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import MultiDepotSolution, RoutingSolution
from milp_uav.scenario import Scenario

# A dock's loop gets at least this (a dock with few CHs still needs a round or two).
MIN_DOCK_BUDGET_S = 1.0
# options of route_from_depots that a one-dock router does not take
DOCK_OPTIONS = ("workers", "scheduler")


@dataclass(frozen=True)
class DockImprovement:
    """The plan after the docks' loops (or the one given, if they did not improve it),
    and each dock's loop (dock index, its result)."""

    clustering: Clustering
    instance: MultiDepotInstance
    solution: MultiDepotSolution
    loops: tuple[tuple[int, ImprovedPlan], ...]
    improved: bool
    message: str


def improve_from_docks(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    instance: MultiDepotInstance,
    solution: MultiDepotSolution,
    router: str = "exact",
    *,
    routing_time_limit_s: float | None = None,
    routing_options: dict[str, Any] | None = None,
    budget_s: float = DEFAULT_BUDGET_S,
    reroute: bool = True,
    **loop_options: Any,
) -> DockImprovement:
    """Run the route-aware loop per dock on ``solution`` (see the module); ``budget_s`` is
    shared among the docks in proportion to their CHs, and with ``reroute`` what the
    loops leave of it routes the moved sites again from every dock; ``routing_options``
    and ``loop_options`` (``max_rounds``, ``min_gain``, ``merge``, ``regroup``) go to each
    dock's :func:`~milp_uav.improve.improve_plan`."""
    began = time.perf_counter()
    n_docks = instance.n_depots
    served_by = {
        d: sorted({j - n_docks for depot, r in solution.routes if depot == d for j in r})
        for d in range(n_docks)
    }
    served_by = {d: chs for d, chs in served_by.items() if chs}
    total = sum(len(chs) for chs in served_by.values()) or 1
    loops: list[tuple[int, ImprovedPlan]] = []
    # how the docks' components are run is route_from_depots' business, not one dock's
    one_dock = {k: v for k, v in (routing_options or {}).items() if k not in DOCK_OPTIONS}
    for d, chs in served_by.items():
        left = budget_s - (time.perf_counter() - began)
        share = max(left * len(chs) / total, MIN_DOCK_BUDGET_S)
        total -= len(chs)
        routes = [r for depot, r in solution.routes if depot == d]
        options = {
            "routing_time_limit_s": routing_time_limit_s,
            "routing_options": one_dock,
            "budget_s": share,
            **loop_options,
        }
        loops.append((d, _dock_loop(scenario, field, clustering, d, chs, routes, router, options)))
    seconds = time.perf_counter() - began
    joined = _joined(scenario, field, clustering, instance, solution, loops, served_by, seconds)
    left = budget_s - (time.perf_counter() - began)
    if not (reroute and joined.improved and left >= MIN_DOCK_BUDGET_S):
        return joined
    limit = left if routing_time_limit_s is None else min(left, routing_time_limit_s)
    return _rerouted(joined, router, limit, routing_options or {})


def _rerouted(
    joined: DockImprovement, router: str, time_limit_s: float, routing_options: dict[str, Any]
) -> DockImprovement:
    """The joined sites routed again from every dock, if that is better (module docstring)."""
    from milp_uav.routing.multi_depot import route_from_depots

    n_docks = joined.instance.n_depots
    again = route_from_depots(joined.instance, router, time_limit_s=time_limit_s, **routing_options)
    before = depot_plan_value(joined.clustering, joined.solution, n_docks)
    after = depot_plan_value(joined.clustering, again, n_docks)
    if not (again.value.feasible and after.better_than(before)):
        return joined
    was = _dock_of(joined.solution)
    moved = sum(1 for j, d in _dock_of(again).items() if was.get(j, d) != d)
    message = (
        f"{joined.message}; the moved sites routed again from every dock: "
        f"{_change(before, after)}, {moved} CHs served from another dock"
    )
    return dataclasses.replace(joined, solution=again, message=message)


def _dock_of(solution: MultiDepotSolution) -> dict[int, int]:
    """Node -> the dock whose route serves it."""
    return {j: d for d, r in solution.routes for j in r}


def _dock_loop(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    dock: int,
    chs: list[int],
    routes: list[tuple[int, ...]],
    router: str,
    options: dict[str, Any],
) -> ImprovedPlan:
    """Dock ``dock``'s plan as a one-dock plan (its CHs, their members, its routes), improved."""
    x, y = field.docks[dock]
    one = scenario.replace(
        **{"field.docks": [], "field.dock_grid_m": None, "field.dock_x_m": x, "field.dock_y_m": y}
    )
    sensors = np.flatnonzero(np.isin(clustering.assignment, chs))
    local = {c: k for k, c in enumerate(chs)}
    part = SensorField(
        field.sensors[sensors],
        field.width_m,
        field.height_m,
        ((x, y),),
        packets=None if field.packets is None else field.packets[sensors],
        deadlines_s=None if field.deadlines_s is None else field.deadlines_s[sensors],
        source=field.source or "part of a generated field",
    )
    sub = Clustering(
        clustering.ch_positions[chs],
        np.array([local[int(c)] for c in clustering.assignment[sensors]], dtype=np.int64),
        clustering.method,
        clustering.info,
    )
    instance = field_routing_instance(one, part, sub)
    n_docks = field.n_docks
    info = SolveInfo(
        f"{router} from {n_docks} docks", Termination.COMPLETED, SolutionStatus.FEASIBLE
    )
    first = RoutingSolution.of(
        instance, [tuple(local[j - n_docks] + 1 for j in r) for r in routes], info
    )
    return improve_plan(one, part, sub, router, initial=first, **options)


def _joined(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    instance: MultiDepotInstance,
    solution: MultiDepotSolution,
    loops: list[tuple[int, ImprovedPlan]],
    served_by: dict[int, list[int]],
    seconds: float,
) -> DockImprovement:
    """The docks' plans with the unserved CHs, checked afresh; the given plan if worse."""
    n_docks = instance.n_depots
    if any(_regrouped(loop) for _, loop in loops):
        joined, routes = _renumbered(field, clustering, loops, served_by, n_docks)
        record = regrouped_record(clustering, joined, seconds, field)
    else:  # members kept: each CH keeps its index, only its site moved
        positions = clustering.ch_positions.copy()
        routes = []
        for d, loop in loops:
            chs = served_by[d]
            positions[chs] = loop.clustering.ch_positions
            routes += [(d, tuple(n_docks + chs[j - 1] for j in r)) for r in loop.solution.routes]
        sensors = np.asarray(field.sensors, dtype=float)
        record = moved_record(clustering, positions, loop_mode(clustering), seconds, sensors)
        joined = Clustering(positions, clustering.assignment, clustering.method)
    joined = Clustering(joined.ch_positions, joined.assignment, clustering.method, record)
    fresh = field_multi_depot_instance(scenario, field, joined)
    info = SolveInfo(
        f"{solution.info.method}, then the route-aware loop per dock",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        runtime_s=solution.info.runtime_s + seconds,
        message="the docks' routes after their loops (no proof for the moved sites)",
        details={"per_dock": [[d, loop.stopped] for d, loop in loops]},
    )
    better = MultiDepotSolution.of(fresh, routes, info)
    before = depot_plan_value(clustering, solution, n_docks)
    after = depot_plan_value(joined, better, n_docks)
    if not (better.value.feasible and after.better_than(before)):
        message = "the route-aware loop per dock found no better plan"
        return DockImprovement(clustering, instance, solution, tuple(loops), False, message)
    message = f"route-aware loop per dock ({len(loops)} docks): {_change(before, after)}"
    return DockImprovement(joined, fresh, better, tuple(loops), True, message)


def _change(before: LexValue, after: LexValue) -> str:
    """'1 UAVs fewer, 2.36 kJ more': what a better plan changed (energy may rise when
    a UAV fewer flies)."""
    saved_kj = (before.energy_j - after.energy_j) / 1e3
    energy = f"{abs(saved_kj):.2f} kJ {'less' if saved_kj >= 0 else 'more'}"
    return f"{before.uavs - after.uavs} UAVs fewer, {energy}"


def _regrouped(loop: ImprovedPlan) -> bool:
    info = loop.clustering.info
    return info is not None and info.details.get("moved_chs") == "regrouped"


def _renumbered(
    field: SensorField,
    clustering: Clustering,
    loops: list[tuple[int, ImprovedPlan]],
    served_by: dict[int, list[int]],
    n_docks: int,
) -> tuple[Clustering, list[tuple[int, tuple[int, ...]]]]:
    """Members changed somewhere: the CHs no dock serves first (as they were), then each
    dock's CHs after its loop; the routes over those indices."""
    served = {c for chs in served_by.values() for c in chs}
    kept = [c for c in range(clustering.n_chs) if c not in served]
    positions = [clustering.ch_positions[kept]]
    assignment = np.full(field.n_sensors, UNASSIGNED, dtype=np.int64)
    for k, c in enumerate(kept):
        assignment[clustering.assignment == c] = k
    offset = len(kept)
    routes = []
    for d, loop in loops:
        sensors = np.flatnonzero(np.isin(clustering.assignment, served_by[d]))
        local = loop.clustering.assignment
        assignment[sensors] = np.where(local >= 0, local + offset, UNASSIGNED)
        positions.append(loop.clustering.ch_positions)
        routes += [(d, tuple(n_docks + offset + j - 1 for j in r)) for r in loop.solution.routes]
        offset += loop.clustering.n_chs
    return Clustering(np.vstack(positions), assignment, clustering.method), routes


def depot_plan_value(
    clustering: Clustering, solution: MultiDepotSolution, n_docks: int
) -> LexValue:
    """:func:`~milp_uav.improve.plan_value` of routes from several docks (sensors served,
    UAVs, energy; node ``n_docks + c`` is CH ``c``)."""
    flat = RoutingSolution(
        tuple(tuple(j - n_docks + 1 for j in r) for _, r in solution.routes),
        solution.value,
        solution.info,
    )
    return plan_value(clustering, flat)
