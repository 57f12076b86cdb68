"""Write benchmarks/gaps/README.md from the three regimes' results.

python benchmarks/gaps/report.py
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table  # noqa: E402

REGIMES = {
    "paper": "the paper's physics: deadline 140 s, battery 3500 mAh (11.1 V)",
    "tight": "tight: battery drawn in 1000-2000 mAh and deadline in 60-100 s per instance",
    "long": "long deadlines: drawn in 180-240 s per instance",
}


def load(regime: str) -> list[dict[str, str]]:
    path = HERE / regime / "gaps.csv"
    return list(csv.DictReader(path.open())) if path.exists() else []


def per_method(rows: list[dict[str, str]]) -> list[dict[str, object]]:
    groups: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        groups[(r["method"], r["budget_s"])].append(r)
    out = []
    for (method, budget), items in sorted(groups.items()):
        n = len(items)
        gaps = [float(r["energy_gap"]) for r in items if r["energy_gap"] not in ("", None)]
        excess = [int(float(r["excess_uavs"] or 0)) for r in items]
        out.append(
            {
                "method": method,
                "budget_s": budget,
                "instances": n,
                "optimal %": round(100 * sum(r["level"] == "optimal" for r in items) / n, 1),
                "fewest UAVs %": round(
                    100 * sum(r["level"] in ("optimal", "energy") for r in items) / n, 1
                ),
                "extra UAVs (mean)": round(sum(excess) / n, 3),
                "energy gap % (mean, same fleet)": round(100 * sum(gaps) / len(gaps), 3)
                if gaps
                else "",
                "energy gap % (max)": round(100 * max(gaps), 3) if gaps else "",
                "gap proven %": round(100 * sum(r["gap_proven"] == "True" for r in items) / n, 1),
                "time used s (mean)": round(sum(float(r["runtime_s"]) for r in items) / n, 2),
            }
        )
    return out


def main() -> None:
    out = [
        "# Optimality gaps of the metaheuristics",
        "",
        "`bash benchmarks/gaps/run.sh` (the commands are in the script; total time in `time.log`).",
        "Every OR-Tools metaheuristic and PyVRP, with 1 s and 5 s per run, against the reference",
        "of each instance: set partitioning over all enumerated routes when the enumeration",
        "completes (then the optimum is proven), else the arc MILP warm-started from the best",
        "heuristic, else column generation for a bound (120 s in all per instance). Instances:",
        "random subsets of 5, 10, 20, 30 and 48 CHs of the Algorithm 1 clustering of the default",
        "scenario's field with seeds 0-9 (48 = every CH: the paper's scale). The gap is read level",
        'by level (README, "The optimality gap"): CHs short of the served bound, then UAVs above',
        "the proven minimum, then the energy gap (E - E*)/E on the optimal fleet. Two cores, two",
        "instances in parallel (`--jobs 2`): every method ran under the same load.",
        "",
    ]
    timing = HERE / "time.log"
    if timing.exists():
        out += [f"Measured: {timing.read_text().strip()}.", ""]
    notes = HERE / "notes.md"
    if notes.exists():  # the write-up, by hand, from the tables below
        out += [notes.read_text().rstrip(), ""]
    for regime, label in REGIMES.items():
        rows = load(regime)
        if not rows:
            continue
        refs = {r["instance"]: r for r in rows}
        proven = sum(r["ref_proven"] == "True" for r in refs.values())
        out += [
            f"## Regime '{regime}': {label}",
            "",
            f"{len(refs)} instances; the reference is proven optimal on {proven}. Plot: "
            f"[`{regime}/gaps.png`]({regime}/gaps.png); per-size table: `{regime}/summary.csv`; "
            f"every row: `{regime}/gaps.csv`.",
            "",
            markdown_table(per_method(rows), list(per_method(rows)[0].keys())),
            "",
        ]
        sizes = sorted({int(r.get("size") or r["chs"]) for r in rows})
        table = []
        for k in sizes:
            row: dict[str, object] = {"CHs": k}
            for method in ("tabu", "sa", "gls", "pyvrp"):
                items = [
                    r
                    for r in rows
                    if int(r.get("size") or r["chs"]) == k
                    and r["method"] == method
                    and r["budget_s"].startswith("5")
                ]
                if items:
                    row[f"{method} optimal"] = (
                        f"{sum(r['level'] == 'optimal' for r in items)}/{len(items)}"
                    )
            table.append(row)
        out += [
            "Optimal (all three levels) at 5 s per run, by size:",
            "",
            markdown_table(table, list(table[0].keys())),
            "",
        ]
    (HERE / "README.md").write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
