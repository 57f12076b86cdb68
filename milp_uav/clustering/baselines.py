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
- **Large fields**: both run on tiles of at most 4,000 sensors
  (:mod:`milp_uav.clustering.tiles`), the paper's field being one tile. HCA's linkage
  holds every pairwise distance of the sensors it clusters, M^2 / 2 numbers and a copy:
  8.0 GB measured at 32,000 sensors on the whole field (about 80 GB at 100,000), at
  most about 0.13 GB per tile of 4,000.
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
    heuristic_clustering,
    nearest_centre,
    search_field,
    with_start_note,
)
from milp_uav.clustering.tiles import DEFAULT_TILE_SENSORS, join_tiles, split_tiles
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
    """The K-means method of Alfattani et al. 2019 with the capacity rule of Algorithm 1.

    The search over k, its starts and the tiles of a large field are Algorithm 1's
    (:func:`~milp_uav.clustering.algorithm1.search_field`).
    """
    options = options or Algorithm1Options()
    f, r = scenario.cluster.capacity, scenario.cluster.range_m
    start = time.perf_counter()

    def run_k(
        sensors: NDArray[np.float64], initial: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.int64], int, bool]:
        centres, labels, used = lloyd_kmeans(
            sensors, initial, options.max_iterations, options.tolerance_m
        )
        if np.any(np.linalg.norm(sensors - centres[labels], axis=1) > r):
            return centres, labels, used, False
        assignment = capacitated_nearest_assignment(sensors, centres, r, f)
        return centres, assignment, used, not np.any(assignment == UNASSIGNED)

    def failure(k_max: int) -> str:
        return (
            f"K-means left sensors out of range or over capacity with every k up to "
            f"{k_max}, started {' and '.join(START_WORDS[s] for s in options.starts())} "
            f"(d_th = {r:g} m, F = {f}); 'hca' or 'milp' still cluster this field"
        )

    found = search_field(scenario, field, options, "K-means", run_k, failure)
    clustering = heuristic_clustering(
        "kmeans", _sensors(field), found.centres, found.assignment, start, found.details
    )
    return with_start_note(clustering, found.init, options.init, found.k_max)


def hca(
    scenario: Scenario,
    field: SensorField,
    linkage: str = DEFAULT_LINKAGE,
    tile_sensors: int | None = DEFAULT_TILE_SENSORS,
) -> Clustering:
    """Hierarchical clustering cut at the fewest clusters that meet range and capacity.

    A field of more than ``tile_sensors`` sensors is cut into tiles of at most that many
    (:mod:`milp_uav.clustering.tiles`; None: never), each clustered and cut on its own:
    the linkage needs every pairwise distance of the sensors it clusters, M^2 / 2 numbers
    and a copy (about 80 GB at 100,000 sensors), a tile's at most ``tile_sensors``^2 / 2
    (0.13 GB with its copy at 4,000).
    """
    if linkage not in HCA_LINKAGES:
        raise InputError(
            f"HCA linkage {linkage!r} not understood; use one of {', '.join(HCA_LINKAGES)}"
        )
    if tile_sensors is not None and tile_sensors < 1:
        raise InputError(f"tile_sensors: must be >= 1, got {tile_sensors}")
    sensors = _sensors(field)
    m, f, r = len(sensors), scenario.cluster.capacity, scenario.cluster.range_m
    start = time.perf_counter()
    tiles = split_tiles(sensors, (field.width_m, field.height_m), tile_sensors or m)
    parts = []
    k0 = cuts = 0
    for tile in tiles:
        centres, labels, tile_k0, cut = _hca_cut(sensors[tile.index], f, r, linkage)
        parts.append((tile, centres, labels))
        k0, cuts = k0 + tile_k0, cuts + cut
    centres, assignment = join_tiles(parts, m)
    details: dict[str, object] = {"linkage": linkage, "k_start": k0, "cut_at": cuts}
    if len(tiles) > 1:
        details["tiles"] = len(tiles)
    return heuristic_clustering("hca", sensors, centres, assignment, start, details)


def _hca_cut(
    sensors: NDArray[np.float64], f: int, r: float, linkage: str
) -> tuple[NDArray[np.float64], NDArray[np.int64], int, int]:
    """The HCA tree of these sensors cut at the fewest clusters meeting range and capacity:
    (centres, labels, the first number of clusters tried, the number cut at)."""
    from scipy.cluster.hierarchy import fcluster
    from scipy.cluster.hierarchy import linkage as build_linkage

    m = len(sensors)
    if m == 1:
        return sensors.copy(), np.zeros(1, dtype=np.int64), 1, 1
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
            return centres, labels.astype(np.int64), k0, k
    raise AssertionError("unreachable: singletons always meet range and capacity")


def _sensors(field: SensorField) -> NDArray[np.float64]:
    sensors = np.asarray(field.sensors, dtype=float)
    if len(sensors) == 0:
        raise InputError("field.n_sensors: the field has no sensors to cluster")
    return sensors
