"""The independent checker accepts the hand-built solution and catches every kind of fault."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import COLLECT_S, FLY_W, HOVER_W
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from milp_uav import check
from milp_uav.check import check_solution, check_trajectories, route_timing
from milp_uav.errors import DocumentError
from milp_uav.field import generate_field
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario
from milp_uav.solution import (
    ClusterHead,
    FieldOrigin,
    RouteRecord,
    SolutionDocument,
    Unvisited,
    field_sha256,
)


def kinds(doc: SolutionDocument) -> set[str]:
    return {v.kind for v in check_solution(doc)}


def with_scenario(doc: SolutionDocument, **changes: object) -> SolutionDocument:
    return replace(doc, scenario=doc.scenario.replace(**changes))


def rebuilt(doc: SolutionDocument, **parts: object) -> SolutionDocument:
    """The document with some parts replaced and its totals summed again."""
    fields = {
        "routes": doc.routes,
        "unvisited": doc.unvisited,
        "cluster_heads": doc.cluster_heads,
        "sensors": doc.sensors,
        **parts,
    }
    return SolutionDocument.build(
        doc.scenario,
        fields["sensors"],
        fields["cluster_heads"],  # type: ignore[arg-type]
        fields["routes"],
        fields["unvisited"],
    )  # type: ignore[arg-type]


def test_hand_built_solution_is_valid(tiny_document: SolutionDocument) -> None:
    assert check_solution(tiny_document) == []


def test_recomputed_timeline_matches_the_hand_numbers(tiny_document: SolutionDocument) -> None:
    t = route_timing(tiny_document, 0)
    assert t.stops[0].arrival_s == pytest.approx(10.0)
    assert t.stops[0].collection_s == pytest.approx(COLLECT_S)
    assert t.stops[1].arrival_s == pytest.approx(14.2 + 300 * np.sqrt(2) / 30)
    assert t.energy_j == pytest.approx(FLY_W * (20 + 10 * np.sqrt(2)) + HOVER_W * 8.4)


def test_sensor_out_of_range(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, range_m=60.0)  # sensor 0 is 50 m, sensor 3 ~71 m away
    found = [v for v in check_solution(doc) if v.kind == "range"]
    assert [v.where for v in found] == ["CH 1, sensor 3"]
    assert found[0].quantity == pytest.approx(np.hypot(50, 50))
    assert found[0].limit == 60.0


def test_capacity(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, capacity=1)
    assert {v.where for v in check_solution(doc) if v.kind == "capacity"} == {
        "CH 0",
        "CH 1",
        "CH 2",
    }


def test_unassigned_duplicated_and_missing_sensors(tiny_document: SolutionDocument) -> None:
    heads = list(tiny_document.cluster_heads)
    heads[0] = replace(heads[0], members=(0,))  # sensor 1 left out
    heads[1] = replace(heads[1], members=(2, 3, 0, 99))  # sensor 0 twice, 99 does not exist
    doc = rebuilt(tiny_document, cluster_heads=tuple(heads))
    messages = [str(v) for v in check_solution(doc)]
    assert any("1 sensors are assigned to no CH: 1" in m for m in messages)
    assert any("sensor 0: assigned to 2 CHs" in m for m in messages)
    assert any("member sensor 99 does not exist" in m for m in messages)


def test_deadline(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, deadline_s=20.0)
    found = [v for v in check_solution(doc) if v.kind == "deadline"]
    assert [v.where for v in found] == ["route 0 (UAV 0), stop 1 (CH 1)"]
    assert found[0].quantity == pytest.approx(14.2 + 10 * np.sqrt(2) + 4.2)


def test_mission_time(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, mission_time_s=30.0)
    assert [v.where for v in check_solution(doc) if v.kind == "mission_time"] == ["route 0 (UAV 0)"]


def test_battery(tiny_document: SolutionDocument) -> None:
    # a reserve that leaves 9 kJ usable: route 0 needs about 13.5 kJ, route 1 about 7.8 kJ
    doc = with_scenario(tiny_document, battery_mah=1000.0, reserve_mah=1000.0 - 9000 / (3.6 * 11.1))
    found = [v for v in check_solution(doc) if v.kind == "battery"]
    assert found and all(v.where.startswith("route 0") for v in found)
    assert all(v.limit == pytest.approx(9000.0) for v in found)


def test_reported_numbers_must_match(tiny_document: SolutionDocument) -> None:
    r0 = tiny_document.routes[0]
    wrong = replace(
        r0,
        energy_j=r0.energy_j * 0.99,
        return_time_s=r0.return_time_s + 1,
        completion_times_s=(r0.completion_times_s[0] - 1, r0.completion_times_s[1]),
    )
    doc = replace(tiny_document, routes=(wrong, tiny_document.routes[1]))
    messages = [str(v) for v in check_solution(doc) if v.kind == "report"]
    assert any("reported energy" in m for m in messages)
    assert any("reported return time" in m for m in messages)
    assert any("reported completion" in m for m in messages)
    assert not any("total" in m for m in messages)  # the totals still hold the true energy


def test_totals_must_match(tiny_document: SolutionDocument) -> None:
    totals = replace(
        tiny_document.totals,
        uavs_used=1,
        chs_visited=2,
        energy_j=tiny_document.totals.energy_j - 1.0,
    )
    doc = replace(tiny_document, totals=totals)
    messages = [str(v) for v in check_solution(doc)]
    assert any("reported total energy" in m for m in messages)
    assert any("reported 1 UAVs used" in m for m in messages)
    assert any("reported 2 CHs visited" in m for m in messages)


def test_ch_visited_twice(tiny_document: SolutionDocument) -> None:
    extra = RouteRecord(2, (2,), ((200.0, 500.0),), (14.2,), 24.2, tiny_document.routes[1].energy_j)
    doc = rebuilt(tiny_document, routes=(*tiny_document.routes, extra))
    assert [v.where for v in check_solution(doc) if v.kind == "visit"] == ["CH 2"]


def test_hover_away_from_the_ch(tiny_document: SolutionDocument) -> None:
    r1 = tiny_document.routes[1]
    moved = replace(r1, hover_points=((230.0, 500.0),))
    doc = replace(tiny_document, routes=(tiny_document.routes[0], moved))
    assert "hover" in kinds(doc)
    allowed = with_scenario(doc, hover_radius_m=50.0)
    assert "hover" not in kinds(allowed)
    assert "report" in kinds(allowed)  # times and energy changed with the hover point


def test_unvisited_bookkeeping(tiny_document: SolutionDocument) -> None:
    only_first = rebuilt(tiny_document, routes=(tiny_document.routes[0],))
    assert any("neither visited nor listed" in str(v) for v in check_solution(only_first))
    listed = rebuilt(
        tiny_document, routes=(tiny_document.routes[0],), unvisited=(Unvisited(2, "battery"),)
    )
    assert check_solution(listed) == []
    wrong = rebuilt(tiny_document, unvisited=(Unvisited(0, "deadline"), Unvisited(9, "x")))
    messages = [str(v) for v in check_solution(wrong)]
    assert any("CH 0: listed as unvisited but is visited" in m for m in messages)
    assert any("CH 9: listed as unvisited but does not exist" in m for m in messages)


def test_fleet_limit_and_unknown_chs(tiny_document: SolutionDocument) -> None:
    assert "fleet" in kinds(with_scenario(tiny_document, max_uavs=1))
    ghost = RouteRecord(5, (42,), ((0.0, 0.0),), (1.0,), 2.0, 1.0)
    doc = rebuilt(tiny_document, routes=(*tiny_document.routes, ghost))
    assert any("CHs that do not exist: [42]" in str(v) for v in check_solution(doc))


def test_sensors_and_chs_outside_the_area(tiny_document: SolutionDocument) -> None:
    sensors = tiny_document.sensors.copy()
    sensors[4] = [-5.0, 450.0]
    heads = list(tiny_document.cluster_heads)
    doc = rebuilt(tiny_document, sensors=sensors)
    assert any(v.where == "sensor 4" for v in check_solution(doc))
    heads[2] = ClusterHead(2, 200.0, 1200.0, (4, 5))
    doc = rebuilt(tiny_document, cluster_heads=tuple(heads))
    assert any("CH 2: at (200, 1200) lies outside" in str(v) for v in check_solution(doc))


# -- P1.d and P1.e on the time-slotted trajectories -------------------------------------


def twin_document(tiny_scenario: Scenario, half_gap_m: float = 40.0) -> SolutionDocument:
    """Two UAVs fly from the dock (500, 500) to two CHs 300 m east, 2 x half_gap_m apart
    (at (800, 500 -/+ half_gap_m)), collect above them and fly back; every number by hand."""
    sensors = np.array(
        [[800, 500 - half_gap_m], [800, 500 + half_gap_m], [200, 500], [200, 510], [500, 200],
         [500, 210]], dtype=float,
    )  # fmt: skip
    heads = (
        ClusterHead(0, 800.0, 500.0 - half_gap_m, (0,)),
        ClusterHead(1, 800.0, 500.0 + half_gap_m, (1,)),
        ClusterHead(2, 200.0, 505.0, (2, 3)),
        ClusterHead(3, 500.0, 205.0, (4, 5)),
    )
    leg = math.hypot(300.0, half_gap_m) / 30
    routes = [
        RouteRecord(
            uav,
            (uav,),
            ((800.0, 500.0 + sign * half_gap_m),),
            (leg + COLLECT_S,),
            2 * leg + COLLECT_S,
            FLY_W * 2 * leg + HOVER_W * COLLECT_S,
        )
        for uav, sign in ((0, -1), (1, 1))
    ]
    unvisited = (Unvisited(2, "not served"), Unvisited(3, "not served"))
    return SolutionDocument.build(tiny_scenario, sensors, heads, routes, unvisited)


def test_twin_document_is_valid_without_a_safety_distance(tiny_scenario: Scenario) -> None:
    assert check_solution(twin_document(tiny_scenario)) == []


def test_separation_is_part_of_the_check(tiny_scenario: Scenario) -> None:
    """d_safe = 100 m: the UAVs fly out and back along rays 2 x 40 m apart at 300 m, so at r m
    from the dock they are 2 r 40 / sqrt(300^2 + 40^2) m apart. Beyond 100 m, r is least at
    slot 34 going out (102 m) and at slot 210 coming back (30 m/s x (24.376 - 21.0) s)."""
    doc = with_scenario(twin_document(tiny_scenario), safety_distance_m=100.0)
    found = check_solution(doc)
    assert [v.kind for v in found] == ["separation"]
    assert found[0].where == "UAVs 0 and 1, slot 210"
    back = 2 * math.hypot(300, 40) / 30 + COLLECT_S
    r = 30 * (back - 21.0)
    assert 100 < r < 102
    assert found[0].quantity == pytest.approx(2 * r * 40 / math.hypot(300, 40))
    assert found[0].limit == 100.0
    # CHs 2 x 400 m apart: at 300 m out they are more than 100 m apart once 100 m out
    far = with_scenario(twin_document(tiny_scenario, half_gap_m=200.0), safety_distance_m=100.0)
    assert check_solution(far) == []


def test_speed_per_slot_is_part_of_the_check(tiny_document: SolutionDocument) -> None:
    """A scenario whose v_max is below the cruise speed (refused by the scenario's own
    validation, forced here) breaks P1.e at every flying slot."""
    uav = copy.copy(tiny_document.scenario.uav)
    object.__setattr__(uav, "max_speed_mps", 20.0)
    scenario = copy.copy(tiny_document.scenario)
    object.__setattr__(scenario, "uav", uav)
    found = [v for v in check_solution(replace(tiny_document, scenario=scenario))]
    assert {v.kind for v in found} == {"speed"}
    assert {v.where.split(",")[0] for v in found} == {"route 0 (UAV 0)", "route 1 (UAV 1)"}
    assert all(v.quantity == pytest.approx(3.0) and v.limit == pytest.approx(2.0) for v in found)


def test_trajectories_in_chunks_equal_all_at_once(
    tiny_scenario: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    doc = with_scenario(twin_document(tiny_scenario), safety_distance_m=100.0)
    whole = check_trajectories(doc)
    monkeypatch.setattr(check, "_CHUNK_SAMPLES", 7)
    assert check_trajectories(doc) == whole


def test_an_endless_mission_is_refused_not_sampled(tiny_document: SolutionDocument) -> None:
    """At 1e-6 m/s the tiny routes last 1e9 s: 1e10 slots are not sampled, and the
    document is not declared valid."""
    doc = with_scenario(tiny_document, speed_mps=1e-6, max_speed_mps=1e-6)
    report = check_trajectories(doc)
    assert [v.kind for v in report.violations] == ["trajectory"]
    assert "not checked" in report.violations[0].message
    assert "trajectory" in kinds(doc)


def test_run_keeps_d_safe_and_check_exits_1_without_the_departures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 13's reproducer (d_safe = 1000 m): `run` staggers the departures (and gives up
    the CHs no departure separates) and exits 0; the same routes all leaving at 0 make
    `check` exit 1 on P1.d."""
    import json

    from milp_uav.cli import EXIT_OK, EXIT_VIOLATIONS, main

    out = tmp_path / "out.json"
    sets = ["--set", "uav.safety_distance_m=1000", "--set", "field.n_sensors=300"]
    assert main(["run", "--paper", *sets, "--json", str(out)]) == EXIT_OK
    assert "independent check: valid" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert any(r["departure_s"] > 0 for r in data["routes"])
    for r in data["routes"]:
        wait = r["departure_s"]
        r["departure_s"] = 0.0
        r["completion_times_s"] = [t - wait for t in r["completion_times_s"]]
        r["return_time_s"] -= wait
    together = tmp_path / "together.json"
    together.write_text(json.dumps(data))
    assert main(["check", str(together)]) == EXIT_VIOLATIONS
    assert "(P1.d)" in capsys.readouterr().out


