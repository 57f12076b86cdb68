"""Methods for P2: place cluster heads and assign sensors (range d_th, capacity F).

:func:`cluster` dispatches by name; every method returns a
:class:`~milp_uav.problems.clustering.Clustering` with its solve record.

- ``algo1``: the paper's Algorithm 1, CHs then moved towards the dock (exact SOCP);
- ``algo1-short``: Algorithm 1 without that move;
- ``kmeans``: the K-means method of Alfattani et al. 2019;
- ``hca``: hierarchical clustering cut to meet range and capacity;
- ``milp``: the exact capacitated assignment MILP on HiGHS, warm-started from Algorithm 1;
  its time limit bounds the whole call, warm start included. ``algorithm="branch_price"``
  solves the same assignment model by branch-and-price instead
  (:mod:`milp_uav.clustering.branch_price`); ``regions="on"`` solves it region by region
  with a bound for the whole field (:mod:`milp_uav.clustering.regions`).

A range beyond the field's diagonal reaches every sensor from anywhere in the area: it
is replaced by the diagonal (the same clusterings, finite arithmetic). An area larger
than 1e100 m on a side is refused: squared distances would overflow.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np

from milp_uav.defaults import DEFAULT_CLUSTERING
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.options import options_object, refuse_foreign
from milp_uav.problems.clustering import Clustering
from milp_uav.scenario import Scenario

CLUSTERING_METHODS = ("algo1", "algo1-short", "kmeans", "hca", "milp")
HCA_OPTIONS = ("linkage", "tile_sensors")  # hca is deterministic and fast: no seed, no time limit
# Largest side of the area, in metres: squared distances of larger ones overflow a double.
MAX_EXTENT_M = 1e100
# Share of the exact method's time limit its warm start (Algorithm 1) may use.
WARM_START_SHARE = 0.5
# About how long loading the cone modeller (cvxpy) for the move towards the dock takes.
CONE_IMPORT_S = 2.0


def cluster(
    scenario: Scenario, field: SensorField, method: str = DEFAULT_CLUSTERING, **options: Any
) -> Clustering:
    """Cluster the field with the named method (see ``CLUSTERING_METHODS``).

    Options by method: ``relocation`` ('socp' or 'stepwise') and ``step_m`` for algo1;
    ``linkage`` and ``tile_sensors`` for hca; the fields of
    :class:`~milp_uav.clustering.exact.ExactClusteringOptions` (``time_limit_s``,
    ``grid_step_m``, ``linking``, ...) for milp; ``max_iterations``, ``tolerance_m``,
    ``max_chs``, ``init``, ``search``, ``tile_sensors``, ``time_limit_s`` for the K-means
    family. A keyword the method does not take is refused by name; ``seed`` (every method
    but hca) replaces the scenario's seed for the random starts. :func:`milp_uav.cluster`
    is the same call with the keywords typed.
    """
    from milp_uav.clustering.algorithm1 import Algorithm1Options, algorithm1_short
    from milp_uav.clustering.baselines import hca, kmeans_alfattani
    from milp_uav.clustering.exact import ExactClusteringOptions
    from milp_uav.clustering.relocation import DEFAULT_RELOCATION, move_towards_dock

    began = time.perf_counter()
    if method not in CLUSTERING_METHODS:
        raise InputError(
            f"clustering method {method!r} not understood; use one of "
            f"{', '.join(CLUSTERING_METHODS)}"
        )
    what = f"clustering method {method!r}"
    if method == "hca":
        refuse_foreign(what, options, HCA_OPTIONS)
        return hca(computable_scenario(scenario, field), field, **options)
    seed = options.pop("seed", None)
    if seed is not None:
        scenario = scenario.replace(seed=seed)
    scenario = computable_scenario(scenario, field)
    if method == "kmeans":
        return kmeans_alfattani(scenario, field, options_object(Algorithm1Options, what, options))
    if method == "milp":
        from milp_uav.clustering.regions import regional_clustering, uses_regions

        exact = options_object(ExactClusteringOptions, what, options)
        if uses_regions(exact, field):
            return regional_clustering(scenario, field, exact, started=began)
        return exact_with_warm_start(scenario, field, exact, began)
    relocation = options.pop("relocation", DEFAULT_RELOCATION)
    step_m = options.pop("step_m", 1.0)
    short = algorithm1_short(scenario, field, options_object(Algorithm1Options, what, options))
    if method == "algo1-short":
        return short
    return move_towards_dock(scenario, field, short, relocation, step_m)


def exact_with_warm_start(
    scenario: Scenario, field: SensorField, options: Any, began: float
) -> Clustering:
    """The exact P2 (``options``: ExactClusteringOptions) warm-started from Algorithm 1,
    its time limit counted from ``began``."""
    from milp_uav.clustering.exact import exact_clustering

    # Half the time at most for the start: without it, a short limit could end with
    # nothing; beyond it, the MILP would have no time.
    start = _warm_start(scenario, field, WARM_START_SHARE * options.time_limit_s)
    return exact_clustering(scenario, field, options, start, started=began)


def computable_scenario(scenario: Scenario, field: SensorField) -> Scenario:
    """The scenario with a range beyond the area's diagonal replaced by it; a huge area refused."""
    width, height = field.width_m, field.height_m
    sensors = np.asarray(field.sensors, dtype=float).reshape(-1, 2)
    if sensors.size:
        width = max(width, float(np.ptp(np.append(sensors[:, 0], [0.0, width]))))
        height = max(height, float(np.ptp(np.append(sensors[:, 1], [0.0, height]))))
    if not max(width, height) <= MAX_EXTENT_M:
        raise InputError(
            f"field.width_m, field.height_m: an area of {width:g} x {height:g} m is beyond "
            f"what the clustering methods compute with (squared distances overflow); "
            f"keep each side at most {MAX_EXTENT_M:g} m"
        )
    diagonal = math.hypot(width, height)
    if scenario.cluster.range_m <= diagonal:
        return scenario
    return scenario.replace(**{"cluster.range_m": diagonal})


def _warm_start(scenario: Scenario, field: SensorField, time_limit_s: float) -> Clustering | None:
    """Algorithm 1 as the MILP's start, within ``time_limit_s``; None if it found none.

    Its CHs moved towards the dock are the start when the move fits in the time too (they
    make better candidate sites than the unmoved ones on the fields measured), else the
    unmoved ones (Algorithm 1 (Short)).
    """
    from milp_uav.clustering.algorithm1 import Algorithm1Options, algorithm1_short
    from milp_uav.clustering.relocation import move_towards_dock

    began = time.perf_counter()
    try:
        short = algorithm1_short(scenario, field, Algorithm1Options(time_limit_s=time_limit_s))
    except InputError:
        return None
    # the move solves a small cone program per CH, about as long as Algorithm 1 took,
    # after loading the cone modeller (about 2 s) if that was not done yet
    elapsed = time.perf_counter() - began
    if 2 * elapsed + (0.0 if "cvxpy" in sys.modules else CONE_IMPORT_S) > time_limit_s:
        return short
    return move_towards_dock(scenario, field, short, "socp", 1.0)
