"""P4 by the paper's metaheuristics on Google OR-Tools' routing library.

:func:`solve_ortools` hands a :class:`~milp_uav.problems.routing.RoutingInstance` to
OR-Tools (``pywrapcp.RoutingModel``) with one of its local-search metaheuristics
(:data:`METAHEURISTICS`), then re-evaluates the routes it returns on the exact (float)
instance with :meth:`RoutingSolution.of`.

Integer scaling
---------------
OR-Tools works on 64-bit integers only: the instance is scaled and rounded
conservatively by :mod:`milp_uav.routing.scaling` (``time_scale``, ``resource_scale``,
``cost_scale`` in :class:`OrToolsOptions`; every integer-feasible route is feasible on
the float instance, customers lost to rounding are reported under
``details["lost_to_rounding"]``, the lexicographic objective is one integer objective
whose weights order the levels). Here a transit (service at the tail plus travel) is
rounded as one term, so rounding loses at most one time unit per arc; the cost of an
arc that no route can use is capped at the largest cost of a usable one; the largest
possible objective stays below 2**62, as OR-Tools adds penalties of its own in guided
local search.

Dimensions
----------
- ``time``: transit(i, j) = service[i] + travel_time[i, j]; the cumul at a node is its
  service *start*, in [ready[j], due[j]]; slack (waiting) up to the horizon; each
  vehicle starts at ready[0] and ends (back at the depot) by the horizon.
- ``resource``: transit(i, j) = resource[i, j] (for the UAV the flight i -> j plus the
  hover at j); cumul starts at 0 and never exceeds the capacity.

Objectives
----------
``'cost'`` (Solomon): every customer is mandatory (no disjunction), each vehicle used
costs ``instance.fixed_vehicle_cost``, and OR-Tools minimises the total cost.
``'lexicographic'`` (P4): each customer is a disjunction with the penalty ``P`` of
:func:`~milp_uav.routing.scaling.objective_weights` and each vehicle used costs
``Fv``; ``instance.penalty`` is not used.

Termination
-----------
OR-Tools' status does not say which limit stopped a metaheuristic (they run until
one does; greedy descent and, on small instances, tabu search may end by themselves):
``SOLUTION_LIMIT`` when the solutions counted reach ``solution_limit``, ``TIME_LIMIT``
when the search used (98 % of) ``time_limit_s``, ``COMPLETED`` otherwise. The status
is kept in ``details["ortools_status"]``. No search proves optimality here: the status
is ``FEASIBLE`` or, without a feasible route set, ``NONE``.

Ctrl-C
------
OR-Tools holds Python's interpreter lock for the whole search, so Python would only
see a Ctrl-C when the search ends. The search therefore carries a custom limit, a
Python check OR-Tools calls thousands of times a second, and while it runs SIGINT
only raises a flag that the check reads (when the search runs in the main thread and
SIGINT has Python's default handler). The search then stops within milliseconds and
:func:`solve_ortools` raises :class:`KeyboardInterrupt`, as Python would have.

Determinism
-----------
OR-Tools routing runs on one thread and exposes no random seed (its simulated
annealing draws from a fixed internal seed). A run bounded by ``solution_limit`` is
deterministic: the same instance and options give the same routes on any machine, as
long as the solution limit is reached before ``time_limit_s`` (kept as a safety cap)
and no large-neighbourhood sub-search hits OR-Tools' own 0.1 s ``lns_time_limit``
(never the case on instances of a few dozen nodes). A run bounded only by
``time_limit_s`` depends on the machine's speed and load: the metaheuristic explores
as many solutions as it has time for.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import Termination
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.scaling import (
    MAX_UNITS,
    HeuristicRun,
    ScaleOverflow,
    budget_units,
    check_scale_options,
    modelled_time_span,
    objective_weights,
    positive_finite,
    resource_span,
    scale_instance,
    scaled_windows,
    starting_scales,
    up,
)

# Names of OR-Tools' local-search metaheuristics (``LocalSearchMetaheuristic`` values).
METAHEURISTICS: dict[str, str] = {
    "tabu": "TABU_SEARCH",
    "generic-tabu": "GENERIC_TABU_SEARCH",
    "sa": "SIMULATED_ANNEALING",
    "gls": "GUIDED_LOCAL_SEARCH",
    "greedy": "GREEDY_DESCENT",
    "auto": "AUTOMATIC",
}

# Names of OR-Tools' first-solution strategies (``FirstSolutionStrategy`` values). SWEEP
# (needs coordinates handed to OR-Tools) and ALL_UNPERFORMED (infeasible with mandatory
# customers) are left out.
FIRST_SOLUTION_STRATEGIES: dict[str, str] = {
    "path-cheapest-arc": "PATH_CHEAPEST_ARC",
    "path-most-constrained-arc": "PATH_MOST_CONSTRAINED_ARC",
    "savings": "SAVINGS",
    "parallel-savings": "PARALLEL_SAVINGS",
    "christofides": "CHRISTOFIDES",
    "best-insertion": "BEST_INSERTION",
    "parallel-cheapest-insertion": "PARALLEL_CHEAPEST_INSERTION",
    "sequential-cheapest-insertion": "SEQUENTIAL_CHEAPEST_INSERTION",
    "local-cheapest-insertion": "LOCAL_CHEAPEST_INSERTION",
    "local-cheapest-cost-insertion": "LOCAL_CHEAPEST_COST_INSERTION",
    "global-cheapest-arc": "GLOBAL_CHEAPEST_ARC",
    "local-cheapest-arc": "LOCAL_CHEAPEST_ARC",
    "first-unbound-min-value": "FIRST_UNBOUND_MIN_VALUE",
    "auto": "AUTOMATIC",
}

# Bound on the largest possible objective, with room for OR-Tools' own additions.
MAX_OBJECTIVE = 2**62


@dataclass(frozen=True)
class OrToolsOptions:
    """Search limits and integer scales for :func:`solve_ortools`.

    ``time_limit_s`` is always set (a safety cap); ``solution_limit`` bounds the number
    of solutions OR-Tools generates, a deterministic budget. ``time_scale``,
    ``resource_scale`` and ``cost_scale`` are integer units per second, per resource
    unit and per cost unit; ``None`` (the default) lets the router choose: 1000 units
    per second and per cost unit, and a power of ten that maps the capacity to at most
    1e7 units, each lowered if the integer model would not fit in 64 bits.
    """

    time_limit_s: float = 10.0
    solution_limit: int | None = None
    first_solution: str = "path-cheapest-arc"
    time_scale: float | None = None
    resource_scale: float | None = None
    cost_scale: float | None = None
    log_search: bool = False

    def __post_init__(self) -> None:
        positive_finite("OrToolsOptions", "time_limit_s", self.time_limit_s)
        if self.solution_limit is not None and (
            isinstance(self.solution_limit, bool)
            or not isinstance(self.solution_limit, int)
            or self.solution_limit < 1
        ):
            raise InputError(
                f"OrToolsOptions.solution_limit: expected a positive integer or None, "
                f"got {self.solution_limit!r}"
            )
        if self.first_solution not in FIRST_SOLUTION_STRATEGIES:
            raise InputError(
                f"OrToolsOptions.first_solution: {self.first_solution!r} not understood; use "
                f"one of {', '.join(FIRST_SOLUTION_STRATEGIES)}"
            )
        check_scale_options("OrToolsOptions", self)
        if not isinstance(self.log_search, bool):
            raise InputError(
                f"OrToolsOptions.log_search: expected true or false, got {self.log_search!r}"
            )

    def scales(self, capacity: float) -> tuple[dict[str, float], set[str]]:
        """The starting scales for an instance of this capacity, and those set by the user."""
        return starting_scales(self, capacity)


@dataclass(frozen=True)
class IntegerData:
    """The scaled model over ``nodes`` (model node k is instance node ``nodes[k]``, 0 the depot).

    Matrices and vectors are indexed by model node; ``resource`` and ``capacity`` are
    ``None`` when the capacity is infinite; ``fixed`` is the scaled fixed vehicle cost.
    """

    nodes: list[int]
    transit: NDArray[np.int64]
    ready: NDArray[np.int64]
    due: NDArray[np.int64]
    horizon: int
    resource: NDArray[np.int64] | None
    capacity: int | None
    cost: NDArray[np.int64]
    fixed: int

    @property
    def arc_costs(self) -> NDArray[np.int64]:
        return self.cost

    def lost_alone(self, k: int) -> bool:
        """Model customer k cannot be served alone in the integer model."""
        start = max(int(self.ready[0]) + int(self.transit[0, k]), int(self.ready[k]))
        if start > self.due[k] or start + int(self.transit[k, 0]) > self.horizon:
            return True
        if self.resource is None or self.capacity is None:
            return False
        return int(self.resource[0, k]) + int(self.resource[k, 0]) > self.capacity

    def restricted(self, keep: list[int]) -> IntegerData:
        """The data of the model nodes ``keep`` (0 first)."""
        sub = np.ix_(keep, keep)
        return IntegerData(
            [self.nodes[k] for k in keep],
            self.transit[sub],
            self.ready[keep],
            self.due[keep],
            self.horizon,
            None if self.resource is None else self.resource[sub],
            self.capacity,
            self.cost[sub],
            self.fixed,
        )


def integer_data(
    instance: RoutingInstance, nodes: list[int], n_vehicles: int, scales: dict[str, float]
) -> IntegerData:
    """The model over ``nodes`` at these scales; :class:`ScaleOverflow` if it does not fit."""
    ts, rs, cs = scales["time_scale"], scales["resource_scale"], scales["cost_scale"]
    m = len(nodes)
    sub = np.ix_(nodes, nodes)
    # A budget below this many units keeps every sum OR-Tools forms along a route in int64.
    limit = min(MAX_UNITS / 2, MAX_OBJECTIVE / (m + 1))
    off = ~np.eye(m, dtype=bool)

    span_s = modelled_time_span(instance, nodes)
    budget_s = min(instance.horizon, span_s)
    if budget_s * ts > limit:
        raise ScaleOverflow("time_scale", budget_s * ts / limit, "the time budget overflows")
    horizon, ready, due = scaled_windows(instance, nodes, span_s, ts, m)
    transit_s = instance.service[nodes][:, None] + instance.travel_time[sub]
    transit = up(transit_s, ts, cap=horizon + 1)
    usable = off & (transit <= horizon)

    resource = capacity = None
    if math.isfinite(instance.capacity):
        span_r = resource_span(instance.resource[sub] * off)
        budget = min(instance.capacity, span_r)
        if budget * rs > limit:
            raise ScaleOverflow("resource_scale", budget * rs / limit, "the capacity overflows")
        capacity = budget_units(instance.capacity, span_r, rs, m)
        resource = up(instance.resource[sub], rs, cap=capacity + 1)
        usable &= resource <= capacity

    scaled_cost = instance.cost[sub] * cs
    top = float(np.max(scaled_cost[usable], initial=0.0))
    fixed_scaled = instance.fixed_vehicle_cost * cs
    if max(top, fixed_scaled) * (m + 1) > MAX_OBJECTIVE:
        raise ScaleOverflow(
            "cost_scale", max(top, fixed_scaled) * (m + 1) / MAX_OBJECTIVE, "a cost overflows"
        )
    # An unusable arc's cost never counts: capped, it does not inflate the weights.
    cost = up(np.where(usable, instance.cost[sub], 0.0), cs)
    cost[~usable & off] = int(np.ceil(top))
    fixed = int(up(instance.fixed_vehicle_cost, cs))
    for a in (transit, cost):
        np.fill_diagonal(a, 0)
    if resource is not None:
        np.fill_diagonal(resource, 0)
    lexicographic = instance.objective == "lexicographic"
    worst = objective_weights(cost, n_vehicles, fixed, lexicographic).worst
    if worst >= MAX_OBJECTIVE:
        raise ScaleOverflow(
            "cost_scale",
            worst / MAX_OBJECTIVE,
            f"the objective may reach {worst:.3g} units, more than int64 allows with a margin",
        )
    return IntegerData(nodes, transit, ready, due, horizon, resource, capacity, cost, fixed)


def _termination_from(name: str) -> Termination:
    """Termination of a search that returned no solution, from OR-Tools' status name.

    ``ROUTING_INFEASIBLE`` maps to COMPLETED, not INFEASIBLE: the rounded integer model
    is stricter than the exact one, so its infeasibility proves nothing about the latter.
    """
    if name == "ROUTING_FAIL_TIMEOUT":
        return Termination.TIME_LIMIT
    if name == "ROUTING_INVALID":
        return Termination.ERROR
    return Termination.COMPLETED


@contextmanager
def interruptible(routing: Any) -> Iterator[None]:
    """Let Ctrl-C stop the search within milliseconds, then raise KeyboardInterrupt.

    See the module docstring: SIGINT sets a flag (when this is the main thread and
    SIGINT has Python's default handler), a custom limit reads it.
    """
    interrupted = [False]
    limit = routing.solver().CustomLimit(lambda: interrupted[0])  # kept alive by this frame
    routing.AddSearchMonitor(limit)
    take_over = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    if not take_over:
        yield
        return
    signal.signal(signal.SIGINT, lambda signum, frame: interrupted.__setitem__(0, True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if interrupted[0]:
        raise KeyboardInterrupt("the OR-Tools search was interrupted")


def _require_ortools(metaheuristic: str) -> None:
    """InputError for an unknown metaheuristic, or when OR-Tools is not installed."""
    if metaheuristic not in METAHEURISTICS:
        raise InputError(
            f"metaheuristic {metaheuristic!r} not understood; use one of "
            f"{', '.join(METAHEURISTICS)}"
        )
    try:
        from ortools.constraint_solver import pywrapcp  # noqa: F401
    except ImportError as err:
        raise InputError(
            f"the OR-Tools routers need Google OR-Tools (import failed: {err}); "
            "install it with 'pip install ortools'"
        ) from None


def solve_ortools(
    instance: RoutingInstance, metaheuristic: str = "tabu", options: OrToolsOptions | None = None
) -> RoutingSolution:
    """Route ``instance`` with an OR-Tools metaheuristic; see the module docstring.

    Never raises for a search that finds nothing: the result then has no routes,
    status ``NONE`` and a message saying why. Raises :class:`InputError` for an unknown
    ``metaheuristic`` or scales set in ``options`` that overflow the integers, and
    :class:`KeyboardInterrupt` on Ctrl-C.
    """
    _require_ortools(metaheuristic)
    opts = options if options is not None else OrToolsOptions()
    began = time.perf_counter()
    scaled = scale_instance(
        instance,
        lambda nodes, n_vehicles, scales: integer_data(instance, nodes, n_vehicles, scales),
        opts,
        "OrToolsOptions",
    )
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "ortools_status": None,
        "scaled_objective": None,
        **scaled.record(),
        "first_solution": opts.first_solution,
        "solution_limit": opts.solution_limit,
        "deterministic": opts.solution_limit is not None,
    }
    run = HeuristicRun(
        scaled, f"ortools-{metaheuristic}", "OR-Tools", began, opts.time_limit_s, details
    )
    done = run.early_exit()
    if done is not None:
        return done
    if len(scaled.model.nodes) == 2:
        # One customer, feasible alone: the answer. (A local search would find no move
        # and run to its time limit.)
        return run.finish(
            [(scaled.model.nodes[1],)], Termination.COMPLETED, message="one customer, served alone"
        )
    return _search(run, metaheuristic, opts)


def _search(
    run: HeuristicRun[IntegerData], metaheuristic: str, opts: OrToolsOptions
) -> RoutingSolution:
    """Search the OR-Tools model of the scaled instance and hand the routes to ``run``."""
    scaled, details = run.scaled, run.details
    n_vehicles, nodes = scaled.n_vehicles, scaled.model.nodes
    vehicle_cost, penalty, _ = scaled.weights()
    details.update(
        vehicle_cost_scaled=vehicle_cost, penalty_scaled=penalty, model_vehicles=n_vehicles
    )
    manager, routing = routing_model(
        scaled.model, [0] * n_vehicles, vehicle_cost, penalty if scaled.lexicographic else None
    )
    search = run_search(routing, search_parameters(metaheuristic, opts), opts)
    details.update(
        ortools_status=search.status_name, solutions=search.solutions, search_s=search.search_s
    )
    if search.assignment is None:
        return run.finish(
            [],
            search.termination,
            found=False,
            message=f"OR-Tools found no solution ({search.status_name})",
        )
    details["scaled_objective"] = int(search.assignment.ObjectiveValue())
    routes = [
        tuple(nodes[k] for k in route)
        for _, route in vehicle_routes(manager, routing, search.assignment)
    ]
    return run.finish(routes, search.termination)


def search_parameters(metaheuristic: str, opts: OrToolsOptions) -> Any:
    """OR-Tools' search parameters for this metaheuristic and these options."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = getattr(
        routing_enums_pb2.FirstSolutionStrategy, FIRST_SOLUTION_STRATEGIES[opts.first_solution]
    )
    params.local_search_metaheuristic = getattr(
        routing_enums_pb2.LocalSearchMetaheuristic, METAHEURISTICS[metaheuristic]
    )
    params.time_limit.FromMilliseconds(max(1, round(1000 * opts.time_limit_s)))
    if opts.solution_limit is not None:
        params.solution_limit = opts.solution_limit
    params.log_search = opts.log_search
    return params


