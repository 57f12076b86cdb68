"""A start for the P2 cover master: row-weighting local search for unicost set cover.

The master MILP (``models/p2_cover.py``) proves the count, but at the paper's scale its
own heuristics need minutes to find a good cover: on the default scenario HiGHS had 30
CHs after 36 s, 28 after 113 s and 27 after 274 s, from a greedy start of 43. This
search, RWLS of Gao, Weise and Li (2015, "An efficient local search heuristic with row
weighting for the unicost set covering problem", EJOR 246), finds 29 there within a
second, and the master starts from it.

The search keeps a set of open sites, a weight per sensor (row) and a score per site:
for an open site minus the weight of the sensors only it covers, for a closed one the
weight of the uncovered sensors it covers. Each step, when everything is covered, it
records the cover and closes the open site of highest score; it then closes one more
(not the site opened last, the oldest on ties), opens the best site for a random
uncovered sensor (configuration checking: a site closed since none of its sensors
changed state is not reopened) and adds one to the weight of every uncovered sensor.

It ignores capacity: the caller checks every cover it returns by max-flow and keeps the
greedy start when a cover cannot be assigned within F. It is a heuristic; it proves
nothing. A run is a fixed number of steps with a seeded generator, so the same input
gives the same cover: it is reproducible under wall-time limits too (its time cap only
stops a run that would take far longer than its steps should).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

# Steps per run and runs per call: about 4 s on the default scenario (2,118 sites, 2,000
# sensors) on 2 cores; more steps found no smaller cover there (29 CHs; 800,000 steps).
DEFAULT_STEPS = 50_000
DEFAULT_RUNS = 2


@dataclass(frozen=True)
class CoverSearch:
    """The best cover found (site indices), the steps run and the time taken."""

    sites: NDArray[np.int64]
    steps: int
    runs: int
    seconds: float
    stopped_by_time: bool


@numba.njit(cache=True)
def _move(
    j: int,
    opening: bool,
    col_ptr: NDArray[np.int64],
    col_rows: NDArray[np.int64],
    row_ptr: NDArray[np.int64],
    row_cols: NDArray[np.int64],
    weight: NDArray[np.int64],
    times_covered: NDArray[np.int64],
    score: NDArray[np.int64],
    free_to_open: NDArray[np.bool_],
    is_open: NDArray[np.bool_],
    uncovered: NDArray[np.int64],
    uncovered_at: NDArray[np.int64],
    n_uncovered: int,
) -> int:
    """Open or close site ``j`` and update the scores and the uncovered list; returns the
    new number of uncovered sensors."""
    is_open[j] = opening
    score[j] = -score[j]
    for k in range(col_ptr[j], col_ptr[j + 1]):
        r = col_rows[k]
        if opening:
            times_covered[r] += 1
            if times_covered[r] == 1:  # r is covered now, by j alone
                last = uncovered[n_uncovered - 1]
                uncovered[uncovered_at[r]] = last
                uncovered_at[last] = uncovered_at[r]
                n_uncovered -= 1
                for q in range(row_ptr[r], row_ptr[r + 1]):
                    c = row_cols[q]
                    if c != j:
                        score[c] -= weight[r]
                        free_to_open[c] = True
            elif times_covered[r] == 2:  # the one other coverer is no longer alone
                for q in range(row_ptr[r], row_ptr[r + 1]):
                    c = row_cols[q]
                    if is_open[c] and c != j:
                        score[c] += weight[r]
        else:
            times_covered[r] -= 1
            if times_covered[r] == 0:
                uncovered[n_uncovered] = r
                uncovered_at[r] = n_uncovered
                n_uncovered += 1
                for q in range(row_ptr[r], row_ptr[r + 1]):
                    c = row_cols[q]
                    if c != j:
                        score[c] += weight[r]
                        free_to_open[c] = True
            elif times_covered[r] == 1:
                for q in range(row_ptr[r], row_ptr[r + 1]):
                    c = row_cols[q]
                    if is_open[c]:
                        score[c] -= weight[r]
    return n_uncovered


@numba.njit(cache=True)
def _close(
    p: int,
    step: int,
    open_list: NDArray[np.int64],
    open_at: NDArray[np.int64],
    n_open: int,
    stamp: NDArray[np.int64],
    col_ptr: NDArray[np.int64],
    col_rows: NDArray[np.int64],
    row_ptr: NDArray[np.int64],
    row_cols: NDArray[np.int64],
    weight: NDArray[np.int64],
    times_covered: NDArray[np.int64],
    score: NDArray[np.int64],
    free_to_open: NDArray[np.bool_],
    is_open: NDArray[np.bool_],
    uncovered: NDArray[np.int64],
    uncovered_at: NDArray[np.int64],
    n_uncovered: int,
) -> tuple[int, int]:
    """Close the open site at position ``p`` of ``open_list`` at ``step``; not to be
    reopened before a neighbour changes. Returns the new numbers of uncovered sensors and
    of open sites."""
    j = open_list[p]
    n_uncovered = _move(j, False, col_ptr, col_rows, row_ptr, row_cols, weight, times_covered,
                        score, free_to_open, is_open, uncovered, uncovered_at,
                        n_uncovered)  # fmt: skip
    open_list[p] = open_list[n_open - 1]
    open_at[open_list[p]] = p
    free_to_open[j] = False
    stamp[j] = step
    return n_uncovered, n_open - 1


@numba.njit(cache=True)
def _best_open(
    open_list: NDArray[np.int64],
    n_open: int,
    score: NDArray[np.int64],
    stamp: NDArray[np.int64],
    banned: int,
) -> int:
    """Position in ``open_list`` of the open site with the highest score (oldest on ties)."""
    best = -1
    for p in range(n_open):
        c = open_list[p]
        if c == banned:
            continue
        if best < 0:
            best = p
            continue
        b = open_list[best]
        if score[c] > score[b] or (score[c] == score[b] and stamp[c] < stamp[b]):
            best = p
    return best


@numba.njit(cache=True)
def _rwls(
    col_ptr: NDArray[np.int64],
    col_rows: NDArray[np.int64],
    row_ptr: NDArray[np.int64],
    row_cols: NDArray[np.int64],
    start: NDArray[np.int64],
    steps: int,
    seed: int,
) -> NDArray[np.bool_]:
    """One RWLS run from the cover ``start``; returns the smallest cover it met."""
    np.random.seed(seed)  # noqa: NPY002 - numba's njit has the legacy generator only
    n_cols = len(col_ptr) - 1
    n_rows = len(row_ptr) - 1
    is_open = np.zeros(n_cols, np.bool_)
    weight = np.ones(n_rows, np.int64)
    times_covered = np.zeros(n_rows, np.int64)
    score = np.zeros(n_cols, np.int64)
    stamp = np.zeros(n_cols, np.int64)
    free_to_open = np.ones(n_cols, np.bool_)
    uncovered = np.zeros(n_rows, np.int64)
    uncovered_at = np.full(n_rows, -1, np.int64)
    open_list = np.zeros(n_cols, np.int64)
    open_at = np.full(n_cols, -1, np.int64)
    n_open = 0
    n_uncovered = n_rows
    for r in range(n_rows):
        uncovered[r] = r
        uncovered_at[r] = r
    for j in range(n_cols):  # closed sites' scores: all sensors are uncovered, weight 1
        score[j] = col_ptr[j + 1] - col_ptr[j]
    for j in start:
        if not is_open[j]:
            n_uncovered = _move(j, True, col_ptr, col_rows, row_ptr, row_cols, weight,
                                times_covered, score, free_to_open, is_open, uncovered,
                                uncovered_at, n_uncovered)  # fmt: skip
            open_list[n_open] = j
            open_at[j] = n_open
            n_open += 1
    best = is_open.copy()
    best_size = n_open if n_uncovered == 0 else n_cols + 1
    last_opened = -1
    for step in range(1, steps + 1):
        while n_uncovered == 0 and n_open > 0:
            if n_open < best_size:
                best[:] = is_open
                best_size = n_open
            p = _best_open(open_list, n_open, score, stamp, -1)
            n_uncovered, n_open = _close(p, step, open_list, open_at, n_open, stamp, col_ptr,
                                         col_rows, row_ptr, row_cols, weight, times_covered,
                                         score, free_to_open, is_open, uncovered, uncovered_at,
                                         n_uncovered)  # fmt: skip
        p = _best_open(open_list, n_open, score, stamp, last_opened)
        if p >= 0:
            n_uncovered, n_open = _close(p, step, open_list, open_at, n_open, stamp, col_ptr,
                                         col_rows, row_ptr, row_cols, weight, times_covered,
                                         score, free_to_open, is_open, uncovered, uncovered_at,
                                         n_uncovered)  # fmt: skip
        r = uncovered[np.random.randint(n_uncovered)]  # noqa: NPY002 - as above
        j = -1
        for q in range(row_ptr[r], row_ptr[r + 1]):
            c = row_cols[q]
            if not free_to_open[c]:
                continue
            if j < 0 or score[c] > score[j] or (score[c] == score[j] and stamp[c] < stamp[j]):
                j = c
        if j < 0:  # every coverer of r was just closed: take its best one anyway
            for q in range(row_ptr[r], row_ptr[r + 1]):
                c = row_cols[q]
                if j < 0 or score[c] > score[j]:
                    j = c
        n_uncovered = _move(j, True, col_ptr, col_rows, row_ptr, row_cols, weight,
                            times_covered, score, free_to_open, is_open, uncovered,
                            uncovered_at, n_uncovered)  # fmt: skip
        open_list[n_open] = j
        open_at[j] = n_open
        n_open += 1
        last_opened = j
        stamp[j] = step
        for p in range(n_uncovered):
            r = uncovered[p]
            weight[r] += 1
            for q in range(row_ptr[r], row_ptr[r + 1]):
                score[row_cols[q]] += 1
    if n_uncovered == 0 and n_open < best_size:
        best[:] = is_open
    return best


def weighted_cover_search(
    cover: sp.csr_matrix,
    start: list[int] | NDArray[np.int64],
    steps: int = DEFAULT_STEPS,
    runs: int = DEFAULT_RUNS,
    seed: int = 0,
    deadline: float | None = None,
) -> CoverSearch:
    """The smallest cover of every sensor (column of ``cover``, sites x sensors) that
    ``runs`` RWLS runs of ``steps`` steps find; each run starts from the best cover so
    far with its own seed (``seed``, ``seed + 1``, ...). ``start`` must be a cover. A run
    is not begun after ``deadline`` (``time.perf_counter()`` seconds), nor when the last
    run's time would take it past ``deadline`` (a run of fixed steps cannot stop early)."""
    began = time.perf_counter()
    by_site = sp.csr_matrix(cover, dtype=np.int8)
    by_site.sort_indices()
    by_sensor = by_site.T.tocsr()
    by_sensor.sort_indices()
    if np.any(np.diff(by_sensor.indptr) == 0):
        raise ValueError("some sensor is covered by no candidate site")
    best = np.unique(np.asarray(start, dtype=np.int64))
    if np.any(np.asarray(by_site[best].sum(axis=0)).ravel() == 0):
        raise ValueError("the start does not cover every sensor")
    col_ptr, col_rows = (a.astype(np.int64) for a in (by_site.indptr, by_site.indices))
    row_ptr, row_cols = (a.astype(np.int64) for a in (by_sensor.indptr, by_sensor.indices))
    done = 0
    stopped = False
    last_s = 0.0  # the last run's time: a run cannot stop halfway, so none that cannot end
    for run in range(runs):
        if deadline is not None and time.perf_counter() + last_s >= deadline:
            stopped = True
            break
        run_began = time.perf_counter()
        chosen = _rwls(col_ptr, col_rows, row_ptr, row_cols, best, steps, seed + run)
        last_s = time.perf_counter() - run_began
        found = np.flatnonzero(chosen).astype(np.int64)
        done += 1
        if len(found) < len(best):
            best = found
    return CoverSearch(best, done * steps, done, time.perf_counter() - began, stopped)


def warm_up() -> None:
    """Compile (or load from numba's cache) the search on a two-sensor cover, so that the
    first call of a run does not spend its time limit compiling."""
    tiny = sp.csr_matrix(np.array([[1, 0], [0, 1], [1, 1]], dtype=np.int8))
    weighted_cover_search(tiny, [0, 1], steps=5, runs=1)


__all__ = ["CoverSearch", "warm_up", "weighted_cover_search"]
