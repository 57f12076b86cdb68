"""Exact P2 on a large field, region by region, with a lower bound that stays valid.

The field is cut into a grid of rectangular regions (``region_size_m``, default the side
of a square holding ``REGION_SENSORS`` sensors at the field's density) [P2REG.split].
Each region's P2 is solved by the exact method (Algorithm 1's warm start, then the
assignment MILP or the cover decomposition, as on a whole field) with its share of the
time limit; a region's CHs serve only its sensors, so the union of the regional
clusterings is a clustering of the whole field within range and capacity by
construction [P2REG.join].

The sum of the regions' own bounds is *not* a bound for the whole field: a CH near a
border may serve sensors of two regions. What is: each region's *interior*, its sensors
farther than d_th from every border it shares with another region [P2REG.sep]. Two
sensors of different interiors are more than 2 d_th apart, so no CH serves both, and
the CHs of any clustering of the field split into disjoint sets, one per interior, each
a clustering of its interior; the sum of the interiors' lower bounds is therefore a
lower bound on the whole field's optimum [P2REG.bound]. Each interior's bound is the
continuous set-cover LP over discs anywhere in the plane (Farley's bound, valid at any
iteration; :func:`milp_uav.clustering.cover.continuous_lp_bound`), rounded up, and never
below ceil(|interior| / F) (P2.min); the whole field's bound is never below
ceil(M / F). The gap of the joined clustering is taken against it [P2REG.gap]. The
argument and the figures are in ``formulations/p2-regions.md``.

Regions may run in parallel (``workers``) in local processes, through the package's one
executor (:mod:`milp_uav.parallel`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.options import (
    AUTO_REGION_SENSORS,
    MIN_SOLVE_S,
    REGION_SENSORS,
    ExactClusteringOptions,
)
from milp_uav.field import SensorField
from milp_uav.objective import relative_gap
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario

# Share of each region's time for its interior's bound (the rest solves the region).
REGION_BOUND_SHARE = 0.25
# Interiors keep this much more than d_th from a shared border: the solvers count a
# sensor within d_th up to a relative 1e-9 as in range.
SEPARATION_REL_MARGIN = 1e-6

_T = TypeVar("_T")
_R = TypeVar("_R")


@dataclass(frozen=True)
class RegionGrid:
    """A grid of rectangular regions: border abscissae ``xs`` and ordinates ``ys``.

    Region ``k = a * ny + b`` is ``[xs[a], xs[a+1]) x [ys[b], ys[b+1])`` (the last row
    and column closed), so every point of the covered rectangle lies in exactly one.
    """

    xs: NDArray[np.float64]
    ys: NDArray[np.float64]

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.xs) - 1, len(self.ys) - 1

    @property
    def n_regions(self) -> int:
        nx, ny = self.shape
        return nx * ny

    def region_of(self, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """The region of each point (n x 2)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        a = np.searchsorted(self.xs[1:-1], pts[:, 0], side="right")
        b = np.searchsorted(self.ys[1:-1], pts[:, 1], side="right")
        return (a * self.shape[1] + b).astype(np.int64)

    def bounds(self, k: int) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of region ``k``."""
        a, b = divmod(int(k), self.shape[1])
        return (
            float(self.xs[a]),
            float(self.ys[b]),
            float(self.xs[a + 1]),
            float(self.ys[b + 1]),
        )

    def interior(self, points: NDArray[np.float64], k: int, range_m: float) -> NDArray[np.bool_]:
        """Which points (of region ``k``) lie farther than ``range_m`` from every border
        the region shares with another; the outer borders of the grid do not count."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        nx, ny = self.shape
        a, b = divmod(int(k), ny)
        margin = range_m * (1 + SEPARATION_REL_MARGIN)
        inside = np.ones(len(pts), dtype=bool)
        # [P2REG.sep]: strict on both sides, so two interiors are > 2 d_th apart
        if a > 0:
            inside &= pts[:, 0] > self.xs[a] + margin
        if a < nx - 1:
            inside &= pts[:, 0] < self.xs[a + 1] - margin
        if b > 0:
            inside &= pts[:, 1] > self.ys[b] + margin
        if b < ny - 1:
            inside &= pts[:, 1] < self.ys[b + 1] - margin
        return inside