# -- the routing stage ----------------------------------------------------------------


def routed(doc: SolutionDocument, status: SolutionStatus, **parts: object) -> SolutionDocument:
    termination = Termination.OPTIMAL if status is SolutionStatus.OPTIMAL else Termination.COMPLETED
    info = SolveInfo("test", termination, status)
    return replace(rebuilt(doc, **parts), solver={"routing": info})


def test_a_routing_stage_without_routes_is_rejected(tiny_document: SolutionDocument) -> None:
    """Routes and unvisited list deleted, the routing stage kept: rejected."""
    gone = routed(tiny_document, SolutionStatus.FEASIBLE, routes=(), unvisited=())
    messages = [str(v) for v in check_solution(gone)]
    assert any("3 CHs neither visited nor listed as unvisited: 0, 1, 2" in m for m in messages)
    assert any("claims a solution but holds no routes" in m for m in messages)
    listed = tuple(Unvisited(c, "deadline: cannot be reached in time") for c in (0, 1, 2))
    excuses = routed(tiny_document, SolutionStatus.FEASIBLE, routes=(), unvisited=listed)
    assert [v.kind for v in check_solution(excuses)] == ["stage"]


def test_no_routes_is_right_when_no_ch_can_be_served(tiny_document: SolutionDocument) -> None:
    """With a 5 s deadline no CH 300 m away (10 s of flight) can be served: no routes is valid."""
    listed = tuple(Unvisited(c, "deadline: cannot be reached in time") for c in (0, 1, 2))
    doc = routed(
        with_scenario(tiny_document, deadline_s=5.0),
        SolutionStatus.FEASIBLE,
        routes=(),
        unvisited=listed,
    )
    assert check_solution(doc) == []


