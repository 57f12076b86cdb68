"""The solution document: exact JSON round trip, atomic writes, clear errors on bad files."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from milp_uav.errors import DocumentError
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.solution import SolutionDocument, Unvisited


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
