"""The paper's clustering baselines (Fig. 1): the K-means of Alfattani et al. 2019 and HCA.

Choices the paper leaves open, made explicit here:

- **K-means (Alfattani et al. 2019)**: plain K-means (Lloyd's iterations from seeded
  random initial centres, no constraint while it runs) re-run with k = ceil(M/F),
  ceil(M/F) + 1, ... until every sensor is within d_th of its centre. Capacity is then
  enforced as in Algorithm 1: each sensor joins its nearest centre if within range and
  the centre has room, in sensor order; k grows until no sensor is left over. As in
  Algorithm 1, centres start uniformly in the area and, if that fails with every k up
  to M, at random sensors (which succeeds by k = M: each sensor its own centre).
- **HCA**: agglomerative clustering of the sensors (scipy, complete linkage by default,
  which bounds cluster diameters and so suits a range constraint; Ward and others optional),
  computed once, then cut into k = ceil(M/F), ceil(M/F) + 1, ... clusters until every
  cluster has at most F members all within d_th of the cluster's mean, which becomes
  its CH. The tree is cut at a number of clusters (``fcluster(..., 'maxclust')``), the
  way the number of CHs is searched in the other methods.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.algorithm1 import (
    START_WORDS,
    Algorithm1Options,
    capacitated_nearest_assignment,
    check_time,
    heuristic_clustering,
    initial_centres,
    nearest_centre,
    with_start_note,
)
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.scenario import Scenario

HCA_LINKAGES = ("ward", "complete", "average", "single", "centroid")
DEFAULT_LINKAGE = "complete"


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
    sensors = np.asarray(field.sensors, dtype=float)
    if len(sensors) == 0:
        raise InputError("field.n_sensors: the field has no sensors to cluster")
    return sensors