def test_a_stage_without_a_solution_holds_no_routes(tiny_document: SolutionDocument) -> None:
    doc = routed(tiny_document, SolutionStatus.NONE)
    assert [str(v) for v in check_solution(doc)] == [
        "[stage] solver.routing (test: completed, none): holds no solution, "
        "yet the document has 2 routes"
    ]


def test_a_claimed_optimum_serves_every_ch_a_spare_uav_could(
    tiny_document: SolutionDocument,
) -> None:
    """CH 2 is left out while a second UAV could serve it alone: not an optimum of P4
    (most CHs first); a heuristic's feasible result may leave it, and so may an optimum
    under a fleet limit of 1."""
    left = (Unvisited(2, "not served"),)
    one_route = (tiny_document.routes[0],)
    optimum = routed(tiny_document, SolutionStatus.OPTIMAL, routes=one_route, unvisited=left)
    assert [v.kind for v in check_solution(optimum)] == ["stage"]
    heuristic = routed(tiny_document, SolutionStatus.FEASIBLE, routes=one_route, unvisited=left)
    assert check_solution(heuristic) == []
    assert check_solution(with_scenario(optimum, max_uavs=1)) == []


# -- the field ------------------------------------------------------------------------


@pytest.fixture()
def generated_document(tiny_scenario: Scenario) -> SolutionDocument:
    """The tiny scenario's generated field, each sensor its own CH (no routing)."""
    sensors = generate_field(tiny_scenario).sensors
    heads = [ClusterHead(i, float(x), float(y), (i,)) for i, (x, y) in enumerate(sensors)]
    return SolutionDocument.build(tiny_scenario, sensors, heads)


