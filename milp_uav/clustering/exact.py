"""Exact P2: the capacitated assignment MILP on HiGHS, lexicographic by successive solves.

Level 1 minimises the number of open sites; level 2 minimises the sum of squared
sensor-CH distances (the paper's P2 objective) among solutions with that many sites.
Candidate sites are a grid (``grid_step_m``), optionally the sensor positions, and the
CHs of a warm-start clustering (so that the warm start, for example Algorithm 1, is a
feasible point of the model). The time limit bounds the whole call, every build and
solve included; reaching it returns the best solution found with its proven bound and
gap (the warm start, if the MILP found nothing). The result is OPTIMAL only when both
levels are proven; ``details["levels_proven"]`` says which are.

The same solver runs the p-median mode (a fixed number of sites, least cost), which is
how it is checked against the Osman-Christofides instances.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.clustering.cover import cover_clustering
from milp_uav.clustering.options import (
    AUTO_COVER_PAIRS,
    AUTO_COVER_SENSORS,
    MIN_SOLVE_S,
    ExactClusteringOptions,
    grid_sites,
)
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.objective import relative_gap
from milp_uav.problems.clustering import UNASSIGNED, Clustering, ClusteringInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario
from milp_uav.solve import SolverOptions, solve


@dataclass(frozen=True, eq=False)
class AssignmentResult:
    """Open sites and, per point, the index of its site (``UNASSIGNED`` without a solution)."""

    open_sites: NDArray[np.int64]
    assignment: NDArray[np.int64]
    info: SolveInfo
    levels: tuple[SolveInfo, ...]


def assignment_instance(
    scenario: Scenario, field: SensorField, sites: NDArray[np.float64], name: str = ""
) -> ClusteringInstance:
    """The P2 instance: sensor-site pairs within d_th, cost = squared distance."""
    from scipy.spatial import cKDTree

    sensors = np.asarray(field.sensors, dtype=float)
    r = scenario.cluster.range_m
    tree = cKDTree(sites)
    near = tree.query_ball_point(sensors, r=r * (1 + 1e-12))
    rows = [(i, j) for i, js in enumerate(near) for j in js]
    pairs = np.array(rows, dtype=np.int64).reshape(-1, 2)
    d2 = (
        ((sensors[pairs[:, 0]] - sites[pairs[:, 1]]) ** 2).sum(axis=1)
        if len(pairs)
        else np.zeros(0)
    )
    keep = d2 <= r * r
    return ClusteringInstance(
        points=sensors,
        demands=np.ones(len(sensors)),
        sites=sites,
        capacity=float(scenario.cluster.capacity),
        pairs=pairs[keep],
        pair_cost=d2[keep],
        name=name,
        range_m=r,
    )


def candidate_sites(
    scenario: Scenario,
    field: SensorField,
    options: ExactClusteringOptions,
    extra: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Grid cell centres, optionally the sensors, and any extra sites (a warm start's CHs)."""
    parts = [grid_sites(field.width_m, field.height_m, options.grid_step_m)]
    if options.sensor_sites:
        parts.append(np.asarray(field.sensors, dtype=float))
    if extra is not None and len(extra):
        parts.append(np.asarray(extra, dtype=float).reshape(-1, 2))
    return np.unique(np.vstack(parts), axis=0)


def in_range_of_a_sensor(
    sites: NDArray[np.float64], sensors: NDArray[np.float64], range_m: float
) -> NDArray[np.bool_]:
    """Which sites some sensor can reach: the others could only be opened in vain."""
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(np.asarray(sensors, dtype=float)).query(
        sites, k=1, distance_upper_bound=range_m * (1 + 1e-12)
    )
    return np.isfinite(distance)


def _start_values(
    model: object, instance: ClusteringInstance, assignment: NDArray[np.int64]
) -> list:
    """A full MIP start (every y and x) from a point -> site assignment."""
    m = model
    used = set(int(j) for j in assignment if j != UNASSIGNED)
    start = [(m.open_site[j], 1.0 if j in used else 0.0) for j in m.SITES]  # type: ignore[attr-defined]
    start += [(m.assign[i, j], 1.0 if assignment[i] == j else 0.0) for i, j in m.PAIRS]  # type: ignore[attr-defined]
    return start


def _read_assignment(model: object, instance: ClusteringInstance) -> NDArray[np.int64]:
    m = model
    out = np.full(instance.n_points, UNASSIGNED, dtype=np.int64)
    for i, j in m.PAIRS:  # type: ignore[attr-defined]
        value = m.assign[i, j].value  # type: ignore[attr-defined]
        if value is not None and value > 0.5:
            out[i] = j
    return out


