"""The exact P2 region by region (``regions="on"``) on large fields, beside the whole-field solve.

Fields at the paper's density (2000 sensors per 25 km^2: side = 5 km * sqrt(M / 2000)),
d_th = 600 m, F = 120 (Table I), seed 1. Each case runs in a process of its own, so that
its peak memory (the process and its workers) is its own; every clustering is checked
here independently (every sensor assigned, within d_th of its CH, no CH above F).

    python benchmarks/p2_regions/run.py --sensors 8000 32000 --per-region 60
    python benchmarks/p2_regions/run.py --sensors 8000 --mode whole --time-limit 240
    python benchmarks/p2_regions/run.py --table

``--per-region S`` gives the whole call S seconds per region (``--time-limit`` overrides).
The same case from the command line:

    milp-uav cluster --method milp --regions on --time-limit 240 \\
        --set field.n_sensors=8000 --set field.width_m=10000 --set field.height_m=10000
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import (  # noqa: E402
    CsvLog,
    command_line,
    machine_info,
    markdown_table,
    read_rows,
)

FIELDS = [
    "sensors",
    "side_m",
    "mode",
    "workers",
    "regions",
    "time_limit_s",
    "chs",
    "bound",
    "gap",
    "sum_of_region_bounds",
    "capacity_bound",
    "termination",
    "wall_s",
    "cpu_s",
    "peak_mb",
    "valid",
    "load_1min",
]
CSV = HERE / "results.csv"
REGIONS_CSV = HERE / "regions.csv"
REGION_FIELDS = [
    "sensors",
    "workers",
    "region",
    "sensors_in_region",
    "interior_sensors",
    "chs",
    "region_bound",
    "interior_bound",
    "interior_lp_converged",
    "termination",
    "formulation",
    "solve_s",
    "interior_lp_s",
]

INTERIOR_FIELDS = [
    "sensors",
    "region",
    "interior_sensors",
    "capacity_bound",
    "interior_lp",
    "bound",
    "interior_lp_converged",
    "wall_s",
    "peak_mb",
]


def side_m(sensors: int) -> float:
    return 5000.0 * math.sqrt(sensors / 2000)


def one_case(sensors: int, mode: str, time_limit: float, workers: int) -> dict[str, object]:
    """Solve one case in this process and return its row (with the regions' records)."""
    import resource

    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.scenario import Scenario

    side = side_m(sensors)
    scenario = Scenario().replace(
        **{"field.n_sensors": sensors, "field.width_m": side, "field.height_m": side}
    )
    field = generate_field(scenario)
    load = os.getloadavg()[0]  # of the other jobs on the machine, mostly
    began = time.perf_counter()
    options: dict[str, object] = {"time_limit_s": time_limit}
    if mode == "regions":
        options.update(regions="on", workers=workers)
    clustering = cluster(scenario, field, "milp", **options)  # type: ignore[arg-type]
    wall = time.perf_counter() - began
    info = clustering.info
    assert info is not None
    r, f = scenario.cluster.range_m, scenario.cluster.capacity
    a = clustering.assignment
    d = np.linalg.norm(field.sensors - clustering.ch_positions[np.maximum(a, 0)], axis=1)
    sizes = np.bincount(a[a >= 0], minlength=clustering.n_chs)
    valid = bool((a >= 0).all() and (d <= r * (1 + 1e-9)).all() and sizes.max() <= f)
    peak = max(
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
    )
    cpu = sum(
        getattr(resource.getrusage(who), part)
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        for part in ("ru_utime", "ru_stime")
    )
    details = info.details
    return {
        "sensors": sensors,
        "side_m": round(side, 1),
        "mode": mode,
        "workers": workers if mode == "regions" else 1,
        "regions": len(details.get("regions", [])) or 1,
        "time_limit_s": time_limit,
        "chs": clustering.n_chs,
        "bound": info.best_bound,
        "gap": None if info.gap is None else round(info.gap, 4),
        "sum_of_region_bounds": details.get("sum_of_region_bounds"),
        "capacity_bound": math.ceil(sensors / f),
        "termination": info.termination.value,
        "wall_s": round(wall, 1),
        "cpu_s": round(cpu, 1),
        "peak_mb": round(peak / 1024.0, 1),
        "valid": valid,
        "load_1min": round(load, 2),
        "region_records": details.get("regions", []),
    }


def interior_lp(sensors: int, regions: list[int], time_limit: float) -> None:
    """Each named region's interior LP bound run to convergence (or ``time_limit``), to see
    how much of the gap is the LP's time share and how much the band left out."""
    import resource

    import numpy as np

    from milp_uav.clustering.regions import interior_bound, region_grid
    from milp_uav.field import generate_field
    from milp_uav.scenario import Scenario

    side = side_m(sensors)
    scenario = Scenario().replace(
        **{"field.n_sensors": sensors, "field.width_m": side, "field.height_m": side}
    )
    field = generate_field(scenario)
    grid = region_grid(field)
    of = grid.region_of(field.sensors)
    r, f = scenario.cluster.range_m, scenario.cluster.capacity
    for k in regions:
        members = np.flatnonzero(of == k)
        inner = field.sensors[members][grid.interior(field.sensors[members], k, r)]
        began = time.perf_counter()
        bound, record = interior_bound(inner, r, f, inner, time_limit)  # a disc per sensor to start
        row = {
            "sensors": sensors,
            "region": k,
            "interior_sensors": len(inner),
            "bound": bound,
            "capacity_bound": math.ceil(len(inner) / f),
            **record,
            "wall_s": round(time.perf_counter() - began, 1),
            "peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        }
        print(json.dumps(row), flush=True)
        with (HERE / "interior_lp.jsonl").open("a") as handle:
            handle.write(json.dumps(row) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sensors", type=int, nargs="+", default=[8000, 32000])
    p.add_argument("--mode", choices=("regions", "whole"), default="regions")
    p.add_argument("--per-region", type=float, default=60.0)
    p.add_argument("--time-limit", type=float, default=None)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument(
        "--memory-limit-gb",
        type=float,
        default=None,
        help="address-space limit of each case (a case beyond it is recorded as failed)",
    )
    p.add_argument(
        "--interior-lp",
        type=int,
        nargs="+",
        metavar="K",
        help="run these regions' interior LP bounds alone, to convergence or --time-limit",
    )
    p.add_argument("--table", action="store_true", help="print the README's tables")
    p.add_argument("--case", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.table:
        print(markdown_table(read_rows(CSV), FIELDS))
        print()
        print(markdown_table(read_rows(REGIONS_CSV), REGION_FIELDS))
        lines = (HERE / "interior_lp.jsonl").read_text().splitlines()
        rows = [json.loads(line) for line in lines if line.strip()]
        print()
        print(markdown_table(rows, INTERIOR_FIELDS))
        return
    if args.interior_lp:
        (m,) = args.sensors
        interior_lp(m, args.interior_lp, args.time_limit or 600.0)
        return
    if args.case:  # the child: one case, its row as JSON on stdout
        (m,) = args.sensors
        if args.memory_limit_gb is not None:
            import resource

            cap = int(args.memory_limit_gb * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        print(json.dumps(one_case(m, args.mode, args.time_limit, args.workers)))
        return
    log = CsvLog(CSV, FIELDS, resume=True)
    regions_log = CsvLog(REGIONS_CSV, REGION_FIELDS, resume=True)
    started = time.perf_counter()
    for m in args.sensors:
        per_region = args.per_region * max(1, round(m / 2000))
        limit = args.time_limit if args.time_limit is not None else per_region
        command = [
            *(sys.executable, __file__, "--case", "--sensors", str(m), "--mode", args.mode),
            *("--time-limit", str(limit), "--workers", str(args.workers)),
        ]
        if args.memory_limit_gb is not None:
            command += ["--memory-limit-gb", str(args.memory_limit_gb)]
        began = time.perf_counter()
        out = subprocess.run(command, capture_output=True, text=True)
        if out.returncode != 0:  # recorded, with the last line of its error
            error = (out.stderr.strip().splitlines() or ["?"])[-1]
            row = {
                "sensors": m,
                "side_m": round(side_m(m), 1),
                "mode": args.mode,
                "time_limit_s": limit,
                "termination": f"failed: {error[:120]}",
                "wall_s": round(time.perf_counter() - began, 1),
                "peak_mb": args.memory_limit_gb and 1024 * args.memory_limit_gb,
                "region_records": [],
            }
        else:
            row = json.loads(out.stdout.strip().splitlines()[-1])
        for rec in row.pop("region_records"):
            regions_log.write(
                {
                    "sensors": m,
                    **{k: rec.get(k) for k in REGION_FIELDS[4:]},
                    "workers": args.workers,
                    "region": rec["region"],
                    "sensors_in_region": rec["sensors"],
                }
            )
        log.write(row)
        print(row, flush=True)
    meta = {
        "command": command_line(),
        "machine": machine_info(),
        "total_s": round(time.perf_counter() - started, 1),
    }
    (HERE / f"run_{args.mode}_{'_'.join(map(str, args.sensors))}.json").write_text(
        json.dumps(meta, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()
