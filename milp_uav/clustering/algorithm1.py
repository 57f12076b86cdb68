"""The paper's Algorithm 1: capacitated K-means with a growing number of CHs.

Read from Section IV-A and the pseudo-code:

- k starts at ceil(M / F), the fewest CHs the capacity allows (the pseudo-code writes
  M / F; a fractional k is read as rounded up);
- for each k, the k CH locations start uniformly at random in the area (seeded; option
  ``init="sensors"`` starts them at k distinct random sensors instead), then
  repeat until they stop moving (within ``tolerance_m``, at most ``max_iterations``):
  every sensor finds its nearest CH and joins it if it lies within d_th (P2.a) and the CH
  still has room (P2.b), sensors taken in index order; otherwise it stays unassigned;
  each CH moves to the mean of its members (a CH without members stays where it is);
- the first k that leaves no sensor unassigned is kept ("Algorithm 1 (Short)");
- "Algorithm 1" then moves every CH towards the dock as long as all its members stay
  within d_th (lines 32-34), see :mod:`milp_uav.clustering.relocation`.

The nearest CH is chosen among all CHs, full or not (line 12 takes the arg min over
all c), so the sequential loop over sensors equals the vectorised rule used here: the
first F sensors, in index order, among those whose nearest CH is c and within range.

Read literally, a CH with no sensor in range never moves (the mean of no members is
not defined; it keeps its place), so with a short range, a huge area or few CHs the
iteration can settle with sensors unassigned, at every k. This does not happen at the
paper's scale. Where it does (every k up to M fails: more CHs than sensors would leave
some empty), the CHs are started at k distinct random sensors instead, from
k = ceil(M / F) again, which succeeds by k = M at the latest (each sensor then starts
under a CH of its own); ``details["init"]`` and the message say so. Only sensors at
exactly the same point, more than F of them, can defeat that start too; then
:class:`~milp_uav.errors.InputError` says so and names the methods that still apply.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario

INIT_METHODS = ("area", "sensors")


def initial_centres(
    sensors: NDArray[np.float64],
    k: int,
    rng: np.random.Generator,
    area: tuple[float, float],
    init: str,
) -> NDArray[np.float64]:
    """k random initial CH locations: uniform in the area, or at distinct random sensors."""
    if init == "sensors":
        picks = rng.choice(len(sensors), size=min(k, len(sensors)), replace=False)
        extra = rng.uniform(0.0, 1.0, size=(k - len(picks), 2)) * np.array(area)
        return np.vstack([sensors[picks], extra])
    return rng.uniform(0.0, 1.0, size=(k, 2)) * np.array(area)


@dataclass(frozen=True)
class Algorithm1Options:
    """Limits of Algorithm 1: per-k iterations, convergence tolerance, largest k tried.

    ``init`` is the first start ("area": uniform in the area, the paper's; "sensors": at
    random sensors); an "area" start that fails at every k falls back to "sensors".
    ``time_limit_s`` (none by default) stops the search for k with an InputError.
    """

    max_iterations: int = 300
    tolerance_m: float = 1e-6
    max_chs: int | None = None  # default: M (more CHs than sensors leave some empty)
    init: str = "area"
    time_limit_s: float | None = None

    def __post_init__(self) -> None:
        if self.init not in INIT_METHODS:
            raise InputError(
                f"init {self.init!r} not understood; use one of {', '.join(INIT_METHODS)}"
            )
        if self.max_iterations < 1:
            raise InputError(f"max_iterations: must be >= 1, got {self.max_iterations}")
        if not self.tolerance_m >= 0:
            raise InputError(f"tolerance_m: must be >= 0, got {self.tolerance_m}")
        if self.max_chs is not None and self.max_chs < 1:
            raise InputError(f"max_chs: must be >= 1, got {self.max_chs}")
        if self.time_limit_s is not None and not (
            self.time_limit_s > 0 and math.isfinite(self.time_limit_s)
        ):
            raise InputError(
                f"time limit: must be a positive number of seconds, got {self.time_limit_s!r}"
            )

    def k_range(self, n_sensors: int, capacity: int) -> range:
        """The numbers of CHs tried: ceil(M / F) up to ``max_chs`` (default M)."""
        k0 = math.ceil(n_sensors / capacity)
        return range(k0, max(k0, self.max_chs or n_sensors) + 1)

    def starts(self) -> tuple[str, ...]:
        """The starts tried in turn: the chosen one, then sensors if that was the area."""
        return ("area", "sensors") if self.init == "area" else ("sensors",)


class TimeLimitReached(InputError):
    """A heuristic's own time limit stopped it before it found a clustering."""


def check_time(options: Algorithm1Options, start: float, method: str) -> None:
    """Raise :class:`TimeLimitReached` once ``options.time_limit_s`` has passed since ``start``."""
    if options.time_limit_s is not None and time.perf_counter() - start > options.time_limit_s:
        raise TimeLimitReached(
            f"{method} reached its time limit of {options.time_limit_s:g} s before it "
            "found a clustering"
        )


