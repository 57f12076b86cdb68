"""The solution document: exact JSON round trip, atomic writes, clear errors on bad files."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from milp_uav.errors import DocumentError
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.solution import FORMAT_VERSION, SolutionDocument, Unvisited


def test_round_trip_is_exact(tiny_document: SolutionDocument, tmp_path: Path) -> None:
    info = SolveInfo(
        "highs",
        Termination.TIME_LIMIT,
        SolutionStatus.FEASIBLE,
        objective=1 / 3,
        best_bound=0.1 + 0.2,
        gap=0.1,
        runtime_s=1.25,
        time_limit_s=60.0,
        details={"nodes": 12},
    )
    doc = replace(tiny_document, solver={"routing": info}, notes=("a note",))
    path = doc.write(tmp_path / "out" / "solution.json")
    back = SolutionDocument.read(path)
    assert back == doc
    assert back.routes[0].energy_j == doc.routes[0].energy_j  # bit for bit
    assert back.solver["routing"].best_bound == 0.1 + 0.2
    assert back.to_json() == doc.to_json()


def test_totals_are_summed_from_the_routes(tiny_document: SolutionDocument) -> None:
    t = tiny_document.totals
    assert t.uavs_used == 2 and t.chs_visited == 3
    assert t.energy_j == pytest.approx(sum(r.energy_j for r in tiny_document.routes))
    assert t.data_collected_bits == 3 * 50_000 * 8192


def test_write_leaves_no_temporary_file(tiny_document: SolutionDocument, tmp_path: Path) -> None:
    tiny_document.write(tmp_path / "a.json")
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_malformed_json_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{\n "format": "milp-uav-solution",\n "routes": [1, 2,]\n}\n')
    with pytest.raises(DocumentError, match=r"bad.json:3: malformed JSON"):
        SolutionDocument.read(path)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("totals"), "missing key 'totals'"),
        (lambda d: d["routes"][0].update(chs=["a"]), r"routes\[0\].chs\[0\]: expected an integer"),
        (lambda d: d["routes"][0].update(energy_j="x"), r"routes\[0\].energy_j: expected a number"),
        (lambda d: d["routes"][0].update(chs=[0]), "one entry per stop"),
        (lambda d: d["sensors"].__setitem__(0, [1.0]), r"sensors\[0\]: expected \[x, y\]"),
        (lambda d: d["scenario"]["uav"].update(speed_mps=-1), "scenario: uav.speed_mps"),
        (lambda d: d.update(format="other"), "format: expected 'milp-uav-solution'"),
        (lambda d: d["solver"].update(routing={"termination": "?"}), "solver.routing"),
    ],
)
def test_structural_errors_name_the_key(tiny_document: SolutionDocument, edit, message) -> None:  # type: ignore[no-untyped-def]
    data = tiny_document.to_dict()
    data["solver"] = {}
    edit(data)
    with pytest.raises(DocumentError, match=message):
        SolutionDocument.from_json(json.dumps(data))


def test_unvisited_records_survive(tiny_document: SolutionDocument) -> None:
    doc = replace(tiny_document, unvisited=(Unvisited(7, "deadline"),))
    assert SolutionDocument.from_json(doc.to_json()).unvisited == (Unvisited(7, "deadline"),)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("format"), "format: missing"),
        (lambda d: d.update(format=None), "format: expected str"),
        (lambda d: d.pop("version"), "version: missing"),
        (lambda d: d.update(version=0), "version: 0 is not a version of the format"),
        (lambda d: d.update(version=-1), "version: -1 is not a version of the format"),
        (lambda d: d.update(version=FORMAT_VERSION + 1), "is newer than this milp-uav reads"),
        (lambda d: d.update(version="2"), "version: expected int"),
        (lambda d: d.update(version=True), "version: expected int"),
        (lambda d: d.pop("field"), "missing key 'field'"),
        (lambda d: d["field"].update(source="drawn"), "field.source: expected 'generated'"),
        (lambda d: d["field"].update(sha256="abc"), "field.sha256: expected 64 lower-case hex"),
        (lambda d: d.update(rotues=[]), "unknown key 'rotues'"),
        (lambda d: d["routes"][0].update(energy=1.0), "unknown key 'routes\\[0\\].energy'"),
        (lambda d: d["totals"].update(uavs=1), "unknown key 'totals.uavs'"),
        (
            lambda d: d["solver"].update(routnig=d["solver"].pop("routing")),
            "solver.routnig: unknown stage",
        ),
        (lambda d: d["totals"].update(energy_j=math.nan), "totals.energy_j: must be finite"),
        (
            lambda d: d["solver"]["routing"].update(gap=math.nan),
            "solver.routing.gap: must be a finite number or null",
        ),
    ],
)
def test_format_version_and_keys_are_checked(
    tiny_document: SolutionDocument, edit, message
) -> None:  # type: ignore[no-untyped-def]
    """Each error is one line naming the key."""
    info = SolveInfo("test", Termination.COMPLETED, SolutionStatus.FEASIBLE)
    data = replace(tiny_document, solver={"routing": info}).to_dict()
    edit(data)
    with pytest.raises(DocumentError, match=message) as caught:
        SolutionDocument.from_json(json.dumps(data), source="doc.json")
    assert str(caught.value).startswith("doc.json: ") and "\n" not in str(caught.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"format": "milp-uav-solution", "format": "x"}', "duplicate key 'format'"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"version": ' + "9" * 5000 + "}", "malformed JSON"),
    ],
)
def test_hostile_json_is_a_one_line_error(text: str, message: str) -> None:
    with pytest.raises(DocumentError, match=message):
        SolutionDocument.from_json(text, source="doc.json")


def test_a_version_1_document_is_read_as_a_generated_field(
    tiny_document: SolutionDocument,
) -> None:
    """Version 1 had no field record; its fields were all generated, and are checked so."""
    from milp_uav.check import check_solution

    data = tiny_document.to_dict()
    data["version"] = 1
    del data["field"]
    old = SolutionDocument.from_json(json.dumps(data))
    assert old.origin.source == "generated"
    # the tiny field is hand-made, so as a version-1 document it fails the regeneration
    assert any("differ from the field generated" in str(v) for v in check_solution(old))


def test_the_field_record_round_trips(tiny_document: SolutionDocument) -> None:
    back = SolutionDocument.from_json(tiny_document.to_json())
    assert back.origin == tiny_document.origin
    assert tiny_document.to_dict()["field"] == {
        "source": "given",
        "sha256": tiny_document.origin.sha256,
    }


def test_the_field_hash_covers_every_coordinate_and_the_dock(
    tiny_document: SolutionDocument,
) -> None:
    from milp_uav.solution import field_sha256

    base = field_sha256(tiny_document.sensors, tiny_document.dock)
    for i in range(tiny_document.sensors.size):
        moved = tiny_document.sensors.copy().reshape(-1)
        moved[i] = np.nextafter(moved[i], np.inf)
        assert field_sha256(moved.reshape(-1, 2), tiny_document.dock) != base
    assert field_sha256(tiny_document.sensors, (500.0, 500.0000001)) != base
    assert field_sha256(tiny_document.sensors[::-1], tiny_document.dock) != base


@pytest.mark.solver
def test_the_pipeline_records_a_generated_field() -> None:
    from milp_uav.check import check_solution
    from milp_uav.pipeline import run_pipeline
    from milp_uav.scenario import Scenario

    sc = Scenario().replace(n_sensors=60, width_m=1500.0, height_m=1500.0, capacity=20, seed=3)
    doc = run_pipeline(sc, "algo1", "greedy").document
    assert doc.origin.source == "generated"
    assert check_solution(SolutionDocument.from_json(doc.to_json())) == []


# -- several docks --------------------------------------------------------------------


def test_a_one_dock_document_keeps_its_old_form(tiny_document: SolutionDocument) -> None:
    """Version 3, one 'dock', no dock per route: what an older milp-uav writes and reads."""
    data = tiny_document.to_dict()
    assert data["version"] == 3 and data["dock"] == [500.0, 500.0] and "docks" not in data
    assert all("dock" not in r for r in data["routes"])
    assert tiny_document.dock == (500.0, 500.0) and not tiny_document.multi_dock


def test_a_two_dock_document_round_trips_as_version_5(
    two_dock_document: SolutionDocument, tmp_path: Path
) -> None:
    data = two_dock_document.to_dict()
    assert data["version"] == 5 and "dock" not in data
    assert data["docks"] == [[200.0, 500.0], [800.0, 500.0]]
    assert [r["dock"] for r in data["routes"]] == [0, 1]
    back = SolutionDocument.read(two_dock_document.write(tmp_path / "plan.json"))
    assert back == two_dock_document
    assert [r.dock for r in back.routes] == [0, 1]
    assert back.docks == two_dock_document.docks
    with pytest.raises(DocumentError, match="one-dock plans only; the document has 2"):
        _ = back.dock


def test_a_route_from_a_second_dock_is_never_written_as_one_dock(
    tiny_document: SolutionDocument,
) -> None:
    """A route naming dock 1 of a one-dock plan is written as version 5, so that reading
    refuses it rather than the dock being lost."""
    r0, r1 = tiny_document.routes
    doc = replace(tiny_document, routes=(r0, replace(r1, dock=1)))
    assert doc.to_dict()["version"] == 5
    with pytest.raises(DocumentError, match=r"routes\[1\].dock: 1 names no dock"):
        SolutionDocument.from_json(doc.to_json())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["routes"][1].update(dock=2), r"routes\[1\].dock: 2 names no dock"),
        (lambda d: d["routes"][1].update(dock=-1), r"routes\[1\].dock: -1 names no dock"),
        (lambda d: d["routes"][1].update(dock="1"), r"routes\[1\].dock: expected int"),
        (lambda d: d["routes"][0].pop("dock"), r"routes\[0\]: missing key 'dock'"),
        (lambda d: d["docks"].reverse(), r"docks\[0\]: \(800.0, 500.0\), the scenario puts"),
        (lambda d: d["docks"].pop(), "docks: 1 listed, the scenario has 2 docks"),
        (lambda d: d.update(docks=[]), "docks: empty"),
        (lambda d: d["docks"].__setitem__(1, [1.0]), r"docks\[1\]: expected \[x, y\]"),
        (lambda d: d.update(dock=[200.0, 500.0]), "dock: a version-5 document lists its docks"),
        (lambda d: d.pop("docks"), "missing key 'docks'"),
        (lambda d: d.update(version=4), "docks: several docks need version 5"),
    ],
)
def test_errors_in_the_docks_name_the_key(
    two_dock_document: SolutionDocument, edit, message
) -> None:  # type: ignore[no-untyped-def]
    """Each error is one line naming the key or the route."""
    data = two_dock_document.to_dict()
    edit(data)
    with pytest.raises(DocumentError, match=message) as caught:
        SolutionDocument.from_json(json.dumps(data), source="doc.json")
    assert str(caught.value).startswith("doc.json: ") and "\n" not in str(caught.value)


def test_a_dock_per_route_is_refused_before_version_5(tiny_document: SolutionDocument) -> None:
    data = tiny_document.to_dict()
    data["routes"][0]["dock"] = 0
    with pytest.raises(DocumentError, match=r"unknown key 'routes\[0\].dock'"):
        SolutionDocument.from_json(json.dumps(data))
