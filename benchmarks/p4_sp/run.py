"""Benchmark of exact P4 at the paper's scale (issue 5): enumeration + set partitioning.

(a) uav: fields from the default scenario (M = 2000, Algorithm 1) with about 48 CHs
    (d_th = 600 m), about 30 CHs (a 30-CH subset) and 90 CHs (a 90-CH subset of the
    d_th = 400 m field, whose Algorithm 1 clustering has 128 CHs; the whole 128-CH field
    is run for deadlines up to 140 s only, where it already stops proving); deadlines
    60-240 s and batteries 1500-3500 mAh: routes enumerated, time, proven optimum or
    bound and gap.
(b) solomon: the Solomon 25- and 50-customer instances with every published optimum:
    set partitioning when the enumeration completes, else column generation, else the
    arc MILP; how many optima are proven and how fast.

    python benchmarks/p4_sp/run.py --part uav --time-limit 60
    python benchmarks/p4_sp/run.py --part solomon --time-limit 60 --customers 25,50
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog, command_line, machine_info, peak_memory_mb  # noqa: E402

UAV_FIELDS = [
    "field",
    "chs",
    "deadline_s",
    "battery_mah",
    "routes",
    "enumeration_s",
    "enumeration_complete",
    "status",
    "served",
    "uavs",
    "uavs_bound",
    "energy_kj",
    "energy_bound_kj",
    "gap",
    "gap_level",
    "time_s",
    "warm_start_uavs",
    "warm_start_energy_kj",
]
SOLOMON_FIELDS = [
    "instance",
    "customers",
    "published",
    "method",
    "objective",
    "bound",
    "status",
    "gap",
    "time_s",
    "routes",
    "matches_published",
]


def uav(args: argparse.Namespace) -> None:
    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.routing import route
    from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning
    from milp_uav.scenario import Scenario

    log = CsvLog(HERE / "uav.csv", UAV_FIELDS, resume=args.resume)
    base = Scenario()
    range400 = base.replace(range_m=400.0)
    # name: (scenario, CH subset size or None, longest deadline run)
    fields = {
        "paper-48": (base, None, None),
        "paper-30": (base, 30, None),
        "range400-90": (range400, 90, None),
        "range400-128": (range400, None, 140.0),
    }
    for name, (sc, subset, longest) in fields.items():
        clustering = cluster(sc, generate_field(sc), "algo1")
        chs = clustering.ch_positions
        if subset is not None:
            chs = chs[np.sort(np.random.default_rng(7).choice(len(chs), subset, replace=False))]
        grid = [(d, 3500.0) for d in args.deadlines] + [
            (140.0, b) for b in args.batteries if b != 3500.0
        ]
        for deadline, battery in grid:
            if longest is not None and (deadline > longest or battery != 3500.0):
                continue
            if log.has(field=name, deadline_s=deadline, battery_mah=battery):
                continue
            scenario = sc.replace(deadline_s=deadline, battery_mah=battery)
            inst = uav_routing_instance(scenario, chs, name=name)
            warm = route(inst, "gls", time_limit_s=2.0)
            start = time.perf_counter()
            sol = solve_set_partitioning(
                inst,
                SetPartitioningOptions(time_limit_s=args.time_limit, threads=args.threads),
                warm_start=warm,
            )
            elapsed = time.perf_counter() - start
            d = sol.info.details
            levels = d.get("levels", {})
            log.write(
                {
                    "field": name,
                    "chs": len(chs),
                    "deadline_s": deadline,
                    "battery_mah": battery,
                    "routes": d.get("routes"),
                    "enumeration_s": d.get("enumeration_s"),
                    "enumeration_complete": d.get("enumeration_complete"),
                    "status": sol.info.termination.value,
                    "served": sol.value.served,
                    "uavs": sol.value.vehicles,
                    "uavs_bound": levels.get("vehicles", {}).get("bound"),
                    "energy_kj": round(sol.value.cost / 1e3, 4),
                    "energy_bound_kj": None
                    if sol.info.best_bound is None
                    else round(sol.info.best_bound / 1e3, 4),
                    "gap": sol.info.gap,
                    "gap_level": d.get("gap_level"),
                    "time_s": round(elapsed, 2),
                    "warm_start_uavs": warm.value.vehicles,
                    "warm_start_energy_kj": round(warm.value.cost / 1e3, 4),
                }
            )
            print(name, len(chs), deadline, battery, sol.info.summary(), flush=True)


def solomon(args: argparse.Namespace) -> None:
    from milp_uav.datasets import require_data_dir
    from milp_uav.objective import relative_gap
    from milp_uav.problems.solomon import read_solomon
    from milp_uav.routing import route
    from milp_uav.routing.column_generation import ColumnGenerationOptions, solve_column_generation
    from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes
    from milp_uav.routing.exact import ArcMilpOptions, solve_arc_milp
    from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning

    data = require_data_dir()
    with (data / "solomon_optimal.csv").open() as handle:
        published = {
            (r["instance"], int(r["customers"])): float(r["optimal_distance"])
            for r in csv.DictReader(handle)
        }
    log = CsvLog(HERE / "solomon.csv", SOLOMON_FIELDS, resume=args.resume)
    for n in args.customers:
        for (name, customers), optimum in sorted(published.items()):
            if customers != n or log.has(instance=name, customers=n):
                continue
            inst = read_solomon(data / "solomon" / f"{name}.txt", customers=n)
            start = time.perf_counter()
            warm = route(inst, "gls", time_limit_s=2.0)
            warm = warm if warm.value.feasible else None
            routes = enumerate_routes(inst, EnumerationBudget(max_routes=200_000, max_seconds=20))
            if routes.complete:
                method = "sp"
                sol = solve_set_partitioning(
                    inst,
                    SetPartitioningOptions(time_limit_s=args.time_limit, threads=args.threads),
                    warm_start=warm,
                    route_set=routes,
                )
            else:
                method = "cg"
                sol = solve_column_generation(
                    inst,
                    ColumnGenerationOptions(time_limit_s=args.time_limit / 2, threads=args.threads),
                    warm_start=warm,
                )
                if not sol.info.proven_optimal:
                    method = "cg+milp"
                    best = sol if sol.value.feasible else warm
                    arc = solve_arc_milp(
                        inst,
                        ArcMilpOptions(time_limit_s=args.time_limit / 2, threads=args.threads),
                        warm_start=best,
                    )
                    # the better incumbent of the two, and the better of their valid bounds
                    bounds = [
                        b for b in (arc.info.best_bound, sol.info.best_bound) if b is not None
                    ]
                    if arc.info.proven_optimal or (
                        arc.value.feasible
                        and (not sol.value.feasible or arc.value.cost < sol.value.cost)
                    ):
                        sol = arc
                    if bounds and not sol.info.proven_optimal:
                        sol.info.details["combined_bound"] = max(bounds)
            elapsed = time.perf_counter() - start
            info = sol.info
            log.write(
                {
                    "instance": name,
                    "customers": n,
                    "published": optimum,
                    "method": method,
                    "objective": round(sol.value.cost, 6) if sol.routes else None,
                    "bound": info.details.get("combined_bound", info.best_bound),
                    "status": info.termination.value,
                    "gap": relative_gap(sol.value.cost, info.details["combined_bound"])
                    if "combined_bound" in info.details and sol.routes
                    else info.gap,
                    "time_s": round(elapsed, 2),
                    "routes": len(routes),
                    "matches_published": abs(sol.value.cost - optimum) < 1e-6
                    if info.proven_optimal
                    else "",
                }
            )
            print(name, n, optimum, method, info.summary(), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--part", choices=("uav", "solomon"), required=True)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--deadlines",
        type=lambda s: [float(x) for x in s.split(",")],
        default=[60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0, 220.0, 240.0],
    )
    parser.add_argument(
        "--batteries",
        type=lambda s: [float(x) for x in s.split(",")],
        default=[1500.0, 2000.0, 2500.0, 3000.0, 3500.0],
    )
    parser.add_argument("--customers", type=lambda s: [int(x) for x in s.split(",")], default=[25])
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    started = time.perf_counter()
    info = {"command": command_line(), **machine_info()}
    {"uav": uav, "solomon": solomon}[args.part](args)
    info["total_s"] = round(time.perf_counter() - started, 1)
    info["peak_memory_mb"] = peak_memory_mb()
    (HERE / f"{args.part}_run.json").write_text(json.dumps(info, indent=1) + "\n")


if __name__ == "__main__":
    main()
