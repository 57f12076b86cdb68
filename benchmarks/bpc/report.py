"""Write benchmarks/bpc/README.md from the CSV files beside it (no solving).

python benchmarks/bpc/report.py
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_meta, read_rows  # noqa: E402

# The 25-customer instances that enumeration + set partitioning (benchmarks/p4_sp) did not
# prove within 60 s: the hard set.
HARD_25 = [
    "C104",
    "C204",
    "R203",
    "R204",
    "R206",
    "R207",
    "R210",
    "R211",
    "RC202",
    "RC203",
    "RC204",
    "RC206",
    "RC207",
    "RC208",
]


def _runs(pattern: str) -> str:
    out = []
    for path in sorted(HERE.glob(pattern)):
        meta = read_meta(path)
        out.append(
            f"- `{meta.get('command')}`: {meta.get('total_s')} s, peak memory "
            f"{meta.get('peak_memory_mb')} MB, load at start {meta.get('load_at_start')}, "
            f"{meta.get('date')}, HiGHS {meta.get('highs')}"
        )
    return "\n".join(out) or "- not run yet"


def _proven(row: dict[str, str]) -> bool:
    return row.get("status") == "optimal"


def solomon_summary(rows: list[dict[str, str]]) -> str:
    lines = []
    for n in sorted({int(r["customers"]) for r in rows}):
        for router in sorted({r["router"] for r in rows}):
            mine = [r for r in rows if int(r["customers"]) == n and r["router"] == router]
            if not mine:
                continue
            proven = [r for r in mine if _proven(r)]
            wrong = [r for r in proven if r.get("matches_published") == "False"]
            times = [float(r["time_s"]) for r in proven]
            limit = mine[0].get("time_limit_s")
            lines.append(
                {
                    "customers": n,
                    "router": router,
                    "instances": len(mine),
                    "proven": len(proven),
                    "proven, not the published value": len(wrong),
                    "time limit s": limit,
                    "median s (proven)": round(statistics.median(times), 2) if times else "",
                    "max s (proven)": round(max(times), 2) if times else "",
                }
            )
    columns = list(lines[0]) if lines else []
    return markdown_table(lines, columns)


def ratios(rows: list[dict[str, str]], ours: str, peer: str) -> str:
    by = {(r["instance"], r["customers"], r["router"]): r for r in rows}
    out = []
    for name in HARD_25:
        a, b = by.get((name, "25", ours)), by.get((name, "25", peer))
        if a is None or b is None:
            continue
        ratio = float(a["time_s"]) / max(float(b["time_s"]), 1e-3)
        out.append(
            {
                "instance": name,
                f"{ours} status": a["status"],
                f"{ours} s": a["time_s"],
                f"{peer} status": b["status"],
                f"{peer} s": b["time_s"],
                "time ratio": round(ratio, 1),
            }
        )
    if not out:
        return "not run yet"
    median = statistics.median(r["time ratio"] for r in out)
    table = markdown_table(out, list(out[0]))
    return f"{table}\n\nMedian time ratio {ours}/{peer} over these {len(out)}: {median:.1f}."


def rerun_table(
    rows: list[dict[str, str]], before: list[dict[str, str]], label: str = "before"
) -> str:
    """Each rerun row's UAVs, bounds and energy beside those of the earlier rows."""
    earlier = {(r["field"], r["deadline_s"]): r for r in before}
    out = []
    for r in rows:
        old = earlier.get((r["field"], r["deadline_s"]))
        if old is None:
            continue
        out.append(
            {
                "field": r["field"],
                "deadline_s": r["deadline_s"],
                "uavs (bound)": f"{r['uavs']} ({r['uavs_bound']})",
                label: f"{old['uavs']} ({old['uavs_bound']})",
                "energy_kj (bound)": f"{r['energy_kj']} ({r['energy_bound_kj'] or '-'})",
                f"{label} ": f"{old['energy_kj']} ({old['energy_bound_kj'] or '-'})",
                "status": r["status"],
                "gap_level": r["gap_level"],
            }
        )
    return markdown_table(out, list(out[0])) if out else "no rerun rows"


