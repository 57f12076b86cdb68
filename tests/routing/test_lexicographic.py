"""The lexicographic driver on a scripted level solve: which levels run, with which targets
and time, and how the proof, the open level, the gap, the bound and the termination of the
run follow from the levels."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

from milp_uav.errors import DocumentError
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.lexicographic import (
    LevelKind,
    LevelOutcome,
    LevelRecord,
    LevelTargets,
    Routes,
    RunClock,
    finish_unservable,
    levels_of,
    open_level_of,
    solve_levels,
)

SERVED, VEHICLES, COST = LevelKind.SERVED, LevelKind.VEHICLES, LevelKind.COST
BOTH: Routes = [(1, 2)]  # one vehicle: depot -> 10 -> 20 -> depot, cost 10 + 10 + 20 = 40
FIRST: Routes = [(1,)]  # the customer at 10 alone


def line_instance(objective: str = "lexicographic") -> RoutingInstance:
    """Depot at 0, customers at 10 and 20 on a line; cost = travel time = distance, a wide
    horizon, a demand of 1 each, capacity 2: one vehicle serves both for a cost of 40."""
    x = np.array([0.0, 10.0, 20.0])
    d = np.abs(x[:, None] - x[None, :])
    return RoutingInstance(
        name="line",
        travel_time=d,
        cost=d,
        resource=np.array([[0.0, 1.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),  # a demand of 1
        capacity=2.0,
        ready=np.zeros(3),
        due=np.full(3, 100.0),
        service=np.zeros(3),
        horizon=100.0,
        objective=objective,
    )


def solved(termination: Termination, seconds: float = 0.5) -> SolveInfo:
    status = {
        Termination.OPTIMAL: SolutionStatus.OPTIMAL,
        Termination.INFEASIBLE: SolutionStatus.NONE,
    }.get(termination, SolutionStatus.FEASIBLE)
    return SolveInfo("fake", termination, status, runtime_s=seconds)


def optimal(value: float, routes: Routes | None = None) -> LevelOutcome:
    return LevelOutcome(value, value, routes or BOTH, solved(Termination.OPTIMAL), proven=True)


@dataclass
class Scripted:
    """A level solve that returns the outcome written for each level and records its calls."""

    outcomes: dict[LevelKind, LevelOutcome]
    settle: dict[LevelKind, LevelOutcome] = field(default_factory=dict)
    calls: list[tuple[LevelKind, LevelTargets, float]] = field(default_factory=list)

    def settled(
        self, kind: LevelKind, targets: LevelTargets, incumbent: Routes | None
    ) -> LevelOutcome | None:
        return self.settle.get(kind)

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        self.calls.append((kind, targets, deadline))
        return self.outcomes[kind]


def run(
    script: Scripted,
    objective: str = "lexicographic",
    time_limit_s: float = 30.0,
    incumbent: Routes | None = None,
    **options: object,
) -> RoutingSolution:
    return solve_levels(
        line_instance(objective),
        script,
        incumbent,
        method="fake",
        clock=RunClock.start(time_limit_s),
        details={"mine": 1},
        **options,  # type: ignore[arg-type]
    )


def test_every_level_proven_is_optimal_with_the_targets_of_the_earlier_levels() -> None:
    """Three proven levels: optimal, the cost level's bound and a zero gap; each level is
    given the values of the levels before it."""
    script = Scripted({SERVED: optimal(2), VEHICLES: optimal(1), COST: optimal(40.0)})
    sol = run(script)
    assert [(kind, targets) for kind, targets, _ in script.calls] == [
        (SERVED, LevelTargets()),
        (VEHICLES, LevelTargets(served=2)),
        (COST, LevelTargets(served=2, vehicles=1)),
    ]
    info = sol.info
    assert (info.termination, info.status) == (Termination.OPTIMAL, SolutionStatus.OPTIMAL)
    assert (info.objective, info.best_bound, info.gap) == (40.0, 40.0, 0.0)
    assert sol.routes == ((1, 2),)
    assert open_level_of(info) is None
    assert [(lv.kind, lv.value, lv.proven) for lv in levels_of(info)] == [
        (SERVED, 2.0, True),
        (VEHICLES, 1.0, True),
        (COST, 40.0, True),
    ]
    assert info.details["mine"] == 1 and info.details["served"] == 2
    assert info.details["vehicles"] == 1


def test_a_level_that_times_out_makes_the_run_time_limited_and_feasible() -> None:
    """The vehicles level stops on its time limit at 2 vehicles with a bound of 1: the later
    cost level still runs but is not proven, the gap is the vehicles level's (2 - 1) / 2, and
    no cost bound is reported."""
    vehicles = LevelOutcome(2.0, 1.0, BOTH, solved(Termination.TIME_LIMIT))
    script = Scripted({SERVED: optimal(2), VEHICLES: vehicles, COST: optimal(40.0)})
    info = run(script).info
    assert [kind for kind, _, _ in script.calls] == [SERVED, VEHICLES, COST]
    assert script.calls[-1][1] == LevelTargets(served=2, vehicles=2)
    assert (info.termination, info.status) == (Termination.TIME_LIMIT, SolutionStatus.FEASIBLE)
    assert open_level_of(info) is VEHICLES
    assert info.gap == pytest.approx(0.5)
    assert info.best_bound is None
    assert info.objective == 40.0
    assert [lv.proven for lv in levels_of(info)] == [True, False, False]
    assert "'vehicles' level is open" in info.message


def test_the_gap_and_bound_are_the_last_levels_when_it_is_the_open_one() -> None:
    """Served and vehicles proven, the cost level stopped at 40 with a bound of 30: the gap is
    (40 - 30) / 40 and the bound is 30."""
    cost = LevelOutcome(40.0, 30.0, BOTH, solved(Termination.TIME_LIMIT))
    info = run(Scripted({SERVED: optimal(2), VEHICLES: optimal(1), COST: cost})).info
    assert (info.termination, info.status) == (Termination.TIME_LIMIT, SolutionStatus.FEASIBLE)
    assert open_level_of(info) is COST
    assert info.best_bound == 30.0
    assert info.gap == pytest.approx(0.25)


def test_a_level_proven_infeasible_ends_the_run_infeasible_with_its_message() -> None:
    """A 'cost' instance whose only level is proven infeasible: no routes, no objective,
    the level's message, and the level recorded with its termination."""
    no = LevelOutcome(None, None, [], solved(Termination.INFEASIBLE), infeasible=True, message="no")
    sol = run(Scripted({COST: no}), objective="cost", incumbent=BOTH, message="run note")
    info = sol.info
    assert (info.termination, info.status) == (Termination.INFEASIBLE, SolutionStatus.NONE)
    assert sol.routes == () and info.objective is None and info.best_bound is None
    assert info.message == "no"
    assert [(lv.kind, lv.termination) for lv in levels_of(info)] == [(COST, Termination.INFEASIBLE)]


