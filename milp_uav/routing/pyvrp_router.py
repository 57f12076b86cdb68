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
unit) and rounded *conservatively*, with the OR-Tools router's helpers
(:mod:`milp_uav.routing.ortools_router`): what a route consumes (durations, service,
ready times, distances, demands, the fixed vehicle cost) is rounded up, what it may
spend (due times, the horizon, the capacity) rounded down, each after snapping a value
within 1e-6 units of an integer to it. So every integer-feasible route is feasible on
the float instance; the routes are re-checked there anyway, and should they fail, the
result says so (status ``NONE`` and the violations in the message). Service and travel
are rounded separately here (OR-Tools rounds their sum): at most two time units per
arc instead of one. ``resource_scale`` defaults, as for OR-Tools, to the largest power
of ten that maps the capacity to at most 1e7 units. Every scaled edge value must stay
below PyVRP's ``MAX_VALUE`` (2**44), or :class:`InputError` names the scale. A customer
that rounding alone makes unreachable on its own is left out and reported under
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
objective must stay below 2**52, or :class:`InputError` names the scale at fault.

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
penalty term must fit in int64 with a margin, or :class:`InputError` names the scale.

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
``details["deterministic"]`` says whether the iteration limit stopped the run. No
search proves optimality: the status is ``FEASIBLE`` or, without a feasible route set,
``NONE``; ``best_bound`` is ``None``.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance, unreachable_customers
from milp_uav.result import Termination
from milp_uav.routing.base import RoutingSolution, heuristic_solution
from milp_uav.routing.ortools_router import _down, _up, auto_resource_scale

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
    unit and per cost unit; ``resource_scale=None`` picks a power of ten that maps the
    capacity to at most 1e7 units.
    """

    time_limit_s: float = 10.0
    max_iterations: int | None = None
    seed: int = 0
    time_scale: float = 1000.0
    resource_scale: float | None = None
    cost_scale: float = 1000.0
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
        _number("time_scale", self.time_scale)
        if self.resource_scale is not None:
            _number("resource_scale", self.resource_scale)
        _number("cost_scale", self.cost_scale)


def _import_pyvrp() -> Any:
    try:
        import pyvrp
        import pyvrp.stop
    except ImportError:
        raise InputError(INSTALL_MESSAGE) from None
    return pyvrp


def _edge_units(values: NDArray[np.float64], scale: float, field: str) -> NDArray[np.int64]:
    """Edge or node consumption in integer units, rounded up, within PyVRP's ``MAX_VALUE``."""
    scaled = np.asarray(values, dtype=float) * scale
    if scaled.size and float(np.max(scaled)) >= MAX_EDGE_VALUE:
        raise InputError(
            f"PyvrpOptions.{field}: {float(np.max(scaled)):.3g} units exceed PyVRP's "
            f"limit of 2**44 per value; choose a smaller scale"
        )
    return _up(values, scale, field)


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


