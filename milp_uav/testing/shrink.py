"""Shrink a failing routing instance to a minimal reproducer, and print it as Python code.

:func:`shrink` drops customers one at a time (and then the fleet limit and the fixed
vehicle cost) for as long as the failure persists, so that what remains is a reproducer
in which every customer and every limit matters. :func:`instance_code` prints an instance
as the Python that builds it, for a bug report. :func:`shrink_docks` and
:func:`depot_instance_code` do the same for a multi-dock instance (CHs, then docks, then
the fleet limits over all docks and per dock).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

import numpy as np

from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance

Instance = TypeVar("Instance", RoutingInstance, MultiDepotInstance)


def _on_nodes(instance: Instance, nodes: list[int], **changes: Any) -> Instance:
    """The instance's node-indexed data restricted to ``nodes`` (renumbered in order)."""
    pick = np.ix_(nodes, nodes)
    return dataclasses.replace(
        instance,
        travel_time=instance.travel_time[pick],
        cost=instance.cost[pick],
        resource=instance.resource[pick],
        ready=instance.ready[nodes],
        due=instance.due[nodes],
        service=instance.service[nodes],
        penalty=None if instance.penalty is None else instance.penalty[nodes],
        coordinates=None if instance.coordinates is None else instance.coordinates[nodes],
        labels=(),
        details={},
        **changes,
    )


def _shrunk(
    instance: Instance,
    smaller: Callable[[Instance], Iterable[Instance]],
    limits: Sequence[tuple[str, Any]],
    fails: Callable[[Instance], bool],
) -> Instance:
    """Take the first of ``smaller(current)`` that still fails, for as long as one does;
    then drop each limit (attribute, its value without the limit) if it still fails."""
    current = instance
    shrunk = True
    while shrunk:
        shrunk = False
        for candidate in smaller(current):
            if fails(candidate):
                current, shrunk = candidate, True
                break
    for key, value in limits:
        if getattr(current, key) != value:
            candidate = dataclasses.replace(current, **{key: value})
            if fails(candidate):
                current = candidate
    return current


def _code(instance: Instance, module: str, fields: Sequence[str]) -> str:
    """Python source that builds the instance from ``fields`` (arrays at full precision)."""

    def literal(value: Any) -> str:
        if isinstance(value, np.ndarray):
            return "np.array(" + repr(value.tolist()) + ")"
        return repr(value)

    kind = type(instance).__name__
    return "\n".join(
        [
            "import numpy as np",
            f"from {module} import {kind}",
            f"instance = {kind}(",
            *(f"    {name}={literal(getattr(instance, name))}," for name in fields),
            ")",
        ]
    )


def sub_instance(instance: RoutingInstance, customers: list[int]) -> RoutingInstance:
    """The instance restricted to the depot and the given customers (renumbered 1..k)."""
    return _on_nodes(instance, [0, *customers])


def shrink(instance: RoutingInstance, fails: Callable[[RoutingInstance], bool]) -> RoutingInstance:
    """A smallest instance found by dropping customers and limits while ``fails`` holds."""

    def smaller(current: RoutingInstance) -> Iterable[RoutingInstance]:
        customers = range(1, current.n_nodes)
        if current.n_nodes > 2:
            for j in customers:
                yield sub_instance(current, [c for c in customers if c != j])

    return _shrunk(instance, smaller, [("max_vehicles", None), ("fixed_vehicle_cost", 0.0)], fails)


def instance_code(instance: RoutingInstance) -> str:
    """Python source that builds the instance (arrays at full precision)."""
    fields = ["name", "travel_time", "cost", "resource", "capacity", "ready", "due"]
    fields += ["service", "horizon", "objective", "max_vehicles", "fixed_vehicle_cost"]
    return _code(instance, "milp_uav.problems.routing", fields)


# -- several docks -----------------------------------------------------------------------------


def sub_depot_instance(
    instance: MultiDepotInstance, docks: list[int], chs: list[int]
) -> MultiDepotInstance:
    """The multi-dock instance restricted to some docks and CHs (renumbered in order)."""
    return _on_nodes(instance, [*docks, *chs], n_depots=len(docks))


def shrink_docks(
    instance: MultiDepotInstance, fails: Callable[[MultiDepotInstance], bool]
) -> MultiDepotInstance:
    """A smallest multi-dock instance found by dropping CHs, docks and the fleet limits
    while ``fails`` holds."""

    def smaller(current: MultiDepotInstance) -> Iterable[MultiDepotInstance]:
        docks = list(range(current.n_depots))
        chs = list(range(current.n_depots, current.n_nodes))
        if len(chs) > 1:
            for j in chs:
                yield sub_depot_instance(current, docks, [c for c in chs if c != j])
        if len(docks) > 1:
            for k in docks:
                yield sub_depot_instance(current, [d for d in docks if d != k], chs)

    limits = [("max_vehicles", None), ("max_vehicles_per_depot", None)]
    return _shrunk(instance, smaller, limits, fails)


def depot_instance_code(instance: MultiDepotInstance) -> str:
    """Python source that builds the multi-dock instance (arrays at full precision)."""
    fields = ["name", "n_depots", "travel_time", "cost", "resource", "capacity", "ready"]
    fields += ["due", "service", "horizon", "max_vehicles", "max_vehicles_per_depot"]
    return _code(instance, "milp_uav.problems.depots", fields)
