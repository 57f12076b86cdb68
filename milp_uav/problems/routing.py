"""The generic routing instance every P4 router solves (a CVRPTW with optional customers).

Routers know nothing about UAVs: the UAV mission is compiled into this type by
:mod:`milp_uav.problems.uav`, and a Solomon VRPTW file maps onto it too
(:mod:`milp_uav.problems.solomon`), so the Solomon optima test the routing code.

Conventions (node 0 is the depot, nodes 1..n the customers):

- a vehicle leaves the depot at time ``ready[0]`` (0), travels ``travel_time[i, j]``;
  service at j starts at max(arrival, ``ready[j]``) and must start by ``due[j]``; it
  lasts ``service[j]``; every vehicle is back at the depot by ``horizon``;
- arc i -> j consumes ``resource[i, j]`` of the vehicle's ``capacity`` (the UAV's
  battery energy: flight i -> j plus the hover at j; Solomon: the demand of j);
- arc i -> j costs ``cost[i, j]`` (the UAV's energy; Solomon: the distance); a vehicle
  that leaves the depot costs ``fixed_vehicle_cost`` on top;
- ``objective`` is 'lexicographic' (serve the most customers, then use the fewest
  vehicles, then least cost: the P4 order) or 'cost' (every customer must be served;
  least total cost, fleet unlimited unless ``max_vehicles``: the Solomon convention);
- ``penalty[j]`` is what leaving j unserved costs a router that prices it (OR-Tools);
  the lexicographic order itself needs no penalty.

The matrices need not satisfy the triangle inequality (Solomon's truncated distances
break it slightly; a generic instance may break it a lot): every bound derived here
uses shortest paths, never the direct arc, as the quickest or cheapest way between two
nodes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InstanceError
from milp_uav.physics.speed import SpeedModel

OBJECTIVES = ("lexicographic", "cost")
# Absolute slack when comparing times and resources, against floating-point noise.
FEASIBILITY_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class LegSpeeds:
    """Each leg's speed as a decision (formulations/speed.md): the instance then holds, in
    ``travel_time``, each arc at ``model.max_speed_mps`` (time feasibility is decided at
    the fastest speed) and, in ``cost`` and ``resource``, the least energy of each arc
    (flown at the free speed), a lower bound. A route's cost and resource are those sums
    plus the same extra energy of its least-energy speeds over the free speed; the
    speeds depend on the whole route's deadlines, so they are no sum over arcs.

    ``at_max_speed`` is each arc's extra energy at the maximum speed: the instance with it
    added is the fixed-speed instance any router can solve (a restriction: every route
    feasible there is feasible here, at no less energy).
    """

    model: SpeedModel
    distance: NDArray[np.float64]
    at_max_speed: NDArray[np.float64]

    def leg_lengths(self, route: tuple[int, ...]) -> NDArray[np.float64]:
        """The route's leg lengths, depot first, return last."""
        nodes = np.array((0, *route, 0))
        return self.distance[nodes[:-1], nodes[1:]]

    def extra_j(self, lengths: NDArray[np.float64], speeds: NDArray[np.float64]) -> float:
        """The legs' flight energy at these speeds less their energy at the free speed."""
        free = self.model.free_energy_per_metre_j
        return self.model.flight_energy_j(lengths, speeds) - free * float(lengths.sum())

    def speeds_of(
        self, instance: RoutingInstance, route: tuple[int, ...], lengths: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """The least-energy speed of each of the route's legs (``lengths``, depot first,
        return last); None if even the maximum speed misses a deadline or the horizon."""
        available = []
        collected = float(instance.service[0])
        for j in route:
            available.append(float(instance.due[j]) - instance.ready[0] - collected)
            collected += float(instance.service[j])
        available.append(instance.horizon - instance.ready[0] - collected)
        for slack in (0.0, FEASIBILITY_TOL):  # the windows are kept up to the tolerance
            try:
                return self.model.least_energy_speeds(lengths, np.array(available) + slack)
            except ValueError:
                continue
        return None


@dataclass(frozen=True, eq=False)
class RoutingInstance:
    """Data of one routing problem; see the module docstring for the conventions."""

    name: str
    travel_time: NDArray[np.float64]
    cost: NDArray[np.float64]
    resource: NDArray[np.float64]
    capacity: float
    ready: NDArray[np.float64]
    due: NDArray[np.float64]
    service: NDArray[np.float64]
    horizon: float
    objective: str = "lexicographic"
    max_vehicles: int | None = None
    fixed_vehicle_cost: float = 0.0
    penalty: NDArray[np.float64] | None = None
    coordinates: NDArray[np.float64] | None = None
    labels: tuple[int, ...] = ()  # external id of each node (CH id; -1 for the depot)
    details: dict[str, Any] = field(default_factory=dict)
    speeds: LegSpeeds | None = None  # None: every arc at the one speed of travel_time

    def __post_init__(self) -> None:
        _validate(self)

    def with_free_speeds(self) -> RoutingInstance:
        """A relaxation: every arc at its least energy, a plain sum (itself without ``speeds``).

        Every route feasible here at the maximum speed's times costs no more here than
        with its least-energy speeds, so bounds of this instance bound the speed model.
        """
        return self if self.speeds is None else dataclasses.replace(self, speeds=None)

    def at_fixed_speed(self) -> RoutingInstance:
        """The instance with every leg at the maximum speed (itself without ``speeds``)."""
        if self.speeds is None:
            return self
        extra = self.speeds.at_max_speed
        return dataclasses.replace(
            self, cost=self.cost + extra, resource=self.resource + extra, speeds=None
        )

    @property
    def n_nodes(self) -> int:
        return int(self.travel_time.shape[0])

    @property
    def customers(self) -> range:
        return range(1, self.n_nodes)

    @cached_property
    def shortest_times(self) -> NDArray[np.float64]:
        """[i, j]: least time from the service start at i to the arrival at j, any path.

        A path i -> k -> j takes s_i + t_ik + s_k + t_kj (the vehicle serves what it
        visits); waiting is ignored, so this is a lower bound on every route's timing.
        O(n^3): the bounds below need only the depot's row and column
        (:attr:`times_from_depot`, :attr:`times_to_depot`).
        """
        return shortest_paths(self._time_steps())

    @cached_property
    def shortest_resources(self) -> NDArray[np.float64]:
        """[i, j]: least resource of any path from i to j (a lower bound for every route)."""
        return shortest_paths(self._resource_steps())

    def _time_steps(self) -> NDArray[np.float64]:
        step = self.service[:, None] + self.travel_time
        np.fill_diagonal(step, 0.0)
        return step

    def _resource_steps(self) -> NDArray[np.float64]:
        resource = self.resource.copy()
        np.fill_diagonal(resource, 0.0)
        return resource

    @cached_property
    def times_from_depot(self) -> NDArray[np.float64]:
        """``shortest_times[0]``: the least time from the depot to each node, any path."""
        return shortest_from(self._time_steps(), 0)

    @cached_property
    def times_to_depot(self) -> NDArray[np.float64]:
        """``shortest_times[:, 0]``: the least time from each node back to the depot."""
        return shortest_from(self._time_steps().T, 0)

    @cached_property
    def resources_from_depot(self) -> NDArray[np.float64]:
        """``shortest_resources[0]``: the least resource from the depot to each node."""
        return shortest_from(self._resource_steps(), 0)

    @cached_property
    def resources_to_depot(self) -> NDArray[np.float64]:
        """``shortest_resources[:, 0]``: the least resource from each node back to the depot."""
        return shortest_from(self._resource_steps().T, 0)

    @property
    def latest_start(self) -> NDArray[np.float64]:
        """Latest service start at each customer that still lets the vehicle return in time.

        The way back is the shortest path to the depot (through other customers if that
        is quicker), so the bound is valid without the triangle inequality.
        """
        out = np.minimum(self.due, self.horizon - self.times_to_depot)
        out[0] = self.due[0]
        return out

    @property
    def earliest_start(self) -> NDArray[np.float64]:
        """Earliest service start at each node: its ready time or the shortest path there."""
        out = np.maximum(self.ready, self.ready[0] + self.times_from_depot)
        out[0] = self.ready[0]
        return out


def _validate(inst: RoutingInstance) -> None:
    """Check shapes and values, convert the arrays to float; errors name the field and entry."""
    try:
        n = len(inst.travel_time)  # rows; the shape of every array is checked below
    except TypeError:
        n = 0
    if n < 1:
        raise InstanceError("travel_time: expected a square matrix with a row per node")
    for name in ("travel_time", "cost", "resource"):
        a = _float_array(name, getattr(inst, name), (n, n))
        _at_least(name, a, 0.0)
        object.__setattr__(inst, name, a)
    for name in ("ready", "due", "service"):
        object.__setattr__(inst, name, _float_array(name, getattr(inst, name), (n,)))
    _at_least("service", inst.service, 0.0)
    # A window that closes before it opens is legal: that customer cannot be served (a
    # UAV instance has one for a CH whose collection outlasts its deadline).
    _finite_number("capacity", inst.capacity, positive=True)
    _finite_number("horizon", inst.horizon, positive=True)
    _finite_number("fixed_vehicle_cost", inst.fixed_vehicle_cost, positive=False)
    if inst.objective not in OBJECTIVES:
        raise InstanceError(
            f"objective {inst.objective!r} not understood; use one of {', '.join(OBJECTIVES)}"
        )
    v = inst.max_vehicles
    if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0):
        raise InstanceError(f"max_vehicles: expected a non-negative integer or None, got {v!r}")
    if inst.penalty is not None:
        penalty = _float_array("penalty", inst.penalty, (n,))
        _at_least("penalty", penalty, 0.0)
        object.__setattr__(inst, "penalty", penalty)
    if inst.coordinates is not None:
        object.__setattr__(
            inst, "coordinates", _float_array("coordinates", inst.coordinates, (n, 2))
        )
    if inst.speeds is not None:
        _validate_speeds(inst, n)
    if not inst.labels:
        object.__setattr__(inst, "labels", (-1, *range(1, n)))
    if len(inst.labels) != n:
        raise InstanceError(f"labels: needs one entry per node ({n}), has {len(inst.labels)}")