UAV_600S_NOTE = (
    "Two of the four are now proven within 600 s: at 160 s in 161.3 s (13 UAVs, 921.9322 "
    "kJ) and at 180 s in 228.7 s (12 UAVs, 865.4241 kJ), both the incumbents the run "
    "before ended with, unproven. At 140 s the energy gap is 0.39 % (0.30 % before): the "
    "root's gap is 2 % there, and the nodes the best-bound search takes next have limits "
    "of about 3 kJ, where a listing holds 1,500-3,000 routes and its MILP takes 1-4 s "
    "(one run of 600 s outside the benchmark: about 80 nodes settled so, the bound still 1030.3 "
    "kJ). At 120 s the vehicles level stays at 20 UAVs against a bound of 19. The target "
    "(proven within 600 s) is met on two of these four rows."
)
UAV_600S_MORE_NOTE = (
    "At 200 and 220 s the field is proven optimal (11 UAVs; 847.5892 kJ in 234.1 s, "
    "844.0106 kJ in 231.1 s); at 220 s both levels ended at their roots (2 nodes in all; "
    "which step closed them is not in the benchmark's rows). At 240 s the vehicles level is proven (11 UAVs) "
    "and the energy gap is 0.42 % (843.239 against 839.6827 kJ). At 120 s all three had "
    "ended with the vehicles level open (13, 12 and 12 UAVs against 11)."
)
UAV_600S_128_NOTE = (
    "Neither row is proven within 600 s, but both vehicles levels are now (16 UAVs at "
    "160 s, 15 at 180 s, one fewer than at 120 s); the energy gaps are 1.22 % and 1.06 %. "
    "The 160 s run took 617.3 s for its limit of 600 s: the 17 s beyond are not "
    "explained (not examined)."
)
SOLOMON_50_NOTE = (
    "Two of the ten are proven, as before: R108 in 30.1 s and 5 nodes (85.5 s and 51 "
    "nodes before; the listing no longer skips a node where a capacity cut's dual is not "
    "0), RC103 in 74.3 s (64.4 s). The eight others are still not proven within 100 s; on "
    "each, the search never left the root (one node): its pricing and cut rounds took the "
    "whole time, so no listing below the root ran, and their differences are those of two "
    "runs of the same root on a shared machine (load 2.71 at the start of this run, with "
    "the UAV run of 600 s beside it)."
)


def solomon_rerun(rows: list[dict[str, str]], before: list[dict[str, str]]) -> str:
    """Each rerun Solomon row's status, bound and time beside the earlier row's."""
    earlier = {(r["instance"], r["customers"], r["router"]): r for r in before}
    out = []
    for r in rows:
        old = earlier.get((r["instance"], r["customers"], r["router"]))
        if old is None:
            continue
        out.append(
            {
                "instance": r["instance"],
                "published": r["published"],
                "objective": r["objective"],
                "bound": r["bound"],
                "status": r["status"],
                "time_s": r["time_s"],
                "before: objective": old["objective"],
                "bound ": old["bound"],
                "status ": old["status"],
                "time_s ": old["time_s"],
                "matches_published": r["matches_published"],
            }
        )
    return markdown_table(out, list(out[0])) if out else "no rerun rows"


def _beside(name: str, before: list[dict[str, str]], label: str) -> str:
    """The rerun table of the CSV ``name`` beside this script, if it was run."""
    path = HERE / name
    return rerun_table(read_rows(path), before, label) if path.exists() else "not run yet"


