"""Exact P2 at the paper's scale: set cover with capacity cuts, and a bound for any positions.

At the paper's scale the assignment model (``p2_assignment``) has about 113 x-variables
per sensor and HiGHS cannot finish its root LP in minutes. With F = 120, capacity
hardly ever binds (a CH in a 600 m disc holds about 90-100 of 2000 uniform sensors), so
P2 is in effect a geometric set cover, and the decomposition below is exact:

1. **Candidates**: a grid (cell centres, ``grid_step_m``), the discs a continuous LP
   finds useful (step 2) and any warm-start CHs; a site whose covered sensor set is a
   subset of another site's is dominated for the count and removed.
2. **A bound for CHs anywhere in the plane** (``continuous_lp_bound``): the set-cover LP
   over *all* disc positions by column generation. Any sensor set a d_th-disc can cover
   is covered by a disc centred on a sensor or on a circle of radius d_th through two
   sensors, so pricing over those centres is exact (computed without storing their
   coverage: :mod:`~milp_uav.clustering.disc_pricing`); for any duals pi >= 0, Farley's
   bound sum(pi) / max(1, max_disc pi(disc)) is valid at every iteration.
3. **The master MILP** (``models/p2_cover.py``): min sum y_c over the candidates, every
   sensor covered (P2.cover), plus capacity cuts (P2.hall). Its optimal open set is
   checked for capacity by a max-flow (bipartite b-matching); if some sensors cannot be
   assigned within F, Hall's theorem gives a sensor set T with more sensors than the
   open sites can take, and the valid cut sum_c min(F, |T cap S_c|) y_c >= |T| is added
   and the master re-solved. Every round is a relaxation of P2 on the candidate set, so
   the master's dual bound is a valid bound there; the final open set is feasible.
4. **Level 2** (the sum of squared distances, with the count fixed): alternate the
   transportation problem (the P2 assignment model with the sites fixed open: integral
   by total unimodularity) and moving each CH to the best point for its members that
   keeps them all in range (the projection of their mean onto the intersection of their
   range discs, a small cone program). Each step is monotone; the count never changes.
   It is a local search: this level is not proven, so the result is never OPTIMAL.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from milp_uav.clustering.disc_pricing import DiscPricing
from milp_uav.clustering.options import (
    LEVEL2_SHARE,
    MIN_SOLVE_S,
    ExactClusteringOptions,
    grid_sites,
)
from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.objective import relative_gap
from milp_uav.problems.clustering import Clustering
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario
from milp_uav.work import active_work, note_cap_hit

# An other cover for a plan (iter_alternative_covers): one search run of this many steps
# (1-2 s at the paper's scale, where 29 CHs were found within 30,000) and at most this
# many rounds of level 2 (each about a second there).
OTHER_COVER_STEPS = 50_000
OTHER_COVER_ROUNDS = 4
# Sensors on the boundary of a pair circle are within d_th up to rounding: count them.
COVER_REL_TOL = 1e-9


def coverage(
    sites: NDArray[np.float64], sensors: NDArray[np.float64], radius: float
) -> sp.csr_matrix:
    """(sites x sensors) boolean matrix: site c covers sensor s when within ``radius``."""
    sites = np.asarray(sites, dtype=float).reshape(-1, 2)
    if len(sites) == 0:
        return sp.csr_matrix((0, len(sensors)), dtype=bool)
    d = cKDTree(sensors).sparse_distance_matrix(
        cKDTree(sites), radius * (1 + COVER_REL_TOL), output_type="coo_matrix"
    )
    a = sp.csr_matrix(
        (np.ones(d.nnz, dtype=bool), (d.col, d.row)), shape=(len(sites), len(sensors))
    )
    a.sort_indices()
    return a


def pair_circle_centres(points: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
    """Centres of the circles of the given radius through each pair of points (<= 2 per pair)."""
    if len(points) < 2:
        return np.zeros((0, 2))
    pairs = cKDTree(points).query_pairs(2 * radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2))
    p, q = points[pairs[:, 0]], points[pairs[:, 1]]
    mid, v = 0.5 * (p + q), q - p
    d = np.linalg.norm(v, axis=1)
    h = np.sqrt(np.maximum(radius**2 - (d / 2) ** 2, 0.0))
    normal = np.column_stack([-v[:, 1], v[:, 0]]) / np.maximum(d, 1e-12)[:, None]
    return np.vstack([mid + normal * h[:, None], mid - normal * h[:, None]])


def clip_to_area(sites: NDArray[np.float64], width: float, height: float) -> NDArray[np.float64]:
    """Project sites into the area: loses no coverage, as every sensor lies in the (convex) area."""
    return np.column_stack([np.clip(sites[:, 0], 0.0, width), np.clip(sites[:, 1], 0.0, height)])


def dominated_site_filter(
    cover: sp.csr_matrix, *, duplicates_only: bool = False
) -> NDArray[np.int64]:
    """Indices of the sites to keep: none covering nothing, one of each identical set, and
    (unless ``duplicates_only``) none whose set is a strict subset of another's."""
    degree = np.asarray(cover.sum(axis=1)).ravel()
    nonempty = np.flatnonzero(degree > 0)
    weights = np.random.default_rng(12345).integers(0, 2**62, size=cover.shape[1], dtype=np.int64)
    sub = cover[nonempty].tocsr()
    signature = (
        np.add.reduceat(weights[sub.indices], sub.indptr[:-1])
        if sub.nnz
        else np.zeros(len(nonempty), dtype=np.int64)
    )
    signature = signature * 1000003 + degree[nonempty]
    order = np.argsort(signature, kind="stable")
    first = np.ones(len(order), dtype=bool)
    first[1:] = signature[order[1:]] != signature[order[:-1]]
    kept = np.sort(nonempty[order[first]])
    if duplicates_only:
        return kept
    c = cover[kept].astype(np.int32)
    deg = degree[kept]
    dominated = np.zeros(len(kept), dtype=bool)
    ct = c.T.tocsc()
    block = 4000
    for start in range(0, len(kept), block):
        inter = (c[start : start + block] @ ct).tocoo()
        a = inter.row + start
        b = inter.col
        subset = (inter.data == deg[a]) & (a != b) & (deg[b] > deg[a])
        dominated[a[subset]] = True
    return kept[~dominated]


