"""The independent checker: the only judge of a solution document.

It trusts nothing a solver reports. From the scenario and the positions in the
document alone it recomputes, with its own implementation of the paper's equations
(:mod:`milp_uav.check_physics`, which shares no code with :mod:`milp_uav.physics`),
every flight and collection time, every completion time and the energy of every
route, and verifies:

- the field: as many sensors as the scenario says, all in the area, the docks where the
  scenario puts them (as many, in its order), the recorded SHA-256 of sensors and docks,
  and, for a field the document says was generated, the very positions the scenario's seed
  generates;
- every sensor is assigned to exactly one CH, within range d_th (P2.a), and no CH has
  more than F members (P2.b) or none; CH ids are unique and CHs lie in the area;
- every CH is visited at most once (P4.a); once there is a routing stage, every CH is
  visited or listed as unvisited, once, with a reason; a routing stage that claims a
  solution holds routes unless no CH can be served at all; a routing stage without a
  solution holds no routes; a claimed optimum leaves no CH unvisited that a spare UAV
  could serve on its own;
- each UAV hovers within the allowed radius of the CH it collects (0: directly above);
- every route takes off from and lands at its own dock, one of the scenario's (each
  flight is timed from the scenario's position of that dock, not the document's);
- the deadline holds at every stop (eq. 11, P1.c) and every UAV is back at its dock by
  T_F; when the document holds the sensors' own packets and deadlines, a CH's collection
  time is that of its members' packets together and its deadline the least of theirs;
- the battery never falls below S_min (P1.b, P4.d);
- the fleet limit over all docks and the limit per dock, when there are any, and one
  route per UAV;
- on the time-slotted trajectories, UAVs at least d_safe apart (P1.d) and at most
  v_max delta per slot (P1.e);
- the reported completion times, return times, route energies and totals equal the
  recomputed ones.

It never calls a routing instance builder or a solver, so a bug there cannot hide
itself here.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from milp_uav import check_physics as phys
from milp_uav.field import generate_field
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario
from milp_uav.solution import RouteRecord, SolutionDocument, field_sha256

# Relative and absolute tolerances when comparing a reported number with the recomputed one.
REL_TOL = 1e-6
ABS_TOL = 1e-6
# How far (m) a hover point may be from where it should be before it counts as misplaced.
POSITION_TOL_M = 1e-6
# relative slack on a leg's speed against its limits (the solver's speeds are rounded)
SPEED_RTOL = 1e-9
# The trajectory check samples every slot; beyond these sizes it refuses (and says so)
# rather than run for hours: slots of the longest mission, and UAV pairs x slots.
MAX_TRAJECTORY_SLOTS = 10_000_000
MAX_TRAJECTORY_PAIR_SLOTS = 1_000_000_000
_CHUNK_SAMPLES = 2_000_000  # UAVs x slots held in memory at once
# How many offenders a violation lists, at most.
_SHOWN = 20


@dataclass(frozen=True)
class Violation:
    """One broken constraint or wrong report: what, where, the quantity and its limit."""

    kind: str
    where: str
    message: str
    quantity: float | None = None
    limit: float | None = None

    def __str__(self) -> str:
        return f"[{self.kind}] {self.where}: {self.message}"


@dataclass(frozen=True)
class StopTiming:
    """Recomputed timeline of one stop of a route."""

    ch: int
    arrival_s: float
    collection_s: float
    completion_s: float
    energy_used_j: float  # cumulative, at the end of the collection


@dataclass(frozen=True)
class RouteTiming:
    stops: tuple[StopTiming, ...]
    return_time_s: float
    energy_j: float


def _ch_positions(doc: SolutionDocument) -> dict[int, tuple[float, float]]:
    """CH id -> position (the first CH of a duplicated id; duplicates are reported)."""
    out: dict[int, tuple[float, float]] = {}
    for c in doc.cluster_heads:
        out.setdefault(c.id, (c.x, c.y))
    return out


def ch_packets(doc: SolutionDocument) -> dict[int, int] | None:
    """CH id -> its data volume Q_c in packets, the sum of its members' (None: every CH
    holds the scenario's packets per CH). Members that do not exist count for nothing."""
    packets = doc.sensor_packets
    if packets is None:
        return None
    n = len(packets)
    out: dict[int, int] = {}
    for c in doc.cluster_heads:
        out.setdefault(c.id, sum(int(packets[s]) for s in c.members if 0 <= s < n))
    return out


def ch_deadlines_s(doc: SolutionDocument) -> dict[int, float]:
    """CH id -> its deadline: the least of its members' own, else T_d."""
    deadlines = doc.sensor_deadlines_s
    t_d = doc.scenario.mission.deadline_s
    if deadlines is None:
        return {c.id: t_d for c in doc.cluster_heads}
    n = len(deadlines)
    out: dict[int, float] = {}
    for c in doc.cluster_heads:
        own = [float(deadlines[s]) for s in c.members if 0 <= s < n]
        out.setdefault(c.id, min(own) if own else t_d)
    return out


def _distance(p: tuple[float, float], q: tuple[float, float]) -> float:
    return math.hypot(p[0] - q[0], p[1] - q[1])