def test_a_generated_field_says_so_and_is_regenerated(
    generated_document: SolutionDocument,
) -> None:
    assert generated_document.origin.source == "generated"
    assert check_solution(generated_document) == []
    moved = generated_document.sensors.copy()
    moved[3, 0] = np.nextafter(moved[3, 0], 0.0)  # one ulp
    messages = [str(v) for v in check_solution(replace(generated_document, sensors=moved))]
    assert any("do not have the recorded hash" in m for m in messages)
    assert any("1 sensors differ from the field generated from seed 1" in m for m in messages)


def test_a_substituted_field_is_caught_even_with_its_hash(
    generated_document: SolutionDocument,
) -> None:
    """Another seed's field, hash updated to match: the regeneration still tells."""
    other = generate_field(generated_document.scenario.replace(seed=2)).sensors
    heads = [ClusterHead(i, float(x), float(y), (i,)) for i, (x, y) in enumerate(other)]
    forged = replace(
        generated_document,
        sensors=other,
        cluster_heads=tuple(heads),
        field_origin=FieldOrigin("generated", field_sha256(other, generated_document.dock)),
    )
    messages = [str(v) for v in check_solution(forged)]
    assert any("6 sensors differ from the field generated from seed 1" in m for m in messages)


def test_a_given_field_carries_a_hash_that_is_verified(tiny_document: SolutionDocument) -> None:
    assert tiny_document.origin.source == "given"
    assert tiny_document.origin.sha256 == field_sha256(tiny_document.sensors, tiny_document.dock)
    moved = tiny_document.sensors.copy()
    moved[4] = [210.0, 450.0]  # still within range of its CH
    assert [v.where for v in check_solution(replace(tiny_document, sensors=moved))] == [
        "field.sha256"
    ]


def test_the_dock_must_be_the_scenarios_exactly(tiny_document: SolutionDocument) -> None:
    doc = replace(tiny_document, docks=((500.0, 500.0 + 1e-7),))
    assert {v.where for v in check_solution(doc) if v.kind == "field"} == {"dock", "field.sha256"}


# -- hand edits -----------------------------------------------------------------------


def test_a_phantom_ch_without_members_is_rejected(tiny_document: SolutionDocument) -> None:
    """A CH with no sensors, visited to inflate the CHs visited and the data collected."""
    phantom = ClusterHead(3, 500.0, 200.0, ())
    trip = RouteRecord(
        2, (3,), ((500.0, 200.0),), (10 + COLLECT_S,), 20 + COLLECT_S,
        FLY_W * 20 + HOVER_W * COLLECT_S,
    )  # fmt: skip
    doc = rebuilt(
        tiny_document,
        cluster_heads=(*tiny_document.cluster_heads, phantom),
        routes=(*tiny_document.routes, trip),
    )
    assert [str(v) for v in check_solution(doc)] == ["[cluster] CH 3: has no member sensors"]


