"""Plans from several docks, end to end: valid by the independent checker, and a dock more
never makes the exact plan worse."""

from __future__ import annotations

import re

import numpy as np
import pytest

from milp_uav.check import check_solution
from milp_uav.objective import LexValue
from milp_uav.pipeline import run_pipeline
from milp_uav.planner import BestPlanOptions, best_plan
from milp_uav.problems.uav import uav_multi_depot_instance, uav_routing_instance
from milp_uav.routing import route
from milp_uav.routing.multi_depot import route_from_depots
from milp_uav.scenario import Scenario

SMALL = {"n_sensors": 160, "width_m": 3000.0, "height_m": 1500.0, "capacity": 20, "range_m": 300.0}
TWO_DOCKS = {"field.docks": [[500.0, 750.0], [2500.0, 750.0]]}


@pytest.mark.solver
@pytest.mark.parametrize("router", ["sp", "gls", "greedy"])
def test_a_two_dock_plan_is_valid_and_flies_from_both(router: str) -> None:
    scenario = Scenario().replace(deadline_s=60.0, mission_time_s=120.0, **SMALL, **TWO_DOCKS)
    result = run_pipeline(scenario, "algo1", router, routing_time_limit_s=4)
    doc = result.document
    assert check_solution(doc) == []
    assert {r.dock for r in doc.routes} == {0, 1}
    assert result.depot_routing is not None
    assert doc.totals.chs_visited == result.depot_routing.value.served


@pytest.mark.solver
def test_hover_points_within_range_from_two_docks_are_valid_and_save_energy() -> None:
    """Algorithm 1 (Range) from two docks: each route's hover points optimised from its own
    dock; with an exact router its first round is the plan above the CHs, so the result
    is no worse than that plan (CHs visited, UAVs, then energy)."""
    scenario = Scenario().replace(deadline_s=60.0, mission_time_s=120.0, **SMALL, **TWO_DOCKS)
    above = run_pipeline(scenario, "algo1", "sp", routing_time_limit_s=20)
    ranged = run_pipeline(  # its first of three rounds routes as long as `above`
        scenario.replace(hover_radius_m=30.0), "algo1", "sp", routing_time_limit_s=60
    )
    doc = ranged.document
    assert check_solution(doc) == []  # offsets within 30 m, times and energy from each dock
    assert {r.dock for r in doc.routes} == {0, 1}
    sites = {ch.id: (ch.x, ch.y) for ch in doc.cluster_heads}
    offsets = [
        float(np.hypot(p[0] - sites[c][0], p[1] - sites[c][1]))
        for r in doc.routes
        for c, p in zip(r.chs, r.hover_points, strict=True)
    ]
    assert max(offsets) > 1.0 and max(offsets) <= 30.0 + 1e-6
    a, b = above.document.totals, doc.totals
    assert (-b.chs_visited, b.uavs_used, b.energy_j) <= (
        -a.chs_visited,
        a.uavs_used,
        a.energy_j * (1 + 1e-9),
    )
    assert any("from its route's dock" in note for note in doc.notes)


@pytest.mark.slow
@pytest.mark.solver
@pytest.mark.parametrize("seed", range(10))
def test_hover_points_from_random_docks_are_valid_and_never_worse_than_above(seed: int) -> None:
    """Random fields, 2-3 docks anywhere in the area, a radius of 1-80 m: the plan passes
    the checker, and with an exact router it is no worse than the plan above the CHs."""
    rng = np.random.default_rng(4000 + seed)
    width, height = (float(v) for v in rng.uniform(800.0, 3000.0, size=2))
    docks = [
        [float(rng.uniform(0, width)), float(rng.uniform(0, height))] for _ in range(2 + seed % 2)
    ]
    scenario = Scenario(seed=seed).replace(
        n_sensors=int(rng.integers(20, 80)),
        width_m=width,
        height_m=height,
        capacity=int(rng.integers(4, 20)),
        range_m=float(rng.uniform(150.0, 500.0)),
        deadline_s=float(rng.uniform(30.0, 150.0)),
        mission_time_s=float(rng.uniform(60.0, 300.0)),
        **{"field.docks": docks},
    )
    router = ("sp", "exact", "gls")[seed % 3]
    above = run_pipeline(scenario, "algo1", router, routing_time_limit_s=10)
    ranged = run_pipeline(
        scenario.replace(hover_radius_m=float(rng.uniform(1.0, 80.0))),
        "algo1",
        router,
        routing_time_limit_s=30,  # its first of three rounds routes as long as `above`
    )
    assert check_solution(ranged.document) == []
    if router != "gls":  # a heuristic's two runs may differ
        a, b = above.document.totals, ranged.document.totals
        assert (-b.chs_visited, b.uavs_used, b.energy_j) <= (
            -a.chs_visited,
            a.uavs_used,
            a.energy_j * (1 + 1e-9),
        )


