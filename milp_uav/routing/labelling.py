"""A compiled forward labelling that prices routes for column generation on P4.

The pricing problem is an elementary (or ng-route relaxed) shortest path with time
windows and a resource, over arc reduced costs the caller computes: the arc's cost, the
duals of the customers and of any cuts, the vehicle's term on the arcs out of the depot.
Subset-row cuts over triples of customers (optionally with limited memory, Pecin et al.
2017) add their penalty to a route each time it completes a second visit in the cut's set.

Semantics, as the Python labelling
(:func:`~milp_uav.routing.column_generation.price_reference`): a label's time is the
service start at its node (waiting allowed); labels are pruned by the latest start and
the least resource back to the depot (shortest paths, no triangle inequality assumed); a
label closes into a route by the direct arc to the depot only when that arc is allowed
and keeps the horizon and the capacity. The ng-memory at j is (memory at the
predecessor ∩ N(j)) ∪ {j}, kept as bits over the positions of N(j), and moving to j is
forbidden when j is in the memory; elementary pricing is the memory of every customer.

A label dominates another at the same node when it is no later, has used no more
resource, its memory is a subset and its reduced cost plus the penalties of the cuts
where its state is 1 and the other's 0 is no larger (each comparison with a 1e-9 slack
against floating-point noise, as the Python labelling). Labels are extended in order of
time (a binary heap), so most dominated labels die before they are extended.
``min_reduced_cost`` is exact over all ng-routes when the labelling completes; a stop by
the label budget or the deadline gives None, never a partial minimum.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import FEASIBILITY_TOL, RoutingInstance

NEGATIVE = -1e-7  # a route is returned only when its reduced cost is below this
_EPS = 1e-9  # dominance slack on time and resource, against floating-point noise
_CLOCK_EVERY = 512  # labels extended between two looks at the clock
_FIRST_CAPACITY = 4096  # labels stored before the first growth
_MAX_MEMORY = 64  # customers an ng-memory (one 64-bit word) can hold
_BUCKETS = 256  # time buckets of the completion bounds
_PRUNE_SLACK = 1e-9  # relative: a label is pruned only when its bound is surely positive

U1 = np.uint64(1)
U0 = np.uint64(0)


@dataclass(frozen=True, eq=False)
class LabellingData:
    """Per-instance arrays the pricer needs, built once (fixed across BPC nodes).

    ``ng[j, :ng_size[j]]``: the ng-neighbourhood N(j) (j first), padded with -1;
    ``ng_position[j, k]``: the position of k in N(j), -1 when absent. ``shared``: every
    N(j) is the same ordered set (elementary pricing), so memories need no remapping.
    """

    travel_time: NDArray[np.float64]
    service: NDArray[np.float64]
    ready: NDArray[np.float64]
    latest: NDArray[np.float64]
    resource: NDArray[np.float64]
    back: NDArray[np.float64]
    capacity: float
    horizon: float
    customers: NDArray[np.int64]
    ng: NDArray[np.int32]
    ng_size: NDArray[np.int32]
    ng_position: NDArray[np.int32]
    shared: bool

    @property
    def n_nodes(self) -> int:
        return int(self.travel_time.shape[0])

    @classmethod
    def of(
        cls,
        instance: RoutingInstance,
        customers: Sequence[int],
        ng_size: int | None = 8,
        *,
        neighbourhoods: Mapping[int, Sequence[int]] | None = None,
    ) -> LabellingData:
        """The arrays of ``instance`` for routes over ``customers``; ``ng_size`` None:
        elementary (at most 64 customers), else each N(j) is j and its ng_size - 1
        nearest customers by travel time (as :func:`column_generation.ng_neighbourhoods`).
        ``neighbourhoods`` (each customer's N(j), at most 64 customers) overrides
        ``ng_size``."""
        n = instance.n_nodes
        chosen = [int(j) for j in customers]
        if any(not 1 <= j < n for j in chosen) or len(set(chosen)) != len(chosen):
            raise InputError(f"customers: expected distinct nodes in 1..{n - 1}")
        if neighbourhoods is not None:
            sets = _given(neighbourhoods, chosen)
        elif ng_size is None:
            if len(chosen) > _MAX_MEMORY:
                raise InputError(
                    f"elementary pricing holds at most {_MAX_MEMORY} customers, got "
                    f"{len(chosen)}; give an ng_size"
                )
            sets = {j: chosen for j in chosen}
        elif not 1 <= ng_size <= _MAX_MEMORY:
            raise InputError(f"ng_size: must be in 1..{_MAX_MEMORY} or None, got {ng_size}")
        else:
            sets = _nearest(instance, chosen, ng_size)
        width = max((len(s) for s in sets.values()), default=1)
        ng = np.full((n, width), -1, dtype=np.int32)
        sizes = np.zeros(n, dtype=np.int32)
        position = np.full((n, n), -1, dtype=np.int32)
        for j, members in sets.items():
            ng[j, : len(members)] = members
            sizes[j] = len(members)
            position[j, members] = np.arange(len(members), dtype=np.int32)
        return cls(
            travel_time=np.ascontiguousarray(instance.travel_time, dtype=np.float64),
            service=np.ascontiguousarray(instance.service, dtype=np.float64),
            ready=np.ascontiguousarray(instance.ready, dtype=np.float64),
            latest=np.ascontiguousarray(instance.latest_start, dtype=np.float64),
            resource=np.ascontiguousarray(instance.resource, dtype=np.float64),
            back=np.ascontiguousarray(instance.resources_to_depot, dtype=np.float64),
            capacity=float(instance.capacity),
            horizon=float(instance.horizon),
            customers=np.array(chosen, dtype=np.int64),
            ng=ng,
            ng_size=sizes,
            ng_position=position,
            shared=neighbourhoods is None and ng_size is None,
        )


def _given(
    neighbourhoods: Mapping[int, Sequence[int]], customers: list[int]
) -> dict[int, list[int]]:
    """Each customer's N(j) as given, j first; every member must be a customer."""
    allowed = set(customers)
    out = {}
    for j in customers:
        members = list(dict.fromkeys([j, *(int(k) for k in neighbourhoods.get(j, ()))]))
        if not set(members) <= allowed or len(members) > _MAX_MEMORY:
            raise InputError(
                f"neighbourhoods[{j}]: expected at most {_MAX_MEMORY} of the customers priced"
            )
        out[j] = members
    return out


def _nearest(instance: RoutingInstance, customers: list[int], size: int) -> dict[int, list[int]]:
    """N(j): j, then its size - 1 nearest customers (ties by node number)."""
    out = {}
    for j in customers:
        others = sorted((instance.travel_time[j, k], k) for k in customers if k != j)
        out[j] = [j, *(k for _, k in others[: size - 1])]
    return out


@dataclass(frozen=True)
class PricingResult:
    routes: list[tuple[tuple[int, ...], float]]  # (route, reduced cost), most negative first
    min_reduced_cost: float | None  # None when the labelling hit its budget or deadline
    labels: int


def price_routes(
    data: LabellingData,
    arc_reduced: NDArray[np.float64],
    allowed: NDArray[np.bool_],
    src_sets: NDArray[np.int32],
    src_penalties: NDArray[np.float64],
    src_memory: NDArray[np.bool_] | None = None,
    *,
    max_labels: int = 2_000_000,
    keep: int = 60,
    deadline: float = math.inf,
    bidirectional: bool | None = None,
    completion_bounds: bool = True,
) -> PricingResult:
    """Routes of least reduced cost: the sum of ``arc_reduced`` over the route's arcs plus,
    per subset-row cut k, ``src_penalties[k]`` per second visit in ``src_sets[k]`` (the
    count reset to 0 on moving to a node outside ``src_memory[k]``; the set is always in
    its memory; None: full memory). Only arcs with ``allowed`` are used.

    ``min_reduced_cost``: the least reduced cost of any ng-route when it is 0 or less; a
    positive value (or inf) means only that no ng-route has a reduced cost of 0 or less;
    None when ``max_labels`` or ``deadline`` (a ``time.perf_counter`` value) stopped the
    labelling. With ``completion_bounds`` (the default) labels that cannot lead to a
    route of reduced cost 0 or less are not made (:func:`_completion_bounds`); without,
    the minimum is exact whatever its sign. Labelling is forward only:
    ``bidirectional`` True is refused.
    """
    if bidirectional:
        raise InputError("bidirectional labelling is not implemented; use None or False")
    n = data.n_nodes
    network = _network(data, arc_reduced, allowed)
    cuts = _cuts(n, src_sets, src_penalties, src_memory)
    memory = (data.ng, data.ng_size, data.ng_position, data.shared)
    bounds = (
        _completion_bounds(network, _BUCKETS)
        if completion_bounds
        else (np.full((n, 1), -np.inf), 0.0, 0.0)
    )
    n_labels, complete, closed, nodes, parents = _label(
        network, memory, cuts, max(int(max_labels), 1), float(deadline), bounds
    )
    closed = closed[:n_labels]
    best = float(closed.min()) if n_labels else math.inf
    found = np.flatnonzero(closed < NEGATIVE)
    order = found[np.argsort(closed[found], kind="stable")][: max(keep, 0)]
    routes = [(_path(int(lid), nodes, parents), float(closed[lid])) for lid in order]
    return PricingResult(routes, best if complete else None, int(n_labels))


def _network(
    data: LabellingData, arc_reduced: NDArray[np.float64], allowed: NDArray[np.bool_]
) -> _Network:
    """The kernels' network tuple (checked matrices; windows, capacity and horizon with the
    tolerance)."""
    n = data.n_nodes
    return (
        data.travel_time,
        data.service,
        data.ready,
        data.latest + FEASIBILITY_TOL,
        data.resource,
        data.back,
        _matrix("arc_reduced", arc_reduced, n, np.float64),
        _matrix("allowed", allowed, n, np.bool_),
        data.customers,
        data.capacity + FEASIBILITY_TOL,
        data.horizon + FEASIBILITY_TOL,
    )


def completion_bounds(
    data: LabellingData, arc_reduced: NDArray[np.float64], allowed: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], float, float]:
    """The completion bounds :func:`price_routes` prunes by: ``(bound, t0, per_bucket)``,
    ``bound[j, b]`` at most the reduced cost of any way back to the depot from customer
    j served from the start of time bucket ``b = int((start - t0) * per_bucket)`` (the
    last bucket beyond); see :func:`_completion_bounds`."""
    network = _network(data, arc_reduced, allowed)
    bound, t0, per_bucket = _completion_bounds(network, _BUCKETS)
    return bound, float(t0), float(per_bucket)


