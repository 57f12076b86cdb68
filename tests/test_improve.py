"""The route-aware loop: monotone, every plan re-checked, within its budget."""

from __future__ import annotations

import itertools
import time

import pytest

from milp_uav.check import check_solution
from milp_uav.clustering import cluster
from milp_uav.errors import InputError
from milp_uav.field import generate_field
from milp_uav.improve import improve_plan
from milp_uav.pipeline import run_pipeline
from milp_uav.problems.routing import evaluate_routes
from milp_uav.problems.uav import instance_from_clustering
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver


def _small(seed: int) -> Scenario:
    return Scenario().replace(
        n_sensors=80, width_m=2500.0, height_m=2500.0, seed=seed, **{"mission.deadline_s": 60.0}
    )


@pytest.mark.parametrize(
    ("seed", "router"),
    [
        (1, "exact"),
        pytest.param(2, "exact", marks=pytest.mark.slow),  # about 25 s
        (3, "exact"),
        (4, "gls"),
    ],
)
def test_the_loop_never_gets_worse_and_its_plan_is_valid(seed: int, router: str) -> None:
    sc = _small(seed)
    options = {"routing_time_limit_s": 1.0} if router == "gls" else {}
    result = run_pipeline(sc, "algo1-short", router, move_chs="routes", **options)
    assert check_solution(result.document) == []
    history = result.routing.info.details["improvement_history"]
    values = [(-r["sensors_served"], r["uavs"], r["energy_j"]) for r in history]
    assert all(later <= earlier for earlier, later in itertools.pairwise(values))
    # the plan is the last round's, re-evaluated on an instance built afresh
    fresh = evaluate_routes(instance_from_clustering(sc, result.clustering), result.routing.routes)
    assert fresh.feasible
    assert (fresh.served, fresh.vehicles) == (history[-1]["served"], values[-1][1])
    assert fresh.cost == pytest.approx(values[-1][2], rel=1e-9)
    assert result.document.totals.uavs_used <= history[0]["uavs"]
    assert result.clustering.info.details["moved_chs"] in ("routes", "none", "regrouped")


def test_the_loop_improves_a_clustering_made_without_regard_to_the_routes() -> None:
    sc = _small(3)
    field = generate_field(sc)
    plan = improve_plan(sc, field, cluster(sc, field, "algo1-short"), "exact", regroup=False)
    assert plan.history[-1].ranked.better_than(plan.history[0].ranked)
    assert any(r.improved for r in plan.history[1:])
    assert plan.clustering.info.details["moved_chs_count"] > 0


def test_a_loop_that_moves_nothing_says_so_in_its_record() -> None:
    """With no round to run (as when the budget ends before the first), the plan keeps its
    start's sites and its record still says what moved: nothing (the record once lacked
    the key when the start's method did not write it)."""
    sc = _small(1)
    field = generate_field(sc)
    start = cluster(sc, field, "algo1-short")
    assert "moved_chs" not in start.info.details
    plan = improve_plan(sc, field, start, "exact", max_rounds=0)
    assert plan.clustering.info.details["moved_chs"] == "none"
    assert (plan.clustering.ch_positions == start.ch_positions).all()


def test_the_loop_stops_cleanly_at_its_budget() -> None:
    sc = Scenario()  # the paper's field: its first exact routing alone takes seconds
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    began = time.perf_counter()
    plan = improve_plan(sc, field, clustering, "gls", budget_s=1.5)
    assert time.perf_counter() - began < 1.5 + 6.0  # the router stops at its limit
    assert "budget" in plan.stopped
    fresh = evaluate_routes(instance_from_clustering(sc, plan.clustering), plan.solution.routes)
    assert fresh.feasible
    assert not plan.start.better_than(plan.best)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"max_rounds": -1}, "rounds"),
        ({"budget_s": 0.0}, "budget"),
        ({"min_gain": 2.0}, "min_gain"),
    ],
)
def test_bad_loop_options_are_one_line_errors(options: dict[str, float], message: str) -> None:
    sc = _small(1)
    field = generate_field(sc)
    with pytest.raises(InputError, match=message):
        improve_plan(sc, field, cluster(sc, field, "algo1-short"), **options)


