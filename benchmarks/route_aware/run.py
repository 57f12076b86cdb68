"""Benchmark of route-aware clustering (issue 16, part 3) on the default scenario.

Each case clusters the paper's field (``Scenario()``, seed 1), routes it exactly, then runs
the route-aware loop (``run_pipeline(..., move_chs="routes")``: move the CH sites along the
routes by the SOCP, join two routes where the moved sites let them, re-route, while the
plan improves; ``dock+routes`` starts from the sites moved towards the dock), with a
budget of 300 s; one process per case, so that its peak memory is its own. The final
plan goes through the independent checker (the pipeline's document). Rows are written as
each case finishes (``cases.csv``); the loop's rounds go to
``rounds.csv``; machine facts to ``run.json``.

    python benchmarks/route_aware/run.py                  # every case
    python benchmarks/route_aware/run.py --cases milp     # some of them
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog, command_line, machine_info, peak_memory_mb  # noqa: E402

# name: (clustering method, its options, --move-chs)
CASES = {
    "algo1": ("algo1", {}, "routes"),
    "algo1-short": ("algo1-short", {}, "routes"),
    "milp": ("milp", {"time_limit_s": 30.0}, "routes"),
    "milp-dock": ("milp", {"time_limit_s": 30.0}, "dock+routes"),
}
BUDGET_S = 300.0
FIELDS = [
    "case",
    "clustering",
    "move_chs",
    "chs",
    "clustering_s",
    "router",
    "uavs_before",
    "energy_before_kj",
    "served_before",
    "uavs_after",
    "energy_after_kj",
    "served_after",
    "rounds",
    "rounds_improved",
    "moved_chs",
    "total_move_m",
    "loop_s",
    "total_s",
    "stopped",
    "check_violations",
    "peak_mb",
]
ROUND_FIELDS = ["case", "round", "served", "uavs", "energy_kj", "elapsed_s", "improved", "note"]


def one_case(name: str) -> dict[str, object]:
    """Run one case in this process; its row and its rounds."""
    from milp_uav.check import check_solution
    from milp_uav.pipeline import run_pipeline
    from milp_uav.scenario import Scenario

    method, options, move = CASES[name]
    began = time.perf_counter()
    result = run_pipeline(
        Scenario(),
        method,
        "exact",
        clustering_options=dict(options),
        move_chs=move,
        improve_options={"budget_s": BUDGET_S},
    )
    total = time.perf_counter() - began
    history = result.routing.info.details["improvement_history"]
    details = result.clustering.info.details
    row = {
        "case": name,
        "clustering": method,
        "move_chs": move,
        "chs": result.clustering.n_chs,
        "clustering_s": round(result.timings_s["clustering"], 2),
        "router": "exact",
        "uavs_before": history[0]["uavs"],
        "energy_before_kj": round(history[0]["energy_j"] / 1e3, 2),
        "served_before": history[0]["served"],
        "uavs_after": result.document.totals.uavs_used,
        "energy_after_kj": round(result.document.totals.energy_j / 1e3, 2),
        "served_after": result.document.totals.chs_visited,
        "rounds": len(history) - 1,
        "rounds_improved": sum(1 for r in history[1:] if r["improved"]),
        "moved_chs": details.get("moved_chs_count"),
        "total_move_m": round(float(details.get("total_move_m", 0.0)), 1),
        "loop_s": round(result.timings_s["routing"], 2),
        "total_s": round(total, 2),
        "stopped": result.routing.info.details["improvement_stopped"],
        "check_violations": len(check_solution(result.document)),
        "peak_mb": peak_memory_mb(),
    }
    rounds = [
        {
            "case": name,
            "round": r["round"],
            "served": r["served"],
            "uavs": r["uavs"],
            "energy_kj": round(r["energy_j"] / 1e3, 3),
            "elapsed_s": round(r["elapsed_s"], 2),
            "improved": r["improved"],
            "note": r["note"],
        }
        for r in history
    ]
    return {"row": row, "rounds": rounds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # run one case here, print JSON
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one_case(args.one)))
        return
    cases = CsvLog(HERE / "cases.csv", FIELDS)
    rounds = CsvLog(HERE / "rounds.csv", ROUND_FIELDS)
    meta = {"command": command_line(), "machine": machine_info()}
    began = time.perf_counter()
    for name in args.cases.split(","):
        out = subprocess.run(
            [sys.executable, __file__, "--one", name], capture_output=True, text=True, check=True
        )
        result = json.loads(out.stdout.strip().splitlines()[-1])
        cases.write(result["row"])
        for r in result["rounds"]:
            rounds.write(r)
        print(result["row"], flush=True)
    meta["total_s"] = round(time.perf_counter() - began, 1)
    (HERE / "run.json").write_text(json.dumps(meta, indent=2) + "\n")


if __name__ == "__main__":
    main()