@dataclass(frozen=True)
class SearchOutcome:
    """What one OR-Tools search returned: the assignment (None if none) and why it stopped."""

    assignment: Any
    status_name: str
    solutions: int
    search_s: float
    termination: Termination


def run_search(
    routing: Any, params: Any, opts: OrToolsOptions, initial: Any = None
) -> SearchOutcome:
    """Run the search (from the assignment ``initial`` if given), interruptible by Ctrl-C."""
    from ortools.constraint_solver import routing_enums_pb2

    solutions = [0]
    routing.AddAtSolutionCallback(lambda: solutions.__setitem__(0, solutions[0] + 1))
    search_began = time.perf_counter()
    with interruptible(routing):
        if initial is None:
            assignment = routing.SolveWithParameters(params)
        else:
            assignment = routing.SolveFromAssignmentWithParameters(initial, params)
    search_s = time.perf_counter() - search_began
    status_name = routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status())
    if assignment is None:
        termination = _termination_from(status_name)
    # The routing status does not say which limit stopped a metaheuristic: the solution
    # count and the clock do.
    elif opts.solution_limit is not None and solutions[0] >= opts.solution_limit:
        termination = Termination.SOLUTION_LIMIT
    elif search_s >= 0.98 * opts.time_limit_s:
        termination = Termination.TIME_LIMIT
    else:
        termination = Termination.COMPLETED
    return SearchOutcome(assignment, status_name, solutions[0], search_s, termination)