def test_the_pipeline_refuses_an_unknown_move_and_loop_options_without_the_loop() -> None:
    with pytest.raises(InputError, match="not understood"):
        run_pipeline(_small(1), move_chs="sideways")
    with pytest.raises(InputError, match=r"apply to .routes. and .dock\+routes. only"):
        run_pipeline(_small(1), move_chs="dock", improve_options={"max_rounds": 2})


def test_moves_along_routes_refuse_several_docks_in_one_line() -> None:
    """The loop measures routes from one dock: with two it refuses before any work."""
    from milp_uav.clustering.route_relocation import check_move_chs, move_along_routes

    sc = _small(1).replace(docks=[[250.0, 500.0], [750.0, 500.0]])
    for move in ("routes", "dock+routes"):
        with pytest.raises(InputError, match="plans from one dock only; the scenario has 2 docks"):
            check_move_chs(move, sc)
    check_move_chs("dock", sc)  # the move towards the (nearest) dock takes several
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    with pytest.raises(InputError, match="improvement loop: plans from one dock only"):
        improve_plan(sc, field, clustering)
    with pytest.raises(InputError, match="along the routes: plans from one dock only"):
        move_along_routes(sc, field, clustering, [[0]])


def test_joining_two_routes_saves_a_uav_where_moving_along_them_cannot() -> None:
    sc = _small(2)
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    joined = improve_plan(sc, field, clustering, "exact", regroup=False)
    alone = improve_plan(sc, field, clustering, "exact", merge=False, regroup=False)
    assert not any("merged" in r.note for r in alone.history)
    assert any(r.improved and "two routes merged" in r.note for r in joined.history)
    assert joined.best.uavs < alone.best.uavs
    fresh = evaluate_routes(instance_from_clustering(sc, joined.clustering), joined.solution.routes)
    assert fresh.feasible and fresh.vehicles == joined.best.uavs


def test_emptying_a_route_into_the_others_saves_a_uav_and_keeps_every_member_in_range() -> None:
    from milp_uav.improve import _Budget, _emptied, _Plan
    from milp_uav.routing.base import RoutingSolution

    sc = _small(2)
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    instance = instance_from_clustering(sc, clustering)
    joined = improve_plan(sc, field, clustering, "exact", max_rounds=0)
    # the same CHs with the first multi-CH route split in two: one UAV too many
    routes = [list(r) for r in joined.solution.routes]
    k = next(i for i, r in enumerate(routes) if len(r) > 1)
    split = [*routes[:k], routes[k][:1], routes[k][1:], *routes[k + 1 :]]
    start = RoutingSolution.of(instance, [tuple(r) for r in split], joined.solution.info)
    assert start.value.feasible and start.value.vehicles == len(routes) + 1
    plan = _Plan(clustering, instance, start)
    found, note = _emptied(sc, field, plan, "exact", {}, _Budget(time.perf_counter(), 60.0, 20.0))
    assert found is not None, note
    assert "emptied" in note
    assert found.solution.value.vehicles <= len(routes)
    fresh = evaluate_routes(instance_from_clustering(sc, found.clustering), found.solution.routes)
    assert fresh.feasible and fresh.served == start.value.served
    from milp_uav.pipeline import plan_result, route_records

    doc = plan_result(
        sc,
        field,
        found.clustering,
        found.instance,
        found.solution,
        route_records(found.instance, found.solution.routes),
        "exact",
    ).document
    assert check_solution(doc) == []  # the members in range of the moved sites, times, energy
    one = _Plan(clustering, instance, RoutingSolution.of(instance, [(1,)], start.info))
    assert _emptied(sc, field, one, "exact", {}, _Budget(time.perf_counter(), 60.0, 20.0)) == (
        None,
        "one route: nothing to empty",
    )