def test_a_level_with_no_value_stops_the_run_and_keeps_the_incumbent() -> None:
    """The served level finds nothing better within its time: the later levels never run and
    the incumbent given at the start is the answer, feasible but not proven."""
    served = LevelOutcome(None, 2.0, FIRST, solved(Termination.TIME_LIMIT))
    script = Scripted({SERVED: served})
    sol = run(script, incumbent=BOTH)
    assert [kind for kind, _, _ in script.calls] == [SERVED]
    assert sol.routes == ((1,),)  # the routes the level handed back
    assert (sol.info.termination, sol.info.status) == (
        Termination.TIME_LIMIT,
        SolutionStatus.FEASIBLE,
    )
    assert open_level_of(sol.info) is SERVED
    assert sol.info.gap is None  # no value at the open level


def test_a_proof_after_an_open_level_does_not_count_and_interrupts_win() -> None:
    """The served level is interrupted, the vehicles level times out, the cost level is proven
    on its own: nothing is proven after the served level, and the run is 'interrupted'."""
    served = LevelOutcome(2.0, 2.5, BOTH, solved(Termination.INTERRUPTED))
    vehicles = LevelOutcome(1.0, 1.0, BOTH, solved(Termination.TIME_LIMIT), proven=True)
    info = run(Scripted({SERVED: served, VEHICLES: vehicles, COST: optimal(40.0)})).info
    assert info.termination is Termination.INTERRUPTED
    assert [lv.proven for lv in levels_of(info)] == [False, False, False]
    assert open_level_of(info) is SERVED
    assert levels_of(info)[0].bound == 2.0  # an upper bound on customers, rounded down


