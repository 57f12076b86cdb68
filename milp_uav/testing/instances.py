"""Seeded random instances of every kind milp-uav accepts, small enough for the oracles.

Each generator takes a seed and returns a :class:`Case`; the same seed always gives the
same case. Kinds (:data:`KINDS`):

- ``routing``: a generic :class:`~milp_uav.problems.routing.RoutingInstance` on random
  points: Euclidean travel at a random speed, a cost that is the distance or the
  resource, a resource that is a node demand (Solomon-like) or an arc energy
  (UAV-like), time windows from none to tight, service times, a capacity from binding
  to loose, a fleet limit or none, either objective, a fixed vehicle cost or none;
- ``nonmetric``: the same with the triangle inequality broken on purpose: some arcs
  (depot arcs among them) made several times longer, slower or hungrier than a detour,
  asymmetric matrices, and customers placed so that they can only be reached in time
  (or within the capacity) through another customer;
- ``solomon``: the depot and the first 3-7 customers of a Solomon file read through
  :mod:`milp_uav.datasets` (skipped with a reason when the data is absent), sometimes
  under P4's lexicographic order with a fleet limit;
- ``uav``: a :class:`~milp_uav.scenario.Scenario` of a few sensors on a small area
  with a varied dock (centre, random, corner), deadline, battery, reserve S_min, mission
  time, speed, altitude, data volume, hover radius, d_safe and fleet limit, for the whole
  pipeline; with hover points above the CHs and no d_safe, half of them let each leg's
  speed be chosen (``uav.speed_profile = "optimal"``, a floor of 5 m/s to v_max);
- ``clustering``: a scenario of 2-9 sensors with a varied range and capacity, for P2;
- ``speeds`` (outside the harness's schedule: ``--kind speeds``): a generic instance whose
  legs' speeds are decisions (:class:`~milp_uav.problems.routing.LegSpeeds` from the
  default rotor, a random speed box), 1-7 customers up to 1.5 km apart with hover times,
  deadlines from none to tight, either objective, a fleet limit and a fixed vehicle cost
  or none: what a UAV case never draws (the 'cost' objective, a vehicle cost);
- ``docks`` (outside the schedule: ``--kind docks``): a
  :class:`~milp_uav.problems.depots.MultiDepotInstance` of 2-4 docks (at random, near the
  corners, or a ``field.dock_grid_m`` grid of 2-4 cells) and 3-7 CHs on a random rectangle, built by
  :func:`~milp_uav.problems.uav.uav_multi_depot_instance`; the deadline, the mission time
  T_F and the battery are drawn around a reach of 10-60 % of the rectangle's diagonal, so
  that docks far apart share no CH (separate components) and docks close by share some
  (coupled ones); a fleet limit and a limit per dock or none.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance
from milp_uav.scenario import Scenario

KINDS = ("routing", "nonmetric", "solomon", "uav", "clustering", "speeds", "docks")


@dataclass(frozen=True)
class Case:
    """One random instance: its kind, seed, data, a one-line description, or why it is skipped."""

    kind: str
    seed: int
    description: str
    routing: RoutingInstance | None = None
    scenario: Scenario | None = None
    depots: MultiDepotInstance | None = None
    skip_reason: str | None = None


def make_case(kind: str, seed: int) -> Case:
    """The case of a kind and seed (see :data:`KINDS`)."""
    makers = {
        "routing": random_routing_case,
        "nonmetric": nonmetric_case,
        "solomon": solomon_case,
        "uav": uav_case,
        "clustering": clustering_case,
        "speeds": speeds_case,
        "docks": docks_case,
    }
    if kind not in makers:
        raise ValueError(f"kind {kind!r} not understood; use one of {', '.join(KINDS)}")
    return makers[kind](seed)


def _rng(kind: str, seed: int) -> np.random.Generator:
    # one stream per kind, so that the same seed gives unrelated instances of two kinds
    return np.random.default_rng([KINDS.index(kind), seed])


def _distances(points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)


def _windows(
    rng: np.random.Generator, n: int, reach: NDArray[np.float64], horizon: float, loose: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ready and due times: none, wide or tight windows around the direct arrival time."""
    ready = np.zeros(n + 1)
    due = np.full(n + 1, horizon)
    style = "none" if loose and rng.random() < 0.5 else rng.choice(["none", "wide", "tight"])
    for j in range(1, n + 1):
        if style == "none":
            continue
        width = rng.uniform(0.3, 1.0) if style == "wide" else rng.uniform(0.05, 0.3)
        centre = reach[j] + rng.uniform(0.0, 0.6) * (horizon - reach[j])
        ready[j] = max(0.0, centre - width * horizon / 2) if rng.random() < 0.7 else 0.0
        due[j] = min(horizon, max(ready[j], centre + width * horizon / 2))
    return ready, due


