"""Staggered departures (P1.d): UAVs wait at the dock to keep d_safe apart, judged by the
independent checker on two UAVs flying almost the same path."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import COLLECT_S, FLY_W, HOVER_W

from milp_uav.check import check_solution, check_trajectories
from milp_uav.departures import stagger_departures
from milp_uav.errors import DocumentError
from milp_uav.scenario import Scenario
from milp_uav.solution import ClusterHead, RouteRecord, SolutionDocument, Unvisited

# CHs 0 and 1 at (800, 460) and (800, 540), 300 m east of the dock (500, 500), 80 m apart.
CHS = np.array([[800.0, 460.0], [800.0, 540.0], [200.0, 505.0], [500.0, 205.0]])
LEG_S = math.hypot(300.0, 40.0) / 30


def twin_routes() -> list[RouteRecord]:
    """UAV 0 to CH 0 and back, UAV 1 to CH 1 and back, both leaving at 0 (times by hand)."""
    return [
        RouteRecord(
            uav,
            (uav,),
            ((float(CHS[uav, 0]), float(CHS[uav, 1])),),
            (LEG_S + COLLECT_S,),
            2 * LEG_S + COLLECT_S,
            FLY_W * 2 * LEG_S + HOVER_W * COLLECT_S,
        )
        for uav in (0, 1)
    ]


def document(
    scenario: Scenario, routes: list[RouteRecord], dropped: tuple[int, ...] = ()
) -> SolutionDocument:
    sensors = np.array(
        [[800, 460], [800, 540], [200, 500], [200, 510], [500, 200], [500, 210]], dtype=float
    )
    heads = tuple(
        ClusterHead(c, float(x), float(y), (2 * c - 2, 2 * c - 1) if c >= 2 else (c,))
        for c, (x, y) in enumerate(CHS)
    )
    unvisited = [Unvisited(c, "not served") for c in (2, 3)]
    unvisited += [Unvisited(c, "separation") for c in dropped]
    return SolutionDocument.build(scenario, sensors, heads, routes, unvisited)


@pytest.fixture()
def close(tiny_scenario: Scenario) -> Scenario:
    return tiny_scenario.replace(safety_distance_m=100.0)


def test_the_twins_leaving_together_break_separation(close: Scenario) -> None:
    assert [v.kind for v in check_solution(document(close, twin_routes()))] == ["separation"]


def test_one_twin_waits_the_least_whole_slots_that_separate_them(close: Scenario) -> None:
    result = stagger_departures(close, CHS, twin_routes())
    routes = list(result.routes)
    waits = sorted(r.departure_s for r in routes)
    assert waits[0] == 0.0 and waits[1] > 0.0 and result.dropped == () and not result.reshaped
    assert check_solution(document(close, routes)) == []
    # waiting changes nothing but the times: same CHs, hover points and energy
    for before, after in zip(twin_routes(), routes, strict=True):
        assert (before.chs, before.hover_points, before.energy_j) == (
            after.chs, after.hover_points, after.energy_j,
        )  # fmt: skip
        wait = after.departure_s
        assert after.return_time_s == pytest.approx(before.return_time_s + wait)
    # one slot less and the checker finds them too close: the wait is the least one
    waiting = next(i for i, r in enumerate(routes) if r.departure_s > 0)
    shorter = dataclasses.replace(
        routes[waiting],
        departure_s=routes[waiting].departure_s - close.data.slot_s,
        completion_times_s=tuple(t - close.data.slot_s for t in routes[waiting].completion_times_s),
        return_time_s=routes[waiting].return_time_s - close.data.slot_s,
    )
    routes[waiting] = shorter
    assert [v.kind for v in check_solution(document(close, routes))] == ["separation"]


def test_without_slack_a_twin_gives_up_its_ch(close: Scenario) -> None:
    """Both collections end at 14.29 s; a 14.35 s deadline leaves no whole slot to wait, and
    a UAV of its own for the CH is the same conflicting route: one CH is given up."""
    tight = close.replace(deadline_s=14.35)
    result = stagger_departures(tight, CHS, twin_routes())
    flying = [r for r in result.routes if r.chs]
    assert len(result.dropped) == 1 and len(flying) == 1 and result.reshaped
    assert "separation (P1.d)" in result.reason and "1 CHs given up" in result.message
    assert check_solution(document(tight, flying, result.dropped)) == []


def test_far_apart_or_without_d_safe_nothing_moves(
    tiny_scenario: Scenario, close: Scenario
) -> None:
    routes = twin_routes()
    assert stagger_departures(tiny_scenario, CHS, routes).routes == tuple(routes)
    far = [dataclasses.replace(routes[0])]  # one UAV alone
    assert stagger_departures(close, CHS, far).routes == tuple(far)


def test_the_checker_times_a_route_from_its_departure(close: Scenario) -> None:
    """A departure the reported times do not include is a misreport; one that pushes the
    collection past the deadline is a deadline violation."""
    late = [dataclasses.replace(r, departure_s=230.0 * r.uav) for r in twin_routes()]
    found = {v.kind for v in check_solution(document(close, late))}
    assert {"report", "deadline", "mission_time"} <= found
    report = check_trajectories(document(close, late))
    assert report.min_separation_m is None  # never airborne together


def test_departures_round_trip_and_are_checked_on_reading(close: Scenario, tmp_path: Path) -> None:
    routes = list(stagger_departures(close, CHS, twin_routes()).routes)
    doc = document(close, routes)
    again = SolutionDocument.from_json(doc.to_json())
    assert again == doc and max(r.departure_s for r in again.routes) > 0
    data = doc.to_dict()
    data["routes"][0]["departure_s"] = -1.0
    with pytest.raises(DocumentError, match=r"routes\[0\].departure_s: must be at least 0"):
        SolutionDocument.from_dict(data)
    old = doc.to_dict()
    old["version"] = 2
    for r in old["routes"]:
        del r["departure_s"]
    assert all(r.departure_s == 0.0 for r in SolutionDocument.from_dict(old).routes)


@pytest.mark.solver
def test_the_pipeline_keeps_d_safe_on_the_default_field() -> None:
    """The default scenario with d_safe = 300 m: every pair of UAVs apart, every CH visited or
    listed with its reason, the checker content."""
    from milp_uav.pipeline import run_pipeline

    scenario = Scenario().replace(safety_distance_m=300.0)
    limits = {"routing_time_limit_s": 2.0, "routing_options": {"solution_limit": 100}}
    doc = run_pipeline(scenario, "algo1", "tabu", **limits).document  # type: ignore[arg-type]
    assert check_solution(doc) == []
    assert any(r.departure_s > 0 for r in doc.routes)
    report = check_trajectories(doc)
    assert report.min_separation_m is not None and report.min_separation_m >= 300.0


@pytest.mark.solver
def test_a_proven_plan_that_loses_chs_to_separation_claims_no_proof() -> None:
    """Set partitioning proves its optimum of P4 (no P1.d); d_safe = 300 m then costs CHs,
    so the document's routing stage is a feasible plan without a bound, not "optimal"."""
    from milp_uav.pipeline import run_pipeline
    from milp_uav.result import SolutionStatus, Termination

    scenario = Scenario().replace(n_sensors=300, deadline_s=60.0, safety_distance_m=300.0)
    result = run_pipeline(scenario, "algo1", "sp", routing_time_limit_s=20.0)
    assert result.routing is not None and result.routing.info.proven_optimal
    info = result.document.solver["routing"]
    given_up = [u for u in result.document.unvisited if u.reason.startswith("separation (P1.d)")]
    assert given_up, "the case needs CHs given up for separation"
    assert (info.termination, info.status, info.best_bound) == (
        Termination.COMPLETED, SolutionStatus.FEASIBLE, None,
    )  # fmt: skip
    assert info.objective == pytest.approx(result.document.totals.energy_j)
    assert check_solution(result.document) == []


