"""Write benchmarks/p4_sp/README.md from the CSV files beside it.

python benchmarks/p4_sp/report.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_meta, read_rows  # noqa: E402


def uav_section(uav: list[dict[str, str]]) -> list[str]:
    m = read_meta(HERE / "uav_run.json")
    out = [
        "## (a) UAV fields from the default scenario",
        "",
        f"`{m.get('command', 'python benchmarks/p4_sp/run.py --part uav --time-limit 60')}` "
        f"(last run: {m.get('total_s', '?')} s, peak memory {m.get('peak_memory_mb', '?')} MB; "
        "the file was filled over several resumed runs). Algorithm 1 on the field of seed 1; "
        "`paper-30` and `range400-90` are fixed random subsets of 30 and 90 CHs; `range400-128` is "
        "the whole d_th = 400 m field. Deadlines 60-240 s at 3500 mAh, then batteries 1500-3000 mAh "
        "at 140 s. Set partitioning over the enumerated routes, warm-started from OR-Tools GLS (2 s), "
        "60 s for all levels; `routes` counts CH subsets after dominance.",
        "",
        markdown_table(uav, list(uav[0])),  # every column of uav.csv
        "",
    ]
    for name in dict.fromkeys(r["field"] for r in uav):
        group = [r for r in uav if r["field"] == name]
        proven = [r for r in group if r["status"] == "optimal"]
        slowest = max((float(r["time_s"]) for r in proven), default=0.0)
        within = sum(float(r["time_s"]) <= 60 for r in proven)
        better = sum(
            int(r["uavs"]) < int(r["warm_start_uavs"])
            or float(r["energy_kj"]) < float(r["warm_start_energy_kj"]) - 1e-6
            for r in proven
        )
        out.append(
            f"- `{name}` ({group[0]['chs']} CHs): {len(proven)} of {len(group)} proven optimal, "
            f"{within} within 60 s, the slowest in {slowest:g} s; the optimum uses fewer UAVs or "
            f"less energy than the GLS warm start on {better} of {len(proven)}."
        )
    return out


def solomon_section(sol: list[dict[str, str]]) -> list[str]:
    m = read_meta(HERE / "solomon_run.json")
    proven = [r for r in sol if r["status"] == "optimal"]
    out = [
        "## (b) Solomon, 25 customers",
        "",
        f"`{m.get('command', 'python benchmarks/p4_sp/run.py --part solomon')}` "
        f"({m.get('total_s', '?')} s in all, peak memory {m.get('peak_memory_mb', '?')} MB). "
        "OR-Tools GLS (2 s) for a warm start, then enumeration (at most 200,000 routes and "
        "20 s); when it completes, set partitioning (`sp`); otherwise column generation with "
        "half the time limit (`cg`) and, when that does not prove, the arc MILP warm-started "
        "from the better of the two with the other half (`cg+milp`), keeping the better "
        "incumbent and the better bound. `time_s` counts all of it. The file was filled in "
        "two passes: a first pass without the GLS warm start and keeping the column "
        "generation incumbent (`solomon_first_pass.csv`, `solomon_first_pass_run.json`) proved "
        "34; its 22 unproven instances were rerun as described (the command above).",
        "",
        markdown_table(sol, [c for c in sol[0] if c != "customers"]),
        "",
        f"- **{len(proven)} of {len(sol)} proven optimal; every proven value equals the published "
        f"optimum: {all(r['matches_published'] == 'True' for r in proven)} "
        f"({sum(r['matches_published'] == 'True' for r in proven)} of {len(proven)}).**",
    ]
    for prefix in ("C1", "R1", "RC1", "C2", "R2", "RC2"):
        group = [
            r
            for r in sol
            if r["instance"].startswith(prefix)
            and r["instance"][len(prefix)].isdigit()
            and len(r["instance"]) == len(prefix) + 2
        ]
        if group:
            done = [r for r in group if r["status"] == "optimal"]
            slowest = max((float(r["time_s"]) for r in done), default=0.0)
            out.append(
                f"- {prefix}: {len(done)} of {len(group)} proven, the slowest in {slowest:g} s."
            )
    return out


def main() -> None:
    out = [
        "# Exact P4 at the paper's scale: enumeration and set partitioning",
        "",
        "Produced by `benchmarks/p4_sp/run.py` (commands below); raw rows in the CSV files beside "
        "this page, machine facts and times in `*_run.json`; this page by "
        "`python benchmarks/p4_sp/report.py`. Two cores.",
        "",
    ]
    uav = read_rows(HERE / "uav.csv")
    if uav:
        out += [*uav_section(uav), ""]
    sol = read_rows(HERE / "solomon.csv")
    if sol:
        out += [*solomon_section(sol), ""]
    notes = HERE / "notes.md"
    if notes.exists():
        out += [notes.read_text().rstrip(), ""]
    (HERE / "README.md").write_text("\n".join(out).rstrip() + "\n")


if __name__ == "__main__":
    main()
