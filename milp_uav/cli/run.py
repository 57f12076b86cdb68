"""``milp-uav run``: the whole pipeline on a scenario (field, clustering, routing, check)."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK, EXIT_VIOLATIONS
from milp_uav.cli.outputs import file_outputs
from milp_uav.errors import InputError


def add_parser(sub: Any) -> None:
    from milp_uav.clustering.exact import ExactClusteringOptions

    p = sub.add_parser(
        "run",
        help="run the whole pipeline on a scenario (default: the paper's)",
        description="Generate the sensor field, cluster it, route the UAVs, print "
        "a summary and optionally write the solution document.",
    )
    opt.add_scenario_options(p)
    opt.add_sensor_options(p)
    opt.add_clustering_option(p, "clustering method (default {default}, the paper's Algorithm 1)")
    p.add_argument(
        "--clustering-time-limit",
        type=opt.time_limit,
        default=None,
        metavar="S",
        help="time limit of the P2 MILP (--clustering milp) in seconds, both levels together "
        f"(default {ExactClusteringOptions.time_limit_s:g})",
    )
    opt.add_router_option(p, "routing method (default {default}, as in the paper)")
    opt.add_solver_options(
        p, time_limit_help="time limit of the router in seconds (default: the router's own)"
    )
    opt.add_output_options(
        p,
        "write the solution document (JSON) here",
        "draw the map of clusters and trajectories (.png, .pdf)",
    )
    p.add_argument(
        "--geojson",
        metavar="OUT",
        help="write the plan as GeoJSON (dock, CH sites, members, routes with times) for GIS "
        "tools: lon/lat for a GeoJSON field, else the field's metres (said in the file)",
    )
    p.add_argument(
        "--no-check",
        dest="check",
        action="store_false",
        help="skip the independent check of the result",
    )
    opt.add_verbose(p, "HiGHS, OR-Tools or PyVRP")
    p.set_defaults(handler=run, outputs=file_outputs("json", "plot", "geojson"))


def clustering_options(args: argparse.Namespace) -> dict[str, object] | None:
    """What ``--clustering-time-limit`` and ``--verbose`` ask of the clustering method."""
    if args.clustering != "milp":
        if args.clustering_time_limit is not None:
            raise InputError(
                f"--clustering-time-limit: applies to --clustering milp only, "
                f"not to {args.clustering}"
            )
        return None
    options: dict[str, object] = {}
    if args.clustering_time_limit is not None:
        options["time_limit_s"] = args.clustering_time_limit
    if args.verbose:
        options["log"] = True
    options.update(opt.solver_choice(args, True, "milp"))
    return options or None


def routing_options(args: argparse.Namespace) -> dict[str, object]:
    """What ``--verbose`` and ``--solver`` ask of the router; ``--solver`` needs an exact
    router or the MILP clustering."""
    from milp_uav.routing import EXACT_ROUTERS

    options: dict[str, Any] = dict(opt.router_log_options(args.router, args.verbose))
    exact = args.router in EXACT_ROUTERS
    if exact or args.clustering != "milp":
        options.update(opt.solver_choice(args, exact, f"{args.clustering} with {args.router}"))
    return options


def run(args: argparse.Namespace) -> int:
    from milp_uav.check import check_solution, check_trajectories
    from milp_uav.pipeline import run_pipeline
    from milp_uav.report import print_run_summary

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    result = run_pipeline(
        scenario if sensor_file is None else sensor_file.scenario,
        args.clustering,
        args.router,
        routing_time_limit_s=args.time_limit,
        clustering_options=clustering_options(args),
        routing_options=routing_options(args),
        field=None if sensor_file is None else sensor_file.field,
        field_notes=() if sensor_file is None else sensor_file.notes,
    )
    print_run_summary(result)
    print(check_trajectories(result.document).summary())
    if args.json:
        print(f"solution written to {result.document.write(args.json)}")
    if args.plot:
        from milp_uav.plots import plot_solution

        print(f"map written to {plot_solution(result.document, args.plot)}")
    if args.geojson:
        from milp_uav.gis import write_plan_geojson

        path, frame = write_plan_geojson(result.document, args.geojson)
        print(f"plan written as GeoJSON ({frame}) to {path}")
    if args.check:
        violations = check_solution(result.document)
        verdict = "valid" if not violations else f"{len(violations)} violations"
        print(f"independent check: {verdict}")
        for v in violations:
            print(f"  {v}")
        if violations:
            return EXIT_VIOLATIONS
    return EXIT_OK
