"""The multi-dock kind of the differential harness: its oracle by hand and against a second
brute force, its check and judge on planted faults, and a few seeded cases run whole."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.testing.dock_oracle import (
    check_dock_route,
    check_dock_routes,
    dock_optimum,
)
from milp_uav.testing.docks import judge_docks_run
from milp_uav.testing.harness import Judge, Limits, run_case, tally
from milp_uav.testing.instances import make_case

# Docks at x = 0 and 100, CHs at 10, 20, 50 and 90 (nodes 2-5) on a line.
LINE = np.array([0.0, 100.0, 10.0, 20.0, 50.0, 90.0])


def line_docks(**changes: object) -> MultiDepotInstance:
    """Two docks and four CHs on a line: unit speed, energy = distance, battery 110.

    Dock 0 reaches the CHs at 10, 20 and 50 (round trips 20, 40, 100); dock 1 those at 50
    and 90 (100, 20): one component of two docks sharing the CH at 50.
    """
    d = np.abs(LINE[:, None] - LINE[None, :])
    data: dict[str, object] = {
        "name": "line-docks",
        "n_depots": 2,
        "travel_time": d,
        "cost": d,
        "resource": d,
        "capacity": 110.0,
        "ready": np.zeros(6),
        "due": np.full(6, 1000.0),
        "service": np.zeros(6),
        "horizon": 1000.0,
    }
    data.update(changes)
    return MultiDepotInstance(**data)  # type: ignore[arg-type]


def test_dock_route_check_by_hand() -> None:
    """Dock 1 -> 90 -> 50 -> dock 1: starts 10 and 50, back at 100, energy 100."""
    rc = check_dock_route(line_docks(), 1, (5, 4))
    assert rc.starts == (10.0, 50.0)
    assert (rc.return_time, rc.resource, rc.cost, rc.problems) == (100.0, 100.0, 100.0, ())
    assert any("battery" in p for p in check_dock_route(line_docks(), 1, (5, 4, 3)).problems)
    late = line_docks(due=np.array([1000.0, 1000.0, 1000.0, 1000.0, 30.0, 1000.0]))
    assert any("CH 4" in p for p in check_dock_route(late, 0, (2, 3, 4)).problems)
    assert any(
        "horizon" in p for p in check_dock_route(line_docks(horizon=90.0), 1, (5, 4)).problems
    )


def test_dock_optimum_by_hand() -> None:
    """Dock 0 flies 10, 20, 50 (100) and dock 1 flies 90 (20): (4, 2, 120); one UAV: (3, 1, 100);
    no dock may fly the CHs of the other's reach."""
    best = dock_optimum(line_docks())
    assert (best.served, best.vehicles, best.cost) == (4, 2, 120.0)
    assert sorted(best.routes) == [(0, (2, 3, 4)), (1, (5,))]
    assert (best.components, best.coupled, best.detour_routes) == (1, 1, 0)
    one = dock_optimum(line_docks(max_vehicles=1))
    assert (one.served, one.vehicles, one.cost) == (3, 1, 100.0)
    # one UAV per dock, battery 60: dock 0 serves 10 and 20 (40), dock 1 serves 90 (20)
    small = dock_optimum(line_docks(capacity=60.0, max_vehicles_per_depot=1))
    assert (small.served, small.vehicles, small.cost) == (3, 2, 60.0)
    assert (small.components, small.coupled) == (2, 0)


def _second_brute_force(instance: MultiDepotInstance) -> tuple[int, int, float]:
    """Every feasible (dock, order) by permutations, every packing by depth-first search."""
    docks = range(instance.n_depots)
    chs = range(instance.n_depots, instance.n_nodes)
    columns: dict[tuple[int, frozenset[int]], float] = {}
    for d in docks:
        for size in range(1, len(chs) + 1):
            for order in itertools.permutations(chs, size):
                rc = check_dock_route(instance, d, order)
                if not rc.problems:
                    key = (d, frozenset(order))
                    columns[key] = min(columns.get(key, math.inf), rc.cost)
    listed = sorted(columns.items(), key=lambda kv: (kv[0][0], sorted(kv[0][1])))
    best = (0, 0, 0.0)

    def search(
        k: int, used: frozenset[int], per: tuple[int, ...], value: tuple[int, int, float]
    ) -> None:
        nonlocal best
        if (-value[0], value[1], value[2]) < (-best[0], best[1], best[2] - 1e-9):
            best = value
        for i in range(k, len(listed)):
            (d, chosen), c = listed[i]
            fleet_ok = instance.max_vehicles is None or value[1] < instance.max_vehicles
            dock_ok = (
                instance.max_vehicles_per_depot is None or per[d] < instance.max_vehicles_per_depot
            )
            if chosen & used or not fleet_ok or not dock_ok:
                continue
            more = tuple(n + (j == d) for j, n in enumerate(per))
            search(i + 1, used | chosen, more, (value[0] + len(chosen), value[1] + 1, value[2] + c))

    search(0, frozenset(), (0,) * instance.n_depots, best)
    return best


