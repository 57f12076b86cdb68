"""The solution document: one JSON format for everything milp-uav produces.

A document holds the scenario, the sensors, the dock, where the field came from
(generated from the scenario's seed, or given, with a hash, and for a field read from a
file the frame its coordinates map back to), the sensors' own packets and deadlines when
the field has them, the cluster heads with their
members, the UAV routes (ordered CHs, hover points, completion time at each stop,
return time, energy), the CHs left unvisited and why, the totals, and a solve
record per stage (``clustering``, ``routing``). Writing and reading it back gives
an equal document (floats are written with ``repr``, which round-trips exactly).
The format is described in the README; :mod:`milp_uav.check` verifies a document
against its scenario, trusting none of the reported numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import DocumentError, ScenarioError
from milp_uav.field import FieldFrame, generate_field
from milp_uav.io import parse_json, read_text_file, write_text_atomic
from milp_uav.result import SolveInfo
from milp_uav.scenario import Scenario

FORMAT_NAME = "milp-uav-solution"
FORMAT_VERSION = 4
# Version 1 had no "field" record; every version-1 document's field was generated from
# the scenario's seed, so it is read as such (and checked against the regeneration).
# Version 3 added a route's "departure_s"; older documents' UAVs all leave at time 0.
# Version 4 added the sensors' own "sensor_packets" and "sensor_deadlines_s", the field's
# "frame" and a route's "leg_speeds_mps" (older documents fly every leg at v_u); a
# document without any of them is still written as version 3, so that an older milp-uav
# reads every document of a generated field flown at fixed speed.
SUPPORTED_VERSIONS = (1, 2, 3, 4)
FIELD_SOURCES = ("generated", "given")
STAGES = ("field", "clustering", "routing")


def field_sha256(
    sensors: NDArray[np.float64],
    dock: tuple[float, float],
    packets: Any = None,
    deadlines_s: Any = None,
) -> str:
    """SHA-256 of a field: the sensors' (x, y), then the dock's, as little-endian float64;
    then, when the field has them, the sensors' packets (int64) and deadlines (float64)."""
    data = np.ascontiguousarray(np.asarray(sensors, dtype="<f8").reshape(-1, 2)).tobytes()
    data += np.asarray(dock, dtype="<f8").tobytes()
    if packets is not None:
        data += b"packets" + np.ascontiguousarray(np.asarray(packets, dtype="<i8")).tobytes()
    if deadlines_s is not None:
        data += b"deadlines" + np.ascontiguousarray(np.asarray(deadlines_s, dtype="<f8")).tobytes()
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class FieldOrigin:
    """Where a document's sensor field came from.

    ``"generated"``: drawn from the scenario and its seed (:func:`milp_uav.field.generate_field`);
    the checker regenerates it and requires the same positions bit for bit. ``"given"``:
    supplied from elsewhere, not regenerable; the checker verifies ``sha256``
    (:func:`field_sha256`) instead. Both carry the hash of the sensors and the dock.
    """

    source: str
    sha256: str


@dataclass(frozen=True)
class ClusterHead:
    """A cluster head on the ground at (x, y), with the indices of its member sensors."""

    id: int
    x: float
    y: float
    members: tuple[int, ...]


@dataclass(frozen=True)
class RouteRecord:
    """One UAV's mission: dock -> CHs in order -> dock.

    ``hover_points[i]`` is where the UAV hovers (at altitude H) to collect ``chs[i]``;
    ``completion_times_s[i]`` is when that collection ends, counted from the mission
    start; ``return_time_s`` is the landing time at the dock; ``energy_j`` the energy
    of the whole mission (eq. 17). ``departure_s`` is the take-off time: a UAV may wait on
    the ground (no energy) to keep d_safe from the others (P1.d). ``leg_speeds_mps`` is the
    speed of each leg (dock -> first CH, ..., last CH -> dock) when speeds are decisions
    (``uav.speed_profile = 'optimal'``); empty: every leg at the cruise speed v_u.
    """

    uav: int
    chs: tuple[int, ...]
    hover_points: tuple[tuple[float, float], ...]
    completion_times_s: tuple[float, ...]
    return_time_s: float
    energy_j: float
    departure_s: float = 0.0
    leg_speeds_mps: tuple[float, ...] = ()
    dock: int = 0  # index into the scenario's field.dock_positions