def assign_maxflow(
    cover: sp.csr_matrix, open_sites: NDArray[np.int64], capacity: int
) -> tuple[int, NDArray[np.int64]]:
    """Max-flow assignment of sensors to open sites (capacity each): (assigned, site per sensor)."""
    from scipy.sparse.csgraph import maximum_flow

    open_sites = np.asarray(open_sites, dtype=np.int64)
    k, m = len(open_sites), cover.shape[1]
    pairs = cover[open_sites].T.tocoo()  # sensors x open sites
    source, sink = m + k, m + k + 1
    rows = np.concatenate([np.full(m, source), pairs.row, m + np.arange(k)])
    cols = np.concatenate([np.arange(m), m + pairs.col, np.full(k, sink)])
    caps = np.concatenate(
        [np.ones(m, np.int32), np.ones(pairs.nnz, np.int32), np.full(k, capacity, np.int32)]
    )
    graph = sp.csr_matrix((caps, (rows, cols)), shape=(m + k + 2, m + k + 2))
    result = maximum_flow(graph, source, sink)
    flow = result.flow.tocoo()
    used = (flow.row < m) & (flow.col >= m) & (flow.col < m + k) & (flow.data > 0)
    assignment = np.full(m, -1, dtype=np.int64)
    assignment[flow.row[used]] = flow.col[used] - m
    return int(result.flow_value), assignment


def hall_violator(
    cover: sp.csr_matrix, open_sites: NDArray[np.int64], capacity: int
) -> NDArray[np.int64] | None:
    """Sensors on the source side of a minimum cut when the open sites cannot take them all.

    From the unassigned sensors, alternating paths (sensor -> open site in range -> its
    assigned sensors) reach a set T with |T| > sum_c min(F, |T cap S_c|) over open c.
    """
    assigned, assignment = assign_maxflow(cover, open_sites, capacity)
    m = cover.shape[1]
    if assigned == m:
        return None
    by_sensor = cover[open_sites].T.tocsr()
    members: list[list[int]] = [[] for _ in range(len(open_sites))]
    for s, c in enumerate(assignment):
        if c >= 0:
            members[c].append(s)
    seen_s = np.zeros(m, dtype=bool)
    seen_c = np.zeros(len(open_sites), dtype=bool)
    stack: list[int] = [int(x) for x in np.flatnonzero(assignment < 0)]
    seen_s[stack] = True
    while stack:
        s = stack.pop()
        for c in by_sensor.indices[by_sensor.indptr[s] : by_sensor.indptr[s + 1]]:
            if seen_c[c]:
                continue
            seen_c[c] = True
            for t in members[c]:
                if not seen_s[t]:
                    seen_s[t] = True
                    stack.append(t)
    return np.flatnonzero(seen_s)


