"""Benchmarks of P2 (issue 3).

(a) pmedcap: the 20 Osman-Christofides capacitated p-median instances with the P2 model in
    p-median mode; optimum and time per instance against the published optima.
(b) paper: the paper's scale (M = 2000, d_th = 600 m, F = 120), fields of seeds 0..N-1:
    CHs from Algorithm 1, Algorithm 1 (Short), K-means (Alfattani 2019), HCA and the exact
    MILP (cover decomposition, warm-started from Algorithm 1) with its proven bounds.
(c) lp: the LP bound of the strong and the aggregated linking rows on smaller fields.
(d) bound: the continuous set-cover LP run to convergence (a bound for any CH positions).

    python benchmarks/p2/run.py --part pmedcap --time-limit 60
    python benchmarks/p2/run.py --part paper --seeds 10 --time-limit 120
    python benchmarks/p2/run.py --part lp
    python benchmarks/p2/run.py --part bound --seeds 2 --time-limit 300
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog, command_line, machine_info, peak_memory_mb  # noqa: E402

PMEDCAP_FIELDS = [
    "instance",
    "n",
    "p",
    "published",
    "objective",
    "bound",
    "status",
    "time_s",
    "matches_published",
]
PAPER_FIELDS = [
    "seed",
    "method",
    "chs",
    "bound",
    "continuous_bound",
    "status",
    "largest_cluster",
    "farthest_m",
    "sum_sq_km2",
    "time_s",
    "candidate_sites",
    "hall_cuts",
]
LP_FIELDS = [
    "sensors",
    "range_m",
    "capacity",
    "grid_step_m",
    "linking",
    "lp_bound",
    "lp_s",
    "rows",
    "columns",
    "integer_optimum",
]


def pmedcap(args: argparse.Namespace) -> None:
    from milp_uav.clustering.exact import ExactClusteringOptions, solve_assignment
    from milp_uav.datasets import require_data_dir
    from milp_uav.problems.pmedcap import read_pmedcap

    data = require_data_dir()
    log = CsvLog(HERE / "pmedcap.csv", PMEDCAP_FIELDS, resume=args.resume)
    options = ExactClusteringOptions(
        linking="strong", time_limit_s=args.time_limit, threads=args.threads
    )
    for k in range(1, 21):
        name = f"pmedcap{k:02d}"
        if log.has(instance=name):
            continue
        f = read_pmedcap(data / "pmedcap" / f"{name}.txt")
        start = time.perf_counter()
        result = solve_assignment(f.instance, options)
        elapsed = time.perf_counter() - start
        info = result.info
        log.write(
            {
                "instance": name,
                "n": f.instance.n_points,
                "p": f.instance.n_medians,
                "published": f.optimal_value,
                "objective": info.objective,
                "bound": info.best_bound,
                "status": info.termination.value,
                "time_s": round(elapsed, 2),
                "matches_published": info.objective is not None
                and abs(info.objective - f.optimal_value) < 1e-6
                if info.proven_optimal
                else "",
            }
        )
        print(name, f.optimal_value, info.summary(), flush=True)


def paper(args: argparse.Namespace) -> None:
    import numpy as np

    from milp_uav.check import check_solution
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.pipeline import clustering_document
    from milp_uav.scenario import Scenario

    log = CsvLog(HERE / "paper_scale.csv", PAPER_FIELDS, resume=args.resume)
    for seed in range(args.seeds):
        scenario = Scenario().replace(seed=seed)
        field = generate_field(scenario)
        for method in ("algo1", "algo1-short", "kmeans", "hca", "milp"):
            if log.has(seed=seed, method=method):
                continue
            options = (
                {"time_limit_s": args.time_limit, "threads": args.threads}
                if method == "milp"
                else {}
            )
            start = time.perf_counter()
            c = cluster(scenario, field, method, **options)
            elapsed = time.perf_counter() - start
            violations = check_solution(clustering_document(scenario, field, c))
            if violations:
                raise SystemExit(f"{method} seed {seed}: the checker found {violations[0]}")
            info = c.info
            details = info.details if info else {}
            log.write(
                {
                    "seed": seed,
                    "method": method,
                    "chs": c.n_chs,
                    "bound": info.best_bound if info and method == "milp" else None,
                    "continuous_bound": details.get("continuous_bound"),
                    "status": info.termination.value if info else None,
                    "largest_cluster": int(c.sizes().max()),
                    "farthest_m": round(float(np.nanmax(c.distances(field.sensors))), 3),
                    "sum_sq_km2": round(c.sum_squared_distances(field.sensors) / 1e6, 3),
                    "time_s": round(elapsed, 2),
                    "candidate_sites": details.get("candidate_sites"),
                    "hall_cuts": details.get("hall_cuts"),
                }
            )
            print(seed, method, c.n_chs, info.summary() if info else "", flush=True)


def lp(args: argparse.Namespace) -> None:
    from milp_uav.clustering.exact import (
        ExactClusteringOptions,
        assignment_instance,
        grid_sites,
        solve_assignment,
    )
    from milp_uav.field import generate_field
    from milp_uav.models.p2_assignment import build_p2_model
    from milp_uav.scenario import Scenario
    from milp_uav.solve import compile_model, solve_lp_relaxation

    log = CsvLog(HERE / "lp_bounds.csv", LP_FIELDS, resume=args.resume)
    cases = [
        (300, 1500.0, 300.0, 30, 100.0),
        (600, 2500.0, 400.0, 50, 100.0),
        (1000, 3000.0, 500.0, 80, 100.0),
    ]
    for n, side, r, cap, step in cases:
        sc = Scenario().replace(n_sensors=n, width_m=side, height_m=side, range_m=r, capacity=cap)
        field = generate_field(sc)
        inst = assignment_instance(sc, field, grid_sites(side, side, step))
        opt = solve_assignment(inst, ExactClusteringOptions(time_limit_s=120, threads=args.threads))
        for linking in ("aggregated", "strong"):
            for cover_rows in (False, True):
                label = linking + ("+cover" if cover_rows else "")
                if log.has(sensors=n, linking=label):
                    continue
                model = build_p2_model(
                    inst, linking=linking, cover_rows=cover_rows, objective="count"
                )
                compiled = compile_model(model)
                start = time.perf_counter()
                info = solve_lp_relaxation(model)
                log.write(
                    {
                        "sensors": n,
                        "range_m": r,
                        "capacity": cap,
                        "grid_step_m": step,
                        "linking": label,
                        "lp_bound": info.objective,
                        "lp_s": round(time.perf_counter() - start, 2),
                        "rows": len(compiled.rows),
                        "columns": len(compiled.columns),
                        "integer_optimum": opt.info.objective if opt.info.proven_optimal else None,
                    }
                )
                print(n, label, info.summary(), flush=True)


BOUND_FIELDS = ["seed", "lp_value", "bound", "bound_chs", "iterations", "converged", "time_s"]


def bound(args: argparse.Namespace) -> None:
    """The continuous set-cover LP run to convergence: a bound for CHs anywhere in the plane."""
    import math

    from milp_uav.clustering.cover import continuous_lp_bound
    from milp_uav.clustering.exact import grid_sites
    from milp_uav.field import generate_field
    from milp_uav.scenario import Scenario

    log = CsvLog(HERE / "continuous_bound.csv", BOUND_FIELDS, resume=args.resume)
    for seed in range(args.seeds):
        if log.has(seed=seed):
            continue
        sc = Scenario().replace(seed=seed)
        field = generate_field(sc)
        lp = continuous_lp_bound(
            field.sensors,
            sc.cluster.range_m,
            grid_sites(5000.0, 5000.0, 100.0),
            time_limit_s=args.time_limit,
        )
        log.write(
            {
                "seed": seed,
                "lp_value": lp.lp_value,
                "bound": round(lp.bound, 4),
                "bound_chs": max(math.ceil(lp.bound - 1e-6), 17),
                "iterations": lp.iterations,
                "converged": lp.converged,
                "time_s": round(lp.seconds, 1),
            }
        )
        print(seed, lp.bound, lp.lp_value, lp.converged, round(lp.seconds), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--part", choices=("pmedcap", "paper", "lp", "bound"), required=True)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    started = time.perf_counter()
    info = {"command": command_line(), **machine_info()}
    {"pmedcap": pmedcap, "paper": paper, "lp": lp, "bound": bound}[args.part](args)
    info["total_s"] = round(time.perf_counter() - started, 1)
    info["peak_memory_mb"] = peak_memory_mb()
    (HERE / f"{args.part}_run.json").write_text(json.dumps(info, indent=1) + "\n")


if __name__ == "__main__":
    main()