def solve_assignment(
    instance: ClusteringInstance,
    options: ExactClusteringOptions,
    warm_start: NDArray[np.int64] | None = None,
    deadline: float | None = None,
) -> AssignmentResult:
    """Solve P2 (lexicographic or weighted) or the p-median mode of an instance.

    ``deadline`` (a ``time.perf_counter()`` instant; default: ``options.time_limit_s``
    from now) bounds every build and solve: a level that finds no time left is not run.
    """
    uncovered = instance.uncovered_points()
    if len(uncovered):
        return _infeasible(instance, uncovered)
    start = time.perf_counter()
    deadline = start + options.time_limit_s if deadline is None else deadline
    if options.algorithm == "branch_price":
        return _branch_price_assignment(instance, options, warm_start, deadline)

    def left() -> float:
        return deadline - time.perf_counter()

    def solver_options(limit: float) -> SolverOptions:
        return options.for_solve(max(limit, MIN_SOLVE_S))

    def build(objective: str, max_sites: int | None = None) -> Any:
        from milp_uav.models.p2_assignment import build_p2_model

        return build_p2_model(
            instance,
            linking=options.linking,
            cover_rows=options.cover_rows,
            objective=objective,
            max_sites=max_sites,
        )

    if instance.n_medians is not None or options.objective == "weighted":
        # one level: the p-median mode, or the weighted objective
        model = build("cost" if instance.n_medians is not None else "weighted")
        info = not_run("highs", "no time left for the solve")
        if left() >= MIN_SOLVE_S:
            ws = _start_values(model, instance, warm_start) if warm_start is not None else None
            info = solve(model, solver_options(left()), warm_start=ws)
        assignment = _read_assignment(model, instance) if info.has_solution else None
        return _result(instance, assignment, info, (info,), start)

    # level 1: fewest sites
    model = build("count")
    if left() < MIN_SOLVE_S:
        info = not_run("highs-level1", "no time left for level 1 (the number of CHs)")
        return _result(instance, None, info, (info,), start)
    ws = _start_values(model, instance, warm_start) if warm_start is not None else None
    level1 = solve(
        model, solver_options(options.level1_share * left()), warm_start=ws, method="highs-level1"
    )
    if not level1.has_solution:
        return _result(instance, None, level1, (level1,), start)
    first = _read_assignment(model, instance)
    k_best = round(level1.objective or 0)
    # level 2: least sum of squared distances with at most k_best sites
    level2 = not_run("highs-level2", "no time left for level 2 (the sum of squared distances)")
    assignment = first
    if left() >= MIN_SOLVE_S:
        model2 = build("cost", max_sites=k_best)
        if left() >= MIN_SOLVE_S:
            level2 = solve(
                model2,
                solver_options(left()),
                warm_start=_start_values(model2, instance, first),
                method="highs-level2",
            )
            if level2.has_solution:
                assignment = _read_assignment(model2, instance)
    sum_sq = (
        float(level2.objective or 0.0)
        if level2.has_solution
        else float(((instance.points - instance.sites[first]) ** 2).sum())
    )
    # P2.min holds whatever HiGHS proved in its time
    k_bound = _site_count_bound(instance, level1.best_bound)
    info = _lexicographic_record(
        level1,
        level2,
        k_best,
        k_bound,
        sum_sq,
        level2.best_bound,
        start,
        options.time_limit_s,
        method=options.solver,
    )
    return _result(instance, assignment, info, (level1, level2), start)


def _branch_price_assignment(
    instance: ClusteringInstance,
    options: ExactClusteringOptions,
    warm_start: NDArray[np.int64] | None,
    deadline: float,
) -> AssignmentResult:
    """:func:`solve_assignment` by branch-and-price: the p-median mode in one search,
    P2 in two (level 1 with ``level1_share`` of the time, level 2 with the rest)."""
    from milp_uav.clustering.branch_price import branch_and_price

    start = time.perf_counter()
    if instance.n_medians is None and options.objective == "weighted":
        raise InputError(
            "algorithm 'branch_price' solves the lexicographic objective and the p-median "
            "mode; use algorithm='milp' for objective='weighted'"
        )

    def run(mode: str, until: float, ws: Any, max_sites: int | None = None) -> Any:
        limit = max(until - time.perf_counter(), MIN_SOLVE_S)
        return branch_and_price(
            instance,
            mode,
            options.for_solve(limit),
            max_sites=max_sites,
            node_limit=options.node_limit,
            warm_start=ws,
            deadline=until,
        )

    if instance.n_medians is not None:
        only = run("cost", deadline, warm_start)
        found = only.assignment if only.info.has_solution else None
        return _result(instance, found, only.info, (only.info,), start)
    level1 = run("count", start + options.level1_share * (deadline - start), warm_start)
    if not level1.info.has_solution:
        return _result(instance, None, level1.info, (level1.info,), start)
    k_best = round(level1.info.objective or 0)
    assignment = level1.assignment
    level2 = not_run(
        "branch-price-level2", "no time left for level 2 (the sum of squared distances)"
    )
    if deadline - time.perf_counter() >= MIN_SOLVE_S:
        second = run("cost", deadline, level1.assignment, max_sites=k_best)
        level2 = second.info
        if level2.has_solution:
            assignment = second.assignment
    sum_sq = float(((instance.points - instance.sites[assignment]) ** 2).sum())
    k_bound = _site_count_bound(instance, level1.info.best_bound)
    info = _lexicographic_record(
        level1.info,
        level2,
        k_best,
        k_bound,
        sum_sq,
        level2.best_bound,
        start,
        options.time_limit_s,
        method="branch-price",
    )
    return _result(instance, assignment, info, (level1.info, level2), start)