def test_a_proof_wins_over_the_time_limit_that_stopped_its_solve() -> None:
    """A served level stopped by its time limit but proven by its bound (a valid bound met)
    still counts: with the later levels proven, the run is optimal."""
    served = LevelOutcome(2.0, 2.0, BOTH, solved(Termination.TIME_LIMIT), proven=True)
    info = run(Scripted({SERVED: served, VEHICLES: optimal(1), COST: optimal(40.0)})).info
    assert (info.termination, info.status) == (Termination.OPTIMAL, SolutionStatus.OPTIMAL)
    assert levels_of(info)[0].termination is Termination.TIME_LIMIT


def test_unservable_customers_are_infeasible_only_when_proven() -> None:
    """A 'cost' instance with a customer no route serves: infeasible when that is proven,
    otherwise no claim (no routes, no levels), and the message names the customers."""
    common = {"method": "fake", "clock": RunClock.start(30.0), "details": {}}
    proven = finish_unservable(line_instance("cost"), [2], **common)  # type: ignore[arg-type]
    assert proven.info.termination is Termination.INFEASIBLE
    assert proven.info.message == "infeasible because customers [2] cannot be served by any vehicle"
    unproven = finish_unservable(
        line_instance("cost"),
        [2, 1],
        reason="are unlisted",
        proven=False,
        **common,  # type: ignore[arg-type]
    )
    assert unproven.info.termination is Termination.COMPLETED
    assert unproven.info.status is SolutionStatus.NONE and unproven.routes == ()
    assert unproven.info.message.startswith("infeasible because customers [1, 2] are unlisted")


def test_a_budget_that_proves_nothing_completes() -> None:
    """A cost level that converged with an integrality gap and no limit hit: 'completed'."""
    cost = LevelOutcome(40.0, 36.0, BOTH, solved(Termination.COMPLETED))
    info = run(Scripted({COST: cost}), objective="cost").info
    assert (info.termination, info.status) == (Termination.COMPLETED, SolutionStatus.FEASIBLE)
    assert info.gap == pytest.approx(0.1)


def test_a_settled_level_runs_no_solve_and_is_recorded_as_trivial() -> None:
    """A served level settled without a solve is recorded with no termination ('trivial' in
    the document) and its value becomes the next level's target."""
    script = Scripted(
        {VEHICLES: optimal(1), COST: optimal(40.0)},
        settle={SERVED: LevelOutcome(2.0, 2.0, None, None, proven=True)},
    )
    info = run(script).info
    assert [kind for kind, _, _ in script.calls] == [VEHICLES, COST]
    assert script.calls[0][1] == LevelTargets(served=2)
    assert info.details["levels"]["served"]["termination"] == "trivial"
    assert levels_of(info)[0] == LevelRecord(SERVED, 2.0, 2.0, None, 0.0, True)
    assert info.termination is Termination.OPTIMAL


def test_no_level_starts_without_time_unless_asked() -> None:
    """Past the deadline, a level that needs a solve is not started (the run is time-limited);
    with min_level_s=None every level runs all the same."""
    script = Scripted({SERVED: optimal(2), VEHICLES: optimal(1), COST: optimal(40.0)})
    clock = RunClock(time.perf_counter() - 2.0, 1.0)
    common = {"method": "fake", "clock": clock, "details": {}}
    sol = solve_levels(line_instance(), script, BOTH, **common)  # type: ignore[arg-type]
    assert script.calls == []
    assert sol.info.termination is Termination.TIME_LIMIT
    assert sol.info.status is SolutionStatus.FEASIBLE and sol.routes == ((1, 2),)
    sol = solve_levels(line_instance(), script, BOTH, min_level_s=None, **common)  # type: ignore[arg-type]
    assert [kind for kind, _, _ in script.calls] == [SERVED, VEHICLES, COST]
    assert sol.info.termination is Termination.OPTIMAL