def route_dock(
    doc: SolutionDocument,
    route: RouteRecord,
    docks: tuple[tuple[float, float], ...] | None = None,
) -> tuple[float, float] | None:
    """The scenario's position of the route's dock (None: the index names no dock).

    ``docks``: the scenario's ``field.dock_positions``, when the caller already has them."""
    docks = doc.scenario.field.dock_positions if docks is None else docks
    return docks[route.dock] if 0 <= route.dock < len(docks) else None


def _timed_routes(
    doc: SolutionDocument,
    positions: dict[int, tuple[float, float]],
    packets: dict[int, int] | None,
) -> dict[int, RouteTiming]:
    """Timings of the routes that can be timed: some CHs, all known, from a known dock."""
    docks = doc.scenario.field.dock_positions
    return {
        i: route_timing(doc, i, positions, packets, docks)
        for i, r in enumerate(doc.routes)
        if r.chs and all(c in positions for c in r.chs) and 0 <= r.dock < len(docks)
    }


def route_timing(
    doc: SolutionDocument,
    route_index: int,
    ch_positions: dict[int, tuple[float, float]] | None = None,
    packets: dict[int, int] | None = None,
    docks: tuple[tuple[float, float], ...] | None = None,
) -> RouteTiming:
    """Recompute the timeline and energy of one route from positions and the scenario.

    The route leaves from and returns to its own dock, where the scenario puts it. A stop
    at a CH the document does not have is timed as if hovering right above it (the
    unknown CH is reported elsewhere). ``packets``: each CH's volume (:func:`ch_packets`),
    computed from the document when not given; ``docks``: the scenario's dock positions.
    Raises ValueError for a route whose dock index names no dock.
    """
    sc = doc.scenario
    positions = _ch_positions(doc) if ch_positions is None else ch_positions
    packets = ch_packets(doc) if packets is None else packets
    route = doc.routes[route_index]
    speeds = list(route.leg_speeds_mps) or [sc.uav.speed_mps] * (len(route.chs) + 1)
    hover_w = phys.hover_power_w(sc.rotor)
    dock = route_dock(doc, route, docks)
    if dock is None:
        raise ValueError(f"route {route_index}: dock {route.dock} is not one of the scenario's")
    here = dock
    t = route.departure_s  # waiting on the ground before take-off uses no energy
    energy = 0.0
    stops = []
    for ch_id, hover, speed in zip(route.chs, route.hover_points, speeds, strict=False):
        leg = phys.flight_time_s(_distance(here, hover), speed)
        t += leg
        energy += phys.energy_j(phys.propulsion_power_w(speed, sc.rotor), leg)
        arrival = t
        ch = positions.get(ch_id)
        offset = _distance(hover, ch) if ch is not None else 0.0
        collect = phys.collection_time_s(
            offset, sc, None if packets is None else packets.get(ch_id)
        )
        t += collect
        energy += phys.energy_j(hover_w, collect)
        stops.append(StopTiming(ch_id, arrival, collect, t, energy))
        here = hover
    leg = phys.flight_time_s(_distance(here, dock), speeds[-1])
    t += leg
    energy += phys.energy_j(phys.propulsion_power_w(speeds[-1], sc.rotor), leg)
    return RouteTiming(tuple(stops), t, energy)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL)


def _above(value: float, limit: float) -> bool:
    """value exceeds limit beyond the tolerances (NaN counts as exceeding)."""
    return not value <= limit * (1 + REL_TOL) + ABS_TOL


def _beyond(kind: str, where: str, value: float, limit: float, message: str) -> list[Violation]:
    """A violation of ``kind`` when ``value`` exceeds ``limit`` beyond the tolerances."""
    return [Violation(kind, where, message, value, limit)] if _above(value, limit) else []


def _shown(items: list[int]) -> str:
    return ", ".join(str(i) for i in items[:_SHOWN]) + (" ..." if len(items) > _SHOWN else "")


def check_solution(doc: SolutionDocument) -> list[Violation]:
    """Every violation found in the document; an empty list means it is valid."""
    positions = _ch_positions(doc)
    timings = _timed_routes(doc, positions, ch_packets(doc))
    out: list[Violation] = []
    out += _check_field(doc)
    out += _check_clustering(doc)
    out += _check_routes(doc, timings)
    out += _check_routing_stage(doc, timings)
    out += _check_totals(doc, timings)
    out += check_trajectories(doc, timings).violations
    return out


# -- the field --------------------------------------------------------------------------


