"""Benchmarks of P2 by branch-and-price (``algorithm="branch_price"``), beside the MILP's
figures in ``benchmarks/p2``.

(a) pmedcap: the 20 Osman-Christofides capacitated p-median instances, one search each.
(b) paper: the paper's scale (M = 2000, d_th = 600 m, F = 120), fields of seeds 0..N-1,
    the exact clustering warm-started from Algorithm 1 (as ``cluster(..., "milp")``) on the
    assignment formulation (100 m grid and the warm start's CHs as candidate sites).
(c) table: print the markdown tables of the README from the CSV files.

    python benchmarks/p2_bp/run.py --part pmedcap --time-limit 60
    python benchmarks/p2_bp/run.py --part paper --seeds 10 --time-limit 300
    python benchmarks/p2_bp/run.py --part table
"""

from __future__ import annotations

import argparse
import json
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
    peak_memory_mb,
    read_rows,
)

PMEDCAP_FIELDS = [
    "instance",
    "n",
    "p",
    "published",
    "objective",
    "bound",
    "root_bound",
    "status",
    "nodes",
    "time_s",
    "matches_published",
]
PAPER_FIELDS = [
    "seed",
    "chs",
    "bound",
    "root_bound",
    "count_proven",
    "status",
    "level1_nodes",
    "level1_found_by",
    "sum_sq_km2",
    "largest_cluster",
    "time_s",
    "candidate_sites",
]


def pmedcap(args: argparse.Namespace) -> None:
    from milp_uav.clustering.exact import ExactClusteringOptions, solve_assignment
    from milp_uav.datasets import require_data_dir
    from milp_uav.problems.pmedcap import read_pmedcap

    data = require_data_dir()
    log = CsvLog(HERE / "pmedcap.csv", PMEDCAP_FIELDS, resume=args.resume)
    options = ExactClusteringOptions(
        algorithm="branch_price", time_limit_s=args.time_limit, threads=args.threads
    )
    for k in range(1, 21):
        name = f"pmedcap{k:02d}"
        if log.has(instance=name):
            continue
        f = read_pmedcap(data / "pmedcap" / f"{name}.txt")
        start = time.perf_counter()
        info = solve_assignment(f.instance, options).info
        elapsed = time.perf_counter() - start
        log.write(
            {
                "instance": name,
                "n": f.instance.n_points,
                "p": f.instance.n_medians,
                "published": f.optimal_value,
                "objective": info.objective,
                "bound": info.best_bound,
                "root_bound": info.details.get("root_bound"),
                "status": info.termination.value,
                "nodes": info.details.get("nodes"),
                "time_s": round(elapsed, 2),
                "matches_published": info.objective is not None
                and abs(info.objective - f.optimal_value) < 1e-6
                if info.proven_optimal
                else "",
            }
        )
        print(name, f.optimal_value, info.summary(), flush=True)


def paper(args: argparse.Namespace) -> None:

    from milp_uav.check import check_solution
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.pipeline import clustering_document
    from milp_uav.scenario import Scenario

    log = CsvLog(HERE / "paper_scale.csv", PAPER_FIELDS, resume=args.resume)
    for seed in range(args.first_seed, args.seeds):
        if log.has(seed=seed):
            continue
        scenario = Scenario().replace(seed=seed)
        field = generate_field(scenario)
        options: dict[str, object] = {"time_limit_s": args.time_limit, "threads": args.threads}
        start = time.perf_counter()
        c = cluster(scenario, field, "milp", algorithm="branch_price", **options)
        elapsed = time.perf_counter() - start
        violations = check_solution(clustering_document(scenario, field, c))
        if violations:
            raise SystemExit(f"seed {seed}: the checker found {violations[0]}")
        info = c.info
        assert info is not None
        level1 = info.details.get("level1", {})
        level1_details = level1.get("details", {}) if isinstance(level1, dict) else {}
        log.write(
            {
                "seed": seed,
                "chs": c.n_chs,
                "bound": info.best_bound,
                "root_bound": level1_details.get("root_bound"),
                "count_proven": info.details.get("levels_proven", {}).get("count"),
                "status": info.termination.value,
                "level1_nodes": level1_details.get("nodes"),
                "level1_found_by": level1_details.get("incumbent_found_by"),
                "sum_sq_km2": round(c.sum_squared_distances(field.sensors) / 1e6, 3),
                "largest_cluster": int(c.sizes().max()),
                "time_s": round(elapsed, 2),
                "candidate_sites": info.details.get("candidate_sites"),
            }
        )
        print(seed, c.n_chs, info.summary(), flush=True)


def table(args: argparse.Namespace) -> None:
    """The README's tables: branch-and-price beside the MILP's rows of benchmarks/p2."""
    milp = {r["instance"]: r for r in read_rows(HERE.parent / "p2" / "pmedcap.csv")}
    rows = []
    for r in read_rows(HERE / "pmedcap.csv"):
        m = milp.get(r["instance"], {})
        rows.append(
            {
                **r,
                "milp_objective": m.get("objective"),
                "milp_bound": m.get("bound"),
                "milp_time_s": m.get("time_s"),
            }
        )
    print(markdown_table(rows, [*PMEDCAP_FIELDS, "milp_objective", "milp_bound", "milp_time_s"]))
    print()
    old = {
        r["seed"]: r
        for r in read_rows(HERE.parent / "p2" / "paper_scale.csv")
        if r["method"] == "milp"
    }
    rows = []
    for r in read_rows(HERE / "paper_scale.csv") if (HERE / "paper_scale.csv").exists() else []:
        m = old.get(r["seed"], {})
        rows.append({**r, "milp_chs": m.get("chs"), "milp_bound": m.get("bound")})
    print(markdown_table(rows, [*PAPER_FIELDS, "milp_chs", "milp_bound"]))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--part", choices=("pmedcap", "paper", "table"), required=True)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=10, help="fields of seeds below this")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    if args.part == "table":
        table(args)
        return
    started = time.perf_counter()
    info = {"command": command_line(), **machine_info()}
    {"pmedcap": pmedcap, "paper": paper}[args.part](args)
    info["total_s"] = round(time.perf_counter() - started, 1)
    info["peak_memory_mb"] = peak_memory_mb()
    (HERE / f"{args.part}_run.json").write_text(json.dumps(info, indent=1) + "\n")


if __name__ == "__main__":
    main()