def test_hostile_numbers_do_not_crash_the_checker(tiny_document: SolutionDocument) -> None:
    """A hover point 1e300 m away: infinite upload time, reported as violations."""
    r1 = tiny_document.routes[1]
    far = replace(r1, hover_points=((1e300, 1e300),))
    doc = replace(tiny_document, routes=(tiny_document.routes[0], far))
    assert {"hover", "deadline", "trajectory"} <= kinds(doc)


def test_the_stage_objective_and_bound_against_the_routes(tiny_document: SolutionDocument) -> None:
    """Hover points above the CHs: the routing objective is the routes' energy, and a lower
    bound cannot exceed it."""
    energy = FLY_W * (40 + 10 * math.sqrt(2)) + HOVER_W * 3 * COLLECT_S

    def claiming(objective: float, bound: float | None) -> SolutionDocument:
        info = SolveInfo("test", Termination.TIME_LIMIT, SolutionStatus.FEASIBLE, objective, bound)
        return replace(tiny_document, solver={"routing": info})

    assert check_solution(claiming(energy, energy * 0.9)) == []
    assert [v.quantity for v in check_solution(claiming(energy * 0.8, None))] == [
        pytest.approx(energy * 0.8)
    ]
    found = check_solution(claiming(energy, energy * 1.01))
    assert [v.kind for v in found] == ["stage"] and "lower bound" in found[0].message
    ranged = with_scenario(claiming(energy * 0.8, energy * 1.01), hover_radius_m=50.0)
    assert check_solution(ranged) == []  # the router's record is for its own hover points


EXTREMES = [5e-324, 1e-300, 1e-9, 0.0, 1.0, 1e9, 1e300, 1.7e308, 10**400]
NUMERIC_KEYS = [
    (group, key)
    for group, values in Scenario().to_dict().items()
    if isinstance(values, dict)
    for key, value in values.items()
    if isinstance(value, int | float) and not isinstance(value, bool)
]


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    edits=st.lists(
        st.tuples(st.sampled_from(NUMERIC_KEYS), st.sampled_from(EXTREMES)), min_size=1, max_size=3
    ),
    hover=st.sampled_from([None, (1e300, 1e300), (-1e300, 5.0), (500.0, 500.0)]),
)
def test_the_checker_never_raises_on_a_readable_document(
    tiny_document: SolutionDocument, edits: list[tuple[tuple[str, str], float]], hover: object
) -> None:
    """Extreme scenario values and hover points: a one-line reading error, or a list of
    violations; never an exception from the checker."""
    data = tiny_document.to_dict()
    for (group, key), value in edits:
        data["scenario"][group][key] = value
    if hover is not None:
        data["routes"][1]["hover_points"][0] = list(hover)  # type: ignore[call-overload]
    try:
        doc = SolutionDocument.from_json(json.dumps(data))
    except DocumentError:
        return
    assert isinstance(check_solution(doc), list)


# -- per-leg speeds (uav.speed_profile = 'optimal') -------------------------------------


def _power_by_hand(v: float, sc: Scenario) -> float:
    r = sc.rotor
    w = v**2 / (2 * r.mean_induced_velocity_mps**2)
    induced = r.induced_power_w * math.sqrt(math.sqrt(1 + w * w) - w)
    drag = r.fuselage_drag_ratio * r.air_density_kgpm3 * r.rotor_solidity * r.rotor_disc_area_m2
    return r.blade_profile_power_w * (1 + 3 * v**2 / r.tip_speed_mps**2) + induced + drag * v**3 / 2


def _with_leg_speeds(doc: SolutionDocument, speeds: tuple[float, ...]) -> SolutionDocument:
    """Route 1 (dock -> C -> dock, 300 m each way) flown at the given two speeds."""
    sc = doc.scenario
    out, back = 300 / speeds[0], 300 / speeds[1]
    r1 = replace(
        doc.routes[1],
        leg_speeds_mps=speeds,
        completion_times_s=(out + COLLECT_S,),
        return_time_s=out + COLLECT_S + back,
        energy_j=_power_by_hand(speeds[0], sc) * out
        + _power_by_hand(speeds[1], sc) * back
        + HOVER_W * COLLECT_S,
    )
    return rebuilt(doc, routes=(doc.routes[0], r1))


def test_leg_speeds_are_timed_and_costed_by_the_checker(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, speed_profile="optimal")
    slow = _with_leg_speeds(doc, (18.0, 12.0))
    assert check_solution(slow) == []
    assert route_timing(slow, 1).return_time_s == pytest.approx(300 / 18 + COLLECT_S + 25.0)
    again = SolutionDocument.from_json(slow.to_json())
    assert again.routes[1].leg_speeds_mps == (18.0, 12.0) and check_solution(again) == []
    wrong = replace(slow, routes=(slow.routes[0], replace(slow.routes[1], energy_j=1.0)))
    assert kinds(wrong) == {"report"}


