"""Methods for P4: route vehicles (UAVs) over a generic routing instance.

:func:`route` dispatches by name:

- ``milp``: the exact arc-based MILP on HiGHS (lexicographic), warm-started from a short
  metaheuristic run (OR-Tools GLS, 2 s or a tenth of the time limit, within the limit);
- ``sp``: every feasible route enumerated, then a set-partitioning MILP on HiGHS
  (lexicographic): exact at the paper's scale, where the arc model stalls;
- ``cg``: column generation (ng-route pricing) for a lower bound where routes are too
  many to list, with an integer solution from the final restricted master;
- ``bpc``: branch-price-and-cut (compiled ng-route labelling, subset-row and capacity
  cuts, branching on the fleet and on arcs): exact where routes are too many to list;
- ``exact``: the one exact router for users: ``sp`` when the enumeration of every route
  completes within its budget, ``bpc`` with the time left otherwise;
- ``tabu``, ``sa``, ``gls``, ``generic-tabu``, ``greedy``, ``auto``: Google OR-Tools
  routing with that local-search metaheuristic (``auto``: OR-Tools' own default);
- ``pyvrp``: PyVRP's hybrid genetic search (optional extra ``milp-uav[pyvrp]``), with the
  battery as a maximum route "distance" over arc energies;
- ``vrpsolver``: a peer exact router, VRPSolverEasy's branch-cut-and-price (optional extra
  ``milp-uav[peer]``), on the cost-only instances it expresses exactly (others refused).

Under a work limit (:mod:`milp_uav.work`) the OR-Tools routers (warm starts included) stop
on a number of solutions and BPC on a number of nodes, their time limits a safety cap.
"""

from __future__ import annotations

from typing import Any

from milp_uav.defaults import DEFAULT_ROUTER
from milp_uav.errors import InputError
from milp_uav.options import options_object
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import Termination
from milp_uav.routing.base import RoutingSolution

ORTOOLS_ROUTERS = ("tabu", "sa", "gls", "generic-tabu", "greedy", "auto")
EXACT_ROUTERS = ("exact", "bpc", "milp", "sp", "cg")
OTHER_HEURISTICS = ("pyvrp",)
# exact routers of other projects, to hold ours against: optional, and no warm start
PEER_ROUTERS = ("vrpsolver",)
ROUTERS = EXACT_ROUTERS + ORTOOLS_ROUTERS + OTHER_HEURISTICS + PEER_ROUTERS
# the routers that price a route at its least-energy speeds (instance.speeds); the others
# plan every leg at v_max and their routes are re-timed (milp_uav.routing.retiming)
SPEED_ROUTERS = ("sp", "exact")
# the routers whose pricing is compiled (numba): compiled before their clock starts
PRICING_ROUTERS = ("exact", "bpc", "cg")
# Budget of the metaheuristic that warm-starts the exact routers: at most this, and at
# most this share of the exact router's time limit (which the warm start counts against).
WARM_START_TIME_S = 2.0
WARM_START_SHARE = 0.1
# BPC finds its own incumbents (integral nodes, the restricted master as a MILP), and set
# partitioning through 'exact' only runs where it proves fast: a short start is enough.
SHORT_WARM_START_S = 0.5


def route(
    instance: RoutingInstance,
    router: str = DEFAULT_ROUTER,
    *,
    time_limit_s: float | None = None,
    warm_start: RoutingSolution | None = None,
    **options: Any,
) -> RoutingSolution:
    """Solve the routing instance with the named router (see ``ROUTERS``).

    ``options`` are the fields of the router's options class (``OrToolsOptions``,
    ``PyvrpOptions``, ``ArcMilpOptions``, ``SetPartitioningOptions``,
    ``ColumnGenerationOptions``, ``BranchPriceCutOptions``, ``ExactOptions``,
    ``VrpSolverOptions``); a keyword the router does not
    take is refused by name.
    :func:`milp_uav.route` is the same call with the keywords typed.
    """
    if router not in ROUTERS:
        raise InputError(f"router {router!r} not understood; use one of {', '.join(ROUTERS)}")
    if instance.speeds is not None and router not in SPEED_ROUTERS:
        from milp_uav.routing.retiming import solved_on_restriction

        return solved_on_restriction(
            instance,
            warm_start,
            lambda fixed, start: route(
                fixed, router, time_limit_s=time_limit_s, warm_start=start, **options
            ),
        )
    if router in PRICING_ROUTERS:
        from milp_uav.routing.labelling import warm_up

        warm_up()
    if time_limit_s is not None:
        options["time_limit_s"] = time_limit_s
    what = f"router {router!r}"
    if router in PEER_ROUTERS + OTHER_HEURISTICS:
        return _route_other(instance, router, what, options)
    if router in ORTOOLS_ROUTERS:
        return _route_ortools(instance, router, what, options)
    return _route_exact(instance, router, what, warm_start, options)


