"""Integer scaling for the heuristic routers that work on 64-bit integers (OR-Tools, PyVRP).

Each back-end builds its own integer model (see ``ortools_router`` and ``pyvrp_router``);
this module holds what they share, so that a back-end is only "scaled instance ->
back-end model -> routes": the rounding helpers, the choice of scales, the customers
lost to rounding, the objective's weights, the early exits and the assembly of the
result (:class:`ScaledInstance`, :func:`scale_instance`, :class:`HeuristicRun`).

Rounding
--------
Every quantity is multiplied by a scale (the options' ``time_scale`` units per second,
``resource_scale`` units per resource unit, ``cost_scale`` units per cost unit) and
rounded *conservatively*: what a route consumes (transit or travel and service times,
ready times, arc resources or node demands, arc costs, the fixed vehicle cost) is
rounded up (:func:`up`), what it may spend (due times, the horizon, the capacity)
rounded down (:func:`down`). So every integer-feasible route is feasible on the float
instance: by induction along the route the integer service start (divided by the scale)
is never earlier than the float one, which is the earliest possible, and the integer
budgets are never larger than the float ones. A value within ``snap(scale)`` units of
an integer is first taken for it, so that 0.1 * 1000 counts as 100 and not 101; the
snap is at most 1e-6 units and at most 1e-3 of the checker's tolerance
(:data:`~milp_uav.problems.routing.FEASIBILITY_TOL`) in the instance's own units, so
the error it admits stays far below that tolerance at any scale. The routes are
re-checked on the float instance anyway; should they fail there, the result says so
(status ``NONE`` and the violations in the message, :func:`heuristic_solution`): it
is never hidden.

Only the depot and the customers that can be served are scaled: customers that
:func:`~milp_uav.problems.routing.unreachable_customers` rules out (none can be
served, even alone) are left out of the model and reported under
``details["unreachable"]``. A time beyond the time budget (the horizon, or the latest
any route over the modelled nodes can end, :func:`time_span`) counts as one unit more
than the budget, an arc resource beyond the capacity as one unit more than the
capacity: such arcs stay unusable and every integer stays small.

Scales
------
``time_scale`` and ``cost_scale`` default to 1000 units (:data:`DEFAULT_SCALE`);
``resource_scale`` to the largest power of ten that maps the capacity to at most 1e7
units (:func:`auto_resource_scale`: 10 units per J for the paper's 1.4e5 J battery,
1e4 units per unit of demand for Solomon's capacity of 200). A scale left to the router
(``None`` in its options) is lowered by powers of ten until the integer model fits the
back-end's limits (:func:`fit_scales`); a scale the user set is kept, and a model that
does not fit it is an :class:`~milp_uav.errors.InputError` naming the option. A
lowered scale is coarser: more customers may be lost to rounding, the cost level is
approximate to one unit per arc; the result's message says so.

Lost to rounding
----------------
Rounding loses at most one unit per rounded term of an arc. A customer that is
feasible alone on the exact instance but that rounding alone makes unreachable on its
own (a time window narrower than the time resolution, say) is left out of the model
and reported under ``details["lost_to_rounding"]``, with the remedy (a finer scale)
in the message.

Objective weights
-----------------
``'cost'`` (Solomon): every customer is mandatory, the fixed cost of a vehicle is the
scaled ``instance.fixed_vehicle_cost``, and the back-end minimises the total cost.

``'lexicographic'`` (P4: most customers served, then fewest vehicles, then least cost)
is one integer objective ``P * unserved + Fv * vehicles + arc cost``
(:func:`objective_weights`). Let ``C`` bound any route set's total arc cost: each
served customer is the tail of one arc and the depot of at most ``V`` arcs (one per
vehicle), so ``C = V * max_j c[0, j] + sum_i max_j c[i, j]`` over the scaled costs of
the modelled nodes. With ``Fv = C + 1 + f`` (``f`` the scaled fixed vehicle cost) two
route sets that serve as many customers and differ by at least one vehicle differ by
at least ``Fv`` in the vehicle term, more than any difference ``C`` in arc cost, so
the one with fewer vehicles is cheaper. With ``P = V * Fv + C + 1`` serving one more
customer saves ``P``, more than any change of the other two terms together (at most
``V * Fv + C``). So the integer objective orders route sets exactly as P4 does, the
last level up to the rounding of the costs (at most one unit, ``1 / cost_scale``, per
arc). ``instance.penalty`` is not used: this order fixes the penalty. The largest
possible objective (``worst``) must fit the back-end's integers with a margin; an
automatic ``cost_scale`` is lowered until it does.

Early exits
-----------
Without a search (:func:`early_exit`): a ``'cost'`` instance with a customer that is
unreachable or lost to rounding has no solution; no customer left to route gives the
empty route set; a fleet limit of 0 vehicles the empty route set (feasible only for
the lexicographic objective).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Generic, NamedTuple, Protocol, Self, TypeVar

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import (
    FEASIBILITY_TOL,
    RouteSetValue,
    RoutingInstance,
    evaluate_routes,
    unreachable_customers,
)
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution

# Largest scaled budget (a double holds every integer up to 2**53).
MAX_UNITS = 2**53
# Largest snap, in scaled units.
SNAP = 1e-6
# The capacity's target size in resource units when the resource scale is automatic.
RESOURCE_UNITS = 1e7
# Default time and cost scales, in units per second and per cost unit.
DEFAULT_SCALE = 1000.0
# The scale options every integer back-end takes, in this order.
SCALE_OPTIONS = ("time_scale", "resource_scale", "cost_scale")
LOST_TO_ROUNDING = "feasible alone on the exact instance, not after integer rounding"

Data = TypeVar("Data")


class ScaleOverflow(Exception):
    """Raised while building integer data: ``option``'s scale is ``excess`` times too large."""

    def __init__(self, option: str, excess: float, what: str) -> None:
        super().__init__(what)
        self.option = option
        self.excess = excess
        self.what = what


