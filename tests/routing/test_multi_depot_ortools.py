"""OR-Tools over several docks on random seeded UAV missions, against a brute-force oracle
(multi_dock_oracle.py). Every search is bounded by a solution limit (deterministic) with a
time limit as a cap.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from multi_dock_oracle import (
    REGIMES,
    check_routes,
    detour_only,
    idle_dock,
    multi_dock,
    oracle,
    partitions,
)

from milp_uav.problems.depots import evaluate_depot_routes
from milp_uav.result import SolutionStatus, Termination
from milp_uav.routing import route
from milp_uav.routing.ortools_multi_depot import solve_ortools_multi_depot
from milp_uav.routing.ortools_router import METAHEURISTICS, OrToolsOptions, solve_ortools

pytestmark = pytest.mark.solver

FAST = OrToolsOptions(time_limit_s=5.0, solution_limit=200)
# tabu search is slow per solution (about 3 s for 200 on 8 CHs): a smaller budget, a
# generous cap so that the solution limit, not the clock, ends the run
FEW = OrToolsOptions(time_limit_s=20.0, solution_limit=40)


def test_oracle_partitions_count_every_split() -> None:
    """Splits of a subset of n items into blocks number Bell(n + 1) (the rest one block)."""
    assert [len(partitions(list(range(n)))) for n in range(6)] == [1, 2, 5, 15, 52, 203]


@pytest.mark.parametrize("regime", range(len(REGIMES)))
def test_oracle_agrees_with_the_exact_router_on_one_dock(regime: int) -> None:
    """With one dock the oracle's optimum is set partitioning's (an exact router)."""
    md = multi_dock(20 + regime, 5, 1, REGIMES[regime])
    exact = route(md.view(0, md.customers), "sp")
    assert exact.info.proven_optimal
    (served, vehicles, cost), routes = oracle(md)
    assert (served, vehicles) == (exact.value.served, exact.value.vehicles)
    assert cost == pytest.approx(exact.value.cost, rel=1e-9)
    assert evaluate_depot_routes(md, routes).cost == pytest.approx(cost)


# -- the router --------------------------------------------------------------------------


@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize("seed", range(4))
def test_serves_as_many_as_the_oracle_and_never_beats_it(seed: int, regime: int) -> None:
    """On 4-5 CHs and 2 docks: the oracle's served count, and (vehicles, cost) no better."""
    md = multi_dock(seed, 4 + seed % 2, 2, REGIMES[regime])
    sol = solve_ortools_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert sol.info.status is SolutionStatus.FEASIBLE
    (served, vehicles, cost), _ = oracle(md)
    assert sol.value.served == served
    assert (sol.value.vehicles, sol.value.cost) >= (vehicles, cost * (1 - 1e-9))


@pytest.mark.parametrize("name", list(METAHEURISTICS))
def test_every_metaheuristic_gives_feasible_routes(name: str) -> None:
    """Each metaheuristic's routes over 3 docks and 8 CHs keep the float instance."""
    md = multi_dock(7, 8, 3, REGIMES[1])
    sol = solve_ortools_multi_depot(
        md, OrToolsOptions(time_limit_s=2.0, solution_limit=50), metaheuristic=name
    )
    check_routes(md, sol.routes)
    assert sol.info.method == f"ortools-{name}"
    assert sol.info.details["served"] == sol.value.served


@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize(("seed", "n_chs", "n_docks"), [(0, 6, 2), (1, 8, 3), (2, 10, 3)])
def test_larger_missions_are_feasible(seed: int, n_chs: int, n_docks: int, regime: int) -> None:
    """6-10 CHs and 2-3 docks: feasible routes within every limit, every reachable CH
    served when the fleet is unlimited and the battery and deadlines are loose."""
    md = multi_dock(seed, n_chs, n_docks, REGIMES[regime])
    sol = solve_ortools_multi_depot(md, FAST, metaheuristic="gls")
    check_routes(md, sol.routes)
    if regime == 0:
        reachable = set().union(*(set(md.reachable_from(d).tolist()) for d in md.depots))
        assert {j for _, r in sol.routes for j in r} == reachable


@pytest.mark.parametrize("name", ["tabu", "gls", "greedy"])
@pytest.mark.parametrize("regime", range(len(REGIMES)))
def test_one_dock_gives_the_single_depot_routes(name: str, regime: int) -> None:
    """With one dock the model is the single-depot router's: the same routes."""
    md = multi_dock(regime, 8, 1, REGIMES[regime])
    single = solve_ortools(md.view(0, md.customers), name, FEW)
    multi = solve_ortools_multi_depot(md, FEW, metaheuristic=name)
    assert multi.routes == tuple((0, r) for r in single.routes)  # view node k is node k
    assert multi.value.cost == pytest.approx(single.value.cost)
    assert multi.info.details["scaled_objective"] == single.info.details["scaled_objective"]


def test_same_options_same_routes() -> None:
    """A run bounded by a solution limit is deterministic."""
    md = multi_dock(3, 9, 3, REGIMES[0])
    first = solve_ortools_multi_depot(md, FEW)
    second = solve_ortools_multi_depot(md, FEW)
    assert first.info.termination is Termination.SOLUTION_LIMIT
    assert first.routes == second.routes