@dataclass(frozen=True)
class Unvisited:
    """A CH no UAV collects, and why (for example 'deadline: unreachable in time')."""

    ch: int
    reason: str


@dataclass(frozen=True)
class Totals:
    energy_j: float
    uavs_used: int
    chs_visited: int
    data_collected_bits: float


@dataclass(frozen=True, eq=False)
class SolutionDocument:
    """Everything one run produced; see the module docstring and the README."""

    scenario: Scenario
    sensors: NDArray[np.float64]
    dock: tuple[float, float]
    cluster_heads: tuple[ClusterHead, ...]
    routes: tuple[RouteRecord, ...] = ()
    unvisited: tuple[Unvisited, ...] = ()
    totals: Totals = field(default_factory=lambda: Totals(0.0, 0, 0, 0.0))
    solver: dict[str, SolveInfo] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    field_origin: FieldOrigin | None = None  # None: a given field, hashed now
    # per sensor, from a user's file: whole packets of S_p, and deadlines in s (None: none)
    sensor_packets: NDArray[np.int64] | None = None
    sensor_deadlines_s: NDArray[np.float64] | None = None
    frame: FieldFrame | None = None  # how local metres map back to the file's coordinates

    def __post_init__(self) -> None:
        if self.field_origin is None:
            origin = FieldOrigin("given", self.field_hash())
            object.__setattr__(self, "field_origin", origin)

    def field_hash(self) -> str:
        """The SHA-256 of this document's field (:func:`field_sha256`)."""
        return field_sha256(self.sensors, self.dock, self.sensor_packets, self.sensor_deadlines_s)

    @property
    def origin(self) -> FieldOrigin:
        """The field's origin (always set after construction)."""
        assert self.field_origin is not None
        return self.field_origin

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SolutionDocument) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    # -- building --------------------------------------------------------------------------

    @classmethod
    def build(
        cls,
        scenario: Scenario,
        sensors: NDArray[np.float64],
        cluster_heads: tuple[ClusterHead, ...] | list[ClusterHead],
        routes: tuple[RouteRecord, ...] | list[RouteRecord] = (),
        unvisited: tuple[Unvisited, ...] | list[Unvisited] = (),
        solver: dict[str, SolveInfo] | None = None,
        notes: tuple[str, ...] | list[str] = (),
        field_source: str | None = None,
        sensor_packets: NDArray[np.int64] | None = None,
        sensor_deadlines_s: NDArray[np.float64] | None = None,
        frame: FieldFrame | None = None,
    ) -> SolutionDocument:
        """A document whose totals are summed from the routes given.

        ``field_source`` says where the sensors came from ("generated" from the scenario's
        seed, or "given"); None: "generated" if they equal the scenario's generated field
        bit for bit, else "given". ``sensor_packets`` and ``sensor_deadlines_s``: the
        sensors' own data (a CH then holds its members' packets, and has the least of their
        deadlines); ``frame``: where the field's coordinates came from.
        """
        routes = tuple(routes)
        sensors = np.asarray(sensors, dtype=float)
        dock = scenario.field.dock
        if field_source is None:
            field_source = "generated" if _is_generated_field(scenario, sensors) else "given"
        if field_source not in FIELD_SOURCES:
            raise ValueError(f"field_source {field_source!r} not understood; use {FIELD_SOURCES}")
        visited = sum(len(r.chs) for r in routes)
        if sensor_packets is None:
            bits = visited * scenario.data.ch_bits
        else:
            members = {c.id: c.members for c in cluster_heads}
            packets = sum(
                int(sensor_packets[list(members.get(c, ()))].sum()) for r in routes for c in r.chs
            )
            bits = packets * scenario.data.packet_bits
        totals = Totals(
            energy_j=float(sum(r.energy_j for r in routes)),
            uavs_used=sum(1 for r in routes if r.chs),
            chs_visited=visited,
            data_collected_bits=float(bits),
        )
        return cls(
            scenario=scenario,
            sensors=sensors,
            dock=dock,
            cluster_heads=tuple(cluster_heads),
            routes=routes,
            unvisited=tuple(unvisited),
            totals=totals,
            solver=dict(solver or {}),
            notes=tuple(notes),
            field_origin=FieldOrigin(
                field_source, field_sha256(sensors, dock, sensor_packets, sensor_deadlines_s)
            ),
            sensor_packets=sensor_packets,
            sensor_deadlines_s=sensor_deadlines_s,
            frame=frame,
        )

    # -- JSON ------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        field_record: dict[str, Any] = {"source": self.origin.source, "sha256": self.origin.sha256}
        extra: dict[str, Any] = {}
        if self.frame is not None:
            field_record["frame"] = self.frame.to_dict()
        if self.sensor_packets is not None:
            extra["sensor_packets"] = [int(p) for p in self.sensor_packets]
        if self.sensor_deadlines_s is not None:
            extra["sensor_deadlines_s"] = [float(d) for d in self.sensor_deadlines_s]
        with_speeds = any(r.leg_speeds_mps for r in self.routes)
        version = FORMAT_VERSION if extra or self.frame is not None or with_speeds else 3
        return {
            "format": FORMAT_NAME,
            "version": version,
            "scenario": self.scenario.to_dict(),
            "dock": list(self.dock),
            "field": field_record,
            "sensors": [[float(x), float(y)] for x, y in np.asarray(self.sensors)],
            **extra,
            "cluster_heads": [
                {"id": c.id, "x": c.x, "y": c.y, "members": list(c.members)}
                for c in self.cluster_heads
            ],
            "routes": [
                {
                    "uav": r.uav,
                    "departure_s": r.departure_s,
                    "chs": list(r.chs),
                    "hover_points": [list(p) for p in r.hover_points],
                    "completion_times_s": list(r.completion_times_s),
                    "return_time_s": r.return_time_s,
                    "energy_j": r.energy_j,
                    **({"leg_speeds_mps": list(r.leg_speeds_mps)} if r.leg_speeds_mps else {}),
                }
                for r in self.routes
            ],
            "unvisited": [{"ch": u.ch, "reason": u.reason} for u in self.unvisited],
            "totals": {
                "energy_j": self.totals.energy_j,
                "uavs_used": self.totals.uavs_used,
                "chs_visited": self.totals.chs_visited,
                "data_collected_bits": self.totals.data_collected_bits,
            },
            "solver": {stage: info.to_dict() for stage, info in self.solver.items()},
            "notes": list(self.notes),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)

    def write(self, path: str | Path) -> Path:
        """Write the document atomically (a temporary file, then a rename)."""
        return write_text_atomic(path, self.to_json() + "\n")

    @classmethod
    def from_dict(cls, data: Any) -> SolutionDocument:
        """Read a document from parsed JSON; structural errors name the offending key.

        Unknown keys are refused (a misspelt key would otherwise be silently ignored).
        """
        d = _Reader(data, "document")
        version = _read_format(d)
        d.only(
            "format", "version", "scenario", "dock", "field", "sensors", "cluster_heads",
            "routes", "unvisited", "totals", "solver", "notes", "sensor_packets",
            "sensor_deadlines_s",
        )  # fmt: skip
        try:
            scenario = Scenario.from_dict(d.get("scenario", dict))
        except ScenarioError as err:
            raise DocumentError(f"scenario: {err}") from None
        except (OverflowError, ValueError) as err:  # e.g. an integer beyond the float range
            raise DocumentError(f"scenario: a value out of range: {err}") from None
        sensors = np.array(
            [d.point(p, f"sensors[{i}]") for i, p in enumerate(d.get("sensors", list))]
        )
        sensors = sensors.reshape(-1, 2).astype(float)
        dock = d.point(d.get("dock", list), "dock")
        heads = []
        for i, raw in enumerate(d.get("cluster_heads", list)):
            c = _Reader(raw, f"cluster_heads[{i}]")
            c.only("id", "x", "y", "members")
            members = tuple(c.int_list("members"))
            heads.append(ClusterHead(c.get("id", int), c.number("x"), c.number("y"), members))
        routes = [
            _read_route(raw, f"routes[{i}]")
            for i, raw in enumerate(d.get("routes", list, required=False) or [])
        ]
        unvisited = []
        for i, raw in enumerate(d.get("unvisited", list, required=False) or []):
            u = _Reader(raw, f"unvisited[{i}]")
            u.only("ch", "reason")
            unvisited.append(Unvisited(u.get("ch", int), u.get("reason", str)))
        t = _Reader(d.get("totals", dict), "totals")
        t.only("energy_j", "uavs_used", "chs_visited", "data_collected_bits")
        totals = Totals(
            t.number("energy_j"),
            t.get("uavs_used", int),
            t.get("chs_visited", int),
            t.number("data_collected_bits"),
        )
        solver = {}
        for stage, info in (d.get("solver", dict, required=False) or {}).items():
            if stage not in STAGES:  # a misspelt stage would escape the checks on its claims
                raise DocumentError(
                    f"solver.{stage:.60}: unknown stage (the stages are {', '.join(STAGES)})"
                )
            solver[stage] = SolveInfo.from_dict(info, f"solver.{stage}")
        notes = tuple(str(n) for n in d.get("notes", list, required=False) or [])
        frame = None
        if version == 1 and "field" not in d.data:
            origin = FieldOrigin("generated", field_sha256(sensors, dock))
        else:
            origin, frame = _read_field_origin(d.get("field", dict))
        packets, deadlines = _read_sensor_data(d, len(sensors))
        return cls(
            scenario,
            sensors,
            dock,
            tuple(heads),
            tuple(routes),
            tuple(unvisited),
            totals,
            solver,
            notes,
            origin,
            sensor_packets=packets,
            sensor_deadlines_s=deadlines,
            frame=frame,
        )

    @classmethod
    def from_json(cls, text: str, *, source: str = "<json>") -> SolutionDocument:
        data = parse_json(text, source, error=DocumentError)
        try:
            return cls.from_dict(data)
        except DocumentError as err:
            raise DocumentError(f"{source}: {err}") from None

    @classmethod
    def read(cls, path: str | Path) -> SolutionDocument:
        path = Path(path)
        text = read_text_file(path, error=DocumentError)
        return cls.from_json(text, source=str(path))