def test_dock_optimum_agrees_with_a_second_brute_force() -> None:
    """On random docks cases of up to 5 CHs (seeds 0-29) the oracle's dynamic programme and
    a depth-first search over every packing find the same (served, UAVs, energy)."""
    checked = 0
    for seed in range(30):
        instance = make_case("docks", seed).depots
        assert instance is not None
        if instance.n_nodes - instance.n_depots > 5:
            continue
        best = dock_optimum(instance)
        served, vehicles, cost = _second_brute_force(instance)
        assert (best.served, best.vehicles) == (served, vehicles), seed
        assert math.isclose(best.cost, cost, rel_tol=1e-9, abs_tol=1e-9), seed
        assert check_dock_routes(instance, best.routes).feasible, seed
        checked += 1
    assert checked >= 10


def test_docks_cases_have_separate_and_coupled_components() -> None:
    """Over 40 seeds the generator draws coupled and separate components, fleet limits and
    cases where not every CH can be served."""
    cases = [make_case("docks", s).depots for s in range(40)]
    instances = [c for c in cases if c is not None]
    optima = [dock_optimum(c) for c in instances]
    assert len(instances) == 40
    assert any(o.coupled for o in optima)
    assert any(o.components > o.coupled for o in optima)
    assert any(c.max_vehicles is not None for c in instances)
    assert any(c.max_vehicles_per_depot is not None for c in instances)
    chs = [c.n_nodes - c.n_depots for c in instances]
    assert any(o.served < n for o, n in zip(optima, chs, strict=True))
    assert make_case("docks", 7).description == make_case("docks", 7).description


def test_dock_check_finds_planted_faults() -> None:
    """A route from the wrong dock, from no dock, a CH twice, over the battery, the fleet
    limits over all docks and per dock."""
    inst = line_docks(capacity=60.0)  # dock 0 reaches 10 and 20, dock 1 reaches 90

    def problems(routes: list[tuple[int, tuple[int, ...]]], **changes: object) -> str:
        instance = line_docks(capacity=60.0, **changes) if changes else inst
        return " ".join(check_dock_routes(instance, routes).problems)

    assert problems([(0, (2, 3)), (1, (5,))]) == ""
    assert "not reachable from dock 1" in problems([(1, (2,))])
    assert "not a dock" in problems([(3, (2,))])
    assert "not a CH" in problems([(0, (1,))])
    assert "CH 2 served twice" in problems([(0, (2,)), (0, (2, 3))])
    assert "battery" in problems([(0, (2, 3, 4))])
    assert "fleet limit 1" in problems([(0, (2, 3)), (1, (5,))], max_vehicles=1)
    assert "limit per dock 1" in problems([(0, (2,)), (0, (3,))], max_vehicles_per_depot=1)
    value = check_dock_routes(inst, [(0, (2, 3)), (1, (5,))])
    assert (value.served, value.vehicles, value.cost, value.per_dock) == (3, 2, 60.0, (1, 1))


def _info(termination: Termination, status: SolutionStatus, **kw: object) -> SolveInfo:
    return SolveInfo("planted", termination, status, **kw)  # type: ignore[arg-type]