def snap(scale: float) -> float:
    """How close (in units) to an integer a scaled value is taken for that integer."""
    return min(SNAP, 1e-3 * FEASIBILITY_TOL * scale)


def up(
    values: NDArray[np.float64] | float, scale: float, cap: float | None = None
) -> NDArray[np.int64]:
    """Consumption in integer units, rounded up; values beyond ``cap`` units become ``cap``.

    A consumption capped at one unit more than the budget stays infeasible, so the cap
    keeps the model exact while bounding every integer.
    """
    scaled = np.asarray(values, dtype=float) * scale
    if cap is not None:
        scaled = np.minimum(scaled, cap)
    return np.ceil(scaled - snap(scale)).astype(np.int64)


def down(value: float, scale: float) -> int:
    """A budget in integer units, rounded down; an infinite or huge budget is capped."""
    scaled = value * scale
    if not scaled < MAX_UNITS:  # also catches inf and nan
        return MAX_UNITS
    return math.floor(scaled + snap(scale))


def auto_resource_scale(capacity: float) -> float:
    """The largest power of ten that maps ``capacity`` to at most 1e7 units (1 if degenerate)."""
    if not math.isfinite(capacity) or capacity <= 0:
        return 1.0
    ratio = RESOURCE_UNITS / capacity
    if not math.isfinite(ratio):  # a subnormal capacity
        return 1e300
    return float(10.0 ** min(math.floor(math.log10(ratio)), 300))


def time_span(ready: NDArray[np.float64], transit: NDArray[np.float64]) -> float:
    """The latest time any route over these nodes can end, whatever the horizon.

    A route's service starts are at most the latest ready time plus every arc's
    transit (service plus travel) on the way, and each node is the tail of at most one
    arc of a route, so it ends by ``max(ready)`` plus the sum of each node's largest
    outgoing transit. ``transit`` is zero on its diagonal.
    """
    span = float(np.max(ready, initial=0.0)) + resource_span(transit)
    return span if math.isfinite(span) else math.inf


def resource_span(resource: NDArray[np.float64]) -> float:
    """The most resource any route over these nodes can use, whatever the capacity.

    Each node is the tail of at most one arc of a route: the sum of each node's
    largest outgoing arc resource. ``resource`` is zero on its diagonal.
    """
    span = float(np.sum(np.max(resource, axis=1))) if resource.size else 0.0
    return span if math.isfinite(span) else math.inf


def effective_capacity(capacity: float, resource: NDArray[np.float64]) -> float:
    """The capacity the automatic resource scale is fitted to.

    A capacity more than a thousand times what any route over these nodes can use
    (:func:`resource_span`) is fitted as if it were that: it never binds, and the arc
    resources keep a useful resolution (PyVRP's cost is the resource).
    """
    used = resource_span(resource)
    return min(capacity, 1000.0 * used) if used > 0 else capacity


