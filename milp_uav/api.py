"""The front door's own functions: typed keywords over the package's entry points.

``milp_uav`` re-exports them with the rest of the public API; each one calls the entry
point it names and adds no logic beyond filling defaults.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Unpack

from milp_uav.defaults import DEFAULT_CLUSTERING, DEFAULT_ROUTER

if TYPE_CHECKING:
    from milp_uav.check import Violation
    from milp_uav.clustering.keywords import ClusteringKeywords, ClusteringOptions
    from milp_uav.field import SensorField
    from milp_uav.pipeline import PipelineResult
    from milp_uav.problems.clustering import Clustering
    from milp_uav.problems.routing import RoutingInstance
    from milp_uav.routing.base import RoutingSolution
    from milp_uav.routing.keywords import RouterKeywords
    from milp_uav.scenario import Scenario
    from milp_uav.sensor_files import SensorFile
    from milp_uav.solution import SolutionDocument


def load_scenario(
    path: str | Path | None = None, changes: Mapping[str, Any] | None = None
) -> Scenario:
    """Read a scenario from TOML, or take the default one, and change some of its values.

    Parameters
    ----------
    path : str or Path, optional
        A scenario file (TOML, one table per group); default: the paper's Table I
        (``instances/paper-default.toml``).
    changes : mapping, optional
        Values to change, by key: ``"uav.battery_mah"``, or ``"battery_mah"`` where the
        name is unique (``milp-uav scenario --keys`` lists them all).

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        An unknown key, a value of the wrong type or out of range, named with its key (and
        its line in the file).
    InputError
        A file that cannot be read or is not TOML.

    Examples
    --------
    >>> from milp_uav import load_scenario
    >>> load_scenario(changes={"battery_mah": 2500}).uav.battery_mah
    2500.0
    """
    from milp_uav.scenario import Scenario

    scenario = Scenario.from_toml(path) if path is not None else Scenario.default()
    return scenario.replace(**changes) if changes else scenario


def plan(
    scenario: Scenario | None = None,
    clustering: str = DEFAULT_CLUSTERING,
    router: str = DEFAULT_ROUTER,
    *,
    routing_time_limit_s: float | None = None,
    clustering_options: ClusteringOptions | None = None,
    routing_options: RouterKeywords | None = None,
    sensors: SensorFile | None = None,
) -> PipelineResult:
    """Plan a mission: sensor field, cluster heads, UAV routes, one solution document.

    The same job as ``milp-uav run``: :func:`run_pipeline` with typed options.

    Parameters
    ----------
    scenario : Scenario, optional
        The scenario; default: the paper's Table I.
    clustering : str, default "algo1"
        The clustering method (see :func:`cluster`).
    router : str, default "tabu"
        The router (see :func:`route`).
    routing_time_limit_s : float, optional
        The router's time limit in seconds (its own default when omitted).
    clustering_options : dict, optional
        Keywords of :func:`cluster` (``time_limit_s``, ``seed`` and the method's own).
    routing_options : dict, optional
        Keywords of :func:`route` beyond the time limit (``solution_limit``, ``seed``, ...).
    sensors : SensorFile, optional
        A field of the user's (:func:`read_sensor_file`, as ``milp-uav run --sensors``);
        its scenario, which carries the file's field, replaces ``scenario``.

    Returns
    -------
    PipelineResult
        ``document`` (the :class:`SolutionDocument`: field, CHs, routes, unvisited CHs,
        totals, one solve record per stage), and the ``field``, ``clustering``, routing
        ``instance`` and ``routing`` solution it was made from, with ``timings_s``.

    Raises
    ------
    InputError
        A method or router not understood, or an option it does not take.

    See Also
    --------
    check_solution : the independent checker of the document.

    Examples
    --------
    >>> from milp_uav import check_solution, load_scenario, plan
    >>> scenario = load_scenario(changes={"n_sensors": 60, "width_m": 1200.0,
    ...                                   "height_m": 1200.0})
    >>> result = plan(scenario, routing_options={"solution_limit": 20})
    >>> check_solution(result)
    []
    """
    from milp_uav.pipeline import run_pipeline
    from milp_uav.scenario import Scenario

    if sensors is not None:
        scenario = sensors.scenario
    return run_pipeline(
        scenario if scenario is not None else Scenario.default(),
        clustering,
        router,
        routing_time_limit_s=routing_time_limit_s,
        clustering_options=dict(clustering_options or {}),
        routing_options=dict(routing_options or {}),
        field=None if sensors is None else sensors.field,
        field_notes=() if sensors is None else sensors.notes,
    )


def cluster(
    scenario: Scenario,
    field: SensorField,
    method: str = DEFAULT_CLUSTERING,
    *,
    time_limit_s: float | None = None,
    seed: int | None = None,
    **options: Unpack[ClusteringKeywords],
) -> Clustering:
    """Place cluster heads over the sensor field and assign every sensor to one (P2).

    Parameters
    ----------
    scenario : Scenario
        The scenario: the range d_th and capacity F of a cluster, the area, the dock.
    field : SensorField
        The sensors' positions, e.g. ``generate_field(scenario)``.
    method : str, default "algo1"
        One of ``CLUSTERING_METHODS``: ``algo1`` (the paper's Algorithm 1, CHs then moved
        towards the dock), ``algo1-short`` (without the move), ``kmeans``, ``hca`` or
        ``milp`` (the exact MILP on HiGHS, warm-started from Algorithm 1).
    time_limit_s : float, optional
        ``milp``: the limit of the whole call, warm start included (default 120 s);
        ``algo1``, ``algo1-short``, ``kmeans``: the limit of the search for the number of
        CHs (default none). ``hca`` takes none.
    seed : int, optional
        The seed of the random starts (every method but ``hca``, which has none);
        default: the scenario's seed.
    **options
        The method's own options, typed in
        :class:`~milp_uav.clustering.keywords.ClusteringKeywords`: ``relocation``
        ('socp' or 'stepwise') and ``step_m`` (``algo1``); ``max_iterations``,
        ``tolerance_m``, ``max_chs``, ``init`` (``algo1``, ``algo1-short``, ``kmeans``);
        ``linkage`` (``hca``); ``grid_step_m``, ``formulation``, ``linking``,
        ``threads``, ``mip_rel_gap``, ``log``, ... (``milp``).

    Returns
    -------
    Clustering
        The CH positions, each sensor's CH and the solve record (``info``).

    Raises
    ------
    InputError
        An unknown method, an option the method does not take, an option out of range,
        or an area over 1e100 m on a side.

    Examples
    --------
    >>> from milp_uav import cluster, generate_field, load_scenario
    >>> scenario = load_scenario(changes={"n_sensors": 40})
    >>> clustering = cluster(scenario, generate_field(scenario), "algo1-short")
    >>> bool(clustering.sizes().max() <= scenario.cluster.capacity)
    True
    """
    from milp_uav import clustering as methods

    extra: dict[str, Any] = dict(options)
    if time_limit_s is not None:
        extra["time_limit_s"] = time_limit_s
    if seed is not None:
        extra["seed"] = seed
    return methods.cluster(scenario, field, method, **extra)


def route(
    instance: RoutingInstance,
    router: str = DEFAULT_ROUTER,
    *,
    time_limit_s: float | None = None,
    warm_start: RoutingSolution | None = None,
    **options: Unpack[RouterKeywords],
) -> RoutingSolution:
    """Route vehicles over a routing instance with the named router (P4).

    Parameters
    ----------
    instance : RoutingInstance
        The generic routing instance: node 0 the depot (the dock), nodes 1.. the
        customers (the CHs); e.g. ``uav_routing_instance(scenario, ch_positions)``.
    router : str, default "tabu"
        One of ``ROUTERS``: ``milp``, ``sp``, ``cg`` (exact, on HiGHS); ``tabu``, ``sa``,
        ``gls``, ``generic-tabu``, ``greedy``, ``auto`` (OR-Tools); ``pyvrp``; ``vrpsolver``
        (a peer exact router, cost-only instances, ``milp-uav[peer]``).
    time_limit_s : float, optional
        The limit of the whole call in seconds, an exact router's warm start included;
        default 10 s for the heuristics, 60 s for the exact routers.
    warm_start : RoutingSolution, optional
        The start of an exact router; default: a short OR-Tools GLS run (at most 2 s and
        a tenth of the limit). The heuristics ignore it.
    **options
        The router's own options, typed in
        :class:`~milp_uav.routing.keywords.RouterKeywords`: ``solution_limit`` (OR-Tools,
        a deterministic budget), ``max_iterations`` and ``seed`` (PyVRP), ``mip_rel_gap``
        and ``threads`` (exact routers), ``max_routes`` (``sp``), ``log`` or
        ``log_search`` (the solver's log), ...

    Returns
    -------
    RoutingSolution
        The routes (customer nodes in visiting order), their value on the instance
        (``served``, ``vehicles``, ``cost``, ``feasible``) and the solve record ``info``
        (termination, status, bound, gap).

    Raises
    ------
    InputError
        An unknown router, an option the router does not take, or one out of range.

    Examples
    --------
    >>> from milp_uav import Scenario, route, uav_routing_instance
    >>> import numpy as np
    >>> chs = np.array([[1000.0, 1600.0], [400.0, 1000.0]])
    >>> instance = uav_routing_instance(Scenario(), chs)
    >>> solution = route(instance, "sp", time_limit_s=10.0)
    >>> solution.info.termination.value, solution.value.served
    ('optimal', 2)
    """
    from milp_uav import routing

    return routing.route(
        instance, router, time_limit_s=time_limit_s, warm_start=warm_start, **options
    )


def check_solution(solution: SolutionDocument | PipelineResult | str | Path) -> list[Violation]:
    """Check a solution independently: every constraint recomputed from the scenario.

    :func:`milp_uav.check.check_solution` on a document, a plan's result or a solution
    file. (The front door has no ``check``: that name is the checker's module.)

    Parameters
    ----------
    solution : SolutionDocument, PipelineResult, str or Path
        The solution document, the result of :func:`plan`, or a JSON file written by
        ``SolutionDocument.write`` or ``milp-uav run --json``.

    Returns
    -------
    list of Violation
        Each violated constraint, with its tag, where it fails and by how much; empty
        when the solution is valid.

    Raises
    ------
    DocumentError
        A file that is not a solution document, named with the key at fault.

    Examples
    --------
    >>> from milp_uav import check_solution, plan
    >>> check_solution(plan())
    []
    """
    from milp_uav import check
    from milp_uav.solution import SolutionDocument

    if isinstance(solution, str | Path):
        return check.check_solution(SolutionDocument.read(solution))
    document = solution if isinstance(solution, SolutionDocument) else solution.document
    return check.check_solution(document)
