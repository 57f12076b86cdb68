"""Benchmark of the best plan (issue 16): the paper's pipeline, each improvement alone, all.

Fields: the default scenario (2,000 sensors, 5 km) and ``--fields`` random fields of 800
sensors on 3.5 km (seeds 1.., dock at the centre), at the deadlines ``--deadlines``
(mission time T_F = deadline + 100 s). Configurations, each in its own process (so that
its peak memory is its own):

- ``paper``: Algorithm 1, Tabu search, every leg at v_u (``milp-uav run --paper``);
- ``paper+exact``: Algorithm 1's CHs, the exact router, fixed speed;
- ``+speeds``: Algorithm 1's CHs, the exact router with least-energy speeds;
- ``+milp``: the P2 MILP's CHs (``--p2-limit`` s), exact router, fixed speed;
- ``+moves``: Algorithm 1's CHs moved along their routes (the route-aware loop), fixed;
- ``best``: the best plan (``milp-uav run --budget B``): all of them together.

Each row: CHs, sensors left unserved, UAVs, energy, whether the routing is proven for
its CHs, wall time and peak memory. Rows are written as each run ends; ``--resume``
skips those already in the CSV.

    python benchmarks/best_plan/run.py --fields 10 --deadlines 60,100,140,180,240 --budget 60
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog, command_line, machine_info, peak_memory_mb  # noqa: E402

CONFIGS = ("paper", "paper+exact", "+speeds", "+milp", "+moves", "best")
FIELDS = [
    "field",
    "deadline_s",
    "config",
    "chs",
    "unserved_sensors",
    "uavs",
    "energy_kj",
    "proven",
    "time_s",
    "peak_mb",
    "valid",
    "error",
]


def scenario_of(field: str, deadline_s: float) -> Any:
    from milp_uav.scenario import Scenario

    sc = Scenario()
    if field != "default":
        seed = int(field.split("-")[1])
        sc = sc.replace(seed=seed, n_sensors=800, width_m=3500.0, height_m=3500.0)
    return sc.replace(deadline_s=deadline_s, mission_time_s=deadline_s + 100.0)


def run_one(field: str, deadline_s: float, config: str, budget_s: float, p2_s: float) -> dict:
    """One configuration in this process; its row."""
    from milp_uav.check import check_solution
    from milp_uav.pipeline import run_pipeline
    from milp_uav.planner import BestPlanOptions, best_plan

    sc = scenario_of(field, deadline_s)
    began = time.perf_counter()
    if config == "best":
        result = best_plan(sc, BestPlanOptions(budget_s))
    elif config == "+milp":
        result = run_pipeline(sc, "milp", "exact", clustering_options={"time_limit_s": p2_s})
    else:
        router = "tabu" if config == "paper" else "exact"
        if config == "+speeds":
            sc = sc.replace(speed_profile="optimal")
        move = "routes" if config == "+moves" else "none"
        result = run_pipeline(sc, "algo1", router, move_chs=move)
    seconds = time.perf_counter() - began
    doc = result.document
    served = {ch for r in doc.routes for ch in r.chs}
    unserved = sum(len(c.members) for c in doc.cluster_heads if c.id not in served)
    info = doc.solver["routing"]
    return {
        "chs": len(doc.cluster_heads),
        "unserved_sensors": unserved,
        "uavs": doc.totals.uavs_used,
        "energy_kj": round(doc.totals.energy_j / 1e3, 3),
        "proven": info.termination.value == "optimal",
        "time_s": round(seconds, 2),
        "peak_mb": peak_memory_mb(),
        "valid": check_solution(doc) == [],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=10, help="random fields besides the default")
    parser.add_argument(
        "--no-default", action="store_true", help="the random fields only, not the default"
    )
    parser.add_argument("--deadlines", default="60,100,140,180,240")
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--budget", type=float, default=60.0, help="the best plan's budget, s")
    parser.add_argument("--p2-limit", type=float, default=36.0, help="+milp's P2 limit, s")
    parser.add_argument("--out", default=str(HERE / "results.csv"))
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # field,deadline,config: a child run
    args = parser.parse_args()
    if args.one:
        field, deadline, config = args.one.split(",")
        try:
            row = run_one(field, float(deadline), config, args.budget, args.p2_limit)
        except Exception as err:  # a failure is a row, never a lost benchmark
            row = {"error": f"{type(err).__name__}: {err}"[:300]}
        print(json.dumps(row))
        return
    log = CsvLog(Path(args.out), FIELDS, resume=args.resume)
    fields = [*([] if args.no_default else ["default"])]
    fields += [f"field-{k}" for k in range(1, args.fields + 1)]
    began = time.perf_counter()
    for field in fields:
        for deadline in (float(d) for d in args.deadlines.split(",")):
            for config in args.configs.split(","):
                key = {"field": field, "deadline_s": deadline, "config": config}
                if log.has(**key):
                    continue
                child = [sys.executable, __file__, "--one", f"{field},{deadline},{config}"]
                child += ["--budget", str(args.budget), "--p2-limit", str(args.p2_limit)]
                out = subprocess.run(child, capture_output=True, text=True, check=False)
                lines = out.stdout.strip().splitlines()
                try:
                    row = json.loads(lines[-1])
                except (IndexError, json.JSONDecodeError):
                    row = {"error": (out.stderr.strip().splitlines() or ["no output"])[-1][:300]}
                log.write({**key, **row})
                print(field, deadline, config, row, flush=True)
    meta = {
        "command": command_line(),
        "machine": machine_info(),
        "total_s": round(time.perf_counter() - began, 1),
    }
    (Path(args.out).with_suffix(".json")).write_text(json.dumps(meta, indent=1) + "\n")


if __name__ == "__main__":
    main()