def budget_units(budget: float, span: float, scale: float, n_arcs: int) -> int:
    """A budget in integer units, lowered to what any integer route over the nodes needs.

    Rounding up adds less than one unit per arc, so an integer route uses at most
    ``span * scale + n_arcs`` units: a budget beyond that never binds.
    """
    units = down(budget, scale)
    if math.isfinite(span * scale):
        units = min(units, math.ceil(span * scale) + n_arcs + 1)
    return units


def fit_scales(
    build: Callable[[dict[str, float]], Data],
    scales: dict[str, float],
    chosen: set[str],
    owner: str,
) -> tuple[Data, dict[str, float], list[str]]:
    """``build(scales)``, lowering each automatic scale until the integer data fits.

    ``build`` raises :class:`ScaleOverflow` naming the scale at fault; a scale in
    ``chosen`` (set by the user) is never changed: :class:`InputError` names
    ``owner.option`` instead. Returns the data, the scales used and a note per scale
    lowered.
    """
    scales = dict(scales)
    start = dict(scales)
    for _ in range(64):
        try:
            data = build(scales)
        except ScaleOverflow as err:
            if err.option in chosen:
                raise InputError(
                    f"{owner}.{err.option}: {err.what}; choose a smaller scale"
                ) from None
            excess = min(err.excess, 1e300)  # inf when a scaled value overflowed a double
            steps = max(1, math.ceil(math.log10(max(excess, 1.0))))
            scales[err.option] /= 10.0**steps
            continue
        notes = [
            f"{name} lowered from {start[name]:g} to {scales[name]:g} units so that the "
            "integer model fits in 64 bits (coarser rounding)"
            for name in scales
            if scales[name] != start[name]
        ]
        return data, scales, notes
    raise RuntimeError(f"{owner}: no integer scales fit the instance")  # pragma: no cover


# -- options ---------------------------------------------------------------------------


class ScaleOptions(Protocol):
    """What the layer reads of a back-end's options (``OrToolsOptions``, ``PyvrpOptions``)."""

    @property
    def time_scale(self) -> float | None: ...
    @property
    def resource_scale(self) -> float | None: ...
    @property
    def cost_scale(self) -> float | None: ...


