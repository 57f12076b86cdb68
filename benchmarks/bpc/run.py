"""Benchmark of exact P4 beyond enumeration (issue 15): branch-price-and-cut and the peer.

(a) solomon: the Solomon instances with a published optimum (25, 50 and 100 customers),
    each router given the same time limit (by size); proven or not, bound, gap, time,
    nodes. The peer (``vrpsolver``, VRPSolverEasy's branch-cut-and-price) runs beside
    milp-uav's routers on the same instances when it is installed.
(b) uav: the d_th = 400 m fields of ``benchmarks/p4_sp`` (a 90-CH subset and the whole
    128-CH field) at deadlines 60-240 s, 3500 mAh.

Each (instance, router) row is written as soon as it finishes; ``--resume`` skips rows
already in the CSV.

    python benchmarks/bpc/run.py --part solomon --customers 25 --routers bpc,vrpsolver
    python benchmarks/bpc/run.py --part uav --routers bpc
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog, command_line, machine_info, peak_memory_mb  # noqa: E402

SOLOMON_FIELDS = [
    "instance",
    "customers",
    "router",
    "published",
    "objective",
    "bound",
    "status",
    "gap",
    "time_s",
    "time_limit_s",
    "nodes",
    "path",
    "matches_published",
    "error",
]
UAV_FIELDS = [
    "field",
    "chs",
    "deadline_s",
    "router",
    "status",
    "served",
    "uavs",
    "uavs_bound",
    "energy_kj",
    "energy_bound_kj",
    "gap",
    "gap_level",
    "time_s",
    "nodes",
    "path",
    "error",
]
DEFAULT_LIMITS = {25: 60.0, 50: 300.0, 100: 600.0}


def _nodes(details: dict[str, Any]) -> int | None:
    counts = [v["nodes"] for k, v in details.items() if k.startswith("bpc_") and "nodes" in v]
    return sum(counts) if counts else None


def _run(inst: Any, router: str, limit: float) -> tuple[Any, float, str]:
    from milp_uav.routing import route

    start = time.perf_counter()
    try:
        sol = route(inst, router, time_limit_s=limit)
    except Exception as err:  # a refusal or a crash is a row of its own
        return None, time.perf_counter() - start, f"{type(err).__name__}: {err}"[:200]
    return sol, time.perf_counter() - start, ""


def solomon(args: argparse.Namespace) -> None:
    from milp_uav.datasets import require_data_dir
    from milp_uav.problems.solomon import read_solomon

    data = require_data_dir()
    with (data / "solomon_optimal.csv").open() as handle:
        published = {
            (r["instance"], int(r["customers"])): float(r["optimal_distance"])
            for r in csv.DictReader(handle)
        }
    log = CsvLog(HERE / (args.out or "solomon.csv"), SOLOMON_FIELDS, resume=args.resume)
    for n in args.customers:
        limit = args.time_limit or DEFAULT_LIMITS.get(n, 600.0)
        for (name, customers), optimum in sorted(published.items()):
            if customers != n or (args.instances and name not in args.instances):
                continue
            inst = read_solomon(data / "solomon" / f"{name}.txt", customers=n)
            for router in args.routers:
                if log.has(instance=name, customers=n, router=router):
                    continue
                sol, elapsed, error = _run(inst, router, limit)
                row: dict[str, Any] = {
                    "instance": name,
                    "customers": n,
                    "router": router,
                    "published": optimum,
                    "time_s": round(elapsed, 2),
                    "time_limit_s": limit,
                    "error": error,
                }
                if sol is not None:
                    info = sol.info
                    row |= {
                        "objective": round(sol.value.cost, 6) if sol.routes else None,
                        "bound": info.best_bound,
                        "status": info.termination.value,
                        "gap": info.gap,
                        "nodes": _nodes(info.details),
                        "path": info.details.get("exact_path", ""),
                        "matches_published": abs(sol.value.cost - optimum) < 1e-6
                        if info.proven_optimal
                        else "",
                    }
                log.write(row)
                print(name, n, router, row.get("status"), row["time_s"], error, flush=True)


def uav(args: argparse.Namespace) -> None:
    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.scenario import Scenario

    log = CsvLog(HERE / (args.out or "uav.csv"), UAV_FIELDS, resume=args.resume)
    range400 = Scenario().replace(range_m=400.0)
    clustering = cluster(range400, generate_field(range400), "algo1")
    whole = clustering.ch_positions
    pick = np.sort(np.random.default_rng(7).choice(len(whole), 90, replace=False))
    fields = {"range400-90": whole[pick], "range400-128": whole}  # as benchmarks/p4_sp
    for name, chs in fields.items():
        if args.fields and name not in args.fields:
            continue
        for deadline in args.deadlines:
            scenario = range400.replace(deadline_s=deadline, battery_mah=3500.0)
            inst = uav_routing_instance(scenario, chs, name=name)
            for router in args.routers:
                if log.has(field=name, deadline_s=deadline, router=router):
                    continue
                sol, elapsed, error = _run(inst, router, args.time_limit or 600.0)
                row: dict[str, Any] = {
                    "field": name,
                    "chs": len(chs),
                    "deadline_s": deadline,
                    "router": router,
                    "time_s": round(elapsed, 2),
                    "error": error,
                }
                if sol is not None:
                    d = sol.info.details
                    bound = sol.info.best_bound
                    row |= {
                        "status": sol.info.termination.value,
                        "served": sol.value.served,
                        "uavs": sol.value.vehicles,
                        "uavs_bound": d.get("levels", {}).get("vehicles", {}).get("bound"),
                        "energy_kj": round(sol.value.cost / 1e3, 4),
                        "energy_bound_kj": None if bound is None else round(bound / 1e3, 4),
                        "gap": sol.info.gap,
                        "gap_level": d.get("gap_level"),
                        "nodes": _nodes(d),
                        "path": d.get("exact_path", ""),
                    }
                log.write(row)
                print(name, deadline, router, row.get("status"), row["time_s"], error, flush=True)


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--part", choices=("uav", "solomon"), required=True)
    parser.add_argument("--routers", type=lambda s: s.split(","), default=["bpc"])
    parser.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="default: by size (25: 60 s, 50: 300 s, 100: 600 s; uav 600 s)",
    )
    parser.add_argument("--customers", type=lambda s: [int(x) for x in s.split(",")], default=[25])
    parser.add_argument("--instances", type=lambda s: s.split(","), default=None)
    parser.add_argument(
        "--deadlines",
        type=_floats,
        default=[60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0, 220.0, 240.0],
    )
    parser.add_argument(
        "--fields",
        type=lambda s: s.split(","),
        default=None,
        help="uav: only these fields (range400-90, range400-128; default both)",
    )
    parser.add_argument(
        "--out", default=None, help="the CSV beside this script (uav.csv, solomon.csv)"
    )
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    started = time.perf_counter()
    info = {"command": command_line(), **machine_info()}
    {"uav": uav, "solomon": solomon}[args.part](args)
    info["total_s"] = round(time.perf_counter() - started, 1)
    info["peak_memory_mb"] = peak_memory_mb()
    suffix = "_".join(args.routers)
    if args.part == "solomon":
        suffix += "_" + "_".join(str(n) for n in args.customers)
    if args.out:
        suffix += "_" + Path(args.out).stem
    (HERE / f"{args.part}_{suffix}_run.json").write_text(json.dumps(info, indent=1) + "\n")


if __name__ == "__main__":
    main()
