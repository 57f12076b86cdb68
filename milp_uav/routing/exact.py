"""Exact P4 with the arc-based MILP on HiGHS: lexicographic by successive solves.

Level 1 serves the most customers (skipped when it is trivially every reachable one:
with no fleet limit, each reachable customer could have a vehicle of its own); level 2
uses the fewest vehicles among those; level 3 spends the least energy with that fleet.
Each level is warm-started from the previous level's solution (and level 1 from an
optional heuristic solution). The whole run shares one time limit; if a level stops on
it, the later levels fix the best value found so far, and the result says at which
level the gap is open.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from milp_uav.errors import InputError
from milp_uav.models.p4_arc import (
    arc_model_data,
    build_p4_arc_model,
    routes_from_model,
    start_values,
)
from milp_uav.objective import relative_gap
from milp_uav.problems.routing import RoutingInstance, served_alone
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution, nothing_to_route
from milp_uav.solve import SolverOptions, solve


@dataclass(frozen=True)
class ArcMilpOptions:
    """Limits and model options of the arc MILP; ``time_limit_s`` bounds all levels together."""

    time_limit_s: float = 60.0
    mip_rel_gap: float = 1e-6
    threads: int | None = None
    fleet_rows: bool = True
    two_cycle_rows: bool = True
    log: bool = False
    highs_options: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (self.time_limit_s > 0 and math.isfinite(self.time_limit_s)):
            raise InputError(
                f"time limit: must be a positive number of seconds, got {self.time_limit_s!r}"
            )


@dataclass(frozen=True)
class LevelRecord:
    """One lexicographic level: its value, a valid bound, the solve record, and the proof.

    ``proven``: the value is proven to be the lexicographic optimum's value at this level
    (every earlier level proven too, and this level's bound meets its value). ``bound`` is
    valid for the instance given the earlier levels' values (None when there is none).
    """

    name: str
    value: float | None
    bound: float | None
    info: SolveInfo | None  # None when the level was settled without a solve
    proven: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "bound": self.bound,
            "proven": self.proven,
            "termination": self.info.termination.value if self.info else "trivial",
            "runtime_s": self.info.runtime_s if self.info else 0.0,
        }


LEXICOGRAPHIC_LEVELS = ("served", "vehicles", "cost")


def required_levels(instance: RoutingInstance) -> tuple[str, ...]:
    """The levels whose proof makes a result optimal: all three, or the cost alone."""
    return LEXICOGRAPHIC_LEVELS if instance.objective == "lexicographic" else ("cost",)


def level_gap(level: LevelRecord) -> float | None:
    """The relative gap of one level (the served level is a maximisation)."""
    return relative_gap(level.value, level.bound, maximise=level.name == "served")


def finish_levels(
    instance: RoutingInstance,
    routes: list[tuple[int, ...]] | tuple[tuple[int, ...], ...],
    levels: list[LevelRecord],
    *,
    method: str,
    started: float,
    deadline: float,
    time_limit_s: float,
    details: dict[str, Any],
    infeasible: bool = False,
    message: str = "",
) -> RoutingSolution:
    """One record for the levels of an exact router (the same rules for every one of them).

    Optimal only when every level the objective needs is proven; otherwise the first
    level that is not proven is the open one, and the gap is that level's (its name in
    ``details.gap_level``, each level's value, bound and proof in ``details.levels``).
    ``best_bound`` is in the units of the objective (the cost): it is given when the
    cost level is the open one or every level is proven. ``infeasible``: the caller
    proved that the instance has no solution.
    """
    solution = RoutingSolution.of(
        instance, routes, SolveInfo(method, Termination.COMPLETED, SolutionStatus.NONE)
    )
    by_name = {lv.name: lv for lv in levels}
    open_name = next(
        (n for n in required_levels(instance) if n not in by_name or not by_name[n].proven), None
    )
    open_level = by_name.get(open_name) if open_name else None
    if infeasible:
        termination = Termination.INFEASIBLE
    elif open_name is None:
        termination = Termination.OPTIMAL
    else:
        stops = [lv.info.termination for lv in levels if lv.info is not None]
        if Termination.INTERRUPTED in stops:
            termination = Termination.INTERRUPTED
        elif Termination.TIME_LIMIT in stops or time.perf_counter() >= deadline:
            termination = Termination.TIME_LIMIT
        else:
            termination = Termination.COMPLETED  # stopped by a budget: nothing more proven
    has = solution.value.feasible and not infeasible and (bool(solution.routes) or bool(levels))
    objective = float(solution.value.cost) if has else None
    cost_level = by_name.get("cost")
    bound = None
    if cost_level is not None and open_name in (None, "cost"):
        bound = cost_level.bound
    if open_name is None:
        gap: float | None = relative_gap(objective, bound)
    else:
        gap = level_gap(open_level) if open_level is not None else None
    status = (
        SolutionStatus.OPTIMAL
        if termination is Termination.OPTIMAL
        else (SolutionStatus.FEASIBLE if has else SolutionStatus.NONE)
    )
    notes = [message] if message else []
    if open_name is not None and not infeasible:
        notes.append(f"not proven: the '{open_name}' level is open")
    info = SolveInfo(
        method=method,
        termination=termination,
        status=status,
        objective=objective,
        best_bound=bound,
        gap=gap,
        runtime_s=time.perf_counter() - started,
        time_limit_s=time_limit_s,
        message="; ".join(notes),
        details={
            **details,
            "levels": {lv.name: lv.to_dict() for lv in levels},
            "gap_level": open_name,
            "served": solution.value.served,
            "vehicles": solution.value.vehicles,
        },
    )
    return RoutingSolution(solution.routes, solution.value, info)


def time_left(deadline: float) -> float:
    """Seconds to the deadline (negative once it has passed)."""
    return deadline - time.perf_counter()


# A level that would get less than this is not started: its result could not count.
MIN_LEVEL_S = 0.05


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
    start = time.perf_counter() if started is None else started
    deadline = start + options.time_limit_s
    data = arc_model_data(instance)
    details: dict[str, Any] = {
        "arcs": len(data.arcs),
        "arcs_total": data.arcs_total,
        "arcs_removed_time": data.arcs_removed_time,
        "arcs_removed_resource": data.arcs_removed_resource,
        "unreachable": {str(j): r for j, r in data.unreachable.items()},
    }

    def finish(
        routes: Any, levels: list[LevelRecord], infeasible: bool = False, message: str = ""
    ) -> RoutingSolution:
        return finish_levels(
            instance,
            routes or [],
            levels,
            method="highs-arc",
            started=start,
            deadline=deadline,
            time_limit_s=options.time_limit_s,
            details=details,
            infeasible=infeasible,
            message=message,
        )

    if instance.objective == "cost" and data.unreachable:
        return finish(
            [],
            [],
            infeasible=True,
            message=f"infeasible because customers {sorted(data.unreachable)[:10]} "
            "cannot be served by any vehicle",
        )
    if not data.customers:
        return nothing_to_route(instance, "highs-arc", start, details)
    incumbent = (
        list(warm_start.routes) if warm_start is not None and warm_start.value.feasible else None
    )
    solver = _ArcLevels(instance, options, data, deadline)
    routes, levels = solver.solve(incumbent)
    return finish(routes, levels, infeasible=solver.infeasible)


class _ArcLevels:
    """The successive solves of the arc model, each warm-started from the last."""

    def __init__(
        self, instance: RoutingInstance, options: ArcMilpOptions, data: Any, deadline: float
    ) -> None:
        self.instance = instance
        self.options = options
        self.data = data
        self.deadline = deadline
        self.infeasible = False  # proven: a 'cost' instance with no feasible route set

    def build(
        self, objective: str, min_served: int | None = None, max_vehicles: int | None = None
    ) -> Any:
        return build_p4_arc_model(
            self.instance,
            objective=objective,
            min_served=min_served,
            max_vehicles=max_vehicles,
            fleet_rows=self.options.fleet_rows,
            two_cycle_rows=self.options.two_cycle_rows,
            data=self.data,
        )

    def run(self, model: Any, routes: Any, method: str) -> SolveInfo:
        ws = start_values(model, self.instance, routes) if routes is not None else None
        return solve(
            model,
            SolverOptions(
                time_limit_s=max(time_left(self.deadline), MIN_LEVEL_S),
                mip_rel_gap=self.options.mip_rel_gap,
                threads=self.options.threads,
                log=self.options.log,
                highs_options=self.options.highs_options,
            ),
            warm_start=ws,
            method=method,
        )

    def out_of_time(self) -> bool:
        return time_left(self.deadline) < MIN_LEVEL_S

    def solve(self, incumbent: Any) -> tuple[Any, list[LevelRecord]]:
        """(routes, level records) of the levels solved before the deadline."""
        inst = self.instance
        levels: list[LevelRecord] = []
        if inst.objective == "cost":
            model = self.build("total_cost")
        else:
            served_target, incumbent = self.served_level(incumbent, levels)
            if served_target is None or self.out_of_time():
                return incumbent, levels
            # level 2: fewest vehicles
            model = self.build("fleet", min_served=served_target)
            info = self.run(model, incumbent, "highs-arc-fleet")
            if not info.has_solution:
                levels.append(LevelRecord("vehicles", None, _ceil(info.best_bound), info))
                return incumbent, levels
            incumbent = routes_from_model(model)
            fleet_target = round(info.objective or 0)
            proven = levels[-1].proven and info.proven_optimal
            levels.append(
                LevelRecord("vehicles", float(fleet_target), _ceil(info.best_bound), info, proven)
            )
            if self.out_of_time():
                return incumbent, levels
            model = self.build("total_cost", min_served=served_target, max_vehicles=fleet_target)
        info = self.run(model, incumbent, "highs-arc-cost")
        if inst.objective == "cost" and info.termination is Termination.INFEASIBLE:
            # every customer must be served and the model (all of P4, nothing restricted) says no
            self.infeasible = True
            return [], [LevelRecord("cost", None, None, info)]
        if info.has_solution:
            incumbent = routes_from_model(model)
        proven = all(lv.proven for lv in levels) and info.proven_optimal
        levels.append(LevelRecord("cost", info.objective, info.best_bound, info, proven))
        return incumbent, levels

    def served_level(self, incumbent: Any, levels: list[LevelRecord]) -> tuple[int | None, Any]:
        """Level 1, most customers served: (its value, the incumbent), None if not solved.

        Trivially all of them when each can have a vehicle of its own (no binding fleet
        limit, every customer's own route feasible).
        """
        reachable = len(self.data.customers)
        limit = self.instance.max_vehicles
        if (limit is None or limit >= reachable) and set(self.data.customers) <= served_alone(
            self.instance
        ):
            levels.append(LevelRecord("served", float(reachable), float(reachable), None, True))
            if incumbent is not None and sum(len(r) for r in incumbent) < reachable:
                incumbent = None  # it does not reach level 1's optimum: no use as a start below
            return reachable, incumbent
        if self.out_of_time():
            return None, incumbent
        model = self.build("served")
        info = self.run(model, incumbent, "highs-arc-served")
        if not info.has_solution:
            levels.append(LevelRecord("served", None, _floor(info.best_bound), info))
            return None, incumbent
        served = round(info.objective or 0)
        bound = _floor(info.best_bound)
        levels.append(LevelRecord("served", float(served), bound, info, info.proven_optimal))
        return served, routes_from_model(model)


def _floor(bound: float | None) -> float | None:
    return float(math.floor(bound + 1e-6)) if bound is not None else None


def _ceil(bound: float | None) -> float | None:
    return float(math.ceil(bound - 1e-6)) if bound is not None else None
