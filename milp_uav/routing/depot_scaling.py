"""Integer scaling and results for the heuristic routers over several depots.

The multi-depot analogue of :mod:`milp_uav.routing.scaling`'s :class:`ScaledInstance` and
:class:`HeuristicRun`: a back-end builds its integer model with the same builder as for one
depot (it sees the multi-depot matrices as one routing instance whose first nodes are the
depots), and this module adds what several depots change:

- which customers a depot's vehicles may serve: those reachable from it
  (:meth:`~milp_uav.problems.depots.MultiDepotInstance.reachable_from`) and not lost to
  rounding from it (their own integer route from there infeasible); a customer no depot
  reaches is reported under ``details["unreachable"]``, one that rounding loses from every
  depot that reaches it under ``details["lost_to_rounding"]``;
- the vehicles modelled at each depot: its limit (``vehicles_per_depot``), and never more
  than the customers it may serve; the whole fleet's limit caps the vehicles used when it
  binds (``max_active``);
- the lexicographic weights (:func:`~milp_uav.routing.scaling.objective_weights`) over the
  depots' largest arc cost, the bound C of that module's docstring with every vehicle
  leaving the costliest depot;
- the result: routes as (depot, customer nodes), re-checked on the float instance by
  :func:`~milp_uav.problems.depots.evaluate_depot_routes`
  (:class:`~milp_uav.routing.base.MultiDepotSolution`);
  routes that break it are never hidden: the status is ``NONE`` and the message lists the
  violations, as for one depot.

With one depot and customers that all satisfy the triangle inequality (the UAV
instances), the integer model, the vehicles and the weights are those of the single-depot
layer, node for node.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Generic

import numpy as np

from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import Termination
from milp_uav.routing.base import MultiDepotSolution, nonempty_depot_routes
from milp_uav.routing.scaling import (
    LOST_TO_ROUNDING,
    Model,
    ObjectiveWeights,
    ScaleOptions,
    ScaleOverflow,
    early_exit_reason,
    effective_capacity,
    fit_scales,
    heuristic_info,
    objective_weights,
    starting_scales,
)

UNREACHABLE = "no depot's own route to it keeps its window, the horizon and the capacity"


def as_routing_instance(instance: MultiDepotInstance) -> RoutingInstance:
    """The multi-depot matrices as one routing instance (node 0 is depot 0, the other
    depots look like customers): what a single-depot integer builder reads."""
    return RoutingInstance(
        name=instance.name,
        travel_time=instance.travel_time,
        cost=instance.cost,
        resource=instance.resource,
        capacity=instance.capacity,
        ready=instance.ready,
        due=instance.due,
        service=instance.service,
        horizon=instance.horizon,
        objective=instance.objective,
        fixed_vehicle_cost=instance.fixed_vehicle_cost,
        labels=instance.labels,
    )


def depot_weights(
    model: Model, n_depots: int, n_vehicles: int, lexicographic: bool
) -> ObjectiveWeights:
    """The objective's weights for ``n_vehicles`` over a model whose first ``n_depots``
    nodes are the depots (module docstring)."""
    costs = model.arc_costs
    depot_row = costs[:n_depots].max(axis=0, keepdims=True)
    return objective_weights(
        np.vstack([depot_row, costs[n_depots:]]), n_vehicles, model.fixed, lexicographic
    )


@dataclass(frozen=True)
class DepotScaledInstance(Generic[Model]):
    """A multi-depot instance as a back-end's integer model, with what scaling left out.

    Model nodes ``0..D-1`` are the depots (instance depot d is model node d), the others
    the customers kept; ``allowed[d]`` lists the model customers depot d's vehicles may
    serve, ``vehicles[d]`` the vehicles modelled there; ``max_active`` caps the vehicles
    used (the fleet limit, when it binds on the model); ``unreachable`` and ``lost`` map
    the customers left out to the reason.
    """

    instance: MultiDepotInstance
    model: Model
    allowed: tuple[tuple[int, ...], ...]
    vehicles: tuple[int, ...]
    max_active: int | None
    scales: dict[str, float]
    notes: list[str]
    unreachable: dict[int, str]
    lost: dict[int, str]

    @property
    def lexicographic(self) -> bool:
        return self.instance.objective == "lexicographic"

    @property
    def n_vehicles(self) -> int:
        return sum(self.vehicles)

    @property
    def used_at_most(self) -> int:
        """The most vehicles a route set of the model uses."""
        return self.n_vehicles if self.max_active is None else self.max_active

    @property
    def starts(self) -> list[int]:
        """The depot (model node) of each modelled vehicle, depot by depot."""
        return [d for d, count in enumerate(self.vehicles) for _ in range(count)]

    def allowed_vehicles(self) -> dict[int, list[int]]:
        """For each model customer some vehicle may not serve, the vehicles that may."""
        starts = self.starts
        may: dict[int, list[int]] = {
            k: [] for k in range(self.instance.n_depots, len(self.model.nodes))
        }
        for v, d in enumerate(starts):
            for k in self.allowed[d]:
                may[k].append(v)
        return {k: vs for k, vs in may.items() if len(vs) < len(starts)}

    def weights(self) -> ObjectiveWeights:
        return depot_weights(
            self.model, self.instance.n_depots, self.used_at_most, self.lexicographic
        )

    def record(self, cost_field: str = "cost_scale") -> dict[str, Any]:
        """The entries of ``details`` every integer back-end reports."""
        return {
            "unreachable": self.unreachable,
            "lost_to_rounding": self.lost,
            "scales": {
                "time": self.scales["time_scale"],
                "resource": self.scales["resource_scale"],
                "cost": self.scales[cost_field],
            },
            "vehicles_per_depot": list(self.vehicles),
            "max_active": self.max_active,
        }


def scale_depot_instance(
    instance: MultiDepotInstance,
    build: Callable[[RoutingInstance, list[int], int, dict[str, float]], Model],
    options: ScaleOptions,
    owner: str,
    max_objective: int,
    cost_field: str = "cost_scale",
) -> DepotScaledInstance[Model]:
    """The instance scaled for a back-end: ``build(flat, nodes, n_vehicles, scales)`` its
    model over ``nodes`` of :func:`as_routing_instance` (the depots first).

    ``build`` raises :class:`ScaleOverflow` when the data does not fit; so does this
    function when the lexicographic objective may reach ``max_objective`` (lowering the
    automatic scale ``cost_field``, as :func:`fit_scales` does).
    """
    depots = list(instance.depots)
    n_depots = len(depots)
    reach = [set(int(c) for c in instance.reachable_from(d)) for d in depots]
    served_somewhere = set().union(*reach)
    unreachable = {c: UNREACHABLE for c in instance.customers if c not in served_somewhere}
    nodes = [*depots, *sorted(served_somewhere)]
    limit = instance.vehicles_per_depot
    bound = [len(r) if limit is None else min(limit, len(r)) for r in reach]
    total = sum(bound) if instance.max_vehicles is None else min(instance.max_vehicles, sum(bound))
    flat = as_routing_instance(instance)
    lexicographic = instance.objective == "lexicographic"

    def checked(scales: dict[str, float]) -> Model:
        model = build(flat, nodes, total, scales)
        worst = depot_weights(model, n_depots, total, lexicographic).worst
        if worst >= max_objective:
            raise ScaleOverflow(
                cost_field,
                worst / max_objective,
                f"the objective may reach {worst:.3g} units, more than the integers allow",
            )
        return model

    off = ~np.eye(len(nodes), dtype=bool)
    resource = instance.resource[np.ix_(nodes, nodes)] * off
    start, chosen = starting_scales(options, effective_capacity(instance.capacity, resource))
    model, scales, notes = fit_scales(checked, start, chosen, owner)

    # a customer rounding makes unreachable alone from a depot is not that depot's
    allowed_at = [
        [
            k
            for k in range(n_depots, len(nodes))
            if nodes[k] in reach[d] and not model.restricted([d, k]).lost_alone(1)
        ]
        for d in depots
    ]
    kept = set().union(*map(set, allowed_at))
    lost = {nodes[k]: LOST_TO_ROUNDING for k in range(n_depots, len(nodes)) if k not in kept}
    keep = [*depots, *sorted(kept)]
    renumber = {k: i for i, k in enumerate(keep)}
    allowed = tuple(tuple(renumber[k] for k in ks) for ks in allowed_at)
    vehicles = tuple(len(a) if limit is None else min(limit, len(a)) for a in allowed)
    fleet = instance.max_vehicles
    max_active = fleet if fleet is not None and fleet < sum(vehicles) else None
    return DepotScaledInstance(
        instance,
        model.restricted(keep),
        allowed,
        vehicles,
        max_active,
        scales,
        notes,
        unreachable,
        lost,
    )


@dataclass(frozen=True)
class DepotRun(Generic[Model]):
    """One run of an integer back-end on a scaled multi-depot instance (as
    :class:`~milp_uav.routing.scaling.HeuristicRun` for one depot)."""

    scaled: DepotScaledInstance[Model]
    method: str
    solver_name: str
    started: float
    time_limit_s: float
    details: dict[str, Any]

    def early_exit(self) -> MultiDepotSolution | None:
        """The result when no search is needed, else None: a ``'cost'`` instance with a
        customer none can serve, no customer to route, or no vehicle."""
        scaled = self.scaled
        reason = early_exit_reason(
            scaled.lexicographic,
            scaled.unreachable,
            scaled.lost,
            no_customer=len(scaled.model.nodes) == scaled.instance.n_depots,
            no_vehicle=scaled.used_at_most < 1,
        )
        if reason is None:
            return None
        message, found = reason
        return self.finish([], Termination.COMPLETED, message=message, found=found)

    def finish(
        self,
        routes: list[DepotRoute],
        termination: Termination,
        message: str = "",
        found: bool = True,
        notes: Iterable[str] = (),
    ) -> MultiDepotSolution:
        """The result, the routes (instance nodes) re-checked on the exact (float) instance
        (:func:`~milp_uav.routing.scaling.heuristic_info`)."""
        instance = self.scaled.instance
        kept = nonempty_depot_routes(routes)
        value = evaluate_depot_routes(instance, kept)
        per_depot = [0] * instance.n_depots
        for d, _ in kept:
            per_depot[d] += 1
        self.details.update(
            served=value.served, vehicles=value.vehicles, vehicles_used_per_depot=per_depot
        )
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
        return MultiDepotSolution(kept, value, info)