def test_docks_judge_flags_planted_faults() -> None:
    """Broken routes, a misreport, a wrong optimum, an impossible result, a bound above the
    optimum, routes handed over without a solution: each caught by its check."""
    inst = line_docks()
    oracle = dock_optimum(inst)  # (4, 2, 120)
    case = make_case("docks", 0)
    good = [(0, (2, 3, 4)), (1, (5,))]

    def verdict(
        routes: list[tuple[int, tuple[int, ...]]],
        info: SolveInfo,
        reported: tuple[int, int, float] | None = None,
        instance: MultiDepotInstance = inst,
    ) -> set[str]:
        judge = Judge(case)
        v = check_dock_routes(instance, routes)
        claimed = reported or (v.served, v.vehicles, v.cost)
        judge_docks_run(judge, instance, "planted", routes, claimed, info, oracle)
        return {f.check for f in judge.failures}

    optimal = _info(Termination.OPTIMAL, SolutionStatus.OPTIMAL, objective=120.0, best_bound=120.0)
    feasible = _info(Termination.COMPLETED, SolutionStatus.FEASIBLE)
    assert verdict(good, optimal) == set()
    assert verdict([(1, (2, 3, 4)), (1, (5,))], feasible) == {"infeasible"}  # wrong dock
    assert verdict([(0, (2, 3, 4)), (1, (5, 4))], feasible) == {"infeasible"}  # CH twice
    assert verdict([(0, (2, 3, 4, 5))], feasible) == {"infeasible"}  # over the battery
    assert verdict(good, optimal, reported=(4, 2, 119.0)) == {"misreported"}
    two = [(0, (2, 3)), (1, (5, 4))]  # 40 + 100: feasible, not optimal
    assert verdict(two, _info(Termination.OPTIMAL, SolutionStatus.OPTIMAL)) == {"wrong optimum"}
    assert verdict(two, feasible) == set()
    high = _info(Termination.TIME_LIMIT, SolutionStatus.FEASIBLE, best_bound=121.0)
    assert verdict(good, high) == {"invalid bound"}
    low = _info(
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        details={"levels": {"served": {"value": 4.0, "bound": 3.0}}},
    )
    assert verdict(good, low) == {"invalid bound"}
    wrong_level = {"levels": {"served": {"value": 3.0, "bound": 3.0, "proven": True}}}
    three = [(0, (2, 3, 4))]
    assert verdict(
        three, _info(Termination.COMPLETED, SolutionStatus.FEASIBLE, details=wrong_level)
    ) == {
        "wrong level",
        "invalid bound",
    }
    over = [(0, (2, 3)), (1, (5,))]  # two UAVs on a fleet of one, handed over without a solution
    fleet_one = line_docks(max_vehicles=1)
    none = _info(Termination.COMPLETED, SolutionStatus.NONE)
    judge = Judge(case)
    judge_docks_run(judge, fleet_one, "planted", over, (3, 2, 60.0), none, dock_optimum(fleet_one))
    assert {f.check for f in judge.failures} == {"no solution"}
    # an impossible result: the oracle made to say less than the truth is beaten
    judge = Judge(case)
    weaker = dock_optimum(line_docks(max_vehicles=1))
    judge_docks_run(judge, inst, "planted", good, (4, 2, 120.0), feasible, weaker)
    assert {f.check for f in judge.failures} == {"better than the optimum"}
    assert verdict([], _info(Termination.INFEASIBLE, SolutionStatus.NONE)) == {"claim"}
    assert verdict([], _info(Termination.COMPLETED, SolutionStatus.NONE)) == {"no solution"}


# A coupled component with one UAV per dock (4), a coupled one under a fleet limit of 3
# (7), two separate components (15); seed 0 is the known defect below.
DOCKS_SEEDS = (4, 7, 15)


@pytest.mark.solver
def test_docks_subset() -> None:
    """Every router through route_from_depots on a few multi-dock cases: nothing crashes,
    every result is valid, every claim and bound agrees with the dock oracle."""
    limits = Limits(time_limit_s=5.0, heuristic_time_limit_s=0.5)
    reports = [run_case("docks", seed, limits) for seed in DOCKS_SEEDS]
    total = tally(reports)[-1]
    failures = [
        f"{f.category}/{f.check}: {f.reproducer}: {f.message}" for r in reports for f in r.failures
    ]
    assert total["instances"] == len(DOCKS_SEEDS)
    assert (total["crashes"], total["invalid"], total["disagreements"]) == (0, 0, 0), "\n".join(
        failures
    )
    proven = [run for r in reports for run in r.runs if run.method == "sp"]
    assert proven and all(run.status == "optimal" for run in proven)


@pytest.mark.solver
@pytest.mark.parametrize("seed", [0, 2, 8])
def test_docks_fleet_limit_over_all_docks_with_a_heuristic(seed: int) -> None:
    """Two docks, each reaching its own CH, one UAV in all: GLS through route_from_depots
    returns routes that keep the fleet limit (serving one CH is feasible)."""
    limits = Limits(time_limit_s=5.0, heuristic_time_limit_s=0.5)
    report = run_case("docks", seed, limits, ("gls", "tabu", "greedy"))
    assert report.failures == []


def test_docks_shrink_keeps_what_the_failure_needs_and_prints_runnable_code() -> None:
    """A "failure" that needs two docks and two CHs (by their round-trip times) shrinks to
    them, without the fleet limits, and its printed code rebuilds the instance."""
    from milp_uav.testing.shrink import depot_instance_code, shrink_docks

    inst = make_case("docks", 8).depots  # 3 docks, 7 CHs, a fleet limit
    assert inst is not None and inst.n_depots == 3 and inst.max_vehicles is not None
    marks = {float(inst.travel_time[0, 4]), float(inst.travel_time[2, 6])}

    def fails(candidate: MultiDepotInstance) -> bool:
        return marks <= {float(t) for t in candidate.travel_time.ravel()}

    small = shrink_docks(inst, fails)
    assert (small.n_depots, small.n_nodes) == (2, 4) and fails(small)
    assert small.max_vehicles is None and small.max_vehicles_per_depot is None
    namespace: dict[str, object] = {}
    exec(depot_instance_code(small), namespace)
    rebuilt = namespace["instance"]
    assert isinstance(rebuilt, MultiDepotInstance)
    assert np.array_equal(rebuilt.travel_time, small.travel_time)
    assert rebuilt.n_depots == small.n_depots and rebuilt.capacity == small.capacity