def greedy_cover(cover: sp.csr_matrix, capacity: int) -> list[int]:
    """Greedy capacitated cover: open the site that takes the most uncovered sensors (at most
    F, the hardest to cover first), repeat. A feasible start for the master MILP."""
    cover = cover.tocsr()
    by_sensor = cover.T.tocsr()
    _n, m = cover.shape
    uncovered = np.ones(m, dtype=bool)
    gain = np.asarray(cover.sum(axis=1)).ravel().astype(float)
    opened: list[int] = []
    while uncovered.any():
        c = int(np.argmax(np.minimum(gain, capacity)))
        if gain[c] <= 0:
            raise ValueError("some sensor is covered by no candidate site")
        members = cover.indices[cover.indptr[c] : cover.indptr[c + 1]]
        members = members[uncovered[members]]
        if len(members) > capacity:
            alternatives = np.diff(by_sensor.indptr)[members]
            members = members[np.argsort(alternatives, kind="stable")[:capacity]]
        opened.append(c)
        uncovered[members] = False
        gain -= np.asarray(by_sensor[members].sum(axis=0)).ravel()
        gain[c] = -1.0
    return opened


@dataclass(frozen=True)
class ContinuousBound:
    """The set-cover LP over every disc position: its value, Farley's bound, useful discs."""

    lp_value: float | None
    bound: float  # valid lower bound on the number of CHs, any positions (fractional)
    iterations: int
    converged: bool
    columns: NDArray[np.float64]
    promising: NDArray[np.float64]
    seconds: float


def continuous_lp_bound(
    sensors: NDArray[np.float64],
    radius: float,
    initial_sites: NDArray[np.float64],
    *,
    time_limit_s: float = 45.0,
    smoothing: float = 0.7,
    columns_per_iteration: int = 25,
    promising: int = 5000,
    max_iterations: int | None = None,
) -> ContinuousBound:
    """Column generation for the set-cover LP over all discs (see the module docstring),
    for at most ``time_limit_s`` and (if given) ``max_iterations`` iterations."""
    from milp_uav.solve import LpMaster

    start = time.perf_counter()
    m = len(sensors)
    sites = np.asarray(initial_sites, dtype=float).reshape(-1, 2)
    if max_iterations == 0:  # no iteration asked for: nothing to price
        return ContinuousBound(None, 0.0, 0, False, sites, np.zeros((0, 2)), 0.0)
    pricing = DiscPricing(
        np.vstack([sensors, pair_circle_centres(sensors, radius)]), sensors, radius
    )
    cov = coverage(sites, sensors, radius)
    keep = dominated_site_filter(cov)
    sites, cov = sites[keep], cov[keep].tocsr()
    master = LpMaster([1.0] * m, [math.inf] * m, presolve=False)
    for j in range(len(sites)):
        idx = cov.indices[cov.indptr[j] : cov.indptr[j + 1]]
        master.add_column(1.0, idx.tolist(), [1.0] * len(idx))
    bound, centre = 0.0, None
    z: float | None = None
    duals = np.zeros(m)
    iterations = 0
    converged = False
    columns = [sites]
    while max_iterations is None or iterations < max_iterations:
        if time.perf_counter() - start >= time_limit_s:
            note_cap_hit("P2 continuous bound")
            break
        iterations += 1
        _status, z, _, row_duals = master.solve(time_limit_s - (time.perf_counter() - start))
        if z is None:
            break
        if iterations == 1:
            master.set_option("simplex_strategy", 4)  # primal simplex re-optimises fastest
        duals = np.maximum(row_duals, 0.0)
        new: list[NDArray[np.float64]] = []
        for attempt in range(2):
            pi = (
                duals
                if centre is None or attempt == 1
                else smoothing * centre + (1 - smoothing) * duals
            )
            value = pricing.values(pi)
            vmax = max(1.0, float(value.max()) * (1 + 1e-9))  # margin for the summation order
            farley = float(pi.sum()) / vmax
            if farley > bound:
                bound, centre = farley, pi.copy()
            top = np.argsort(-value)[: 20 * columns_per_iteration]
            top = top[value[top] > 1 + 1e-6]
            candidate = coverage(pricing.centres[top], sensors, radius)
            distinct = dominated_site_filter(candidate, duplicates_only=True)
            top, candidate = top[distinct], candidate[distinct].astype(float).tocsr()
            weights = pi.copy()
            for _ in range(columns_per_iteration):
                if len(top) == 0:
                    break
                gains = candidate @ weights
                i = int(np.argmax(gains))
                if gains[i] <= 1 + 1e-6:
                    break
                new.append(pricing.centres[top[i]])
                weights[candidate.indices[candidate.indptr[i] : candidate.indptr[i + 1]]] = 0.0
            if new:
                break
        if not new or z - bound < 1e-4:
            converged = not new or z - bound < 1e-4
            break
        added = np.array(new)
        added_cover = coverage(added, sensors, radius).tocsr()
        for j in range(len(added)):
            idx = added_cover.indices[added_cover.indptr[j] : added_cover.indptr[j + 1]]
            master.add_column(1.0, idx.tolist(), [1.0] * len(idx))
        columns.append(added)
    best = _most_promising(pricing, duals, sensors, radius, promising)
    return ContinuousBound(
        z, bound, iterations, converged, np.vstack(columns), best, time.perf_counter() - start
    )