def _check_field(doc: SolutionDocument) -> list[Violation]:
    sc = doc.scenario
    out = []
    n = len(doc.sensors)
    if n != sc.field.n_sensors:
        out.append(
            Violation(
                "field",
                "sensors",
                f"{n} sensors, the scenario has {sc.field.n_sensors}",
                n,
                sc.field.n_sensors,
            )
        )
    s = np.asarray(doc.sensors, dtype=float).reshape(-1, 2)
    outside = np.flatnonzero(
        (s[:, 0] < 0.0)
        | (s[:, 0] > sc.field.width_m)
        | (s[:, 1] < 0.0)
        | (s[:, 1] > sc.field.height_m)
    )
    for i in outside[:_SHOWN]:
        out.append(
            Violation(
                "field",
                f"sensor {i}",
                f"at ({s[i, 0]:g}, {s[i, 1]:g}) lies "
                f"outside the {sc.field.width_m:g} x {sc.field.height_m:g} m area",
            )
        )
    out += _check_docks(doc)
    for key, values in (
        ("sensor_packets", doc.sensor_packets),
        ("sensor_deadlines_s", doc.sensor_deadlines_s),
    ):
        if values is not None and len(values) != n:
            out.append(
                Violation("field", key, f"{len(values)} entries for {n} sensors", len(values), n)
            )
    origin = doc.origin
    own = (
        ""
        if doc.sensor_packets is None and doc.sensor_deadlines_s is None
        else " (with their data)"
    )
    if field_sha256(s, doc.docks, doc.sensor_packets, doc.sensor_deadlines_s) != origin.sha256:
        docks = "dock" if len(doc.docks) == 1 else "docks"
        out.append(
            Violation(
                "field",
                "field.sha256",
                f"the sensors and {docks}{own} do not have the recorded hash "
                f"{origin.sha256[:16]}... (moved, added or removed since it was recorded)",
            )
        )
    if origin.source == "generated" and n == sc.field.n_sensors:
        out += _check_generated_field(doc, s)
    return out


def _check_docks(doc: SolutionDocument) -> list[Violation]:
    """The document's docks are the scenario's: as many, each exactly where it puts it."""
    expected = doc.scenario.field.dock_positions
    got = doc.docks
    if len(got) != len(expected):
        return [
            Violation(
                "field",
                "docks",
                f"{len(got)} listed, the scenario has {len(expected)} docks",
                len(got),
                len(expected),
            )
        ]
    out = []
    for k, (mine, theirs) in enumerate(zip(got, expected, strict=True)):
        if tuple(mine) != tuple(theirs):
            out.append(
                Violation(
                    "field",
                    "dock" if len(got) == 1 else f"dock {k}",
                    f"at ({mine[0]!r}, {mine[1]!r}), the "
                    f"scenario puts it at ({theirs[0]!r}, {theirs[1]!r})",
                )
            )
        if len(out) >= _SHOWN:
            break
    return out


def _check_generated_field(doc: SolutionDocument, sensors: np.ndarray) -> list[Violation]:
    """A field said to be generated must be the scenario's, bit for bit."""
    expected = generate_field(doc.scenario).sensors
    differ = np.flatnonzero(np.any(sensors != expected, axis=1))
    if not differ.size:
        return []
    i = int(differ[0])
    return [
        Violation(
            "field",
            "sensors",
            f"{differ.size} sensors differ from the field generated from seed "
            f"{doc.scenario.seed} (the document says generated): sensor {i} at "
            f"({float(sensors[i, 0])!r}, {float(sensors[i, 1])!r}), generated at "
            f"({float(expected[i, 0])!r}, {float(expected[i, 1])!r})",
            float(differ.size),
            0.0,
        )
    ]


# -- the clustering -------------------------------------------------------------------


def _check_clustering(doc: SolutionDocument) -> list[Violation]:
    sc = doc.scenario
    out = []
    n = len(doc.sensors)
    ids = Counter(c.id for c in doc.cluster_heads)
    for ch_id, count in ids.items():
        if count > 1:
            out.append(Violation("cluster", f"CH {ch_id}", f"id used by {count} cluster heads"))
    owner_count = np.zeros(n, dtype=int)
    sensors = np.asarray(doc.sensors, dtype=float).reshape(-1, 2)
    for c in doc.cluster_heads:
        where = f"CH {c.id}"
        if not c.members:
            out.append(Violation("cluster", where, "has no member sensors"))
        if len(c.members) > sc.cluster.capacity:
            out.append(
                Violation(
                    "capacity",
                    where,
                    f"{len(c.members)} members, capacity F = {sc.cluster.capacity} (P2.b)",
                    len(c.members),
                    sc.cluster.capacity,
                )
            )
        if not (0 <= c.x <= sc.field.width_m and 0 <= c.y <= sc.field.height_m):
            out.append(Violation("field", where, f"at ({c.x:g}, {c.y:g}) lies outside the area"))
        for s in c.members:
            if not 0 <= s < n:
                out.append(
                    Violation(
                        "cluster",
                        where,
                        f"member sensor {s} does not exist (the document has {n} sensors)",
                    )
                )
                continue
            owner_count[s] += 1
            d = float(np.hypot(sensors[s, 0] - c.x, sensors[s, 1] - c.y))
            out += _beyond(
                "range",
                f"{where}, sensor {s}",
                d,
                sc.cluster.range_m,
                f"distance {d:.3f} m exceeds d_th = {sc.cluster.range_m:g} m (P2.a)",
            )
    missing = [int(i) for i in np.flatnonzero(owner_count == 0)]
    if missing:
        out.append(
            Violation(
                "assignment",
                "sensors",
                f"{len(missing)} sensors are assigned to no CH: {_shown(missing)}",
                float(len(missing)),
                0.0,
            )
        )
    for s in np.flatnonzero(owner_count > 1)[:_SHOWN]:
        out.append(Violation("assignment", f"sensor {s}", f"assigned to {owner_count[s]} CHs"))
    return out