def positive_finite(owner: str, name: str, value: Any) -> float:
    """``value`` as a float, or InputError naming ``owner.name`` unless positive and finite."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{owner}.{name}: expected a number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{owner}.{name}: must be positive and finite, got {value!r}")
    return float(value)


def check_scale_options(owner: str, options: ScaleOptions) -> None:
    """InputError naming the field for a scale set to anything but a positive finite number."""
    for name in SCALE_OPTIONS:
        if getattr(options, name) is not None:
            positive_finite(owner, name, getattr(options, name))


def starting_scales(options: ScaleOptions, capacity: float) -> tuple[dict[str, float], set[str]]:
    """The starting scales for an instance of this capacity, and those set by the user."""
    chosen = {name for name in SCALE_OPTIONS if getattr(options, name) is not None}
    return {
        "time_scale": options.time_scale or DEFAULT_SCALE,
        "resource_scale": options.resource_scale or auto_resource_scale(capacity),
        "cost_scale": options.cost_scale or DEFAULT_SCALE,
    }, chosen


# -- the scaled instance ---------------------------------------------------------------


class IntegerModel(Protocol):
    """What the layer needs of a back-end's integer model over some instance nodes.

    Model node k is instance node ``nodes[k]``, 0 the depot; ``arc_costs`` is the
    scaled matrix the objective sums, ``fixed`` the scaled fixed vehicle cost.
    """

    @property
    def nodes(self) -> list[int]: ...
    @property
    def fixed(self) -> int: ...
    @property
    def arc_costs(self) -> NDArray[np.int64]: ...
    def lost_alone(self, k: int) -> bool: ...
    def restricted(self, keep: list[int]) -> Self: ...


Model = TypeVar("Model", bound=IntegerModel)


class ObjectiveWeights(NamedTuple):
    """The integer objective's weights (see the module docstring), as exact Python integers.

    ``penalty`` is the price of a customer left unserved (PyVRP's prize of a client), 0
    for the ``'cost'`` objective; ``worst`` bounds the objective of any route set.
    """

    vehicle_cost: int
    penalty: int
    worst: int


def objective_weights(
    arc_costs: NDArray[np.int64], n_vehicles: int, fixed: int, lexicographic: bool
) -> ObjectiveWeights:
    """The weights for ``n_vehicles`` over these scaled arc costs (model node 0 the depot)."""
    rows = [int(v) for v in arc_costs.max(axis=1)] if arc_costs.size else [0]
    arc_bound = n_vehicles * rows[0] + sum(rows[1:])
    if not lexicographic:
        return ObjectiveWeights(fixed, 0, n_vehicles * fixed + arc_bound)
    vehicle_cost = arc_bound + 1 + fixed
    penalty = n_vehicles * vehicle_cost + arc_bound + 1
    worst = (len(rows) - 1) * penalty + n_vehicles * vehicle_cost + arc_bound
    return ObjectiveWeights(vehicle_cost, penalty, worst)


def modelled_time_span(instance: RoutingInstance, nodes: list[int]) -> float:
    """:func:`time_span` of the routes over ``nodes`` (transit: service at the tail + travel)."""
    off = ~np.eye(len(nodes), dtype=bool)
    transit = instance.service[nodes][:, None] + instance.travel_time[np.ix_(nodes, nodes)]
    return time_span(instance.ready[nodes], transit * off)


def scaled_windows(
    instance: RoutingInstance, nodes: list[int], span_s: float, scale: float, n_arcs: int
) -> tuple[int, NDArray[np.int64], NDArray[np.int64]]:
    """The integer horizon, ready and due times of ``nodes``; times beyond the budget capped.

    ``span_s`` is :func:`modelled_time_span`; ``n_arcs`` the number of rounded-up terms
    a route can add (:func:`budget_units`).
    """
    horizon = budget_units(instance.horizon, span_s, scale, n_arcs)
    ready = up(instance.ready[nodes], scale, cap=horizon + 1)
    due = np.array([min(down(float(d), scale), horizon) for d in instance.due[nodes]], np.int64)
    return horizon, ready, due


@dataclass(frozen=True)
class ScaledInstance(Generic[Model]):
    """An instance as a back-end's integer model, with what scaling left out.

    ``model`` covers the depot and the customers kept: neither ``unreachable`` (with the
    reason) nor ``lost`` to rounding. ``scales`` are those used, ``notes`` say which
    were lowered; ``fleet`` is the vehicle limit (one per node when unlimited).
    """

    instance: RoutingInstance
    model: Model
    scales: dict[str, float]
    notes: list[str]
    unreachable: dict[int, str]
    lost: dict[int, str]
    fleet: int

    @property
    def lexicographic(self) -> bool:
        return self.instance.objective == "lexicographic"

    @property
    def n_vehicles(self) -> int:
        """The vehicles to model: more than the customers kept would only be left idle."""
        return min(self.fleet, len(self.model.nodes) - 1)

    def weights(self) -> ObjectiveWeights:
        """The objective's weights over the model (see the module docstring)."""
        model = self.model
        return objective_weights(model.arc_costs, self.n_vehicles, model.fixed, self.lexicographic)

    def record(self, cost_field: str = "cost_scale") -> dict[str, Any]:
        """The entries of ``details`` every integer back-end reports.

        ``cost_field`` is the scale the back-end's costs are on (PyVRP's distance
        mapping prices the resource).
        """
        return {
            "unreachable": self.unreachable,
            "lost_to_rounding": self.lost,
            "scales": {
                "time": self.scales["time_scale"],
                "resource": self.scales["resource_scale"],
                "cost": self.scales[cost_field],
            },
        }


def scale_instance(
    instance: RoutingInstance,
    build: Callable[[list[int], int, dict[str, float]], Model],
    options: ScaleOptions,
    owner: str,
) -> ScaledInstance[Model]:
    """The instance scaled for a back-end: ``build(nodes, n_vehicles, scales)`` its model.

    ``build`` models the depot and the reachable customers ``nodes`` for at most
    ``n_vehicles`` at ``scales``, raising :class:`ScaleOverflow` when they do not fit;
    the scales start from ``options`` (:func:`starting_scales`), named ``owner`` in
    errors. Customers lost to rounding are then left out of the model.
    """
    unreachable = unreachable_customers(instance)
    nodes = [0, *(j for j in instance.customers if j not in unreachable)]
    fleet = instance.n_nodes if instance.max_vehicles is None else instance.max_vehicles
    off = ~np.eye(len(nodes), dtype=bool)
    resource = instance.resource[np.ix_(nodes, nodes)] * off
    start, chosen = starting_scales(options, effective_capacity(instance.capacity, resource))
    model, scales, notes = fit_scales(
        lambda s: build(nodes, min(fleet, len(nodes) - 1), s), start, chosen, owner
    )
    lost = {
        model.nodes[k]: LOST_TO_ROUNDING for k in range(1, len(model.nodes)) if model.lost_alone(k)
    }
    keep = [k for k in range(len(model.nodes)) if k == 0 or model.nodes[k] not in lost]
    return ScaledInstance(instance, model.restricted(keep), scales, notes, unreachable, lost, fleet)


# -- the result ------------------------------------------------------------------------


@dataclass(frozen=True)
class HeuristicRun(Generic[Model]):
    """One run of an integer back-end on a scaled instance: what its result is made of.

    ``details`` is the back-end's record, updated as the run goes; ``solver_name``
    names the back-end in messages.
    """

    scaled: ScaledInstance[Model]
    method: str
    solver_name: str
    started: float
    time_limit_s: float
    details: dict[str, Any]

    def early_exit(self) -> RoutingSolution | None:
        """The result when no search is needed (see the module docstring), else None."""
        scaled = self.scaled
        reason = early_exit_reason(
            scaled.lexicographic,
            scaled.unreachable,
            scaled.lost,
            no_customer=len(scaled.model.nodes) == 1,
            no_vehicle=scaled.n_vehicles < 1,
        )
        if reason is None:
            return None
        message, found = reason
        return self.finish([], Termination.COMPLETED, message=message, found=found)

    def finish(
        self,
        routes: list[tuple[int, ...]],
        termination: Termination,
        message: str = "",
        found: bool = True,
        notes: Iterable[str] = (),
    ) -> RoutingSolution:
        """The result, the routes (instance nodes) re-checked on the exact (float) instance
        (:func:`heuristic_info`)."""
        instance = self.scaled.instance
        value = evaluate_routes(instance, routes)
        self.details.update(served=value.served, vehicles=value.vehicles)
        info = heuristic_info(
            value,
            termination,
            method=self.method,
            solver_name=self.solver_name,
            started=self.started,
            time_limit_s=self.time_limit_s,
            details=self.details,
            message=message,
            found=found,
            lost=self.scaled.lost,
            notes=[*self.scaled.notes, *notes],
        )
        return RoutingSolution.of(instance, routes, info)


def early_exit_reason(
    lexicographic: bool,
    unreachable: dict[int, str],
    lost: dict[int, str],
    *,
    no_customer: bool,
    no_vehicle: bool,
) -> tuple[str, bool] | None:
    """(message, found) of a heuristic's result when no search is needed, else None: a
    ``'cost'`` instance with a customer none can serve, no customer to route, or no
    vehicle (one depot or several)."""
    if not lexicographic and (unreachable or lost):
        bad = sorted({*unreachable, *lost})
        return f"every customer must be served, and {bad[:10]} cannot be", False
    if no_customer:
        return "no customer to route", True
    if no_vehicle:
        return "the fleet limit is 0 vehicles", lexicographic
    return None


def heuristic_info(
    value: RouteSetValue,
    termination: Termination,
    *,
    method: str,
    solver_name: str,
    started: float,
    time_limit_s: float,
    details: dict[str, Any],
    message: str,
    found: bool,
    lost: dict[int, str],
    notes: Iterable[str],
) -> SolveInfo:
    """The record of a heuristic's routes evaluated on the exact (float) instance as
    ``value`` (one depot or several).

    Routes that break the exact instance are never hidden: the status is NONE and the
    message lists the violations. Customers lost to rounding are named with the remedy;
    ``notes`` come last in the message.
    """
    status = SolutionStatus.FEASIBLE if found and value.feasible else SolutionStatus.NONE
    parts = [message] if message else []
    if found and not value.feasible:
        parts.append(
            f"{solver_name}'s routes violate the exact instance: " + "; ".join(value.violations[:5])
        )
    if lost:
        parts.append(
            f"customers {sorted(lost)} lost to integer rounding; raise time_scale or resource_scale"
        )
    parts += list(notes)
    return SolveInfo(
        method=method,
        termination=termination,
        status=status,
        objective=float(value.cost) if status is SolutionStatus.FEASIBLE else None,
        runtime_s=time.perf_counter() - started,
        time_limit_s=time_limit_s,
        message="; ".join(parts),
        details=details,
    )
