"""Property-based tests over random small scenarios (hypothesis)."""

from __future__ import annotations

import json
from pathlib import Path

import highspy
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from milp_uav.check import check_solution
from milp_uav.models.p4_arc import build_p4_arc_model
from milp_uav.pipeline import route_records
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing import route
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.routing.set_partitioning import solve_set_partitioning
from milp_uav.scenario import Scenario
from milp_uav.solution import ClusterHead, SolutionDocument, Unvisited
from milp_uav.solve import export_model, solve

PROFILE = settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@st.composite
def missions(draw: st.DrawFn) -> tuple[Scenario, np.ndarray]:
    n = draw(st.integers(1, 6))
    side = draw(st.sampled_from([2000.0, 4000.0]))
    sc = Scenario().replace(
        width_m=side,
        height_m=side,
        n_sensors=n,
        deadline_s=draw(st.floats(40.0, 200.0)),
        battery_mah=draw(st.floats(300.0, 3500.0)),
        speed_mps=draw(st.floats(10.0, 30.0)),
        max_uavs=draw(st.one_of(st.none(), st.integers(1, 3))),
    )
    chs = np.array(
        draw(
            st.lists(st.tuples(st.floats(0.0, side), st.floats(0.0, side)), min_size=n, max_size=n)
        )
    )
    return sc, chs


def document(sc: Scenario, chs: np.ndarray, inst, routes) -> SolutionDocument:  # type: ignore[no-untyped-def]
    heads = [ClusterHead(c, float(x), float(y), (c,)) for c, (x, y) in enumerate(chs)]
    served = {j for r in routes for j in r}
    unvisited = [Unvisited(j - 1, "not served") for j in inst.customers if j not in served]
    return SolutionDocument.build(sc, chs.copy(), heads, route_records(inst, routes), unvisited)


@pytest.mark.solver
@PROFILE
@given(missions())
def test_every_method_passes_the_checker_and_nothing_beats_the_milp(mission) -> None:  # type: ignore[no-untyped-def]
    sc, chs = mission
    inst = uav_routing_instance(sc, chs)
    exact = solve_arc_milp(inst)
    assert exact.info.proven_optimal
    sp = solve_set_partitioning(inst)
    assert (sp.value.served, sp.value.vehicles) == (exact.value.served, exact.value.vehicles)
    assert sp.value.cost == pytest.approx(exact.value.cost, rel=1e-6, abs=1e-6)
    for sol in (
        exact,
        sp,
        route(inst, "tabu", solution_limit=30),
        route(inst, "gls", solution_limit=30),
    ):
        assert check_solution(document(sc, chs, inst, sol.routes)) == []
        assert not sol.lex.better_than(exact.lex)


@pytest.mark.solver
@PROFILE
@given(mission=missions())
def test_exported_lp_and_mps_give_the_pyomo_optimum(tmp_path_factory, mission) -> None:  # type: ignore[no-untyped-def]
    sc, chs = mission
    inst = uav_routing_instance(sc, chs)
    model = build_p4_arc_model(inst, objective="fleet", min_served=0)
    info = solve(model)
    folder: Path = tmp_path_factory.mktemp("export")
    for suffix in (".lp", ".mps"):
        path = export_model(model, folder / f"m{suffix}")
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.readModel(str(path))
        h.run()
        assert h.getInfo().objective_function_value == pytest.approx(info.objective, abs=1e-6)


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@PROFILE
@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=5), finite, st.text(max_size=20))
def test_solution_json_round_trips_exactly(points, energy, reason) -> None:  # type: ignore[no-untyped-def]
    sc = Scenario().replace(n_sensors=len(points))
    sensors = np.array(points)
    heads = [ClusterHead(0, points[0][0], points[0][1], tuple(range(len(points))))]
    from milp_uav.solution import RouteRecord

    record = RouteRecord(3, (0,), (points[-1],), (energy / 7,), abs(energy) / 3, energy)
    doc = SolutionDocument.build(sc, sensors, heads, [record], [Unvisited(5, reason)])
    back = SolutionDocument.from_json(doc.to_json())
    assert back == doc
    assert json.loads(back.to_json()) == json.loads(doc.to_json())


@pytest.mark.solver
@pytest.mark.parametrize("method", ["algo1", "kmeans", "hca"])
def test_same_seed_same_clustering(method: str) -> None:
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field

    sc = Scenario().replace(n_sensors=300, width_m=2500.0, height_m=2500.0, capacity=40, seed=11)
    a = cluster(sc, generate_field(sc), method)
    b = cluster(sc, generate_field(sc), method)
    assert np.array_equal(a.ch_positions, b.ch_positions)
    assert np.array_equal(a.assignment, b.assignment)


@pytest.mark.solver
@pytest.mark.parametrize("router", ["tabu", "sa", "gls", "pyvrp"])
def test_same_inputs_and_limits_same_routes(router: str) -> None:
    if router == "pyvrp":
        pytest.importorskip("pyvrp")
    rng = np.random.default_rng(4)
    inst = uav_routing_instance(Scenario(), rng.uniform(500, 4500, size=(15, 2)))
    limits = {"max_iterations": 300} if router == "pyvrp" else {"solution_limit": 80}
    first = route(inst, router, time_limit_s=30.0, **limits)
    second = route(inst, router, time_limit_s=30.0, **limits)
    assert first.routes == second.routes
