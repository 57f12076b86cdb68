"""The README's "Use from Python" example is the code of tutorial/python_api.py, and it runs."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from milp_uav.check import check_solution
from milp_uav.snippets import refresh, source_snippet
from milp_uav.solution import SolutionDocument

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
SCRIPT = REPO / "tutorial" / "python_api.py"
LINE = re.compile(
    r"^Tabu: (\d+) UAVs, ([\d.]+) kJ; optimum: (\d+) UAVs, ([\d.]+) kJ; "
    r"gap level (\w+)$"
)


def test_the_readme_quotes_the_script_as_it_is() -> None:
    """A stale copy fails; refresh it with milp_uav.snippets.refresh on README.md."""
    text = README.read_text(encoding="utf-8")
    assert "<!-- snippet: tutorial/python_api.py#use-from-python -->" in text
    assert refresh(text, REPO) == text
    assert "from milp_uav import" in source_snippet(
        "tutorial/python_api.py", "use-from-python", REPO
    )


@pytest.mark.solver
def test_the_example_runs_and_its_export_reads_back() -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT)], capture_output=True, text=True, timeout=300, cwd=REPO
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    first, second = proc.stdout.splitlines()
    m = LINE.match(first)
    assert m, first
    tabu_uavs, tabu_kj, opt_uavs, opt_kj, level = m.groups()
    assert int(tabu_uavs) >= int(opt_uavs)  # the optimum is proven: Tabu cannot beat it
    expected = (
        "vehicles"
        if int(tabu_uavs) > int(opt_uavs)
        else ("optimal", "energy")[float(tabu_kj) > float(opt_kj)]
    )
    assert level == expected or (level == "energy" and tabu_kj == opt_kj)
    path = Path(second.split("; ")[0].removeprefix("written to "))
    doc = SolutionDocument.read(path)
    assert check_solution(doc) == []
    assert doc.totals.uavs_used == int(tabu_uavs)
