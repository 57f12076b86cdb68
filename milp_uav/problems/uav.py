"""The UAV mission compiled into a generic routing instance (paper Section IV-B).

Nodes are the dock (0) and the CHs (1..K, labelled with their CH id). A UAV flies
straight between hover points at altitude H and speed v_u (eqs. 12, 13, 15), hovers at
each CH for its collection time (eq. 10; hover power eq. 14), must end each collection
by the CH's deadline (eq. 11, P1.c), be back at the dock by T_F and spend no more than
S_u(0) - S_min (P4.d). The arc resource and cost are both the energy of the flight
i -> j plus the hover at j: the paper's edge cost chi(e_ij).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.physics.collection import collection_time_s
from milp_uav.physics.energy import hover_power_w, propulsion_power_w
from milp_uav.physics.flight import flight_time_s
from milp_uav.physics.speed import speed_model
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.routing import LegSpeeds, RoutingInstance
from milp_uav.scenario import Scenario

if TYPE_CHECKING:
    from milp_uav.field import SensorField


def uav_routing_instance(
    scenario: Scenario,
    ch_positions: NDArray[np.float64],
    hover_points: NDArray[np.float64] | None = None,
    ch_ids: tuple[int, ...] | None = None,
    name: str = "",
    ch_packets: NDArray[np.int64] | None = None,
    ch_deadlines_s: NDArray[np.float64] | None = None,
) -> RoutingInstance:
    """Routing instance of a mission over CHs; hover points default to directly above them.

    ``ch_packets``: each CH's data volume in packets (the service time follows from it),
    else ``data.packets_per_ch``; ``ch_deadlines_s``: each CH's deadline, else T_d.
    """
    dock = np.asarray(scenario.field.dock, dtype=float).reshape(1, 2)
    arrays = _mission_arrays(
        scenario, dock, ch_positions, hover_points, ch_ids, ch_packets, ch_deadlines_s
    )
    return RoutingInstance(name=name or scenario.name, **arrays)


def uav_multi_depot_instance(
    scenario: Scenario,
    ch_positions: NDArray[np.float64],
    ch_ids: tuple[int, ...] | None = None,
    name: str = "",
    ch_packets: NDArray[np.int64] | None = None,
    ch_deadlines_s: NDArray[np.float64] | None = None,
    hover_points: NDArray[np.float64] | None = None,
) -> MultiDepotInstance:
    """The mission from every dock of the scenario (``field.dock_positions``) over the CHs,
    hovering at ``hover_points`` (default directly above them); nodes 0..D-1 are the docks,
    D.. the CHs (same physics as :func:`uav_routing_instance`, which it equals, node for
    node, with one dock)."""
    docks = np.asarray(scenario.field.dock_positions, dtype=float).reshape(-1, 2)
    arrays = _mission_arrays(
        scenario, docks, ch_positions, hover_points, ch_ids, ch_packets, ch_deadlines_s
    )
    return MultiDepotInstance(
        name=name or scenario.name,
        n_depots=len(docks),
        max_vehicles_per_depot=scenario.mission.max_uavs_per_dock,
        **arrays,
    )


def _mission_arrays(
    scenario: Scenario,
    docks: NDArray[np.float64],
    ch_positions: NDArray[np.float64],
    hover_points: NDArray[np.float64] | None,
    ch_ids: tuple[int, ...] | None,
    ch_packets: NDArray[np.int64] | None,
    ch_deadlines_s: NDArray[np.float64] | None,
) -> dict[str, Any]:
    """The fields of a routing instance whose first ``len(docks)`` nodes are docks."""
    chs = np.asarray(ch_positions, dtype=float).reshape(-1, 2)
    hover = (
        chs.copy() if hover_points is None else np.asarray(hover_points, dtype=float).reshape(-1, 2)
    )
    if hover.shape != chs.shape:
        raise ValueError("one hover point per CH")
    ids = tuple(range(len(chs))) if ch_ids is None else tuple(ch_ids)
    n_docks = len(docks)
    points = np.vstack([docks, hover])
    distance = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    model = speed_model(scenario)
    # with per-leg speeds, time feasibility is decided at v_max and the arcs' energies
    # are their least (at the free speed); LegSpeeds adds each route's speed-up
    fly_speed = scenario.uav.speed_mps if model is None else model.max_speed_mps
    travel = flight_time_s(distance, fly_speed)
    service = np.concatenate(
        [
            np.zeros(n_docks),
            collection_time_s(np.linalg.norm(hover - chs, axis=1), scenario, ch_packets),
        ]
    )
    fly_w = float(propulsion_power_w(fly_speed, scenario.rotor))
    with np.errstate(over="ignore", invalid="ignore"):
        flight = fly_w * travel
        hover_j = hover_power_w(scenario.rotor) * service[None, :]
        speeds = None
        if model is not None:
            free_per_m = model.free_energy_per_metre_j
            faster = np.maximum(flight - free_per_m * distance, 0.0)
            flight = free_per_m * distance
        energy = flight + hover_j
    np.fill_diagonal(energy, 0.0)
    # Extreme physics (no radio link, a flight longer than a float holds) gives infinite
    # times or energies: any finite value beyond the mission time or the battery makes
    # the same arcs and CHs unusable, and the instance stays finite.
    horizon = scenario.mission.mission_time_s
    travel = _finite_beyond(travel, 2.0 * horizon + 1.0)
    service = _finite_beyond(service, 2.0 * horizon + 1.0)
    energy = _finite_beyond(energy, 2.0 * scenario.uav.usable_energy_j + 1.0)
    if model is not None:
        np.fill_diagonal(faster, 0.0)
        faster = _finite_beyond(faster, 2.0 * scenario.uav.usable_energy_j + 1.0)
        speeds = LegSpeeds(model, _finite_beyond(distance, 1e300), faster)
    n = len(points)
    deadline = scenario.mission.deadline_s if ch_deadlines_s is None else ch_deadlines_s
    due = np.concatenate([np.zeros(n_docks), deadline + np.zeros(len(chs))]) - service
    due[:n_docks] = scenario.mission.mission_time_s
    return {
        "travel_time": travel,
        "cost": energy,
        "resource": energy,
        "capacity": scenario.uav.usable_energy_j,
        "ready": np.zeros(n),
        "due": due,
        "service": service,
        "horizon": scenario.mission.mission_time_s,
        "objective": "lexicographic",
        "max_vehicles": scenario.mission.max_uavs,
        "coordinates": points,
        "labels": (*(-1 - k for k in range(n_docks)), *ids),
        "details": {"hover_points": hover, "ch_positions": chs},
        "speeds": speeds,
    }


def _finite_beyond(values: NDArray[np.float64], beyond: float) -> NDArray[np.float64]:
    """Values, with the non-finite ones (and any above ``beyond``) replaced by ``beyond``."""
    return np.where(np.isfinite(values) & (values < beyond), values, beyond)


def instance_from_clustering(
    scenario: Scenario,
    clustering: Clustering,
    ch_packets: NDArray[np.int64] | None = None,
    ch_deadlines_s: NDArray[np.float64] | None = None,
) -> RoutingInstance:
    """The routing instance of a clustering, hovering directly above each CH (per-CH
    packets and deadlines as in :func:`uav_routing_instance`)."""
    return uav_routing_instance(
        scenario,
        clustering.ch_positions,
        name=scenario.name,
        ch_packets=ch_packets,
        ch_deadlines_s=ch_deadlines_s,
    )


def field_routing_instance(
    scenario: Scenario, sensor_field: SensorField, clustering: Clustering
) -> RoutingInstance:
    """The routing instance of a clustering of a field: a CH holds its members' packets and
    has the least of their deadlines when the field has its own."""
    members = [clustering.members(c) for c in range(clustering.n_chs)]
    return instance_from_clustering(
        scenario, clustering, sensor_field.ch_packets(members), sensor_field.ch_deadlines_s(members)
    )


def field_multi_depot_instance(
    scenario: Scenario, sensor_field: SensorField, clustering: Clustering
) -> MultiDepotInstance:
    """:func:`field_routing_instance` from every dock of the scenario."""
    members = [clustering.members(c) for c in range(clustering.n_chs)]
    return uav_multi_depot_instance(
        scenario,
        clustering.ch_positions,
        ch_packets=sensor_field.ch_packets(members),
        ch_deadlines_s=sensor_field.ch_deadlines_s(members),
    )


def ch_subset(n_chs: int, k: int, seed: int) -> NDArray[np.intp]:
    """``k`` of the CH indices 0..n_chs-1 drawn at random, sorted.

    The one seed rule of every random CH subset (``milp-uav instance --chs``, the gap
    study's instances): the same seed and size always draw the same CHs, and different
    sizes draw independently.
    """
    if not 0 <= k <= n_chs:
        raise ValueError(f"cannot draw {k} of {n_chs} CHs")
    rng = np.random.default_rng(20_000 + 97 * seed + k)
    return np.sort(rng.choice(n_chs, k, replace=False))


def subset_routing_instance(
    scenario: Scenario,
    clustering: Clustering,
    chs: NDArray[np.intp],
    name: str,
    ch_packets: NDArray[np.int64] | None = None,
    ch_deadlines_s: NDArray[np.float64] | None = None,
) -> RoutingInstance:
    """The routing instance over the clustering's CHs ``chs``, labelled with their CH ids
    (``ch_packets`` and ``ch_deadlines_s``, when given, one per CH of ``chs``)."""
    return uav_routing_instance(
        scenario,
        clustering.ch_positions[chs],
        ch_ids=tuple(int(c) for c in chs),
        name=name,
        ch_packets=ch_packets,
        ch_deadlines_s=ch_deadlines_s,
    )