def _routing_data(rng: np.random.Generator, n: int, objective: str) -> dict[str, Any]:
    """Matrices and limits of a metric instance on random points (see the module docstring)."""
    points = rng.uniform(0.0, 100.0, size=(n + 1, 2))
    if rng.random() < 0.3:
        points[0] = [0.0, 0.0]  # the depot in a corner
    dist = _distances(points)
    speed = float(rng.uniform(0.5, 2.0))
    travel = dist / speed
    service = np.concatenate([[0.0], rng.uniform(0.0, 15.0, n) * (rng.random() < 0.7)])
    loose = objective == "cost"
    if rng.random() < 0.5:  # a node demand, as Solomon's
        demand = np.concatenate([[0.0], rng.uniform(1.0, 10.0, n)])
        resource = np.broadcast_to(demand[None, :], dist.shape).copy()
        np.fill_diagonal(resource, 0.0)
        capacity = float(rng.uniform(0.3, 1.2 if not loose else 1.5) * demand.sum())
        capacity = max(capacity, float(demand.max()) * (1.0 if loose else rng.uniform(0.8, 1.2)))
        cost = dist.copy()
    else:  # an arc energy, as the UAV's: flight plus service at the head
        resource = 3.0 * travel + 2.0 * service[None, :]
        np.fill_diagonal(resource, 0.0)
        round_trip = resource[0, :] + resource[:, 0]
        capacity = float(rng.uniform(1.0, 4.0 if loose else 3.0) * np.median(round_trip[1:]))
        capacity = max(capacity, float(round_trip.max()) * (1.0 if loose else 0.8))
        cost = resource.copy()
    reach = travel[0, :]
    horizon = float(np.max(reach + service + travel[:, 0]) * rng.uniform(1.1, 3.0))
    ready, due = _windows(rng, n, reach, horizon, loose)
    return {
        "travel_time": travel,
        "cost": cost,
        "resource": resource,
        "capacity": capacity,
        "ready": ready,
        "due": due,
        "service": service,
        "horizon": horizon,
        "coordinates": points,
    }