def test_leg_speeds_outside_their_limits_are_violations(tiny_document: SolutionDocument) -> None:
    doc = with_scenario(tiny_document, speed_profile="optimal")
    assert "speed" in kinds(_with_leg_speeds(doc, (31.0, 18.0)))  # above v_max
    assert "speed" in kinds(_with_leg_speeds(doc, (18.0, 9.0)))  # below uav.min_speed_mps
    # the paper's fixed profile flies every leg at v_u
    assert "speed" in kinds(_with_leg_speeds(tiny_document, (18.0, 18.0)))
    assert check_solution(_with_leg_speeds(tiny_document, (30.0, 30.0))) == []


def test_leg_speeds_must_match_the_legs_in_a_file(tiny_document: SolutionDocument) -> None:
    data = json.loads(_with_leg_speeds(tiny_document, (30.0, 30.0)).to_json())
    data["routes"][1]["leg_speeds_mps"] = [30.0]
    with pytest.raises(DocumentError, match=r"routes\[1\].leg_speeds_mps: needs one speed per leg"):
        SolutionDocument.from_dict(data)
    data["routes"][1]["leg_speeds_mps"] = [30.0, -1.0]
    with pytest.raises(DocumentError, match="leg_speeds_mps"):
        SolutionDocument.from_dict(data)
    data["version"] = 3
    del data["routes"][1]["leg_speeds_mps"]
    for r in data["routes"]:
        r.pop("leg_speeds_mps", None)
    assert SolutionDocument.from_dict(data).routes[1].leg_speeds_mps == ()


@pytest.mark.solver
def test_a_ch_servable_alone_only_below_the_speed_floor_is_not_claimed_servable() -> None:
    """With optimal speeds and a floor above v_u, a lone trip at v_u proves nothing: here the
    floor (36.7 m/s) makes every lone trip too costly, and set partitioning's optimum that
    leaves CHs unvisited is right (the checker once flagged it, flying at v_u = 18.6 m/s)."""
    from milp_uav.pipeline import run_pipeline
    from milp_uav.testing.instances import uav_case

    sc = uav_case(14194).scenario
    assert sc is not None and sc.uav.speed_mps < sc.uav.min_speed_mps
    result = run_pipeline(sc, "kmeans", "sp", routing_time_limit_s=10.0)
    assert result.routing.info.termination is Termination.OPTIMAL
    assert result.routing.value.served < result.instance.n_nodes - 1  # CHs left unvisited
    assert check_solution(result.document) == []
    visited = {j - 1 for r in result.routing.routes for j in r}
    dock = np.asarray(sc.field.dock, dtype=float)
    left = [p for k, p in enumerate(result.clustering.ch_positions) if k not in visited]
    at_vu = [
        check._lone_trip_fits(sc, float(np.linalg.norm(p - dock)), sc.uav.speed_mps) for p in left
    ]
    assert any(at_vu)  # what the old rule, flying at v_u, took for servable
    assert not any(check._servable_alone(result.document, tuple(p)) for p in left)


# -- several docks --------------------------------------------------------------------


def test_a_two_dock_plan_written_by_hand_is_valid(two_dock_document: SolutionDocument) -> None:
    """Each UAV flies from its own dock; the hand-computed times and energy hold."""
    assert check_solution(two_dock_document) == []
    t = route_timing(two_dock_document, 1)
    assert [s.arrival_s for s in t.stops] == pytest.approx([10.0, 10 + COLLECT_S + 20])
    assert t.return_time_s == pytest.approx(40 + 2 * COLLECT_S)
    assert t.energy_j == pytest.approx(FLY_W * 40 + HOVER_W * 2 * COLLECT_S)


def test_a_route_timed_from_the_wrong_dock_is_rejected(
    two_dock_document: SolutionDocument,
) -> None:
    """UAV 1's route said to leave from dock 0: its first leg is then 671 m, not 300 m, so
    its times and energy no longer match the ones recorded (computed from dock 1)."""
    r0, r1 = two_dock_document.routes
    doc = rebuilt(two_dock_document, routes=(r0, replace(r1, dock=0)))
    found = check_solution(doc)
    assert {v.kind for v in found} == {"report"}
    energy = next(v for v in found if "reported energy" in v.message)
    first, last = math.hypot(600, 300), math.hypot(600, 300)
    assert energy.limit == pytest.approx(
        FLY_W * (first + 600 + last) / 30 + HOVER_W * 2 * COLLECT_S
    )


def test_energy_computed_from_the_wrong_dock_is_rejected(
    two_dock_document: SolutionDocument,
) -> None:
    """UAV 1's recorded energy is that of the same CHs flown from dock 0."""
    r0, r1 = two_dock_document.routes
    wrong = FLY_W * (2 * math.hypot(600, 300) + 600) / 30 + HOVER_W * 2 * COLLECT_S
    doc = rebuilt(two_dock_document, routes=(r0, replace(r1, energy_j=wrong)))
    found = check_solution(doc)
    assert [(v.kind, v.where) for v in found] == [
        ("report", "route 1 (UAV 1)"),
        ("report", "totals"),
    ]
    assert found[0].quantity == wrong
    assert found[0].limit == pytest.approx(two_dock_document.routes[1].energy_j)