def nearest_centre(
    points: NDArray[np.float64], centres: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Distance to, and index of, each point's nearest centre (a k-d tree query)."""
    from scipy.spatial import cKDTree

    dist, index = cKDTree(centres).query(points, k=1)
    return np.asarray(dist, dtype=float), np.asarray(index, dtype=np.int64)


def capacitated_nearest_assignment(
    sensors: NDArray[np.float64], centres: NDArray[np.float64], range_m: float, capacity: int
) -> NDArray[np.int64]:
    """Lines 10-20 of Algorithm 1: nearest CH if in range and not full, in sensor order."""
    nearest_d, nearest = nearest_centre(sensors, centres)
    in_range = nearest_d <= range_m
    assignment = np.full(len(sensors), UNASSIGNED, dtype=np.int64)
    candidates = np.flatnonzero(in_range)
    # rank of each candidate among those choosing the same CH, in sensor order
    order = np.lexsort((candidates, nearest[candidates]))
    chosen = nearest[candidates][order]
    first = np.searchsorted(chosen, chosen, side="left")
    rank = np.arange(len(chosen)) - first
    keep = candidates[order][rank < capacity]
    assignment[keep] = nearest[keep]
    return assignment


def _means(
    sensors: NDArray[np.float64], assignment: NDArray[np.int64], centres: NDArray[np.float64]
) -> NDArray[np.float64]:
    k = len(centres)
    ok = assignment != UNASSIGNED
    counts = np.bincount(assignment[ok], minlength=k)
    sums = np.zeros((k, 2))
    np.add.at(sums, assignment[ok], sensors[ok])
    new = centres.copy()
    has = counts > 0
    new[has] = sums[has] / counts[has, None]
    return new


def capacitated_kmeans(
    sensors: NDArray[np.float64],
    k: int,
    range_m: float,
    capacity: int,
    rng: np.random.Generator,
    area: tuple[float, float],
    options: Algorithm1Options,
) -> tuple[NDArray[np.float64], NDArray[np.int64], int]:
    """Lines 5-25 for one k: (centres, assignment, iterations used)."""
    centres = initial_centres(sensors, k, rng, area, options.init)
    assignment = capacitated_nearest_assignment(sensors, centres, range_m, capacity)
    for iteration in range(1, options.max_iterations + 1):
        new = _means(sensors, assignment, centres)
        moved = float(np.max(np.linalg.norm(new - centres, axis=1)))
        centres = new
        assignment = capacitated_nearest_assignment(sensors, centres, range_m, capacity)
        if moved <= options.tolerance_m:
            return centres, assignment, iteration
    return centres, assignment, options.max_iterations


def algorithm1_short(
    scenario: Scenario, field: SensorField, options: Algorithm1Options | None = None
) -> Clustering:
    """Algorithm 1 without the move towards the dock: "Algorithm 1 (Short)"."""
    options = options or Algorithm1Options()
    sensors = np.asarray(field.sensors, dtype=float)
    m = len(sensors)
    if m == 0:
        raise InputError("field.n_sensors: the field has no sensors to cluster")
    f = scenario.cluster.capacity
    ks = options.k_range(m, f)
    rng = np.random.default_rng(scenario.seed)
    start = time.perf_counter()
    area = (field.width_m, field.height_m)
    total_iterations = 0
    capped = 0
    for init in options.starts():
        starts = dataclasses.replace(options, init=init)
        for k in ks:
            check_time(options, start, "Algorithm 1")
            centres, assignment, used = capacitated_kmeans(
                sensors, k, scenario.cluster.range_m, f, rng, area, starts
            )
            total_iterations += used
            capped += used == options.max_iterations
            if not np.any(assignment == UNASSIGNED):
                clustering = _finish(
                    sensors,
                    centres,
                    assignment,
                    "algo1-short",
                    start,
                    ks.start,
                    k,
                    total_iterations,
                    capped,
                )
                return with_start_note(clustering, init, options.init, ks.stop - 1)
    raise InputError(
        f"Algorithm 1 left sensors unassigned with every k up to {ks.stop - 1} CHs, started "
        f"{' and '.join(START_WORDS[s] for s in options.starts())} (d_th = "
        f"{scenario.cluster.range_m:g} m, F = {f}); 'hca' or 'milp' still cluster this field"
    )


START_WORDS = {"area": "uniformly in the area", "sensors": "at sensors"}


def with_start_note(clustering: Clustering, used: str, first: str, k_max: int) -> Clustering:
    """The clustering with ``details["init"]``, and a message when the first start failed."""
    info = clustering.info
    if info is None:
        return clustering
    message = info.message
    if used != first:
        message = (
            f"started {START_WORDS[first]}, sensors were left unassigned with every k up to "
            f"{k_max}; the CHs were started {START_WORDS[used]} instead"
        )
    record = dataclasses.replace(info, message=message, details={**info.details, "init": used})
    return Clustering(clustering.ch_positions, clustering.assignment, clustering.method, record)


def _finish(
    sensors: NDArray[np.float64],
    centres: NDArray[np.float64],
    assignment: NDArray[np.int64],
    method: str,
    start: float,
    k0: int,
    k: int,
    iterations: int,
    capped: int,
) -> Clustering:
    details: dict[str, object] = {
        "k_start": k0,
        "k_final": k,
        "empty_chs_dropped": int(len(centres) - len(np.unique(assignment))),
        "iterations": iterations,
        "k_values_hitting_iteration_cap": capped,
    }
    return heuristic_clustering(method, sensors, centres, assignment, start, details)


def heuristic_clustering(
    method: str,
    sensors: NDArray[np.float64],
    centres: NDArray[np.float64],
    assignment: NDArray[np.int64],
    start: float,
    details: dict[str, object],
) -> Clustering:
    """A heuristic's clustering and record; CHs left without members are dropped (they
    serve no sensor and would cost a visit)."""
    used = np.unique(assignment)
    remap = np.full(len(centres), UNASSIGNED, dtype=np.int64)
    remap[used] = np.arange(len(used))
    clustering = Clustering(centres[used], remap[assignment], method)
    info = SolveInfo(
        method=method,
        termination=Termination.COMPLETED,
        status=SolutionStatus.FEASIBLE,
        objective=float(clustering.n_chs),
        runtime_s=time.perf_counter() - start,
        details={**details, "sum_squared_distances_m2": clustering.sum_squared_distances(sensors)},
    )
    return Clustering(clustering.ch_positions, clustering.assignment, method, info)