def _most_promising(
    pricing: DiscPricing,
    duals: NDArray[np.float64],
    sensors: NDArray[np.float64],
    radius: float,
    count: int,
) -> NDArray[np.float64]:
    """The ``count`` discs of highest dual weight, one per covered sensor set (many pair
    circles cover the same sensors), best first."""
    if count <= 0:
        return np.zeros((0, 2))
    value = pricing.values(duals)
    order = np.argsort(-value, kind="stable")[: 3 * count]
    distinct = dominated_site_filter(
        coverage(pricing.centres[order], sensors, radius), duplicates_only=True
    )
    return pricing.centres[order[distinct[:count]]]


def hall_cut(
    cover: sp.csr_matrix, open_sites: NDArray[np.int64], capacity: int
) -> tuple[NDArray[np.float64], float] | None:
    """The cut sum_c min(F, |T cap S_c|) y_c >= |T| of an open set short of capacity, or None."""
    violator = hall_violator(cover, open_sites, capacity)
    if violator is None:
        return None
    inter = np.asarray(cover[:, violator].sum(axis=1)).ravel()
    return np.minimum(inter, capacity).astype(float), float(len(violator))


def squared_distance_assignment(
    sensors: NDArray[np.float64],
    centres: NDArray[np.float64],
    radius: float,
    capacity: int,
    time_limit_s: float = 60.0,
) -> tuple[float, NDArray[np.int64] | None]:
    """Least sum of squared distances assignment to fixed centres within range and capacity.

    The P2 assignment model with every site open: a transportation problem, integral.
    ``(inf, None)`` when there is none, or none was found within ``time_limit_s``.
    """
    from milp_uav.models.p2_assignment import build_p2_model
    from milp_uav.problems.clustering import ClusteringInstance
    from milp_uav.solve import SolverOptions, solve

    started = time.perf_counter()
    cov = coverage(centres, sensors, radius).tocoo()
    pairs = np.column_stack([cov.col, cov.row]).astype(np.int64)
    d2 = ((sensors[cov.col] - centres[cov.row]) ** 2).sum(axis=1)
    inst = ClusteringInstance(sensors, np.ones(len(sensors)), centres, float(capacity), pairs, d2)
    if len(inst.uncovered_points()):
        return math.inf, None
    model = build_p2_model(inst, linking="aggregated", objective="cost")
    for j in model.SITES:
        model.open_site[j].fix(1)
    left = time_limit_s - (time.perf_counter() - started)
    if left <= 0:
        return math.inf, None
    info = solve(model, SolverOptions(time_limit_s=left))
    if not info.has_solution:
        return math.inf, None
    out = np.full(len(sensors), -1, dtype=np.int64)
    for i, j in model.PAIRS:
        if (model.assign[i, j].value or 0.0) > 0.5:
            out[i] = j
    return float(info.objective or 0.0), out


