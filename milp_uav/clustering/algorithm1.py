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

The search over k (``search``):

- ``"linear"`` (default): the paper's loop, every k in turn from ceil(M / F), each k
  from its own random start, the first k that assigns every sensor kept. One generator,
  seeded by the scenario, draws the starts of k = k0, k0 + 1, ... in turn.
- ``"bisect"``: the same runs, but only O(log M) of them: k grows by 1, 2, 4, ... until a
  k assigns every sensor, then bisection between the last k that failed and that one.
  Each k is started exactly as the linear search would start it (the generator is
  advanced past the draws of the smaller k, not rerun: :class:`Starts`), so every run is
  one of the linear search's. It returns a k that assigns every sensor while k - 1 does
  not; the linear search's k is never larger, and equal when success is monotone in k.
  It is not monotone: each k has its own random start, and the linear search keeps the
  first lucky one (paper's field, seed 1: k = 46 succeeds, 47-51 fail, 52-54 succeed).
  Measured on the paper's field, bisection keeps 58, 54 and 52 CHs where the paper's loop
  keeps 46, 45 and 42 (seeds 1-3), 180 against 104 with d_th = 400 m: not the default.

The linear search runs about M / F values of k, each a K-means over M sensors: its cost
grows as M^2. A field of more than ``tile_sensors`` sensors (default 4,000, twice the
paper's) is therefore cut into tiles of at most that many, and each tile searched on its
own, with its own generator (:mod:`milp_uav.clustering.tiles`): cost and memory grow as
M. On the paper's fields (one tile, the whole area, the scenario's seed) the result is
the paper's loop as it always ran here, to the bit. On a tiled field ``max_chs`` bounds
each tile's k.

Each K-means run costs O(M log k) per iteration (a k-d tree over the CHs), memory O(M).
A run stops as soon as an iteration leaves every assignment unchanged (the next one
would move no CH), which gives the same CHs, assignment and iteration count as running
that iteration. The means are summed in sensor order (``bincount``), as before.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.tiles import DEFAULT_TILE_SENSORS, join_tiles, split_tiles, tile_seed
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario

INIT_METHODS = ("area", "sensors")
T = TypeVar("T")
SEARCHES = ("linear", "bisect")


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
    ``search`` is how k is searched: "linear" (the paper's loop) or "bisect";
    ``tile_sensors`` the most sensors searched together (None: the whole field at once);
    see the module's docstring.
    """

    max_iterations: int = 300
    tolerance_m: float = 1e-6
    max_chs: int | None = None  # default: M (more CHs than sensors leave some empty)
    init: str = "area"
    time_limit_s: float | None = None
    search: str = "linear"
    tile_sensors: int | None = DEFAULT_TILE_SENSORS

    def __post_init__(self) -> None:
        if self.search not in SEARCHES:
            raise InputError(
                f"search {self.search!r} not understood; use one of {', '.join(SEARCHES)}"
            )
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
        if self.tile_sensors is not None and self.tile_sensors < 1:
            raise InputError(f"tile_sensors: must be >= 1, got {self.tile_sensors}")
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
    return capacity_rule(nearest, nearest_d <= range_m, len(centres), capacity)


def capacity_rule(
    nearest: NDArray[np.int64], in_range: NDArray[np.bool_], k: int, capacity: int
) -> NDArray[np.int64]:
    """Each sensor in range of its nearest CH joins it unless F sensors before it did."""
    assignment = np.full(len(nearest), UNASSIGNED, dtype=np.int64)
    candidates = np.flatnonzero(in_range)
    choice = nearest[candidates]
    if not len(choice) or np.bincount(choice, minlength=k).max() <= capacity:
        assignment[candidates] = choice  # no CH is over capacity: the common case
        return assignment
    # rank of each candidate among those choosing the same CH, in sensor order
    order = np.lexsort((candidates, choice))
    chosen = choice[order]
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
    labels = assignment[ok]
    counts = np.bincount(labels, minlength=k)
    # bincount adds in sensor order, as a sequential loop would: the same sums to the bit
    sums = np.column_stack(
        [np.bincount(labels, weights=sensors[ok, axis], minlength=k) for axis in (0, 1)]
    )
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
    return settle(sensors, centres, range_m, capacity, options)


def settle(
    sensors: NDArray[np.float64],
    centres: NDArray[np.float64],
    range_m: float,
    capacity: int,
    options: Algorithm1Options,
) -> tuple[NDArray[np.float64], NDArray[np.int64], int]:
    """Lines 9-25 from given CH locations: (centres, assignment, iterations used)."""
    assignment = capacitated_nearest_assignment(sensors, centres, range_m, capacity)
    for iteration in range(1, options.max_iterations + 1):
        new = _means(sensors, assignment, centres)
        moved = float(np.max(np.linalg.norm(new - centres, axis=1)))
        centres = new
        previous = assignment
        assignment = capacitated_nearest_assignment(sensors, centres, range_m, capacity)
        if moved <= options.tolerance_m:
            return centres, assignment, iteration
        if np.array_equal(assignment, previous):
            # the next iteration would give the same means (moved = 0) and stop there
            return centres, assignment, min(iteration + 1, options.max_iterations)
    return centres, assignment, options.max_iterations


class Starts:
    """The initial CH locations of every (start, k) as the linear search draws them.

    The linear search draws from one generator seeded by the scenario: the area start of
    k = k0, k0 + 1, ... in turn (2k uniform numbers each), then, if every k failed, the
    sensor start of k = k0, k0 + 1, ... The area start of any k is reached by advancing
    the generator past the draws before it; the sensor start (a choice without
    replacement, whose draws vary) by replaying the draws from the nearest k seen.
    """

    def __init__(
        self,
        sensors: NDArray[np.float64],
        area: tuple[float, float],
        seed: int | np.random.SeedSequence,
        ks: range,
        starts: tuple[str, ...],
    ) -> None:
        self.sensors, self.area, self.seed, self.ks, self.starts = sensors, area, seed, ks, starts
        self._states: dict[int, Mapping[str, Any]] = {}  # sensor start: generator state at k

    def _area_draws(self, k: int) -> int:
        """Numbers drawn by the area starts of k0, ..., k - 1."""
        k0 = self.ks.start
        return (k - k0) * (k0 + k - 1)  # 2 * (k0 + ... + k - 1)

    def centres(self, init: str, k: int) -> NDArray[np.float64]:
        bits = np.random.PCG64(self.seed)  # what default_rng(seed) draws from
        rng = np.random.Generator(bits)
        if init == "area":
            bits.advance(self._area_draws(k))
            return initial_centres(self.sensors, k, rng, self.area, "area")
        seen = [j for j in self._states if j <= k]
        if seen:
            j = max(seen)
            rng.bit_generator.state = self._states[j]
        else:
            j = self.ks.start
            if self.starts[0] == "area":  # the sensor start follows every area start
                bits.advance(self._area_draws(self.ks.stop))
        for i in range(j, k):
            self._states[i] = rng.bit_generator.state
            initial_centres(self.sensors, i, rng, self.area, "sensors")
        self._states[k] = rng.bit_generator.state
        return initial_centres(self.sensors, k, rng, self.area, "sensors")


def search_k(
    ks: range, search: str, run: Callable[[int], T | None], check: Callable[[], None]
) -> T | None:
    """The result of the k kept by the search, None if no k succeeded.

    ``run(k)`` is the result of k, None if it failed; ``check()`` raises once time is up.
    Linear: the first k of ``ks`` that succeeds. Bisect: k grows by 1, 2, 4, ... until it
    succeeds (at most to the last k), then bisection between the last failure and it.
    """
    results: dict[int, T | None] = {}

    def attempt(k: int) -> T | None:
        check()
        results[k] = run(k)
        return results[k]

    if search == "linear":
        for k in ks:
            if (found := attempt(k)) is not None:
                return found
        return None
    failed, step, k = ks.start - 1, 1, ks.start
    while attempt(k) is None:
        if k == ks.stop - 1:
            return None
        failed, k = k, min(k + step, ks.stop - 1)
        step *= 2
    good = k
    while good - failed > 1:
        mid = (good + failed) // 2
        if attempt(mid) is None:
            failed = mid
        else:
            good = mid
    return results[good]


# A run of one k from given CH locations: (centres, assignment, iterations, success).
RunK = Callable[
    [NDArray[np.float64], NDArray[np.float64]],
    tuple[NDArray[np.float64], NDArray[np.int64], int, bool],
]


@dataclass(frozen=True)
class SearchResult:
    """The CHs and assignment of the search over k, tile by tile put together, and its record."""

    centres: NDArray[np.float64]
    assignment: NDArray[np.int64]
    details: dict[str, object]
    init: str  # "sensors" if some tile had to start at sensors
    k_max: int  # the largest k the fallen-back tiles tried


def search_field(
    scenario: Scenario,
    field: SensorField,
    options: Algorithm1Options,
    method: str,
    run_k: RunK,
    failure: Callable[[int], str],
) -> SearchResult:
    """The search over k of the K-means family, on each tile of the field (one if it fits).

    ``run_k`` runs one k; ``failure(k_max)`` is the error when every k fails on a tile.
    """
    sensors = np.asarray(field.sensors, dtype=float)
    m = len(sensors)
    if m == 0:
        raise InputError("field.n_sensors: the field has no sensors to cluster")
    f = scenario.cluster.capacity
    start = time.perf_counter()
    tiles = split_tiles(sensors, (field.width_m, field.height_m), options.tile_sensors or m)
    parts = []
    runs: list[int] = []  # iterations of every run
    k_start = k_final = k_max = 0
    used_sensors = False
    for number, tile in enumerate(tiles):
        local = sensors[tile.index] - np.asarray(tile.origin)
        ks = options.k_range(len(local), f)
        seed = tile_seed(scenario.seed, number, len(tiles))
        found, init = search_tile(
            Starts(local, tile.size, seed, ks, options.starts()),
            options,
            run_k,
            runs,
            lambda: check_time(options, start, method),
        )
        if found is not None and init != options.init:
            used_sensors, k_max = True, max(k_max, ks.stop - 1)
        if found is None:
            where = "" if len(tiles) == 1 else f"on tile {number + 1} of {len(tiles)}: "
            raise InputError(where + failure(ks.stop - 1))
        k_start += ks.start
        k_final += len(found[0])
        parts.append((tile, found[0] + np.asarray(tile.origin), found[1]))
    centres, assignment = join_tiles(parts, m)
    details: dict[str, object] = {
        "k_start": k_start,
        "k_final": k_final,
        "empty_chs_dropped": int(len(centres) - len(np.unique(assignment))),
        "iterations": sum(runs),
        "k_values_hitting_iteration_cap": sum(used == options.max_iterations for used in runs),
        "search": options.search,
        "k_values_run": len(runs),
        "tiles": len(tiles),
    }
    init = "sensors" if used_sensors else options.init
    return SearchResult(centres, assignment, details, init, k_max)


def search_tile(
    starts: Starts,
    options: Algorithm1Options,
    run_k: RunK,
    runs: list[int],
    check: Callable[[], None],
) -> tuple[tuple[NDArray[np.float64], NDArray[np.int64]] | None, str]:
    """One tile's search over k, start after start: (centres and assignment, or None; the
    start used). The iterations of every run are appended to ``runs``."""
    for init in options.starts():

        def run(k: int, init: str = init) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
            centres, assignment, used, ok = run_k(starts.sensors, starts.centres(init, k))
            runs.append(used)
            return (centres, assignment) if ok else None

        found = search_k(starts.ks, options.search, run, check)
        if found is not None:
            return found, init
    return None, options.starts()[-1]


def algorithm1_short(
    scenario: Scenario, field: SensorField, options: Algorithm1Options | None = None
) -> Clustering:
    """Algorithm 1 without the move towards the dock: "Algorithm 1 (Short)"."""
    options = options or Algorithm1Options()
    f, r = scenario.cluster.capacity, scenario.cluster.range_m
    start = time.perf_counter()

    def run_k(
        sensors: NDArray[np.float64], initial: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.int64], int, bool]:
        centres, assignment, used = settle(sensors, initial, r, f, options)
        return centres, assignment, used, not np.any(assignment == UNASSIGNED)

    def failure(k_max: int) -> str:
        return (
            f"Algorithm 1 left sensors unassigned with every k up to {k_max} CHs, started "
            f"{' and '.join(START_WORDS[s] for s in options.starts())} (d_th = "
            f"{r:g} m, F = {f}); 'hca' or 'milp' still cluster this field"
        )

    found = search_field(scenario, field, options, "Algorithm 1", run_k, failure)
    sensors = np.asarray(field.sensors, dtype=float)
    clustering = heuristic_clustering(
        "algo1-short", sensors, found.centres, found.assignment, start, found.details
    )
    return with_start_note(clustering, found.init, options.init, found.k_max)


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