# -- the routes -----------------------------------------------------------------------


def _check_routes(doc: SolutionDocument, timings: dict[int, RouteTiming]) -> list[Violation]:
    sc = doc.scenario
    out = []
    positions = _ch_positions(doc)
    for uav, count in Counter(r.uav for r in doc.routes).items():
        if count > 1:
            out.append(Violation("fleet", f"UAV {uav}", f"flies {count} routes"))
    flying = [r for r in doc.routes if r.chs]
    limit = sc.mission.max_uavs
    if limit is not None and len(flying) > limit:
        out.append(
            Violation(
                "fleet",
                "routes",
                f"{len(flying)} UAVs fly, the fleet limit is {limit}",
                len(flying),
                limit,
            )
        )
    per_dock = sc.mission.max_uavs_per_dock
    if per_dock is not None:
        for k, count in sorted(Counter(r.dock for r in flying).items()):
            if count > per_dock:
                out.append(
                    Violation(
                        "fleet",
                        f"dock {k}",
                        f"{count} UAVs fly from dock {k}, the limit per dock is {per_dock}",
                        count,
                        per_dock,
                    )
                )
    n_docks = sc.field.n_docks
    visits: Counter[int] = Counter()
    deadlines = ch_deadlines_s(doc)
    for i, r in enumerate(doc.routes):
        where = f"route {i} (UAV {r.uav})"
        visits.update(r.chs)
        if not r.chs:
            out.append(Violation("route", where, "visits no CH"))
            continue
        unknown = [c for c in r.chs if c not in positions]
        if unknown:
            out.append(Violation("route", where, f"visits CHs that do not exist: {unknown}"))
            continue
        if not 0 <= r.dock < n_docks:
            out.append(
                Violation(
                    "route",
                    where,
                    f"flies from dock {r.dock}, which does not exist (the scenario has docks "
                    f"0 to {n_docks - 1})",
                    r.dock,
                    n_docks - 1,
                )
            )
            continue
        out += _check_route(doc, r, where, timings[i], positions, deadlines)
    for ch_id, count in visits.items():
        if count > 1:
            out.append(Violation("visit", f"CH {ch_id}", f"visited {count} times (P4.a)", count, 1))
    return out


def _check_route(
    doc: SolutionDocument,
    r: RouteRecord,
    where: str,
    timing: RouteTiming,
    positions: dict[int, tuple[float, float]],
    deadlines: dict[int, float] | None = None,
) -> list[Violation]:
    """Hover radius, deadline, battery and reported times of every stop; return and energy
    (``deadlines``: each CH's, :func:`ch_deadlines_s`)."""
    sc = doc.scenario
    usable = phys.usable_energy_j(sc.uav)
    deadlines = ch_deadlines_s(doc) if deadlines is None else deadlines
    out = _check_leg_speeds(sc, r, where)
    for k, (stop, point) in enumerate(zip(timing.stops, r.hover_points, strict=True)):
        at = f"{where}, stop {k} (CH {stop.ch})"
        offset = _distance(point, positions[stop.ch])
        if not offset <= sc.uav.hover_radius_m + POSITION_TOL_M:
            out.append(
                Violation(
                    "hover",
                    at,
                    f"hovers {offset:.3f} m from its CH, allowed {sc.uav.hover_radius_m:g} m",
                    offset,
                    sc.uav.hover_radius_m,
                )
            )
        deadline = deadlines.get(stop.ch, sc.mission.deadline_s)
        out += _beyond(
            "deadline",
            at,
            stop.completion_s,
            deadline,
            f"collection ends at {stop.completion_s:.3f} s, deadline {deadline:g} s (eq. 11, P1.c)",
        )
        out += _beyond(
            "battery",
            at,
            stop.energy_used_j,
            usable,
            f"{stop.energy_used_j:.1f} J used by the end of this stop, battery allows "
            f"{usable:.1f} J above S_min (P1.b, P4.d)",
        )
        if not _close(r.completion_times_s[k], stop.completion_s):
            out.append(
                _misreport(at, "completion", r.completion_times_s[k], stop.completion_s, "s")
            )
    out += _beyond(
        "mission_time",
        where,
        timing.return_time_s,
        sc.mission.mission_time_s,
        f"back at the dock at {timing.return_time_s:.3f} s, mission time T_F = "
        f"{sc.mission.mission_time_s:g} s",
    )
    out += _beyond(
        "battery",
        where,
        timing.energy_j,
        usable,
        f"mission energy {timing.energy_j:.1f} J, battery allows {usable:.1f} J above S_min (P4.d)",
    )
    if not _close(r.return_time_s, timing.return_time_s):
        out.append(_misreport(where, "return time", r.return_time_s, timing.return_time_s, "s"))
    if not _close(r.energy_j, timing.energy_j):
        out.append(_misreport(where, "energy", r.energy_j, timing.energy_j, "J"))
    return out


