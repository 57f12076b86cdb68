"""A plan's records for the solution document: its cluster heads and its routes.

Beneath the pipeline, so that what documents a plan without running one (the joint
model of small fields) need not import it.
"""

from __future__ import annotations

from milp_uav.problems.clustering import Clustering
from milp_uav.problems.routing import RoutingInstance, evaluate_route
from milp_uav.solution import ClusterHead, RouteRecord


def cluster_heads_of(clustering: Clustering) -> tuple[ClusterHead, ...]:
    """The document's cluster-head records of a clustering (ids = positions in the clustering)."""
    return tuple(
        ClusterHead(c, float(x), float(y), tuple(int(s) for s in clustering.members(c)))
        for c, (x, y) in enumerate(clustering.ch_positions)
    )


def route_records(
    instance: RoutingInstance, routes: list[tuple[int, ...]] | tuple[tuple[int, ...], ...]
) -> list[RouteRecord]:
    """Route records for the solution document (CH ids, hover points, times, energy)."""
    hover = instance.details["hover_points"]
    records = []
    for uav, nodes in enumerate(r for r in routes if r):
        ev = evaluate_route(instance, nodes)
        records.append(
            RouteRecord(
                uav=uav,
                chs=tuple(int(instance.labels[j]) for j in nodes),
                hover_points=tuple((float(hover[j - 1, 0]), float(hover[j - 1, 1])) for j in nodes),
                completion_times_s=tuple(
                    float(s + instance.service[j]) for s, j in zip(ev.starts, nodes, strict=True)
                ),
                return_time_s=float(ev.return_time),
                energy_j=float(ev.resource_used),
                leg_speeds_mps=ev.leg_speeds,
            )
        )
    return records
