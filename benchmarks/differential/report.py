"""Write benchmarks/differential/README.md from the results of run.py and notes.md.

python benchmarks/differential/report.py
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_meta, read_rows  # noqa: E402

TALLY_COLUMNS = [
    "kind",
    "instances",
    "skipped",
    "runs",
    "declined",
    "crashes",
    "invalid",
    "disagreements",
    "overtime",
    "seconds",
    "slowest_run_s",
]

INTRO = """# Differential benchmark: every router and clustering method on random cases

`run.py` draws seeded random cases of every kind milp-uav accepts, runs every method on
each through the public entry points (`route`, `cluster`, `run_pipeline`,
`check_solution`) and judges every result against brute-force oracles that share no code
with the routers (`milp_uav/testing/oracle.py`: its own route evaluation, every order of
every customer subset, the best partition by dynamic programming over subsets; for P2 the
fewest CHs anywhere by smallest enclosing circles and the exact optimum on the sensor
positions). The harness is `milp_uav/testing/` and a seeded subset of it runs in the test
suite (`tests/testing/test_differential.py`).

| kind | what is drawn | methods |
|---|---|---|
| `routing` | 1-7 customers on random points; Euclidean travel at a random speed; resource a node demand (Solomon-like) or an arc energy (UAV-like); no, wide or tight time windows; service times; a binding or loose capacity; a fleet limit or none; objective `lexicographic` or `cost`; a fixed vehicle cost or none | the 10 routers |
| `nonmetric` | the same with the triangle inequality broken on purpose: random asymmetric factors, arcs (depot arcs among them) made 2-6 times longer, a customer reachable in time only through another, sometimes no direct way back to the depot within the capacity | the 10 routers |
| `solomon` | the depot and the first 3-7 customers of a Solomon file (`cost`, or lexicographic with a fleet of 1-2) | the 10 routers |
| `uav` | 2-29 sensors on a 200-2500 m area; dock at the centre, at random or in a corner; deadline 20-200 s, mission time 40-320 s, battery 150-3500 mAh, reserve S_min up to 60 %, speed 8-30 m/s, altitude 40-200 m, data 5,000-120,000 packets, hover radius 0 or 1-80 m, d_safe 0 or 1-300 m, a fleet limit or none | the whole pipeline with each of the 10 routers (one of algo1, algo1-short, kmeans, hca by seed), and with each other clustering method and GLS; every document through the checker after a JSON round trip |
| `clustering` | 2-9 sensors, range 8-80 % of the side, capacity 1-6 | the 5 clustering methods |

Judged per result: `crash` (an exception; a refusal the method documents, PyVRP on an
instance whose cost is not its resource, which it cannot express, is counted as
`declined`), `invalid` (a claimed solution that breaks the instance by the oracle's
evaluation, a reported value that differs from the recomputed one, checker violations, a
document that does not read back as written, a clustering that breaks range, capacity or
assignment), `disagreement` (an "optimal" claim that is not the oracle's optimum in served,
vehicles and cost within 1e-6, an "infeasible" claim on a feasible instance, termination
and status that contradict each other, a bound on the wrong side of the optimum, any result
better than the optimum or than another method's proven optimum, proven optima that
differ, fewer CHs than possible). Not a wrong answer, but listed: `overtime`, a run (the
routing stage of a pipeline, a P2 MILP) that took more than twice its time limit plus 5 s.
Every failure is listed in `failures.json` with its
reproducer, `python -m milp_uav.testing --kind K --seed S --method M`, which reruns that
case and prints the runs and the verdict.

Limits: exact routers 10 s (their warm start a GLS run bounded by 200 solutions, except on
one block of 20 cases in 20 where they build their own), OR-Tools 200 solutions or 1 s,
PyVRP 300 iterations (seed 0) or 1 s, the P2 MILP 10 s; the routing oracle up to 8
customers (beyond, the exact methods are compared with each other).
"""


def failure_groups(failures: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (kind, router or method, category, check): count, cases, first reproducer."""
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for f in failures:
        method = str(f["method"]).split("+")[-1]
        groups[(f["kind"], method, f["category"], f["check"])].append(f)
    rows = []
    for (kind, method, category, check), items in sorted(groups.items()):
        first = items[0]
        rows.append(
            {
                "kind": kind,
                "method": method,
                "category": category,
                "check": check,
                "failures": len(items),
                "cases": len({f["seed"] for f in items}),
                "first reproducer": f"`{first['reproducer']}`",
                "first message": str(first["message"])[:160].replace("|", "/"),
            }
        )
    return rows


def main() -> None:
    tally = read_rows(HERE / "tally.csv")
    meta = read_meta(HERE / "run.json")
    path = HERE / "failures.json"
    failures = json.loads(path.read_text()) if path.exists() else []
    notes = (HERE / "notes.md").read_text() if (HERE / "notes.md").exists() else ""
    parts = [INTRO]
    if meta:
        machine = meta.get("machine", {})
        assert isinstance(machine, dict)
        parts.append(
            "## Results\n\n"
            f"    {meta.get('command')}\n\n"
            f"{meta.get('cases')} cases, {meta.get('wall_seconds')} s of wall time "
            f"({meta.get('case_seconds_total')} s summed over the cases) on "
            f"{machine.get('cpus')} cores, load {machine.get('load_at_start')} at the start, "
            f"{machine.get('date')}; HiGHS {machine.get('highs')}, Pyomo {machine.get('pyomo')}, "
            f"OR-Tools {machine.get('ortools')}, Python {machine.get('python')}.\n"
        )
    if tally:
        parts.append("### Tally (`tally.csv`)\n\n" + markdown_table(tally, TALLY_COLUMNS) + "\n")
    if failures:
        columns = [
            "kind",
            "method",
            "category",
            "check",
            "failures",
            "cases",
            "first reproducer",
            "first message",
        ]
        parts.append(
            "### Failures by kind, method and check (`failures.json` lists each)\n\n"
            + markdown_table(failure_groups(failures), columns)
            + "\n"
        )
    elif tally:
        parts.append("No failures.\n")
    if notes:
        parts.append(notes.strip() + "\n")
    parts.append(
        "Files: `tally.csv`, `cases.csv` (one row per case: kind, seed, size, oracle "
        "optimum, failures, seconds, description), `failures.json`, `run.json`; "
        "`journal.jsonl` (every run of every case, the resume journal) is not committed. "
        "This page: `python benchmarks/differential/report.py`.\n"
    )
    (HERE / "README.md").write_text("\n".join(parts), encoding="utf-8")


if __name__ == "__main__":
    main()