def _check_leg_speeds(sc: Scenario, r: RouteRecord, where: str) -> list[Violation]:
    """Each leg's speed: v_u with the paper's fixed profile; else within [v_min, v_max]."""
    out = []
    fixed = sc.uav.speed_profile == "fixed"
    low = sc.uav.speed_mps if fixed else sc.uav.min_speed_mps
    high = sc.uav.speed_mps if fixed else sc.uav.max_speed_mps
    for k, v in enumerate(r.leg_speeds_mps):
        if low * (1 - SPEED_RTOL) <= v <= high * (1 + SPEED_RTOL):
            continue
        allowed = (
            f"the fixed profile flies every leg at v_u = {low:g} m/s"
            if fixed
            else f"allowed {low:g} to {high:g} m/s (P1.e)"
        )
        limit = low if v < low else high
        out.append(
            Violation("speed", f"{where}, leg {k}", f"flies {v:.4f} m/s, {allowed}", v, limit)
        )
    return out


def _misreport(where: str, what: str, reported: float, recomputed: float, unit: str) -> Violation:
    return Violation(
        "report",
        where,
        f"reported {what} {reported!r} {unit}, recomputed {recomputed!r} {unit}",
        reported,
        recomputed,
    )


# -- the routing stage and the unvisited CHs ------------------------------------------


def _check_routing_stage(doc: SolutionDocument, timings: dict[int, RouteTiming]) -> list[Violation]:
    """Every CH visited or listed as unvisited; the routing stage's claims against its routes."""
    info = doc.solver.get("routing")
    ran = info is not None and info.termination is not Termination.NOT_RUN
    if not (ran or doc.routes or doc.unvisited):
        return []  # a clustering-only document
    out = _check_unvisited(doc)
    if info is not None and ran:
        out += _check_stage_claims(doc, info, timings)
    return out


def _check_unvisited(doc: SolutionDocument) -> list[Violation]:
    out = []
    ch_ids = {c.id for c in doc.cluster_heads}
    visited = {c for r in doc.routes for c in r.chs}
    listed = Counter(u.ch for u in doc.unvisited)
    for u in doc.unvisited:
        if u.ch not in ch_ids:
            out.append(
                Violation("unvisited", f"CH {u.ch}", "listed as unvisited but does not exist")
            )
        elif u.ch in visited:
            out.append(Violation("unvisited", f"CH {u.ch}", "listed as unvisited but is visited"))
        if not u.reason.strip():
            out.append(Violation("unvisited", f"CH {u.ch}", "listed as unvisited without a reason"))
    for ch_id, count in listed.items():
        if count > 1:
            out.append(Violation("unvisited", f"CH {ch_id}", f"listed {count} times as unvisited"))
    silent = sorted(ch_ids - visited - set(listed))
    if silent:
        out.append(
            Violation(
                "unvisited",
                "routes",
                f"{len(silent)} CHs neither visited nor listed as unvisited: {_shown(silent)}",
                float(len(silent)),
                0.0,
            )
        )
    return out


def _check_stage_claims(
    doc: SolutionDocument, info: SolveInfo, timings: dict[int, RouteTiming]
) -> list[Violation]:
    """What the routing stage claims (a solution, none, an optimum, its objective and bound)
    against the routes the document holds."""
    out = []
    positions = _ch_positions(doc)
    ch_ids = set(positions)
    visited = {c for r in doc.routes for c in r.chs}
    stage = f"solver.routing ({info.method}: {info.termination.value}, {info.status.value})"
    packets, deadlines = ch_packets(doc), ch_deadlines_s(doc)
    flying = [r for r in doc.routes if r.chs]
    spare_docks = np.asarray(_docks_with_spare_uavs(doc, flying), dtype=float).reshape(-1, 2)

    def alone(c: int, docks: Any = None) -> bool:
        own = None if packets is None else packets[c]
        return _servable_alone(doc, positions[c], own, deadlines[c], docks)

    if not info.has_solution and flying:
        out.append(
            Violation(
                "stage", stage, f"holds no solution, yet the document has {len(flying)} routes"
            )
        )
    if info.has_solution and not flying and ch_ids:
        servable = [c for c in sorted(ch_ids) if alone(c)]
        if servable:
            out.append(
                Violation(
                    "stage",
                    stage,
                    "claims a solution but holds no routes, though these CHs can each be "
                    f"served on their own: {_shown(servable)}",
                )
            )
    limit = doc.scenario.mission.max_uavs
    spare = (limit is None or len(flying) < limit) and len(spare_docks) > 0
    if info.status is SolutionStatus.OPTIMAL and spare and doc.scenario.uav.hover_radius_m == 0:
        left = sorted(c for c in ch_ids - visited if alone(c, spare_docks))
        if left:
            out.append(
                Violation(
                    "stage",
                    stage,
                    "claims an optimum, but a spare UAV could serve these unvisited CHs on "
                    f"their own (P4 serves the most CHs first): {_shown(left)}",
                )
            )
    # With hover points above the CHs the router's routes are the document's, and its
    # objective (the energy level of P4) is their energy; a lower bound cannot exceed it.
    if doc.scenario.uav.hover_radius_m == 0 and info.has_solution and len(timings) == len(flying):
        energy = sum(t.energy_j for t in timings.values())
        if info.objective is not None and not _close(info.objective, energy):
            out.append(
                Violation(
                    "stage",
                    stage,
                    f"objective {info.objective!r} J, the routes' recomputed energy is "
                    f"{energy!r} J",
                    info.objective,
                    energy,
                )
            )
        if info.best_bound is not None and _above(info.best_bound, energy):
            out.append(
                Violation(
                    "stage",
                    stage,
                    f"lower bound {info.best_bound!r} J exceeds the energy of its own routes, "
                    f"{energy!r} J",
                    info.best_bound,
                    energy,
                )
            )
    return out


