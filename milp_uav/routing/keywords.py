"""The keyword arguments of :func:`milp_uav.route` (over ``milp_uav.routing.route``), typed.

Each router reads the fields of its own options class; a keyword another router reads is
refused at run time. ``time_limit_s`` and ``warm_start`` are parameters of ``route``
itself. A test keeps these names and types equal to the options classes' fields.
"""

from __future__ import annotations

from typing import Any

from milp_uav.options import SolverKeywords


class RouterKeywords(SolverKeywords, total=False):
    """Every router option but the time limit; each router takes its own subset.

    OR-Tools (``tabu``, ``sa``, ``gls``, ``generic-tabu``, ``greedy``, ``auto``):
    ``solution_limit``, ``first_solution``, ``time_scale``, ``resource_scale``,
    ``cost_scale``, ``log_search``. PyVRP: ``max_iterations``, ``seed``, the three scales,
    ``log`` (``solution_limit`` is accepted and ignored, so that one budget fits every
    heuristic). ``milp``: ``mip_rel_gap``, ``threads``, ``fleet_rows``, ``two_cycle_rows``,
    ``log``, ``highs_options``. ``sp``: ``max_routes``, ``enumeration_seconds``,
    ``mip_rel_gap``, ``threads``, ``log``, ``highs_options``. ``cg``: ``ng_size``,
    ``max_labels``, ``columns_per_iteration``, ``integer_master_share``, ``details``.
    ``bpc``: ``ng_size``, ``heuristic_labels``, ``max_labels``, ``columns_per_iteration``,
    ``cut_rounds``, ``max_subset_rows``, ``node_limit``, ``master_milp_every``, ``smoothing``,
    ``dive_nodes``, ``dive_discrepancy``, ``dive_depth``, ``enumeration_routes``,
    ``node_enumeration_routes``, ``details``; ``exact``: those and ``max_routes``,
    ``enumeration_seconds``. ``vrpsolver`` (the peer): ``log``. The three exact routers
    share the solver settings of :class:`milp_uav.solve.SolverOptions` (``mip_rel_gap``,
    ``threads``, ``log``, ``highs_options``, ``solver``, ``solver_options``).
    """

    # OR-Tools
    solution_limit: int | None
    first_solution: str
    log_search: bool
    # OR-Tools and PyVRP: integer units per second, resource unit and cost unit
    time_scale: float | None
    resource_scale: float | None
    cost_scale: float | None
    # PyVRP
    max_iterations: int | None
    seed: int
    # the exact routers
    fleet_rows: bool
    two_cycle_rows: bool
    max_routes: int
    enumeration_seconds: float
    ng_size: int | None
    max_labels: int
    columns_per_iteration: int
    integer_master_share: float
    heuristic_labels: int
    cut_rounds: int
    max_subset_rows: int
    node_limit: int
    master_milp_every: int
    smoothing: float
    dive_nodes: int
    dive_discrepancy: int
    dive_depth: int
    enumeration_routes: int
    node_enumeration_routes: int
    details: dict[str, Any]