def vehicle_routes(manager: Any, routing: Any, assignment: Any) -> list[tuple[int, list[int]]]:
    """Each vehicle that leaves its start, with the model nodes it visits, in order."""
    out = []
    for v in range(routing.vehicles()):
        index = assignment.Value(routing.NextVar(routing.Start(v)))
        route = []
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index))
            index = assignment.Value(routing.NextVar(index))
        if route:
            out.append((v, route))
    return out


def routing_model(
    data: IntegerData,
    starts: list[int],
    vehicle_cost: int,
    penalty: int | None,
    allowed: dict[int, list[int]] | None = None,
    max_active: int | None = None,
    n_depots: int = 1,
) -> tuple[Any, Any]:
    """OR-Tools' index manager and routing model of ``data``.

    Model nodes ``0..n_depots-1`` are depots, the others customers. Vehicle v starts and
    ends at depot ``starts[v]``; ``penalty`` prices an unserved customer (None: every
    customer is mandatory); ``allowed[k]`` lists the only vehicles that may serve model
    customer k; ``max_active`` caps the vehicles used.
    """
    from ortools.constraint_solver import pywrapcp

    n_vehicles, m = len(starts), len(data.nodes)
    manager = pywrapcp.RoutingIndexManager(m, n_vehicles, starts, starts)
    routing = pywrapcp.RoutingModel(manager)
    cost_cb = routing.RegisterTransitMatrix(data.cost.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cost_cb)
    if vehicle_cost:
        routing.SetFixedCostOfAllVehicles(vehicle_cost)

    time_cb = routing.RegisterTransitMatrix(data.transit.tolist())
    # Slack is waiting; it can never usefully exceed the horizon.
    routing.AddDimension(time_cb, data.horizon, data.horizon, False, "time")
    time_dim = routing.GetDimensionOrDie("time")
    customers = range(n_depots, m)
    for k in customers:
        time_dim.CumulVar(manager.NodeToIndex(k)).SetRange(int(data.ready[k]), int(data.due[k]))
    for v in range(n_vehicles):
        time_dim.CumulVar(routing.Start(v)).SetValue(int(data.ready[starts[v]]))
        time_dim.CumulVar(routing.End(v)).SetMax(data.horizon)

    if data.resource is not None and data.capacity is not None:
        resource_cb = routing.RegisterTransitMatrix(data.resource.tolist())
        routing.AddDimension(resource_cb, 0, data.capacity, True, "resource")

    if penalty is not None:
        for k in customers:
            routing.AddDisjunction([manager.NodeToIndex(k)], penalty)
    # SetAllowedVehiclesForIndex takes an absl::Span that ortools 9.15's Python wrapper
    # cannot build; the vehicle variable's domain says the same (-1: not served).
    unserved = [-1] if penalty is not None else []
    for k, vehicles in (allowed or {}).items():
        routing.VehicleVar(manager.NodeToIndex(k)).SetValues([*unserved, *vehicles])
    if max_active is not None:
        routing.SetMaximumNumberOfActiveVehicles(max_active)
    # a depot without vehicles is no start: OR-Tools would take it for a node to visit
    for d in set(range(n_depots)) - set(starts):
        index = manager.NodeToIndex(d)
        routing.AddDisjunction([index], 0)
        routing.ActiveVar(index).SetValue(0)
    return manager, routing
