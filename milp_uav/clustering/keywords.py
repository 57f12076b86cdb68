"""The keyword arguments of :func:`milp_uav.cluster` (over ``milp_uav.clustering.cluster``), typed.

Each method reads its own options; a keyword another method reads is refused at run time.
``time_limit_s`` and ``seed`` are parameters of ``cluster`` itself. A test keeps these
names and types equal to the options classes' fields.
"""

from __future__ import annotations

from milp_uav.options import SolverKeywords


class ClusteringKeywords(SolverKeywords, total=False):
    """Every clustering option but the time limit and the seed; each method takes its own.

    ``algo1``, ``algo1-short`` and ``kmeans``: the fields of
    :class:`~milp_uav.clustering.algorithm1.Algorithm1Options` (``max_iterations``,
    ``tolerance_m``, ``max_chs``, ``init``, ``search``, ``tile_sensors``); ``algo1`` also
    ``relocation`` ('socp' or 'stepwise') and ``step_m`` for the move towards the dock
    (``algo1-short`` accepts and ignores them). ``hca``: ``linkage``, ``tile_sensors``.
    ``milp``: the fields of
    :class:`~milp_uav.clustering.exact.ExactClusteringOptions` (``grid_step_m``,
    ``formulation``, ``algorithm``, ``linking``, ``threads``, ``mip_rel_gap``, ``log``, ...).
    """

    # Algorithm 1 and K-means
    max_iterations: int
    tolerance_m: float
    max_chs: int | None
    init: str
    search: str
    # Algorithm 1, K-means and HCA: tiles of a large field
    tile_sensors: int | None
    # Algorithm 1's move towards the dock
    relocation: str
    step_m: float
    # HCA
    linkage: str
    # the exact MILP
    grid_step_m: float
    sensor_sites: bool
    linking: str
    cover_rows: bool
    objective: str
    level1_share: float
    formulation: str
    bound_share: float
    algorithm: str
    node_limit: int
    regions: str
    region_size_m: float | None
    workers: int


class ClusteringOptions(ClusteringKeywords, total=False):
    """The clustering options of :func:`milp_uav.plan`: the method's own, a limit, a seed."""

    time_limit_s: float
    seed: int
