"""Today's Algorithm 1, K-means and HCA (as on main before the search over k and the
tiles), kept verbatim as the oracle the faster implementations are compared against.

Only the public names became private copies; the record (``_finish``, ``heuristic_clustering``,
the start note) is the package's, which the comparison does not depend on.
"""

# ruff: noqa

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.algorithm1 import (
    START_WORDS,
    Algorithm1Options,
    check_time,
    heuristic_clustering,
    with_start_note,
)
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.scenario import Scenario

HCA_LINKAGES = ("ward", "complete", "average", "single", "centroid")
DEFAULT_LINKAGE = "complete"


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


def lloyd_kmeans(
    points: NDArray[np.float64],
    centres: NDArray[np.float64],
    max_iterations: int,
    tolerance_m: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64], int]:
    """Plain K-means: nearest-centre assignment and mean update until the centres settle."""
    iteration = 0
    for iteration in range(1, max_iterations + 1):  # noqa: B007 - reported after the loop
        _, labels = nearest_centre(points, centres)
        counts = np.bincount(labels, minlength=len(centres))
        sums = np.zeros_like(centres)
        np.add.at(sums, labels, points)
        new = centres.copy()
        has = counts > 0
        new[has] = sums[has] / counts[has, None]
        moved = float(np.max(np.linalg.norm(new - centres, axis=1)))
        centres = new
        if moved <= tolerance_m:
            break
    return centres, nearest_centre(points, centres)[1], iteration


def kmeans_alfattani(
    scenario: Scenario, field: SensorField, options: Algorithm1Options | None = None
) -> Clustering:
    """The K-means method of Alfattani et al. 2019 with the capacity rule of Algorithm 1."""
    options = options or Algorithm1Options()
    sensors = _sensors(field)
    m, f, r = len(sensors), scenario.cluster.capacity, scenario.cluster.range_m
    rng = np.random.default_rng(scenario.seed)
    start = time.perf_counter()
    ks = options.k_range(m, f)
    area = (field.width_m, field.height_m)
    for init in options.starts():
        for k in ks:
            check_time(options, start, "K-means")
            initial = initial_centres(sensors, k, rng, area, init)
            centres, labels, _ = lloyd_kmeans(
                sensors, initial, options.max_iterations, options.tolerance_m
            )
            dist = np.linalg.norm(sensors - centres[labels], axis=1)
            if np.any(dist > r):
                continue
            assignment = capacitated_nearest_assignment(sensors, centres, r, f)
            if not np.any(assignment == UNASSIGNED):
                details: dict[str, object] = {"k_start": ks.start, "k_final": k}
                clustering = heuristic_clustering(
                    "kmeans", sensors, centres, assignment, start, details
                )
                return with_start_note(clustering, init, options.init, ks.stop - 1)
    raise InputError(
        f"K-means left sensors out of range or over capacity with every k up to "
        f"{ks.stop - 1}, started {' and '.join(START_WORDS[s] for s in options.starts())} "
        f"(d_th = {r:g} m, F = {f}); 'hca' or 'milp' still cluster this field"
    )


def hca(scenario: Scenario, field: SensorField, linkage: str = DEFAULT_LINKAGE) -> Clustering:
    """Hierarchical clustering cut at the fewest clusters that meet range and capacity."""
    from scipy.cluster.hierarchy import fcluster
    from scipy.cluster.hierarchy import linkage as build_linkage

    if linkage not in HCA_LINKAGES:
        raise InputError(
            f"HCA linkage {linkage!r} not understood; use one of {', '.join(HCA_LINKAGES)}"
        )
    sensors = _sensors(field)
    m, f, r = len(sensors), scenario.cluster.capacity, scenario.cluster.range_m
    start = time.perf_counter()
    if m == 1:
        return heuristic_clustering(
            "hca", sensors, sensors.copy(), np.zeros(1, dtype=np.int64), start, {}
        )
    tree = build_linkage(sensors, method=linkage)
    k0 = math.ceil(m / f)
    for k in range(k0, m + 1):
        # singletons always fit; older SciPy's maxclust may merge tied points even at k = m
        labels = fcluster(tree, t=k, criterion="maxclust") - 1 if k < m else np.arange(m)
        n = int(labels.max()) + 1
        counts = np.bincount(labels, minlength=n)
        if counts.max() > f:
            continue
        sums = np.zeros((n, 2))
        np.add.at(sums, labels, sensors)
        centres = sums / counts[:, None]
        if np.all(np.linalg.norm(sensors - centres[labels], axis=1) <= r):
            return heuristic_clustering(
                "hca",
                sensors,
                centres,
                labels.astype(np.int64),
                start,
                {"linkage": linkage, "k_start": k0, "cut_at": k},
            )
    raise AssertionError("unreachable: singletons always meet range and capacity")


def _sensors(field: SensorField) -> NDArray[np.float64]:
    return np.asarray(field.sensors, dtype=float)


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