def _route_other(
    instance: RoutingInstance, router: str, what: str, options: dict[str, Any]
) -> RoutingSolution:
    """PyVRP and the peer exact router: their own options, no warm start."""
    if router == "pyvrp":
        from milp_uav.routing.pyvrp_router import PyvrpOptions, solve_pyvrp

        options.pop("solution_limit", None)  # PyVRP's deterministic budget is max_iterations
        return solve_pyvrp(instance, options_object(PyvrpOptions, what, options))
    from milp_uav.routing.vrpsolver_router import VrpSolverOptions, solve_vrpsolver

    return solve_vrpsolver(instance, options_object(VrpSolverOptions, what, options))


def _route_ortools(
    instance: RoutingInstance, router: str, what: str, options: dict[str, Any]
) -> RoutingSolution:
    """An OR-Tools metaheuristic; under a work limit it stops on a number of solutions."""
    from milp_uav.routing.ortools_router import OrToolsOptions, solve_ortools
    from milp_uav.work import active_work, note_cap_hit

    work = active_work()
    if work is not None:  # a number of solutions, the time a safety cap
        options.setdefault("solution_limit", work.of("ortools_solutions"))
    found = solve_ortools(instance, router, options_object(OrToolsOptions, what, options))
    if found.info.termination is Termination.TIME_LIMIT:
        note_cap_hit(f"OR-Tools {router}")
    return found


def _exact_router(router: str) -> tuple[type, Any]:
    """The options class and the solve function of an exact router (imported on use)."""
    if router == "sp":
        from milp_uav.routing.set_partitioning import (
            SetPartitioningOptions,
            solve_set_partitioning,
        )

        return SetPartitioningOptions, solve_set_partitioning
    if router == "cg":
        from milp_uav.routing.column_generation import (
            ColumnGenerationOptions,
            solve_column_generation,
        )

        return ColumnGenerationOptions, solve_column_generation
    if router == "bpc":
        from milp_uav.routing.branch_price_cut import (
            BranchPriceCutOptions,
            solve_branch_price_cut,
        )

        return BranchPriceCutOptions, solve_branch_price_cut
    if router == "exact":
        from milp_uav.routing.auto_exact import ExactOptions, solve_exact

        return ExactOptions, solve_exact
    from milp_uav.routing.exact import ArcMilpOptions, solve_arc_milp

    return ArcMilpOptions, solve_arc_milp


def _route_exact(
    instance: RoutingInstance,
    router: str,
    what: str,
    warm_start: RoutingSolution | None,
    options: dict[str, Any],
) -> RoutingSolution:
    """An exact router, warm-started by a short GLS run unless given a start; the time
    limit bounds the whole run, the warm start included."""
    import time

    from milp_uav.work import active_work

    started = time.perf_counter()
    work = active_work()
    if work is not None and router in ("bpc", "exact"):
        options.setdefault("node_limit", work.of("bpc_nodes"))
    options_class, solve_exact_router = _exact_router(router)
    exact_options: Any = options_object(options_class, what, options)
    if warm_start is None and instance.n_nodes > 1:
        most = SHORT_WARM_START_S if router in ("bpc", "exact") else WARM_START_TIME_S
        budget = WARM_START_SHARE * exact_options.time_limit_s
        # under a work limit the start stops on its solutions, the time is a safety cap
        warm_start = route(instance, "gls", time_limit_s=budget if work else min(most, budget))
    solution: RoutingSolution = solve_exact_router(
        instance, exact_options, warm_start, started=started
    )
    return solution
