"""Deterministic work limits: the same scenario, seed and work limit give the same plan.

A wall-time limit stops a solver wherever it happens to be when the clock runs out, so
on a loaded machine the same command can end at another incumbent. A work limit counts
work instead of seconds: :class:`WorkLimit` (``units = N``) converts N into limits that
read no clock, one per kind of work (:data:`WORK_PER_UNIT`):

=====================================  =============================================
work                                   limit for N units
=====================================  =============================================
each HiGHS MILP solve                  N branch-and-bound nodes (``mip_max_nodes``)
                                       and 2 N of HiGHS's limit checks (root too)
each HiGHS LP solve                    1000 N simplex iterations
each route enumeration                 1000 N labels (beyond: branch-price-and-cut)
branch-price-and-cut, each level       N nodes (its ``node_limit``)
P2's continuous LP bound (cover)       floor(N / 20) column-generation iterations
each OR-Tools warm start               N solutions (``solution_limit``)
=====================================  =============================================

Every HiGHS run in the scope of :func:`limited_work` uses one thread. The other loops of
the best plan already stop on counts (the route-aware loop's rounds, level 2's
alternations, BPC's labels per pricing) or at their natural end (LPs, cone programs,
Hall cuts). Seconds remain a safety cap only; whatever the cap stops is recorded in the
scope's :class:`WorkLog`, and a plan that met the cap is not reproducible (it says so).

The limits reach the solvers through a context variable rather than through every
signature in between: :mod:`milp_uav.solve` is the one place that names HiGHS and
applies them to each of its runs, so no solve deep inside a method escapes them.
Processes started by the run (several docks with ``workers > 1``) do not inherit it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

from milp_uav.errors import InputError

# Above this, HiGHS's 32-bit iteration counters (1000 N) would overflow.
MAX_WORK_UNITS = 1_000_000
# What one unit of work allows of each kind (see the module docstring's table).
WORK_PER_UNIT = {
    "mip_nodes": 1,
    # HiGHS checks its limits at each node and between the root's rounds of cuts and
    # heuristics: the one count that also bounds a long root node
    "mip_checks": 2,
    "lp_iterations": 1000,
    "enumeration_labels": 1000,
    "bpc_nodes": 1,
    "ortools_solutions": 1,
}
# Units per column-generation iteration of P2's continuous LP bound: one iteration (an LP
# over the candidate discs, then pricing over every pair circle) takes about 2 s on the
# default field, as long as a few MILP nodes there; 10 units run three.
UNITS_PER_BOUND_ITERATION = 3
# The safety cap of a run with a work limit and no wall budget given: one hour.
DEFAULT_WORK_CAP_S = 3600.0


@dataclass(frozen=True)
class WorkLimit:
    """``units``: a whole number >= 1 of work units, converted per kind of work."""

    units: int

    def __post_init__(self) -> None:
        check_work_units(self.units)

    def of(self, kind: str) -> int:
        """The limit of one kind of work (a key of :data:`WORK_PER_UNIT`)."""
        return self.units * WORK_PER_UNIT[kind]

    @property
    def bound_iterations(self) -> int:
        """Column-generation iterations of P2's continuous LP bound."""
        return self.units // UNITS_PER_BOUND_ITERATION

    def describe(self) -> str:
        """The limits in one line, for the run's record."""
        return (
            f"work limit {self.units:,} units: {self.of('mip_nodes'):,} nodes per MILP, "
            f"{self.of('lp_iterations'):,} simplex iterations per LP, "
            f"{self.of('enumeration_labels'):,} enumeration labels, "
            f"{self.of('bpc_nodes'):,} BPC nodes per level, "
            f"{self.bound_iterations:,} P2 bound iterations, "
            f"{self.of('ortools_solutions'):,} OR-Tools solutions per start; one thread"
        )


def check_work_units(units: Any) -> int:
    """``units`` if it is a whole number in [1, MAX_WORK_UNITS], else a one-line error."""
    if isinstance(units, bool) or not isinstance(units, int) or not 1 <= units <= MAX_WORK_UNITS:
        raise InputError(
            f"work_limit: expected a whole number of work units between 1 and "
            f"{MAX_WORK_UNITS:,}, got {units!r}"
        )
    return units


@dataclass
class WorkLog:
    """What the wall-time safety cap stopped within a work-limited scope."""

    limit: WorkLimit
    cap_hits: list[str] = field(default_factory=list)

    def mark(self) -> int:
        """A position in the log, to tell what a stage added (:meth:`since`)."""
        return len(self.cap_hits)

    def since(self, mark: int) -> list[str]:
        return self.cap_hits[mark:]


_ACTIVE: ContextVar[WorkLog | None] = ContextVar("milp_uav_work_limit", default=None)


@contextmanager
def limited_work(limit: WorkLimit) -> Iterator[WorkLog]:
    """Run the block under ``limit``: every solve in it takes its deterministic limits."""
    log = WorkLog(limit)
    token = _ACTIVE.set(log)
    try:
        yield log
    finally:
        _ACTIVE.reset(token)


def active_work() -> WorkLimit | None:
    """The work limit in force here, or None (the solvers' own limits apply)."""
    log = _ACTIVE.get()
    return None if log is None else log.limit


def note_cap_hit(what: str) -> None:
    """Record that the wall-time cap stopped ``what`` (nothing outside a work limit)."""
    log = _ACTIVE.get()
    if log is not None:
        log.cap_hits.append(what)