def _docks_with_spare_uavs(
    doc: SolutionDocument, flying: list[RouteRecord]
) -> tuple[tuple[float, float], ...]:
    """The scenario's docks that may launch one more UAV under the limit per dock."""
    docks = doc.scenario.field.dock_positions
    per_dock = doc.scenario.mission.max_uavs_per_dock
    if per_dock is None:
        return docks
    used = Counter(r.dock for r in flying)
    return tuple(p for k, p in enumerate(docks) if used[k] < per_dock)


def _servable_alone(
    doc: SolutionDocument,
    ch: tuple[float, float],
    packets: int | None = None,
    deadline_s: float | None = None,
    docks: Any = None,
) -> bool:
    """Whether a UAV can fly dock -> above a CH at ch -> dock within every limit, with margin
    (the CH holding ``packets``, default the scenario's, with its deadline, default T_d): at
    v_u with the fixed profile; else at some speed of [v_min, v_max] (a grid of them). The
    dock is the nearest of ``docks`` (default: the scenario's), every limit growing with
    the distance."""
    sc = doc.scenario
    if sc.uav.speed_profile == "fixed":
        speeds = [sc.uav.speed_mps]
    else:
        speeds = list(np.linspace(sc.uav.min_speed_mps, sc.uav.max_speed_mps, 65))
    deadline = sc.mission.deadline_s if deadline_s is None else deadline_s
    at = np.asarray(sc.field.dock_positions if docks is None else docks, dtype=float)
    at = at.reshape(-1, 2)
    if not len(at):
        return False
    if len(at) == 1:
        distance = _distance((float(at[0, 0]), float(at[0, 1])), ch)
    else:
        distance = float(np.hypot(at[:, 0] - ch[0], at[:, 1] - ch[1]).min())
    return any(_lone_trip_fits(sc, distance, float(v), packets, deadline) for v in speeds)


def _lone_trip_fits(
    sc: Scenario,
    distance_m: float,
    speed_mps: float,
    packets: int | None = None,
    deadline_s: float | None = None,
) -> bool:
    deadline_s = sc.mission.deadline_s if deadline_s is None else deadline_s
    leg = phys.flight_time_s(distance_m, speed_mps)
    collect = phys.collection_time_s(0.0, sc, packets)
    energy = phys.energy_j(phys.propulsion_power_w(speed_mps, sc.rotor), 2 * leg)
    energy += phys.energy_j(phys.hover_power_w(sc.rotor), collect)
    margin = 1 - 10 * REL_TOL  # a clear margin: near a limit the router may rightly decline
    return bool(
        leg + collect <= deadline_s * margin
        and 2 * leg + collect <= sc.mission.mission_time_s * margin
        and energy <= phys.usable_energy_j(sc.uav) * margin
    )


# -- the totals -----------------------------------------------------------------------


def _check_totals(doc: SolutionDocument, timings: dict[int, RouteTiming]) -> list[Violation]:
    out = []
    flying = [r for r in doc.routes if r.chs]
    energy = sum(t.energy_j for t in timings.values())
    visited = sum(len(r.chs) for r in flying)
    t = doc.totals
    if len(timings) == len(flying) and not _close(t.energy_j, energy):
        out.append(_misreport("totals", "total energy", t.energy_j, energy, "J"))
    if t.uavs_used != len(flying):
        out.append(
            Violation(
                "report",
                "totals",
                f"reported {t.uavs_used} UAVs used, the routes fly {len(flying)}",
                t.uavs_used,
                len(flying),
            )
        )
    if t.chs_visited != visited:
        out.append(
            Violation(
                "report",
                "totals",
                f"reported {t.chs_visited} CHs visited, the routes visit {visited}",
                t.chs_visited,
                visited,
            )
        )
    packets = ch_packets(doc)
    if packets is None:
        bits = visited * phys.ch_bits(doc.scenario.data)
    else:
        bits = sum(
            phys.ch_bits(doc.scenario.data, packets.get(c, 0)) for r in flying for c in r.chs
        )
    if not _close(t.data_collected_bits, bits):
        out.append(_misreport("totals", "data collected", t.data_collected_bits, bits, "bits"))
    return out


# -- the time-slotted trajectories (P1.d, P1.e) ---------------------------------------