# -- several docks --------------------------------------------------------------------


def meeting_routes() -> tuple[np.ndarray, list[RouteRecord]]:
    """UAV 0 of dock 0 (200, 500) and UAV 1 of dock 1 (800, 500) fly to CHs halfway
    between the docks, 40 m apart (500, 480) and (500, 520), and back (times by hand)."""
    chs = np.array([[500.0, 480.0], [500.0, 520.0], [200.0, 805.0], [800.0, 205.0]])
    leg = math.hypot(300.0, 20.0) / 30
    routes = [
        RouteRecord(
            k,
            (k,),
            ((float(chs[k, 0]), float(chs[k, 1])),),
            (leg + COLLECT_S,),
            2 * leg + COLLECT_S,
            FLY_W * 2 * leg + HOVER_W * COLLECT_S,
            dock=k,
        )
        for k in (0, 1)
    ]
    return chs, routes


def two_dock_document_of(
    scenario: Scenario, chs: np.ndarray, routes: tuple[RouteRecord, ...]
) -> SolutionDocument:
    sensors = np.repeat(chs, 2, axis=0)
    heads = tuple(
        ClusterHead(c, float(x), float(y), (2 * c, 2 * c + 1)) for c, (x, y) in enumerate(chs)
    )
    served = {c for r in routes for c in r.chs}
    unvisited = [Unvisited(c, "not served") for c in range(len(chs)) if c not in served]
    return SolutionDocument.build(
        scenario.replace(n_sensors=len(sensors)), sensors, heads, routes, unvisited
    )


