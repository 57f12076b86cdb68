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

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest
from lp_files import read_model_file
from test_quiet import NOISE

TUTORIAL = Path(__file__).resolve().parent.parent / "tutorial"
STORED = TUTORIAL / "tutorial.out"

HEADER = re.compile(r"^(\d+)\. ")
ROUTE = re.compile(r"^   UAV (\d+): dock -> CHs \[([\d, ]*)\] -> dock$")
OPTIMUM = re.compile(r"^   optimal: (\d+) CHs served by (\d+) UAVs, ([\d.]+) kJ$")
TABU = re.compile(r"^   Tabu: (\d+) served, (\d+) UAVs, ([\d.]+) kJ; gap level '(\w+)'$")
FAMILY = re.compile(r"^   \w+ \[[\w.]+\]: (\d+) rows, documented in \S+$")
EXACT_SECTIONS = (1, 2, 3, 7)  # every line is the project's


def sections(text: str) -> dict[int, list[str]]:
    """The printed lines by step number; the first line of each is the step's header."""
    out: dict[int, list[str]] = {}
    step = None
    for line in text.splitlines():
        head = HEADER.match(line)
        if head:
            step = int(head.group(1))
            out[step] = []
        if step is None:
            raise ValueError(f"a line before the first step: {line!r}")
        out[step].append(line)
    return out


def _routes(lines: list[str]) -> tuple[list[int], list[tuple[int, ...]]]:
    """UAV numbers and routes, each route in the orientation that reads smaller first."""
    uavs, routes = [], []
    for line in lines:
        m = ROUTE.match(line)
        if m:
            uavs.append(int(m.group(1)))
            route = tuple(int(c) for c in m.group(2).split(",") if c.strip())
            routes.append(min(route, route[::-1]))
    return uavs, sorted(routes)


def _model_size(step3: list[str]) -> tuple[int, int]:
    """Rows and columns of the model as step 3 prints them."""
    rows = sum(int(m.group(1)) for line in step3 if (m := FAMILY.match(line)))
    kinds = next(line for line in step3 if line.startswith("   variables: "))
    columns = sum(ast.literal_eval(kinds.removeprefix("   variables: ")).values())
    return rows, columns


def _check_optimum(printed: list[str], stored: list[str]) -> list[str]:
    problems = []
    if printed[:2] != stored[:2]:
        problems.append(f"step 5: the optimum {printed[:2]} is not the stored {stored[:2]}")
    uavs, routes = _routes(printed[2:])
    if len(routes) != len(printed) - 2 or uavs != list(range(len(uavs))):
        problems.append(f"step 5: route lines not as expected: {printed[2:]}")
    if routes != _routes(stored[2:])[1]:
        problems.append(f"step 5: routes {routes} are not the stored ones, in any orientation")
    return problems


def _check_tabu(printed: list[str], stored: list[str], optimum: str) -> list[str]:
    """Tabu's line: not better than the proven optimum, level by level, its gap level fits."""
    best = OPTIMUM.match(optimum)
    tabu = TABU.match(printed[1]) if len(printed) > 1 else None
    if best is None or tabu is None or len(printed) != len(stored):
        return [f"step 6: lines not as expected: {printed}"]
    problems = []
    if [printed[0], *printed[2:]] != [stored[0], *stored[2:]]:
        problems.append("step 6: the header or the note differs from the stored one")
    served, uavs, kj = int(tabu.group(1)), int(tabu.group(2)), float(tabu.group(3))
    opt_served, opt_uavs, opt_kj = int(best.group(1)), int(best.group(2)), float(best.group(3))
    if (-served, uavs, kj) < (-opt_served, opt_uavs, opt_kj):
        problems.append(f"step 6: Tabu {served, uavs, kj} beats the proven optimum")
    if served < opt_served:
        levels = {"served"}
    elif uavs > opt_uavs:
        levels = {"vehicles"}
    elif kj > opt_kj:
        levels = {"energy"}
    else:  # equal to the printed precision: tied or a fraction of a joule dearer
        levels = {"optimal", "energy"}
    if tabu.group(4) not in levels:
        problems.append(f"step 6: gap level {tabu.group(4)!r} for {served, uavs, kj}")
    return problems


def _check_lp_rows(printed: list[str], stored: list[str], lp_file: Path) -> list[str]:
    """The rows shown are the file's first lines; the file holds the model of step 3."""
    problems = []
    if len(printed) != len(stored) or printed[0] != stored[0]:
        problems.append(f"step 4: lines not as expected: {printed}")
    file_lines = [line.strip() for line in lp_file.read_text().splitlines()]
    shown = [line.strip() for line in printed[1:]]
    if shown != file_lines[1 : 1 + len(shown)]:
        problems.append(f"step 4: the rows shown are not the first lines of {lp_file.name}")
    return problems


def differences(printed: str, stored: str, lp_file: Path | None = None) -> list[str]:
    """How the tutorial's output departs from the stored one (empty: it does not).

    ``lp_file`` is the LP file this run wrote; without it the rows shown are not checked.
    """
    mine, theirs = sections(printed), sections(stored)
    if sorted(mine) != sorted(theirs):
        return [f"steps {sorted(mine)} printed, {sorted(theirs)} stored"]
    problems = [
        f"step {step}: {mine[step]} != {theirs[step]}"
        for step in EXACT_SECTIONS
        if mine[step] != theirs[step]
    ]
    problems += _check_optimum(mine[5], theirs[5])
    problems += _check_tabu(mine[6], theirs[6], mine[5][1])
    if lp_file is not None:
        problems += _check_lp_rows(mine[4], theirs[4], lp_file)
        model = read_model_file(lp_file)
        if (len(model.rows), len(model.columns)) != _model_size(mine[3]):
            problems.append(f"step 4: {lp_file.name} does not hold the model of step 3")
    return problems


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
    assert _model_size(sections(text)[3]) == (25, 26)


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
