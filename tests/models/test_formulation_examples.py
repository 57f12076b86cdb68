"""The tiny instances of formulations/*.md give exactly the numbers written there."""

from __future__ import annotations

import numpy as np
import pytest
from tiny_instances import tiny_instance

from milp_uav.clustering.exact import ExactClusteringOptions, solve_assignment
from milp_uav.models.p2_assignment import build_p2_model
from milp_uav.models.p4_arc import build_p4_arc_model
from milp_uav.models.p4_set_partitioning import build_p4_sp_model
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing.enumerate import enumerate_routes
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.scenario import Scenario
from milp_uav.solve import solve_lp_relaxation

THREE = np.array([[1600.0, 1000.0], [1000.0, 1600.0], [400.0, 1000.0]])  # A east, B north, C west


def three_ch_instance():  # type: ignore[no-untyped-def]
    sc = Scenario().replace(width_m=2000.0, height_m=2000.0, deadline_s=60.0, n_sensors=3)
    return uav_routing_instance(sc, THREE)


@pytest.mark.solver
def test_p4_tiny_instance_two_uavs_40_70_kj() -> None:
    inst = three_ch_instance()
    sol = solve_arc_milp(inst)
    assert (sol.value.served, sol.value.vehicles) == (3, 2)
    by_hand = 356.28865091975035 * (2048.528137423857 + 1200.0) / 30 + 168.49 * 3 * 4.2
    assert sol.value.cost == pytest.approx(by_hand, rel=1e-9)
    assert round(sol.value.cost / 1e3, 2) == 40.70
    assert {frozenset(r) for r in sol.routes} in (
        {frozenset({1, 2}), frozenset({3})},
        {frozenset({2, 3}), frozenset({1})},
    )


@pytest.mark.solver
def test_p4_tiny_lp_bounds_arc_one_set_partitioning_two() -> None:
    inst = three_ch_instance()
    arc = build_p4_arc_model(inst, objective="fleet", min_served=3)
    assert solve_lp_relaxation(arc).objective == pytest.approx(1.0)
    routes = enumerate_routes(inst)
    assert {frozenset(r) for r in routes.routes} == {
        frozenset({1}),
        frozenset({2}),
        frozenset({3}),
        frozenset({1, 2}),
        frozenset({2, 3}),
    }
    sp = build_p4_sp_model(routes.routes, routes.costs, partition=True, objective="fleet")
    assert solve_lp_relaxation(sp).objective == pytest.approx(2.0)


@pytest.mark.solver
def test_p2_tiny_instance_and_its_lp_bounds() -> None:
    result = solve_assignment(tiny_instance(), ExactClusteringOptions(time_limit_s=10))
    assert result.info.objective == 2
    assert result.info.details["sum_squared_distances_m2"] == pytest.approx(1.0)
    expected = {("aggregated", False): 1.5, ("aggregated", True): 2.0, ("strong", False): 2.0}
    for (linking, cover), bound in expected.items():
        m = build_p2_model(tiny_instance(), linking=linking, cover_rows=cover, objective="count")
        m.fewest_sites.deactivate()
        assert solve_lp_relaxation(m).objective == pytest.approx(bound)


def three_customer_triangle():  # type: ignore[no-untyped-def]
    """formulations/p4-branch-price-cut.md: every arc costs 1, demands 1, capacity 2."""
    from milp_uav.problems.routing import RoutingInstance

    ones = np.ones((4, 4)) - np.eye(4)
    resource = ones.copy()
    resource[:, 0] = 0.0
    return RoutingInstance(
        name="triangle",
        travel_time=ones,
        cost=ones,
        resource=resource,
        capacity=2.0,
        ready=np.zeros(4),
        due=np.full(4, 100.0),
        service=np.zeros(4),
        horizon=100.0,
        objective="cost",
    )


@pytest.mark.solver
def test_bpc_tiny_lp_4_5_then_5_with_a_cut() -> None:
    from milp_uav.routing.branch_price_cut import BranchPriceCutOptions, solve_branch_price_cut
    from milp_uav.routing.cuts import SubsetRowCut
    from milp_uav.routing.route_master import LevelSpec, RouteMaster

    inst = three_customer_triangle()
    master = RouteMaster(inst, [1, 2, 3], LevelSpec("cost", partition=True))
    for route in [(1,), (2,), (3,), (1, 2), (2, 3), (1, 3)]:
        master.add_route(route)
    point = master.solve(10.0)
    assert point is not None and point.value == pytest.approx(4.5)
    master.add_subset_row(SubsetRowCut((1, 2, 3), frozenset({1, 2, 3})))
    point = master.solve(10.0)
    assert point is not None and point.value == pytest.approx(5.0)
    sol = solve_branch_price_cut(inst, BranchPriceCutOptions(time_limit_s=30))
    assert sol.info.proven_optimal and sol.value.cost == pytest.approx(5.0)
    assert sol.info.details["bpc_cost"]["nodes"] == 1


def test_speed_blocks_of_the_tiny_route() -> None:
    """formulations/speed.md: legs of 900, 600, 1200 m; 36, 66 and 200 s to fly them."""
    from milp_uav.physics.speed import speed_model
    from milp_uav.scenario import Scenario

    model = speed_model(Scenario().replace(speed_profile="optimal"))
    assert model is not None
    d = np.array([900.0, 600.0, 1200.0])
    v = model.least_energy_speeds(d, np.array([36.0, 66.0, 200.0]))
    assert v == pytest.approx([25.0, 20.0, 18.30], abs=5e-3)
    assert model.flight_energy_j(d, v) == pytest.approx(24_906, abs=1.0)
    assert model.flight_energy_j(d, np.full(3, 30.0)) == pytest.approx(32_066, abs=1.0)


def test_speed_tags_match_the_code_both_ways() -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    in_doc = set(
        re.findall(r"\\tag\{(SPEED\.[\w.]+)\}", (root / "formulations/speed.md").read_text())
    )
    code = "".join(p.read_text() for p in (root / "milp_uav").rglob("*.py"))
    in_code = set(re.findall(r"\[(SPEED\.[\w.]+)", code)) | set(
        re.findall(r"(SPEED\.[\w.]+)\]", code)
    )
    assert in_doc and in_doc == in_code
