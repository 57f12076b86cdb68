"""Other covers of one field over the grid or over P2's candidate sites, routed exactly.

One P2 MILP (the best plan's settings: 24 s, 30 % of it for the continuous LP), then the
best plan's three other covers (seeds = scenario seed + 1..3) searched over the grid
alone and over the P2 MILP's candidate sites (grid and LP discs); each cover moved towards
the dock and routed by the exact router with least-energy speeds. Rows: CHs, UAVs, energy,
proof, cover time. Same P2 for both, so the comparison does not depend on the load.

    python benchmarks/best_plan/other_covers.py --fields default,field-3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from common import CsvLog  # noqa: E402
from run import scenario_of  # noqa: E402

FIELDS = [
    "field",
    "deadline_s",
    "p2_chs",
    "over",
    "seed",
    "chs",
    "uavs",
    "energy_kj",
    "proven",
    "cover_s",
]
DEADLINES = {"default": 140.0}  # the 800-sensor fields at 100 s


def main() -> None:
    from milp_uav.clustering import cluster
    from milp_uav.clustering.cover import iter_alternative_covers
    from milp_uav.clustering.relocation import move_chs_towards_dock
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import field_routing_instance
    from milp_uav.routing import route

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", default="default,field-3")
    parser.add_argument("--p2-limit", type=float, default=24.0)
    parser.add_argument("--routing-limit", type=float, default=12.0)
    parser.add_argument("--out", type=Path, default=HERE / "results-other-covers.csv")
    args = parser.parse_args()
    log = CsvLog(args.out, FIELDS)
    for name in args.fields.split(","):
        deadline = DEADLINES.get(name, 100.0)
        scenario = scenario_of(name, deadline).replace(speed_profile="optimal")
        field = generate_field(scenario)
        p2 = cluster(scenario, field, "milp", time_limit_s=args.p2_limit, bound_share=0.3)
        seeds = [scenario.seed + k for k in (1, 2, 3)]
        for over, candidates in (("grid", None), ("p2 candidates", p2.candidate_sites)):
            covers = iter_alternative_covers(
                scenario, field, seeds, time.perf_counter() + 300.0, candidates=candidates
            )
            for cover in covers:
                assert cover.info is not None
                moved = move_chs_towards_dock(scenario, field, cover)
                instance = field_routing_instance(scenario, field, moved)
                solution = route(instance, "exact", time_limit_s=args.routing_limit)
                row = {
                    "field": name,
                    "deadline_s": deadline,
                    "p2_chs": p2.n_chs,
                    "over": over,
                    "seed": cover.info.details["seed"],
                    "chs": cover.n_chs,
                    "uavs": solution.value.vehicles,
                    "energy_kj": round(solution.value.cost / 1e3, 3),
                    "proven": solution.info.proven_optimal,
                    "cover_s": round(cover.info.runtime_s, 2),
                }
                log.write(row)
                print(row, flush=True)


if __name__ == "__main__":
    main()
