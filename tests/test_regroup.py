"""Regrouping two routes in the route-aware loop: their sensors re-planned by the joint model."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import COLLECT_S, FLY_W, HOVER_W

from milp_uav.check import check_solution
from milp_uav.clustering import cluster
from milp_uav.errors import InputError
from milp_uav.field import SensorField, generate_field
from milp_uav.improve import _Budget, _Plan, _regrouped, improve_plan, plan_value
from milp_uav.joint import joint_optimum
from milp_uav.pipeline import plan_result, route_records
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.routing import evaluate_routes
from milp_uav.problems.uav import field_routing_instance
from milp_uav.routing.base import RoutingSolution
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver


def _tiny(seed: int, n: int = 8, capacity: int = 3) -> Scenario:
    return Scenario().replace(
        n_sensors=n,
        width_m=800.0,
        height_m=800.0,
        seed=seed,
        capacity=capacity,
        **{"cluster.range_m": 200.0, "mission.deadline_s": 30.0},
    )


def _checked(sc: Scenario, field: SensorField, plan: _Plan) -> list[str]:
    records = route_records(plan.instance, plan.solution.routes)
    doc = plan_result(
        sc, field, plan.clustering, plan.instance, plan.solution, records, "exact"
    ).document
    return check_solution(doc)


def _two_sensor_plan() -> tuple[Scenario, SensorField, _Plan]:
    """Two sensors 300 m apart, each its own CH above it, each flown by its own UAV."""
    sc = _tiny(1, n=2, capacity=2)
    dock = np.asarray(sc.field.dock)
    sensors = dock + np.array([[100.0, 250.0], [400.0, 250.0]])
    field = SensorField(sensors, sc.field.width_m, sc.field.height_m, sc.field.dock, source="test")
    clustering = Clustering(sensors.copy(), np.array([0, 1]), "by hand", _info())
    instance = field_routing_instance(sc, field, clustering)
    routes = RoutingSolution.of(instance, [(1,), (2,)], _info())
    assert routes.value.feasible and routes.value.vehicles == 2
    return sc, field, _Plan(clustering, instance, routes)


def _info():  # type: ignore[no-untyped-def]
    from milp_uav.result import SolutionStatus, SolveInfo, Termination

    return SolveInfo("by hand", Termination.COMPLETED, SolutionStatus.FEASIBLE)


def test_two_one_sensor_routes_regroup_into_one_uav_over_one_site_in_range_of_both() -> None:
    sc, field, plan = _two_sensor_plan()
    clock = _Budget(time.perf_counter(), 60.0, 20.0)
    found, note = _regrouped(sc, field, plan, "exact", {}, clock, 1e-6)
    assert found is not None, note
    assert note.startswith("routes 0 and 1 regrouped")
    assert found.clustering.n_chs == 1 and found.solution.value.vehicles == 1
    assert list(found.clustering.assignment) == [0, 0]
    site = found.clustering.ch_positions[0]
    assert np.all(np.linalg.norm(field.sensors - site, axis=1) <= sc.cluster.range_m + 1e-9)
    # one leg out, one back, one collection: by hand
    leg = float(np.linalg.norm(site - np.asarray(sc.field.dock))) / sc.uav.speed_mps
    assert found.solution.value.cost == pytest.approx(2 * leg * FLY_W + COLLECT_S * HOVER_W)
    assert found.solution.value.cost < plan.solution.value.cost
    assert _checked(sc, field, found) == []


def test_regrouping_is_skipped_where_the_joint_model_does_not_apply() -> None:
    sc, field, plan = _two_sensor_plan()
    clock = _Budget(time.perf_counter(), 60.0, 20.0)
    packets = SensorField(
        field.sensors, field.width_m, field.height_m, field.docks, packets=np.array([1, 2])
    )
    found, note = _regrouped(sc, packets, plan, "exact", {}, clock, 1e-6)
    assert found is None and "per-sensor packets or deadlines" in note
    for bad, match in (
        (packets, "per-sensor packets or deadlines"),
        (
            SensorField(
                field.sensors,
                field.width_m,
                field.height_m,
                field.docks,
                deadlines_s=np.array([20.0, 30.0]),
            ),
            "per-sensor packets or deadlines",
        ),
        (
            SensorField(
                field.sensors, field.width_m, field.height_m, ((100.0, 100.0), (700.0, 700.0))
            ),
            "one dock only; the field has 2",
        ),
    ):
        with pytest.raises(InputError, match=match):
            joint_optimum(sc, bad, field.sensors.copy())


def test_pairs_holding_too_many_sensors_are_not_tried(monkeypatch: pytest.MonkeyPatch) -> None:
    import milp_uav.improve as improve

    sc, field, plan = _two_sensor_plan()
    monkeypatch.setattr(improve, "REGROUP_MAX_SENSORS", 1)
    clock = _Budget(time.perf_counter(), 60.0, 20.0)
    assert _regrouped(sc, field, plan, "exact", {}, clock, 1e-6) == (
        None,
        "no two routes hold at most 1 sensors: not regrouped",
    )


@pytest.mark.parametrize(
    "seed",
    [1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow), 4],
)
def test_the_loop_with_regrouping_is_never_worse_than_without_and_its_record_says_so(
    seed: int,
) -> None:
    """Regrouping runs only in a round where nothing else improved, so the loop without it
    stops at a plan the loop with it can only improve; every plan checked afresh."""
    sc = _tiny(seed)
    field = generate_field(sc)
    start = cluster(sc, field, "algo1-short")
    without = improve_plan(sc, field, start, "exact", regroup=False)
    with_it = improve_plan(sc, field, start, "exact")
    value = plan_value(with_it.clustering, with_it.solution)
    assert not plan_value(without.clustering, without.solution).better_than(value)
    for plan in (without, with_it):
        fresh = evaluate_routes(
            field_routing_instance(sc, field, plan.clustering), plan.solution.routes
        )
        assert fresh.feasible and fresh.served == plan.clustering.n_chs  # every sensor served
        assert _checked(sc, field, _Plan(plan.clustering, plan.instance, plan.solution)) == []
    info = with_it.clustering.info
    assert info is not None
    if with_it.clustering.n_chs != start.n_chs or not np.array_equal(
        with_it.clustering.assignment, start.assignment
    ):
        assert info.details["moved_chs"] == "regrouped"
        assert info.best_bound is None and info.status.value == "feasible"
        assert info.details["start_chs"] == start.n_chs
        assert any("regrouped" in r.note and r.improved for r in with_it.history)
    else:
        assert info.details["moved_chs"] in ("routes", "none")
