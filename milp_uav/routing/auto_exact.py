"""The one exact router for users: set partitioning where routes can be listed, else BPC.

At the paper's scale every feasible route can be enumerated quickly and set
partitioning over them is the fastest proof (:mod:`milp_uav.routing.set_partitioning`).
Where routes hold many customers the enumeration explodes; branch-price-and-cut
(:mod:`milp_uav.routing.branch_price_cut`) then gets the time left, with the warm start.
Set partitioning is taken when the enumeration completes within its budget and lists at
most :data:`SP_MAX_ROUTES` routes.
Either way the result carries a valid bound and an honest status within the limit; its
``details["exact_path"]`` says which way was taken and why.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from milp_uav.problems.routing import RoutingInstance
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.branch_price_cut import BranchPriceCutOptions, solve_branch_price_cut
from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes, work_budget
from milp_uav.routing.retiming import solved_on_restriction
from milp_uav.routing.set_partitioning import (
    HUGE_MODEL_COLUMNS,
    SetPartitioningOptions,
    solve_set_partitioning,
)
from milp_uav.solve import SolverOptions
from milp_uav.work import active_work

# The enumeration gets at most this share of the time limit before BPC takes over.
ENUMERATION_SHARE = 0.25
# Set partitioning only up to this many routes: beyond, HiGHS's MIP does not keep the time
# limit (measured: 163 s for a 120 s limit on 156,856 routes of a 128-CH field, d_th =
# 400 m, 100 s deadline), so BPC gets the instance instead.
SP_MAX_ROUTES = HUGE_MODEL_COLUMNS


@dataclass(frozen=True)
class ExactOptions(BranchPriceCutOptions):
    """BPC's settings, and the enumeration budget that decides for set partitioning."""

    max_routes: int = 200_000
    enumeration_seconds: float = 20.0

    def __post_init__(self) -> None:
        super().__post_init__()
        EnumerationBudget(self.max_routes, self.enumeration_seconds)  # validates the budget


def _solver_fields(options: SolverOptions) -> dict[str, object]:
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(SolverOptions)}


def solve_exact(
    instance: RoutingInstance,
    options: ExactOptions | None = None,
    warm_start: RoutingSolution | None = None,
    *,
    started: float | None = None,
) -> RoutingSolution:
    """Enumerate within the budget; set partitioning if complete, BPC otherwise."""
    options = options or ExactOptions()
    started = time.perf_counter() if started is None else started
    left = options.time_limit_s - (time.perf_counter() - started)
    seconds = ENUMERATION_SHARE * left
    if active_work() is None:  # a work limit counts labels instead
        seconds = min(options.enumeration_seconds, seconds)
    route_set = enumerate_routes(instance, work_budget(options.max_routes, seconds))
    if route_set.complete and len(route_set) <= SP_MAX_ROUTES:
        sp = SetPartitioningOptions(
            **_solver_fields(options),  # type: ignore[arg-type]
            max_routes=options.max_routes,
            enumeration_seconds=options.enumeration_seconds,
        )
        solution = solve_set_partitioning(instance, sp, warm_start, route_set, started=started)
        why = f"set partitioning over all {len(route_set)} feasible routes"
    else:
        bpc = BranchPriceCutOptions(
            **{f.name: getattr(options, f.name) for f in dataclasses.fields(BranchPriceCutOptions)}
        )
        if instance.speeds is None:
            solution = solve_branch_price_cut(instance, bpc, warm_start, started=started)
        else:  # BPC's arc costs cannot price least-energy speeds: plan at v_max, re-time
            solution = solved_on_restriction(
                instance,
                warm_start,
                lambda fixed, start: solve_branch_price_cut(fixed, bpc, start, started=started),
            )
        why = (
            f"branch-price-and-cut: the route enumeration stopped ({route_set.stop_reason})"
            if not route_set.complete
            else f"branch-price-and-cut: {len(route_set)} routes are too many for set "
            f"partitioning (more than {SP_MAX_ROUTES})"
        )
    solution.info.details["exact_path"] = why
    return solution