@dataclass(frozen=True)
class Level2:
    """Level 2's answer: CH positions, the assignment, its sum of squared distances.

    ``termination`` is COMPLETED when the alternation stopped improving (or after
    ``max_rounds``), TIME_LIMIT when the deadline cut it short.
    """

    centres: NDArray[np.float64]
    assignment: NDArray[np.int64]
    sum_squared: float
    rounds: int
    termination: Termination
    seconds: float


def improve_squared_distances(
    sensors: NDArray[np.float64],
    centres: NDArray[np.float64],
    radius: float,
    capacity: int,
    area: tuple[float, float],
    max_rounds: int = 30,
    deadline: float | None = None,
    cover: sp.csr_matrix | None = None,
) -> Level2:
    """Level 2: alternate the assignment and moving each CH to its members' best point.

    Every step gets the time left before ``deadline``. Should the first assignment not
    finish in it, the max-flow assignment (any within range and capacity) over ``cover``
    (the open sites' coverage; computed if not given) is kept, unimproved.
    """
    from milp_uav.clustering.relocation import project_onto_discs

    started = time.perf_counter()
    deadline = math.inf if deadline is None else deadline

    def left() -> float:
        return deadline - time.perf_counter()

    current = np.asarray(centres, dtype=float).copy()
    cost, assignment = squared_distance_assignment(
        sensors, current, radius, capacity, min(left(), 60.0)
    )
    if assignment is None:
        if left() > 0:
            raise ValueError("the open sites do not admit a capacity-feasible assignment")
        cover = coverage(current, sensors, radius) if cover is None else cover
        assigned, assignment = assign_maxflow(cover, np.arange(len(current)), capacity)
        if assigned < len(sensors):
            raise ValueError("the open sites do not admit a capacity-feasible assignment")
        cost = float(((sensors - current[assignment]) ** 2).sum())
        return Level2(
            current, assignment, cost, 0, Termination.TIME_LIMIT, time.perf_counter() - started
        )
    rounds = 0
    termination = Termination.COMPLETED
    for rounds in range(1, max_rounds + 1):  # noqa: B007 - reported after the loop
        moved = current.copy()
        for k in range(len(current)):
            if left() <= 0:
                break
            members = sensors[assignment == k]
            if len(members):
                point = project_onto_discs(members, members.mean(axis=0), radius, area, current[k])
                if point is not None:
                    moved[k] = point
        if left() <= 0:
            termination = Termination.TIME_LIMIT
            break
        new_cost, new_assignment = squared_distance_assignment(
            sensors, moved, radius, capacity, min(left(), 60.0)
        )
        if new_assignment is None and left() <= 0:
            termination = Termination.TIME_LIMIT
            break
        if new_assignment is None or new_cost >= cost * (1 - 1e-9):
            break
        current, cost, assignment = moved, new_cost, new_assignment
    return Level2(current, assignment, cost, rounds, termination, time.perf_counter() - started)


def enriched_sites(
    sensors: NDArray[np.float64],
    grid: NDArray[np.float64],
    radius: float,
    area: tuple[float, float],
    extra: NDArray[np.float64] | None,
    time_limit_s: float,
    max_iterations: int | None = None,
) -> tuple[NDArray[np.float64], sp.csr_matrix, ContinuousBound]:
    """Grid + continuous-LP discs + promising pair circles (+ extra), dominance-filtered;
    the LP within ``time_limit_s`` and ``max_iterations``."""
    cov = coverage(grid, sensors, radius)
    kept = dominated_site_filter(cov)
    lp = continuous_lp_bound(
        sensors, radius, grid[kept], time_limit_s=time_limit_s, max_iterations=max_iterations
    )
    parts = [grid[kept], lp.columns, lp.promising]
    if extra is not None and len(extra):
        parts.append(np.asarray(extra, dtype=float).reshape(-1, 2))
    sites = clip_to_area(np.vstack(parts), *area)
    cov = coverage(sites, sensors, radius)
    keep = dominated_site_filter(cov)
    if extra is not None and len(extra):
        # keep the warm start's own sites, even when dominated, so that it stays a start
        idx = np.arange(len(sites) - len(extra), len(sites))
        keep = np.union1d(keep, idx)
    return sites[keep], cov[keep].tocsr(), lp


__all__ = [
    "ContinuousBound",
    "Level2",
    "assign_maxflow",
    "continuous_lp_bound",
    "coverage",
    "dominated_site_filter",
    "enriched_sites",
    "greedy_cover",
    "hall_cut",
    "improve_squared_distances",
    "iter_alternative_covers",
    "pair_circle_centres",
    "squared_distance_assignment",
]


