"""Users' own sensor fields: a CSV of x, y in metres, or GeoJSON points in lon/lat.

CSV: a header naming the columns, then one sensor a line; lines starting with ``#`` and
blank lines are skipped. Columns: ``x`` and ``y`` (or ``x_m`` and ``y_m``) in metres;
optional ``packets``, the sensor's data volume as a whole number of packets of the
scenario's packet size S_p (``data.packet_size_kbyte``), so that the volume stays in the
unit eqs. 9-10 count; optional ``deadline_s``, the sensor's deadline in seconds from the
mission start (a blank cell: the scenario's T_d).

GeoJSON (RFC 7946): a FeatureCollection of Point features, or a MultiPoint geometry, in
longitude/latitude on WGS84; a third coordinate (altitude) is ignored. Features may carry
``packets`` and ``deadline_s`` properties (others are ignored). An old-style ``crs`` member
naming anything but WGS84 is refused. The points are projected by an azimuthal
equidistant projection on WGS84 centred on their centroid, with pyproj: distances from
the centre are exact, and between any two points within a relative 2e-8 of the geodesic
on a 5 km field, 2e-6 on a 50 km one (measured on 60 random points near Paris).

The field's area is the points' bounding box, shifted to start at (0, 0); a side shorter
than ``MIN_SIDE_M`` (all points on one line, or one point) is widened to it, the points
centred. The shift and the projection are kept in the field's :class:`FieldFrame`, so
that a plan can be written back in the file's coordinates. The dock is the scenario's, if
it was set and lies in the box (in the file's metres for a CSV, in the shifted local frame
for GeoJSON), or the ``dock_lonlat`` given for a GeoJSON file; else the box's centre.
Several docks: the scenario's ``field.docks`` (in the same frames; each must lie in the
box, else the reading stops at the first that does not), a ``field.dock_grid_m`` grid laid
over the box, or several ``dock_lonlat`` for a GeoJSON file (each in the box).
The scenario's ``field`` group is replaced by the file's: n_sensors, width, height, docks.

Every bad input is one :class:`~milp_uav.errors.InputError` naming the file and the line
(CSV) or the feature index (GeoJSON).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.field import FieldFrame, SensorField
from milp_uav.io import parse_json, read_text_file
from milp_uav.scenario import MAX_SENSORS, MAX_SIDE_M, Scenario

MIN_SIDE_M = 1.0  # the least side of a field's area: a field on one line or at one point
MAX_PACKETS = 10**12  # per sensor, as data.packets_per_ch
CH_DATA_RULES = ("members", "scenario")  # a CH's packets / deadline: from its members, or T_d, Q_c
CSV_SUFFIXES = (".csv",)
GEOJSON_SUFFIXES = (".geojson", ".json")
_CSV_COLUMNS = {"x": "x", "x_m": "x", "y": "y", "y_m": "y"}
_OPTIONAL = ("packets", "deadline_s")
# old-style (2008) names of WGS84 longitude/latitude; RFC 7946 removed the member
_WGS84_NAMES = frozenset(
    {
        "urn:ogc:def:crs:ogc:1.3:crs84",
        "urn:ogc:def:crs:ogc::crs84",
        "crs84",
        "epsg:4326",
        "urn:ogc:def:crs:epsg::4326",
        "urn:ogc:def:crs:epsg:6.6:4326",
    }
)


@dataclass(frozen=True)
class SensorFile:
    """A field read from a file: the scenario with the file's field group, the field, and
    what the reading decided (for the summary and the document's notes)."""

    scenario: Scenario
    field: SensorField
    notes: tuple[str, ...]


@dataclass(frozen=True)
class _Points:
    """What a file holds: positions (metres, or lon/lat degrees) and per-sensor data."""

    xy: NDArray[np.float64]
    packets: NDArray[np.int64] | None
    deadlines_s: NDArray[np.float64] | None  # NaN: the scenario's deadline


def read_sensor_file(
    path: str | Path,
    scenario: Scenario,
    *,
    dock_lonlat: tuple[float, float] | Sequence[tuple[float, float]] | None = None,
    ch_data: str = "members",
    ch_deadline: str = "members",
) -> SensorFile:
    """The field of a CSV (``.csv``) or GeoJSON (``.geojson``, ``.json``) file.

    ``ch_data`` "members": a CH's data volume is the sum of its members' packets when the
    file has them; "scenario": every CH holds ``data.packets_per_ch`` (the column is
    ignored). ``ch_deadline`` likewise for the least of the members' deadlines against T_d.
    ``dock_lonlat``: for a GeoJSON file, one dock (lon, lat) or a list of them, in degrees.
    """
    for name, value in (("ch_data", ch_data), ("ch_deadline", ch_deadline)):
        if value not in CH_DATA_RULES:
            raise InputError(f"{name} {value!r}: use one of {', '.join(CH_DATA_RULES)}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CSV_SUFFIXES + GEOJSON_SUFFIXES:
        raise InputError(
            f"{path}: a sensor file ends in .csv (x, y in m) or .geojson / .json (lon/lat)"
        )
    text = read_text_file(path, kind="sensor file")
    geo = suffix in GEOJSON_SUFFIXES
    lonlats = _lonlat_list(dock_lonlat)
    if lonlats is not None and not geo:
        raise InputError(
            f"--dock-lonlat: {path} is a CSV in metres; set field.dock_x_m/dock_y_m "
            "(or field.docks)"
        )
    points = _read_geojson(text, str(path)) if geo else _read_csv(text, str(path))
    notes: list[str] = []
    proj = None
    xy = points.xy
    if geo:
        xy, proj = _project(points.xy)
        notes.append(f"lon/lat projected to metres by {proj}")
    shift, side = _box(xy, str(path))
    local = np.clip(xy - shift, 0.0, side)
    local.setflags(write=False)
    frame = FieldFrame((float(shift[0]), float(shift[1])), proj)
    docks, dock_note = _docks(scenario, frame, side, lonlats, str(path))
    if dock_note:
        notes.append(dock_note)
    f = scenario.field
    grid = f.dock_grid_m is not None and lonlats is None
    effective = _with_field(scenario, len(local), side, docks, grid)
    if grid:  # laid over the file's box
        docks = effective.field.dock_positions
    where = (
        f"dock at ({docks[0][0]:.6g}, {docks[0][1]:.6g})"
        if len(docks) == 1
        else f"{len(docks)} docks"
    )
    notes.insert(
        0,
        f"field from {path}: {len(local)} sensors (the scenario's n_sensors = {f.n_sensors} "
        f"is replaced), area {side[0]:.6g} x {side[1]:.6g} m, {where}",
    )
    packets = points.packets if ch_data == "members" else None
    deadlines = _deadlines(points.deadlines_s, scenario) if ch_deadline == "members" else None
    notes += _data_notes(points, packets, deadlines, scenario)
    field = SensorField(
        local, float(side[0]), float(side[1]), docks, packets, deadlines, frame, str(path)
    )
    return SensorFile(effective, field, tuple(notes))


def _with_field(
    scenario: Scenario,
    n_sensors: int,
    side: NDArray[np.float64],
    docks: tuple[tuple[float, float], ...],
    grid: bool,
) -> Scenario:
    """The scenario with the file's field group: its size, its area and its docks (one as
    dock_x_m/dock_y_m, several as docks, or the scenario's grid laid over the box)."""
    data = scenario.to_dict()
    group = {
        k: v
        for k, v in data["field"].items()
        if k not in ("dock_x_m", "dock_y_m", "docks", "dock_grid_m")
    }
    group.update(n_sensors=n_sensors, width_m=float(side[0]), height_m=float(side[1]))
    if grid:
        group["dock_grid_m"] = scenario.field.dock_grid_m
    elif len(docks) == 1:
        group.update(dock_x_m=docks[0][0], dock_y_m=docks[0][1])
    else:
        group["docks"] = [list(p) for p in docks]
    data["field"] = group
    return Scenario.from_dict(data)


def _lonlat_list(
    dock_lonlat: tuple[float, float] | Sequence[tuple[float, float]] | None,
) -> list[tuple[float, float]] | None:
    """One (lon, lat) or a list of them, as a list (None: none given)."""
    if dock_lonlat is None:
        return None
    values: list[Any] = list(dock_lonlat)
    if len(values) == 2 and all(isinstance(v, int | float) for v in values):
        values = [values]  # one (lon, lat)
    if not values:
        raise InputError("--dock-lonlat: no dock given")
    return [(float(p[0]), float(p[1])) for p in values]


def _deadlines(
    values: NDArray[np.float64] | None, scenario: Scenario
) -> NDArray[np.float64] | None:
    if values is None:
        return None
    return np.where(np.isnan(values), scenario.mission.deadline_s, values)


def _data_notes(
    points: _Points,
    packets: NDArray[np.int64] | None,
    deadlines: NDArray[np.float64] | None,
    scenario: Scenario,
) -> list[str]:
    notes = []
    if packets is not None:
        notes.append(
            f"a CH's data: the sum of its members' packets ({int(packets.sum())} packets of "
            f"{scenario.data.packet_size_kbyte:g} KByte in all)"
        )
    elif points.packets is not None:
        notes.append(
            f"the file's packets are ignored: every CH holds Q_c = "
            f"{scenario.data.packets_per_ch} packets"
        )
    if deadlines is not None:
        notes.append(
            f"a CH's deadline: the least of its members' ({deadlines.min():g} to "
            f"{deadlines.max():g} s; a sensor without one has T_d = "
            f"{scenario.mission.deadline_s:g} s)"
        )
    elif points.deadlines_s is not None:
        notes.append(
            "the file's deadlines are ignored: every CH has T_d = "
            f"{scenario.mission.deadline_s:g} s"
        )
    return notes


# -- the area and the dock --------------------------------------------------------------------


def _box(xy: NDArray[np.float64], source: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The shift that puts the bounding box at (0, 0) and the box's sides (at least
    MIN_SIDE_M, the points centred on a widened side)."""
    low, high = xy.min(axis=0), xy.max(axis=0)
    span = high - low
    if not np.all(np.isfinite(span)) or np.any(span > MAX_SIDE_M):
        raise InputError(
            f"{source}: the sensors span {span[0]:.4g} x {span[1]:.4g} m; a side of the "
            f"field may be at most {MAX_SIDE_M:g} m"
        )
    side = np.maximum(span, MIN_SIDE_M)
    return low - (side - span) / 2, side


def _docks(
    scenario: Scenario,
    frame: FieldFrame,
    side: NDArray[np.float64],
    lonlats: list[tuple[float, float]] | None,
    source: str,
) -> tuple[tuple[tuple[float, float], ...], str]:
    """The docks in the local frame and a note on where they came from ("" for none); a
    grid of the scenario's is laid over the box by the caller (the centre stands in)."""
    if lonlats is not None:
        docks = []
        for lon, lat in lonlats:
            _check_lonlat(lon, lat, "--dock-lonlat")
            assert frame.proj is not None
            xy = _to_projected(np.array([[lon, lat]]), frame.proj)[0] - np.asarray(frame.shift_m)
            x, y = float(xy[0]), float(xy[1])
            if not (0.0 <= x <= side[0] and 0.0 <= y <= side[1]):
                raise InputError(
                    f"--dock-lonlat {lon:g},{lat:g}: lies outside the sensors' box in {source} "
                    f"({x:.1f}, {y:.1f}) m in its {side[0]:.6g} x {side[1]:.6g} m frame"
                )
            docks.append((x, y))
        shown = ", ".join(f"({lon:g}, {lat:g})" for lon, lat in lonlats[:8])
        many = "s" if len(lonlats) > 1 else ""
        return tuple(docks), f"dock{many} at lon/lat {shown} (--dock-lonlat)"
    f = scenario.field
    if f.docks:
        offset = (0.0, 0.0) if frame.proj is not None else frame.shift_m
        local = tuple((x - offset[0], y - offset[1]) for x, y in f.docks)
        for k, (x, y) in enumerate(local):
            if not (0.0 <= x <= side[0] and 0.0 <= y <= side[1]):
                raise InputError(
                    f"field.docks[{k}] ({f.docks[k][0]:g}, {f.docks[k][1]:g}): lies outside the "
                    f"sensors' box in {source} ({x:.1f}, {y:.1f}) m in its {side[0]:.6g} x "
                    f"{side[1]:.6g} m frame; move or drop that dock"
                )
        return local, ""
    dock, note = _one_dock(scenario, frame, side)
    return (dock,), note


def _one_dock(
    scenario: Scenario, frame: FieldFrame, side: NDArray[np.float64]
) -> tuple[tuple[float, float], str]:
    """The scenario's one dock in the local frame if it lies in the box, else the centre."""
    centre = (float(side[0] / 2), float(side[1] / 2))
    f = scenario.field
    if f.dock_x_m is None and f.dock_y_m is None:
        return centre, ""
    offset = (0.0, 0.0) if frame.proj is not None else frame.shift_m
    x = centre[0] if f.dock_x_m is None else f.dock_x_m - offset[0]
    y = centre[1] if f.dock_y_m is None else f.dock_y_m - offset[1]
    if 0.0 <= x <= side[0] and 0.0 <= y <= side[1]:
        return (float(x), float(y)), ""
    return centre, (
        f"the scenario's dock ({f.dock_x_m}, {f.dock_y_m}) lies outside the sensors' box: "
        "the dock is the box's centre"
    )


# -- the projection ---------------------------------------------------------------------------


def _project(lonlat: NDArray[np.float64]) -> tuple[NDArray[np.float64], str]:
    """Points in metres of an azimuthal equidistant projection centred on their centroid,
    and its PROJ string."""
    lon, lat = np.radians(lonlat[:, 0]), np.radians(lonlat[:, 1])
    # the centroid of the unit vectors: right across the antimeridian too
    mean = np.array(
        [
            np.mean(np.cos(lat) * np.cos(lon)),
            np.mean(np.cos(lat) * np.sin(lon)),
            np.mean(np.sin(lat)),
        ]
    )
    lat0 = float(np.degrees(math.atan2(mean[2], math.hypot(mean[0], mean[1]))))
    lon0 = float(np.degrees(math.atan2(mean[1], mean[0])))
    proj = f"+proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +datum=WGS84 +units=m +no_defs +type=crs"
    return _to_projected(lonlat, proj), proj


def _to_projected(lonlat: NDArray[np.float64], proj: str) -> NDArray[np.float64]:
    from pyproj import Transformer

    forward = Transformer.from_crs("EPSG:4326", proj, always_xy=True)
    x, y = forward.transform(lonlat[:, 0], lonlat[:, 1])
    return np.column_stack([x, y]).astype(float)


def _check_lonlat(lon: float, lat: float, where: str) -> None:
    if not -180.0 <= lon <= 180.0:
        raise InputError(f"{where}: longitude {lon!r} beyond +-180 degrees")
    if not -90.0 <= lat <= 90.0:
        raise InputError(f"{where}: latitude {lat!r} beyond +-90 degrees")


# -- CSV --------------------------------------------------------------------------------------


def _read_csv(text: str, source: str) -> _Points:
    header: list[str] | None = None
    xy: list[tuple[float, float]] = []
    packets: list[int] = []
    deadlines: list[float] = []
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        at = f"{source}:{number}"
        cells = _csv_cells(line, at)
        if header is None:
            header = _csv_header(cells, at)
            continue
        if len(cells) != len(header):
            raise InputError(
                f"{at}: {len(cells)} values, the header has {len(header)} columns "
                f"({', '.join(header)})"
            )
        if len(xy) == MAX_SENSORS:
            raise InputError(f"{at}: more than {MAX_SENSORS:,} sensors, the most a field holds")
        row = dict(zip(header, cells, strict=True))
        xy.append((_csv_number(row, "x", at), _csv_number(row, "y", at)))
        if "packets" in row:
            packets.append(_packets(_csv_number(row, "packets", at), f"{at}: packets"))
        if "deadline_s" in row:
            deadlines.append(
                math.nan
                if not row["deadline_s"]
                else _deadline(_csv_number(row, "deadline_s", at), at)
            )
    if header is None:
        raise InputError(f"{source}: no header line (e.g. 'x,y' or 'x_m,y_m,packets,deadline_s')")
    if not xy:
        raise InputError(f"{source}: no sensors (a header but no rows)")
    return _Points(
        np.array(xy, dtype=float),
        np.array(packets, dtype=np.int64) if "packets" in header else None,
        np.array(deadlines, dtype=float) if "deadline_s" in header else None,
    )


def _csv_cells(line: str, at: str) -> list[str]:
    try:
        return [c.strip() for c in next(csv.reader([line], strict=True))]
    except csv.Error as err:
        raise InputError(f"{at}: malformed CSV line: {err}") from None


def _csv_header(cells: list[str], at: str) -> list[str]:
    names = []
    for cell in cells:
        name = cell.lower()
        canonical = _CSV_COLUMNS.get(name, name if name in _OPTIONAL else None)
        if canonical is None:
            raise InputError(
                f"{at}: unknown column {cell!r:.40}; the columns are x, y (or x_m, y_m) in m, "
                "and optionally packets and deadline_s"
            )
        if canonical in names:
            raise InputError(f"{at}: column {canonical!r} given twice")
        names.append(canonical)
    missing = [c for c in ("x", "y") if c not in names]
    if missing:
        raise InputError(
            f"{at}: no column {' or '.join(repr(c) for c in missing)} in the header "
            f"({', '.join(cells)[:60]}); a sensor file starts with e.g. 'x,y'"
        )
    return names


def _csv_number(row: dict[str, str], column: str, at: str) -> float:
    text = row[column]
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{at}: {column}: expected a number, got {text!r:.40}") from None
    if not math.isfinite(value):
        raise InputError(f"{at}: {column}: must be finite, got {text!r:.40}")
    return value


# -- GeoJSON ----------------------------------------------------------------------------------


def _read_geojson(text: str, source: str) -> _Points:
    data = parse_json(text, source)
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a GeoJSON object, got {type(data).__name__}")
    _check_crs(data, source)
    kind = data.get("type")
    if kind == "MultiPoint":
        coords = data.get("coordinates")
        if not isinstance(coords, list):
            raise InputError(f"{source}: MultiPoint: 'coordinates' must be a list of positions")
        if len(coords) > MAX_SENSORS:
            raise InputError(f"{source}: {len(coords):,} points, at most {MAX_SENSORS:,}")
        xy = [_position(p, f"{source}: point {i}") for i, p in enumerate(coords)]
        return _Points(_nonempty(xy, source), None, None)
    if kind != "FeatureCollection":
        raise InputError(
            f"{source}: expected a FeatureCollection of Point features or a MultiPoint, "
            f"got type {kind!r:.40}"
        )
    features = data.get("features")
    if not isinstance(features, list):
        raise InputError(f"{source}: FeatureCollection: 'features' must be a list")
    if len(features) > MAX_SENSORS:
        raise InputError(f"{source}: {len(features):,} features, at most {MAX_SENSORS:,} sensors")
    rows = [_feature(f, f"{source}: feature {i}") for i, f in enumerate(features)]
    positions = _nonempty([r[0] for r in rows], source)
    return _Points(positions, _feature_packets(rows, source), _feature_deadlines(rows))


def _nonempty(xy: list[tuple[float, float]], source: str) -> NDArray[np.float64]:
    if not xy:
        raise InputError(f"{source}: no sensors (no points)")
    return np.array(xy, dtype=float)


def _check_crs(obj: dict[str, Any], where: str) -> None:
    """Refuse an old-style ``crs`` member naming anything but WGS84 lon/lat."""
    crs = obj.get("crs")
    if crs is None:
        return
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if isinstance(crs, dict) and crs.get("type") == "name" and isinstance(name, str):
        if name.strip().lower() in _WGS84_NAMES:
            return
        shown = repr(name)[:60]
    else:
        shown = "a CRS milp-uav cannot name"
    raise InputError(
        f"{where}: the crs member names {shown}; milp-uav reads WGS84 longitude/latitude only "
        "(RFC 7946): reproject the file, e.g. ogr2ogr -t_srs EPSG:4326 out.geojson in.geojson"
    )


_Row = tuple[tuple[float, float], int | None, float | None]


def _feature(feature: Any, at: str) -> _Row:
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise InputError(f"{at}: expected a GeoJSON Feature object")
    _check_crs(feature, at)
    geometry = feature.get("geometry")
    if not isinstance(geometry, dict):
        raise InputError(f"{at}: no geometry (null); every feature is a Point")
    _check_crs(geometry, at)
    if geometry.get("type") != "Point":
        raise InputError(
            f"{at}: geometry is {str(geometry.get('type'))[:40]}, not Point; "
            "every feature is one sensor, a Point"
        )
    point = _position(geometry.get("coordinates"), at)
    props = feature.get("properties") or {}
    if not isinstance(props, dict):
        raise InputError(f"{at}: properties must be an object or null")
    for key in props:
        low = str(key).lower()
        if low.startswith(("packet", "deadline")) and key not in _OPTIONAL:
            raise InputError(
                f"{at}: property {key!r:.40} is not read; the per-sensor data are 'packets' "
                "(packets of S_p) and 'deadline_s' (s)"
            )
    packets = props.get("packets")
    deadline = props.get("deadline_s")
    return (
        point,
        None
        if packets is None
        else _packets(_json_number(packets, f"{at}: packets"), f"{at}: packets"),
        None if deadline is None else _deadline(_json_number(deadline, f"{at}: deadline_s"), at),
    )


def _feature_packets(rows: list[_Row], source: str) -> NDArray[np.int64] | None:
    given = [r[1] for r in rows]
    if all(p is None for p in given):
        return None
    lacking = next(i for i, p in enumerate(given) if p is None) if None in given else None
    if lacking is not None:
        raise InputError(
            f"{source}: feature {lacking}: no 'packets' property, while other features have "
            "one (give every sensor its packets, or none)"
        )
    return np.array(given, dtype=np.int64)


def _feature_deadlines(rows: list[_Row]) -> NDArray[np.float64] | None:
    given = [r[2] for r in rows]
    if all(d is None for d in given):
        return None
    return np.array([math.nan if d is None else d for d in given], dtype=float)


def _position(value: Any, at: str) -> tuple[float, float]:
    if not isinstance(value, list) or not 2 <= len(value) <= 3:
        raise InputError(f"{at}: coordinates must be [longitude, latitude], got {value!r:.60}")
    lon = _json_number(value[0], f"{at}: longitude")
    lat = _json_number(value[1], f"{at}: latitude")
    _check_lonlat(lon, lat, at)
    return lon, lat


def _json_number(value: Any, at: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{at}: expected a number, got {value!r:.40}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise InputError(f"{at}: must be finite, got {value!r:.40}")
    return number


# -- per-sensor values ------------------------------------------------------------------------


def _packets(value: float, at: str) -> int:
    if not (value == int(value) and 0 <= value <= MAX_PACKETS):
        raise InputError(
            f"{at}: expected a whole number of packets from 0 to {MAX_PACKETS:,}, got {value!r}"
        )
    return int(value)


def _deadline(value: float, at: str) -> float:
    if not value > 0:
        raise InputError(f"{at}: deadline_s must be > 0 s, got {value!r}")
    return value
