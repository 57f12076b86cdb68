"""The one lexicographic driver of the exact routers: P4's levels in turn, one record at the end.

P4 is read lexicographically (:mod:`milp_uav.objective`): level 1 serves the most
customers, level 2 uses the fewest vehicles among those, level 3 spends the least cost
with that fleet; a 'cost' instance has the cost level alone. An exact router supplies
only a :class:`LevelSolve`, which solves one level given the values the earlier levels
fixed (:class:`LevelTargets`), by a deadline, from an incumbent; :func:`solve_levels`
runs the levels, and :func:`finish_levels` turns them into one
:class:`~milp_uav.result.SolveInfo` by the same rules for every router:

- a level is *proven* when its own solve proves its value and every earlier level is
  proven; the result is optimal only when every level the objective needs is proven;
- otherwise the first level that is not proven is the *open* one: the gap is that
  level's, ``best_bound`` (in the cost's units) is given only when the open level is the
  cost level, and the termination is the worst of the levels' (an interrupt, then a
  time limit or the deadline passed, else ``completed``: a budget that proved nothing).

The levels are stored in ``details`` in this JSON form (the keys are kept from the
first documents, so those stay readable)::

    "levels": {"served": {"value": 3.0, "bound": 3.0, "proven": true,
                          "termination": "optimal", "runtime_s": 0.01}, ...},
    "gap_level": "vehicles",      # the open level, null when every level is proven
    "served": 3, "vehicles": 2    # of the routes returned

``termination`` is "trivial" for a level settled without a solve. Read them back with
:func:`levels_of` and :func:`open_level_of`, never by key.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

from milp_uav.errors import DocumentError
from milp_uav.objective import relative_gap
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution

Routes = list[tuple[int, ...]]

# A level that would get less than this is not started: its result could not count.
MIN_LEVEL_S = 0.05
# A level is proven when its value is within this relative gap of its bound (HiGHS's
# own default optimality gap for the MILPs).
PROOF_REL_GAP = 1e-6


class LevelKind(StrEnum):
    """One level of P4's lexicographic objective."""

    SERVED = "served"  # customers served: maximised
    VEHICLES = "vehicles"  # vehicles flown: minimised
    COST = "cost"  # total cost (energy): minimised

    @property
    def maximise(self) -> bool:
        return self is LevelKind.SERVED

    def integral_bound(self, bound: float | None) -> float | None:
        """The bound rounded towards the value where the level counts whole things."""
        if bound is None:
            return None
        if self is LevelKind.COST:
            return float(bound)
        if self is LevelKind.SERVED:
            return float(math.floor(bound + 1e-6))
        return float(math.ceil(bound - 1e-6))

    def gap(self, value: float | None, bound: float | None) -> float | None:
        """The relative gap between a value of this level and a bound (None if either is)."""
        return relative_gap(value, bound, maximise=self.maximise)

    def meets(self, value: float | None, bound: float | None) -> bool:
        """Whether the bound proves the value (within :data:`PROOF_REL_GAP`)."""
        gap = self.gap(value, bound)
        return gap is not None and bool(gap <= PROOF_REL_GAP)


LEXICOGRAPHIC_LEVELS = (LevelKind.SERVED, LevelKind.VEHICLES, LevelKind.COST)


def required_levels(instance: RoutingInstance) -> tuple[LevelKind, ...]:
    """The levels whose proof makes a result optimal: all three, or the cost alone."""
    return LEXICOGRAPHIC_LEVELS if instance.objective == "lexicographic" else (LevelKind.COST,)


@dataclass(frozen=True)
class LevelRecord:
    """One lexicographic level: its value, a valid bound, how its solve ended, and the proof.

    ``proven``: the value is proven to be the lexicographic optimum's value at this level
    (every earlier level proven too, and this level's bound meets its value). ``bound`` is
    valid for the instance given the earlier levels' values (None when there is none).
    ``termination`` is None when the level was settled without a solve.
    """

    kind: LevelKind
    value: float | None
    bound: float | None
    termination: Termination | None
    runtime_s: float = 0.0
    proven: bool = False

    @property
    def name(self) -> str:
        return self.kind.value

    @property
    def gap(self) -> float | None:
        return self.kind.gap(self.value, self.bound)

    def to_dict(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "bound": self.bound,
            "proven": self.proven,
            "termination": self.termination.value if self.termination else "trivial",
            "runtime_s": self.runtime_s,
        }

    @classmethod
    def from_dict(cls, kind: LevelKind, data: Any, where: str = "levels") -> LevelRecord:
        if not isinstance(data, dict):
            raise DocumentError(f"{where}.{kind}: expected an object, got {type(data).__name__}")
        stop = data.get("termination", "trivial")
        try:
            termination = None if stop == "trivial" else Termination(stop)
        except ValueError as err:
            raise DocumentError(f"{where}.{kind}.termination: {err}") from None
        return cls(
            kind,
            _number(data.get("value"), f"{where}.{kind}.value"),
            _number(data.get("bound"), f"{where}.{kind}.bound"),
            termination,
            _number(data.get("runtime_s"), f"{where}.{kind}.runtime_s") or 0.0,
            bool(data.get("proven", False)),
        )


