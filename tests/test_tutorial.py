"""The tutorial runs from a fresh install, quietly, and prints what the project decides.

``tutorial/tutorial.out`` is what a user reads. Lines the project decides (the scenario's
numbers, the model's sets and constraint families, the proven optimum, the checker's
verdicts) must be as stored there. Lines a dependency decides are checked by what they
must satisfy instead: the LP rows shown are rows of the written file, and that file holds
the model's rows and columns (HiGHS's writer lays them out); the optimal routes may come in
another order or orientation (ties HiGHS breaks); Tabu may return any solution that is not
better than the proven optimum, with a gap level that fits, and whose routes the checker
accepts (its trajectory changes between OR-Tools releases).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from noise import NOISE
from tutorial_output import STORED, TUTORIAL, differences, model_size, sections


@pytest.mark.solver
def test_tutorial_prints_what_the_project_decides_and_nothing_else(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(TUTORIAL / "tutorial.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no warning, log or banner of a dependency
    assert [line for line in proc.stdout.splitlines() if NOISE.search(line)] == []
    assert differences(proc.stdout, STORED.read_text(), tmp_path / "tutorial.lp") == []
    assert (tmp_path / "tutorial.png").is_file()


def _edited(replacements: dict[str, str]) -> str:
    text = STORED.read_text()
    for old, new in replacements.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_stored_output_is_its_own_match() -> None:
    text = STORED.read_text()
    assert differences(text, text) == []
    assert model_size(sections(text)[3]) == (25, 26)


def test_what_a_dependency_decides_may_change() -> None:
    """Another orientation or order of the optimal routes, a dearer Tabu: still as stored."""
    stored = STORED.read_text()
    routes = "UAV 0: dock -> CHs [1, 0] -> dock\n   UAV 1: dock -> CHs [2, 3] -> dock"
    tabu = "Tabu: 4 served, 2 UAVs, 50.799 kJ; gap level 'optimal'"
    for variant in (
        {routes: "UAV 0: dock -> CHs [3, 2] -> dock\n   UAV 1: dock -> CHs [0, 1] -> dock"},
        {tabu: "Tabu: 4 served, 2 UAVs, 51.203 kJ; gap level 'energy'"},
        {tabu: "Tabu: 4 served, 2 UAVs, 50.799 kJ; gap level 'energy'"},
        {tabu: "Tabu: 4 served, 3 UAVs, 44.000 kJ; gap level 'vehicles'"},
        {tabu: "Tabu: 3 served, 1 UAVs, 20.000 kJ; gap level 'served'"},
    ):
        assert differences(_edited(variant), stored) == [], variant


@pytest.mark.parametrize(
    ("old", "new", "step"),
    [
        # what the project decides
        ("set ARCS: 13", "set ARCS: 14", "step 3"),
        ("time_prop [P4.c]: 5 rows", "time_prop [P4.c]: 6 rows", "step 3"),
        ("7.833 kJ (flight", "7.834 kJ (flight", "step 2"),
        ("optimal: 4 CHs served by 2 UAVs, 50.799 kJ", "time_limit: 4 CHs served by 2 UAVs", "5"),
        ("CHs [2, 3] -> dock", "CHs [2] -> dock\n   UAV 2: dock -> CHs [3] -> dock", "step 5"),
        ("finds 0 violations in Tabu's routes", "finds 1 violations in Tabu's routes", "step 7"),
        # what Tabu may not do
        ("Tabu: 4 served, 2 UAVs, 50.799 kJ", "Tabu: 4 served, 2 UAVs, 50.700 kJ", "beats"),
        ("Tabu: 4 served, 2 UAVs, 50.799 kJ", "Tabu: 4 served, 1 UAVs, 60.000 kJ", "beats"),
        ("2 UAVs, 50.799 kJ; gap level 'optimal'", "3 UAVs, 50.799 kJ; gap level 'optimal'", "gap"),
        ("50.799 kJ; gap level 'optimal'", "50.900 kJ; gap level 'optimal'", "gap level"),
        ("gap level 'optimal'", "gap level 'served'", "gap level"),
        ("   (a heuristic", "   (a metaheuristic", "note"),
        ("6. A metaheuristic", "6. Another heuristic", "step 6"),
    ],
)
def test_what_the_project_decides_may_not_change(old: str, new: str, step: str) -> None:
    problems = differences(_edited({old: new}), STORED.read_text())
    assert problems and any(step in p for p in problems), problems


@pytest.mark.solver
def test_the_lp_rows_shown_must_be_the_files(tmp_path: Path) -> None:
    """A file that starts with other rows, or holds another model, is not the one shown."""
    shown = [line.strip() for line in sections(STORED.read_text())[4][1:]]
    assert shown[3].startswith("visit_in(1):") and shown[4].startswith("visit_in(2):")
    lp = tmp_path / "tutorial.lp"
    lp.write_text("\\ two rows swapped\n" + "\n".join([*shown[:3], shown[4], shown[3]]) + "\nend\n")
    problems = differences(STORED.read_text(), STORED.read_text(), lp)
    assert any("not the first lines" in p for p in problems), problems
    assert any("does not hold the model of step 3" in p for p in problems), problems