@dataclass(frozen=True)
class TrajectoryReport:
    """The time-slotted trajectories against P1.d (separation) and P1.e (speed per slot)."""

    slots: int
    max_step_m: float
    step_limit_m: float
    min_separation_m: float | None  # None with fewer than two UAVs airborne together
    safety_distance_m: float
    violations: tuple[Violation, ...]

    def summary(self) -> str:
        sep = (
            "no two UAVs airborne together"
            if self.min_separation_m is None
            else f"least separation {self.min_separation_m:.1f} m away from the dock "
            f"(d_safe = {self.safety_distance_m:g} m)"
        )
        verdict = "ok" if not self.violations else f"{len(self.violations)} violations"
        return (
            f"trajectory check over {self.slots} slots: largest move {self.max_step_m:.2f} m "
            f"per slot (v_max delta = {self.step_limit_m:.2f} m), {sep}: {verdict}"
        )


def slot_positions(
    doc: SolutionDocument,
    route_index: int,
    times: np.ndarray,
    timing: RouteTiming | None = None,
    dock: tuple[float, float] | None = None,
) -> np.ndarray:
    """Where a UAV is at the given times: straight legs at v_u, hovering while collecting,
    at its dock before take-off and after landing (``dock``: where the scenario puts the
    route's dock, looked up when not given)."""
    timing = route_timing(doc, route_index) if timing is None else timing
    route = doc.routes[route_index]
    if dock is None:
        dock = route_dock(doc, route)
        if dock is None:
            raise ValueError(f"route {route_index}: dock {route.dock} is not one of the scenario's")
    knots_t = [0.0, route.departure_s]
    knots_p = [dock, dock]
    for stop, point in zip(timing.stops, route.hover_points, strict=True):
        knots_t += [stop.arrival_s, stop.completion_s]
        knots_p += [point, point]
    knots_t.append(timing.return_time_s)
    knots_p.append(dock)
    kt = np.array(knots_t)
    kp = np.array(knots_p, dtype=float)
    return np.column_stack([np.interp(times, kt, kp[:, 0]), np.interp(times, kt, kp[:, 1])])


