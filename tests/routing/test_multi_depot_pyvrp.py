"""PyVRP over several docks on random seeded UAV missions, against a brute-force oracle
(multi_dock_oracle.py). Every search is bounded by an iteration limit (deterministic for a
seed) with a time limit as a cap.
"""

from __future__ import annotations

import pytest
from multi_dock_oracle import (
    REGIMES,
    check_routes,
    detour_only,
    idle_dock,
    multi_dock,
    oracle,
)

from milp_uav.problems.depots import evaluate_depot_routes
from milp_uav.result import SolutionStatus, Termination

pytest.importorskip("pyvrp", reason="PyVRP is an optional extra (milp-uav[pyvrp])")

from milp_uav.routing.pyvrp_multi_depot import solve_pyvrp_multi_depot
from milp_uav.routing.pyvrp_router import PyvrpOptions, solve_pyvrp

pytestmark = pytest.mark.solver

FAST = PyvrpOptions(time_limit_s=20.0, max_iterations=300, seed=1)
# PyVRP's search stays on one dock here (each dock has one UAV): 3 CHs where 4 can be
KNOWN_MISSES = {(2, 4)}


@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize("seed", range(4))
def test_never_beats_the_oracle(seed: int, regime: int) -> None:
    """On 4-5 CHs and 2 docks: feasible, within every limit, never better than the oracle,
    and serving as many CHs (but for the one known miss, checked to stay one)."""
    md = multi_dock(seed, 4 + seed % 2, 2, REGIMES[regime])
    sol = solve_pyvrp_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert sol.info.status is SolutionStatus.FEASIBLE
    assert sol.info.termination is Termination.ITERATION_LIMIT
    (served, vehicles, cost), _ = oracle(md)
    assert sol.value.served <= served
    if sol.value.served == served:
        assert (sol.value.vehicles, sol.value.cost) >= (vehicles, cost * (1 - 1e-9))
    assert (sol.value.served == served) == ((seed, regime) not in KNOWN_MISSES)


@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize(("seed", "n_chs", "n_docks"), [(0, 6, 2), (1, 8, 3), (2, 10, 3)])
def test_larger_missions_are_feasible(seed: int, n_chs: int, n_docks: int, regime: int) -> None:
    """6-10 CHs and 2-3 docks: feasible routes within every limit (routes beyond the fleet
    limit dropped, and counted)."""
    md = multi_dock(seed, n_chs, n_docks, REGIMES[regime])
    sol = solve_pyvrp_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert "fleet_limit_phase" not in sol.info.details or md.max_vehicles is not None


@pytest.mark.parametrize("regime", range(len(REGIMES)))
def test_one_dock_gives_the_single_depot_routes(regime: int) -> None:
    """With one dock the model is the single-depot router's: the same routes."""
    md = multi_dock(regime, 8, 1, REGIMES[regime])
    single = solve_pyvrp(md.view(0, md.customers), FAST)
    multi = solve_pyvrp_multi_depot(md, FAST)
    assert multi.routes == tuple((0, r) for r in single.routes)  # view node k is node k
    assert multi.info.details["scaled_objective"] == single.info.details["scaled_objective"]


def test_same_seed_same_routes() -> None:
    """A run bounded by an iteration limit is deterministic for a seed."""
    md = multi_dock(3, 9, 3, REGIMES[0])
    first, second = solve_pyvrp_multi_depot(md, FAST), solve_pyvrp_multi_depot(md, FAST)
    assert first.info.details["deterministic"]
    assert first.routes == second.routes


def test_warm_start_from_the_optimum_keeps_it() -> None:
    """Started from the oracle's routes (in the known miss), PyVRP keeps the optimum."""
    md = multi_dock(2, 4, 2, REGIMES[4])
    (served, vehicles, cost), routes = oracle(md)
    sol = solve_pyvrp_multi_depot(md, FAST, routes)
    assert sol.info.details["warm_start"]["accepted"]
    check_routes(md, sol.routes)
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, abs=0.01)


def test_per_leg_speeds_solve_the_fixed_speed_restriction() -> None:
    """With per-leg speeds the routes are planned and evaluated at v_max."""
    md = multi_dock(4, 7, 2, ["uav.speed_profile=optimal", "mission.deadline_s=100"])
    sol = solve_pyvrp_multi_depot(md, FAST)
    fixed = md.at_fixed_speed()
    check_routes(fixed, sol.routes)
    assert sol.value.cost == pytest.approx(evaluate_depot_routes(fixed, sol.routes).cost)
    assert evaluate_depot_routes(md, sol.routes).feasible


def test_a_depot_never_serves_a_ch_it_does_not_reach() -> None:
    """Depot 0 could serve CH 3 after CH 2 (a detour), but does not reach it alone: the
    CHs go to depot 1, on one route."""
    md = detour_only()
    assert md.reachable_from(0).tolist() == [2]
    assert evaluate_depot_routes(md, [(0, (2, 3))]).feasible  # what is barred
    sol = solve_pyvrp_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert [(d, set(r)) for d, r in sol.routes] == [(1, {2, 3})]


def test_a_dock_that_reaches_no_ch_sends_no_uav() -> None:
    """The corner dock reaches no CH: it has no UAV, and every CH goes to the centre."""
    md = idle_dock()
    assert md.reachable_from(1).size == 0
    sol = solve_pyvrp_multi_depot(md, FAST)
    check_routes(md, sol.routes)
    assert sol.info.details["vehicles_per_depot"] == [4, 0]
    assert sol.value.served == 4 and {d for d, _ in sol.routes} == {0}
