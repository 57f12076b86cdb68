"""The project's own routing-instance file (JSON), and reading any instance file by its suffix.

A routing instance file holds exactly the fields of
:class:`~milp_uav.problems.routing.RoutingInstance`: ``format`` =
"milp-uav-routing-instance", ``version``, ``name``, ``objective``, ``capacity``,
``horizon``, ``max_vehicles``, ``fixed_vehicle_cost``, ``labels``, ``coordinates``
([x, y] per node or null), per node ``ready``, ``due``, ``service``, and the matrices
``travel_time``, ``cost``, ``resource`` (node 0 is the depot). A Solomon file
(``.txt``) is read with :func:`~milp_uav.problems.solomon.read_solomon`.

A routing solution file (``format`` = "milp-uav-routing-solution", written by
``milp-uav route --json``) holds the instance's name, the routes as lists of customer
nodes, their evaluation (``served``, ``vehicles``, ``cost``, ``feasible``,
``violations``) and the solver's record.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path
from typing import Any, Protocol

from milp_uav.errors import InstanceError
from milp_uav.io import parse_json, read_text_file, write_text_atomic
from milp_uav.problems.routing import OBJECTIVES, RouteSetValue, RoutingInstance
from milp_uav.result import SolveInfo

FORMAT_NAME = "milp-uav-routing-instance"
FORMAT_VERSION = 1
SOLUTION_FORMAT_NAME = "milp-uav-routing-solution"
SOLUTION_FORMAT_VERSION = 1


class SolvedRoutes(Protocol):
    """What a router returns (:class:`~milp_uav.routing.base.RoutingSolution`)."""

    @property
    def routes(self) -> tuple[tuple[int, ...], ...]: ...
    @property
    def value(self) -> RouteSetValue: ...
    @property
    def info(self) -> SolveInfo: ...


def instance_to_dict(inst: RoutingInstance) -> dict[str, Any]:
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": inst.name,
        "objective": inst.objective,
        "capacity": inst.capacity,
        "horizon": inst.horizon,
        "max_vehicles": inst.max_vehicles,
        "fixed_vehicle_cost": inst.fixed_vehicle_cost,
        "labels": list(inst.labels),
        "coordinates": None if inst.coordinates is None else inst.coordinates.tolist(),
        "ready": inst.ready.tolist(),
        "due": inst.due.tolist(),
        "service": inst.service.tolist(),
        "travel_time": inst.travel_time.tolist(),
        "cost": inst.cost.tolist(),
        "resource": inst.resource.tolist(),
    }


def write_routing_instance(inst: RoutingInstance, path: str | Path) -> Path:
    """Write an instance as JSON, atomically."""
    return write_text_atomic(path, json.dumps(instance_to_dict(inst), allow_nan=False) + "\n")


def routing_solution_to_dict(inst: RoutingInstance, solution: SolvedRoutes) -> dict[str, Any]:
    """A routing solution file: the routes (customer nodes), their evaluation, the record."""
    value = solution.value
    return {
        "format": SOLUTION_FORMAT_NAME,
        "version": SOLUTION_FORMAT_VERSION,
        "instance": inst.name,
        "routes": [list(r) for r in solution.routes],
        "served": value.served,
        "vehicles": value.vehicles,
        "cost": float(value.cost),
        "feasible": value.feasible,
        "violations": list(value.violations),
        "solver": solution.info.to_dict(),
    }


def write_routing_solution(inst: RoutingInstance, solution: SolvedRoutes, path: str | Path) -> Path:
    """Write a routing solution as JSON, atomically."""
    return write_text_atomic(
        path, json.dumps(routing_solution_to_dict(inst, solution), indent=1) + "\n"
    )


KEYS = (
    "format",
    "version",
    "name",
    "objective",
    "capacity",
    "horizon",
    "max_vehicles",
    "fixed_vehicle_cost",
    "labels",
    "coordinates",
    "ready",
    "due",
    "service",
    "travel_time",
    "cost",
    "resource",
)
REQUIRED = (
    "format",
    "version",
    "capacity",
    "horizon",
    "ready",
    "due",
    "service",
    "travel_time",
    "cost",
    "resource",
)
MAX_VEHICLES = 10_000  # as the scenario's fleet limit: the OR-Tools routers allocate each


def instance_from_dict(data: Any, source: str = "<instance>") -> RoutingInstance:
    """Validate parsed JSON and build the instance; errors name the file and the key."""
    try:
        return _instance_from_dict(data, source)
    except InstanceError as err:
        raise InstanceError(f"{source}: {err}") from None


def _instance_from_dict(data: Any, source: str) -> RoutingInstance:
    if not isinstance(data, dict):
        raise InstanceError(f"expected a JSON object, got {type(data).__name__}")
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        close = difflib.get_close_matches(str(unknown[0]), KEYS, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InstanceError(f"unknown key '{unknown[0]!s:.40}'{hint}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise InstanceError(f"missing keys {', '.join(missing)}")
    if data["format"] != FORMAT_NAME:
        raise InstanceError(f"format: expected '{FORMAT_NAME}', got {data['format']!r:.60}")
    version = data["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise InstanceError(f"version: expected a positive integer, got {version!r:.60}")
    if version > FORMAT_VERSION:
        raise InstanceError(
            f"version: {version} is newer than this milp-uav reads ({FORMAT_VERSION})"
        )
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InstanceError(f"name: expected a string, got {name!r:.60}")
    objective = data.get("objective", "lexicographic")
    if objective not in OBJECTIVES:
        raise InstanceError(f"objective: must be one of {', '.join(OBJECTIVES)}")
    max_vehicles = data.get("max_vehicles")
    if max_vehicles is not None and (
        isinstance(max_vehicles, bool)
        or not isinstance(max_vehicles, int)
        or not 0 <= max_vehicles <= MAX_VEHICLES
    ):
        raise InstanceError(
            f"max_vehicles: expected null or an integer from 0 to {MAX_VEHICLES:,}, "
            f"got {max_vehicles!r:.60}"
        )
    labels = data.get("labels", [])
    if not isinstance(labels, list) or any(
        isinstance(x, bool) or not isinstance(x, int) for x in labels
    ):
        raise InstanceError("labels: expected a list of integers, one per node")
    return RoutingInstance(
        name=name,
        travel_time=data["travel_time"],
        cost=data["cost"],
        resource=data["resource"],
        capacity=data["capacity"],
        ready=data["ready"],
        due=data["due"],
        service=data["service"],
        horizon=data["horizon"],
        objective=objective,
        max_vehicles=max_vehicles,
        fixed_vehicle_cost=data.get("fixed_vehicle_cost", 0.0),
        coordinates=data.get("coordinates"),
        labels=tuple(labels),
    )


def read_routing_instance(path: str | Path, customers: int | None = None) -> RoutingInstance:
    """Read a Solomon file (``.txt``) or the project's own JSON instance (``.json``)."""
    from milp_uav.problems.solomon import read_solomon

    path = Path(path)
    if path.suffix.lower() == ".json":
        if customers is not None:
            raise InstanceError(f"{path}: --customers applies to Solomon files only")
        text = read_text_file(path, error=InstanceError)
        return instance_from_dict(parse_json(text, str(path), error=InstanceError), str(path))
    return read_solomon(path, customers)
