"""OR-Tools over several docks on random seeded UAV missions, against a brute-force oracle.

The oracle shares no code with the router: it follows each route through the raw
matrices itself, lists every route from every dock, and tries every way of splitting a
subset of the CHs into routes, each from one dock. Every search is bounded by a solution
limit (deterministic) with a time limit as a cap.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from milp_uav.problems.depots import MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.uav import uav_multi_depot_instance
from milp_uav.result import SolutionStatus, Termination
from milp_uav.routing.ortools_multi_depot import solve_ortools_multi_depot
from milp_uav.routing.ortools_router import METAHEURISTICS, OrToolsOptions, solve_ortools
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver

FAST = OrToolsOptions(time_limit_s=5.0, solution_limit=200)
# tabu search is slow per solution (about 3 s for 200 on 8 CHs): a smaller budget, a
# generous cap so that the solution limit, not the clock, ends the run
FEW = OrToolsOptions(time_limit_s=20.0, solution_limit=40)
# tight deadlines, a small battery, a fleet limit, one UAV per dock
REGIMES = [
    [],
    ["mission.deadline_s=90"],
    ["uav.battery_mah=1200"],
    ["mission.deadline_s=100", "uav.battery_mah=1500", "mission.max_uavs=2"],
    ["mission.max_uavs_per_dock=1"],
]
TOL = 1e-6
Route = tuple[int, tuple[int, ...]]  # (dock, CH nodes)
Best = tuple[float, tuple[int, ...]]  # (cost, order)


def multi_dock(seed: int, n_chs: int, n_docks: int, regime: list[str]) -> MultiDepotInstance:
    """``n_chs`` CHs uniform in the 5 x 5 km field, ``n_docks`` docks uniform in its middle."""
    rng = np.random.default_rng([seed, n_chs, n_docks])
    docks = rng.uniform(1000, 4000, size=(n_docks, 2)).round(1)
    scenario = Scenario().with_overrides([f"field.docks={docks.tolist()}", *regime])
    chs = rng.uniform(0, 5000, size=(n_chs, 2))
    return uav_multi_depot_instance(scenario, chs, name=f"multi-{seed}-{n_chs}-{n_docks}")


# -- the oracle --------------------------------------------------------------------------


def route_cost(md: MultiDepotInstance, dock: int, route: tuple[int, ...]) -> float | None:
    """The route's cost from ``dock`` if it keeps every window, the horizon and the
    battery, else None (followed through the raw matrices)."""
    t, used, cost, prev = float(md.ready[dock]), 0.0, float(md.fixed_vehicle_cost), dock
    for j in route:
        t = max(t + md.service[prev] + md.travel_time[prev, j], md.ready[j])
        if t > md.due[j] + TOL:
            return None
        used += md.resource[prev, j]
        cost += md.cost[prev, j]
        prev = j
    back = t + md.service[prev] + md.travel_time[prev, dock]
    used += md.resource[prev, dock]
    cost += md.cost[prev, dock]
    if back > md.horizon + TOL or used > md.capacity + TOL:
        return None
    return cost


def best_routes(md: MultiDepotInstance) -> dict[tuple[int, frozenset[int]], Best]:
    """The cheapest order of each set of CHs on one route from each dock, and its cost."""
    best: dict[tuple[int, frozenset[int]], Best] = {}
    chs = list(range(md.n_depots, md.n_nodes))
    for dock in range(md.n_depots):
        for k in range(1, len(chs) + 1):
            for order in itertools.permutations(chs, k):
                c = route_cost(md, dock, order)
                key = (dock, frozenset(order))
                if c is not None and c < best.get(key, (math.inf, ()))[0]:
                    best[key] = (c, order)
    return best


def partitions(items: list[int]) -> list[list[list[int]]]:
    """Every split of a subset of ``items`` into blocks (the rest unserved)."""
    if not items:
        return [[]]
    first, rest = items[0], items[1:]
    out = []
    for p in partitions(rest):
        out.append(p)  # first unserved
        out.append([[first], *p])
        for i in range(len(p)):
            out.append([*p[:i], [first, *p[i]], *p[i + 1 :]])
    return out


def oracle(md: MultiDepotInstance) -> tuple[tuple[int, int, float], list[Route]]:
    """The lexicographic optimum (served, vehicles, cost) over every split and dock choice,
    and its routes."""
    best = best_routes(md)
    per_dock = md.max_vehicles_per_depot
    fleet = md.max_vehicles
    top: tuple[tuple[int, int, float], list[Route]] = ((0, 0, 0.0), [])
    for blocks in partitions(list(range(md.n_depots, md.n_nodes))):
        sets = [frozenset(b) for b in blocks]
        if fleet is not None and len(sets) > fleet:
            continue
        for docks in itertools.product(range(md.n_depots), repeat=len(sets)):
            if per_dock is not None and any(docks.count(d) > per_dock for d in set(docks)):
                continue
            found = [best.get((d, s)) for d, s in zip(docks, sets, strict=True)]
            chosen = [b for b in found if b is not None]
            if len(chosen) < len(found):
                continue
            value = (sum(map(len, sets)), len(sets), float(sum(c for c, _ in chosen)))
            (s0, v0, c0), _ = top
            if (-value[0], value[1], value[2]) < (-s0, v0, c0):
                top = value, [(d, r) for d, (_, r) in zip(docks, chosen, strict=True)]
    return top


def test_oracle_partitions_count_every_split() -> None:
    """Splits of a subset of n items into blocks number Bell(n + 1) (the rest one block)."""
    assert [len(partitions(list(range(n)))) for n in range(6)] == [1, 2, 5, 15, 52, 203]


# -- the router --------------------------------------------------------------------------


def check_routes(md: MultiDepotInstance, routes: tuple[tuple[int, tuple[int, ...]], ...]) -> None:
    """Feasible on the float instance, each dock reaching each of its CHs alone, limits kept."""
    assert evaluate_depot_routes(md, routes).feasible
    for dock, route in routes:
        assert set(route) <= set(md.reachable_from(dock).tolist())
        assert route_cost(md, dock, route) is not None  # the oracle's own check agrees
    counts = [sum(1 for d, _ in routes if d == dock) for dock in md.depots]
    if md.max_vehicles_per_depot is not None:
        assert max(counts) <= md.max_vehicles_per_depot
    if md.max_vehicles is not None:
        assert len(routes) <= md.max_vehicles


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