def _validate_speeds(inst: RoutingInstance, n: int) -> None:
    speeds = inst.speeds
    assert speeds is not None
    for name in ("distance", "at_max_speed"):
        a = _float_array(f"speeds.{name}", getattr(speeds, name), (n, n))
        _at_least(f"speeds.{name}", a, 0.0)
        object.__setattr__(speeds, name, a)
    if np.any(inst.ready != 0.0):
        # earliest times would make waiting or flying slower than the free speed useful:
        # the block rule of formulations/speed.md assumes every node is ready at 0
        raise InstanceError("speeds: per-leg speeds need every ready time to be 0")


def _float_array(name: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    wanted = (
        f"one number per node ({shape[0]})"
        if len(shape) == 1
        else f"a {' x '.join(str(k) for k in shape)} matrix of numbers"
    )
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InstanceError(f"{name}: expected {wanted}") from None
    if len(shape) == 1 and a.ndim == 2 and 1 in a.shape:
        a = a.ravel()  # a column or row vector is one entry per node
    if a.shape != shape:
        raise InstanceError(f"{name}: expected {wanted}, got shape {a.shape}")
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        where = ", ".join(str(int(i)) for i in bad[0])
        raise InstanceError(f"{name}[{where}]: must be finite, got {float(a[tuple(bad[0])])}")
    return a


def _at_least(name: str, a: NDArray[np.float64], low: float) -> None:
    bad = np.argwhere(a < low)
    if bad.size:
        where = ", ".join(str(int(i)) for i in bad[0])
        raise InstanceError(
            f"{name}[{where}]: must be non-negative, got {float(a[tuple(bad[0])]):g}"
        )


def _finite_number(name: str, value: Any, *, positive: bool) -> None:
    """A finite number, > 0 (``positive``) or >= 0."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise InstanceError(f"{name}: expected a finite number, got {value!r:.60}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the range of a float
        x = math.inf
    if not math.isfinite(x):
        raise InstanceError(f"{name}: must be finite, got {value!r:.60}")
    if positive and not x > 0:
        raise InstanceError(f"{name}: must be > 0, got {x:g}")
    if not positive and x < 0:
        raise InstanceError(f"{name}: must be non-negative, got {x:g}")


@dataclass(frozen=True)
class RouteEvaluation:
    """Times and resource use of one route, recomputed from the instance."""

    route: tuple[int, ...]
    starts: tuple[float, ...]  # service start at each customer
    return_time: float
    resource_used: float
    cost: float
    violations: tuple[str, ...]
    leg_speeds: tuple[float, ...] = ()  # per leg, with instance.speeds; () otherwise

    @property
    def feasible(self) -> bool:
        return not self.violations


def evaluate_route(
    instance: RoutingInstance, route: tuple[int, ...] | list[int]
) -> RouteEvaluation:
    """Follow one route through the instance: start times, return, resource, cost, violations."""
    route = tuple(int(j) for j in route)
    violations = []
    t = float(instance.ready[0])
    used = 0.0
    cost = instance.fixed_vehicle_cost if route else 0.0
    prev = 0
    starts = []
    for j in route:
        if not 1 <= j < instance.n_nodes:
            raise ValueError(f"route visits node {j}, which is not a customer")
        arrival = t + instance.service[prev] + instance.travel_time[prev, j]
        start = max(arrival, float(instance.ready[j]))
        if start > instance.due[j] + FEASIBILITY_TOL:
            violations.append(
                f"node {j}: service starts at {start:.6g} after its due time {instance.due[j]:.6g}"
            )
        used += instance.resource[prev, j]
        cost += instance.cost[prev, j]
        starts.append(start)
        t = start
        prev = j
    if route:
        back = t + instance.service[prev] + instance.travel_time[prev, 0]
        used += instance.resource[prev, 0]
        cost += instance.cost[prev, 0]
    else:
        back = t
    if back > instance.horizon + FEASIBILITY_TOL:
        violations.append(
            f"back at the depot at {back:.6g} after the horizon {instance.horizon:.6g}"
        )
    if instance.speeds is not None and route and not violations:
        return _at_least_energy(instance, route, used, cost)
    if used > instance.capacity + FEASIBILITY_TOL:
        violations.append(f"uses {used:.6g} of the capacity {instance.capacity:.6g}")
    return RouteEvaluation(route, tuple(starts), back, used, cost, tuple(violations))


def _at_least_energy(
    instance: RoutingInstance, route: tuple[int, ...], used: float, cost: float
) -> RouteEvaluation:
    """A route that keeps its windows at the maximum speed, flown at its least-energy speeds."""
    speeds = instance.speeds
    assert speeds is not None
    lengths = speeds.leg_lengths(route)
    v = speeds.speeds_of(instance, route, lengths)
    assert v is not None  # the windows hold at the maximum speed
    extra = speeds.extra_j(lengths, v)
    t = float(instance.ready[0])
    starts = []
    prev = 0
    for j, d, vl in zip(route, lengths[:-1], v[:-1], strict=True):
        t += float(instance.service[prev]) + (d / vl if d > 0 else 0.0)
        starts.append(t)
        prev = j
    back = t + float(instance.service[prev]) + lengths[-1] / v[-1]
    used += extra
    violations = []
    if used > instance.capacity + FEASIBILITY_TOL:
        violations.append(f"uses {used:.6g} of the capacity {instance.capacity:.6g}")
    return RouteEvaluation(
        route, tuple(starts), back, used, cost + extra, tuple(violations), tuple(map(float, v))
    )


@dataclass(frozen=True)
class RouteSetValue:
    """A route set's level on each lexicographic criterion, and its feasibility."""

    served: int
    vehicles: int
    cost: float
    feasible: bool
    violations: tuple[str, ...]


def evaluate_routes(
    instance: RoutingInstance, routes: list[tuple[int, ...]] | tuple[tuple[int, ...], ...]
) -> RouteSetValue:
    """Evaluate a route set: each customer at most once, every route feasible."""
    violations: list[str] = []
    seen: set[int] = set()
    served = 0
    cost = 0.0
    vehicles = 0
    for k, route in enumerate(routes):
        if not route:
            continue
        vehicles += 1
        ev = evaluate_route(instance, route)
        violations += [f"route {k}: {v}" for v in ev.violations]
        for j in route:
            if j in seen:
                violations.append(f"node {j} is visited twice")
            seen.add(j)
        served += len(route)
        cost += ev.cost
    if instance.max_vehicles is not None and vehicles > instance.max_vehicles:
        violations.append(f"{vehicles} vehicles, the fleet limit is {instance.max_vehicles}")
    if instance.objective == "cost":
        missing = set(instance.customers) - seen
        if missing:
            violations.append(f"customers not served: {sorted(missing)[:10]}")
    return RouteSetValue(served, vehicles, cost, not violations, tuple(violations))


def shortest_paths(weight: NDArray[np.float64]) -> NDArray[np.float64]:
    """All-pairs shortest paths (Floyd-Warshall) of a dense non-negative matrix."""
    d = np.array(weight, dtype=float)
    for k in range(len(d)):
        d = np.minimum(d, d[:, k : k + 1] + d[k : k + 1, :])
    return d


def shortest_from(weight: NDArray[np.float64], source: int) -> NDArray[np.float64]:
    """Least path weight from ``source`` to every node of a dense non-negative matrix
    (Dijkstra, O(n^2)): row ``source`` of :func:`shortest_paths`."""
    n = len(weight)
    dist = np.full(n, math.inf)
    dist[source] = 0.0
    open_ = np.ones(n, dtype=bool)
    for _ in range(n):
        u = int(np.argmin(np.where(open_, dist, math.inf)))
        if not open_[u] or not math.isfinite(dist[u]):
            break
        open_[u] = False
        # non-negative weights: a closed node's distance cannot improve
        dist = np.minimum(dist, dist[u] + weight[u])
    return dist


def unreachable_customers(instance: RoutingInstance) -> dict[int, str]:
    """Customers that no route can serve, provably, with the reason.

    The proof is a relaxation: the quickest path from the depot to j (ignoring the
    other customers' windows) starts service at j after its due time, or the quickest
    path there and back ends after the horizon, or the least resource there and back
    exceeds the capacity. Without the triangle inequality a customer that cannot be
    served on its own route may still be served after another one, so failing the
    single route j alone proves nothing; such customers are left to the routers.
    (With the triangle inequality, as for the UAV instances, the relaxation and the
    single route coincide.)
    """
    earliest = instance.earliest_start
    latest_return = earliest + instance.times_to_depot
    round_trip = instance.resources_from_depot + instance.resources_to_depot
    out = {}
    for j in instance.customers:
        reasons = []
        if earliest[j] > instance.due[j] + FEASIBILITY_TOL:
            reasons.append("deadline: cannot be reached in time")
        if latest_return[j] > instance.horizon + FEASIBILITY_TOL:
            reasons.append("mission time: cannot return by the horizon")
        if round_trip[j] > instance.capacity + FEASIBILITY_TOL:
            reasons.append("battery: the round trip needs more than the capacity")
        if reasons:
            out[j] = "; ".join(reasons)
    return out


def served_alone(instance: RoutingInstance) -> set[int]:
    """Customers whose own route (depot -> j -> depot) is feasible."""
    return {j for j in instance.customers if evaluate_route(instance, (j,)).feasible}