def test_a_dock_index_beyond_the_scenarios_docks_is_rejected(
    two_dock_document: SolutionDocument,
) -> None:
    r0, r1 = two_dock_document.routes
    for bad in (2, -1):
        doc = rebuilt(two_dock_document, routes=(r0, replace(r1, dock=bad)))
        found = [v for v in check_solution(doc) if v.kind == "route"]
        assert [v.where for v in found] == ["route 1 (UAV 1)"]
        assert f"flies from dock {bad}, which does not exist" in found[0].message


def test_too_many_uavs_at_one_dock(two_dock_document: SolutionDocument) -> None:
    """UAV 1's two CHs flown by two UAVs of dock 1: fine without a limit per dock, one
    violation at dock 1 with a limit of 1, none with a limit of 2."""
    t_a = 10 + COLLECT_S
    alone = FLY_W * 20 + HOVER_W * COLLECT_S
    split = (
        two_dock_document.routes[0],
        RouteRecord(1, (1,), ((800.0, 800.0),), (t_a,), t_a + 10, alone, dock=1),
        RouteRecord(2, (2,), ((800.0, 200.0),), (t_a,), t_a + 10, alone, dock=1),
    )
    doc = rebuilt(two_dock_document, routes=split)
    assert check_solution(doc) == []
    found = check_solution(with_scenario(doc, max_uavs_per_dock=1))
    assert [(v.kind, v.where, v.quantity, v.limit) for v in found] == [("fleet", "dock 1", 2, 1)]
    assert check_solution(with_scenario(doc, max_uavs_per_dock=2)) == []
    # the fleet limit counts every dock's UAVs
    assert [v.where for v in check_solution(with_scenario(doc, max_uavs=2))] == ["routes"]


def test_the_docks_must_be_the_scenarios_in_its_order(
    two_dock_document: SolutionDocument,
) -> None:
    swapped = replace(two_dock_document, docks=two_dock_document.docks[::-1])
    wheres = {v.where for v in check_solution(swapped) if v.kind == "field"}
    assert wheres == {"dock 0", "dock 1", "field.sha256"}
    one = replace(two_dock_document, docks=two_dock_document.docks[:1])
    found = [v for v in check_solution(one) if v.kind == "field" and v.where == "docks"]
    assert [(v.quantity, v.limit) for v in found] == [(1, 2)]


def test_the_hash_of_several_docks_covers_each_in_order(
    two_dock_document: SolutionDocument,
) -> None:
    """The rule written out here (sensors, b"docks", every dock as float64), not the code's."""
    import hashlib

    data = np.asarray(two_dock_document.sensors, dtype="<f8").tobytes() + b"docks"
    data += np.asarray([[200.0, 500.0], [800.0, 500.0]], dtype="<f8").tobytes()
    assert two_dock_document.origin.sha256 == hashlib.sha256(data).hexdigest()
    one = np.asarray(two_dock_document.sensors, dtype="<f8").tobytes()
    one += np.asarray([200.0, 500.0], dtype="<f8").tobytes()
    assert field_sha256(two_dock_document.sensors, (200.0, 500.0)) == (
        hashlib.sha256(one).hexdigest()
    )


def test_an_optimum_claim_counts_spare_uavs_per_dock(two_dock_document: SolutionDocument) -> None:
    """CH C unvisited under an optimum claim: a spare UAV of dock 1 could serve it alone (a
    stage violation), unless dock 1 has flown its one UAV allowed; dock 0's spare UAV is
    671 m from C, still in reach, so the claim also fails while dock 0 has room."""
    t_a = 10 + COLLECT_S
    r1 = RouteRecord(
        1, (1,), ((800.0, 800.0),), (t_a,), t_a + 10, FLY_W * 20 + HOVER_W * COLLECT_S, dock=1
    )
    left = (Unvisited(2, "not served"),)
    routes = (two_dock_document.routes[0], r1)
    optimum = routed(two_dock_document, SolutionStatus.OPTIMAL, routes=routes, unvisited=left)
    assert [v.kind for v in check_solution(optimum)] == ["stage"]
    assert [v.kind for v in check_solution(with_scenario(optimum, max_uavs_per_dock=2))] == [
        "stage"
    ]
    assert check_solution(with_scenario(optimum, max_uavs_per_dock=1)) == []