# -- the decomposition: bound, master loop with Hall cuts, level 2 ----------------------


def cover_clustering(
    scenario: Scenario,
    field: SensorField,
    options: ExactClusteringOptions,
    warm_start: Clustering | None = None,
    deadline: float | None = None,
    started: float | None = None,
) -> Clustering:
    """P2 by the cover decomposition (:mod:`milp_uav.clustering.cover`), within ``deadline``.

    The continuous LP bound gets ``bound_share`` of the time left, the master loop what
    remains but a reserve (``LEVEL2_SHARE``) for level 2; each solve gets the time left.
    The count is proven at best (on the candidate sites); level 2 is a local search, so
    the result is never OPTIMAL: ``details["levels_proven"]`` says which level is.
    """
    from milp_uav.clustering.cover_search import warm_up
    from milp_uav.clustering.disc_pricing import warm_up as warm_up_pricing

    warm_up()  # the master's start search and the bound's pricing, compiled before the clock
    warm_up_pricing()
    began = time.perf_counter() if started is None else started
    deadline = began + options.time_limit_s if deadline is None else deadline
    budget = max(deadline - time.perf_counter(), 0.0)
    sensors = np.asarray(field.sensors, dtype=float)
    r, f = scenario.cluster.range_m, scenario.cluster.capacity
    area = (field.width_m, field.height_m)
    grid = grid_sites(field.width_m, field.height_m, options.grid_step_m)
    extra = warm_start.ch_positions if warm_start is not None else None
    work = active_work()  # a work limit bounds the LP by iterations, the time is a cap
    sites, cover, lp = enriched_sites(
        sensors,
        grid,
        r,
        area,
        extra,
        options.bound_share * budget,
        max_iterations=None if work is None else work.bound_iterations,
    )
    uncovered = np.flatnonzero(np.asarray(cover.sum(axis=0)).ravel() == 0)
    if len(uncovered):
        raise InputError(
            f"infeasible because sensor {int(uncovered[0])} has no candidate site "
            f"within d_th = {r:g} m"
        )
    master = _cover_master(
        scenario, cover, sites, warm_start, options, deadline - LEVEL2_SHARE * budget
    )
    level2 = improve_squared_distances(
        sensors,
        sites[master.open_sites],
        r,
        f,
        area,
        deadline=deadline,
        cover=cover[master.open_sites],
    )
    record = _cover_record(master, level2, lp, len(sites), int(cover.nnz), len(sensors), f, options)
    record = dataclasses.replace(
        record,
        runtime_s=time.perf_counter() - began,
        details={
            **record.details,
            "warm_start": warm_start.method if warm_start is not None else None,
            "warm_start_chs": warm_start.n_chs if warm_start is not None else None,
        },
    )
    return Clustering(level2.centres, level2.assignment, "milp", record, candidate_sites=sites)


