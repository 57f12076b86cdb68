"""Several depots sharing one set of customers (multi-depot routing, formulations/multi-dock.md).

Nodes ``0..n_depots-1`` are the depots (the UAV docks), nodes ``n_depots..`` the
customers (the CHs). Every vehicle leaves one depot and comes back to the same one; the
conventions of each route are those of :class:`~milp_uav.problems.routing.RoutingInstance`
with that depot as node 0, and :meth:`MultiDepotInstance.view` gives exactly that
single-depot instance, so every single-depot router and bound applies to one depot's
routes unchanged.

Which depot serves a customer is a decision of the router, not fixed beforehand; a
customer is *reachable* from a depot when its own route from there (depot -> customer ->
depot) keeps its window, the horizon and the capacity. In the UAV instances times and
energies obey the triangle inequality (flight time and energy grow with distance, a
visit only adds hover time and energy), so a customer no single route from a depot can
serve is on no feasible route from that depot: the views hold the reachable customers
only, which keeps them as small as a depot's neighbourhood.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InstanceError
from milp_uav.problems.routing import (
    FEASIBILITY_TOL,
    OBJECTIVES,
    LegSpeeds,
    RouteSetValue,
    RoutingInstance,
    _validate,
    evaluate_route,
)

DepotRoute = tuple[int, tuple[int, ...]]  # (depot, customer nodes of the multi-depot instance)


@dataclass(frozen=True, eq=False)
class MultiDepotInstance:
    """A routing instance with ``n_depots`` depots; see the module docstring."""

    name: str
    n_depots: int
    travel_time: NDArray[np.float64]
    cost: NDArray[np.float64]
    resource: NDArray[np.float64]
    capacity: float
    ready: NDArray[np.float64]
    due: NDArray[np.float64]
    service: NDArray[np.float64]
    horizon: float
    objective: str = "lexicographic"
    max_vehicles: int | None = None  # over every depot
    max_vehicles_per_depot: int | None = None
    fixed_vehicle_cost: float = 0.0
    penalty: NDArray[np.float64] | None = None
    coordinates: NDArray[np.float64] | None = None
    labels: tuple[int, ...] = ()  # external id of each node (CH id; -1-k for depot k)
    details: dict[str, Any] = field(default_factory=dict)
    speeds: LegSpeeds | None = None

    def __post_init__(self) -> None:
        n = len(self.travel_time) if hasattr(self.travel_time, "__len__") else 0
        d = self.n_depots
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or not 1 <= d <= max(n, 1):
            raise InstanceError(f"n_depots: expected 1 to {n} (the nodes), got {d!r}")
        if self.objective not in OBJECTIVES:
            raise InstanceError(
                f"objective {self.objective!r} not understood; use one of {', '.join(OBJECTIVES)}"
            )
        if not self.labels:
            labels = (*(-1 - k for k in range(d)), *range(n - d))
            object.__setattr__(self, "labels", labels)
        _validate(cast(RoutingInstance, self))  # the arrays, as for one depot (node 0: depot 0)
        v = self.max_vehicles_per_depot
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0):
            raise InstanceError(
                f"max_vehicles_per_depot: expected a non-negative integer or None, got {v!r}"
            )

    def at_fixed_speed(self) -> MultiDepotInstance:
        """The instance with every leg at the maximum speed (itself without ``speeds``), as
        :meth:`~milp_uav.problems.routing.RoutingInstance.at_fixed_speed` for one depot."""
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
    def depots(self) -> range:
        return range(self.n_depots)

    @property
    def customers(self) -> range:
        return range(self.n_depots, self.n_nodes)

    @property
    def vehicles_per_depot(self) -> int | None:
        """Most vehicles one depot can send: its own limit and the whole fleet's."""
        limits = [v for v in (self.max_vehicles_per_depot, self.max_vehicles) if v is not None]
        return min(limits) if limits else None

    def reachable_from(self, depot: int) -> NDArray[np.intp]:
        """The customers whose own route from ``depot`` is feasible [MD.reach] (in the UAV
        instances, the only customers any route from there serves; module docstring)."""
        c = np.arange(self.n_depots, self.n_nodes)
        start = np.maximum(self.ready[depot] + self.travel_time[depot, c], self.ready[c])
        back = start + self.service[c] + self.travel_time[c, depot]
        used = self.resource[depot, c] + self.resource[c, depot]
        ok = (
            (start <= self.due[c] + FEASIBILITY_TOL)
            & (back <= self.horizon + FEASIBILITY_TOL)
            & (used <= self.capacity + FEASIBILITY_TOL)
        )
        return c[ok]

    def view(self, depot: int, customers: Any) -> RoutingInstance:
        """The single-depot instance of ``depot`` over ``customers`` (nodes of this instance):
        node 0 is the depot, node k the k-th customer given."""
        nodes = np.concatenate([[depot], np.asarray(customers, dtype=np.intp)]).astype(np.intp)
        if np.any(nodes[1:] < self.n_depots) or np.any(nodes[1:] >= self.n_nodes):
            raise ValueError("a view holds customers only")
        sliced = self._sliced(nodes, 1)
        sliced["details"]["depot"] = int(depot)
        return RoutingInstance(
            name=f"{self.name} dock {depot}",
            capacity=self.capacity,
            horizon=self.horizon,
            objective=self.objective,
            max_vehicles=self.vehicles_per_depot,
            fixed_vehicle_cost=self.fixed_vehicle_cost,
            **sliced,
        )

    def restricted(self, depots: Any, customers: Any) -> MultiDepotInstance:
        """The instance over some depots and customers (renumbered in the order given)."""
        depots = np.asarray(depots, dtype=np.intp)
        nodes = np.concatenate([depots, np.asarray(customers, dtype=np.intp)]).astype(np.intp)
        return dataclasses.replace(self, n_depots=len(depots), **self._sliced(nodes, len(depots)))

    def _sliced(self, nodes: NDArray[np.intp], n_depots: int) -> dict[str, Any]:
        """The node-indexed fields over ``nodes`` (its first ``n_depots`` are depots)."""
        grid = np.ix_(nodes, nodes)
        speeds = None
        if self.speeds is not None:
            speeds = LegSpeeds(
                self.speeds.model, self.speeds.distance[grid], self.speeds.at_max_speed[grid]
            )
        details = dict(self.details)
        for key in ("hover_points", "ch_positions"):
            if key in details:  # per CH: customer node n_depots + i is row i
                details[key] = np.asarray(details[key])[nodes[n_depots:] - self.n_depots]
        return {
            "travel_time": self.travel_time[grid],
            "cost": self.cost[grid],
            "resource": self.resource[grid],
            "ready": self.ready[nodes],
            "due": self.due[nodes],
            "service": self.service[nodes],
            "penalty": None if self.penalty is None else self.penalty[nodes],
            "coordinates": None if self.coordinates is None else self.coordinates[nodes],
            "labels": tuple(self.labels[k] for k in nodes),
            "details": details,
            "speeds": speeds,
        }


