"""Subset-row cuts over a set-partitioning level whose routes are all listed [BPC.src].

The LP of a set-partitioning level is weak where routes hold many CHs: on 200 CHs from
four docks (about 97,000 routes) the energy level's LP stands 3.0 % below the best plan
known, and HiGHS's own root cuts close about a third of that. The subset-row cuts of
Jepsen et al. (2008) over triples S of customers, sum_r floor(|r ∩ S| / 2) x_r <= 1,
hold for every integer point: the routes flown are disjoint, so at most one of them can
visit two of the three. With every route listed there is no pricing to keep, so each
cut is counted over the whole route (no limited memory, the strongest form).

:func:`tighten_with_subset_rows` solves the level's LP, adds the most violated cuts as
rows, solves again from the last basis, and stops when no cut is violated, when a round
closes too little of what separates the LP from the best known value, or when its
rounds or time are spent. It returns the model with the cut rows: its LP bound and
reduced costs (for the elimination of routes) and its integer points are the level's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from milp_uav.models.p4_set_partitioning import n_cover_rows
from milp_uav.routing.cuts import VIOLATION_TOL, spread_triples, violated_triples
from milp_uav.solve import CompiledModel, LpMaster, SolverOptions
from milp_uav.work import active_work

# Cuts added per round, and rounds at most (on the four-dock field above, 12 rounds
# raised the energy LP from 2,802.8 to 2,847.5 kJ, and the fleet LP from 38.66 to 39.30).
CUTS_PER_ROUND = 60
MAX_ROUNDS = 30
# A round that closes less than this share of the gap left between the LP and the best
# known value ends the loop (the last rounds of that run closed 0.03 % each).
TAIL_OFF = 0.01


@dataclass
class TightenedLp:
    """The level's model with its cut rows, and the last optimal LP over it.

    ``objective`` and ``column_duals`` are None when no LP was solved to optimality (no
    bound, nothing to eliminate); ``triples`` are the cuts' cover rows, in the order of
    their rows; ``record`` is what the loop did, for the details."""

    compiled: CompiledModel
    objective: float | None
    column_duals: NDArray[np.float64] | None
    triples: list[tuple[int, int, int]] = field(default_factory=list)
    record: dict[str, Any] = field(default_factory=dict)


def subset_row_block(visits: sparse.csc_array, triples: list[tuple[int, int, int]]) -> Any:
    """The rows floor(|r ∩ S| / 2) of the triples S, over every column of ``visits``
    (cover rows x columns, the visit counts)."""
    members = np.array(triples, dtype=np.intp)
    pick = sparse.csr_array(
        (np.ones(members.size), (np.repeat(np.arange(len(triples)), 3), members.ravel())),
        shape=(len(triples), visits.shape[0]),
    )
    block = sparse.csr_array(pick @ visits)
    block.data = np.floor(block.data / 2.0)
    block.eliminate_zeros()
    return block


def tighten_with_subset_rows(
    compiled: CompiledModel,
    options: SolverOptions,
    *,
    upper: float | None,
    seconds: float,
    enough: float | None = None,
    max_rounds: int = MAX_ROUNDS,
) -> TightenedLp:
    """The level's LP with the violated subset-row cuts added round by round, from the
    level's model (a minimisation whose first rows are its cover rows, at most 1 each).

    ``upper`` is the best known value (for the tail-off rule), ``enough`` an LP bound
    that already proves it (no cut is needed beyond), ``seconds`` the loop's time. Under
    a work limit the loop counts rounds only, so its result does not depend on the
    machine's speed."""
    start = time.perf_counter()
    counted = active_work() is not None
    n_cover = n_cover_rows(compiled)
    visits = sparse.csc_array(compiled.matrix[:n_cover, :])
    lp = LpMaster.of_model(compiled, options)
    record: dict[str, Any] = {"rounds": 0, "cuts": 0}

    def solve() -> tuple[float | None, NDArray[np.float64]]:
        left = seconds - (time.perf_counter() - start)
        status, value, x, _ = lp.solve(lp.run_time_s + max(left, 0.1))
        return (value if status == "kOptimal" else None), x

    objective, x = solve()
    best = (objective, lp.column_duals() if objective is not None else None)
    record["lp_bound_before"] = objective
    known: set[tuple[int, int, int]] = set()
    added: list[tuple[int, int, int]] = []
    blocks: list[Any] = []
    while objective is not None and record["rounds"] < max_rounds:
        if not counted and time.perf_counter() - start >= seconds:
            record["stopped_by"] = "time"
            break
        if enough is not None and objective >= enough:
            record["stopped_by"] = "bound proves the best known value"
            break
        # a column at 1 shares a CH with every other column visiting two of the triple
        frac = np.flatnonzero((x > VIOLATION_TOL) & (x < 1.0 - VIOLATION_TOL))
        found = violated_triples(visits[:, frac].T.toarray(), x[frac], known)
        triples = [t for _, t in spread_triples(found, CUTS_PER_ROUND)]
        if not triples:
            record["stopped_by"] = "no violated cut"
            break
        known.update(triples)
        added += triples
        block = subset_row_block(visits, triples)
        blocks.append(block)
        for i in range(block.shape[0]):
            row = block[[i], :]
            lp.add_row(-math.inf, 1.0, row.indices.tolist(), row.data.tolist())
        record["rounds"] += 1
        record["cuts"] += len(triples)
        before = objective
        objective, x = solve()
        if objective is None:
            record["stopped_by"] = "LP not solved"
            break
        best = (objective, lp.column_duals())
        if upper is not None and objective - before < TAIL_OFF * max(upper - before, 0.0):
            record["stopped_by"] = "tail-off"
            break
    record["lp_bound"] = best[0]
    record["seconds"] = round(time.perf_counter() - start, 3)
    return TightenedLp(_with_rows(compiled, blocks), best[0], best[1], added, record)


def _with_rows(compiled: CompiledModel, blocks: list[Any]) -> CompiledModel:
    """The model with the cut rows below its own (each at most 1)."""
    if not blocks:
        return compiled
    cuts = sparse.vstack(blocks, format="csc")
    n = cuts.shape[0]
    matrix = sparse.csc_array(sparse.vstack([compiled.matrix, cuts], format="csc"))
    matrix.sort_indices()
    return replace(
        compiled,
        rows=[*compiled.rows, *(["subset_row"] * n)],
        row_lower=np.concatenate([compiled.row_lower, np.full(n, -math.inf)]),
        row_upper=np.concatenate([compiled.row_upper, np.ones(n)]),
        matrix=matrix,
    )
