"""Routing from several docks: the decomposition, the coupled set partitioning and the
assign-then-route heuristic, against a brute-force oracle that shares no code with them."""

from __future__ import annotations

import numpy as np
import pytest
from multi_depot_bruteforce import brute_force

from milp_uav.cli.options import router_log_options
from milp_uav.errors import InputError
from milp_uav.problems.depots import MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.uav import uav_multi_depot_instance, uav_routing_instance
from milp_uav.routing import ROUTERS, route
from milp_uav.routing.multi_depot import depot_components, route_from_depots
from milp_uav.scenario import Scenario


def _instance(seed: int, n: int, docks: list[list[float]], **changes: object) -> MultiDepotInstance:
    rng = np.random.default_rng(seed)
    sc = Scenario().replace(**{"field.docks": docks, **changes})
    return uav_multi_depot_instance(sc, rng.uniform(0, 5000, size=(n, 2)), name=f"md-{seed}")


CASES = [
    ([[1500, 2500], [3500, 2500]], {"deadline_s": 90.0}),
    ([[500, 500], [4500, 4500], [500, 4500]], {"deadline_s": 80.0}),
    ([[1500, 2500], [3500, 2500]], {"deadline_s": 100.0, "battery_mah": 1200.0, "max_uavs": 2}),
    ([[1500, 2500], [3500, 2500]], {"deadline_s": 120.0, "max_uavs_per_dock": 1}),
]


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(8))
def test_the_exact_router_finds_the_brute_force_optimum(seed: int) -> None:
    docks, changes = CASES[seed % len(CASES)]
    md = _instance(300 + seed, 5, docks, **changes)
    served, vehicles, cost = brute_force(md)
    sol = route_from_depots(md, "exact", time_limit_s=30)
    assert sol.value.feasible, sol.value.violations
    assert sol.info.proven_optimal, sol.info.message
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7, abs=1e-6)
    assert sol.info.best_bound == pytest.approx(cost, rel=1e-6, abs=1e-6)


@pytest.mark.solver
@pytest.mark.parametrize("router", ["tabu", "greedy"])
@pytest.mark.parametrize("seed", range(4))
def test_a_heuristic_is_feasible_and_never_beats_the_optimum(router: str, seed: int) -> None:
    docks, changes = CASES[seed % len(CASES)]
    md = _instance(400 + seed, 5, docks, **changes)
    served, vehicles, cost = brute_force(md)
    sol = route_from_depots(md, router, time_limit_s=5)
    assert sol.value.feasible, sol.value.violations
    assert not sol.info.proven_optimal
    assert (sol.value.served, -sol.value.vehicles, -sol.value.cost) <= (
        served,
        -vehicles,
        -cost + 1e-6,
    )
    for depot, r in sol.routes:  # each route from a dock that reaches all its CHs
        assert set(r) <= set(md.reachable_from(depot).tolist())


@pytest.mark.solver
@pytest.mark.parametrize("router", ["sp", "tabu"])
def test_one_dock_gives_the_one_dock_routers_answer(router: str) -> None:
    rng = np.random.default_rng(7)
    sc = Scenario().replace(deadline_s=100.0)
    chs = rng.uniform(0, 5000, size=(20, 2))
    single = route(uav_routing_instance(sc, chs), router, time_limit_s=10)
    several = route_from_depots(uav_multi_depot_instance(sc, chs), router, time_limit_s=10)
    assert (several.value.served, several.value.vehicles) == (
        single.value.served,
        single.value.vehicles,
    )
    assert several.value.cost == pytest.approx(single.value.cost, rel=1e-9)
    assert several.info.termination == single.info.termination


def test_docks_that_share_no_ch_are_separate_components() -> None:
    md = _instance(11, 12, [[300, 300], [4700, 4700]], deadline_s=60.0)
    components = depot_components(md)
    assert [c.depots for c in components] == [(0,), (1,)]
    a, b = (set(c.customers) for c in components)
    assert not a & b
    for c in components:
        reach = set(md.reachable_from(c.depots[0]).tolist())
        assert set(c.customers) == reach


@pytest.mark.solver
def test_a_fleet_limit_over_all_docks_couples_separate_components() -> None:
    md = _instance(12, 6, [[300, 300], [4700, 4700]], deadline_s=80.0, max_uavs=1)
    served, vehicles, cost = brute_force(md)
    sol = route_from_depots(md, "exact", time_limit_s=30)
    assert sol.value.vehicles <= 1 and sol.value.feasible
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)


@pytest.mark.solver
def test_parallel_components_give_the_same_plan() -> None:
    md = _instance(13, 14, [[300, 300], [4700, 4700], [300, 4700]], deadline_s=70.0)
    assert len(depot_components(md)) > 1
    one = route_from_depots(md, "exact", time_limit_s=30)
    two = route_from_depots(md, "exact", time_limit_s=30, workers=2)
    assert sorted(one.routes) == sorted(two.routes)
    assert evaluate_depot_routes(md, two.routes).feasible


@pytest.mark.solver
@pytest.mark.parametrize("router", sorted(ROUTERS))
def test_every_router_takes_its_log_switch_on_a_coupled_component(router: str) -> None:
    """``milp-uav run -v`` passes each router's log switch; with several docks it ended
    the run after the clustering ("option 'log' is not taken")."""
    if router == "vrpsolver":
        pytest.importorskip("VRPSolverEasy", reason="VRPSolverEasy is absent")
    md = _instance(14, 5, [[1500, 2500], [3500, 2500]], deadline_s=90.0)
    assert any(c.coupled for c in depot_components(md))
    try:
        sol = route_from_depots(md, router, time_limit_s=5, **router_log_options(router, True))
    except InputError as refused:  # a router that cannot plan several docks says so
        assert "log" not in str(refused), refused
        return
    assert evaluate_depot_routes(md, sol.routes).feasible


def test_bad_calls_are_refused_in_one_line() -> None:
    md = _instance(1, 3, [[1000, 1000], [4000, 4000]])
    with pytest.raises(InputError, match="router 'nope' not understood"):
        route_from_depots(md, "nope")
    with pytest.raises(InputError, match="workers: must be an integer >= 1"):
        route_from_depots(md, "tabu", workers=0)


def test_the_formulation_example() -> None:
    """formulations/multi-dock.md: two docks, four CHs on a line, T_d = 60 s."""
    sc = Scenario().replace(**{"field.docks": [[1000, 2500], [4000, 2500]], "deadline_s": 60.0})
    chs = np.array([[500, 2500], [1500, 2500], [3500, 2500], [4500, 2500]], dtype=float)
    md = uav_multi_depot_instance(sc, chs)
    assert md.reachable_from(0).tolist() == [2, 3]  # CH 0 and CH 1 (nodes 2, 3)
    assert md.reachable_from(1).tolist() == [4, 5]
    assert [c.depots for c in depot_components(md)] == [(0,), (1,)]


def test_multi_dock_tags_match_the_code_both_ways() -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    text = (root / "formulations/multi-dock.md").read_text()
    in_doc = set(re.findall(r"\\tag\{(MD\.[\w.]+)\}", text))
    code = "".join(p.read_text() for p in (root / "milp_uav").rglob("*.py"))
    in_code = set(re.findall(r"\[(MD\.[\w.]+)\]", code))
    assert in_doc and in_doc == in_code