def test_shared_time_gives_each_level_its_share_of_what_is_left() -> None:
    """With 30 s and three levels, the first level's deadline is about 10 s away; without
    sharing it is the run's deadline."""
    script = Scripted({SERVED: optimal(2), VEHICLES: optimal(1), COST: optimal(40.0)})
    before = time.perf_counter()
    run(script, share_time=True)
    assert script.calls[0][2] - before == pytest.approx(10.0, abs=0.5)
    script.calls.clear()
    before = time.perf_counter()
    run(script)
    assert script.calls[0][2] - before == pytest.approx(30.0, abs=0.5)


def test_revise_may_prove_the_levels_before_the_record_is_made() -> None:
    """A revision that proves the open cost level turns the run optimal."""
    cost = LevelOutcome(40.0, None, BOTH, solved(Termination.COMPLETED))
    script = Scripted({SERVED: optimal(2), VEHICLES: optimal(1), COST: cost})

    def prove(levels: list[LevelRecord], routes: Routes | None) -> list[LevelRecord]:
        assert routes == BOTH
        return [*levels[:-1], LevelRecord(COST, 40.0, 40.0, Termination.COMPLETED, 0.0, True)]

    info = run(script, revise=prove).info
    assert info.termination is Termination.OPTIMAL and info.best_bound == 40.0


def test_levels_read_back_from_a_document_are_the_same_records() -> None:
    """The levels survive the JSON round trip of the solve record, with their types."""
    vehicles = LevelOutcome(2.0, 1.0, BOTH, solved(Termination.TIME_LIMIT, 0.25))
    info = run(Scripted({SERVED: optimal(2), VEHICLES: vehicles, COST: optimal(40.0)})).info
    back = SolveInfo.from_dict(json.loads(json.dumps(info.to_dict())))
    assert levels_of(back) == levels_of(info)
    assert levels_of(back)[1] == LevelRecord(VEHICLES, 2.0, 1.0, Termination.TIME_LIMIT, 0.25)
    assert open_level_of(back) is VEHICLES


@pytest.mark.parametrize(
    "details",
    [
        {"levels": []},
        {"levels": {"speed": {}}},
        {"levels": {"cost": {"value": "a lot"}}},
        {"levels": {"cost": {"termination": "tired"}}},
        {"gap_level": "speed"},
    ],
)
def test_malformed_levels_are_one_line_document_errors(details: dict[str, object]) -> None:
    """A document whose levels are not understood raises a DocumentError naming the key."""
    info = SolveInfo("fake", Termination.COMPLETED, SolutionStatus.NONE, details=details)
    with pytest.raises(DocumentError, match=r"details\.|levels\."):
        levels_of(info)
        open_level_of(info)


def test_results_without_levels_have_none() -> None:
    """A heuristic's record has no levels and no open level."""
    info = SolveInfo("tabu", Termination.COMPLETED, SolutionStatus.FEASIBLE)
    assert levels_of(info) == [] and open_level_of(info) is None


def test_integral_levels_round_their_bounds_towards_the_value() -> None:
    """Served bounds round down, vehicle bounds up (beyond round-off), cost bounds stay."""
    assert SERVED.integral_bound(3.9) == 3.0 and SERVED.integral_bound(2.9999999) == 3.0
    assert VEHICLES.integral_bound(1.1) == 2.0 and VEHICLES.integral_bound(2.0000001) == 2.0
    assert COST.integral_bound(36.5) == 36.5 and COST.integral_bound(None) is None
    assert SERVED.meets(3.0, 3.0) and not SERVED.meets(3.0, 4.0) and not COST.meets(None, 1.0)
