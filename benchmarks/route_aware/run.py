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
    python benchmarks/route_aware/run.py --part fields    # the loop against the joint model
    python benchmarks/route_aware/run.py --part fields --seeds 7-12 --out fields-7-12.csv
    python benchmarks/route_aware/run.py --part fields --regroup-sizes 2   # pairs only

``--part docks``: two-dock fields (160 sensors on 3 x 1.5 km, d_th = 300 m, F = 20,
T_d = 60 s, T_F = 120 s, seeds 1-6 unless ``--seeds``), docks 1 km and 2 km apart:
exact routing from both docks, then the loop dock by dock without and with the moved
sites routed again from every dock (``improve_from_docks(..., reroute=...)``, a 40 s
budget each), every plan through the checker: ``docks.csv``, ``docks_run.json``.

    python benchmarks/route_aware/run.py --part docks

``--part fields``: small fields (15 sensors in 1 km square, d_th = 200 m, F = 4,
T_d = 30 s, seeds 1-6 unless ``--seeds``), the loop from Algorithm 1 (Short) and from
the P2 MILP against one joint model per field (``milp_uav.joint``) over a 100 m grid,
the sensors and the sites of both starts and both loops (so each loop's plan is a point
of it): ``fields.csv`` (or ``--out``), its run facts beside it (``fields_run.json``).
"""

from __future__ import annotations

import argparse
import json
import re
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


JOINT_FIELDS = [
    "seed",
    "start",
    "chs",
    "loop_chs",
    "loop_uavs",
    "loop_energy_j",
    "loop_s",
    "joint_chs",
    "joint_uavs",
    "joint_energy_j",
    "joint_proven",
    "joint_s",
    "candidate_sites",
    "routes",
    "energy_gap_pct",
    "loop_check_violations",
    "joint_check_violations",
]


def fields_part(seeds: list[int], out: Path) -> None:
    """The loop against the joint model on small fields (see the module docstring)."""
    import numpy as np

    from milp_uav.check import check_solution
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.improve import improve_plan
    from milp_uav.joint import candidate_sites, joint_document, joint_optimum
    from milp_uav.pipeline import cluster_heads_of, route_records
    from milp_uav.scenario import Scenario
    from milp_uav.solution import SolutionDocument

    log = CsvLog(out, JOINT_FIELDS)
    for seed in seeds:
        sc = Scenario().replace(
            n_sensors=15,
            width_m=1000.0,
            height_m=1000.0,
            seed=seed,
            capacity=4,
            **{"cluster.range_m": 200.0, "mission.deadline_s": 30.0},
        )
        field = generate_field(sc)
        loops = {}
        for start_name, options in (("algo1-short", {}), ("milp", {"time_limit_s": 10.0})):
            start = cluster(sc, field, start_name, **options)
            began = time.perf_counter()
            loops[start_name] = (start, improve_plan(sc, field, start, "exact"))
            loops[start_name] += (time.perf_counter() - began,)
        # one joint model per field, over the grid, the sensors and every site the starts
        # and the loops used: each loop's plan is a point of it
        extra = np.vstack(
            [p.ch_positions for s, lp, _ in loops.values() for p in (s, lp.clustering)]
        )
        began = time.perf_counter()
        joint = joint_optimum(sc, field, candidate_sites(sc, field, 100.0, extra))
        joint_s = time.perf_counter() - began
        violations = len(check_solution(joint_document(sc, field, joint)))
        for start_name, (start, loop, loop_s) in loops.items():
            gap = (loop.best.energy_j - joint.energy_j) / loop.best.energy_j
            loop_doc = SolutionDocument.build(
                sc,
                field.sensors,
                cluster_heads=cluster_heads_of(loop.clustering),
                routes=route_records(loop.instance, loop.solution.routes),
                solver={"clustering": loop.clustering.info, "routing": loop.solution.info},
                field_source="generated",
            )
            row = {
                "seed": seed,
                "start": start_name,
                "chs": start.n_chs,
                "loop_chs": loop.clustering.n_chs,
                "loop_uavs": loop.best.uavs,
                "loop_energy_j": round(float(loop.best.energy_j), 1),
                "loop_s": round(loop_s, 2),
                "joint_chs": joint.clustering.n_chs,
                "joint_uavs": joint.uavs,
                "joint_energy_j": round(joint.energy_j, 1),
                "joint_proven": joint.proven,
                "joint_s": round(joint_s, 2),
                "candidate_sites": joint.candidate_sites,
                "routes": joint.routes_enumerated,
                "energy_gap_pct": round(100 * float(gap), 2),
                "loop_check_violations": len(check_solution(loop_doc)),
                "joint_check_violations": violations,
            }
            log.write(row)
            print(row, flush=True)


DOCK_FIELDS = [
    "seed",
    "docks_apart_m",
    "chs",
    "start_uavs",
    "start_energy_kj",
    "loops_uavs",
    "loops_energy_kj",
    "loops_s",
    "rerouted_uavs",
    "rerouted_energy_kj",
    "rerouted_s",
    "chs_to_another_dock",
    "check_violations",
]


def docks_part(seeds: list[int], out: Path) -> None:
    """The loop dock by dock with and without routing again from every dock (docstring)."""
    from milp_uav.check import check_solution
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.improve_docks import improve_from_docks
    from milp_uav.pipeline import depot_route_records, depot_unvisited_records, documented_plan
    from milp_uav.problems.uav import field_multi_depot_instance
    from milp_uav.routing.multi_depot import route_from_depots
    from milp_uav.scenario import Scenario

    log = CsvLog(out, DOCK_FIELDS)
    for apart in (1000.0, 2000.0):
        docks = [[1500.0 - apart / 2, 750.0], [1500.0 + apart / 2, 750.0]]
        for seed in seeds:
            sc = Scenario().replace(
                n_sensors=160,
                width_m=3000.0,
                height_m=1500.0,
                capacity=20,
                range_m=300.0,
                deadline_s=60.0,
                mission_time_s=120.0,
                seed=seed,
                **{"field.docks": docks},
            )
            field = generate_field(sc)
            clustering = cluster(sc, field, "algo1")
            instance = field_multi_depot_instance(sc, field, clustering)
            first = route_from_depots(instance, "exact", time_limit_s=30.0)
            row: dict[str, object] = {
                "seed": seed,
                "docks_apart_m": apart,
                "chs": clustering.n_chs,
                "start_uavs": first.value.vehicles,
                "start_energy_kj": round(first.value.cost / 1e3, 3),
            }
            for name, again in (("loops", False), ("rerouted", True)):
                began = time.perf_counter()
                plan = improve_from_docks(
                    sc, field, clustering, instance, first, "exact", budget_s=40.0, reroute=again
                )
                row[f"{name}_s"] = round(time.perf_counter() - began, 2)
                row[f"{name}_uavs"] = plan.solution.value.vehicles
                row[f"{name}_energy_kj"] = round(plan.solution.value.cost / 1e3, 3)
            doc = documented_plan(
                sc,
                field,
                plan.clustering,
                plan.solution.info,
                depot_route_records(plan.instance, plan.solution.routes),
                depot_unvisited_records(plan.instance, plan.solution, "exact"),
                plan.solution.value.violations,
            ).document
            moved = re.search(r"(\d+) CHs served from another dock", plan.message)
            row["chs_to_another_dock"] = int(moved.group(1)) if moved else 0
            row["check_violations"] = len(check_solution(doc))
            log.write(row)
            print(row, flush=True)


def _seeds(text: str) -> list[int]:
    if "-" in text:
        first, last = (int(t) for t in text.split("-", 1))
        return list(range(first, last + 1))
    return [int(t) for t in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # run one case here, print JSON
    parser.add_argument("--part", choices=("default", "fields", "docks"), default="default")
    parser.add_argument(
        "--seeds", default="1-6", help="--part fields: seeds, as 1-6 or 1,3,5 (default 1-6)"
    )
    parser.add_argument(
        "--out", type=Path, default=HERE / "fields.csv", help="--part fields: the CSV written"
    )
    parser.add_argument(
        "--regroup-sizes",
        default=None,
        help="--part fields: the loop regroups groups of these many routes, e.g. 2 "
        "(default milp_uav.improve.REGROUP_SIZES; 0 for none)",
    )
    args = parser.parse_args()
    if args.part == "docks":
        began = time.perf_counter()
        out = HERE / "docks.csv"
        docks_part(_seeds(args.seeds), out)
        meta = {"command": command_line(), "machine": machine_info()}
        meta["total_s"] = round(time.perf_counter() - began, 1)
        meta["peak_mb"] = peak_memory_mb()
        out.with_name("docks_run.json").write_text(json.dumps(meta, indent=2) + "\n")
        return
    if args.part == "fields":
        began = time.perf_counter()
        if args.regroup_sizes is not None:
            import milp_uav.improve

            sizes = tuple(int(k) for k in args.regroup_sizes.split(",") if int(k) > 0)
            milp_uav.improve.REGROUP_SIZES = sizes
        fields_part(_seeds(args.seeds), args.out)
        meta = {"command": command_line(), "machine": machine_info()}
        meta["total_s"] = round(time.perf_counter() - began, 1)
        meta["peak_mb"] = peak_memory_mb()
        args.out.with_name(args.out.stem + "_run.json").write_text(
            json.dumps(meta, indent=2) + "\n"
        )
        return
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