def _site_count_bound(instance: ClusteringInstance, level1_bound: float | None) -> int:
    """The fewest sites: the capacity's round-up, or level 1's proven bound if higher."""
    k_bound = math.ceil(float(instance.demands.sum()) / instance.capacity - 1e-9)
    if level1_bound is not None:
        k_bound = max(k_bound, math.ceil(level1_bound - 1e-6))
    return k_bound


def _infeasible(instance: ClusteringInstance, uncovered: NDArray[np.int64]) -> AssignmentResult:
    message = (
        f"infeasible because {len(uncovered)} points have no candidate site within "
        f"range (first: point {int(uncovered[0])})"
    )
    info = SolveInfo("highs", Termination.INFEASIBLE, SolutionStatus.NONE, message=message)
    empty = np.full(instance.n_points, UNASSIGNED, dtype=np.int64)
    return AssignmentResult(np.zeros(0, dtype=np.int64), empty, info, (info,))


def not_run(method: str, message: str) -> SolveInfo:
    """The record of a level the time limit left no time for."""
    return SolveInfo(method, Termination.TIME_LIMIT, SolutionStatus.NONE, message=message)


def level_record(info: SolveInfo | None, **values: Any) -> dict[str, Any]:
    """One level of the record: termination, value, bound, proven (and the solve's record)."""
    record = info.to_dict() if info is not None else {}
    record.update(values)
    return record


def _lexicographic_record(
    level1: SolveInfo,
    level2: SolveInfo,
    k_best: int,
    k_bound: int | None,
    sum_sq: float,
    sum_sq_bound: float | None,
    start: float,
    time_limit_s: float,
    method: str,
) -> SolveInfo:
    """The two levels in one record: OPTIMAL only when both are proven.

    ``objective``, ``best_bound`` and ``gap`` are those of the number of CHs (level 1);
    ``details["levels_proven"]`` says which levels are proven, ``details["level2"]``
    holds the sum of squared distances with its own bound.
    """
    count_proven = level1.proven_optimal or (k_bound is not None and k_bound >= k_best)
    sum_proven = count_proven and level2.proven_optimal
    proven = count_proven and sum_proven
    termination = (
        Termination.OPTIMAL
        if proven
        else (level1.termination if not count_proven else level2.termination)
    )
    unproven = [
        name
        for name, ok in (
            ("the number of CHs", count_proven),
            ("the sum of squared distances", sum_proven),
        )
        if not ok
    ]
    message = f"not proven optimal: {' and '.join(unproven)}" if unproven else ""
    if level2.message and not level2.has_solution:
        message = f"{message}; {level2.message}"
    return SolveInfo(
        method=method,
        termination=termination,
        status=SolutionStatus.OPTIMAL if proven else SolutionStatus.FEASIBLE,
        objective=float(k_best),
        best_bound=float(k_bound) if k_bound is not None else None,
        gap=relative_gap(float(k_best), float(k_bound) if k_bound is not None else None),
        runtime_s=time.perf_counter() - start,
        time_limit_s=time_limit_s,
        message=message,
        details={
            "level1": level_record(
                level1,
                best_bound=float(k_bound) if k_bound is not None else None,
                proven=count_proven,
            ),
            "level2": level_record(
                level2, objective=sum_sq, best_bound=sum_sq_bound, proven=sum_proven
            ),
            "levels_proven": {"count": count_proven, "sum_squared_distances": sum_proven},
            "sum_squared_distances_m2": sum_sq,
            "sum_squared_distances_bound_m2": sum_sq_bound,
        },
    )


