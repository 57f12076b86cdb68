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
from collections.abc import Callable

import numpy as np

from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance


def sub_instance(instance: RoutingInstance, customers: list[int]) -> RoutingInstance:
    """The instance restricted to the depot and the given customers (renumbered 1..k)."""
    nodes = [0, *customers]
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
    )


def shrink(instance: RoutingInstance, fails: Callable[[RoutingInstance], bool]) -> RoutingInstance:
    """A smallest instance found by dropping customers and limits while ``fails`` holds."""
    current = instance
    shrunk = True
    while shrunk and current.n_nodes > 2:
        shrunk = False
        for j in range(1, current.n_nodes):
            keep = [c for c in range(1, current.n_nodes) if c != j]
            candidate = sub_instance(current, keep)
            if fails(candidate):
                current, shrunk = candidate, True
                break
    for change in ({"max_vehicles": None}, {"fixed_vehicle_cost": 0.0}):
        key, value = next(iter(change.items()))
        if getattr(current, key) != value:
            candidate = dataclasses.replace(current, **change)
            if fails(candidate):
                current = candidate
    return current


def instance_code(instance: RoutingInstance) -> str:
    """Python source that builds the instance (arrays at full precision)."""

    def arr(a: np.ndarray) -> str:
        return "np.array(" + repr(np.asarray(a).tolist()) + ")"

    return "\n".join(
        [
            "import numpy as np",
            "from milp_uav.problems.routing import RoutingInstance",
            "instance = RoutingInstance(",
            f"    name={instance.name!r},",
            f"    travel_time={arr(instance.travel_time)},",
            f"    cost={arr(instance.cost)},",
            f"    resource={arr(instance.resource)},",
            f"    capacity={instance.capacity!r},",
            f"    ready={arr(instance.ready)},",
            f"    due={arr(instance.due)},",
            f"    service={arr(instance.service)},",
            f"    horizon={instance.horizon!r},",
            f"    objective={instance.objective!r},",
            f"    max_vehicles={instance.max_vehicles!r},",
            f"    fixed_vehicle_cost={instance.fixed_vehicle_cost!r},",
            ")",
        ]
    )


# -- several docks -----------------------------------------------------------------------------


def sub_depot_instance(
    instance: MultiDepotInstance, docks: list[int], chs: list[int]
) -> MultiDepotInstance:
    """The multi-dock instance restricted to some docks and CHs (renumbered in order)."""
    nodes = [*docks, *chs]
    pick = np.ix_(nodes, nodes)
    return dataclasses.replace(
        instance,
        n_depots=len(docks),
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
    )


def shrink_docks(
    instance: MultiDepotInstance, fails: Callable[[MultiDepotInstance], bool]
) -> MultiDepotInstance:
    """A smallest multi-dock instance found by dropping CHs, docks and the fleet limits
    while ``fails`` holds."""
    current = instance
    shrunk = True
    while shrunk:
        shrunk = False
        docks = list(range(current.n_depots))
        chs = list(range(current.n_depots, current.n_nodes))
        trials = [(docks, [c for c in chs if c != j]) for j in chs if len(chs) > 1]
        trials += [([d for d in docks if d != k], chs) for k in docks if len(docks) > 1]
        for keep_docks, keep_chs in trials:
            candidate = sub_depot_instance(current, keep_docks, keep_chs)
            if fails(candidate):
                current, shrunk = candidate, True
                break
    if current.max_vehicles is not None:
        candidate = dataclasses.replace(current, max_vehicles=None)
        if fails(candidate):
            current = candidate
    if current.max_vehicles_per_depot is not None:
        candidate = dataclasses.replace(current, max_vehicles_per_depot=None)
        if fails(candidate):
            current = candidate
    return current


def depot_instance_code(instance: MultiDepotInstance) -> str:
    """Python source that builds the multi-dock instance (arrays at full precision)."""

    def arr(a: np.ndarray) -> str:
        return "np.array(" + repr(np.asarray(a).tolist()) + ")"

    return "\n".join(
        [
            "import numpy as np",
            "from milp_uav.problems.depots import MultiDepotInstance",
            "instance = MultiDepotInstance(",
            f"    name={instance.name!r},",
            f"    n_depots={instance.n_depots!r},",
            f"    travel_time={arr(instance.travel_time)},",
            f"    cost={arr(instance.cost)},",
            f"    resource={arr(instance.resource)},",
            f"    capacity={instance.capacity!r},",
            f"    ready={arr(instance.ready)},",
            f"    due={arr(instance.due)},",
            f"    service={arr(instance.service)},",
            f"    horizon={instance.horizon!r},",
            f"    max_vehicles={instance.max_vehicles!r},",
            f"    max_vehicles_per_depot={instance.max_vehicles_per_depot!r},",
            ")",
        ]
    )
