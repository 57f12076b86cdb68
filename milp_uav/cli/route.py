"""``milp-uav route``: solve P4 on a stand-alone routing instance file."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK, EXIT_VIOLATIONS
from milp_uav.cli.outputs import file_outputs


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "route",
        help="solve P4 on a stand-alone routing instance",
        description="Route vehicles on a routing instance file (Solomon VRPTW .txt, or the "
        "project's own .json from 'milp-uav instance') and print the routes.",
    )
    p.add_argument("--instance", required=True, metavar="FILE", help="Solomon .txt or .json")
    p.add_argument(
        "--customers",
        type=opt.count,
        default=None,
        metavar="N",
        help="Solomon: keep the depot and the first N customers (25, 50, 100)",
    )
    opt.add_router_option(p, "routing method")
    opt.add_solver_options(p, time_limit_help="time limit in seconds (default: the router's own)")
    opt.add_output_options(p, "write the routing solution (JSON) here")
    opt.add_verbose(p, "HiGHS, OR-Tools or PyVRP")
    p.set_defaults(handler=run, outputs=file_outputs("json"))


def run(args: argparse.Namespace) -> int:
    from milp_uav.problems.routing_io import read_routing_instance, write_routing_solution
    from milp_uav.progress import spinner
    from milp_uav.routing import route

    instance = read_routing_instance(args.instance, args.customers)
    from milp_uav.routing import EXACT_ROUTERS

    options: dict[str, Any] = dict(opt.router_log_options(args.router, args.verbose))
    options.update(opt.solver_choice(args, args.router in EXACT_ROUTERS, args.router))
    with spinner(f"routing {instance.name} ({args.router})"):
        solution = route(instance, args.router, time_limit_s=args.time_limit, **options)
    v = solution.value
    info = solution.info
    print(f"{instance.name}: {instance.n_nodes - 1} customers, router {args.router}")
    print(
        f"  served {v.served}, vehicles {v.vehicles}, cost {v.cost:.6g}, "
        f"{'feasible' if v.feasible else 'INFEASIBLE: ' + '; '.join(v.violations[:3])}"
    )
    print(f"  {info.summary()}")
    if info.details.get("gap_level"):
        print(f"  gap open at the '{info.details['gap_level']}' level")
    for k, r in enumerate(solution.routes):
        print(f"  route {k}: {' '.join(str(instance.labels[j]) for j in r)}")
    if args.json:
        print(f"solution written to {write_routing_solution(instance, solution, args.json)}")
    return EXIT_OK if v.feasible else EXIT_VIOLATIONS
