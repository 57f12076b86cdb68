"""The route-aware loop from several docks, dock by dock: valid, never worse, docks kept."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest

from milp_uav.check import check_solution
from milp_uav.clustering.route_relocation import check_move_chs
from milp_uav.errors import InputError
from milp_uav.pipeline import PipelineResult, run_pipeline
from milp_uav.problems.clustering import Clustering
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver

TWO_DOCKS = {"field.docks": [[500.0, 750.0], [2500.0, 750.0]]}
# 160 sensors on 3 x 1.5 km, about 35 CHs from Algorithm 1, 8 UAVs from two docks
FIELD_160 = {
    "n_sensors": 160,
    "width_m": 3000.0,
    "height_m": 1500.0,
    "capacity": 20,
    "range_m": 300.0,
    "deadline_s": 60.0,
    "mission_time_s": 120.0,
}


def _ranked(result: PipelineResult) -> tuple[int, int, float]:
    doc = result.document
    served = sum(len(ch.members) for ch in doc.cluster_heads if ch.id in _visited(result))
    return (-served, doc.totals.uavs_used, doc.totals.energy_j)


def _visited(result: PipelineResult) -> set[int]:
    return {c for r in result.document.routes for c in r.chs}


def _per_dock(result: PipelineResult) -> Counter[int]:
    return Counter(r.dock for r in result.document.routes)


@pytest.mark.parametrize("seed", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_the_loop_dock_by_dock_is_valid_never_worse_and_flies_no_more_uavs_per_dock(
    seed: int,
) -> None:
    scenario = Scenario().replace(seed=seed, **FIELD_160, **TWO_DOCKS)
    before = run_pipeline(scenario, "algo1", "exact")
    after = run_pipeline(scenario, "algo1", "exact", move_chs="routes")
    assert check_solution(after.document) == []
    assert _ranked(after) <= _ranked(before)
    assert all(n <= _per_dock(before)[d] for d, n in _per_dock(after).items())
    assert any("route-aware loop per dock" in note for note in after.document.notes)
    info = after.clustering.info
    assert info is not None and info.details["moved_chs"] in ("routes", "regrouped")
    if info.details["moved_chs"] == "routes":  # members kept: the CH ids are the start's
        np.testing.assert_array_equal(after.clustering.assignment, before.clustering.assignment)


def test_regrouping_from_two_docks_renumbers_the_chs_and_the_plan_checks() -> None:
    scenario = Scenario().replace(
        n_sensors=30,
        width_m=2000.0,
        height_m=1000.0,
        seed=2,
        capacity=4,
        **{
            "cluster.range_m": 200.0,
            "mission.deadline_s": 30.0,
            "field.docks": [[500.0, 500.0], [1500.0, 500.0]],
        },
    )
    before = run_pipeline(scenario, "algo1-short", "exact")
    after = run_pipeline(scenario, "algo1-short", "exact", move_chs="routes")
    assert check_solution(after.document) == []  # members in range, capacity, times, energy
    info = after.clustering.info
    assert info is not None and info.details["moved_chs"] == "regrouped"
    assert info.best_bound is None and info.details["start_chs"] == before.clustering.n_chs
    assert np.all(after.clustering.assignment >= 0)
    assert _visited(after) == set(range(after.clustering.n_chs))  # every sensor served
    assert after.document.totals.uavs_used < before.document.totals.uavs_used


def test_only_the_loop_dock_by_dock_takes_several_docks() -> None:
    scenario = Scenario().replace(**TWO_DOCKS)
    with pytest.raises(InputError, match="plans from one dock only; the scenario has 2 docks"):
        check_move_chs("routes", scenario)  # as a one-dock step asks
    check_move_chs("routes", scenario, several_docks=True)
    check_move_chs("dock+routes", scenario, several_docks=True)


def test_the_moved_sites_routed_again_from_every_dock_may_change_a_chs_dock() -> None:
    """A joined plan that serves a CH from the far dock: routing again from every dock
    serves it from the near one, a better plan, and says so; a plan the second routing
    cannot better is kept as it was."""
    from milp_uav.improve_docks import DockImprovement, _rerouted
    from milp_uav.problems.uav import uav_multi_depot_instance
    from milp_uav.result import SolutionStatus, SolveInfo, Termination
    from milp_uav.routing.base import MultiDepotSolution

    scenario = Scenario().replace(
        deadline_s=60.0, mission_time_s=120.0, **{"field.docks": [[0.0, 0.0], [1000.0, 0.0]]}
    )
    sites = np.array([[100.0, 100.0], [900.0, 100.0]])
    clustering = Clustering(sites, np.array([0, 1]), "test")
    instance = uav_multi_depot_instance(scenario, sites)
    info = SolveInfo("test", Termination.COMPLETED, SolutionStatus.FEASIBLE)
    far = MultiDepotSolution.of(instance, [(0, (2,)), (0, (3,))], info)  # CH 1 from dock 0
    assert far.value.feasible
    joined = DockImprovement(clustering, instance, far, (), True, "loop")
    again = _rerouted(joined, "sp", 10.0, {})
    docks = {j: d for d, r in again.solution.routes for j in r}
    assert docks[3] == 1 and again.solution.lex.better_than(far.lex)
    moved = sum(1 for j, d in docks.items() if d != 0)
    assert f"{moved} CHs served from another dock" in again.message
    near = dataclasses.replace(joined, solution=again.solution)
    assert _rerouted(near, "sp", 10.0, {}) is near


@pytest.mark.slow
def test_routing_the_moved_sites_again_from_every_dock_is_never_worse() -> None:
    """Docks 1 km apart: after the loops, routing the moved sites again from both docks
    gives a plan no worse in the loop's order than the loops' own, feasible."""
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.improve_docks import depot_plan_value, improve_from_docks
    from milp_uav.problems.uav import field_multi_depot_instance
    from milp_uav.routing.multi_depot import route_from_depots

    scenario = Scenario().replace(
        seed=1, **FIELD_160, **{"field.docks": [[1000.0, 750.0], [2000.0, 750.0]]}
    )
    field = generate_field(scenario)
    clustering = cluster(scenario, field, "algo1")
    instance = field_multi_depot_instance(scenario, field, clustering)
    first = route_from_depots(instance, "exact", time_limit_s=30)
    plans = [
        improve_from_docks(
            scenario, field, clustering, instance, first, "exact", budget_s=40, reroute=again
        )
        for again in (False, True)
    ]
    loops, rerouted = (depot_plan_value(p.clustering, p.solution, 2) for p in plans)
    assert plans[1].solution.value.feasible
    assert not loops.better_than(rerouted)