def test_uavs_of_different_docks_keep_d_safe_while_airborne(
    two_dock_scenario: Scenario,
) -> None:
    """Two UAVs of the two docks fly towards each other to CHs 2 x 20 m apart halfway
    between the docks (at (500, 500 -/+ 20)): 40 m apart while collecting, and at least
    39.91 m just before (the least of 600^2 (1 - f)^2 + 40^2 f^2 over the fraction f flown),
    so a d_safe of 50 m is broken, one of 30 m is not."""
    sensors = np.array(
        [[500, 480], [500, 520], [200, 800], [200, 810], [800, 200], [800, 210]], dtype=float
    )
    heads = (
        ClusterHead(0, 500.0, 480.0, (0,)),
        ClusterHead(1, 500.0, 520.0, (1,)),
        ClusterHead(2, 200.0, 805.0, (2, 3)),
        ClusterHead(3, 800.0, 205.0, (4, 5)),
    )
    leg = math.hypot(300.0, 20.0) / 30
    routes = [
        RouteRecord(
            k,
            (k,),
            ((500.0, y),),
            (leg + COLLECT_S,),
            2 * leg + COLLECT_S,
            FLY_W * 2 * leg + HOVER_W * COLLECT_S,
            dock=k,
        )
        for k, y in ((0, 480.0), (1, 520.0))
    ]
    unvisited = (Unvisited(2, "not served"), Unvisited(3, "not served"))
    doc = SolutionDocument.build(two_dock_scenario, sensors, heads, routes, unvisited)
    assert check_solution(doc) == []
    found = check_solution(with_scenario(doc, safety_distance_m=50.0))
    assert [v.kind for v in found] == ["separation"]
    assert 39.91 < found[0].quantity <= 40.0
    assert check_solution(with_scenario(doc, safety_distance_m=30.0)) == []


def test_a_uav_near_another_dock_is_not_exempt(two_dock_scenario: Scenario) -> None:
    """UAV 0 (of dock 0) hovers 25 m north of dock 1 while UAV 1 (of dock 1) hovers 35 m
    north of it, 10 m farther: with d_safe = 30 m, UAV 1 is beyond d_safe of its own dock
    and UAV 0 far from its own, so they break P1.d (within d_safe of dock 1 does not
    exempt UAV 0: only a UAV's own dock does)."""
    sensors = np.array(
        [[800, 525], [800, 535], [200, 800], [200, 810], [500, 200], [500, 210]], dtype=float
    )
    heads = (
        ClusterHead(0, 800.0, 525.0, (0,)),
        ClusterHead(1, 800.0, 535.0, (1,)),
        ClusterHead(2, 200.0, 805.0, (2, 3)),
        ClusterHead(3, 500.0, 205.0, (4, 5)),
    )
    out0, out1, wait = math.hypot(600.0, 25.0) / 30, 35.0 / 30, 20.0
    routes = [
        RouteRecord(
            0, (0,), ((800.0, 525.0),), (out0 + COLLECT_S,), 2 * out0 + COLLECT_S,
            FLY_W * 2 * out0 + HOVER_W * COLLECT_S, dock=0,
        ),
        RouteRecord(
            1, (1,), ((800.0, 535.0),), (wait + out1 + COLLECT_S,), wait + 2 * out1 + COLLECT_S,
            FLY_W * 2 * out1 + HOVER_W * COLLECT_S, departure_s=wait, dock=1,
        ),
    ]  # fmt: skip
    unvisited = (Unvisited(2, "not served"), Unvisited(3, "not served"))
    doc = SolutionDocument.build(two_dock_scenario, sensors, heads, routes, unvisited)
    assert check_solution(doc) == []
    found = check_solution(with_scenario(doc, safety_distance_m=30.0))
    assert [v.kind for v in found] == ["separation"]
    assert 5.0 <= found[0].quantity <= 10.0 + 1e-9  # UAV 1 beyond 530 m north, UAV 0 at 525


@pytest.mark.solver
@pytest.mark.parametrize("d_safe", [0.0, 150.0, 400.0])
def test_the_k_d_tree_separation_check_finds_what_every_pair_finds(
    d_safe: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past the pair budget the checker samples each slot with a k-d tree; on a plan small
    enough for both, both give the same least separation and the same violating pairs."""
    import dataclasses

    import milp_uav.check as check_module
    from milp_uav.pipeline import run_pipeline

    sc = Scenario().replace(n_sensors=300, width_m=3000.0, height_m=3000.0, deadline_s=80.0)
    doc = run_pipeline(sc, "algo1", "greedy").document
    doc = dataclasses.replace(doc, scenario=doc.scenario.replace(safety_distance_m=d_safe))
    dense = check_module.check_trajectories(doc)
    monkeypatch.setattr(check_module, "MAX_TRAJECTORY_PAIR_SLOTS", 0)
    tree = check_module.check_trajectories(doc)
    assert tree.min_separation_m == pytest.approx(dense.min_separation_m, abs=1e-9)
    assert sorted(v.where for v in tree.violations) == sorted(v.where for v in dense.violations)
    assert [v.quantity for v in sorted(tree.violations, key=lambda v: v.where)] == pytest.approx(
        [v.quantity for v in sorted(dense.violations, key=lambda v: v.where)]
    )
    if d_safe == 400.0:
        assert any(v.kind == "separation" for v in dense.violations)  # the case is not empty