def _is_generated_field(scenario: Scenario, sensors: NDArray[np.float64]) -> bool:
    """True when the sensors are, bit for bit, the field generated from the scenario's seed."""
    if sensors.shape != (scenario.field.n_sensors, 2):
        return False
    return bool(np.array_equal(generate_field(scenario).sensors, sensors))


def _read_format(d: _Reader) -> int:
    """Check ``format`` and ``version``; return the version."""
    fmt = d.get("format", str, required=False)
    if fmt is None:
        raise DocumentError(f"format: missing (a solution document has format '{FORMAT_NAME}')")
    if fmt != FORMAT_NAME:
        raise DocumentError(f"format: expected '{FORMAT_NAME}', got {fmt!r:.60}")
    version = d.get("version", int, required=False)
    supported = ", ".join(str(v) for v in SUPPORTED_VERSIONS)
    if version is None:
        raise DocumentError(f"version: missing (this milp-uav reads versions {supported})")
    if version > FORMAT_VERSION:
        raise DocumentError(
            f"version: {version} is newer than this milp-uav reads (versions {supported})"
        )
    if version not in SUPPORTED_VERSIONS:
        raise DocumentError(f"version: {version} is not a version of the format ({supported})")
    return int(version)


def _read_sensor_data(
    d: _Reader, n_sensors: int
) -> tuple[NDArray[np.int64] | None, NDArray[np.float64] | None]:
    """The optional per-sensor packets and deadlines, one per sensor."""
    packets = deadlines = None
    if "sensor_packets" in d.data:
        values = d.int_list("sensor_packets")
        bad = next((i for i, p in enumerate(values) if not 0 <= p <= 10**12), None)
        if bad is not None:
            raise DocumentError(f"sensor_packets[{bad}]: must be 0 to 10**12, got {values[bad]}")
        packets = np.array(values, dtype=np.int64)
    if "sensor_deadlines_s" in d.data:
        times = d.number_list("sensor_deadlines_s")
        bad = next((i for i, t in enumerate(times) if not t > 0), None)
        if bad is not None:
            raise DocumentError(f"sensor_deadlines_s[{bad}]: must be > 0, got {times[bad]!r}")
        deadlines = np.array(times, dtype=float)
    for key, given in (("sensor_packets", packets), ("sensor_deadlines_s", deadlines)):
        if given is not None and len(given) != n_sensors:
            raise DocumentError(
                f"{key}: {len(given)} entries, one per sensor expected ({n_sensors})"
            )
    return packets, deadlines


