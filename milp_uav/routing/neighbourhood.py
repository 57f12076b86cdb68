"""A better start for a wide set-partitioning level: the routes near each route, re-solved.

On wide coupled models (200 CHs from four docks: about 97,000 routes) HiGHS spends the
cost level's time limit at its root from the start it was given, and that start's value
also decides how many routes the elimination by reduced cost removes
(:func:`~milp_uav.routing.set_partitioning.solve_with_column_elimination`). So, before
the whole model, each route of the start in turn frees itself and the start's routes
nearest it (least travel time between their customers), and the level's model is solved
over the routes that visit only the freed customers, every other route of the start
fixed at 1 [MD.lns]. The small model keeps every row of the whole one, so whatever it
finds is a feasible point of the whole model: the start only gets better and no bound
depends on it. A window that improves the start puts its routes back in the queue.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.models.p4_set_partitioning import n_cover_rows
from milp_uav.solve import CompiledModel, SolverOptions, solve_compiled

# The start's routes freed with each seed route, and each window's time limit.
WINDOW_ROUTES = 8
WINDOW_SECONDS = 5.0


@dataclass(frozen=True)
class Nearness:
    """Where a set-partitioning model's customers are: ``node_of_row[i]`` is the node of
    cover row i, ``travel_time`` the travel times between nodes."""

    node_of_row: NDArray[np.intp]
    travel_time: NDArray[np.float64]

    @classmethod
    def of(cls, compiled: CompiledModel, travel_time: NDArray[np.float64]) -> Nearness:
        """From the model's ``cover[j]`` rows (:func:`~milp_uav.models.p4_set_partitioning.
        sp_matrices` names them by node)."""
        names = compiled.rows[: n_cover_rows(compiled)]
        nodes = [int(str(name)[len("cover[") : -1]) for name in names]
        return cls(np.array(nodes, dtype=np.intp), np.asarray(travel_time, dtype=float))


@dataclass(frozen=True)
class WindowSearch:
    """What :func:`improve_start` did: the start's and the result's values, windows
    solved and improving, seconds."""

    start: float
    value: float
    windows: int
    improved: int
    seconds: float

    def record(self) -> dict[str, Any]:
        return {
            "start": self.start,
            "value": self.value,
            "windows": self.windows,
            "improved": self.improved,
            "seconds": round(self.seconds, 3),
        }


def improve_start(
    compiled: CompiledModel,
    start: NDArray[np.float64],
    options: SolverOptions,
    nearness: Nearness,
    seconds: float,
    *,
    window_routes: int = WINDOW_ROUTES,
    max_windows: int | None = None,
) -> tuple[NDArray[np.float64], WindowSearch]:
    """``start`` (a feasible 0/1 point of the minimisation ``compiled``) improved window by
    window (module docstring) within ``seconds`` and at most ``max_windows`` windows."""
    if compiled.maximise or not compiled.is_feasible_point(start):
        raise ValueError("improve_start: needs a feasible point of a minimisation")
    began = time.perf_counter()
    x = np.round(start).astype(float)
    first = value = float(compiled.cost @ x)
    n_cover = n_cover_rows(compiled)
    cover = compiled.matrix[:n_cover, :].tocsc()
    cover.data = np.ones_like(cover.data)  # which customers a route visits, not how often
    sizes = np.diff(cover.indptr)
    queue = [int(k) for k in np.flatnonzero(x > 0.5)]
    tried: set[frozenset[int]] = set()
    windows = improved = 0
    limit = math.inf if max_windows is None else max_windows
    while queue and windows < limit:
        left = seconds - (time.perf_counter() - began)
        if left < 0.1:
            break
        seed = queue.pop(0)
        if x[seed] < 0.5:
            continue
        chosen = np.flatnonzero(x > 0.5)
        window = _nearest(cover, chosen, seed, nearness, window_routes)
        key = frozenset(int(k) for k in window)
        if key in tried:
            continue
        tried.add(key)
        freed = np.zeros(n_cover)
        freed[np.concatenate([_rows(cover, k) for k in window])] = 1.0
        inside = (cover.T @ freed == sizes) & (sizes > 0)
        fixed = np.setdiff1d(chosen, window)
        keep = np.union1d(np.flatnonzero(inside), fixed)
        lower = compiled.col_lower[keep].copy()
        lower[np.isin(keep, fixed)] = 1.0
        sub = replace(compiled.subset(keep), col_lower=lower)
        _, values = solve_compiled(
            sub,
            replace(options, time_limit_s=min(WINDOW_SECONDS, left), log=False),
            warm_start=(np.arange(len(keep), dtype=np.int32), x[keep]),
            method="highs-window",
        )
        windows += 1
        if values is None:  # no plan within the window's limit: the start stays
            continue
        trial = np.zeros_like(x)
        trial[keep] = np.round(values)
        trial_value = float(compiled.cost @ trial)
        if trial_value < value - 1e-9 * max(1.0, abs(value)) and compiled.is_feasible_point(trial):
            x, value = trial, trial_value
            improved += 1
            tried.clear()
            queue = [int(k) for k in np.flatnonzero(x > 0.5) if k not in queue] + queue
    return x, WindowSearch(first, value, windows, improved, time.perf_counter() - began)


def _rows(cover: Any, k: int) -> NDArray[np.intp]:
    return np.asarray(cover.indices[cover.indptr[k] : cover.indptr[k + 1]], dtype=np.intp)


def _nearest(
    cover: Any, chosen: NDArray[np.intp], seed: int, nearness: Nearness, count: int
) -> NDArray[np.intp]:
    """``seed`` and the chosen routes nearest it (least travel time between customers)."""
    seed_nodes = nearness.node_of_row[_rows(cover, seed)]
    gaps = np.array(
        [
            nearness.travel_time[np.ix_(seed_nodes, nearness.node_of_row[_rows(cover, k)])].min()
            for k in chosen
        ]
    )
    gaps[chosen == seed] = -1.0
    return chosen[np.argsort(gaps, kind="stable")[:count]]