def test_uavs_of_two_docks_meeting_halfway_are_staggered(two_dock_scenario: Scenario) -> None:
    """40 m apart while collecting, d_safe = 50 m: one UAV waits, and the checker (which
    exempts a UAV near its own dock only) finds the plan valid."""
    scenario = two_dock_scenario.replace(safety_distance_m=50.0)
    chs, routes = meeting_routes()
    assert "separation" in {
        v.kind for v in check_solution(two_dock_document_of(scenario, chs, tuple(routes)))
    }
    result = stagger_departures(scenario, chs, routes)
    assert result.dropped == () and result.staggered == 1
    assert [r.dock for r in result.routes] == [0, 1]
    assert check_solution(two_dock_document_of(scenario, chs, result.routes)) == []


def test_uavs_of_far_apart_docks_need_no_wait(two_dock_document: SolutionDocument) -> None:
    """The two-dock plan's UAVs stay 600 m apart: d_safe = 100 m keeps every departure at 0,
    where the same CHs flown from one dock would meet at it (exempt there)."""
    scenario = two_dock_document.scenario.replace(safety_distance_m=100.0)
    chs = np.array([[c.x, c.y] for c in two_dock_document.cluster_heads])
    result = stagger_departures(scenario, chs, two_dock_document.routes)
    assert result.routes == two_dock_document.routes


def test_a_ch_given_up_keeps_the_limit_per_dock(two_dock_scenario: Scenario) -> None:
    """No departure within a 15 s deadline separates the meeting UAVs (each needs 14.2 s of
    it, and one would wait some 5 s), so one gives up its CH; a UAV of its own from the same
    dock would meet the other in the same way, so the CH stays unserved; the plan is valid
    with or without one UAV per dock."""
    scenario = two_dock_scenario.replace(safety_distance_m=50.0, deadline_s=15.0)
    chs, routes = meeting_routes()
    for limit in (None, 1):
        sc = scenario if limit is None else scenario.replace(max_uavs_per_dock=limit)
        result = stagger_departures(sc, chs, routes)
        assert len(result.dropped) == 1
        kept = tuple(r for r in result.routes if r.chs)
        assert len(kept) == 1
        doc = two_dock_document_of(sc, chs, kept)
        assert check_solution(doc) == []
