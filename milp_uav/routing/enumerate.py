"""Enumeration of feasible elementary routes, one cheapest order per customer subset.

A label is a partial route from the depot: (customers visited, last customer, service
start at the last, resource used, cost so far). Labels are extended one customer at a
time (breadth first, by route length) and pruned:

- by the time windows: the next service must start by the customer's latest start,
  which leaves time for the quickest way back to the depot (a shortest path: the
  matrices need not satisfy the triangle inequality) before the horizon;
- by the capacity: the resource used, plus the arc, plus the least resource back to the
  depot (again a shortest path), must fit;
- by dominance: among labels with the same customer set and the same last customer, one
  that starts its last service no later, has used no more resource and cost no more
  than another can do everything the other can, at no more cost; the other is dropped.

Every label closes into a route by the direct arc back to the depot, when that arc
keeps the horizon and the capacity; per customer subset only the cheapest closed route
is kept, with its order. This keeps an optimal order for every
subset: dominance only drops labels whose every completion is matched by a completion
of the dominating label at no more cost (times only grow along a route, the resource
is additive and so is the cost).

With per-leg speeds (``instance.speeds``) a route's energy is no sum over its arcs (its
least-energy speeds depend on all its deadlines), so the labels carry two energies: the
least (every leg at the free speed, the instance's matrices) and the most (every leg at
the maximum speed). A label is pruned by its least energy, and dominated only by one with
the same customers and last customer that arrives no later (at the maximum speed) and
whose *most* energy is at most the other's *least*: whatever the other's completion, the
dominating label can fly the same completion on the same schedule at no more energy.
Every closed label is then flown at its least-energy speeds, and per subset the cheapest
order within the battery is kept; so the route set is again complete.

A budget (routes kept, labels created and seconds) stops the enumeration early; the result then says
that it is incomplete, and what was found is only a restriction of the route set.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import (
    FEASIBILITY_TOL,
    RoutingInstance,
    evaluate_route,
    unreachable_customers,
)
from milp_uav.routing.enumerate_kernel import (
    COMPLETE,
    LABEL_BUDGET,
    LENGTH_LIMIT,
    MAX_CUSTOMERS,
    ROUTE_BUDGET,
    TIME_BUDGET,
    list_routes,
)
from milp_uav.work import active_work, note_cap_hit

DEFAULT_MAX_ROUTES = 200_000
DEFAULT_MAX_SECONDS = 60.0


@dataclass(frozen=True, eq=False)
class RouteSet:
    """The enumerated routes: one cheapest feasible order per customer subset.

    ``complete`` is True when every feasible subset was listed (the budget was not hit);
    only then does a set-partitioning optimum over these routes prove P4's optimum.
    """

    routes: tuple[tuple[int, ...], ...]
    costs: NDArray[np.float64]
    resources: NDArray[np.float64]
    return_times: NDArray[np.float64]
    complete: bool
    labels_created: int
    seconds: float
    stop_reason: str
    unreachable: dict[int, str]

    def __len__(self) -> int:
        return len(self.routes)


@dataclass(frozen=True)
class EnumerationBudget:
    """When to stop listing routes."""

    max_routes: int = DEFAULT_MAX_ROUTES
    max_seconds: float = DEFAULT_MAX_SECONDS
    max_length: int | None = None  # longest route, in customers (None: no limit)
    # labels created, checked as they are created: a limit that reads no clock
    max_labels: int | None = None

    def __post_init__(self) -> None:
        if self.max_routes < 1:
            raise InputError(f"enumeration budget: max_routes must be >= 1, got {self.max_routes}")
        if self.max_labels is not None and self.max_labels < 1:
            raise InputError(f"enumeration budget: max_labels must be >= 1, got {self.max_labels}")
        if not (self.max_seconds > 0 and math.isfinite(self.max_seconds)):
            raise InputError(
                f"enumeration budget: max_seconds must be a positive number, got "
                f"{self.max_seconds!r}"
            )
        if self.max_length is not None and self.max_length < 1:
            raise InputError(f"enumeration budget: max_length must be >= 1, got {self.max_length}")


def work_budget(max_routes: int, seconds: float) -> EnumerationBudget:
    """The budget of an enumeration: ``seconds`` and ``max_routes``; under a work limit
    (:mod:`milp_uav.work`) also its label budget, the seconds then a safety cap only."""
    work = active_work()
    labels = None if work is None else work.of("enumeration_labels")
    return EnumerationBudget(max_routes, max(seconds, 0.01), max_labels=labels)


@dataclass(frozen=True, eq=False)
class ReducedCostLimit:
    """Keep only the routes whose reduced cost may be at most ``limit``.

    A route's reduced cost is the sum of ``arc_reduced`` along it, depot to depot, and
    ``completion[j, b]`` is at most the reduced cost of any way back to the depot from
    customer j served from time bucket ``b = int((start - t0) * per_bucket)`` (the last
    bucket beyond): :func:`milp_uav.routing.labelling.completion_bounds`. A label whose
    reduced cost plus its completion bound exceeds the limit is not extended. With
    ``subset_rows``, a route's reduced cost also holds its subset-row penalties.

    Dominance still compares cost (with time and resource) alone, so what is promised is:
    for every customer set whose cheapest orders are all within the limit, one of them is
    listed. Every partial route of such an order is within the limit with its completion
    bound (the penalties only grow along a route), and a label that dominates one,
    completed the same way, is another cheapest order of the set. When every arc's
    reduced cost is its cost less terms of its head (and of the depot's arcs), orders of
    one set differ in reduced cost as they differ in cost, and the list is then exactly
    the sets within the limit. A caller bounding the routes of solutions (set
    partitioning, with any valid cuts) meets the condition in general: a cheapest order
    can replace a solution's order of the same set at no more cost, so it lies in a
    solution as good.
    """

    arc_reduced: NDArray[np.float64]
    completion: NDArray[np.float64]
    t0: float
    per_bucket: float
    limit: float
    subset_rows: SubsetRowPenalties | None = None

    def bound(self, j: int, start: float) -> float:
        bucket = min(int((start - self.t0) * self.per_bucket), self.completion.shape[1] - 1)
        return float(self.completion[j, max(bucket, 0)])


@dataclass(frozen=True)
class SubsetRowPenalties:
    """The subset-row cuts' penalties (each >= 0) that a route's reduced cost adds, as
    bit sets over the cuts, so that a label carries its cuts' state in one integer.

    A cut's coefficient grows as the route is read from its start (limited memory: its
    count of visits to the triple goes back to 0 at a customer outside the memory), so the
    penalty a partial route has collected is at most that of any of its completions: a
    label whose reduced cost with it exceeds the limit leads to no route within it.
    ``hit[j]``: the cuts whose triple holds j; ``keep[j]``: those whose memory holds j.
    """

    hit: tuple[int, ...]
    keep: tuple[int, ...]
    penalty: tuple[float, ...]

    @classmethod
    def of(
        cls,
        triples: NDArray[np.int32],
        memory: NDArray[np.bool_] | None,
        penalties: NDArray[np.float64],
        n_nodes: int,
    ) -> SubsetRowPenalties | None:
        """Only the cuts of positive penalty count (None when there is none); ``memory``
        None: every cut remembers every customer."""
        active = [k for k in range(len(penalties)) if penalties[k] > 0.0]
        if not active:
            return None
        hit = [0] * n_nodes
        keep = [0] * n_nodes
        for bit, k in enumerate(active):
            for j in triples[k]:
                hit[int(j)] |= 1 << bit
            for j in range(n_nodes) if memory is None else np.flatnonzero(memory[k]):
                keep[int(j)] |= 1 << bit
        return cls(tuple(hit), tuple(keep), tuple(float(penalties[k]) for k in active))

    def words(
        self, n_nodes: int
    ) -> tuple[NDArray[np.uint64], NDArray[np.uint64], NDArray[np.float64]]:
        """``hit`` and ``keep`` as (nodes, words) arrays of 64-bit words, cut b at bit b % 64
        of word b // 64, and the penalties: as the compiled kernel takes them."""
        words = max(1, (len(self.penalty) + 63) // 64)
        hit = np.zeros((n_nodes, words), dtype=np.uint64)
        keep = np.zeros((n_nodes, words), dtype=np.uint64)
        mask = (1 << 64) - 1
        for j in range(n_nodes):
            for w in range(words):
                hit[j, w] = (self.hit[j] >> (64 * w)) & mask
                keep[j, w] = (self.keep[j] >> (64 * w)) & mask
        return hit, keep, np.array(self.penalty, dtype=np.float64)

    def step(self, state: int, j: int) -> tuple[int, float]:
        """The cuts' state after visiting j, and the penalty that visit adds."""
        hit = self.hit[j]
        state &= self.keep[j]  # as SubsetRowCut.coefficient: forget, then count
        fired = state & hit
        added = 0.0
        while fired:
            low = fired & -fired
            added += self.penalty[low.bit_length() - 1]
            fired ^= low
        return state ^ hit, added


def _dominated(front: list[tuple[float, float, float, int]], t: float, r: float, c: float) -> bool:
    tol = FEASIBILITY_TOL
    return any(ft <= t + tol and fr <= r + tol and fc <= c + tol for ft, fr, fc, _ in front)


_Front = list[tuple[float, float, float, int]]  # Pareto front of (time, resource, cost, id)
_Level = dict[tuple[int, int], _Front]  # labels of one length: (mask, last) -> front


@dataclass(frozen=True, eq=False)
class _Arrays:
    """The instance's arrays the enumeration reads, with the tolerances taken in."""

    customers: list[int]
    tt: NDArray[np.float64]
    svc: NDArray[np.float64]
    ready: NDArray[np.float64]
    latest: NDArray[np.float64]
    res: NDArray[np.float64]
    cost: NDArray[np.float64]
    back: NDArray[np.float64]  # least resource back: a bound for pruning
    cap: float
    horizon: float

    @classmethod
    def of(cls, instance: RoutingInstance, customers: list[int]) -> _Arrays:
        return cls(
            customers,
            instance.travel_time,
            instance.service,
            instance.ready,
            instance.latest_start + FEASIBILITY_TOL,
            instance.resource,
            instance.cost,
            instance.resources_to_depot,
            instance.capacity + FEASIBILITY_TOL,
            instance.horizon + FEASIBILITY_TOL,
        )


def enumerate_routes(
    instance: RoutingInstance,
    budget: EnumerationBudget | None = None,
    *,
    reduced: ReducedCostLimit | None = None,
) -> RouteSet:
    """List every feasible elementary route (cheapest order per subset) within the budget;
    with ``reduced``, only those whose reduced cost is at most its limit (then
    ``complete`` means every such route was listed)."""
    budget = budget or EnumerationBudget()
    if instance.speeds is not None:
        if reduced is not None:
            raise InputError("route enumeration: a reduced-cost limit with per-leg speeds")
        return _enumerate_with_speeds(instance, budget)
    if reduced is not None and instance.n_nodes - 1 <= MAX_CUSTOMERS:
        return _enumerate_compiled(instance, budget, reduced)
    return _enumerate(instance, budget, reduced)


def _enumerate(
    instance: RoutingInstance, budget: EnumerationBudget, reduced: ReducedCostLimit | None
) -> RouteSet:
    """The enumeration's Python loop: without a reduced-cost limit, or with one beyond
    the compiled kernel's 128 customers (and the reference the kernel is tested against)."""
    start = time.perf_counter()
    unreachable = unreachable_customers(instance)
    a = _Arrays.of(instance, [j for j in instance.customers if j not in unreachable])
    paths: list[tuple[int, int]] = [(-1, 0)]  # id -> (parent id, node): path reconstruction
    rc_of: list[float] = [0.0]  # with a reduced-cost limit: each label's so far, by id
    src_of: list[int] = [0]  # ... and its subset-row cuts' state (SubsetRowPenalties)
    best: dict[int, tuple[float, int, float, float]] = {}  # mask -> (cost, label id, res, back)
    level: _Level = {}
    t0 = float(a.ready[0] + a.svc[0])
    for j in a.customers:
        s = max(t0 + a.tt[0, j], a.ready[j])
        if s > a.latest[j] or a.res[0, j] + a.back[j] > a.cap:
            continue
        if reduced is not None:
            if reduced.arc_reduced[0, j] + reduced.bound(j, s) > reduced.limit:
                continue
            rc_of.append(float(reduced.arc_reduced[0, j]))
            rows = reduced.subset_rows
            src_of.append(0 if rows is None else rows.step(0, j)[0])
        paths.append((0, j))
        level[(1 << j, j)] = [
            (s, a.res[0, j], instance.fixed_vehicle_cost + a.cost[0, j], len(paths) - 1)
        ]
    created = len(paths) - 1
    length = 1
    stop = "complete"
    while level:
        _close_level(a, level, best, rc_of, reduced)
        if len(best) >= budget.max_routes:
            stop = f"route budget of {budget.max_routes} reached"
            break
        if budget.max_length is not None and length >= budget.max_length:
            stop = f"route length limit of {budget.max_length} reached"
            break
        level, stop = _extend_level(a, level, paths, (rc_of, src_of), reduced, budget, start)
        if stop != "complete":
            break
        created += sum(len(f) for f in level.values())
        length += 1
    return _route_set(best, paths, stop, created, time.perf_counter() - start, unreachable)


def _enumerate_compiled(
    instance: RoutingInstance, budget: EnumerationBudget, reduced: ReducedCostLimit
) -> RouteSet:
    """The enumeration under a reduced-cost limit by the compiled kernel (the same steps
    as :func:`_enumerate`, see :mod:`milp_uav.routing.enumerate_kernel`)."""
    start = time.perf_counter()
    unreachable = unreachable_customers(instance)
    a = _Arrays.of(instance, [j for j in instance.customers if j not in unreachable])
    n = instance.n_nodes
    if reduced.subset_rows is not None:
        hit, keep, penalty = reduced.subset_rows.words(n)
    else:
        hit, keep = np.zeros((n, 1), dtype=np.uint64), np.zeros((n, 1), dtype=np.uint64)
        penalty = np.zeros(64)

    def f64(m: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ascontiguousarray(m, dtype=np.float64)

    (code, created, low, high, costs, label, resources, returns, parent, node) = list_routes(
        np.array(a.customers, dtype=np.int64),
        f64(a.tt),
        f64(a.svc),
        f64(a.ready),
        f64(a.latest),
        f64(a.res),
        f64(a.cost),
        f64(a.back),
        float(a.cap),
        float(a.horizon),
        float(instance.fixed_vehicle_cost),
        f64(reduced.arc_reduced),
        f64(reduced.completion),
        float(reduced.t0),
        float(reduced.per_bucket),
        float(reduced.limit),
        hit,
        keep,
        penalty,
        int(budget.max_routes),
        -1 if budget.max_length is None else int(budget.max_length),
        -1 if budget.max_labels is None else int(budget.max_labels),
        start + budget.max_seconds,
        float(FEASIBILITY_TOL),
    )
    stop = {
        COMPLETE: "complete",
        ROUTE_BUDGET: f"route budget of {budget.max_routes} reached",
        LENGTH_LIMIT: f"route length limit of {budget.max_length} reached",
        TIME_BUDGET: f"time budget of {budget.max_seconds:g} s reached",
        LABEL_BUDGET: f"label budget of {budget.max_labels} reached",
    }[int(code)]
    word = (1 << 64) - 1
    best = {
        ((int(hi) & word) << 64 | (int(lo) & word)) << 1: (float(c), int(lid), float(r), float(t))
        for lo, hi, c, lid, r, t in zip(low, high, costs, label, resources, returns, strict=True)
    }
    paths = list(zip(parent.tolist(), node.tolist(), strict=True))
    return _route_set(best, paths, stop, int(created), time.perf_counter() - start, unreachable)


def _close_level(
    a: _Arrays,
    level: _Level,
    best: dict[int, tuple[float, int, float, float]],
    rc_of: list[float],
    reduced: ReducedCostLimit | None,
) -> None:
    """Close every label of this length into a route; keep the cheapest per subset."""
    for (mask, last), front in level.items():
        for s, r, c, lid in front:
            total_r = r + a.res[last, 0]
            returned = s + a.svc[last] + a.tt[last, 0]
            if total_r > a.cap or returned > a.horizon:
                continue
            if reduced is not None and rc_of[lid] + reduced.arc_reduced[last, 0] > reduced.limit:
                continue
            total_c = c + a.cost[last, 0]
            known = best.get(mask)
            if known is None or total_c < known[0] - 1e-12:
                best[mask] = (total_c, lid, total_r, returned)


def _extend_level(
    a: _Arrays,
    level: _Level,
    paths: list[tuple[int, int]],
    reduced_of: tuple[list[float], list[int]],
    reduced: ReducedCostLimit | None,
    budget: EnumerationBudget,
    start: float,
) -> tuple[_Level, str]:
    """The labels one customer longer, pruned and dominance-filtered; why it stopped
    ("complete" unless a time or label budget cut it short)."""
    nxt: _Level = {}
    rc_of, src_of = reduced_of
    rows = reduced.subset_rows if reduced is not None else None
    for (mask, last), front in level.items():
        if time.perf_counter() - start > budget.max_seconds:
            return nxt, f"time budget of {budget.max_seconds:g} s reached"
        if budget.max_labels is not None and len(paths) - 1 > budget.max_labels:
            return nxt, f"label budget of {budget.max_labels} reached"
        for s, r, c, lid in front:
            leave = s + a.svc[last]
            for j in a.customers:
                if mask >> j & 1:
                    continue
                sj = leave + a.tt[last, j]
                if sj < a.ready[j]:
                    sj = a.ready[j]
                if sj > a.latest[j]:
                    continue
                rj = r + a.res[last, j]
                if rj + a.back[j] > a.cap:
                    continue
                rcj = 0.0
                state = 0
                if reduced is not None:
                    rcj = rc_of[lid] + reduced.arc_reduced[last, j]
                    if rows is not None:
                        state, penalty = rows.step(src_of[lid], j)
                        rcj += penalty
                    if rcj + reduced.bound(j, sj) > reduced.limit:
                        continue
                cj = c + a.cost[last, j]
                key = (mask | 1 << j, j)
                target = nxt.get(key)
                if target is None:
                    target = nxt[key] = []
                elif _dominated(target, sj, rj, cj):
                    continue
                else:
                    target[:] = [
                        lab
                        for lab in target
                        if not (
                            sj <= lab[0] + FEASIBILITY_TOL
                            and rj <= lab[1] + FEASIBILITY_TOL
                            and cj <= lab[2] + FEASIBILITY_TOL
                        )
                    ]
                paths.append((lid, j))
                if reduced is not None:
                    rc_of.append(rcj)
                    src_of.append(state)
                target.append((sj, rj, cj, len(paths) - 1))
    return nxt, "complete"


def _route_set(
    best: dict[int, tuple[float, int, float, float]],
    paths: list[tuple[int, int]],
    stop: str,
    created: int,
    seconds: float,
    unreachable: dict[int, str],
) -> RouteSet:
    """The kept route of each customer set, its order read back through the label parents."""
    if stop.startswith("time budget"):
        note_cap_hit("route enumeration")
    routes = []
    costs = []
    resources = []
    returns = []
    for mask in sorted(best, key=lambda m: (bin(m).count("1"), m)):
        c, lid, r, ret = best[mask]
        order = []
        while lid > 0:
            parent, node = paths[lid]
            order.append(node)
            lid = parent
        routes.append(tuple(reversed(order)))
        costs.append(c)
        resources.append(r)
        returns.append(ret)
    return RouteSet(
        routes=tuple(routes),
        costs=np.array(costs),
        resources=np.array(resources),
        return_times=np.array(returns),
        complete=stop == "complete",
        labels_created=created,
        seconds=seconds,
        stop_reason=stop,
        unreachable=unreachable,
    )


def _enumerate_with_speeds(instance: RoutingInstance, budget: EnumerationBudget) -> RouteSet:
    """The enumeration of the module docstring when every leg's speed is a decision."""
    speeds = instance.speeds
    assert speeds is not None
    start = time.perf_counter()
    unreachable = unreachable_customers(instance)
    customers = [j for j in instance.customers if j not in unreachable]
    latest = instance.latest_start
    back = instance.resources_to_depot
    horizon = instance.horizon + FEASIBILITY_TOL
    cap = instance.capacity + FEASIBILITY_TOL
    tt, svc = instance.travel_time, instance.service
    least, most = instance.resource, instance.resource + speeds.at_max_speed
    paths: list[tuple[int, int]] = [(-1, 0)]
    closed: set[int] = set()  # customer sets with a label that closes into a route
    best: dict[int, tuple[float, int, float, float]] = {}  # mask -> cheapest priced order
    level: dict[tuple[int, int], list[tuple[float, float, float, int]]] = {}
    t0 = float(instance.ready[0] + svc[0])
    for j in customers:
        s = t0 + tt[0, j]
        if s > latest[j] + FEASIBILITY_TOL or least[0, j] + back[j] > cap:
            continue
        paths.append((0, j))
        level[(1 << j, j)] = [(s, least[0, j], most[0, j], len(paths) - 1)]
    created = len(paths) - 1
    length = 1
    stop = "complete"
    out_of_time = f"time budget of {budget.max_seconds:g} s reached"
    while level:
        # close and price every label of this length (its speeds: the costly part, so the
        # time budget is checked per front, not only per length)
        for (mask, last), front in level.items():
            for s, lo, _, lid in front:
                if lo + least[last, 0] <= cap and s + svc[last] + tt[last, 0] <= horizon:
                    closed.add(mask)
                    _price_closing(instance, best, mask, lid, paths)
            if time.perf_counter() - start > budget.max_seconds:
                stop = out_of_time
                break
        if stop == out_of_time:
            break
        if len(closed) >= budget.max_routes:
            stop = f"route budget of {budget.max_routes} reached"
            break
        if budget.max_length is not None and length >= budget.max_length:
            stop = f"route length limit of {budget.max_length} reached"
            break
        if time.perf_counter() - start > budget.max_seconds:
            stop = out_of_time
            break
        nxt: dict[tuple[int, int], list[tuple[float, float, float, int]]] = {}
        for (mask, last), front in level.items():
            if budget.max_labels is not None and len(paths) - 1 > budget.max_labels:
                stop = f"label budget of {budget.max_labels} reached"
                break
            for s, lo, hi, lid in front:
                leave = s + svc[last]
                for j in customers:
                    if mask >> j & 1:
                        continue
                    sj = leave + tt[last, j]
                    lj = lo + least[last, j]
                    if sj > latest[j] + FEASIBILITY_TOL or lj + back[j] > cap:
                        continue
                    _add_speed_label(
                        nxt, paths, (mask | 1 << j, j), lid, sj, lj, hi + most[last, j]
                    )
        if stop != "complete":
            break
        created += sum(len(f) for f in nxt.values())
        level = nxt
        length += 1
    return _route_set(best, paths, stop, created, time.perf_counter() - start, unreachable)


def _add_speed_label(
    labels: dict[tuple[int, int], list[tuple[float, float, float, int]]],
    paths: list[tuple[int, int]],
    key: tuple[int, int],
    parent: int,
    t: float,
    lo: float,
    hi: float,
) -> None:
    """Add a label unless one dominates it [SPEED.dominance]; drop those it dominates."""
    tol = FEASIBILITY_TOL
    front = labels.setdefault(key, [])
    if any(ft <= t + tol and fhi <= lo + tol for ft, _, fhi, _ in front):
        return
    front[:] = [lab for lab in front if not (t <= lab[0] + tol and hi <= lab[1] + tol)]
    paths.append((parent, key[1]))
    front.append((t, lo, hi, len(paths) - 1))


def _price_closing(
    instance: RoutingInstance,
    best: dict[int, tuple[float, int, float, float]],
    mask: int,
    lid: int,
    paths: list[tuple[int, int]],
) -> None:
    """Keep the closed label's route if, at its least-energy speeds, it is within the battery
    and the cheapest order of its customer set so far: (cost, label id, energy, return)."""
    value = evaluate_route(instance, _order(lid, paths))
    if not value.feasible:
        return
    known = best.get(mask)
    if known is None or value.cost < known[0] - 1e-12:
        best[mask] = (value.cost, lid, value.resource_used, value.return_time)


def _order(lid: int, paths: list[tuple[int, int]]) -> tuple[int, ...]:
    order = []
    while lid > 0:
        parent, node = paths[lid]
        order.append(node)
        lid = parent
    return tuple(reversed(order))