def default_region_size(field: SensorField) -> float:
    """The side of a square holding ``REGION_SENSORS`` sensors at the field's density."""
    area = max(field.width_m * field.height_m, 1e-300)
    return math.sqrt(REGION_SENSORS * area / max(field.n_sensors, 1))


def region_grid(field: SensorField, size_m: float | None = None) -> RegionGrid:
    """Equal regions of side at most ``size_m`` over the area and every sensor [P2REG.split]."""
    size = default_region_size(field) if size_m is None else float(size_m)
    sensors = np.asarray(field.sensors, dtype=float).reshape(-1, 2)
    lo = np.minimum(sensors.min(axis=0, initial=0.0), 0.0)
    hi = np.maximum(sensors.max(axis=0, initial=0.0), [field.width_m, field.height_m])
    # a side that is a whole number of regions, up to rounding, gets that number
    nx, ny = (max(1, math.ceil((hi[i] - lo[i]) / size - 1e-9)) for i in range(2))
    return RegionGrid(np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1))


def uses_regions(options: ExactClusteringOptions, field: SensorField) -> bool:
    """Whether ``options.regions`` asks for the decomposition of this field (more than
    one region; 'auto': more than ``AUTO_REGION_SENSORS`` sensors)."""
    if options.regions == "off":
        return False
    if options.regions == "auto" and field.n_sensors <= AUTO_REGION_SENSORS:
        return False
    return region_grid(field, options.region_size_m).n_regions > 1


def map_in_processes(fn: Callable[[_T], _R], items: Sequence[_T], workers: int) -> list[_R]:
    """``[fn(x) for x in items]``, in ``workers`` local processes when more than one
    (through the package's one executor, :mod:`milp_uav.parallel`)."""
    from milp_uav.parallel import completed

    done = dict(completed(fn, items, jobs=max(workers, 1)))
    return [done[k] for k in range(len(items))]


@dataclass(frozen=True, eq=False)
class RegionTask:
    """One region: its sensors (global indices), which are interior, its field in local
    metres (origin at the region's corner) and its time limit."""

    index: int
    bounds: tuple[float, float, float, float]
    members: NDArray[np.int64]
    interior: NDArray[np.bool_]
    field: SensorField
    time_limit_s: float


@dataclass(frozen=True, eq=False)
class RegionOutcome:
    """A region's clustering (CH positions in the field's metres, local CH index per
    member), its interior's bound and the record of both."""

    ch_positions: NDArray[np.float64]
    assignment: NDArray[np.int64]
    info: SolveInfo | None
    interior_bound: int
    record: dict[str, Any]


def local_field(field: SensorField, members: NDArray[np.int64], origin: Any, size: Any) -> Any:
    """The sensors ``members`` of ``field`` as a field of their own, with the origin at
    ``origin`` and the given (width, height)."""
    shift = np.asarray(origin, dtype=float)
    return SensorField(
        sensors=np.asarray(field.sensors, dtype=float)[members] - shift,
        width_m=float(size[0]),
        height_m=float(size[1]),
        docks=tuple((float(x - shift[0]), float(y - shift[1])) for x, y in field.docks),
        packets=None if field.packets is None else field.packets[members],
        deadlines_s=None if field.deadlines_s is None else field.deadlines_s[members],
    )


def interior_bound(
    sensors: NDArray[np.float64], range_m: float, capacity: int, start_sites: Any, limit: float
) -> tuple[int, dict[str, Any]]:
    """A lower bound on the CHs of any clustering of ``sensors`` (CHs anywhere):
    ceil of the continuous set-cover LP's Farley bound, at least ceil(n / F) (P2.min)."""
    from milp_uav.clustering.cover import continuous_lp_bound

    n = len(sensors)
    by_capacity = math.ceil(n / capacity - 1e-9)
    if n == 0:
        return 0, {"interior_lp": None, "interior_lp_converged": True, "interior_lp_s": 0.0}
    lp = continuous_lp_bound(sensors, range_m, start_sites, time_limit_s=max(limit, MIN_SOLVE_S))
    bound = max(by_capacity, math.ceil(lp.bound - 1e-6))
    return bound, {
        "interior_lp": lp.lp_value,
        "interior_farley": lp.bound,
        "interior_lp_converged": lp.converged,
        "interior_lp_s": round(lp.seconds, 2),
    }


