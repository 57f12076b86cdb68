"""From a scenario to the instance a model is built on: its field clustered, then routed.

``milp-uav instance`` writes what :func:`scenario_routing_instance` returns.
"""

from __future__ import annotations

import numpy as np

from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.routing import RoutingInstance
from milp_uav.scenario import Scenario


def scenario_routing_instance(
    scenario: Scenario,
    clustering_method: str = "algo1",
    chs: int | None = None,
    field: SensorField | None = None,
) -> RoutingInstance:
    """The routing instance (dock + CHs) of the scenario's field clustered by the method.

    With ``chs``, only that many CHs, drawn at random by
    :func:`~milp_uav.problems.uav.ch_subset` with the scenario's seed. ``field``: a field
    of the user's (its scenario given), default the scenario's generated one; its CHs hold
    their members' packets and have the least of their deadlines when it has its own.
    """
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import ch_subset, subset_routing_instance

    if scenario.uav.speed_profile != "fixed":
        # a model file or a matrix file holds arc costs, which least-energy speeds are not
        raise InputError(
            "uav.speed_profile: 'optimal' speeds are no arc costs, so no arc model or "
            "instance file expresses them; write them with speed_profile 'fixed'"
        )
    field = generate_field(scenario) if field is None else field
    clustering = cluster(scenario, field, clustering_method)
    if chs is None:
        picked = np.arange(clustering.n_chs)
    elif chs > clustering.n_chs:
        raise InputError(f"--chs {chs}: the clustering has only {clustering.n_chs} CHs")
    else:
        picked = ch_subset(clustering.n_chs, chs, scenario.seed)
    name = f"{scenario.name}-{len(picked)}chs-seed{scenario.seed}"
    members = [clustering.members(int(c)) for c in picked]
    return subset_routing_instance(
        scenario, clustering, picked, name, field.ch_packets(members), field.ch_deadlines_s(members)
    )
