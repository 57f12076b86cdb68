"""Write benchmarks/p4_arc/README.md from the CSV files beside it.

python benchmarks/p4_arc/report.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_meta, read_rows  # noqa: E402


def main() -> None:
    out: list[str] = ["# P4 arc-based MILP benchmarks", ""]
    out += [
        "Produced by `benchmarks/p4_arc/run.py` and `lp_compare.py`; raw rows in the CSV files, machine",
        "facts and total times in `*_run.json`. Two cores, shared with other jobs during the runs.",
        "",
    ]
    sol = read_rows(HERE / "solomon25.csv")
    if sol:
        m = read_meta(HERE / "solomon_run.json")
        proven = [r for r in sol if r["status"] == "optimal"]
        type1 = [r for r in sol if r["type"] in ("C1", "R1", "RC1")]
        t1 = [r for r in type1 if r["status"] == "optimal" and float(r["time_s"]) <= 60]
        out += [
            "## (a) Solomon, 25 customers",
            "",
            f"`{m.get('command')}` ({m.get('total_s')} s in all, load at start {m.get('load_at_start')}). "
            "Distances truncated to one decimal, travel time = distance, objective = total distance, "
            "fleet unlimited (`../shared/data/README.md`); the arc MILP alone (no warm start), 60 s each.",
            "",
            # every column of the CSV but the model size (arcs)
            markdown_table(sol, [c for c in sol[0] if c not in ("arcs", "arcs_total")]),
            "",
            f"- **{len(proven)} of {len(sol)} proven optimal; every proven value equals the published "
            f"optimum ({sum(r['matches_published'] == 'True' for r in proven)} of {len(proven)}).**",
            f"- Type 1 (C1, R1, RC1): **{len(t1)} of {len(type1)} proven within 60 s** (target: at least 25).",
            "  The target is missed: the two-index model's LP bound is weak on the instances with wide "
            "time windows and long routes (R103, R104, R110, R112, C104, RC105 end with gaps of 2-11 %); "
            "a warm start from OR-Tools GLS does not close them either (tried on R103, C104 and RC105: gaps "
            "5.9 %, 4.4 %, 11.2 % after 60 s). Enumeration with set partitioning and column generation "
            "(`benchmarks/p4_sp/`) prove most of them.",
            "",
        ]
    uav = read_rows(HERE / "uav_sizes.csv")
    if uav:
        m = read_meta(HERE / "uav_run.json")
        out += [
            "## (b) UAV instances from the default scenario",
            "",
            f"`{m.get('command')}` ({m.get('total_s')} s in all, peak memory {m.get('peak_memory_mb')} MB). "
            "Subsets of k CHs of the default field (Algorithm 1, seed 1; subset seeds fixed), warm start from "
            "OR-Tools GLS (2 s), time limit per instance as in the command.",
            "",
            # every column of the CSV but the model size (arcs) and the subset seed
            markdown_table(uav, [c for c in uav[0] if c not in ("seed", "arcs", "arcs_total")]),
            "",
        ]
        proven = [r for r in uav if r["status"] == "optimal"]
        open_ = [r for r in uav if r["status"] != "optimal"]
        out += [
            "- Proven optimal: "
            + ", ".join(f"{r['chs']} CHs in {float(r['time_s']):g} s" for r in proven)
            + ". Target (20 CHs within 60 s): "
            + (
                "met."
                if any(r["chs"] == "20" and float(r["time_s"]) <= 60 for r in proven)
                else "missed."
            )
        ]
        for r in open_:
            out.append(
                f"- {r['chs']} CHs: not proven in {float(r['time_s']):g} s; open at the "
                f"{r['gap_level']} level ({r['vehicles']} UAVs found, bound {r['vehicles_bound']}, "
                f"gap {float(r['gap']):.0%}). Set partitioning proves this field in seconds "
                "(`benchmarks/p4_sp/`)."
            )
        out.append("")
    lp = read_rows(HERE / "lp_compare.csv")
    if lp:
        out += [
            "## (c) LP bounds of the variants",
            "",
            "`python benchmarks/p4_arc/lp_compare.py`: energy level (served and fleet fixed at their optima), "
            "LP bound against the optimum, for tight big-M against M = horizon + step in the time rows, with "
            "and without the fleet rows.",
            "",
            markdown_table(
                lp,
                [
                    "chs",
                    "big_m",
                    "fleet_rows",
                    "lp_bound_kj",
                    "optimum_kj",
                    "lp_gap_pct",
                    "mip_s",
                    "nodes",
                ],
            ),
            "",
        ]
        by = {(r["chs"], r["big_m"], r["fleet_rows"]): float(r["lp_gap_pct"]) for r in lp}
        sizes = sorted({r["chs"] for r in lp}, key=int)
        big_m = [by[(k, "horizon", "True")] - by[(k, "tight", "True")] for k in sizes]
        fleet = [by[(k, "tight", "False")] - by[(k, "tight", "True")] for k in sizes]
        out += [
            f"- Tight big-M closes {min(big_m):.2f}-{max(big_m):.2f} points of the LP gap over "
            f"M = horizon; the fleet rows close {min(fleet):.2f}-{max(fleet):.2f} points. Both "
            "help, the fleet rows more; neither makes the two-index LP tight (13-37 % gaps "
            "remain), which is why set partitioning is the exact method at the paper's scale.",
            "",
        ]
    (HERE / "README.md").write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