def _number(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DocumentError(f"{where}: expected a number or null, got {value!r:.60}")
    return float(value)


def levels_of(info: SolveInfo) -> list[LevelRecord]:
    """The levels an exact router recorded in ``info.details``, in P4's order ([] if none)."""
    levels = info.details.get("levels", {})
    if not isinstance(levels, dict):
        raise DocumentError("details.levels: expected an object")
    unknown = sorted(set(levels) - set(LevelKind))
    if unknown:
        raise DocumentError(f"details.levels: level {unknown[0]!r} not understood")
    return [LevelRecord.from_dict(k, levels[k]) for k in LevelKind if k in levels]


def open_level_of(info: SolveInfo) -> LevelKind | None:
    """The level at which an exact router's gap is open (None: every level proven, or none)."""
    name = info.details.get("gap_level")
    if name is None:
        return None
    try:
        return LevelKind(name)
    except ValueError:
        raise DocumentError(f"details.gap_level: level {name!r} not understood") from None


@dataclass(frozen=True)
class LevelTargets:
    """What the earlier levels fixed: at least ``served`` customers, at most ``vehicles``."""

    served: int | None = None
    vehicles: int | None = None

    def after(self, kind: LevelKind, value: float) -> LevelTargets:
        """The targets of the next level once ``kind`` has the (integral) value."""
        if kind is LevelKind.SERVED:
            return LevelTargets(round(value), self.vehicles)
        if kind is LevelKind.VEHICLES:
            return LevelTargets(self.served, round(value))
        return self


@dataclass(frozen=True)
class LevelOutcome:
    """What one level's solve found.

    ``value``: the level's value of the best solution found (None: none found, the later
    levels cannot run). ``bound``: a valid bound given the targets (rounded by the driver
    on the integral levels). ``routes``: the incumbent to carry on (the one given when
    nothing better was found). ``info``: the solve's record, None when the level was
    settled without one. ``proven``: this level's bound proves its value (the earlier
    levels aside). ``infeasible``: proven that the instance has no solution at all;
    ``message`` then says why.
    """

    value: float | None
    bound: float | None
    routes: Routes | None
    info: SolveInfo | None
    proven: bool = False
    infeasible: bool = False
    message: str = ""


class LevelSolve(Protocol):
    """One exact method's solve of one level; the driver runs the levels (:func:`solve_levels`)."""

    def settled(
        self, kind: LevelKind, targets: LevelTargets, incumbent: Routes | None
    ) -> LevelOutcome | None:
        """The level's outcome when it is known without a solve (None: it needs one)."""
        ...

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        """Solve the level given the earlier levels' targets, by ``deadline`` (perf_counter)."""
        ...


@dataclass(frozen=True)
class RunClock:
    """When an exact run started, its deadline and its time limit (perf_counter seconds)."""

    started: float
    time_limit_s: float

    @property
    def deadline(self) -> float:
        return self.started + self.time_limit_s

    @classmethod
    def start(cls, time_limit_s: float, started: float | None = None) -> RunClock:
        return cls(time.perf_counter() if started is None else started, time_limit_s)


def time_left(deadline: float) -> float:
    """Seconds to the deadline (negative once it has passed)."""
    return deadline - time.perf_counter()


def solve_levels(
    instance: RoutingInstance,
    level_solve: LevelSolve,
    incumbent: Routes | None,
    *,
    method: str,
    clock: RunClock,
    details: dict[str, Any],
    levels_deadline: float | None = None,
    min_level_s: float | None = MIN_LEVEL_S,
    share_time: bool = False,
    revise: Callable[[list[LevelRecord], Routes | None], list[LevelRecord]] | None = None,
    message: str = "",
) -> RoutingSolution:
    """Run the levels the objective needs in turn, then :func:`finish_levels`.

    Each level is first offered to ``level_solve.settled``; one that needs a solve is not
    started with less than ``min_level_s`` to ``levels_deadline`` (default: the run's
    deadline; None: always started), and gets the time to it, or with ``share_time`` an
    equal share of it with the levels after. The loop stops at a level with no value or
    a proof of infeasibility. ``revise`` may then improve the levels' bounds (in the time
    the run has after ``levels_deadline``).
    """
    deadline = clock.deadline if levels_deadline is None else levels_deadline
    kinds = required_levels(instance)
    targets = LevelTargets()
    levels: list[LevelRecord] = []
    for index, kind in enumerate(kinds):
        outcome = level_solve.settled(kind, targets, incumbent)
        if outcome is None:
            if min_level_s is not None and time_left(deadline) < min_level_s:
                break
            until = deadline
            if share_time:
                until = time.perf_counter() + max(time_left(deadline), 0.0) / (len(kinds) - index)
            outcome = level_solve.solve(kind, targets, until, incumbent)
        levels.append(_record(kind, outcome, all(lv.proven for lv in levels)))
        if outcome.infeasible:
            return finish_levels(
                instance,
                [],
                levels,
                method=method,
                clock=clock,
                details=details,
                infeasible=True,
                message=outcome.message or message,
            )
        incumbent = outcome.routes
        if outcome.value is None:
            break
        targets = targets.after(kind, outcome.value)
    if revise is not None:
        levels = revise(levels, incumbent)
    return finish_levels(
        instance,
        incumbent or [],
        levels,
        method=method,
        clock=clock,
        details=details,
        message=message,
    )


def _record(kind: LevelKind, outcome: LevelOutcome, earlier_proven: bool) -> LevelRecord:
    info = outcome.info
    bound = kind.integral_bound(outcome.bound)
    return LevelRecord(
        kind,
        float(outcome.value) if outcome.value is not None else None,
        float(bound) if bound is not None else None,
        info.termination if info is not None else None,
        info.runtime_s if info is not None else 0.0,
        bool(earlier_proven and outcome.proven),  # plain JSON types, never numpy's
    )


def finish_levels(
    instance: RoutingInstance,
    routes: Sequence[tuple[int, ...]],
    levels: list[LevelRecord],
    *,
    method: str,
    clock: RunClock,
    details: dict[str, Any],
    infeasible: bool = False,
    message: str = "",
) -> RoutingSolution:
    """One record for the levels of an exact run (the rules of the module docstring).

    ``infeasible``: the run proved that the instance has no solution.
    """
    solution = RoutingSolution.of(
        instance, list(routes), SolveInfo(method, Termination.COMPLETED, SolutionStatus.NONE)
    )
    by_kind = {lv.kind: lv for lv in levels}
    open_kind = next(
        (k for k in required_levels(instance) if k not in by_kind or not by_kind[k].proven), None
    )
    has = solution.value.feasible and not infeasible and (bool(solution.routes) or bool(levels))
    objective = float(solution.value.cost) if has else None
    termination = _termination(levels, open_kind, infeasible, clock.deadline)
    cost_level = by_kind.get(LevelKind.COST)
    bound = None
    if cost_level is not None and open_kind in (None, LevelKind.COST):
        bound = cost_level.bound
    if open_kind is None:
        gap: float | None = relative_gap(objective, bound)
    else:
        gap = by_kind[open_kind].gap if open_kind in by_kind else None
    status = (
        SolutionStatus.OPTIMAL
        if termination is Termination.OPTIMAL
        else (SolutionStatus.FEASIBLE if has else SolutionStatus.NONE)
    )
    notes = [message] if message else []
    if open_kind is not None and not infeasible:
        notes.append(f"not proven: the '{open_kind}' level is open")
    info = SolveInfo(
        method=method,
        termination=termination,
        status=status,
        objective=objective,
        best_bound=bound,
        gap=gap,
        runtime_s=time.perf_counter() - clock.started,
        time_limit_s=clock.time_limit_s,
        message="; ".join(notes),
        details={
            **details,
            "levels": {lv.name: lv.to_dict() for lv in levels},
            "gap_level": open_kind.value if open_kind else None,
            "served": solution.value.served,
            "vehicles": solution.value.vehicles,
        },
    )
    return RoutingSolution(solution.routes, solution.value, info)


def finish_unservable(
    instance: RoutingInstance,
    missing: Sequence[int],
    *,
    method: str,
    clock: RunClock,
    details: dict[str, Any],
    reason: str = "cannot be served by any vehicle",
    proven: bool = True,
) -> RoutingSolution:
    """The record of a 'cost' instance (every customer served) with customers no route serves.

    ``proven``: the customers are known to be unservable, so the instance is infeasible;
    otherwise nothing is claimed.
    """
    return finish_levels(
        instance,
        [],
        [],
        method=method,
        clock=clock,
        details=details,
        infeasible=proven,
        message=f"infeasible because customers {sorted(missing)[:10]} {reason}",
    )


def _termination(
    levels: list[LevelRecord], open_kind: LevelKind | None, infeasible: bool, deadline: float
) -> Termination:
    """The run's termination: the proof if there is one, else the worst of the levels'."""
    if infeasible:
        return Termination.INFEASIBLE
    if open_kind is None:
        return Termination.OPTIMAL
    stops = [lv.termination for lv in levels if lv.termination is not None]
    if Termination.INTERRUPTED in stops:
        return Termination.INTERRUPTED
    if Termination.TIME_LIMIT in stops or time.perf_counter() >= deadline:
        return Termination.TIME_LIMIT
    return Termination.COMPLETED  # stopped by a budget: nothing more proven