def check_trajectories(
    doc: SolutionDocument, timings: dict[int, RouteTiming] | None = None
) -> TrajectoryReport:
    """Sample every UAV each slot delta over the mission and check P1.d and P1.e.

    Separation is checked only between UAVs that are both farther than d_safe from their
    own docks: the UAVs of a dock take off from and land at it, which the model treats as a
    point (take-off and landing are not modelled). UAVs of different docks are checked
    alike, each exempt near its own dock only. Routes visiting unknown CHs or flying from
    a dock that does not exist are left out (they are reported by :func:`check_solution`).
    """
    sc = doc.scenario
    if timings is None:
        timings = _timed_routes(doc, _ch_positions(doc), ch_packets(doc))
    delta = sc.data.slot_s
    limit = sc.uav.max_speed_mps * delta
    d_safe = sc.uav.safety_distance_m
    routes = sorted(timings)
    ends = [timings[i].return_time_s for i in routes]
    end = max(ends, default=0.0)
    slots_f = end / delta + 1 if all(math.isfinite(e) for e in ends) else math.inf
    if not routes:
        return TrajectoryReport(1, 0.0, limit, None, d_safe, ())
    if slots_f > MAX_TRAJECTORY_SLOTS:
        shown = f"{slots_f:.3g}" if math.isfinite(slots_f) else "infinitely many"
        refused = Violation(
            "trajectory",
            "routes",
            f"not checked: {len(routes)} UAVs over {shown} slots exceed what the checker "
            f"samples ({MAX_TRAJECTORY_SLOTS} slots)",
        )
        return TrajectoryReport(0, math.nan, limit, None, d_safe, (refused,))
    slots = math.ceil(end / delta - 1e-9) + 1
    # every pair each slot while that is cheap; beyond, a k-d tree per slot finds each
    # UAV's nearest neighbour and the pairs closer than d_safe (the same minima)
    by_tree = slots * len(routes) ** 2 > MAX_TRAJECTORY_PAIR_SLOTS
    sampler = _TrajectorySampler(doc, routes, timings, limit, d_safe, by_tree)
    chunk = max(1, _CHUNK_SAMPLES // len(routes))
    for first in range(0, slots, chunk):
        times = np.arange(first, min(first + chunk, slots)) * delta
        sampler.add(first, times)
    return sampler.report(slots)


class _TrajectorySampler:
    """Running maxima (step per slot) and minima (separation) over chunks of slots."""

    def __init__(
        self,
        doc: SolutionDocument,
        routes: list[int],
        timings: dict[int, RouteTiming],
        step_limit: float,
        d_safe: float,
        by_tree: bool = False,
    ) -> None:
        self.doc = doc
        self.by_tree = by_tree
        self.tree_least = math.inf
        self.tree_pairs: dict[tuple[int, int], tuple[float, int]] = {}  # closer than d_safe
        self.routes = routes
        self.timings = timings
        docks = doc.scenario.field.dock_positions
        self.docks = [docks[doc.routes[i].dock] for i in routes]
        self.dock_xy = np.asarray(self.docks, dtype=float).reshape(-1, 2)  # (U, 2)
        self.step_limit = step_limit
        self.d_safe = d_safe
        u = len(routes)
        self.last: np.ndarray | None = None  # positions at the previous slot, (U, 2)
        self.max_step = np.zeros(u)
        self.max_step_slot = np.zeros(u, dtype=int)
        shape = (0, 0) if by_tree else (u, u)
        self.min_gap = np.full(shape, np.inf)
        self.min_gap_slot = np.zeros(shape, dtype=int)

    def add(self, first: int, times: np.ndarray) -> None:
        paths = np.stack(
            [
                slot_positions(self.doc, i, times, self.timings[i], dock)
                for i, dock in zip(self.routes, self.docks, strict=True)
            ]
        )  # (U, T, 2)
        if self.last is not None:
            paths_with_last = np.concatenate([self.last[:, None, :], paths], axis=1)
            offset = first - 1
        else:
            paths_with_last, offset = paths, first
        moves = np.diff(paths_with_last, axis=1)
        steps = np.hypot(moves[..., 0], moves[..., 1])  # (U, T')
        if steps.shape[1]:
            k = np.argmax(steps, axis=1)
            best = steps[np.arange(len(self.routes)), k]
            better = best > self.max_step
            self.max_step[better] = best[better]
            self.max_step_slot[better] = k[better] + offset
        self.last = paths[:, -1, :]
        dock = self.dock_xy[:, None, :]  # each UAV's own dock
        x, y = paths[..., 0], paths[..., 1]
        away = np.hypot(x - dock[..., 0], y - dock[..., 1]) > max(self.d_safe, POSITION_TOL_M)
        if self.by_tree:
            self._add_by_tree(paths, away, first)
            return
        for a in range(len(self.routes) - 1):
            dx, dy = x[a + 1 :] - x[a], y[a + 1 :] - y[a]
            gaps = dx * dx + dy * dy  # squared, (U - a - 1, T); the root of the least only
            gaps[~(away[a] & away[a + 1 :])] = np.inf
            k = np.argmin(gaps, axis=1)
            least = np.sqrt(gaps[np.arange(gaps.shape[0]), k])
            row = self.min_gap[a, a + 1 :]
            better = least < row
            row[better] = least[better]
            self.min_gap_slot[a, a + 1 :][better] = k[better] + first

    def _add_by_tree(self, paths: np.ndarray, away: np.ndarray, first: int) -> None:
        from scipy.spatial import cKDTree

        for t in range(paths.shape[1]):
            who = np.flatnonzero(away[:, t])
            if len(who) < 2:
                continue
            points = paths[who, t, :]
            tree = cKDTree(points)
            nearest, _ = tree.query(points, k=2)
            self.tree_least = min(self.tree_least, float(nearest[:, 1].min()))
            if self.d_safe <= 0:
                continue
            for i, j in tree.query_pairs(self.d_safe - ABS_TOL):
                a, b = sorted((int(who[i]), int(who[j])))
                gap = float(np.hypot(*(points[i] - points[j])))
                if gap < self.tree_pairs.get((a, b), (math.inf, 0))[0]:
                    self.tree_pairs[(a, b)] = (gap, first + t)

    def _close_pairs(self) -> tuple[float | None, list[tuple[int, int, float, int]]]:
        """The least separation and every pair closer than d_safe (gap, slot)."""
        if self.by_tree:
            least = self.tree_least if math.isfinite(self.tree_least) else None
            pairs = [(a, b, g, k) for (a, b), (g, k) in sorted(self.tree_pairs.items())]
            return least, pairs
        finite = self.min_gap[np.isfinite(self.min_gap)]
        least = float(finite.min()) if finite.size else None
        close = zip(*np.nonzero(self.min_gap < self.d_safe - ABS_TOL), strict=True)
        return least, [
            (int(a), int(b), float(self.min_gap[a, b]), int(self.min_gap_slot[a, b]))
            for a, b in close
        ]

    def report(self, slots: int) -> TrajectoryReport:
        doc = self.doc
        violations = []
        for k, i in enumerate(self.routes):
            if self.max_step[k] > self.step_limit * (1 + REL_TOL) + ABS_TOL:
                violations.append(
                    Violation(
                        "speed",
                        f"route {i} (UAV {doc.routes[i].uav}), slot {self.max_step_slot[k]}",
                        f"moves {self.max_step[k]:.3f} m in one slot, "
                        f"v_max delta = {self.step_limit:.3f} m (P1.e)",
                        float(self.max_step[k]),
                        self.step_limit,
                    )
                )
        least, close = self._close_pairs()
        for a, b, gap, slot in close:
            ua, ub = doc.routes[self.routes[a]].uav, doc.routes[self.routes[b]].uav
            violations.append(
                Violation(
                    "separation",
                    f"UAVs {ua} and {ub}, slot {slot}",
                    f"{gap:.3f} m apart, d_safe = {self.d_safe:g} m (P1.d)",
                    gap,
                    self.d_safe,
                )
            )
        max_step = float(self.max_step.max(initial=0.0))
        return TrajectoryReport(
            slots, max_step, self.step_limit, least, self.d_safe, tuple(violations)
        )