@pytest.mark.solver
def test_at_cover_scale_the_best_plan_from_two_docks_routes_other_covers_too() -> None:
    from milp_uav.planner import OTHER_COVERS

    scenario = Scenario().replace(
        n_sensors=600,
        width_m=3000.0,
        height_m=3000.0,
        seed=5,
        deadline_s=100.0,
        **{"field.docks": [[750.0, 1500.0], [2250.0, 1500.0]]},
    )
    # a work limit: every other cover is routed whatever the machine's speed
    best = best_plan(scenario, BestPlanOptions(work_limit=3, improve=False))
    assert check_solution(best.document) == []
    routing = best.stages[1].line
    assert "exact routing from 2 docks" in routing
    routed = [
        n
        for n in range(1, OTHER_COVERS + 1)
        if f"other cover {n} (local search, not proven) moved towards the nearest dock" in routing
    ]
    assert routed == list(range(1, OTHER_COVERS + 1))
    tried = routing.split(" site sets (")[1].split("); best: ")[0]
    values = [
        (int(uavs), float(kj)) for uavs, kj in re.findall(r"CHs, (\d+) UAVs, ([\d.]+) kJ", tried)
    ]
    kept = (best.document.totals.uavs_used, round(best.document.totals.energy_j / 1e3, 2))
    assert kept == min(values)  # every site set serves every CH here: UAVs, then energy


@pytest.mark.solver
@pytest.mark.parametrize("seed", [2])
def test_the_best_plan_from_two_docks_is_valid(seed: int) -> None:
    scenario = Scenario().replace(seed=seed, deadline_s=60.0, mission_time_s=120.0, **SMALL)
    best = best_plan(scenario.replace(**TWO_DOCKS), BestPlanOptions(budget_s=15.0))
    assert check_solution(best.document) == []
    assert "docks" in best.stages[1].line
    assert best.timings_s["total"] < 15.0 + 10.0


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(4))
def test_a_second_dock_never_makes_the_exact_plan_worse(seed: int) -> None:
    rng = np.random.default_rng(900 + seed)
    chs = rng.uniform(0, 5000, size=(14, 2))
    one = Scenario().replace(deadline_s=80.0, dock_x_m=1500.0, dock_y_m=2500.0)
    two = Scenario().replace(deadline_s=80.0, **{"field.docks": [[1500, 2500], [3500, 2500]]})
    alone = route(uav_routing_instance(one, chs), "exact", time_limit_s=30)
    both = route_from_depots(uav_multi_depot_instance(two, chs), "exact", time_limit_s=30)
    assert alone.info.proven_optimal and both.info.proven_optimal
    value = LexValue.of(both.value.served, both.value.vehicles, both.value.cost)
    assert not alone.lex.better_than(value)
    assert both.value.served >= alone.value.served


def test_jobs_with_one_dock_is_refused_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from milp_uav.cli import EXIT_INPUT, main

    assert main(["run", "--paper", "--jobs", "2", "--set", "n_sensors=50"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--jobs: runs independent dock components" in err


@pytest.mark.solver
def test_separate_dock_components_in_two_processes_give_a_valid_plan(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from milp_uav.cli import EXIT_OK, main

    sets = ["n_sensors=200", "width_m=6000", "height_m=1500", "range_m=300", "capacity=20"]
    sets += ["field.docks=[[500, 750], [5500, 750]]", "deadline_s=40", "mission_time_s=90"]
    argv = ["run", "--clustering", "algo1", "--router", "sp", "--jobs", "2"]
    assert main(argv + [a for s in sets for a in ("--set", s)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "2 depot component(s), 0 coupled" in out
    assert "independent check: valid" in out


@pytest.mark.solver
def test_the_best_plan_hands_its_workers_to_the_dock_routing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``BestPlanOptions.workers`` reaches the routing from several docks (it was taken and
    then dropped), and the plan it gives is valid."""
    import milp_uav.routing.multi_depot as multi_depot

    seen: list[int] = []

    def recorded(*args: object, **kwargs: object) -> object:
        seen.append(int(kwargs.get("workers", 1)))  # type: ignore[call-overload]
        return route_from_depots(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(multi_depot, "route_from_depots", recorded)
    scenario = Scenario().replace(seed=2, deadline_s=60.0, mission_time_s=120.0, **SMALL)
    best = best_plan(scenario.replace(**TWO_DOCKS), BestPlanOptions(budget_s=15.0, workers=2))
    assert seen and all(w == 2 for w in seen)
    assert check_solution(best.document) == []