def solve_pyvrp(instance: RoutingInstance, options: PyvrpOptions | None = None) -> RoutingSolution:
    """Route ``instance`` with PyVRP's iterated local search; see the module docstring.

    Never raises for a search that finds nothing: the result then has no routes,
    status ``NONE`` and a message saying why. Raises :class:`InputError` when PyVRP is
    not installed, when PyVRP cannot express the instance, or for scales that overflow.
    """
    opts = options if options is not None else PyvrpOptions()
    pyvrp_module = _import_pyvrp()

    began = time.perf_counter()
    lexicographic = instance.objective == "lexicographic"
    ts = opts.time_scale
    rs = (
        opts.resource_scale
        if opts.resource_scale is not None
        else auto_resource_scale(instance.capacity)
    )
    unreachable = unreachable_customers(instance)
    reachable = [j for j in instance.customers if j not in unreachable]
    mapping = choose_mapping(instance, [0, *reachable])
    cs = rs if mapping == "distance" else opts.cost_scale
    cost_field = "resource_scale" if mapping == "distance" else "cost_scale"

    # Integer data over all nodes; consumption up, budgets down.
    n = instance.n_nodes
    duration = _edge_units(instance.travel_time, ts, "time_scale")
    duration[0, :] = _edge_units(instance.service[0] + instance.travel_time[0], ts, "time_scale")
    service = _edge_units(instance.service, ts, "time_scale")
    ready = _edge_units(instance.ready, ts, "time_scale")
    due = np.array([_down(float(d), ts) for d in instance.due], dtype=np.int64)
    horizon = _down(instance.horizon, ts)
    finite_capacity = math.isfinite(instance.capacity)
    if mapping == "distance":
        distance = _edge_units(instance.resource, rs, "resource_scale")
        demand = np.zeros(n, dtype=np.int64)
        budget = instance.capacity
    else:
        distance = _edge_units(instance.cost, cs, "cost_scale")
        # The demand of node j: the resource of the arcs into it, from the modelled nodes.
        full = np.zeros(n)
        modelled = [0, *reachable]
        among = instance.resource[np.ix_(modelled, modelled)]
        for k, j in enumerate(modelled):
            full[j] = _column_demand(among, k)
        demand = _edge_units(full, rs, "resource_scale")
        demand[0] = 0
        # The arc back to the depot uses full[0] once per route.
        budget = instance.capacity - full[0]
    # A negative budget makes every customer unreachable: no model is built then.
    capacity = _down(budget, rs) if finite_capacity else None
    fixed = int(_edge_units(np.array([instance.fixed_vehicle_cost]), cs, cost_field)[0])
    np.fill_diagonal(duration, 0)
    np.fill_diagonal(distance, 0)

    lost = {}
    for j in reachable:
        start = max(int(ready[0]) + int(duration[0, j]), int(ready[j]))
        round_trip = int(distance[0, j]) + int(distance[j, 0])
        if (
            start > due[j]
            or start + int(service[j]) + int(duration[j, 0]) > horizon
            or (
                capacity is not None
                and (
                    (mapping == "distance" and round_trip > capacity)
                    or (mapping == "load" and int(demand[j]) > capacity)
                )
            )
        ):
            lost[j] = "feasible alone on the exact instance, not after integer rounding"
    customers = [j for j in reachable if j not in lost]
    details: dict[str, Any] = {
        "served": 0,
        "vehicles": 0,
        "mapping": mapping,
        "scaled_objective": None,
        "iterations": 0,
        "unreachable": unreachable,
        "lost_to_rounding": lost,
        "scales": {"time": ts, "resource": rs, "cost": cs},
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
            extra_notes=["PyVRP warned: " + "; ".join(warned)] if warned else None,
        )

    if not lexicographic and (unreachable or lost):
        bad = sorted({*unreachable, *lost})
        return finish(
            [],
            Termination.COMPLETED,
            found=False,
            message=f"every customer must be served, and {bad[:10]} cannot be",
        )
    if not customers:
        return finish([], Termination.COMPLETED, message="no customer to route")
    # More vehicles than customers would only be left idle.
    fleet = len(customers) if instance.max_vehicles is None else instance.max_vehicles
    n_vehicles = min(fleet, len(customers))
    if n_vehicles < 1:
        return finish(
            [], Termination.COMPLETED, found=lexicographic, message="the fleet limit is 0 vehicles"
        )

    # The model: client k - 1 is instance node nodes[k]; node 0 is the depot.
    nodes = [0, *customers]
    sub = np.ix_(nodes, nodes)
    d_sub, t_sub = distance[sub], duration[sub]
    arc_bound = n_vehicles * int(d_sub[0].max()) + int(d_sub[1:].max(axis=1).sum())
    if lexicographic:
        vehicle_cost = arc_bound + 1 + fixed
        prize = n_vehicles * vehicle_cost + arc_bound + 1
        worst = (len(nodes) - 1) * prize + n_vehicles * vehicle_cost + arc_bound
    else:
        vehicle_cost, prize = fixed, 0
        worst = n_vehicles * fixed + arc_bound
    if worst >= MAX_OBJECTIVE:
        raise InputError(
            f"PyvrpOptions.{cost_field}: the objective may reach {worst:.3g} units, "
            f"more than 2**52; choose a smaller scale"
        )
    # PyVRP prices each unit of violation (time warp, excess distance, excess load) at
    # most ``PenaltyParams.max_penalty`` (1e5). Any time in a schedule is at most the
    # latest ready time plus every arc and service at once; time warp accrues at most
    # once per visit.
    max_penalty = float(pyvrp_module.PenaltyParams().max_penalty)
    latest = int(t_sub.max(axis=1).sum()) + int(service[nodes].sum()) + int(ready[nodes].max())
    violations = [
        ("time_scale", len(nodes) * latest),
        (cost_field, int(d_sub.max(axis=1).sum())),
        ("resource_scale", int(demand[nodes].sum())),
    ]
    for name, bound in violations:
        if worst + max_penalty * bound >= MAX_PENALISED:
            raise InputError(
                f"PyvrpOptions.{name}: PyVRP's penalty of a violation may reach "
                f"{max_penalty * bound:.3g}, beyond int64 with a margin; choose a smaller scale"
            )
    details.update(
        vehicle_cost_scaled=vehicle_cost,
        prize_scaled=prize,
        model_vehicles=n_vehicles,
        capacity_scaled=capacity,
    )

    model = _build_model(
        pyvrp_module,
        instance,
        nodes,
        d_sub,
        t_sub,
        service,
        ready,
        due,
        horizon,
        demand,
        capacity,
        mapping,
        n_vehicles,
        vehicle_cost,
        prize,
        lexicographic,
    )
    stop = pyvrp_module.stop
    criteria: list[Any] = [stop.MaxRuntime(opts.time_limit_s)]
    if opts.max_iterations is not None:
        criteria.insert(0, stop.MaxIterations(opts.max_iterations))
    data = model.data()
    # Lexicographic: start from the empty route set, feasible (every client optional),
    # so that the best solution PyVRP keeps is always feasible.
    initial = pyvrp_module.Solution(data, []) if lexicographic else None
    search_began = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = pyvrp_module.solve(
            data,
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
        route = tuple(nodes[a.idx + 1] for a in r if a.is_client())
        if route:
            routes.append(route)
    return finish(routes, termination)


def _build_model(
    pyvrp_module: Any,
    instance: RoutingInstance,
    nodes: list[int],
    d_sub: NDArray[np.int64],
    t_sub: NDArray[np.int64],
    service: NDArray[np.int64],
    ready: NDArray[np.int64],
    due: NDArray[np.int64],
    horizon: int,
    demand: NDArray[np.int64],
    capacity: int | None,
    mapping: str,
    n_vehicles: int,
    vehicle_cost: int,
    prize: int,
    lexicographic: bool,
) -> pyvrp.Model:
    """The PyVRP model of the modelled ``nodes`` (node 0 the depot), from the integer data."""
    model = pyvrp_module.Model()
    coords = instance.coordinates
    locations = []
    for j in nodes:
        x, y = (float(coords[j][0]), float(coords[j][1])) if coords is not None else (0.0, 0.0)
        locations.append(model.add_location(x, y, name=str(instance.labels[j])))
    model.add_depot(locations[0], name="depot")
    load = mapping == "load" and capacity is not None
    depart = int(ready[0])
    model.add_vehicle_type(
        num_available=n_vehicles,
        capacity=[capacity] if load else [],
        fixed_cost=vehicle_cost,
        tw_early=depart,
        tw_late=max(horizon, depart),
        start_late=depart,
        max_distance=(
            capacity if mapping == "distance" and capacity is not None else np.iinfo(np.int64).max
        ),
        unit_distance_cost=1,
        unit_duration_cost=0,
    )
    for k, j in enumerate(nodes[1:], start=1):
        model.add_client(
            locations[k],
            delivery=[int(demand[j])] if load else [],
            service_duration=int(service[j]),
            tw_early=int(ready[j]),
            tw_late=int(due[j]),
            prize=prize if lexicographic else 0,
            required=not lexicographic,
            name=str(instance.labels[j]),
        )
    m = len(nodes)
    for a in range(m):
        for b in range(m):
            if a != b:
                model.add_edge(
                    locations[a],
                    locations[b],
                    distance=int(d_sub[a, b]),
                    duration=int(t_sub[a, b]),
                )
    return model