def _result(
    instance: ClusteringInstance,
    assignment: NDArray[np.int64] | None,
    info: SolveInfo,
    levels: tuple[SolveInfo, ...],
    start: float,
) -> AssignmentResult:
    if assignment is None:
        assignment = np.full(instance.n_points, UNASSIGNED, dtype=np.int64)
    open_sites = np.unique(assignment[assignment != UNASSIGNED])
    return AssignmentResult(open_sites, assignment, info, levels)


def exact_clustering(
    scenario: Scenario,
    field: SensorField,
    options: ExactClusteringOptions | None = None,
    warm_start: Clustering | None = None,
    started: float | None = None,
) -> Clustering:
    """P2 by the MILP; a ``warm_start`` (e.g. Algorithm 1) seeds HiGHS and adds its CHs as sites.

    ``options.time_limit_s`` counts from ``started`` (a ``time.perf_counter()`` instant,
    default now: a caller that computed the warm start passes its own start), and bounds
    every step. Should the MILP find nothing in that time, the warm start is returned,
    with the bound ceil(M / F).
    """
    options = options or ExactClusteringOptions()
    began = time.perf_counter() if started is None else started
    deadline = began + options.time_limit_s
    if len(field.sensors) == 0:
        raise InputError("field.n_sensors: the field has no sensors to cluster")
    formulation = options.formulation
    if options.algorithm == "branch_price":  # it scales by columns: no switch to the cover
        formulation = "assignment"
    if formulation == "auto" and len(field.sensors) > AUTO_COVER_SENSORS:
        formulation = "cover"
    if formulation == "cover":
        return cover_clustering(scenario, field, options, warm_start, deadline, began)
    extra = warm_start.ch_positions if warm_start is not None else None
    sites = candidate_sites(scenario, field, options, extra)
    sites = sites[in_range_of_a_sensor(sites, field.sensors, scenario.cluster.range_m)]
    instance = assignment_instance(scenario, field, sites, name=scenario.name)
    if formulation == "auto" and len(instance.pairs) > AUTO_COVER_PAIRS:
        return cover_clustering(scenario, field, options, warm_start, deadline, began)
    start_assignment = None
    if warm_start is not None:
        lookup = {tuple(p): j for j, p in enumerate(sites)}
        site_of_ch = np.array([lookup[tuple(p)] for p in warm_start.ch_positions], dtype=np.int64)
        start_assignment = np.where(
            warm_start.assignment == UNASSIGNED,
            UNASSIGNED,
            site_of_ch[np.maximum(warm_start.assignment, 0)],
        )
    result = solve_assignment(instance, options, start_assignment, deadline)
    details = dict(result.info.details)
    details.update(
        {
            "formulation": "assignment",
            "candidate_sites": instance.n_sites,
            "pairs": len(instance.pairs),
            "grid_step_m": options.grid_step_m,
            "linking": options.linking,
            "algorithm": options.algorithm,
            "warm_start": warm_start.method if warm_start is not None else None,
        }
    )
    info = dataclasses.replace(result.info, runtime_s=time.perf_counter() - began, details=details)
    if not result.info.has_solution:
        if result.info.termination is Termination.TIME_LIMIT:
            if warm_start is not None:
                return _warm_start_result(field, scenario, warm_start, info)
            raise InputError(
                f"exact clustering found no solution within its time limit of "
                f"{options.time_limit_s:g} s; allow more time (--time-limit)"
            )
        raise InputError(f"exact clustering found no solution: {info.summary()}")
    used = result.open_sites
    remap = np.full(instance.n_sites, UNASSIGNED, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return Clustering(sites[used], remap[result.assignment], "milp", info)


def _warm_start_result(
    field: SensorField, scenario: Scenario, warm_start: Clustering, info: SolveInfo
) -> Clustering:
    """The warm start as the answer of a MILP that found nothing better in its time."""
    k = warm_start.n_chs
    bound = math.ceil(len(field.sensors) / scenario.cluster.capacity)  # P2.min
    record = dataclasses.replace(
        info,
        termination=Termination.TIME_LIMIT,
        status=SolutionStatus.FEASIBLE,
        objective=float(k),
        best_bound=float(bound),
        gap=relative_gap(float(k), float(bound)),
        message=f"{info.message}; the MILP found no solution within the time limit: "
        f"the warm start ({warm_start.method}) is returned".lstrip("; "),
        details={
            **info.details,
            "levels_proven": {"count": False, "sum_squared_distances": False},
            "sum_squared_distances_m2": warm_start.sum_squared_distances(field.sensors),
        },
    )
    return Clustering(warm_start.ch_positions, warm_start.assignment, "milp", record)