def solve_region(scenario: Scenario, options: ExactClusteringOptions, task: RegionTask) -> Any:
    """A region's P2 by the exact method, then its interior's bound, within its time."""
    from milp_uav.clustering import computable_scenario, exact_with_warm_start

    began = time.perf_counter()
    deadline = began + task.time_limit_s
    region_options = dataclasses.replace(
        options,
        regions="off",
        workers=1,
        time_limit_s=max((1 - REGION_BOUND_SHARE) * task.time_limit_s, MIN_SOLVE_S),
    )
    local = computable_scenario(scenario, task.field)
    clustering = exact_with_warm_start(local, task.field, region_options, began)
    solved_s = time.perf_counter() - began
    sensors = np.asarray(task.field.sensors, dtype=float)
    bound, lp = interior_bound(
        sensors[task.interior],
        scenario.cluster.range_m,
        scenario.cluster.capacity,
        clustering.ch_positions,
        deadline - time.perf_counter(),
    )
    info = clustering.info
    x0, y0 = task.bounds[0], task.bounds[1]
    record = {
        "region": task.index,
        "bounds_m": [round(v, 6) for v in task.bounds],
        "sensors": len(task.members),
        "interior_sensors": int(task.interior.sum()),
        "chs": clustering.n_chs,
        "interior_bound": bound,
        # the region's own bound: valid for the region, not to be summed over regions
        "region_bound": info.best_bound if info is not None else None,
        "termination": info.termination.value if info is not None else None,
        "status": info.status.value if info is not None else None,
        "formulation": info.details.get("formulation") if info is not None else None,
        "candidate_sites": info.details.get("candidate_sites") if info is not None else None,
        "pairs": info.details.get("pairs") if info is not None else None,
        "time_limit_s": round(task.time_limit_s, 3),
        "solve_s": round(solved_s, 2),
        "runtime_s": round(time.perf_counter() - began, 2),
        **lp,
    }
    positions = clustering.ch_positions + np.array([x0, y0])
    return RegionOutcome(positions, clustering.assignment, info, bound, record)


def regional_clustering(
    scenario: Scenario,
    field: SensorField,
    options: ExactClusteringOptions,
    started: float | None = None,
) -> Clustering:
    """P2 region by region (see the module docstring); ``options.time_limit_s`` from
    ``started`` bounds the whole call, shared by the regions."""
    began = time.perf_counter() if started is None else started
    deadline = began + options.time_limit_s
    r = scenario.cluster.range_m
    grid = region_grid(field, options.region_size_m)
    sensors = np.asarray(field.sensors, dtype=float)
    of = grid.region_of(sensors)
    regions = [k for k in range(grid.n_regions) if np.any(of == k)]

    def task(k: int, limit: float) -> RegionTask:
        members = np.flatnonzero(of == k)
        x0, y0, x1, y1 = grid.bounds(k)
        return RegionTask(
            k,
            (x0, y0, x1, y1),
            members,
            grid.interior(sensors[members], k, r),
            local_field(field, members, (x0, y0), (x1 - x0, y1 - y0)),
            limit,
        )

    solve = functools.partial(solve_region, scenario, options)
    outcomes: list[RegionOutcome] = []
    if options.workers <= 1:
        # one after another: each gets the time left in proportion to its sensors
        todo = list(regions)
        while todo:
            k = todo.pop(0)
            count = int(np.sum(of == k))
            weight = count / (count + sum(int(np.sum(of == j)) for j in todo))
            limit = max((deadline - time.perf_counter()) * weight, MIN_SOLVE_S)
            outcomes.append(solve(task(k, limit)))
    else:
        rounds = math.ceil(len(regions) / options.workers)
        limit = max((deadline - time.perf_counter()) / rounds, MIN_SOLVE_S)
        outcomes = map_in_processes(solve, [task(k, limit) for k in regions], options.workers)
    return _joined(scenario, field, grid, regions, outcomes, options, began, of)