def _read_field_origin(raw: Any) -> tuple[FieldOrigin, FieldFrame | None]:
    f = _Reader(raw, "field")
    f.only("source", "sha256", "frame")
    source = f.get("source", str)
    if source not in FIELD_SOURCES:
        raise DocumentError(f"field.source: expected 'generated' or 'given', got {source!r:.60}")
    sha = f.get("sha256", str)
    if len(sha) != 64 or any(ch not in "0123456789abcdef" for ch in sha):
        raise DocumentError(f"field.sha256: expected 64 lower-case hex digits, got {sha!r:.70}")
    frame = None
    if "frame" in f.data:
        r = _Reader(f.get("frame", dict), "field.frame")
        r.only("shift_m", "proj")
        proj = r.get("proj", str, required=False) if r.data.get("proj") is not None else None
        if "proj" not in r.data:
            raise DocumentError("field.frame: missing key 'proj' (null for a metric field)")
        frame = FieldFrame(r.point(r.get("shift_m", list), "field.frame.shift_m"), proj)
    return FieldOrigin(source, sha), frame


def _read_route(raw: Any, where: str) -> RouteRecord:
    r = _Reader(raw, where)
    r.only(
        "uav", "departure_s", "chs", "hover_points", "completion_times_s", "return_time_s",
        "energy_j", "leg_speeds_mps",
    )  # fmt: skip
    chs = tuple(r.int_list("chs"))
    points = tuple(
        r.point(p, f"{where}.hover_points[{k}]") for k, p in enumerate(r.get("hover_points", list))
    )
    times = tuple(r.number_list("completion_times_s"))
    if not (len(points) == len(chs) == len(times)):
        raise DocumentError(
            f"{where}: chs, hover_points and completion_times_s must have one "
            f"entry per stop (got {len(chs)}, {len(points)}, {len(times)})"
        )
    departure = r.number("departure_s") if "departure_s" in r.data else 0.0
    if not departure >= 0:
        raise DocumentError(f"{where}.departure_s: must be at least 0, got {departure!r}")
    speeds = tuple(r.number_list("leg_speeds_mps")) if "leg_speeds_mps" in r.data else ()
    if speeds and len(speeds) != len(chs) + 1:
        raise DocumentError(
            f"{where}.leg_speeds_mps: needs one speed per leg ({len(chs) + 1} for "
            f"{len(chs)} stops), got {len(speeds)}"
        )
    if any(not (math.isfinite(v) and v > 0) for v in speeds):
        raise DocumentError(f"{where}.leg_speeds_mps: every speed must be a number > 0")
    return RouteRecord(
        r.get("uav", int),
        chs,
        points,
        times,
        r.number("return_time_s"),
        r.number("energy_j"),
        departure,
        speeds,
    )