@pytest.mark.parametrize("regime", range(len(REGIMES)))
def test_warm_start_from_the_optimum_keeps_it(regime: int) -> None:
    """Started from the oracle's optimal routes, greedy descent (it only accepts
    improvements) ends at the optimum, up to the rounding of the costs."""
    md = multi_dock(10 + regime, 5, 2, REGIMES[regime])
    (served, vehicles, cost), routes = oracle(md)
    sol = solve_ortools_multi_depot(md, FAST, routes, metaheuristic="greedy")
    check_routes(md, sol.routes)
    assert sol.info.details["warm_start"] == {
        "routes_given": len(routes),
        "routes_used": len(routes),
        "accepted": True,
    }
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, abs=0.01)  # 1/1000 J per arc at most


def test_warm_start_with_foreign_routes_is_filtered() -> None:
    """A route its dock cannot serve, or beyond the dock's vehicles, is left out."""
    md = multi_dock(1, 6, 2, REGIMES[4])  # one UAV per dock
    far = [j for j in md.customers if j not in set(md.reachable_from(0).tolist())]
    start = [(0, (j,)) for j in md.customers]  # several routes from dock 0
    if far:
        start.insert(0, (0, (far[0],)))
    sol = solve_ortools_multi_depot(md, FAST, start)
    check_routes(md, sol.routes)
    assert sol.info.details["warm_start"]["routes_used"] <= 1


def test_per_leg_speeds_solve_the_fixed_speed_restriction() -> None:
    """With per-leg speeds the routes are planned and evaluated at v_max, and feasible
    with speeds too."""
    md = multi_dock(4, 7, 2, ["uav.speed_profile=optimal", "mission.deadline_s=100"])
    assert md.speeds is not None
    sol = solve_ortools_multi_depot(md, FAST)
    fixed = md.at_fixed_speed()
    check_routes(fixed, sol.routes)
    assert sol.value.cost == pytest.approx(evaluate_depot_routes(fixed, sol.routes).cost)
    assert evaluate_depot_routes(md, sol.routes).feasible
    assert "re-timing" in sol.info.details["speeds"]


def test_no_uav_at_all_gives_the_empty_plan() -> None:
    """A CH no dock reaches is reported; with no reachable CH the plan is empty."""
    md = multi_dock(0, 4, 2, ["mission.deadline_s=5"])
    sol = solve_ortools_multi_depot(md, FAST)
    assert sol.routes == ()
    assert sol.info.status is SolutionStatus.FEASIBLE
    assert set(sol.info.details["unreachable"]) == set(md.customers)


def test_cost_objective_serves_every_ch() -> None:
    """Under the 'cost' objective every CH is mandatory: all served, least cost sought."""
    md = dataclasses.replace(multi_dock(2, 8, 3, REGIMES[0]), objective="cost")
    sol = solve_ortools_multi_depot(md, FAST, metaheuristic="gls")
    check_routes(md, sol.routes)
    assert sol.info.status is SolutionStatus.FEASIBLE
    assert sol.value.served == len(md.customers)


def test_cost_objective_with_an_unreachable_ch_has_no_solution() -> None:
    """A mandatory CH no dock reaches: no route set, and the message names it."""
    md = dataclasses.replace(multi_dock(0, 4, 2, REGIMES[1]), objective="cost")
    missing = sorted(set(md.customers) - {int(j) for d in md.depots for j in md.reachable_from(d)})
    assert missing
    sol = solve_ortools_multi_depot(md, FAST)
    assert sol.info.status is SolutionStatus.NONE and sol.routes == ()
    assert str(missing[0]) in sol.info.message


def test_a_depot_never_serves_a_ch_it_does_not_reach() -> None:
    """Depot 0 could serve CH 3 after CH 2 (a detour), but does not reach it alone: the
    CHs go to depot 1, on one route."""
    md = detour_only()
    assert md.reachable_from(0).tolist() == [2]
    assert evaluate_depot_routes(md, [(0, (2, 3))]).feasible  # what is barred
    sol = solve_ortools_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert [(d, set(r)) for d, r in sol.routes] == [(1, {2, 3})]


def test_fixed_speed_restriction_matches_each_docks_view() -> None:
    """MultiDepotInstance.at_fixed_speed, seen from a dock, is that dock's view at fixed
    speed; without per-leg speeds it is the instance itself."""
    md = multi_dock(5, 5, 2, ["uav.speed_profile=optimal"])
    fixed = md.at_fixed_speed()
    assert fixed.speeds is None
    for d in md.depots:
        cs = md.reachable_from(d)
        a, b = fixed.view(d, cs), md.view(d, cs).at_fixed_speed()
        assert np.array_equal(a.cost, b.cost) and np.array_equal(a.resource, b.resource)
        assert np.array_equal(a.travel_time, b.travel_time)
    plain = multi_dock(5, 5, 2, [])
    assert plain.at_fixed_speed() is plain


def test_a_dock_that_reaches_no_ch_sends_no_uav() -> None:
    """The corner dock reaches no CH: it has no UAV, and every CH goes to the centre."""
    md = idle_dock()
    assert md.reachable_from(1).size == 0
    sol = solve_ortools_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert sol.info.details["vehicles_per_depot"] == [4, 0]
    assert sol.value.served == 4 and {d for d, _ in sol.routes} == {0}