def evaluate_depot_routes(
    instance: MultiDepotInstance, routes: list[DepotRoute] | tuple[DepotRoute, ...]
) -> RouteSetValue:
    """A multi-depot route set: each route feasible from its depot, each customer at most
    once, the fleet limits (whole fleet and per depot) kept."""
    violations: list[str] = []
    seen: set[int] = set()
    served = vehicles = 0
    cost = 0.0
    per_depot: dict[int, int] = {}
    for k, (depot, route) in enumerate(routes):
        if not route:
            continue
        if depot not in instance.depots:
            raise ValueError(f"route {k} leaves node {depot}, which is not a depot")
        ev = evaluate_route(instance.view(depot, route), tuple(range(1, len(route) + 1)))
        violations += [f"route {k} (depot {depot}): {v}" for v in ev.violations]
        for j in route:
            if j in seen:
                violations.append(f"node {j} is visited twice")
            seen.add(j)
        vehicles += 1
        per_depot[depot] = per_depot.get(depot, 0) + 1
        served += len(route)
        cost += ev.cost
    if instance.max_vehicles is not None and vehicles > instance.max_vehicles:
        violations.append(f"{vehicles} vehicles, the fleet limit is {instance.max_vehicles}")
    limit = instance.max_vehicles_per_depot
    for depot, count in sorted(per_depot.items()):
        if limit is not None and count > limit:
            violations.append(f"depot {depot}: {count} vehicles, the limit per depot is {limit}")
    if instance.objective == "cost":
        missing = set(instance.customers) - seen
        if missing:
            violations.append(f"customers not served: {sorted(missing)[:10]}")
    return RouteSetValue(served, vehicles, cost, not violations, tuple(violations))
