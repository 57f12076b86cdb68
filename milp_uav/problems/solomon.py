"""Solomon (1987) VRPTW files as generic routing instances.

The convention of the published optima (``../shared/data/README.md``): distances are
Euclidean truncated to one decimal, floor(10 d) / 10; travel time equals that
distance; service time is added at each customer; arriving early means waiting;
service starts no later than the due date; every route returns to the depot by the
depot's due date; the objective is the total distance with an unlimited fleet. The
25- and 50-customer instances are the depot plus the first 25 or 50 customers.

The file is read here, every value as a number (coordinates with decimals included),
and every line checked: an error names the file and the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from milp_uav.errors import InstanceError
from milp_uav.io import read_text_file
from milp_uav.problems.routing import RoutingInstance

COLUMNS = "CUST NO. XCOORD. YCOORD. DEMAND READY DUE SERVICE"


@dataclass(frozen=True)
class SolomonFile:
    """The content of a Solomon file: one row per node (the depot first)."""

    name: str
    vehicles: int
    capacity: float
    rows: np.ndarray  # (n, 7): the columns of COLUMNS


def parse_solomon(path: Path, text: str) -> SolomonFile:
    """Read the layout of a Solomon file; a bad file is reported with its line."""
    lines = text.splitlines()
    name = next(line.strip() for line in lines if line.strip())
    vehicle = _section(path, lines, "VEHICLE")
    fleet = [(i, line.split()) for i, line in enumerate(lines) if i > vehicle and line.strip()]
    fleet = fleet[1:2]  # the line after the header NUMBER CAPACITY
    where = fleet[0][0] + 1 if fleet else vehicle + 2
    if not fleet or len(fleet[0][1]) != 2 or not fleet[0][1][0].isdigit():
        raise InstanceError(f"{path}:{where}: expected 'NUMBER CAPACITY' as two integers")
    capacity = _number(path, where, fleet[0][1][1])
    if not capacity > 0:
        raise InstanceError(f"{path}:{where}: the capacity must be > 0, got {capacity:g}")
    customer = _section(path, lines, "CUSTOMER")
    rows: list[list[float]] = []
    for number, line in enumerate(lines[customer + 1 :], start=customer + 2):
        fields = line.split()
        if not fields or (not rows and fields[0][:1].isalpha()):
            continue  # blank lines, and the column header
        rows.append(_row(path, number, fields, len(rows)))
    if len(rows) < 2:
        raise InstanceError(
            f"{path}: the CUSTOMER section needs the depot and at least one customer"
        )
    return SolomonFile(name, int(fleet[0][1][0]), capacity, np.array(rows))


def _section(path: Path, lines: list[str], title: str) -> int:
    try:
        return next(i for i, line in enumerate(lines) if line.strip().upper() == title)
    except StopIteration:
        raise InstanceError(f"{path}: not a Solomon file (no '{title}' section)") from None


def _number(path: Path, number: int, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InstanceError(f"{path}:{number}: not a number: {text[:40]!r}") from None
    if not np.isfinite(value):
        raise InstanceError(f"{path}:{number}: must be finite, got {text[:40]!r}")
    return value


def _row(path: Path, number: int, fields: list[str], index: int) -> list[float]:
    if len(fields) != 7:
        raise InstanceError(f"{path}:{number}: expected 7 numbers ({COLUMNS}), got {len(fields)}")
    values = [_number(path, number, f) for f in fields]
    if values[0] != index:
        raise InstanceError(
            f"{path}:{number}: customer number {values[0]:g} where {index} was expected "
            "(the depot is 0, then 1, 2, ... in order)"
        )
    if min(values[3:]) < 0:
        raise InstanceError(f"{path}:{number}: demand, times and service must be non-negative")
    if values[5] < values[4]:
        raise InstanceError(
            f"{path}:{number}: due date {values[5]:g} before ready time {values[4]:g}"
        )
    return values


def truncated_distances(coords: np.ndarray) -> np.ndarray:
    """Euclidean distances truncated to one decimal, floor(10 d) / 10 (Solomon convention)."""
    d = np.linalg.norm(coords[:, None, :] - coords[None, :, :], axis=2)
    return np.floor(10.0 * d + 1e-9) / 10.0


def read_solomon(path: str | Path, customers: int | None = None) -> RoutingInstance:
    """Read a Solomon file; ``customers`` keeps the depot and the first that many customers."""
    path = Path(path)
    data = parse_solomon(path, read_text_file(path, error=InstanceError))
    total = len(data.rows) - 1
    if customers is not None:
        if not 1 <= customers <= total:
            raise InstanceError(f"{path}: asked for {customers} customers, the file has {total}")
        keep = customers + 1
    else:
        keep = total + 1
    rows = data.rows[:keep]
    coords = rows[:, 1:3]
    demand = rows[:, 3]
    ready, due, service = rows[:, 4], rows[:, 5], rows[:, 6]
    dist = truncated_distances(coords)
    resource = np.broadcast_to(demand[None, :], dist.shape).copy()
    np.fill_diagonal(resource, 0.0)
    return RoutingInstance(
        name=f"{data.name or path.stem}.{keep - 1}",
        travel_time=dist,
        cost=dist,
        resource=resource,
        capacity=data.capacity,
        ready=ready,
        due=due,
        service=service,
        horizon=float(due[0]),
        objective="cost",
        max_vehicles=None,
        coordinates=coords,
        details={"vehicles_in_file": data.vehicles, "format": "solomon"},
    )