def iter_alternative_covers(
    scenario: Scenario,
    field: SensorField,
    seeds: list[int],
    deadline: float,
    grid_step_m: float = 100.0,
    candidates: NDArray[np.float64] | None = None,
) -> Iterator[Clustering]:
    """Other clusterings for a plan to route, one at a time (a caller stops asking when
    its time is spent): per seed, the row-weighting local search
    (:mod:`~milp_uav.clustering.cover_search`) from the greedy cover over the sites
    ``candidates`` (e.g. the P2 MILP's ``Clustering.candidate_sites``; default: the grid
    of ``grid_step_m``), kept if its sites can take every sensor within capacity
    (max-flow), then level 2.

    The CH count is only a means for P4: on the default scenario, covers of 29 CHs gave
    plans 1-7 % apart in energy once moved and routed exactly. None is proven; a cover
    equal to one already found is skipped, and no cover is begun after ``deadline``.
    """
    from milp_uav.clustering.cover_search import weighted_cover_search

    sensors = np.asarray(field.sensors, dtype=float)
    r, f = scenario.cluster.range_m, scenario.cluster.capacity
    area = (field.width_m, field.height_m)
    origin = "grid" if candidates is None else "given"
    if candidates is None:
        candidates = grid_sites(field.width_m, field.height_m, grid_step_m)
    candidates = clip_to_area(np.asarray(candidates, dtype=float).reshape(-1, 2), *area)
    cover = coverage(candidates, sensors, r)
    kept = dominated_site_filter(cover)
    sites, cover = candidates[kept], cover[kept].tocsr()
    if np.any(np.asarray(cover.sum(axis=0)).ravel() == 0):
        return  # some sensor is off the candidates' discs: the P2 result stands alone
    greedy = greedy_cover(cover, f)
    seen: set[tuple[int, ...]] = set()
    for seed in seeds:
        began = time.perf_counter()
        if began >= deadline:
            break
        search = weighted_cover_search(
            cover, greedy, steps=OTHER_COVER_STEPS, runs=1, seed=seed, deadline=deadline
        )
        key = tuple(int(j) for j in search.sites)
        if key in seen or assign_maxflow(cover, search.sites, f)[0] < len(sensors):
            continue
        seen.add(key)
        level2 = improve_squared_distances(
            sensors,
            sites[search.sites],
            r,
            f,
            area,
            max_rounds=OTHER_COVER_ROUNDS,
            deadline=deadline,
            cover=cover[search.sites],
        )
        record = SolveInfo(
            method="cover search",
            termination=level2.termination,
            status=SolutionStatus.FEASIBLE,
            objective=float(len(search.sites)),
            runtime_s=time.perf_counter() - began,
            message=f"row-weighting local search (seed {seed}) and level 2: not proven",
            details={
                "seed": seed,
                "candidates": origin,
                "candidate_sites": len(sites),
                "greedy_chs": len(greedy),
                "local_search_steps": search.steps,
                "sum_squared_distances_m2": level2.sum_squared,
            },
        )
        yield Clustering(level2.centres, level2.assignment, "cover-search", record)


def _cover_record(
    master: CoverMaster,
    level2: Level2,
    lp: ContinuousBound,
    n_sites: int,
    n_pairs: int,
    n_sensors: int,
    f: int,
    options: ExactClusteringOptions,
) -> SolveInfo:
    """The record of the cover decomposition: the count's proof at best, level 2 never."""
    k_best = len(master.open_sites)
    raw_bound = master.info.best_bound if master.info is not None else None
    k_bound = math.ceil(n_sensors / f)  # P2.min holds whatever HiGHS proved in its time
    if raw_bound is not None:
        k_bound = max(k_bound, math.ceil(raw_bound - 1e-6))
    count_proven = k_bound >= k_best
    count_termination = (
        Termination.OPTIMAL
        if count_proven
        else master.info.termination
        if master.info is not None
        else Termination.TIME_LIMIT
    )
    details = {
        "formulation": "cover",
        "candidate_sites": n_sites,
        "pairs": n_pairs,
        "grid_step_m": options.grid_step_m,
        "hall_cuts": master.cuts,
        "master_rounds": master.rounds,
        "start": master.start,
        "continuous_bound": max(math.ceil(lp.bound - 1e-6), math.ceil(n_sensors / f)),
        "continuous_lp": lp.lp_value,
        "continuous_lp_converged": lp.converged,
        "continuous_lp_s": round(lp.seconds, 2),
        "continuous_lp_iterations": lp.iterations,
        "bound_is_for": "the candidate sites (continuous_bound: any CH positions)",
        "master": master.info.to_dict() if master.info is not None else None,
        "level1": {
            "termination": count_termination.value,
            "objective": float(k_best),
            "best_bound": float(k_bound),
            "proven": count_proven,
        },
        "level2": {
            "termination": level2.termination.value,
            "objective": level2.sum_squared,
            "best_bound": None,
            "proven": False,
            "rounds": level2.rounds,
        },
        "levels_proven": {"count": count_proven, "sum_squared_distances": False},
        "sum_squared_distances_m2": level2.sum_squared,
        "level2_rounds": level2.rounds,
        "level2_s": round(level2.seconds, 2),
    }
    # what stopped it: level 2's clock, else the master's limit (time, nodes, work)
    termination = Termination.COMPLETED
    if level2.termination is Termination.TIME_LIMIT:
        termination = Termination.TIME_LIMIT
    elif not count_proven:
        termination = count_termination
    count_note = "proven optimal" if count_proven else "not proven optimal"
    record = SolveInfo(
        method="highs-cover",
        termination=termination,
        status=SolutionStatus.FEASIBLE,
        objective=float(k_best),
        best_bound=float(k_bound),
        gap=relative_gap(float(k_best), float(k_bound)),
        time_limit_s=options.time_limit_s,
        message=f"the number of CHs is {count_note} on the candidate sites; the sum of "
        f"squared distances is a local optimum, not proven"
        + (
            ""
            if level2.termination is not Termination.TIME_LIMIT
            else " (cut short by the time limit)"
        ),
        details=details,
    )
    return record