def _matrix(name: str, value: NDArray[Any], n: int, dtype: Any) -> NDArray[Any]:
    a: NDArray[Any] = np.ascontiguousarray(value, dtype=dtype)
    if a.shape != (n, n):
        raise InputError(f"{name}: expected a {n} x {n} matrix, got shape {a.shape}")
    return a


def _cuts(
    n: int,
    src_sets: NDArray[np.integer[Any]],
    penalties: NDArray[np.float64],
    memory: NDArray[np.bool_] | None,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint64], NDArray[np.float64]]:
    """The cuts of positive penalty as the kernel wants them: for each node the cuts whose
    set holds it (``start``, ``index``), per node the bits of the cuts whose memory holds
    it (``keeps``: states not reset there), and the penalties."""
    sets = np.asarray(src_sets, dtype=np.int64).reshape(-1, 3)
    penalties = np.asarray(penalties, dtype=np.float64).ravel()
    if len(penalties) != len(sets):
        raise InputError(f"src_penalties: expected {len(sets)} values, got {len(penalties)}")
    if sets.size and (sets.min() < 1 or sets.max() >= n):
        raise InputError(f"src_sets: customers must be in 1..{n - 1}")
    if not np.all(penalties >= 0):
        raise InputError("src_penalties: must be non-negative")
    if memory is not None:
        memory = np.asarray(memory, dtype=np.bool_)
        if memory.shape != (len(sets), n):
            raise InputError(f"src_memory: expected shape {(len(sets), n)}, got {memory.shape}")
    active = np.flatnonzero(penalties > 0)
    words = max(1, (len(active) + 63) // 64)
    keeps = np.zeros((n, words), dtype=np.uint64)
    members: list[list[int]] = [[] for _ in range(n)]
    for bit, k in enumerate(active):
        held = np.ones(n, dtype=bool) if memory is None else memory[k].copy()
        held[sets[k]] = True
        keeps[held, bit // 64] |= np.uint64(1) << np.uint64(bit % 64)
        for j in set(sets[k].tolist()):
            members[j].append(bit)
    start = np.zeros(n + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(m) for m in members])
    index = np.array([b for m in members for b in m], dtype=np.int64)
    return start, index, keeps, np.ascontiguousarray(penalties[active])


def _path(lid: int, nodes: NDArray[np.int64], parents: NDArray[np.int64]) -> tuple[int, ...]:
    path = []
    while lid > 0:
        path.append(int(nodes[lid]))
        lid = int(parents[lid])
    return tuple(reversed(path))


_warmed_up = False


def warm_up() -> None:
    """Compile the kernels once per process (or load them from numba's on-disk cache)
    before a router starts its clock: the first use after an install compiles for tens
    of seconds, which a time limit should not pay for. Shared-memory and ng pricing,
    with and without subset-row cuts, and the completion bounds are all run once on a
    three-customer instance, and so is the compiled listing of the routes in a gap."""
    global _warmed_up
    if _warmed_up:
        return
    from milp_uav.progress import spinner

    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    travel = np.hypot(*(nodes[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1))
    instance = RoutingInstance(
        name="warm-up",
        travel_time=travel,
        cost=travel,
        resource=travel,
        capacity=10.0,
        ready=np.zeros(4),
        due=np.full(4, 10.0),
        service=np.zeros(4),
        horizon=10.0,
    )
    arc_reduced = travel - 5.0
    allowed = np.ones((4, 4), dtype=bool)
    no_cuts = np.zeros((0, 3), dtype=np.int32), np.zeros(0)
    cut = np.array([[1, 2, 3]], dtype=np.int32), np.array([0.5])
    with spinner("compiling the route pricing (the first use after an install)"):
        customers = [1, 2, 3]
        for data in (
            LabellingData.of(instance, customers, None),
            LabellingData.of(instance, customers, 2),
        ):
            for sets, penalties in (no_cuts, cut):
                price_routes(data, arc_reduced, allowed, sets, penalties)
                memory = np.ones((len(sets), 4), dtype=bool)
                price_routes(data, arc_reduced, allowed, sets, penalties, memory)
            bounds = completion_bounds(data, arc_reduced, allowed)
        # the listing of the routes in a gap, with and without subset-row cuts
        from milp_uav.routing.enumerate import (
            ReducedCostLimit,
            SubsetRowPenalties,
            enumerate_routes,
        )

        rows = SubsetRowPenalties.of(cut[0], np.ones((1, 4), dtype=bool), cut[1], 4)
        for subset_rows in (None, rows):
            limit = ReducedCostLimit(arc_reduced, *bounds, 1.0, subset_rows)
            enumerate_routes(instance, reduced=limit)
    _warmed_up = True


# --- the compiled kernel -------------------------------------------------------------
# Array arguments are typed loosely: numba compiles each kernel for the dtypes it gets.
_F = NDArray[np.float64]
_I = NDArray[np.int64]
_U = NDArray[np.uint64]
_A = NDArray[Any]
# store of labels: floats (time, resource, reduced cost, closing reduced cost), links
# (node, parent, alive), ng-memory, cut states, the heap of label ids waiting to be extended
_Store = tuple[_F, _I, _U, _U, _I]


@numba.njit(cache=True)
def perf_now() -> float:
    with numba.objmode(now="float64"):
        now = time.perf_counter()
    return now


# growth copies by loops: a slice assignment compiles several times slower
@numba.njit(cache=True)
def grow_1d(a: _A, size: int) -> _A:
    out = np.empty(size, dtype=a.dtype)
    for k in range(a.shape[0]):
        out[k] = a[k]
    return out


@numba.njit(cache=True)
def grow_2d(a: _A, size: int) -> _A:
    out = np.empty((size, a.shape[1]), dtype=a.dtype)
    for k in range(a.shape[0]):
        for c in range(a.shape[1]):
            out[k, c] = a[k, c]
    return out


@numba.njit(cache=True)
def _new_store(size: int, words: int) -> _Store:
    return (
        np.empty((size, 4)),
        np.empty((size, 3), dtype=np.int64),
        np.empty(size, dtype=np.uint64),
        np.zeros((size, words), dtype=np.uint64),
        np.empty(size, dtype=np.int64),
    )


@numba.njit(cache=True)
def _grown(store: _Store, size: int) -> _Store:
    floats, links, mems, srcs, heap = store
    return (
        grow_2d(floats, size),
        grow_2d(links, size),
        grow_1d(mems, size),
        grow_2d(srcs, size),
        grow_1d(heap, size),
    )


@numba.njit(cache=True)
def _before(floats: _F, a: int, b: int) -> bool:
    """Heap order: earlier time first, then the older label."""
    return floats[a, 0] < floats[b, 0] or (floats[a, 0] == floats[b, 0] and a < b)


@numba.njit(cache=True)
def _heap_push(heap: _I, size: int, lid: int, floats: _F) -> None:
    k = size
    heap[k] = lid
    while k > 0:
        up = (k - 1) // 2
        if _before(floats, heap[up], heap[k]):
            break
        heap[up], heap[k] = heap[k], heap[up]
        k = up


@numba.njit(cache=True)
def _heap_pop(heap: _I, size: int, floats: _F) -> int:
    """Remove and return the first label id; ``size`` is the count before the pop."""
    top = heap[0]
    size -= 1
    heap[0] = heap[size]
    k = 0
    while True:
        low = k
        for child in (2 * k + 1, 2 * k + 2):
            if child < size and _before(floats, heap[child], heap[low]):
                low = child
        if low == k:
            return int(top)
        heap[low], heap[k] = heap[k], heap[low]
        k = low


@numba.njit(cache=True)
def _extra(mine: _U, theirs: _U, penalties: _F) -> float:
    """The penalties of the cuts whose state is 1 in ``mine`` and 0 in ``theirs``."""
    total = 0.0
    for w in range(mine.shape[0]):
        x = mine[w] & ~theirs[w]
        bit = 0
        while x != U0:
            if x & U1:
                total += penalties[w * 64 + bit]
            x >>= U1
            bit += 1
    return total


@numba.njit(cache=True)
def _move_row(vals: _F, fmems: _U, source: int, target: int) -> None:
    for c in range(4):
        vals[target, c] = vals[source, c]
    fmems[target] = fmems[source]


@numba.njit(cache=True)
def _enter_front(
    vals: _F,
    fmems: _U,
    count: int,
    label: tuple[float, float, float, Any],
    src: _U,
    store: _Store,
    penalties: _F,
) -> int:
    """Enter a new label (time, resource, reduced cost, memory) in the front of its node,
    kept contiguous (``vals``: time, resource, reduced cost, label id; ``fmems``: memory)
    for a fast scan. One pass retires the labels the new one dominates (compacting the
    front) until one dominates it. Returns the new count without the new label, negated
    minus one when the new label is dominated (those retired before are dominated too)."""
    links, srcs = store[1], store[3]
    s, r, c, mem = label
    cuts = penalties.shape[0] > 0
    kept = 0
    for f in range(count):
        to, ro, co, mo = vals[f, 0], vals[f, 1], vals[f, 2], fmems[f]
        if co <= c + _EPS and to <= s + _EPS and ro <= r + _EPS and mo & ~mem == U0:
            o = int(vals[f, 3])
            if not cuts or co + _extra(srcs[o], src, penalties) <= c + _EPS:
                if kept == f:  # nothing retired: the front is as it was
                    return -count - 1
                for g in range(f, count):
                    _move_row(vals, fmems, g, kept)
                    kept += 1
                return -kept - 1
        if c <= co + _EPS and s <= to + _EPS and r <= ro + _EPS and mem & ~mo == U0:
            o = int(vals[f, 3])
            if not cuts or c + _extra(src, srcs[o], penalties) <= co + _EPS:
                links[o, 2] = 0
                continue
        if kept != f:
            _move_row(vals, fmems, f, kept)
        kept += 1
    return kept


@numba.njit(cache=True)
def _move_memory(mem: Any, i: int, j: int, ng: _A, ng_size: _A, position: _A, shared: bool) -> Any:
    """The ng-memory at j of a label at i with memory ``mem``: (mem ∩ N(j)) ∪ {j}."""
    out = U1 << np.uint64(position[j, j])
    if shared:
        return mem | out
    for p in range(ng_size[i]):
        if (mem >> np.uint64(p)) & U1:
            q = position[j, ng[i, p]]
            if q >= 0:
                out |= U1 << np.uint64(q)
    return out


@numba.njit(cache=True)
def _move_cuts(state: _U, j: int, cuts: tuple[_I, _I, _U, _F], out: _U) -> float:
    """The cut states after moving to j (reset outside each memory, counted in each set),
    written to ``out``; returns the penalties paid."""
    start, index, keeps, penalties = cuts
    paid = 0.0
    for w in range(state.shape[0]):
        out[w] = state[w] & keeps[j, w]
    for e in range(start[j], start[j + 1]):
        k = index[e]
        word, bit = k // 64, U1 << np.uint64(k % 64)
        if out[word] & bit:
            out[word] &= ~bit
            paid += penalties[k]
        else:
            out[word] |= bit
    return paid


# the instance and the duals: travel time, service, ready, latest start, resource, least
# resource back, arc reduced costs, allowed arcs, customers, capacity, horizon
_Network = tuple[_F, _F, _F, _F, _F, _F, _F, NDArray[np.bool_], _I, float, float]
_Memory = tuple[_A, _A, _A, bool]  # ng, ng_size, ng_position, shared
_Cuts = tuple[_I, _I, _U, _F]  # see _cuts
_Bounds = tuple[_F, float, float]  # completion bound per node and time bucket, t0, 1 / width


@numba.njit(cache=True)
def _completion_bounds(network: _Network, buckets: int) -> _Bounds:
    """A lower bound on the reduced cost of every way back to the depot from each customer,
    per time bucket of its service start (the bucket's earliest time).

    The ways back are relaxed: no ng-memory, no capacity, no subset-row penalty (all >= 0),
    so each bound is at most the least reduced cost of any feasible completion. Later
    starts leave fewer completions, so the bound at a bucket's start holds for the whole
    bucket; a move to the same bucket is settled by Bellman-Ford, and a negative cycle
    inside one bucket leaves that bucket unbounded (-inf: no pruning there).
    """
    tt, svc, ready, latest, _, _, arc, allowed, customers, _, horizon = network
    n = tt.shape[0]
    t0 = ready[0]
    width = max((horizon - t0) / buckets, 1e-12)
    per_bucket = 1.0 / width
    f = np.full((n, buckets), np.inf)
    for b in range(buckets - 1, -1, -1):
        tb = t0 + b * width
        for j in customers:
            if tb > latest[j]:
                continue
            best = np.inf
            if allowed[j, 0] and tb + svc[j] + tt[j, 0] <= horizon:
                best = arc[j, 0]
            for k in customers:
                if k == j or not allowed[j, k]:
                    continue
                tk = max(tb + svc[j] + tt[j, k], ready[k])
                if tk > latest[k]:
                    continue
                bk = min(int((tk - t0) * per_bucket), buckets - 1)
                if bk > b and arc[j, k] + f[k, bk] < best:
                    best = arc[j, k] + f[k, bk]
            f[j, b] = best
        changed = True
        rounds = 0
        while changed and rounds <= n:
            changed = False
            rounds += 1
            for j in customers:
                if tb > latest[j]:
                    continue
                for k in customers:
                    if k == j or not allowed[j, k]:
                        continue
                    tk = max(tb + svc[j] + tt[j, k], ready[k])
                    if tk > latest[k] or min(int((tk - t0) * per_bucket), buckets - 1) != b:
                        continue
                    if arc[j, k] + f[k, b] < f[j, b] - 1e-12:
                        f[j, b] = arc[j, k] + f[k, b]
                        changed = True
        if changed:
            for j in customers:
                f[j, b] = -np.inf
    return f, t0, per_bucket


@numba.njit(cache=True)
def _extend(
    lid: int,
    n_labels: int,
    store: _Store,
    fronts: tuple[list[_F], list[_U], _I],
    network: _Network,
    memory: _Memory,
    cuts: _Cuts,
    max_labels: int,
    bounds: _Bounds,
) -> tuple[int, bool]:
    """Extend label ``lid`` to every customer it may move to, into a store with room for
    them; returns the new label count and False when ``max_labels`` stopped it. A label
    whose reduced cost plus the completion bound at its node and time is positive is not
    made: no route through it has a reduced cost of 0 or less."""
    tt, svc, ready, latest, res, back, arc, allowed, customers, cap, horizon = network
    completion, t0, per_bucket = bounds
    last_bucket = completion.shape[1] - 1
    floats, links, mems, srcs, _ = store
    ng, ng_size, position, shared = memory
    state = np.empty(srcs.shape[1], dtype=np.uint64)
    i = links[lid, 0]
    t, r, c, mem = floats[lid, 0], floats[lid, 1], floats[lid, 2], mems[lid]
    leave = t + svc[i]
    for j in customers:
        if not allowed[i, j]:
            continue
        p = position[i, j]
        if p >= 0 and (mem >> np.uint64(p)) & U1:
            continue
        s = max(leave + tt[i, j], ready[j])
        rj = r + res[i, j]
        if s > latest[j] or rj + back[j] > cap:
            continue
        mj = _move_memory(mem, i, j, ng, ng_size, position, shared)
        cj = c + arc[i, j] + _move_cuts(srcs[lid], j, cuts, state)
        bucket = min(int((s - t0) * per_bucket), last_bucket)
        if cj + completion[j, max(bucket, 0)] > _PRUNE_SLACK * (1.0 + abs(cj)):
            continue
        vals, fmems, counts = fronts[0][j], fronts[1][j], fronts[2]
        kept = _enter_front(vals, fmems, counts[j], (s, rj, cj, mj), state, store, cuts[3])
        if kept < 0:
            counts[j] = -kept - 1
            continue
        counts[j] = kept
        if n_labels >= max_labels:
            return n_labels, False
        new = n_labels
        n_labels += 1
        floats[new, 0], floats[new, 1], floats[new, 2] = s, rj, cj
        links[new, 0], links[new, 1], links[new, 2] = j, lid, 1
        mems[new], srcs[new] = mj, state
        home = allowed[j, 0] and rj + res[j, 0] <= cap and s + svc[j] + tt[j, 0] <= horizon
        floats[new, 3] = cj + arc[j, 0] if home else np.inf
        if kept == fmems.shape[0]:
            vals, fmems = grow_2d(vals, 2 * kept), grow_1d(fmems, 2 * kept)
            fronts[0][j], fronts[1][j] = vals, fmems
        vals[kept, 0], vals[kept, 1], vals[kept, 2], vals[kept, 3] = s, rj, cj, new
        fmems[kept] = mj
        counts[j] = kept + 1
    return n_labels, True


@numba.njit(cache=True)
def _label(
    network: _Network,
    memory: _Memory,
    cuts: _Cuts,
    max_labels: int,
    deadline: float,
    bounds: _Bounds,
) -> tuple[int, bool, _F, _I, _I]:
    """The labelling; returns (labels, complete, closing reduced cost per label, node per
    label, parent per label). The latest starts, capacity and horizon include the
    tolerance. Labels are extended in order of time."""
    n, width = network[0].shape[0], len(network[8])  # a label has a child per customer at most
    size = min(max_labels + 1, _FIRST_CAPACITY)
    store = _new_store(size, cuts[2].shape[1])
    floats, links, mems, srcs, heap = store
    floats[0, 0], floats[0, 1], floats[0, 2], floats[0, 3] = network[2][0], 0.0, 0.0, np.inf
    links[0, 0], links[0, 1], links[0, 2] = 0, -1, 1
    mems[0], srcs[0], heap[0] = U0, U0, 0
    # each node's front: (time, resource, reduced cost, id) rows, memories, count
    values, memories = [np.empty((16, 4))], [np.empty(16, dtype=np.uint64)]
    for _node in range(1, n):  # a loop: a comprehension here miscompiles
        values.append(np.empty((16, 4)))
        memories.append(np.empty(16, dtype=np.uint64))
    fronts = (values, memories, np.zeros(n, dtype=np.int64))
    one: Any = np.int64(1)  # not the literal 1: that would compile the callees twice
    n_labels, heap_size, extended = one, one, 0
    while heap_size > 0:
        lid = _heap_pop(store[4], heap_size, store[0])
        heap_size -= 1
        if not store[1][lid, 2]:
            continue
        if extended % _CLOCK_EVERY == 0 and perf_now() > deadline:
            return n_labels, False, store[0][:, 3], store[1][:, 0], store[1][:, 1]
        extended += 1
        if n_labels + width > size and size <= max_labels:
            size = min(max(2 * size, n_labels + width), max_labels + 1)
            store = _grown(store, size)
        before = n_labels
        n_labels, within = _extend(
            lid, n_labels, store, fronts, network, memory, cuts, max_labels, bounds
        )
        if not within:
            return n_labels, False, store[0][:, 3], store[1][:, 0], store[1][:, 1]
        for new in range(before, n_labels):
            _heap_push(store[4], heap_size, new, store[0])
            heap_size += 1
    return n_labels, True, store[0][:, 3], store[1][:, 0], store[1][:, 1]
