"""``milp-uav run``: the whole pipeline on a scenario (field, clustering, routing, check)."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import move
from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK, EXIT_VIOLATIONS
from milp_uav.cli.outputs import file_outputs
from milp_uav.errors import InputError


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="plan a mission: the best plan within a budget (default), or a chosen pipeline",
        description="Generate the sensor field, cluster it, route the UAVs, print a summary "
        "and optionally write the solution document. Without --clustering, --router or "
        "--paper: the best plan the package finds and proves within --budget (Algorithm 1 and "
        "the P2 MILP, their CHs as placed and moved towards the dock, exact routing with "
        "least-energy speeds, route-aware CH moves). --paper: the paper's pipeline "
        "(Algorithm 1, then Tabu search at v_u).",
    )
    opt.add_scenario_options(p)
    _add_best_plan_options(p)
    opt.add_sensor_options(p)
    _add_pipeline_options(p)
    _add_outputs(p)
    opt.add_verbose(p, "HiGHS, OR-Tools or PyVRP")
    # None: not given, so that the best plan runs unless a pipeline is chosen
    p.set_defaults(
        handler=run,
        outputs=file_outputs("json", "plot", "geojson"),
        clustering=None,
        router=None,
    )


def _add_best_plan_options(p: argparse.ArgumentParser) -> None:
    from milp_uav.planner import DEFAULT_BUDGET_S, SPEED_CHOICES
    from milp_uav.work import DEFAULT_WORK_CAP_S

    p.add_argument(
        "--paper",
        action="store_true",
        help="the paper's pipeline: Algorithm 1 and Tabu search, every leg at v_u",
    )
    p.add_argument(
        "--budget",
        type=opt.time_limit,
        default=None,
        metavar="S",
        help=f"wall time of the best plan in seconds (default {DEFAULT_BUDGET_S:g}); with "
        f"--work-limit a safety cap only (default {DEFAULT_WORK_CAP_S:g})",
    )
    p.add_argument(
        "--work-limit",
        type=opt.work_units,
        default=None,
        metavar="N",
        help="stop every stage of the best plan on counted work instead of wall time, so "
        "that the same scenario, seed and N give the same plan on any machine load: N "
        "nodes and 2 N HiGHS limit checks per MILP, 1000 N simplex iterations per LP and "
        "labels per route enumeration, N BPC nodes per level, N OR-Tools solutions per "
        "start, one thread (see README, 'Reproducible plans')",
    )
    p.add_argument(
        "--speeds",
        choices=SPEED_CHOICES,
        default=None,
        help="the best plan's speeds: 'optimal' (default; each leg's least-energy speed) "
        "or 'fixed' (the scenario's uav.speed_profile)",
    )


def _add_pipeline_options(p: argparse.ArgumentParser) -> None:
    from milp_uav.clustering.exact import ExactClusteringOptions

    opt.add_clustering_option(
        p, "clustering method of a chosen pipeline (default {default}, the paper's Algorithm 1)"
    )
    p.add_argument(
        "--clustering-time-limit",
        type=opt.time_limit,
        default=None,
        metavar="S",
        help="time limit of the P2 MILP (--clustering milp) in seconds, both levels together "
        f"(default {ExactClusteringOptions.time_limit_s:g})",
    )
    opt.add_router_option(
        p, "routing method of a chosen pipeline (default {default}, as in the paper)"
    )
    move.add_move_options(p, with_router=False)
    opt.add_solver_options(
        p, time_limit_help="time limit of the router in seconds (default: the router's own)"
    )


def _add_outputs(p: argparse.ArgumentParser) -> None:
    """The files written, the check, and where several docks' components are solved."""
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
    p.add_argument(
        "--jobs",
        type=opt.jobs,
        default=1,
        help="with several docks: solve this many independent dock components at once, in "
        "local processes (default 1)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="with several docks: solve the independent dock components on this Dask cluster",
    )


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


def parallel_docks(args: argparse.Namespace, n_docks: int) -> dict[str, Any]:
    """``--jobs`` and ``--scheduler`` as the dock components' executor (several docks only)."""
    if n_docks == 1:
        for flag, given in (("--jobs", args.jobs > 1), ("--scheduler", args.scheduler)):
            if given:
                raise InputError(
                    f"{flag}: runs independent dock components at once; the scenario has one "
                    "dock (field.docks / field.dock_grid_m)"
                )
        return {}
    return {"workers": args.jobs, "scheduler": args.scheduler}


def best_plan_chosen(args: argparse.Namespace) -> bool:
    """Whether the run is the best plan (no pipeline chosen); options of the other mode refused."""
    from milp_uav.clustering.route_relocation import DEFAULT_MOVE_CHS

    chosen = [
        flag
        for flag, given in (
            ("--paper", args.paper),
            ("--clustering", args.clustering is not None),
            ("--router", args.router is not None),
        )
        if given
    ]
    if not chosen:
        for flag, value in (
            ("--time-limit", args.time_limit),
            ("--clustering-time-limit", args.clustering_time_limit),
            ("--solver", args.solver),
            ("--move-chs", None if args.move_chs == DEFAULT_MOVE_CHS else args.move_chs),
            ("--move-rounds", args.move_rounds),
            ("--move-budget", args.move_budget),
        ):
            if value is not None:
                raise InputError(
                    f"{flag}: applies to a chosen pipeline (--clustering, --router or "
                    "--paper); the best plan has one budget, --budget (or --work-limit)"
                )
        return True
    for flag, value in (
        ("--budget", args.budget),
        ("--work-limit", args.work_limit),
        ("--speeds", args.speeds),
    ):
        if value is not None:
            raise InputError(f"{flag}: applies to the best plan only, not with {chosen[0]}")
    if args.paper and len(chosen) > 1:
        raise InputError(f"--paper: is Algorithm 1 with Tabu search; drop {chosen[1]}")
    return False


def run(args: argparse.Namespace) -> int:
    from milp_uav.check import check_solution, check_trajectories
    from milp_uav.clustering import DEFAULT_CLUSTERING
    from milp_uav.pipeline import run_pipeline
    from milp_uav.report import print_run_summary
    from milp_uav.routing import DEFAULT_ROUTER

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    if sensor_file is not None:
        scenario = sensor_file.scenario
    field = None if sensor_file is None else sensor_file.field
    field_notes = () if sensor_file is None else sensor_file.notes
    parallel = parallel_docks(args, scenario.field.n_docks)
    if best_plan_chosen(args):
        from milp_uav.planner import BestPlanOptions, best_plan

        options = BestPlanOptions(
            args.budget, args.speeds or "optimal", work_limit=args.work_limit, **parallel
        )
        result = best_plan(scenario, options, field=field, field_notes=field_notes)
    else:
        args.clustering = args.clustering or DEFAULT_CLUSTERING
        args.router = args.router or DEFAULT_ROUTER
        result = run_pipeline(
            scenario,
            args.clustering,
            args.router,
            routing_time_limit_s=args.time_limit,
            clustering_options=clustering_options(args),
            routing_options={**routing_options(args), **parallel},
            move_chs=args.move_chs,
            improve_options=move.improve_options(args),
            field=field,
            field_notes=field_notes,
        )
    print_run_summary(result)
    move.print_moved(result.clustering.info.details if result.clustering.info else {})
    move.print_history(result.document.solver["routing"].details)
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
