"""P4 by PyVRP's iterated local search (the ``pyvrp`` package, version 0.14).

:func:`solve_pyvrp` hands a :class:`~milp_uav.problems.routing.RoutingInstance` to
PyVRP (``pyvrp.Model``), runs its iterated local search with a seed, then re-evaluates
the routes it returns on the exact (float) instance with :meth:`RoutingSolution.of`.
PyVRP is optional: without it :func:`solve_pyvrp` raises
:class:`~milp_uav.errors.InputError` saying how to install it.

Mapping
-------
PyVRP's capacity is a *node* quantity (a client's delivery), while the UAV battery is
consumed per *arc* (the flight i -> j plus the hover at j). PyVRP's route *distance*
is an arc quantity with a per-vehicle bound (``max_distance``), so the instance is
mapped in one of two exact ways, chosen from the data:

- ``"distance"``, when ``cost`` equals ``resource`` off the diagonal
  (``np.allclose``; the UAV: both are the energy): edge distance i -> j is the scaled
  ``resource[i, j]``, the vehicle's ``max_distance`` the scaled capacity, and with
  ``unit_distance_cost = 1`` PyVRP minimises the energy. ``cost_scale`` is not used:
  the cost is the resource, on ``resource_scale``.
- ``"load"``, when each column of ``resource`` is constant off the diagonal, so that
  ``resource[i, j]`` is a demand of j whatever i (Solomon: the demand of j): client j
  delivers that demand, the vehicle's capacity is the scaled capacity, and edge
  distance i -> j is the scaled ``cost[i, j]``. A constant resource ``d0`` into the
  depot (0 for Solomon) is used once per route and taken off the capacity.

Any other instance (cost neither the resource nor priced on top of a node demand)
cannot be expressed in PyVRP: :class:`~milp_uav.errors.InputError` says so. The
columns are checked over the modelled nodes (the depot and the reachable customers).

Time: edge duration i -> j is the scaled ``travel_time[i, j]`` (plus ``service[0]``
on the edges out of the depot, as the vehicle serves the depot before it leaves);
client j has ``service_duration`` = scaled ``service[j]`` and the time window
[scaled ``ready[j]``, scaled ``due[j]``] on its service start; the vehicle type's shift
starts at the scaled ``ready[0]`` (``tw_early`` = ``start_late``: every vehicle leaves
then, as on the exact instance; waiting is free, so this loses nothing) and ends, back
at the depot, by the scaled horizon (``tw_late``).

Integer scaling and rounding
----------------------------
PyVRP works on 64-bit integers, so every quantity is scaled (``time_scale`` units per
second, ``resource_scale`` units per resource unit, ``cost_scale`` units per cost
unit) and rounded *conservatively*, with the helpers of :mod:`milp_uav.routing.scaling`
(shared with the OR-Tools router): what a route consumes (durations, service, ready
times, distances, demands, the fixed vehicle cost) is rounded up, what it may spend
(due times, the horizon, the capacity) rounded down, each after snapping a value
within 1e-6 units of an integer to it. So every integer-feasible route is feasible on
the float instance; the routes are re-checked there anyway, and should they fail, the
result says so (status ``NONE`` and the violations in the message). Service and travel
are rounded separately here (OR-Tools rounds their sum): at most two time units per
arc instead of one. Only the depot and the customers that can be served are scaled; a
duration beyond the time budget (the horizon, or the latest any route can end) counts
as one unit more than the budget, and so does, in the ``"distance"`` mapping, an arc
resource beyond the capacity: such arcs stay unusable and every integer small.

The scales default (``None``) to 1000 units per second and per cost unit, and, for the
resource, as for OR-Tools, to the largest power of ten that maps the capacity to at
most 1e7 units; left to their defaults they are lowered by powers of ten until every
scaled value stays below PyVRP's ``MAX_VALUE`` (2**44) and the objective and penalty
bounds below hold, and the message says which were lowered. A scale set in the
options is kept, and a model that does not fit it raises
:class:`~milp_uav.errors.InputError` naming it. A customer that rounding alone makes
unreachable on its own is left out and reported under
``details["lost_to_rounding"]``; customers that
:func:`~milp_uav.problems.routing.unreachable_customers` rules out are left out and
reported under ``details["unreachable"]``.

Objectives
----------
``'cost'`` (Solomon): every client is required, the vehicle's fixed cost is the
scaled ``instance.fixed_vehicle_cost``, the fleet is ``max_vehicles`` or unlimited
(one vehicle per customer).

``'lexicographic'`` (P4: most customers served, then fewest vehicles, then least
cost): clients are optional (``required=False``) with a prize ``P``, and each vehicle
used costs ``Fv``; PyVRP minimises arc cost + ``Fv`` * vehicles + uncollected prizes,
the weights of the OR-Tools router: with ``C = V * max_j c[0, j] + sum_i max_j c[i, j]``
bounding the scaled arc cost of any route set (``V`` vehicles), ``Fv = C + 1 + f`` and
``P = V * Fv + C + 1``, so that one more customer served outweighs any change in
vehicles and cost, and one vehicle fewer any change in cost. The largest possible
objective must stay below 2**52.

PyVRP's search parameters are its defaults (``SolveParams()``). Its penalties on
infeasible intermediate solutions are absolute: at most 1e5 (starting at 5e4) per
unit of time warp, excess distance or excess load, whatever the unit. At the default
scales (1 ms; 0.1 J for the paper's battery; 1e-4 of Solomon's demand) this suits the
search: on ten random 30-CH missions (1000 iterations each), penalties scaled up to
the prize served fewer customers (269 against 271 in all). With much finer scales
(``resource_scale=1e6``, a microjoule, say) a violation costs next to nothing against
the prize, the search lingers among infeasible solutions and returns poor route sets:
keep the default scales. In the lexicographic case the search starts from the empty
route set, which is feasible (every client is optional), so the best solution PyVRP
keeps is always feasible, at worst serving nobody. PyVRP's warnings (a penalty at its
bound, say) are passed on, in the message and in ``details["pyvrp_warnings"]``. Every
penalty term must fit in int64 with a margin.

Termination and determinism
---------------------------
The search stops at ``max_iterations`` iterations of the iterated local search
(``ITERATION_LIMIT``) or after ``time_limit_s`` seconds of it (``TIME_LIMIT``),
whichever comes first. For the ``'cost'`` objective PyVRP builds its initial solution
(a local search of a random one) before the clock starts, so the run may take a
little longer than ``time_limit_s``. PyVRP draws every random choice from one generator
seeded with ``seed``: a run bounded by ``max_iterations`` is deterministic (same
instance, options and PyVRP version give the same routes on any machine) as long as
the iteration limit is reached before the time cap. A run bounded only by
``time_limit_s`` (``max_iterations=None``, the default) depends on the machine's speed
and load: the search performs as many iterations as it has time for.
``details["deterministic"]`` says whether the iteration limit stopped the run. PyVRP's
search loop is Python, so Ctrl-C stops it between two iterations with
:class:`KeyboardInterrupt`. No
search proves optimality: the status is ``FEASIBLE`` or, without a feasible route set,
``NONE``; ``best_bound`` is ``None``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance, unreachable_customers
from milp_uav.result import Termination
from milp_uav.routing.base import RoutingSolution, heuristic_solution
from milp_uav.routing.scaling import (
    ScaleOverflow,
    auto_resource_scale,
    budget_units,
    down,
    effective_capacity,
    fit_scales,
    resource_span,
    time_span,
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
# PyVRP's largest penalty per unit of violation (``PenaltyParams().max_penalty``).
MAX_PENALTY = 1e5
# Default time and cost scales, in units per second and per cost unit.
DEFAULT_SCALE = 1000.0

INSTALL_MESSAGE = "the 'pyvrp' router needs PyVRP: pip install 'milp-uav[pyvrp]'"


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"PyvrpOptions.{name}: expected a number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"PyvrpOptions.{name}: must be positive and finite, got {value!r}")
    return float(value)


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
        _number("time_limit_s", self.time_limit_s)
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
        for name in ("time_scale", "resource_scale", "cost_scale"):
            if getattr(self, name) is not None:
                _number(name, getattr(self, name))

    def scales(self, capacity: float) -> tuple[dict[str, float], set[str]]:
        """The starting scales for an instance of this capacity, and those set by the user."""
        chosen = {
            name
            for name in ("time_scale", "resource_scale", "cost_scale")
            if getattr(self, name) is not None
        }
        return {
            "time_scale": self.time_scale or DEFAULT_SCALE,
            "resource_scale": self.resource_scale or auto_resource_scale(capacity),
            "cost_scale": self.cost_scale or DEFAULT_SCALE,
        }, chosen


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


def objective_weights(
    distance: NDArray[np.int64], n_vehicles: int, fixed: int, lexicographic: bool
) -> tuple[int, int, int]:
    """Vehicle cost, prize and a bound on the objective, as exact (Python) integers."""
    rows = [int(v) for v in distance.max(axis=1)] if distance.size else [0]
    arc_bound = n_vehicles * rows[0] + sum(rows[1:])
    if lexicographic:
        vehicle_cost = arc_bound + 1 + fixed
        prize = n_vehicles * vehicle_cost + arc_bound + 1
        worst = (len(rows) - 1) * prize + n_vehicles * vehicle_cost + arc_bound
    else:
        vehicle_cost, prize = fixed, 0
        worst = n_vehicles * fixed + arc_bound
    return vehicle_cost, prize, worst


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
    service_s = instance.service[nodes]
    span_s = time_span(
        instance.ready[nodes], (service_s[:, None] + instance.travel_time[sub]) * off
    )
    _fits("time_scale", min(instance.horizon, span_s) * ts, MAX_EDGE_VALUE, "the time budget")
    horizon = budget_units(instance.horizon, span_s, ts, 2 * m)
    duration = up(travel, ts, cap=horizon + 1)
    service = up(service_s, ts, cap=horizon + 1)
    ready = up(instance.ready[nodes], ts, cap=horizon + 1)
    due = np.array([min(down(float(d), ts), horizon) for d in instance.due[nodes]], np.int64)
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
    worst = objective_weights(data.distance, n_vehicles, data.fixed, lexicographic)[2]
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
    lexicographic = instance.objective == "lexicographic"
    unreachable = unreachable_customers(instance)
    reachable = [j for j in instance.customers if j not in unreachable]
    mapping = choose_mapping(instance, [0, *reachable])
    # More vehicles than customers would only be left idle.
    fleet = instance.n_nodes if instance.max_vehicles is None else instance.max_vehicles
    modelled = np.ix_([0, *reachable], [0, *reachable])
    off = ~np.eye(len(reachable) + 1, dtype=bool)
    start_scales, chosen = opts.scales(
        effective_capacity(instance.capacity, instance.resource[modelled] * off)
    )
    data, scales, scale_notes = fit_scales(
        lambda s: pyvrp_data(instance, [0, *reachable], mapping, min(fleet, len(reachable)), s),
        start_scales,
        chosen,
        "PyvrpOptions",
    )
    lost = {
        data.nodes[k]: "feasible alone on the exact instance, not after integer rounding"
        for k in range(1, len(data.nodes))
        if data.lost_alone(k)
    }
    cost_scale = scales["resource_scale" if mapping == "distance" else "cost_scale"]
    used = {"time": scales["time_scale"], "resource": scales["resource_scale"], "cost": cost_scale}
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "mapping": mapping,
        "scaled_objective": None,
        "iterations": 0,
        "unreachable": unreachable,
        "lost_to_rounding": lost,
        "scales": used,
        "seed": opts.seed,
        "max_iterations": opts.max_iterations,
        "deterministic": False,
        "pyvrp_warnings": [],
    }

    def finish(
        routes: list[tuple[int, ...]],
        termination: Termination,
        message: str = "",
        found: bool = True,
    ) -> RoutingSolution:
        warned = details["pyvrp_warnings"]
        notes = [*scale_notes, *(["PyVRP warned: " + "; ".join(warned)] if warned else [])]
        return heuristic_solution(
            instance,
            routes,
            method="pyvrp",
            solver_name="PyVRP",
            termination=termination,
            started=began,
            time_limit_s=opts.time_limit_s,
            details=details,
            lost_to_rounding=lost,
            message=message,
            found=found,
            extra_notes=notes,
        )

    if not lexicographic and (unreachable or lost):
        bad = sorted({*unreachable, *lost})
        return finish(
            [],
            Termination.COMPLETED,
            found=False,
            message=f"every customer must be served, and {bad[:10]} cannot be",
        )
    keep = [k for k in range(len(data.nodes)) if k == 0 or data.nodes[k] not in lost]
    if len(keep) == 1:
        return finish([], Termination.COMPLETED, message="no customer to route")
    n_vehicles = min(fleet, len(keep) - 1)
    if n_vehicles < 1:
        return finish(
            [], Termination.COMPLETED, found=lexicographic, message="the fleet limit is 0 vehicles"
        )
    return _search(pyvrp_module, instance, data.restricted(keep), n_vehicles, opts, details, finish)


def _search(
    pyvrp_module: Any,
    instance: RoutingInstance,
    data: PyvrpData,
    n_vehicles: int,
    opts: PyvrpOptions,
    details: dict[str, Any],
    finish: Callable[..., RoutingSolution],
) -> RoutingSolution:
    """Build the PyVRP model of ``data``, run it, hand the routes (instance nodes) to ``finish``."""
    lexicographic = instance.objective == "lexicographic"
    vehicle_cost, prize, _ = objective_weights(data.distance, n_vehicles, data.fixed, lexicographic)
    details.update(
        vehicle_cost_scaled=vehicle_cost,
        prize_scaled=prize,
        model_vehicles=n_vehicles,
        capacity_scaled=data.capacity,
    )
    model = _build_model(
        pyvrp_module, instance, data, n_vehicles, vehicle_cost, prize, lexicographic
    )
    stop = pyvrp_module.stop
    criteria: list[Any] = [stop.MaxRuntime(opts.time_limit_s)]
    if opts.max_iterations is not None:
        criteria.insert(0, stop.MaxIterations(opts.max_iterations))
    problem = model.data()
    # Lexicographic: start from the empty route set, feasible (every client optional),
    # so that the best solution PyVRP keeps is always feasible.
    initial = pyvrp_module.Solution(problem, []) if lexicographic else None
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
    details.update(
        iterations=iterations,
        search_s=search_s,
        pyvrp_runtime_s=float(result.runtime),
        deterministic=hit_iterations,
        pyvrp_warnings=sorted({str(w.message).split(".")[0].strip() for w in caught}),
    )
    termination = Termination.ITERATION_LIMIT if hit_iterations else Termination.TIME_LIMIT

    best = result.best
    if not best.is_feasible():
        return finish([], termination, found=False, message="PyVRP found no feasible solution")
    details["scaled_objective"] = int(result.cost())
    routes = []
    for r in best.routes():
        route = tuple(data.nodes[a.idx + 1] for a in r if a.is_client())
        if route:
            routes.append(route)
    return finish(routes, termination)


def _build_model(
    pyvrp_module: Any,
    instance: RoutingInstance,
    data: PyvrpData,
    n_vehicles: int,
    vehicle_cost: int,
    prize: int,
    lexicographic: bool,
) -> pyvrp.Model:
    """The PyVRP model of ``data`` (model node 0 the depot)."""
    model = pyvrp_module.Model()
    coords = instance.coordinates
    locations = []
    for j in data.nodes:
        x, y = (float(coords[j][0]), float(coords[j][1])) if coords is not None else (0.0, 0.0)
        locations.append(model.add_location(x, y, name=str(instance.labels[j])))
    model.add_depot(locations[0], name="depot")
    capacity = data.capacity
    load = data.mapping == "load" and capacity is not None
    depart = int(data.ready[0])
    model.add_vehicle_type(
        num_available=n_vehicles,
        capacity=[capacity] if load else [],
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
    )
    for k, j in enumerate(data.nodes[1:], start=1):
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
    return model