class _Reader:
    """Typed access to a JSON object, with errors that name the key."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise DocumentError(f"{where}: expected an object, got {type(data).__name__}")
        self.data = data
        self.where = where

    def get(self, key: str, kind: type, *, required: bool = True) -> Any:
        if key not in self.data:
            if required:
                raise DocumentError(f"{self.where}: missing key '{key}'")
            return None
        value = self.data[key]
        ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
        if not ok:
            raise DocumentError(f"{self._at(key)}: expected {kind.__name__}, got {value!r:.60}")
        return value

    def only(self, *keys: str) -> None:
        """Refuse keys other than these."""
        unknown = [k for k in self.data if k not in keys]
        if unknown:
            raise DocumentError(f"unknown key '{self._at(str(unknown[0])):.80}'")

    def number(self, key: str) -> float:
        return _number(self.data.get(key, _MISSING), self._at(key))

    def number_list(self, key: str) -> list[float]:
        return [_number(x, f"{self._at(key)}[{i}]") for i, x in enumerate(self.get(key, list))]

    def int_list(self, key: str) -> list[int]:
        out = []
        for i, x in enumerate(self.get(key, list)):
            if isinstance(x, bool) or not isinstance(x, int):
                raise DocumentError(f"{self._at(key)}[{i}]: expected an integer, got {x!r:.60}")
            out.append(x)
        return out

    def point(self, value: Any, where: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise DocumentError(f"{where}: expected [x, y], got {value!r:.60}")
        return (_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]"))

    def _at(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where != "document" else key


_MISSING = object()


def _number(value: Any, where: str) -> float:
    if value is _MISSING:
        raise DocumentError(f"{where}: missing")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DocumentError(f"{where}: expected a number, got {value!r:.60}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the range of a float
        value = math.inf
    if not math.isfinite(value):
        raise DocumentError(f"{where}: must be finite, got {value!r}")
    return value