@dataclass(frozen=True)
class CoverMaster:
    """The open sites the master loop ends with, its last solve, rounds and cuts."""

    open_sites: NDArray[np.int64]
    info: SolveInfo | None
    rounds: int
    cuts: int
    start: dict[str, Any]  # the greedy cover and the local search from it (cover_search)


def _cover_master(
    scenario: Scenario,
    cover: Any,
    sites: NDArray[np.float64],
    warm_start: Clustering | None,
    options: ExactClusteringOptions,
    deadline: float,
) -> CoverMaster:
    """The master loop: solve the set cover, cut capacity violations (P2.hall), repeat.

    Starts from the best capacity-feasible start: the warm start's sites, a greedy cover
    or the row-weighting local search from it (:mod:`~milp_uav.clustering.cover_search`,
    seeded by the scenario); each solve gets the time left before ``deadline``; without
    time or a capacity-feasible master solution, that start is the answer.
    """
    from milp_uav.clustering.cover_search import weighted_cover_search
    from milp_uav.models.p2_cover import add_hall_cut, build_p2_cover_model
    from milp_uav.solve import solve

    f = scenario.cluster.capacity
    n_sensors = cover.shape[1]
    greedy = greedy_cover(cover, f)
    search = weighted_cover_search(cover, greedy, seed=scenario.seed, deadline=deadline)
    starts = [greedy, [int(j) for j in search.sites]]
    if warm_start is not None:
        lookup = {tuple(p): j for j, p in enumerate(sites)}
        own = [lookup.get(tuple(p)) for p in warm_start.ch_positions]
        if all(j is not None for j in own):
            starts.append([int(j) for j in own if j is not None])
    feasible_starts = [
        st for st in starts if assign_maxflow(cover, np.array(st), f)[0] == n_sensors
    ]
    incumbent = min(feasible_starts, key=len) if feasible_starts else None
    start = {
        "greedy_chs": len(greedy),
        "local_search_chs": len(search.sites),
        "local_search_capacity_feasible": any(st is starts[1] for st in feasible_starts),
        "local_search_steps": search.steps,
        "local_search_s": round(search.seconds, 2),
        "master_start_chs": len(incumbent) if incumbent is not None else None,
    }
    rounds = cuts = 0
    info: SolveInfo | None = None
    chosen: NDArray[np.int64] | None = None
    if deadline - time.perf_counter() >= MIN_SOLVE_S:
        model = build_p2_cover_model(cover, f, name=scenario.name)
        highs = {
            "presolve": "on",
            "mip_abs_gap": 0.99,
            "mip_heuristic_effort": 0.2,
            **options.highs_options,
        }
        while deadline - time.perf_counter() >= MIN_SOLVE_S:
            rounds += 1
            ws = (
                [(model.open_site[j], 1.0 if j in set(incumbent) else 0.0) for j in model.SITES]
                if incumbent is not None
                else None
            )
            info = solve(
                model,
                dataclasses.replace(
                    options.for_solve(deadline - time.perf_counter()),
                    mip_rel_gap=0.0,
                    highs_options=highs,
                ),
                warm_start=ws,
                method="highs-cover",
            )
            if not info.has_solution:
                break
            solution = np.array([j for j in model.SITES if (model.open_site[j].value or 0) > 0.5])
            cut = hall_cut(cover, solution, f)
            if cut is None:
                chosen = solution
                break
            add_hall_cut(model, *cut)
            cuts += 1
    if chosen is None:
        if incumbent is None:
            raise InputError(
                f"exact clustering found no capacity-feasible solution: "
                f"{info.summary() if info else 'no time for a solve'}"
            )
        chosen = np.array(incumbent, dtype=np.int64)
        if info is not None and info.proven_optimal:
            # the last master was cut off by a Hall cut: its bound holds, it is not proven
            info = dataclasses.replace(info, termination=Termination.TIME_LIMIT)
    return CoverMaster(chosen, info, rounds, cuts, start)
