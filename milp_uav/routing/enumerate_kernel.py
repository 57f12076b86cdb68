"""The compiled kernel of the route enumeration under a reduced-cost limit.

It runs the same steps, in the same order, as the Python enumeration of
:mod:`milp_uav.routing.enumerate` with a :class:`~milp_uav.routing.enumerate.ReducedCostLimit`
(breadth first by route length; per level, the labels of each (customer set, last
customer) in the order their fronts were opened, each front in the order its labels were
made; the same pruning, dominance and tolerances), so the two list the same routes
(only the clock is read less often: every 64 fronts). It
is what lets the listing of the routes in a gap [BPC.enum] run on fields of about a
hundred CHs, where the Python loop makes some ten thousand labels a second.

Customer sets are two 64-bit words (customer j is bit j - 1), so it takes at most 128
customers; the caller falls back to the Python loop beyond. The subset-row cuts' states
are bit sets of as many words as the cuts of positive penalty need.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba import types
from numba.typed import Dict

from milp_uav.routing.labelling import grow_1d, grow_2d, perf_now

MAX_CUSTOMERS = 128
_CLOCK_EVERY = 64  # fronts extended between two looks at the clock

# why the kernel stopped
COMPLETE, ROUTE_BUDGET, LENGTH_LIMIT, TIME_BUDGET, LABEL_BUDGET = 0, 1, 2, 3, 4

_KEY3 = types.UniTuple(types.int64, 3)
_KEY2 = types.UniTuple(types.int64, 2)


@numba.njit(cache=True)
def _has(lo: Any, hi: Any, j: int) -> bool:
    b = j - 1
    if b < 64:
        return (lo >> b) & 1 == 1
    return (hi >> (b - 64)) & 1 == 1


@numba.njit(cache=True)
def _with(lo: Any, hi: Any, j: int) -> tuple[Any, Any]:
    b = j - 1
    one = np.int64(1)
    if b < 64:
        return lo | (one << b), hi
    return lo, hi | (one << (b - 64))


@numba.njit(cache=True)
def _new_level(size: int, words: int) -> Any:
    return (
        np.empty(size),  # 0 service start
        np.empty(size),  # 1 resource
        np.empty(size),  # 2 cost
        np.empty(size),  # 3 reduced cost
        np.empty(size, dtype=np.int64),  # 4 global id (paths)
        np.empty(size, dtype=np.int64),  # 5 next label of the front (-1: none)
        np.empty((size, words), dtype=np.uint64),  # 6 subset-row states
    )


@numba.njit(cache=True)
def _grow_level(level: Any, size: int) -> Any:
    return (
        grow_1d(level[0], size),
        grow_1d(level[1], size),
        grow_1d(level[2], size),
        grow_1d(level[3], size),
        grow_1d(level[4], size),
        grow_1d(level[5], size),
        grow_2d(level[6], size),
    )


@numba.njit(cache=True)
def list_routes(
    customers: Any,
    tt: Any,
    svc: Any,
    ready: Any,
    latest: Any,
    res: Any,
    cost: Any,
    back: Any,
    cap: float,
    horizon: float,
    fixed_cost: float,
    arc_reduced: Any,
    completion: Any,
    t0_bounds: float,
    per_bucket: float,
    limit: float,
    hit: Any,
    keep: Any,
    penalty: Any,
    max_routes: int,
    max_length: int,
    max_labels: int,
    deadline: float,
    tol: float,
) -> Any:
    """The enumeration; returns (stop code, labels counted, the best route per set as
    arrays (low word, high word, cost, label id, resource, return time), their number,
    and every label's parent and node). ``max_length``/``max_labels`` < 0: no limit."""
    last_bucket = completion.shape[1] - 1
    words = hit.shape[1]
    size = 1024
    parent = np.empty(size, dtype=np.int64)
    node = np.empty(size, dtype=np.int64)
    parent[0], node[0] = -1, 0
    n_paths = 1
    # fronts of the level: (set low, set high, last), first and last label, in order
    f_lo = np.empty(64, dtype=np.int64)
    f_hi = np.empty(64, dtype=np.int64)
    f_last = np.empty(64, dtype=np.int64)
    f_head = np.empty(64, dtype=np.int64)
    f_tail = np.empty(64, dtype=np.int64)
    n_fronts = 0
    level = _new_level(256, words)
    n_level = 0
    t0 = ready[0] + svc[0]
    for j in customers:
        s = max(t0 + tt[0, j], ready[j])
        if s > latest[j] or res[0, j] + back[j] > cap:
            continue
        bucket = min(int((s - t0_bounds) * per_bucket), last_bucket)
        if arc_reduced[0, j] + completion[j, max(bucket, 0)] > limit:
            continue
        if n_paths == parent.shape[0]:
            parent, node = grow_1d(parent, 2 * n_paths), grow_1d(node, 2 * n_paths)
        parent[n_paths], node[n_paths] = 0, j
        if n_level == level[0].shape[0]:
            level = _grow_level(level, 2 * n_level)
        lo, hi = _with(np.int64(0), np.int64(0), j)
        level[0][n_level], level[1][n_level] = s, res[0, j]
        level[2][n_level], level[3][n_level] = fixed_cost + cost[0, j], arc_reduced[0, j]
        level[4][n_level], level[5][n_level] = n_paths, -1
        for w in range(words):
            level[6][n_level, w] = hit[j, w]  # a first visit: count 1 in its cuts
        if n_fronts == f_lo.shape[0]:
            f_lo, f_hi, f_last = (
                grow_1d(f_lo, 2 * n_fronts),
                grow_1d(f_hi, 2 * n_fronts),
                grow_1d(f_last, 2 * n_fronts),
            )
            f_head, f_tail = grow_1d(f_head, 2 * n_fronts), grow_1d(f_tail, 2 * n_fronts)
        f_lo[n_fronts], f_hi[n_fronts], f_last[n_fronts] = lo, hi, j
        f_head[n_fronts], f_tail[n_fronts] = n_level, n_level
        n_fronts += 1
        n_level += 1
        n_paths += 1
    created = n_paths - 1
    best_at = Dict.empty(key_type=_KEY2, value_type=types.int64)
    b_lo = np.empty(64, dtype=np.int64)
    b_hi = np.empty(64, dtype=np.int64)
    b_cost = np.empty(64)
    b_lid = np.empty(64, dtype=np.int64)
    b_res = np.empty(64)
    b_ret = np.empty(64)
    n_best = 0
    length = 1
    stop = COMPLETE
    state = np.empty(words, dtype=np.uint64)
    while n_fronts > 0:
        # close every label of this length into a route; keep the cheapest per set
        for f in range(n_fronts):
            last = f_last[f]
            k = f_head[f]
            while k >= 0:
                total_r = level[1][k] + res[last, 0]
                returned = level[0][k] + svc[last] + tt[last, 0]
                if (
                    total_r <= cap
                    and returned <= horizon
                    and level[3][k] + arc_reduced[last, 0] <= limit
                ):
                    total_c = level[2][k] + cost[last, 0]
                    key2 = (f_lo[f], f_hi[f])
                    at = best_at[key2] if key2 in best_at else -1  # noqa: SIM401 (typed get: Optional)
                    if at < 0:
                        if n_best == b_lo.shape[0]:
                            grown = 2 * n_best
                            b_lo, b_hi, b_lid = (
                                grow_1d(b_lo, grown),
                                grow_1d(b_hi, grown),
                                grow_1d(b_lid, grown),
                            )
                            b_cost, b_res, b_ret = (
                                grow_1d(b_cost, grown),
                                grow_1d(b_res, grown),
                                grow_1d(b_ret, grown),
                            )
                        at = n_best
                        best_at[key2] = at
                        b_lo[at], b_hi[at] = f_lo[f], f_hi[f]
                        b_cost[at] = np.inf
                        n_best += 1
                    if total_c < b_cost[at] - 1e-12:
                        b_cost[at], b_lid[at] = total_c, level[4][k]
                        b_res[at], b_ret[at] = total_r, returned
                k = level[5][k]
        if n_best >= max_routes:
            stop = ROUTE_BUDGET
            break
        if max_length >= 0 and length >= max_length:
            stop = LENGTH_LIMIT
            break
        # the labels one customer longer
        nxt = _new_level(max(256, n_level), words)
        n_next = 0
        g_lo = np.empty(max(64, n_fronts), dtype=np.int64)
        g_hi = np.empty_like(g_lo)
        g_last = np.empty_like(g_lo)
        g_head = np.empty_like(g_lo)
        g_tail = np.empty_like(g_lo)
        n_groups = 0
        index = Dict.empty(key_type=_KEY3, value_type=types.int64)
        for f in range(n_fronts):
            if f % _CLOCK_EVERY == 0 and perf_now() > deadline:
                stop = TIME_BUDGET
                break
            if max_labels >= 0 and n_paths - 1 > max_labels:
                stop = LABEL_BUDGET
                break
            lo, hi, last = f_lo[f], f_hi[f], f_last[f]
            k = f_head[f]
            while k >= 0:
                s, r, c, rc, lid = level[0][k], level[1][k], level[2][k], level[3][k], level[4][k]
                leave = s + svc[last]
                for j in customers:
                    if _has(lo, hi, j):
                        continue
                    sj = leave + tt[last, j]
                    if sj < ready[j]:
                        sj = ready[j]
                    if sj > latest[j]:
                        continue
                    rj = r + res[last, j]
                    if rj + back[j] > cap:
                        continue
                    rcj = rc + arc_reduced[last, j]
                    for w in range(words):  # as SubsetRowCut.coefficient: forget, then count
                        kept = level[6][k, w] & keep[j, w]
                        fired = kept & hit[j, w]
                        while fired:
                            low = fired & (~fired + np.uint64(1))
                            bit = 0
                            probe = low
                            while probe > np.uint64(1):
                                probe >>= np.uint64(1)
                                bit += 1
                            rcj += penalty[64 * w + bit]
                            fired ^= low
                        state[w] = kept ^ hit[j, w]
                    bucket = min(int((sj - t0_bounds) * per_bucket), last_bucket)
                    if rcj + completion[j, max(bucket, 0)] > limit:
                        continue
                    cj = c + cost[last, j]
                    nlo, nhi = _with(lo, hi, j)
                    key = (nlo, nhi, j)
                    g = index[key] if key in index else -1  # noqa: SIM401 (as above)
                    if g >= 0:
                        dominated = False
                        m = g_head[g]
                        while m >= 0:
                            if (
                                sj + tol >= nxt[0][m]
                                and rj + tol >= nxt[1][m]
                                and cj + tol >= nxt[2][m]
                            ):
                                dominated = True
                                break
                            m = nxt[5][m]
                        if dominated:
                            continue
                        # drop the labels the new one dominates, keeping the others' order
                        prev = -1
                        m = g_head[g]
                        while m >= 0:
                            after = nxt[5][m]
                            if (
                                sj <= nxt[0][m] + tol
                                and rj <= nxt[1][m] + tol
                                and cj <= nxt[2][m] + tol
                            ):
                                if prev < 0:
                                    g_head[g] = after
                                else:
                                    nxt[5][prev] = after
                            else:
                                prev = m
                            m = after
                        g_tail[g] = prev
                    else:
                        if n_groups == g_lo.shape[0]:
                            grown = 2 * n_groups
                            g_lo, g_hi, g_last = (
                                grow_1d(g_lo, grown),
                                grow_1d(g_hi, grown),
                                grow_1d(g_last, grown),
                            )
                            g_head, g_tail = grow_1d(g_head, grown), grow_1d(g_tail, grown)
                        g = n_groups
                        index[key] = g
                        g_lo[g], g_hi[g], g_last[g] = nlo, nhi, j
                        g_head[g], g_tail[g] = -1, -1
                        n_groups += 1
                    if n_paths == parent.shape[0]:
                        parent, node = grow_1d(parent, 2 * n_paths), grow_1d(node, 2 * n_paths)
                    parent[n_paths], node[n_paths] = lid, j
                    if n_next == nxt[0].shape[0]:
                        nxt = _grow_level(nxt, 2 * n_next)
                    nxt[0][n_next], nxt[1][n_next], nxt[2][n_next] = sj, rj, cj
                    nxt[3][n_next], nxt[4][n_next], nxt[5][n_next] = rcj, n_paths, -1
                    for w in range(words):
                        nxt[6][n_next, w] = state[w]
                    if g_tail[g] < 0:
                        g_head[g] = n_next
                    else:
                        nxt[5][g_tail[g]] = n_next
                    g_tail[g] = n_next
                    n_next += 1
                    n_paths += 1
                k = level[5][k]
            if stop != COMPLETE:
                break
        if stop != COMPLETE:
            break
        level, n_level = nxt, n_next
        f_lo, f_hi, f_last, f_head, f_tail = g_lo, g_hi, g_last, g_head, g_tail
        # fronts emptied by dominance are dropped, as the Python loop never keeps them
        n_fronts = 0
        for g in range(n_groups):
            if f_head[g] >= 0:
                f_lo[n_fronts], f_hi[n_fronts], f_last[n_fronts] = f_lo[g], f_hi[g], f_last[g]
                f_head[n_fronts], f_tail[n_fronts] = f_head[g], f_tail[g]
                n_fronts += 1
        for f in range(n_fronts):
            k = f_head[f]
            while k >= 0:
                created += 1
                k = level[5][k]
        length += 1
    return (
        stop,
        created,
        b_lo[:n_best],
        b_hi[:n_best],
        b_cost[:n_best],
        b_lid[:n_best],
        b_res[:n_best],
        b_ret[:n_best],
        parent[:n_paths],
        node[:n_paths],
    )
