"""The tutorial's stored output and how a run may differ from it (see tests/test_tutorial.py)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from lp_files import read_model_file

TUTORIAL = Path(__file__).resolve().parent.parent / "tutorial"  # tests/ beside tutorial/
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


def model_size(step3: list[str]) -> tuple[int, int]:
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
        if (len(model.rows), len(model.columns)) != model_size(mine[3]):
            problems.append(f"step 4: {lp_file.name} does not hold the model of step 3")
    return problems