def _joined(
    scenario: Scenario,
    field: SensorField,
    grid: RegionGrid,
    regions: list[int],
    outcomes: list[RegionOutcome],
    options: ExactClusteringOptions,
    began: float,
    of: NDArray[np.int64],
) -> Clustering:
    """The regional clusterings as one [P2REG.join], with the separated bound [P2REG.bound]."""
    assignment = np.full(field.n_sensors, UNASSIGNED, dtype=np.int64)
    positions: list[NDArray[np.float64]] = []
    offset = 0
    for k, outcome in zip(regions, outcomes, strict=True):
        members = np.flatnonzero(of == k)
        local = outcome.assignment
        assignment[members] = np.where(local == UNASSIGNED, UNASSIGNED, local + offset)
        positions.append(outcome.ch_positions)
        offset += len(outcome.ch_positions)
    ch_positions = np.vstack(positions) if positions else np.zeros((0, 2))
    clustering = Clustering(ch_positions, assignment, "milp")
    k_best = clustering.n_chs
    separated = sum(o.interior_bound for o in outcomes)
    by_capacity = math.ceil(field.n_sensors / scenario.cluster.capacity - 1e-9)  # P2.min
    k_bound = max(separated, by_capacity)
    count_proven = k_bound >= k_best
    records = [o.record for o in outcomes]
    stopped = any(
        o.info is not None and o.info.termination is Termination.TIME_LIMIT for o in outcomes
    ) or not all(rec["interior_lp_converged"] for rec in records)
    sum_sq = clustering.sum_squared_distances(np.asarray(field.sensors, dtype=float))
    naive = [rec["region_bound"] for rec in records]
    nx, ny = grid.shape
    details = {
        "formulation": "regions",
        "regions": records,
        "region_grid": [nx, ny],
        "region_size_m": [float(grid.xs[1] - grid.xs[0]), float(grid.ys[1] - grid.ys[0])],
        "workers": options.workers,
        "candidate_sites": sum(rec["candidate_sites"] or 0 for rec in records),
        "pairs": sum(rec["pairs"] or 0 for rec in records),
        "separated_bound": separated,
        "capacity_bound": by_capacity,
        # not a bound of the field (a CH near a border serves two regions): for reference
        "sum_of_region_bounds": sum(naive) if all(b is not None for b in naive) else None,
        "bound_is_for": "CHs anywhere in the plane (interiors more than 2 d_th apart)",
        "level1": {
            "termination": (Termination.OPTIMAL if count_proven else Termination.TIME_LIMIT).value,
            "objective": float(k_best),
            "best_bound": float(k_bound),
            "proven": count_proven,
        },
        "level2": {
            "termination": Termination.COMPLETED.value,
            "objective": sum_sq,
            "best_bound": None,
            "proven": False,
        },
        "levels_proven": {"count": count_proven, "sum_squared_distances": False},
        "sum_squared_distances_m2": sum_sq,
    }
    note = "proven optimal" if count_proven else "not proven optimal"
    info = SolveInfo(
        method="regions",
        termination=Termination.TIME_LIMIT if stopped else Termination.COMPLETED,
        status=SolutionStatus.FEASIBLE,
        objective=float(k_best),
        best_bound=float(k_bound),
        gap=relative_gap(float(k_best), float(k_bound)),  # [P2REG.gap]
        runtime_s=time.perf_counter() - began,
        time_limit_s=options.time_limit_s,
        message=f"{len(regions)} regions ({nx} x {ny}); the number of CHs is {note} "
        f"against the bound of the interiors; the sum of squared distances is not proven",
        details=details,
    )
    return dataclasses.replace(clustering, info=info)


__all__ = [
    "RegionGrid",
    "RegionOutcome",
    "RegionTask",
    "default_region_size",
    "interior_bound",
    "map_in_processes",
    "region_grid",
    "regional_clustering",
    "solve_region",
    "uses_regions",
]
