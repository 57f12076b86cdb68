"""``milp-uav cluster``: solve P2 with one method and print what it found."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import move
from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK
from milp_uav.cli.outputs import file_outputs


def add_parser(sub: Any) -> None:
    from milp_uav.clustering.baselines import DEFAULT_LINKAGE, HCA_LINKAGES
    from milp_uav.clustering.exact import ExactClusteringOptions
    from milp_uav.clustering.options import (
        ALGORITHMS,
        AUTO_REGION_SENSORS,
        REGION_MODES,
        REGION_SENSORS,
    )
    from milp_uav.clustering.relocation import DEFAULT_RELOCATION, RELOCATION_METHODS

    p = sub.add_parser(
        "cluster",
        help="solve P2: place cluster heads, assign sensors",
        description="Cluster the scenario's sensor field with one method and print the "
        "number of CHs, the largest cluster, the largest sensor-CH distance and, for the "
        "MILP, its bound and gap.",
    )
    opt.add_scenario_options(p)
    opt.add_sensor_options(p)
    opt.add_clustering_option(
        p, "clustering method (default: {default}, the paper's Algorithm 1)", flag="--method"
    )
    opt.add_p2_model_options(p)
    opt.add_solver_options(
        p,
        time_limit_default=ExactClusteringOptions.time_limit_s,
        time_limit_help="time limit of the MILP in seconds, both levels together "
        f"(default {ExactClusteringOptions.time_limit_s:g})",
        with_threads=True,
    )
    p.add_argument(
        "--exact-algorithm",
        choices=ALGORITHMS,
        default=ExactClusteringOptions.algorithm,
        help="how milp solves the assignment model: the compact MILP on HiGHS (milp) or "
        f"branch-and-price (branch_price); default {ExactClusteringOptions.algorithm}",
    )
    p.add_argument(
        "--regions",
        choices=REGION_MODES,
        default=ExactClusteringOptions.regions,
        help="milp: solve the field region by region, with a bound for the whole field "
        f"(on; auto: above {AUTO_REGION_SENSORS} sensors); default "
        f"{ExactClusteringOptions.regions}",
    )
    p.add_argument(
        "--region-size",
        type=opt.positive_float,
        default=None,
        metavar="M",
        help=f"side of a region in metres (default: a square of {REGION_SENSORS} sensors "
        "at the field's density)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=ExactClusteringOptions.workers,
        metavar="N",
        help="regions solved at once, each in a process of its own (default "
        f"{ExactClusteringOptions.workers})",
    )
    p.add_argument(
        "--linkage",
        choices=HCA_LINKAGES,
        default=DEFAULT_LINKAGE,
        help=f"HCA linkage (default {DEFAULT_LINKAGE})",
    )
    p.add_argument(
        "--relocation",
        choices=RELOCATION_METHODS,
        default=DEFAULT_RELOCATION,
        help="algo1's move towards the dock: exact SOCP (socp) or the paper's stepwise loop "
        f"(stepwise); default {DEFAULT_RELOCATION}",
    )
    move.add_move_options(p, with_router=True)
    opt.add_output_options(
        p, "write the solution document (JSON) here", "draw sensors, CHs, range discs and dock"
    )
    opt.add_verbose(p, "HiGHS")
    p.set_defaults(handler=run, outputs=file_outputs("json", "plot"))


def method_options(args: argparse.Namespace) -> dict[str, object]:
    """The options of the chosen method that the command line sets."""
    if args.method == "milp":
        opts: dict[str, object] = {
            "time_limit_s": args.time_limit,
            "grid_step_m": args.grid_step,
            "linking": args.linking,
            "log": args.verbose,
        }
        if args.exact_algorithm != "milp":  # the default is left to the options
            opts["algorithm"] = args.exact_algorithm
        if args.threads is not None:
            opts["threads"] = args.threads
        if args.regions != "off":  # the defaults are left to the options
            opts.update(regions=args.regions, region_size_m=args.region_size)
            opts["workers"] = args.workers
        opts.update(opt.solver_choice(args, True, "milp"))
        return opts
    opt.solver_choice(args, False, args.method)  # refuses --solver: no MILP here
    if args.method == "hca":
        return {"linkage": args.linkage}
    if args.method == "algo1":
        return {"relocation": args.relocation}
    return {}


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.export import check_p2_grid
    from milp_uav.field import generate_field
    from milp_uav.pipeline import clustering_document
    from milp_uav.progress import spinner

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    if sensor_file is not None:
        scenario = sensor_file.scenario
        for note in sensor_file.notes:
            print(f"note: {note}")
    if args.method == "milp":
        check_p2_grid(scenario, args.grid_step)
    loop = move.improve_options(args)
    field = generate_field(scenario) if sensor_file is None else sensor_file.field
    with spinner(f"clustering {field.n_sensors} sensors with {args.method}"):
        clustering = cluster(scenario, field, args.method, **method_options(args))
    clustering = moved_clustering(args, scenario, field, clustering, loop)
    info = clustering.info
    sizes = clustering.sizes()
    far = float(np.nanmax(clustering.distances(field.sensors)))
    print(
        f"{args.method}: {clustering.n_chs} CHs, largest cluster {int(sizes.max())} sensors "
        f"(F = {scenario.cluster.capacity}), largest sensor-CH distance {far:.1f} m "
        f"(d_th = {scenario.cluster.range_m:g} m)"
    )
    if info is not None:
        print(f"  {info.summary()}")
        if args.method == "milp":
            print_milp_levels(info)
        move.print_moved(info.details)
    doc = clustering_document(scenario, field, clustering)
    if args.json:
        print(f"solution written to {doc.write(args.json)}")
    if args.plot:
        from milp_uav.plots import plot_solution

        print(f"plot written to {plot_solution(doc, args.plot)}")
    return EXIT_OK


def moved_clustering(
    args: argparse.Namespace,
    scenario: Any,
    field: Any,
    clustering: Any,
    loop: dict[str, Any] | None,
) -> Any:
    """The clustering with its sites moved as ``--move-chs`` asks (and the plan printed)."""
    from milp_uav.clustering.relocation import move_chs_towards_dock
    from milp_uav.clustering.route_relocation import LOOP_MOVES, check_move_chs
    from milp_uav.improve import improve_plan

    check_move_chs(args.move_chs, scenario, loop, several_docks=True)
    if args.move_chs in ("dock", "dock+routes"):
        clustering = move_chs_towards_dock(scenario, field, clustering)
    if args.move_chs not in LOOP_MOVES:
        return clustering
    if scenario.field.n_docks > 1:
        return _moved_from_docks(args, scenario, field, clustering, loop)
    plan = improve_plan(scenario, field, clustering, args.move_router, **(loop or {}))
    start, best = plan.start, plan.best
    _print_move(
        f"routes ({args.move_router})",
        (start.served, start.uavs, start.energy_j),
        (best.served, best.uavs, best.energy_j),
        plan.stopped,
    )
    return plan.clustering


def _print_move(
    routes: str, before: tuple[int, int, float], after: tuple[int, int, float], why: str
) -> None:
    """One line: CHs served, UAVs and energy of the routes before and after the move."""
    (b_chs, b_uavs, b_j), (a_chs, a_uavs, a_j) = before, after
    print(
        f"{routes} before the move: {b_chs} CHs, {b_uavs} UAVs, {b_j / 1e3:.2f} kJ; after: "
        f"{a_chs} CHs, {a_uavs} UAVs, {a_j / 1e3:.2f} kJ ({why})"
    )


def _moved_from_docks(
    args: argparse.Namespace,
    scenario: Any,
    field: Any,
    clustering: Any,
    loop: dict[str, Any] | None,
) -> Any:
    """``--move-chs routes`` with several docks: route from every dock, then the loop dock
    by dock (:func:`milp_uav.improve_docks.improve_from_docks`); the plan printed."""
    from milp_uav.improve_docks import improve_from_docks
    from milp_uav.problems.uav import field_multi_depot_instance
    from milp_uav.routing.multi_depot import route_from_depots

    instance = field_multi_depot_instance(scenario, field, clustering)
    first = route_from_depots(instance, args.move_router)
    better = improve_from_docks(
        scenario, field, clustering, instance, first, args.move_router, **(loop or {})
    )
    before, after = first.value, better.solution.value
    _print_move(
        f"routes ({args.move_router}) from {instance.n_depots} docks",
        (before.served, before.vehicles, before.cost),
        (after.served, after.vehicles, after.cost),
        better.message,
    )
    return better.clustering


def print_milp_levels(info: Any) -> None:
    bound = "none" if info.best_bound is None else f"{info.best_bound:g}"
    gap = "none" if info.gap is None else f"{100 * info.gap:.2f}%"
    print(
        f"  CHs: {info.objective:g}, proven lower bound {bound}, gap {gap}; "
        f"{info.details.get('candidate_sites')} candidate sites, "
        f"{info.details.get('pairs')} sensor-site pairs"
    )
    for region in info.details.get("regions", []):
        print(
            f"  region {region['region']} {region['bounds_m']}: {region['sensors']} sensors, "
            f"{region['chs']} CHs ({region['termination']}); interior {region['interior_sensors']} "
            f"sensors, bound {region['interior_bound']}"
        )
    for name in ("level1", "level2"):
        level = info.details.get(name)
        if isinstance(level, dict):
            what = "number of CHs" if name == "level1" else "sum of squared distances"
            print(
                f"  {name} ({what}): {level.get('termination')}, objective "
                f"{level.get('objective')}, bound {level.get('best_bound')}"
            )
