"""Algorithm 1 (Range): hover points within a radius, checked on the exact model."""

from __future__ import annotations

import numpy as np
import pytest

from milp_uav.check import check_solution
from milp_uav.physics.collection import collection_time_s
from milp_uav.pipeline import run_pipeline
from milp_uav.routing.hover import evaluate_hover, optimise_route_hover, slot_radii
from milp_uav.scenario import Scenario

RANGE = Scenario().replace(hover_radius_m=150.0)


def test_slot_radii_are_the_largest_offsets_of_each_slot_count() -> None:
    levels = slot_radii(RANGE)
    slots = [s for s, _ in levels]
    radii = [r for _, r in levels]
    assert slots[0] == 42 and slots == sorted(slots) and radii == sorted(radii)
    assert radii[-1] == pytest.approx(150.0)
    for s, r in levels:
        assert float(collection_time_s(r, RANGE)) == pytest.approx(s * 0.1)


@pytest.mark.solver
def test_optimised_hover_points_save_energy_within_the_radius() -> None:
    chs = np.array([[3500.0, 2500.0], [3600.0, 3300.0], [2900.0, 3400.0]])
    above = evaluate_hover(RANGE, chs, chs.copy())
    plan = optimise_route_hover(RANGE, chs)
    assert plan.feasible and plan.energy_j < above.energy_j
    assert np.all(np.linalg.norm(plan.points - chs, axis=1) <= 150.0 + 1e-6)
    assert np.all(plan.completion_s <= RANGE.mission.deadline_s)
    # with radius 0 nothing moves
    still = optimise_route_hover(Scenario(), chs)
    assert np.array_equal(still.points, chs)


@pytest.mark.solver
def test_a_tight_deadline_is_kept_when_hovering_away() -> None:
    """Far CHs near the deadline: moving away lengthens uploads; deadlines must still hold."""
    sc = RANGE.replace(deadline_s=80.0)
    chs = np.array([[4400.0, 2500.0], [4400.0, 2700.0]])
    plan = optimise_route_hover(sc, chs)
    assert plan.feasible and np.all(plan.completion_s <= 80.0 + 1e-7)


@pytest.mark.solver
def test_range_pipeline_passes_the_checker() -> None:
    sc = RANGE.replace(n_sensors=300, width_m=3000.0, height_m=3000.0, capacity=40)
    limits = {"routing_time_limit_s": 5.0, "routing_options": {"solution_limit": 100}}
    result = run_pipeline(sc, "algo1", "tabu", **limits)  # type: ignore[arg-type]
    doc = result.document
    assert check_solution(doc) == []
    offsets = [
        np.hypot(p[0] - doc.cluster_heads[c].x, p[1] - doc.cluster_heads[c].y)
        for r in doc.routes
        for c, p in zip(r.chs, r.hover_points, strict=True)
    ]
    assert max(offsets) > 1.0  # some hover point moved
    above = run_pipeline(sc.replace(hover_radius_m=0.0), "algo1", "tabu", **limits)  # type: ignore[arg-type]
    key = (-doc.totals.chs_visited, doc.totals.uavs_used, doc.totals.energy_j)
    base = (
        -above.document.totals.chs_visited,
        above.document.totals.uavs_used,
        above.document.totals.energy_j,
    )
    assert key <= base


@pytest.mark.solver
def test_the_time_limit_bounds_every_round_together() -> None:
    """Algorithm 1 (Range) re-routes several times: the routing stage's time limit bounds all
    rounds and their cone programs together, not each round (a field where each round's exact
    routing needs its whole limit)."""
    import time

    scenario = Scenario().replace(
        n_sensors=26, width_m=427.1, height_m=2024.1, dock_x_m=150.8, dock_y_m=987.6,
        range_m=415.8, capacity=2, deadline_s=147.1, mission_time_s=287.1,
        battery_mah=1718.8, reserve_mah=472.6, speed_mps=18.32, max_speed_mps=34.45,
        altitude_m=158.2, hover_radius_m=78.0, packets_per_ch=110558, max_uavs=4,
    )  # fmt: skip
    began = time.perf_counter()
    result = run_pipeline(scenario, "hca", "sp", routing_time_limit_s=4.0)
    assert time.perf_counter() - began - result.timings_s["clustering"] < 4.0 + 3.0
    assert check_solution(result.document) == []


@pytest.mark.solver
def test_a_route_found_through_offset_points_keeps_a_feasible_plan_when_time_runs_out() -> None:
    """A re-routing round routes through the previous round's hover points; when no time is
    left to optimise, the plan must be the route's own (feasible), not the points above the
    CHs, which here miss the mission time (a far CH, 100 m nearer the dock saves 6 s)."""
    import time

    chs = np.array([[4000.0, 2500.0]])
    offset = chs - np.array([[100.0, 0.0]])
    sc = RANGE.replace(mission_time_s=100.0)
    assert not evaluate_hover(sc, chs, chs.copy()).feasible
    assert evaluate_hover(sc, chs, offset).feasible
    plan = optimise_route_hover(sc, chs, start=offset, deadline=time.perf_counter() - 1.0)
    assert plan.feasible and np.array_equal(plan.points, offset)
    searched = optimise_route_hover(sc, chs, start=offset)
    assert searched.feasible and searched.energy_j <= plan.energy_j