def main() -> None:
    solomon = read_rows(HERE / "solomon.csv")
    uav = read_rows(HERE / "uav.csv")
    parts = [
        "# Exact P4 beyond enumeration: branch-price-and-cut beside the peer",
        "",
        "Produced by `benchmarks/bpc/run.py` (the commands below; rows in `solomon.csv` and "
        "`uav.csv`, written as each run ends); this page by `python benchmarks/bpc/report.py`. "
        "Two cores, shared with other work while these ran (the load at the start of each "
        "run is given): times are wall-clock, one thread per solver. `bpc` is given its "
        "0.5 s OR-Tools warm start inside the time limit; the peer `vrpsolver` "
        "(VRPSolverEasy 0.1.3) starts from nothing. `matches_published`: the proven optimum "
        "equals the published one.",
        "",
        "## Runs",
        "",
        "The machine facts of the Solomon 25 and 50 runs of `bpc` were overwritten by the "
        "next run of the script (fixed since: the file name now holds the sizes); their "
        "commands were `python benchmarks/bpc/run.py --part solomon --customers 25 "
        "--routers bpc --resume` (17:08 UTC) and `python benchmarks/bpc/run.py --part "
        "solomon --customers 50 --routers bpc --time-limit 100 --resume` (17:10 UTC), on "
        "the code of 3c20896 (completion bounds) with the other runs sharing the cores. The "
        "UAV row of the 128-CH field at 100 s was rerun after `exact` stopped choosing set "
        "partitioning beyond 100,000 routes (its first run: 163 s for the 120 s limit).",
        "",
        _runs("solomon_*_run.json"),
        _runs("uav_*_run.json"),
        "",
        "## Solomon: proven optima",
        "",
        solomon_summary(solomon) if solomon else "not run yet",
        "",
        "## Solomon 25: the instances set partitioning did not prove",
        "",
        ratios(solomon, "bpc", "vrpsolver"),
        "",
        "## Every Solomon row",
        "",
        markdown_table(solomon, list(solomon[0])) if solomon else "not run yet",
        "",
        "## UAV fields (d_th = 400 m)",
        "",
        "`exact` with 120 s per run (the issue's target is 600 s: four rows at that length "
        "are in the next section). "
        "`uavs_bound` is the vehicles level's bound; `energy_bound_kj` is given only when "
        "the vehicles level is proven. The rows not proven on 2026-12-16 were rerun on "
        "2026-12-21 on the code of 53def3d, where branch-price-and-cut gained its root dive "
        "and the listing of the routes in the root's gap (`[BPC.dive]`, `[BPC.enum]` of "
        "`formulations/p4-branch-price-cut.md`), with the same command (`uav_exact_run.json`); "
        "their earlier values are in `uav_2026-12-16.csv` (machine facts in "
        "`uav_2026-12-16_*run.json`) and side by side below. The code differs in more than "
        "these two steps between the two dates, and runs of 120 s are noisy on a shared "
        "machine: a first rerun the same day (the dive alone, not kept) had 11 UAVs on the "
        "90-CH field at 200 s where this one has 13, and 16 UAVs proven on the 128-CH field "
        "at 160 s where this one has 17. Where `nodes` is 2 (one per level), the root pricing took "
        "all its time: the dive, which follows the root, did not run (the 90-CH field at "
        "200 s, run alone: the vehicles level's root converged after about 44 of its 47 s).",
        "",
        markdown_table(uav, list(uav[0])) if uav else "not run yet",
        "",
        "### The rerun rows beside their 2026-12-16 values",
        "",
        rerun_table(uav, read_rows(HERE / "uav_2026-12-16.csv")),
        "",
        "### 600 s per run, the issue's limit",
        "",
        "Four rows of the 90-CH field that 120 s left closest to a proof, with "
        "`--time-limit 600` (command and machine facts in `uav_exact_uav_600s_run.json`, "
        "rows in `uav_600s.csv`), rerun on 2026-12-22 on the code of fb69138, where the "
        "routes in a node's gap are listed below the root too, with the subset-row "
        "penalties in their reduced costs, by compiled code (`[BPC.enum]` of "
        "`formulations/p4-branch-price-cut.md`); beside the run of 2026-12-21 on the code "
        "of ff0a990, which listed the root's gap only, in Python and without the penalties "
        "(`uav_600s_2026-12-21.csv`, `uav_600s_2026-12-21_run.json`; another job of one "
        "process shared the machine during both runs). " + UAV_600S_NOTE,
        "",
        _beside("uav_600s.csv", read_rows(HERE / "uav_600s_2026-12-21.csv"), "2026-12-21"),
        "",
        "### The same rows at 120 s",
        "",
        _beside("uav_600s.csv", uav, "at 120 s"),
        "",
        "### 600 s per run at the longer deadlines",
        "",
        "The 90-CH field at 200, 220 and 240 s with `--time-limit 600` on the code of "
        "fb69138 (`uav_600s_more.csv`, `uav_exact_uav_600s_more_run.json`), beside their "
        "120 s rows above (code of 53def3d). " + UAV_600S_MORE_NOTE,
        "",
        _beside("uav_600s_more.csv", uav, "at 120 s"),
        "",
        "### 600 s per run on the 128-CH field",
        "",
        "The whole 128-CH field at 160 and 180 s with `--time-limit 600` on the code of "
        "b45cd9a (`uav_600s_128.csv`, `uav_exact_uav_600s_128_run.json`), beside their "
        "120 s rows above. " + UAV_600S_128_NOTE,
        "",
        _beside("uav_600s_128.csv", uav, "at 120 s"),
        "",
        "## Solomon 50: the rows unproven in 100 s, with the listing below the root",
        "",
        "The eight 50-customer instances `bpc` did not prove within 100 s, and the two it "
        "took longest to prove, rerun on the code of fb69138 (`solomon_50_node_listing.csv`; "
        "command and machine facts in `solomon_bpc_50_solomon_50_node_listing_run.json`), "
        "beside their rows in `solomon.csv`. " + SOLOMON_50_NOTE,
        "",
        solomon_rerun(read_rows(HERE / "solomon_50_node_listing.csv"), solomon)
        if (HERE / "solomon_50_node_listing.csv").exists()
        else "not run yet",
        "",
    ]
    (HERE / "README.md").write_text("\n".join(parts))


if __name__ == "__main__":
    main()
