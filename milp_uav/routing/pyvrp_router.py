"""P4 by PyVRP's iterated local search (the ``pyvrp`` package, version 0.14).

:func:`solve_pyvrp` hands a :class:`~milp_uav.problems.routing.RoutingInstance` to
PyVRP (``pyvrp.Model``), runs its iterated local search with a seed, then re-evaluates
the routes it returns on the exact (float) instance. PyVRP is optional: without it
:func:`solve_pyvrp` raises :class:`~milp_uav.errors.InputError` saying how to install
it.

Which instances
---------------
PyVRP's capacity is a *node* quantity, while the UAV battery is consumed per *arc*;
the instance is mapped in one of two exact ways (:func:`choose_mapping`, over the
depot and the reachable customers):

- ``"distance"``, when ``cost`` equals ``resource`` off the diagonal (the UAV: both are
  the energy): the resource is PyVRP's edge distance, the capacity its ``max_distance``,
  and PyVRP minimises the energy (on ``resource_scale``; ``cost_scale`` is not used);
- ``"load"``, when each column of ``resource`` is constant off the diagonal, a demand of
  the arc's head (Solomon): the capacity is a load, the cost the edge distance. A
  constant resource into the depot is used once per route and taken off the capacity.

Any other instance raises :class:`~milp_uav.errors.InputError`. Each vehicle leaves the
depot at its ready time (after its service) and must be back by the horizon.

Integer scaling
---------------
PyVRP works on integers: the instance is scaled and rounded conservatively by
:mod:`milp_uav.routing.scaling` (every integer-feasible route is feasible on the float
instance; customers lost to rounding are reported under
``details["lost_to_rounding"]``, unreachable ones under ``details["unreachable"]``;
the lexicographic objective is a prize per customer served and a fixed cost per
vehicle whose weights order the levels). Service and travel are rounded separately
(at most two time units lost per arc); every scaled value stays below PyVRP's
``MAX_VALUE`` (2**44), the objective below 2**52 and PyVRP's penalty terms within
int64. PyVRP's penalties on infeasible intermediate solutions are absolute (at most
1e5 per unit of violation), so much finer scales than the defaults
(``resource_scale=1e6``, say) make violations nearly free and the search poor: keep the
default scales. PyVRP's warnings are passed on, in the message and in
``details["pyvrp_warnings"]``.

Termination and determinism
---------------------------
The search stops at ``max_iterations`` (``ITERATION_LIMIT``) or after ``time_limit_s``
seconds (``TIME_LIMIT``), whichever comes first; for the ``'cost'`` objective PyVRP
builds its initial solution before the clock starts. The lexicographic search starts
from the empty route set, so its best solution is always feasible. A run bounded by
``max_iterations`` is deterministic for a given ``seed`` and PyVRP version
(``details["deterministic"]``); one bounded by time depends on the machine. Ctrl-C stops
the search between two iterations with :class:`KeyboardInterrupt`. No search proves
optimality: the status is ``FEASIBLE`` or, without a feasible route set, ``NONE``.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import Termination
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.scaling import (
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

if TYPE_CHECKING:
    import pyvrp

# PyVRP's largest distance or duration (``pyvrp.constants.MAX_VALUE``); beyond it PyVRP
# only warns, this router refuses.
MAX_EDGE_VALUE = 2**44
# Bound on the largest possible (scaled) objective: exact in a double, and far enough
# from int64 for PyVRP's penalty terms (at most 1e5 per unit of violation).
MAX_OBJECTIVE = 2**52
# Bound on a penalty term (penalty per unit x units of violation) PyVRP adds to the cost.
MAX_PENALISED = 2**61
# PyVRP's seed is a 32-bit unsigned integer.
MAX_SEED = 2**32
# PyVRP's largest penalty per unit of violation (``PenaltyParams().max_penalty``). At the
# default scales it suits the search: on ten random 30-CH missions (1000 iterations
# each) penalties scaled up to the prize served fewer customers (269 against 271).
MAX_PENALTY = 1e5

INSTALL_MESSAGE = "the 'pyvrp' router needs PyVRP: pip install 'milp-uav[pyvrp]'"


@dataclass(frozen=True)
class PyvrpOptions:
    """Search limits, seed and integer scales for :func:`solve_pyvrp`.

    ``time_limit_s`` is always set (a safety cap on the iterated local search);
    ``max_iterations`` bounds its iterations, a deterministic budget; ``seed`` seeds
    PyVRP's random number generator (0 <= seed < 2**32). ``time_scale``,
    ``resource_scale`` and ``cost_scale`` are integer units per second, per resource
    unit and per cost unit; ``None`` (the default) lets the router choose: 1000 units
    per second and per cost unit, and a power of ten that maps the capacity to at most
    1e7 units, each lowered if the integer model would not fit PyVRP's limits.
    """

    time_limit_s: float = 10.0
    max_iterations: int | None = None
    seed: int = 0
    time_scale: float | None = None
    resource_scale: float | None = None
    cost_scale: float | None = None
    log: bool = False  # PyVRP's progress display

    def __post_init__(self) -> None:
        positive_finite("PyvrpOptions", "time_limit_s", self.time_limit_s)
        if self.max_iterations is not None and (
            isinstance(self.max_iterations, bool)
            or not isinstance(self.max_iterations, int)
            or self.max_iterations < 1
        ):
            raise InputError(
                f"PyvrpOptions.max_iterations: expected a positive integer or None, "
                f"got {self.max_iterations!r}"
            )
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed < MAX_SEED
        ):
            raise InputError(
                f"PyvrpOptions.seed: expected an integer in [0, 2**32), got {self.seed!r}"
            )
        check_scale_options("PyvrpOptions", self)

    def scales(self, capacity: float) -> tuple[dict[str, float], set[str]]:
        """The starting scales for an instance of this capacity, and those set by the user."""
        return starting_scales(self, capacity)


def _import_pyvrp() -> Any:
    try:
        import pyvrp
        import pyvrp.stop
    except ImportError:
        raise InputError(INSTALL_MESSAGE) from None
    return pyvrp


def choose_mapping(instance: RoutingInstance, nodes: list[int] | None = None) -> str:
    """The exact PyVRP mapping of ``instance`` over ``nodes`` (all by default), or InputError.

    ``"distance"`` when the cost is the resource (off the diagonal), ``"load"`` when
    every column of the resource is constant off the diagonal (a node demand).
    """
    idx = list(range(instance.n_nodes)) if nodes is None else list(nodes)
    sub = np.ix_(idx, idx)
    off = ~np.eye(len(idx), dtype=bool)
    cost, resource = instance.cost[sub], instance.resource[sub]
    if np.allclose(cost[off], resource[off]):
        return "distance"
    if all(_column_constant(resource, k) for k in range(len(idx))):
        return "load"
    raise InputError(
        f"PyVRP cannot express the instance {instance.name!r}: its cost is not its "
        "resource, and its resource is not a node demand (resource[i, j] depends on i); "
        "use an OR-Tools or exact router"
    )


def _column_constant(resource: NDArray[np.float64], k: int) -> bool:
    col = np.delete(resource[:, k], k)
    return col.size == 0 or bool(np.allclose(col, col.max()))


def _column_demand(resource: NDArray[np.float64], k: int) -> float:
    """The (largest, so conservative) resource of the arcs into node k, 0 if none."""
    col = np.delete(resource[:, k], k)
    return float(col.max()) if col.size else 0.0


@dataclass(frozen=True)
class PyvrpData:
    """The scaled model over ``nodes`` (model node k is instance node ``nodes[k]``, 0 the depot).

    ``distance`` is PyVRP's edge distance (the resource or the cost, by ``mapping``),
    ``duration`` its edge duration (travel, plus the depot's service on edges out of
    it); ``demand`` a client's delivery (the ``"load"`` mapping); ``capacity`` the
    vehicle's distance or load budget, ``None`` when infinite; ``fixed`` the scaled
    fixed vehicle cost.
    """

    nodes: list[int]
    mapping: str
    distance: NDArray[np.int64]
    duration: NDArray[np.int64]
    service: NDArray[np.int64]
    ready: NDArray[np.int64]
    due: NDArray[np.int64]
    horizon: int
    demand: NDArray[np.int64]
    capacity: int | None
    fixed: int

    @property
    def arc_costs(self) -> NDArray[np.int64]:
        return self.distance

    def lost_alone(self, k: int) -> bool:
        """Model customer k cannot be served alone in the integer model."""
        start = max(int(self.ready[0]) + int(self.duration[0, k]), int(self.ready[k]))
        if start > self.due[k] or start + int(self.service[k] + self.duration[k, 0]) > self.horizon:
            return True
        if self.capacity is None:
            return False
        if self.mapping == "distance":
            return int(self.distance[0, k]) + int(self.distance[k, 0]) > self.capacity
        return int(self.demand[k]) > self.capacity

    def restricted(self, keep: list[int]) -> PyvrpData:
        """The data of the model nodes ``keep`` (0 first)."""
        sub = np.ix_(keep, keep)
        return PyvrpData(
            [self.nodes[k] for k in keep],
            self.mapping,
            self.distance[sub],
            self.duration[sub],
            self.service[keep],
            self.ready[keep],
            self.due[keep],
            self.horizon,
            self.demand[keep],
            self.capacity,
            self.fixed,
        )


def _fits(option: str, value: float, limit: float, what: str) -> None:
    if not value < limit:
        raise ScaleOverflow(
            option, value / limit, f"{what} ({value:.3g} units) exceeds {limit:.3g}"
        )


def pyvrp_data(
    instance: RoutingInstance,
    nodes: list[int],
    mapping: str,
    n_vehicles: int,
    scales: dict[str, float],
) -> PyvrpData:
    """The model over ``nodes`` at these scales; :class:`ScaleOverflow` if it does not fit."""
    ts, rs = scales["time_scale"], scales["resource_scale"]
    cost_field = "resource_scale" if mapping == "distance" else "cost_scale"
    cs = scales[cost_field]
    m = len(nodes)
    sub = np.ix_(nodes, nodes)
    off = ~np.eye(m, dtype=bool)

    travel = instance.travel_time[sub].copy()
    travel[0, :] += instance.service[0]  # the vehicle serves the depot before it leaves
    span_s = modelled_time_span(instance, nodes)
    _fits("time_scale", min(instance.horizon, span_s) * ts, MAX_EDGE_VALUE, "the time budget")
    # service and travel are rounded apart: two rounded terms per arc
    horizon, ready, due = scaled_windows(instance, nodes, span_s, ts, 2 * m)
    duration = up(travel, ts, cap=horizon + 1)
    service = up(instance.service[nodes], ts, cap=horizon + 1)
    usable = off & (duration <= horizon)

    if mapping == "distance":
        budget = instance.capacity
        span_r = resource_span(instance.resource[sub] * off)
        demand = np.zeros(m, dtype=np.int64)
        raw = instance.resource[sub]
    else:
        # The demand of node j: the resource of the arcs into it, from the modelled nodes;
        # the arc back to the depot uses the depot's once per route.
        among = instance.resource[sub]
        full = np.array([_column_demand(among, k) for k in range(m)])
        budget = instance.capacity - full[0]
        span_r = float(full[1:].sum())
        _fits("resource_scale", float(full[1:].max(initial=0.0)) * rs, MAX_EDGE_VALUE, "a demand")
        demand = up(full, rs)
        demand[0] = 0
        raw = instance.cost[sub]
    capacity = None
    if math.isfinite(instance.capacity):
        _fits("resource_scale", max(min(budget, span_r), 0.0) * rs, MAX_EDGE_VALUE, "the capacity")
        capacity = budget_units(budget, span_r, rs, m)
    if mapping == "distance" and capacity is not None:
        distance = up(raw, cs, cap=capacity + 1)
        usable &= distance <= capacity
    else:
        _fits(cost_field, float(np.max(raw[usable] * cs, initial=0.0)), MAX_EDGE_VALUE, "an arc")
        distance = up(np.where(usable, raw, 0.0), cs)
    # An unusable arc's distance never counts (unless it is the capacity's): capped.
    top = int(distance[usable].max(initial=0))
    if mapping == "load" or capacity is None:
        distance[~usable & off] = top
    _fits(cost_field, instance.fixed_vehicle_cost * cs, MAX_EDGE_VALUE, "the fixed vehicle cost")
    fixed = int(up(instance.fixed_vehicle_cost, cs))
    np.fill_diagonal(duration, 0)
    np.fill_diagonal(distance, 0)
    data = PyvrpData(
        nodes, mapping, distance, duration, service, ready, due, horizon, demand, capacity, fixed
    )
    _check_objective(data, n_vehicles, instance.objective == "lexicographic", cost_field)
    return data


def _check_objective(
    data: PyvrpData, n_vehicles: int, lexicographic: bool, cost_field: str
) -> None:
    """The objective and PyVRP's penalty terms stay in int64 with a margin, or ScaleOverflow.

    PyVRP prices each unit of violation (time warp, excess distance, excess load) at
    most ``MAX_PENALTY``. Any time in a schedule is at most the latest ready time plus
    every arc and service at once; time warp accrues at most once per visit.
    """
    worst = objective_weights(data.distance, n_vehicles, data.fixed, lexicographic).worst
    if worst >= MAX_OBJECTIVE:
        raise ScaleOverflow(
            cost_field,
            worst / MAX_OBJECTIVE,
            f"the objective may reach {worst:.3g} units, more than 2**52",
        )
    m = len(data.nodes)
    latest = int(data.duration.max(axis=1).sum()) + int(data.service.sum()) + int(data.ready.max())
    violations = [
        ("time_scale", m * latest),
        (cost_field, int(data.distance.max(axis=1).sum())),
        ("resource_scale", int(data.demand.sum())),
    ]
    for name, bound in violations:
        if worst + MAX_PENALTY * bound >= MAX_PENALISED:
            raise ScaleOverflow(
                name,
                (worst + MAX_PENALTY * bound) / MAX_PENALISED,
                f"PyVRP's penalty of a violation may reach {MAX_PENALTY * bound:.3g}, "
                "beyond int64 with a margin",
            )


def solve_pyvrp(instance: RoutingInstance, options: PyvrpOptions | None = None) -> RoutingSolution:
    """Route ``instance`` with PyVRP's iterated local search; see the module docstring.

    Never raises for a search that finds nothing: the result then has no routes,
    status ``NONE`` and a message saying why. Raises :class:`InputError` when PyVRP is
    not installed, when PyVRP cannot express the instance, or for scales set in
    ``options`` that overflow; :class:`KeyboardInterrupt` on Ctrl-C.
    """
    opts = options if options is not None else PyvrpOptions()
    pyvrp_module = _import_pyvrp()
    began = time.perf_counter()
    # the nodes are the same at every scale tried: their mapping is chosen once
    mapping_of = functools.cache(lambda nodes: choose_mapping(instance, list(nodes)))
    scaled = scale_instance(
        instance,
        lambda nodes, n_vehicles, scales: pyvrp_data(
            instance, nodes, mapping_of(tuple(nodes)), n_vehicles, scales
        ),
        opts,
        "PyvrpOptions",
    )
    mapping = scaled.model.mapping
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "mapping": mapping,
        "scaled_objective": None,
        "iterations": 0,
        **scaled.record("resource_scale" if mapping == "distance" else "cost_scale"),
        "seed": opts.seed,
        "max_iterations": opts.max_iterations,
        "deterministic": False,
        "pyvrp_warnings": [],
    }
    run = HeuristicRun(scaled, "pyvrp", "PyVRP", began, opts.time_limit_s, details)
    done = run.early_exit()
    if done is not None:
        return done
    return _search(pyvrp_module, run, opts)


def _search(pyvrp_module: Any, run: HeuristicRun[PyvrpData], opts: PyvrpOptions) -> RoutingSolution:
    """Build the PyVRP model of the scaled instance, run it, hand the routes to ``run``."""
    scaled, details = run.scaled, run.details
    data, n_vehicles, lexicographic = scaled.model, scaled.n_vehicles, scaled.lexicographic
    vehicle_cost, prize, _ = scaled.weights()
    details.update(
        vehicle_cost_scaled=vehicle_cost,
        prize_scaled=prize,
        model_vehicles=n_vehicles,
        capacity_scaled=data.capacity,
    )
    model = build_model(
        pyvrp_module, scaled.instance, data, [n_vehicles], vehicle_cost, prize, lexicographic
    )
    search = run_pyvrp(pyvrp_module, model.data(), opts, lexicographic, details)
    if search.routes is None:
        return run.finish(
            [],
            search.termination,
            found=False,
            message="PyVRP found no feasible solution",
            notes=search.notes,
        )
    routes = [tuple(data.nodes[k] for k in route) for _, route in search.routes]
    return run.finish(routes, search.termination, notes=search.notes)


@dataclass(frozen=True)
class PyvrpOutcome:
    """What one PyVRP run returned: each route as (depot, model customers), None
    without a feasible solution, why it stopped and the notes for the message."""

    routes: list[tuple[int, list[int]]] | None
    termination: Termination
    notes: list[str]


def run_pyvrp(
    pyvrp_module: Any,
    problem: Any,
    opts: PyvrpOptions,
    lexicographic: bool,
    details: dict[str, Any],
    initial: Any = None,
) -> PyvrpOutcome:
    """Run PyVRP on ``problem`` (from ``initial`` if given) and record the run in ``details``.

    Lexicographic: by default the search starts from the empty route set, feasible
    (every client optional), so that the best solution PyVRP keeps is always feasible.
    """
    stop = pyvrp_module.stop
    criteria: list[Any] = [stop.MaxRuntime(opts.time_limit_s)]
    if opts.max_iterations is not None:
        criteria.insert(0, stop.MaxIterations(opts.max_iterations))
    if initial is None and lexicographic:
        initial = pyvrp_module.Solution(problem, [])
    search_began = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = pyvrp_module.solve(
            problem,
            stop.MultipleCriteria(criteria),
            seed=opts.seed,
            collect_stats=False,
            display=bool(opts.log),
            initial_solution=initial,
        )
    search_s = time.perf_counter() - search_began
    iterations = int(result.num_iterations)
    hit_iterations = opts.max_iterations is not None and iterations >= opts.max_iterations
    warned = sorted({str(w.message).split(".")[0].strip() for w in caught})
    details.update(
        iterations=iterations,
        search_s=search_s,
        pyvrp_runtime_s=float(result.runtime),
        deterministic=hit_iterations,
        pyvrp_warnings=warned,
    )
    termination = Termination.ITERATION_LIMIT if hit_iterations else Termination.TIME_LIMIT
    notes = ["PyVRP warned: " + "; ".join(warned)] if warned else []

    best = result.best
    if not best.is_feasible():
        return PyvrpOutcome(None, termination, notes)
    details["scaled_objective"] = int(result.cost())
    # model node k >= the depots is client k - depots
    n_depots = problem.num_depots
    routes = []
    for r in best.routes():
        route = [n_depots + a.idx for a in r if a.is_client()]
        if route:
            routes.append((int(r.start_depot()), route))
    return PyvrpOutcome(routes, termination, notes)


def build_model(
    pyvrp_module: Any,
    instance: RoutingInstance | MultiDepotInstance,
    data: PyvrpData,
    fleet: list[int],
    vehicle_cost: int,
    prize: int,
    lexicographic: bool,
    barred: list[list[int]] | None = None,
) -> pyvrp.Model:
    """The PyVRP model of ``data``: model nodes ``0..len(fleet)-1`` are the depots, the
    others the clients; vehicle type d has ``fleet[d]`` vehicles, starting and ending at
    depot d; ``barred[d]`` (if given) lists the model clients depot d's vehicles may not
    serve (their own routing profile makes every edge into those clients arrive after
    the horizon). ``instance`` names the locations and places them."""
    model = pyvrp_module.Model()
    coords = instance.coordinates
    locations = []
    for j in data.nodes:
        x, y = (float(coords[j][0]), float(coords[j][1])) if coords is not None else (0.0, 0.0)
        locations.append(model.add_location(x, y, name=str(instance.labels[j])))
    n_depots = len(fleet)
    depots = [
        model.add_depot(locations[d], name="depot" if n_depots == 1 else f"depot {d}")
        for d in range(n_depots)
    ]
    profiles = [model.add_profile() for _ in range(n_depots)] if barred else None
    capacity = data.capacity
    load = data.mapping == "load" and capacity is not None
    for d, count in enumerate(fleet):
        if count < 1:
            continue
        depart = int(data.ready[d])
        model.add_vehicle_type(
            num_available=count,
            capacity=[capacity] if load else [],
            start_depot=depots[d],
            end_depot=depots[d],
            fixed_cost=vehicle_cost,
            tw_early=depart,
            tw_late=max(data.horizon, depart),
            start_late=depart,
            max_distance=(
                capacity
                if data.mapping == "distance" and capacity is not None
                else np.iinfo(np.int64).max
            ),
            unit_distance_cost=1,
            unit_duration_cost=0,
            profile=None if profiles is None else profiles[d],
            name="" if n_depots == 1 else f"depot {d}",
        )
    for k, j in enumerate(data.nodes[n_depots:], start=n_depots):
        model.add_client(
            locations[k],
            delivery=[int(data.demand[k])] if load else [],
            service_duration=int(data.service[k]),
            tw_early=int(data.ready[k]),
            tw_late=int(data.due[k]),
            prize=prize if lexicographic else 0,
            required=not lexicographic,
            name=str(instance.labels[j]),
        )
    m = len(data.nodes)
    for a in range(m):
        for b in range(m):
            if a != b:
                model.add_edge(
                    locations[a],
                    locations[b],
                    distance=int(data.distance[a, b]),
                    duration=int(data.duration[a, b]),
                )
    late = data.horizon + 1
    for d, ks in enumerate(barred or []):
        assert profiles is not None
        for k in ks:
            for a in range(m):
                if a != k:
                    model.add_edge(
                        locations[a],
                        locations[k],
                        distance=int(data.distance[a, k]),
                        duration=late,
                        profile=profiles[d],
                    )
    return model