def _limits(rng: np.random.Generator, n: int, objective: str) -> dict[str, Any]:
    max_vehicles = None if rng.random() < 0.5 else int(rng.integers(1, max(2, n // 2 + 1) + 1))
    fixed = 0.0 if rng.random() < 0.6 else float(rng.uniform(1.0, 100.0))
    return {"objective": objective, "max_vehicles": max_vehicles, "fixed_vehicle_cost": fixed}


def _describe_routing(inst: RoutingInstance, extra: str = "") -> str:
    windows = int(np.sum((inst.ready[1:] > 0) | (inst.due[1:] < inst.horizon)))
    text = (
        f"{inst.n_nodes - 1} customers, {inst.objective}, fleet {inst.max_vehicles}, "
        f"fixed cost {inst.fixed_vehicle_cost:.3g}, {windows} time windows, "
        f"capacity {inst.capacity:.4g}, horizon {inst.horizon:.4g}"
    )
    return text + (f", {extra}" if extra else "")


def random_routing_case(seed: int) -> Case:
    """A metric generic routing instance (see the module docstring)."""
    rng = _rng("routing", seed)
    n = int(rng.integers(1, 8))
    objective = "cost" if rng.random() < 0.35 else "lexicographic"
    inst = RoutingInstance(
        name=f"routing-{seed}", **_routing_data(rng, n, objective), **_limits(rng, n, objective)
    )
    return Case("routing", seed, _describe_routing(inst), routing=inst)


def triangle_violations(
    matrix: NDArray[np.float64], service: NDArray[np.float64] | None = None
) -> int:
    """How many triples (i, j, k) have m[i, k] > m[i, j] + s[j] + m[j, k] (more than 1e-9)."""
    m = np.asarray(matrix, dtype=float)
    s = np.zeros(len(m)) if service is None else np.asarray(service, dtype=float)
    via = m[:, :, None] + s[None, :, None] + m[None, :, :]  # i -> j -> k
    direct = m[:, None, :]
    n = len(m)
    distinct = (
        (np.arange(n)[:, None, None] != np.arange(n)[None, :, None])
        & (np.arange(n)[None, :, None] != np.arange(n)[None, None, :])
        & (np.arange(n)[:, None, None] != np.arange(n)[None, None, :])
    )
    return int(np.sum((direct > via + 1e-9) & distinct))


def nonmetric_case(seed: int) -> Case:
    """A generic instance whose matrices break the triangle inequality on purpose."""
    rng = _rng("nonmetric", seed)
    n = int(rng.integers(2, 8))
    objective = "cost" if rng.random() < 0.3 else "lexicographic"
    data = _routing_data(rng, n, objective)
    travel = np.asarray(data["travel_time"]) * rng.uniform(0.7, 1.3, size=(n + 1, n + 1))
    cost = np.asarray(data["cost"]) * rng.uniform(0.7, 1.3, size=(n + 1, n + 1))
    resource = np.asarray(data["resource"]).copy()
    if rng.random() < 0.5:
        resource *= rng.uniform(0.7, 1.3, size=(n + 1, n + 1))
    for matrix in (travel, cost, resource):  # a few arcs, depot arcs first, made long
        arcs = [(0, int(rng.integers(1, n + 1))), (int(rng.integers(1, n + 1)), 0)]
        arcs += [(int(rng.integers(0, n + 1)), int(rng.integers(0, n + 1))) for _ in range(n)]
        for i, k in arcs:
            if i != k:
                matrix[i, k] *= rng.uniform(2.0, 6.0)
    # customer k reachable in time (or within the capacity) only after customer j
    j, k = (int(v) for v in rng.choice(np.arange(1, n + 1), size=2, replace=False))
    service = np.asarray(data["service"])
    via = travel[0, j] + service[j] + travel[j, k]
    travel[0, k] = max(travel[0, k], 3.0 * via)
    due = np.asarray(data["due"]).copy()
    ready = np.asarray(data["ready"]).copy()
    ready[k] = 0.0
    due[k] = float(via * rng.uniform(1.05, 1.5))
    data.update(travel_time=travel, cost=cost, resource=resource, due=due, ready=ready)
    if rng.random() < 0.5:  # no way back from k directly: only through another customer
        resource[k, 0] = max(resource[k, 0], 2.0 * float(data["capacity"]))
    for matrix in (travel, cost, resource):
        np.fill_diagonal(matrix, 0.0)
    horizon = float(data["horizon"])
    data["horizon"] = max(horizon, float(np.max(travel[0, :] + service + travel[:, 0])) * 0.8)
    data.pop("coordinates")
    inst = RoutingInstance(name=f"nonmetric-{seed}", **data, **_limits(rng, n, objective))
    broken = triangle_violations(travel, service)
    extra = f"{broken} triangle violations in time, customer {k} reachable in time via {j}"
    return Case("nonmetric", seed, _describe_routing(inst, extra), routing=inst)


def solomon_files() -> list[Path]:
    """The Solomon files of the benchmark data, or none when it is absent."""
    from milp_uav.datasets import find_data_dir

    root = find_data_dir()
    if root is None or not (root / "solomon").is_dir():
        return []
    return sorted((root / "solomon").glob("*.txt"))


def solomon_case(seed: int) -> Case:
    """The first few customers of a Solomon file (cost objective, or lexicographic with a fleet)."""
    from milp_uav.problems.solomon import read_solomon

    files = solomon_files()
    if not files:
        return Case("solomon", seed, "", skip_reason="the Solomon data is absent (MILP_UAV_DATA)")
    rng = _rng("solomon", seed)
    path = files[int(rng.integers(0, len(files)))]
    n = int(rng.integers(3, 8))
    inst = read_solomon(path, customers=n)
    extra = f"{path.stem}, first {n} customers"
    if rng.random() < 0.25:
        fleet = int(rng.integers(1, 3))
        inst = dataclasses.replace(inst, objective="lexicographic", max_vehicles=fleet)
    return Case("solomon", seed, _describe_routing(inst, extra), routing=inst)


def _dock(rng: np.random.Generator, width: float, height: float) -> dict[str, float]:
    style = rng.choice(["centre", "random", "corner"])
    if style == "centre":
        return {}
    if style == "corner":
        return {"field.dock_x_m": 0.0 if rng.random() < 0.5 else width, "field.dock_y_m": 0.0}
    return {
        "field.dock_x_m": float(rng.uniform(0, width)),
        "field.dock_y_m": float(rng.uniform(0, height)),
    }


def uav_case(seed: int) -> Case:
    """A small UAV scenario with every mission parameter varied (see the module docstring)."""
    rng = _rng("uav", seed)
    width, height = (float(v) for v in rng.uniform(200.0, 2500.0, size=2))
    battery = float(rng.uniform(150.0, 3500.0))
    speed = float(rng.uniform(8.0, 30.0))
    changes: dict[str, object] = {
        "field.n_sensors": int(rng.integers(2, 30)),
        "field.width_m": width,
        "field.height_m": height,
        **_dock(rng, width, height),
        "cluster.range_m": float(rng.uniform(150.0, 900.0)),
        "cluster.capacity": int(rng.integers(2, 40)),
        "mission.deadline_s": float(rng.uniform(20.0, 200.0)),
        "mission.mission_time_s": float(rng.uniform(40.0, 320.0)),
        "uav.battery_mah": battery,
        "uav.reserve_mah": float(battery * rng.uniform(0.0, 0.6)) if rng.random() < 0.5 else 0.0,
        "uav.speed_mps": speed,
        "uav.max_speed_mps": speed if rng.random() < 0.5 else 30.0 + float(rng.uniform(0, 10)),
        "uav.altitude_m": float(rng.uniform(40.0, 200.0)),
        "uav.hover_radius_m": 0.0 if rng.random() < 0.75 else float(rng.uniform(1.0, 80.0)),
        "uav.safety_distance_m": 0.0 if rng.random() < 0.6 else float(rng.uniform(1.0, 300.0)),
        "data.packets_per_ch": int(rng.integers(5_000, 120_000)),
        "mission.max_uavs": None if rng.random() < 0.6 else int(rng.integers(1, 5)),
    }
    # drawn after every other parameter, so that a seed keeps those it had before speeds
    optimal = rng.random() < 0.5
    floor = float(rng.uniform(5.0, float(changes["uav.max_speed_mps"])))  # type: ignore[arg-type]
    if optimal and changes["uav.hover_radius_m"] == 0 and changes["uav.safety_distance_m"] == 0:
        changes.update({"uav.speed_profile": "optimal", "uav.min_speed_mps": floor})
    scenario = Scenario(name=f"uav-{seed}", seed=seed).replace(**changes)
    shown = ", ".join(f"{k.split('.')[-1]}={_short(v)}" for k, v in changes.items())
    return Case("uav", seed, shown, scenario=scenario)


def clustering_case(seed: int) -> Case:
    """A field of 2-9 sensors with a varied area, range and capacity."""
    rng = _rng("clustering", seed)
    side = float(rng.uniform(100.0, 1500.0))
    changes: dict[str, object] = {
        "field.n_sensors": int(rng.integers(2, 10)),
        "field.width_m": side,
        "field.height_m": float(side * rng.uniform(0.5, 1.5)),
        "cluster.range_m": float(side * rng.uniform(0.08, 0.8)),
        "cluster.capacity": int(rng.integers(1, 7)),
    }
    scenario = Scenario(name=f"clustering-{seed}", seed=seed).replace(**changes)
    shown = ", ".join(f"{k.split('.')[-1]}={_short(v)}" for k, v in changes.items())
    return Case("clustering", seed, shown, scenario=scenario)


def speeds_case(seed: int) -> Case:
    """A generic instance with per-leg speeds (see the module docstring)."""
    from milp_uav.physics.speed import PowerCurve, SpeedModel
    from milp_uav.problems.routing import LegSpeeds

    rng = _rng("speeds", seed)
    n = int(rng.integers(1, 8))
    objective = "cost" if rng.random() < 0.35 else "lexicographic"
    rotor = Scenario().rotor
    v_max = float(rng.uniform(12.0, 40.0))
    model = SpeedModel(PowerCurve.of(rotor), float(rng.uniform(5.0, v_max)), v_max)
    dist = _distances(rng.uniform(0.0, 1500.0, size=(n + 1, 2)))
    free_per_m = model.free_energy_per_metre_j
    faster = (float(model.energy_per_metre_j(v_max)) - free_per_m) * dist
    service = np.concatenate([[0.0], rng.uniform(0.0, 20.0, n) * (rng.random() < 0.8)])
    hover_w = rotor.blade_profile_power_w + rotor.induced_power_w
    energy = free_per_m * dist + hover_w * service[None, :]
    for matrix in (energy, faster):
        np.fill_diagonal(matrix, 0.0)
    travel = dist / v_max
    round_trip = (energy + faster)[0, :] + (energy + faster)[:, 0]
    capacity = float(rng.uniform(0.8, 3.0) * np.median(round_trip[1:]))
    capacity = max(capacity, float(round_trip.max()) * rng.uniform(0.5, 1.0))
    reach = travel[0, :] + service
    horizon = float(np.max(reach + travel[:, 0]) * rng.uniform(1.0, 3.0))
    due = np.full(n + 1, horizon)
    tight = rng.uniform(0.0, 1.0)  # share of customers with a deadline
    for j in range(1, n + 1):
        if rng.random() < tight:
            due[j] = min(horizon, float(travel[0, j] * rng.uniform(1.0, 3.0)))
    inst = RoutingInstance(
        name=f"speeds-{seed}",
        travel_time=travel,
        cost=energy,
        resource=energy.copy(),
        capacity=capacity,
        ready=np.zeros(n + 1),
        due=due,
        service=service,
        horizon=horizon,
        speeds=LegSpeeds(model, dist, faster),
        **_limits(rng, n, objective),
    )
    extra = f"speeds {model.min_speed_mps:.3g}-{v_max:.3g} m/s"
    return Case("speeds", seed, _describe_routing(inst, extra), routing=inst)


def docks_case(seed: int) -> Case:
    """Several docks and a few CHs on a random rectangle (see the module docstring)."""
    from milp_uav.physics.collection import collection_time_s
    from milp_uav.physics.energy import propulsion_power_w
    from milp_uav.problems.uav import uav_multi_depot_instance

    rng = _rng("docks", seed)
    width, height = (float(v) for v in rng.uniform(300.0, 3000.0, size=2))
    n_chs = int(rng.integers(3, 8))
    n_docks = int(rng.integers(2, 5))
    speed = float(rng.uniform(8.0, 30.0))
    changes: dict[str, object] = {
        "field.width_m": width,
        "field.height_m": height,
        "uav.speed_mps": speed,
        "uav.max_speed_mps": max(speed, 30.0),
        "uav.altitude_m": float(rng.uniform(40.0, 200.0)),
        "data.packets_per_ch": int(rng.integers(5_000, 120_000)),
    }
    style = rng.choice(["random", "corners", "grid"], p=[0.5, 0.3, 0.2])
    if style == "grid":  # 2 x 1, 2 x 2 (or 1 x 2) cells
        changes["field.dock_grid_m"] = float(max(width, height) * rng.uniform(0.5, 0.95))
    else:
        docks = np.column_stack(
            [rng.uniform(0.0, width, n_docks), rng.uniform(0.0, height, n_docks)]
        )
        if style == "corners":  # far apart: separate components more often
            corners = np.array([[0.0, 0.0], [width, height], [width, 0.0], [0.0, height]])
            jitter = rng.uniform(0.0, 0.1, size=(n_docks, 2)) * [width, height]
            docks = np.abs(corners[rng.permutation(4)[:n_docks]] - jitter)
        changes["field.docks"] = tuple((float(x), float(y)) for x, y in docks)
    # the limits drawn around one reach (m), each binding or loose on its own
    reach = float(np.hypot(width, height) * rng.uniform(0.1, 0.6))
    probe = Scenario(name=f"docks-{seed}", seed=seed).replace(**changes)
    service = float(collection_time_s(np.zeros(1), probe)[0])
    per_m = float(propulsion_power_w(speed, probe.rotor)) / speed
    battery_j = 2.0 * reach * per_m * float(rng.uniform(0.6, 3.0))
    mah_j = 3.6 * probe.uav.battery_voltage_v
    changes.update(
        {
            "mission.deadline_s": reach / speed * float(rng.uniform(0.5, 2.5)) + service,
            "mission.mission_time_s": 2.0 * reach / speed * float(rng.uniform(0.6, 2.5))
            + 2.0 * service,
            "uav.battery_mah": battery_j / mah_j,
            "uav.reserve_mah": 0.0 if rng.random() < 0.6 else battery_j / mah_j * 0.2,
            "mission.max_uavs": None if rng.random() < 0.5 else int(rng.integers(1, 5)),
            "mission.max_uavs_per_dock": None if rng.random() < 0.5 else int(rng.integers(1, 4)),
        }
    )
    scenario = Scenario(name=f"docks-{seed}", seed=seed).replace(**changes)
    chs = np.column_stack([rng.uniform(0.0, width, n_chs), rng.uniform(0.0, height, n_chs)])
    instance = uav_multi_depot_instance(scenario, chs, name=f"docks-{seed}")
    shown = ", ".join(
        f"{k.split('.')[-1]}={_short(v)}" for k, v in changes.items() if k != "field.docks"
    )
    text = f"{instance.n_depots} docks, {n_chs} CHs, {shown}"
    return Case("docks", seed, text, scenario=scenario, depots=instance)


def _short(value: object) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
