"""The ``milp-uav`` command line: parses, calls the library, prints. No logic of its own.

Exit status: 0 success, 1 the checker found violations, 2 bad input (or a file that
cannot be read or written, or memory exhausted), 3 an internal error (a bug: one line
says how to report it; ``--debug`` or ``MILP_UAV_DEBUG=1`` shows the traceback), 130
interrupted. Every failure is one line on stderr, never a traceback; every output path
is checked before any work, so that a bad path is refused before a long solve.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from milp_uav import __version__
from milp_uav.errors import InputError
from milp_uav.scenario import Scenario, parameter_docs

EXIT_OK = 0
EXIT_VIOLATIONS = 1
EXIT_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
DEBUG_ENV = "MILP_UAV_DEBUG"
# Upper limits of options, so that a typo is refused before it allocates or runs for ages.
MAX_TIME_LIMIT_S = 1.0e7  # 115 days; OR-Tools refuses limits near 1e300
MAX_COUNT = 10_000  # --seeds, --scenarios, --chs, ...: instances or fields to generate
MAX_JOBS = 128  # one process each
MAX_THREADS = 1024

Outputs = list[tuple[str, str, str]]  # (path, option, kind: file | image | dir)


class UsageError(InputError):
    """A command-line option that argparse refused (unknown, missing, out of range)."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


# -- option types ----------------------------------------------------------------------------


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _time_limit(text: str) -> float:
    value = _positive_float(text)
    if value > MAX_TIME_LIMIT_S:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_TIME_LIMIT_S:g} s (115 days), got {text!r}"
        )
    return value


def _bounded_int(text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}") from None
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must be between {low} and {high:,}, got {text!r}")
    return value


def _count(text: str) -> int:
    return _bounded_int(text, 1, MAX_COUNT)


def _jobs(text: str) -> int:
    return _bounded_int(text, 1, MAX_JOBS)


def _threads(text: str) -> int:
    return _bounded_int(text, 1, MAX_THREADS)


def _int_list(text: str) -> list[int]:
    items = [x for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError("expected at least one integer")
    try:
        return [_count(x) for x in items]
    except argparse.ArgumentTypeError as err:
        raise argparse.ArgumentTypeError(f"in {text[:40]!r}: {err}") from None


def _time_limit_list(text: str) -> list[float]:
    items = [x for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError("expected at least one number")
    try:
        return [_time_limit(x) for x in items]
    except argparse.ArgumentTypeError as err:
        raise argparse.ArgumentTypeError(f"in {text[:40]!r}: {err}") from None


def _figure_list(text: str) -> str | list[int]:
    if text == "all":
        return "all"
    figures = [x for x in text.split(",") if x.strip()]
    try:
        chosen = [int(x) for x in figures]
    except ValueError:
        chosen = []
    if not chosen or any(not 1 <= f <= 6 for f in chosen):
        raise argparse.ArgumentTypeError(f"expected all or figure numbers 1-6, got {text[:40]!r}")
    return chosen


# -- shared options --------------------------------------------------------------------------


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--scenario",
        metavar="FILE",
        help="scenario TOML file (default: the embedded instances/paper-default.toml)",
    )
    g.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one parameter, e.g. --set uav.battery_mah=2500 or --set deadline_s=100 "
        "(repeatable; see 'milp-uav scenario --keys')",
    )


def _add_p2_model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("P2 model")
    g.add_argument(
        "--grid-step",
        type=_positive_float,
        default=100.0,
        metavar="M",
        help="candidate CH sites on a grid with this step in metres (default 100)",
    )
    g.add_argument(
        "--linking",
        choices=("aggregated", "strong"),
        default="aggregated",
        help="capacity rows only (aggregated, default) or also x_sc <= y_c (strong)",
    )


def _add_verbose(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("-v", "--verbose", action="store_true", help=f"show the {what} log")


def _router_log_options(router: str, verbose: bool) -> dict[str, Any]:
    """Each router's own switch that lets its solver's log through (HiGHS, OR-Tools, PyVRP)."""
    if not verbose:
        return {}
    from milp_uav.routing import ORTOOLS_ROUTERS

    return {"log_search": True} if router in ORTOOLS_ROUTERS else {"log": True}


def _load_scenario(args: argparse.Namespace) -> Scenario:
    scenario = Scenario.from_toml(args.scenario) if args.scenario else Scenario.default()
    return scenario.with_overrides(args.overrides) if args.overrides else scenario


# -- sub-commands ----------------------------------------------------------------------------


def _cmd_scenario(args: argparse.Namespace) -> int:
    if args.keys:
        for key, default, doc in parameter_docs():
            shown = "(centre)" if default is None and "dock" in key else default
            shown = "(unlimited)" if default is None and "max_uavs" in key else shown
            print(f"{key:34s} {shown!s:>12s}  {doc}")
        return EXIT_OK
    scenario = _load_scenario(args)
    print(scenario.to_toml(), end="")
    from milp_uav.report import derived_quantities

    print("\n# derived from the parameters above")
    for label, value in derived_quantities(scenario):
        print(f"# {label}: {value}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from milp_uav.check import check_solution, check_trajectories
    from milp_uav.pipeline import run_pipeline
    from milp_uav.report import print_run_summary

    scenario = _load_scenario(args)
    result = run_pipeline(
        scenario,
        args.clustering,
        args.router,
        routing_time_limit_s=args.time_limit,
        clustering_options={"log": True} if args.verbose and args.clustering == "milp" else None,
        routing_options=_router_log_options(args.router, args.verbose),
    )
    print_run_summary(result)
    print(check_trajectories(result.document).summary())
    if args.json:
        print(f"solution written to {result.document.write(args.json)}")
    if args.plot:
        from milp_uav.plots import plot_solution

        print(f"map written to {plot_solution(result.document, args.plot)}")
    if args.check:
        violations = check_solution(result.document)
        verdict = "valid" if not violations else f"{len(violations)} violations"
        print(f"independent check: {verdict}")
        for v in violations:
            print(f"  {v}")
        if violations:
            return EXIT_VIOLATIONS
    return EXIT_OK


def _cluster_options(args: argparse.Namespace) -> dict[str, object]:
    if args.method == "milp":
        opts: dict[str, object] = {
            "time_limit_s": args.time_limit,
            "grid_step_m": args.grid_step,
            "linking": args.linking,
            "log": args.verbose,
        }
        if args.threads is not None:
            opts["threads"] = args.threads
        return opts
    if args.method == "hca":
        return {"linkage": args.linkage}
    if args.method == "algo1":
        return {"relocation": args.relocation}
    return {}


def _cmd_cluster(args: argparse.Namespace) -> int:
    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.export import check_p2_grid
    from milp_uav.field import generate_field
    from milp_uav.pipeline import clustering_document
    from milp_uav.progress import spinner

    scenario = _load_scenario(args)
    if args.method == "milp":
        check_p2_grid(scenario, args.grid_step)
    field = generate_field(scenario)
    with spinner(f"clustering {field.n_sensors} sensors with {args.method}"):
        clustering = cluster(scenario, field, args.method, **_cluster_options(args))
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
            _print_milp_levels(info)
    doc = clustering_document(scenario, field, clustering)
    if args.json:
        print(f"solution written to {doc.write(args.json)}")
    if args.plot:
        from milp_uav.plots import plot_solution

        print(f"plot written to {plot_solution(doc, args.plot)}")
    return EXIT_OK


def _print_milp_levels(info: Any) -> None:
    bound = "none" if info.best_bound is None else f"{info.best_bound:g}"
    gap = "none" if info.gap is None else f"{100 * info.gap:.2f}%"
    print(
        f"  CHs: {info.objective:g}, proven lower bound {bound}, gap {gap}; "
        f"{info.details.get('candidate_sites')} candidate sites, "
        f"{info.details.get('pairs')} sensor-site pairs"
    )
    for name in ("level1", "level2"):
        level = info.details.get(name)
        if isinstance(level, dict):
            what = "number of CHs" if name == "level1" else "sum of squared distances"
            print(
                f"  {name} ({what}): {level.get('termination')}, objective "
                f"{level.get('objective')}, bound {level.get('best_bound')}"
            )


def _cmd_export(args: argparse.Namespace) -> int:
    from milp_uav.export import default_objective, export_problem

    scenario = _load_scenario(args)
    objective = args.objective or default_objective(args.problem)
    path, summary = export_problem(
        scenario,
        args.problem,
        args.out,
        fmt=args.format,
        grid_step_m=args.grid_step,
        linking=args.linking,
        objective=objective,
        clustering=args.clustering,
        instance_path=args.instance,
    )
    print(f"{args.problem.upper()} ({objective}) written to {path}: {summary}")
    return EXIT_OK


def _cmd_route(args: argparse.Namespace) -> int:
    import json

    from milp_uav.io import write_text_atomic
    from milp_uav.problems.routing_io import read_routing_instance
    from milp_uav.progress import spinner
    from milp_uav.routing import route

    instance = read_routing_instance(args.instance, args.customers)
    options = _router_log_options(args.router, args.verbose)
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
        out = {
            "format": "milp-uav-routing-solution",
            "version": 1,
            "instance": instance.name,
            "routes": [list(r) for r in solution.routes],
            "served": v.served,
            "vehicles": v.vehicles,
            "cost": float(v.cost),
            "feasible": v.feasible,
            "violations": list(v.violations),
            "solver": info.to_dict(),
        }
        path = write_text_atomic(args.json, json.dumps(out, indent=1) + "\n")
        print(f"solution written to {path}")
    return EXIT_OK if v.feasible else EXIT_VIOLATIONS


def _cmd_instance(args: argparse.Namespace) -> int:
    import numpy as np

    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.routing_io import write_routing_instance
    from milp_uav.problems.uav import uav_routing_instance

    scenario = _load_scenario(args)
    field = generate_field(scenario)
    clustering = cluster(scenario, field, args.clustering)
    chs = np.arange(clustering.n_chs)
    if args.chs is not None:
        if args.chs > clustering.n_chs:
            raise InputError(f"--chs {args.chs}: the clustering has only {clustering.n_chs} CHs")
        chs = np.sort(np.random.default_rng(scenario.seed).choice(chs, args.chs, replace=False))
    instance = uav_routing_instance(
        scenario,
        clustering.ch_positions[chs],
        ch_ids=tuple(int(c) for c in chs),
        name=f"{scenario.name}-{len(chs)}chs-seed{scenario.seed}",
    )
    path = write_routing_instance(instance, args.out)
    print(f"routing instance {instance.name} ({len(chs)} CHs) written to {path}")
    return EXIT_OK


def _cmd_gap(args: argparse.Namespace) -> int:
    from milp_uav.experiments.gaps import (
        GapConfig,
        file_instances,
        format_table,
        generated_instances,
        parse_vary,
        run_gap,
    )

    config = GapConfig(
        methods=tuple(args.methods.split(",")),
        time_limits_s=tuple(args.time_limits),
        exact_time_limit_s=args.exact_time_limit,
    )
    if args.instances:
        instances = file_instances(args.instances, args.customers)
    else:
        scenario = _load_scenario(args)
        instances = generated_instances(
            scenario, args.chs, args.seeds, parse_vary(args.vary), args.clustering
        )
    out = Path(args.out)
    print(
        f"gap study: {len(instances)} instances x {len(config.methods)} methods x "
        f"{len(config.time_limits_s)} budgets; exact reference within "
        f"{config.exact_time_limit_s:g} s per instance; results in {out}"
    )
    run = run_gap(instances, config, out, jobs=args.jobs, scheduler=args.scheduler)
    print(format_table(run.summary))
    for failure in run.failures:
        print(f"failed: {failure.get('task_key')}: {failure.get('error')}")
    print(
        f"{run.ran} instances run, {run.skipped} taken from the cache, {len(run.failures)} failed, "
        f"{run.seconds:.1f} s"
    )
    print(
        f"rows: {run.csv_path}; summary: {run.summary_path}"
        + (f"; plot: {run.plot_path}" if run.plot_path else "")
    )
    if run.interrupted:
        print(
            "interrupted: finished instances are saved; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK


def _cmd_figures(args: argparse.Namespace) -> int:
    from milp_uav.experiments.figures import FIGURES, FigureConfig, run_figures

    figures = list(FIGURES) if args.fig == "all" else args.fig
    config = FigureConfig(
        scenarios=args.scenarios,
        routing_fields=args.routing_fields,
        heuristic_time_s=args.heuristic_time,
        exact_time_s=args.exact_time,
        milp_clustering_time_s=args.milp_time,
    )
    scenario = _load_scenario(args)
    out = Path(args.out)
    print(
        f"figures {', '.join(str(f) for f in figures)}: Fig. 1 over {config.scenarios} fields, "
        f"Figs. 3-6 over {config.routing_fields}; results in {out}"
    )
    run = run_figures(scenario, figures, config, out, jobs=args.jobs, scheduler=args.scheduler)
    for path in run.files:
        print(f"  {path}")
    print(
        f"{run.ran} data points computed, {run.skipped} from the cache, {run.failed} failed, "
        f"{run.seconds:.1f} s"
    )
    if run.interrupted:
        print(
            "interrupted: finished data points are saved; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK


def _cmd_explain(args: argparse.Namespace) -> int:
    from milp_uav.explain import explain_model, problem_model

    scenario = _load_scenario(args)
    model, title = problem_model(
        scenario, args.problem, chs=args.chs, grid_step_m=args.grid_step, linking=args.linking
    )
    text = explain_model(
        model,
        title=title,
        lp_and_mip=not args.no_solve,
        time_limit_s=args.time_limit,
        log=args.verbose,
    )
    print(text)
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    from milp_uav.check import check_solution
    from milp_uav.solution import SolutionDocument

    doc = SolutionDocument.read(args.solution)
    violations = check_solution(doc)
    if not violations:
        print(
            f"{args.solution}: valid ({len(doc.cluster_heads)} CHs, {len(doc.routes)} routes, "
            f"{doc.totals.chs_visited} CHs visited, {doc.totals.energy_j / 1e3:.3f} kJ)"
        )
        return EXIT_OK
    print(f"{args.solution}: {len(violations)} violations")
    for v in violations:
        print(f"  {v}")
    return EXIT_VIOLATIONS


# -- output paths, checked before any work ---------------------------------------------------


def _file_outputs(*names: str) -> Callable[[argparse.Namespace], Outputs]:
    """The outputs of a command whose options ``names`` (json, plot, out) each name a file."""

    def outputs(args: argparse.Namespace) -> Outputs:
        found = []
        for name in names:
            value = getattr(args, name, None)
            if value:
                kind = "image" if name == "plot" else "file"
                found.append((value, "--" + name, kind))
        return found

    return outputs


def _sweep_outputs(args: argparse.Namespace) -> Outputs:
    return [(args.out, "--out", "dir"), (str(Path(args.out) / "cache"), "--out", "dir")]


def _export_outputs(args: argparse.Namespace) -> Outputs:
    from milp_uav.export import export_path

    return [(str(export_path(args.out, args.format)[0]), "--out", "file")]


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse every output that could not be written, and any output that is also an input."""
    from milp_uav.io import check_output_dir, check_output_file, output_target

    outputs: Outputs = args.outputs(args) if getattr(args, "outputs", None) else []
    inputs = [getattr(args, "scenario", None), getattr(args, "instance", None)]
    inputs += getattr(args, "instances", None) or []
    inputs.append(getattr(args, "solution", None))
    read = {output_target(p).resolve() for p in inputs if p}
    for path, option, kind in outputs:
        if kind == "dir":
            check_output_dir(path, option)
            continue
        check_output_file(path, option)
        if output_target(path).resolve() in read:
            raise InputError(f"{option} {path}: is also an input file; give another name")
        if kind == "image":
            from milp_uav.plots import image_format

            image_format(path)


# -- the parser ------------------------------------------------------------------------------


def _add_run_parser(sub: Any) -> None:
    from milp_uav.clustering import CLUSTERING_METHODS
    from milp_uav.routing import ROUTERS

    p = sub.add_parser(
        "run",
        help="run the whole pipeline on a scenario (default: the paper's)",
        description="Generate the sensor field, cluster it, route the UAVs, print "
        "a summary and optionally write the solution document.",
    )
    _add_scenario_options(p)
    p.add_argument(
        "--clustering",
        choices=CLUSTERING_METHODS,
        default="algo1",
        help="clustering method (default algo1, the paper's Algorithm 1)",
    )
    p.add_argument(
        "--router",
        choices=ROUTERS,
        default="tabu",
        help="routing method (default tabu, as in the paper)",
    )
    p.add_argument(
        "--time-limit",
        type=_time_limit,
        default=None,
        metavar="S",
        help="time limit of the router in seconds (default: the router's own)",
    )
    p.add_argument("--json", metavar="OUT", help="write the solution document (JSON) here")
    p.add_argument(
        "--plot", metavar="OUT.png", help="draw the map of clusters and trajectories (.png, .pdf)"
    )
    p.add_argument(
        "--no-check",
        dest="check",
        action="store_false",
        help="skip the independent check of the result",
    )
    _add_verbose(p, "HiGHS, OR-Tools or PyVRP")
    p.set_defaults(handler=_cmd_run, outputs=_file_outputs("json", "plot"))


def _add_cluster_parser(sub: Any) -> None:
    from milp_uav.clustering import CLUSTERING_METHODS
    from milp_uav.clustering.baselines import HCA_LINKAGES

    p = sub.add_parser(
        "cluster",
        help="solve P2: place cluster heads, assign sensors",
        description="Cluster the scenario's sensor field with one method and print the "
        "number of CHs, the largest cluster, the largest sensor-CH distance and, for the "
        "MILP, its bound and gap.",
    )
    _add_scenario_options(p)
    p.add_argument(
        "--method",
        choices=CLUSTERING_METHODS,
        default="algo1",
        help="clustering method (default: algo1, the paper's Algorithm 1)",
    )
    _add_p2_model_options(p)
    p.add_argument(
        "--time-limit",
        type=_time_limit,
        default=120.0,
        metavar="S",
        help="time limit of the MILP in seconds, both levels together (default 120)",
    )
    p.add_argument(
        "--threads", type=_threads, default=None, help="HiGHS threads (default: HiGHS's)"
    )
    p.add_argument(
        "--linkage", choices=HCA_LINKAGES, default="complete", help="HCA linkage (default complete)"
    )
    p.add_argument(
        "--relocation",
        choices=("socp", "stepwise"),
        default="socp",
        help="algo1's move towards the dock: exact SOCP (default) or the paper's stepwise loop",
    )
    p.add_argument("--json", metavar="OUT", help="write the solution document (JSON) here")
    p.add_argument("--plot", metavar="OUT.png", help="draw sensors, CHs, range discs and dock")
    _add_verbose(p, "HiGHS")
    p.set_defaults(handler=_cmd_cluster, outputs=_file_outputs("json", "plot"))


def _add_export_parser(sub: Any) -> None:
    from milp_uav.clustering import CLUSTERING_METHODS

    p = sub.add_parser(
        "export",
        help="write a model as .lp or .mps",
        description="Build the MILP of a problem for the scenario and write it in LP or MPS "
        "format, exactly as it is passed to HiGHS.",
    )
    _add_scenario_options(p)
    p.add_argument("--problem", choices=("p2", "p4"), required=True, help="which model")
    p.add_argument(
        "--format",
        choices=("lp", "mps"),
        default=None,
        help="file format (default: from the suffix of --out)",
    )
    p.add_argument("--out", required=True, metavar="FILE", help="output file")
    p.add_argument(
        "--objective",
        choices=("count", "cost", "weighted", "served", "fleet"),
        default=None,
        help="P2: count (fewest CHs, default), cost (least squared distance) or weighted; "
        "P4: served, fleet, cost or weighted (one objective keeping the lexicographic order, "
        "default)",
    )
    p.add_argument(
        "--instance",
        metavar="FILE",
        help="P4: a routing instance file instead of the scenario (Solomon .txt or milp-uav .json)",
    )
    p.add_argument(
        "--clustering",
        choices=CLUSTERING_METHODS,
        default="algo1",
        help="P4: clustering method of the scenario",
    )
    _add_p2_model_options(p)
    p.set_defaults(handler=_cmd_export, outputs=_export_outputs)


def _add_route_parser(sub: Any) -> None:
    from milp_uav.routing import ROUTERS

    p = sub.add_parser(
        "route",
        help="solve P4 on a stand-alone routing instance",
        description="Route vehicles on a routing instance file (Solomon VRPTW .txt, or the "
        "project's own .json from 'milp-uav instance') and print the routes.",
    )
    p.add_argument("--instance", required=True, metavar="FILE", help="Solomon .txt or .json")
    p.add_argument(
        "--customers",
        type=_count,
        default=None,
        metavar="N",
        help="Solomon: keep the depot and the first N customers (25, 50, 100)",
    )
    p.add_argument("--router", choices=ROUTERS, default="tabu", help="routing method")
    p.add_argument(
        "--time-limit",
        type=_time_limit,
        default=None,
        metavar="S",
        help="time limit in seconds (default: the router's own)",
    )
    p.add_argument("--json", metavar="OUT", help="write the routing solution (JSON) here")
    _add_verbose(p, "HiGHS, OR-Tools or PyVRP")
    p.set_defaults(handler=_cmd_route, outputs=_file_outputs("json"))


def _add_instance_parser(sub: Any) -> None:
    from milp_uav.clustering import CLUSTERING_METHODS

    p = sub.add_parser(
        "instance",
        help="write the routing instance of a scenario as JSON",
        description="Cluster the scenario and write the routing instance (dock + CHs) in the "
        "project's JSON format, optionally keeping a seeded random subset of CHs.",
    )
    _add_scenario_options(p)
    p.add_argument("--out", required=True, metavar="FILE.json")
    p.add_argument(
        "--clustering",
        choices=CLUSTERING_METHODS,
        default="algo1",
        help="clustering method (default algo1)",
    )
    p.add_argument(
        "--chs",
        type=_count,
        default=None,
        metavar="N",
        help="keep N CHs chosen at random (seeded by the scenario's seed)",
    )
    p.set_defaults(handler=_cmd_instance, outputs=_file_outputs("out"))


def _add_gap_parser(sub: Any) -> None:
    from milp_uav.clustering import CLUSTERING_METHODS

    p = sub.add_parser(
        "gap",
        help="optimality gaps of the metaheuristics against proven optima and bounds",
        description="For each instance run every metaheuristic under each time budget and the "
        "exact methods (set partitioning, else the arc MILP, else column generation for a bound); "
        "report each method level by level (CHs served, UAVs, energy) against the proven bound. "
        "Results are cached per instance in OUT/cache: an interrupted run resumes.",
    )
    _add_scenario_options(p)
    g = p.add_argument_group("instances")
    g.add_argument(
        "--chs",
        type=_int_list,
        default=[5, 10, 15, 20, 25],
        metavar="K,K,...",
        help="instance sizes: CHs drawn at random from each field (default 5,10,15,20,25)",
    )
    g.add_argument(
        "--seeds", type=_count, default=10, help="fields (seeds 0..N-1) per size (default 10)"
    )
    g.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="draw a parameter per instance uniformly, e.g. --vary battery_mah=1000:2000",
    )
    g.add_argument(
        "--clustering",
        choices=CLUSTERING_METHODS,
        default="algo1",
        help="clustering of each field (default algo1)",
    )
    g.add_argument(
        "--instances",
        nargs="+",
        metavar="FILE",
        help="instance files instead (Solomon .txt or milp-uav .json)",
    )
    g.add_argument("--customers", type=_count, default=None, help="Solomon: first N customers")
    g = p.add_argument_group("methods and limits")
    g.add_argument(
        "--methods",
        default="tabu,sa,gls,generic-tabu,greedy,auto",
        help="metaheuristics, comma-separated (default: all OR-Tools ones; pyvrp adds PyVRP)",
    )
    g.add_argument(
        "--time-limits",
        type=_time_limit_list,
        default=[5.0],
        metavar="S,S,...",
        help="time budget(s) per heuristic run in seconds (default 5)",
    )
    g.add_argument(
        "--exact-time-limit",
        type=_time_limit,
        default=120.0,
        metavar="S",
        help="time for the exact reference per instance (default 120)",
    )
    _add_sweep_options(p, "instances solved in parallel (default 1)", "out/gap")
    p.set_defaults(handler=_cmd_gap, outputs=_sweep_outputs)


def _add_sweep_options(p: argparse.ArgumentParser, jobs_help: str, out: str) -> None:
    p.add_argument("--jobs", type=_jobs, default=1, help=jobs_help)
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster")
    p.add_argument("--out", default=out, help=f"output folder (default {out})")


def _add_figures_parser(sub: Any) -> None:
    p = sub.add_parser(
        "figures",
        help="reproduce the paper's Figs. 1-6 (PNG and CSV)",
        description="Sweep the paper's axes (d_th, battery, deadline) over several sensor "
        "fields and write each figure as PNG and CSV. Every data point is cached in OUT/cache: "
        "an interrupted run resumes.",
    )
    _add_scenario_options(p)
    p.add_argument(
        "--fig",
        default="all",
        type=_figure_list,
        help="which figures: all, or e.g. 1,3,5 (default all)",
    )
    p.add_argument(
        "--scenarios",
        type=_count,
        default=10,
        help="sensor fields averaged in Fig. 1 (default 10; the paper: 100)",
    )
    p.add_argument(
        "--routing-fields",
        type=_count,
        default=1,
        help="fields of Figs. 3-6 (default 1: the field of Fig. 2, as in the paper)",
    )
    for option, default, text in (
        ("--heuristic-time", 3.0, "time of each Tabu/SA/GLS run in seconds (default 3)"),
        ("--exact-time", 60.0, "time limit of each exact routing (default 60)"),
        ("--milp-time", 15.0, "time limit of each P2 MILP in Fig. 1 (default 15)"),
    ):
        p.add_argument(option, type=_time_limit, default=default, metavar="S", help=text)
    _add_sweep_options(p, "data points computed in parallel (default 1)", "out/figures")
    p.set_defaults(handler=_cmd_figures, outputs=_sweep_outputs)


def _add_explain_parser(sub: Any) -> None:
    p = sub.add_parser(
        "explain",
        help="print a model: sets, variables, constraint families, tags, LP bound",
        description="Build the P2 or P4 model of a scenario and print its sets and sizes, its "
        "variables by kind, every constraint family with its tag, row count and the place in "
        "formulations/ where it is documented, and its LP relaxation bound against the "
        "integer optimum.",
    )
    _add_scenario_options(p)
    p.add_argument("--problem", choices=("p2", "p4"), required=True)
    p.add_argument("--chs", type=_count, default=None, help="P4: keep the first N CHs only")
    _add_p2_model_options(p)
    p.add_argument(
        "--time-limit",
        type=_time_limit,
        default=60.0,
        metavar="S",
        help="time limit of the LP and the MILP (default 60)",
    )
    p.add_argument("--no-solve", action="store_true", help="describe only, solve nothing")
    _add_verbose(p, "HiGHS")
    p.set_defaults(handler=_cmd_explain)


def _add_check_and_scenario_parsers(sub: Any) -> None:
    p = sub.add_parser(
        "check",
        help="verify a solution document independently",
        description="Recompute times, energy and every constraint of a solution "
        "document from its scenario and positions; print every violation. Exit "
        "status 1 if there is any.",
    )
    p.add_argument("solution", metavar="SOLUTION.json")
    p.set_defaults(handler=_cmd_check)

    p = sub.add_parser(
        "scenario",
        help="print the resolved scenario and derived quantities",
        description="Print a scenario as TOML (after --scenario and --set) with "
        "the quantities derived from it, or list every parameter with --keys.",
    )
    _add_scenario_options(p)
    p.add_argument(
        "--keys", action="store_true", help="list every parameter, its default, its meaning"
    )
    p.set_defaults(handler=_cmd_scenario)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="milp-uav",
        description="Energy-efficient multi-UAV data collection from clustered IoT sensors "
        "with deadlines: exact MILP models on HiGHS and the paper's metaheuristics.",
        epilog="Exit status: 0 success, 1 the checker found violations, 2 bad input (or a file "
        "that cannot be read or written), 3 internal error, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"milp-uav {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help=f"show the traceback of an internal error (or set {DEBUG_ENV}=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in (
        _add_run_parser,
        _add_cluster_parser,
        _add_export_parser,
        _add_route_parser,
        _add_instance_parser,
        _add_gap_parser,
        _add_figures_parser,
        _add_explain_parser,
        _add_check_and_scenario_parsers,
    ):
        add(sub)
    return parser


# -- the guard -------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every failure is one line on stderr and an exit status (see above)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list or os.environ.get(DEBUG_ENV, "") not in ("", "0")
    # a solver's log handler that meets a closed pipe (milp-uav ... | head) stays quiet
    # instead of printing logging's own traceback
    logging.raiseExceptions = debug
    try:
        parser = build_parser()
        args = parser.parse_args(args_list)
        if getattr(args, "handler", None) is None:
            parser.print_help()
            return EXIT_INPUT
        _check_paths(args)
        return int(args.handler(args))
    except KeyboardInterrupt:
        _say("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        _silence_stdout()
        return EXIT_OK
    except InputError as err:
        _say(f"error: {err}")
        return EXIT_INPUT
    except OSError as err:
        if err.filename is None:
            return _internal_error(err, debug)
        _say(f"error: {err.filename}: {err.strerror or err}")
        return EXIT_INPUT
    except MemoryError:
        _say("error: out of memory: the problem is too large for this machine")
        return EXIT_INPUT
    except Exception as err:
        return _internal_error(err, debug)


def _internal_error(err: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    text = " ".join(str(err).split())
    text = text if len(text) <= 300 else text[:297] + "..."
    hint = "" if debug else f"; rerun with --debug (or {DEBUG_ENV}=1) to see the traceback"
    _say(
        f"internal error: {type(err).__name__}: {text} (a bug in milp-uav; please report it "
        f"with the command and the output of 'milp-uav --version'{hint})"
    )
    return EXIT_INTERNAL


def _say(text: str) -> None:
    """One line on stderr, whatever the message holds."""
    print("milp-uav: " + " ".join(text.split()), file=sys.stderr)


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
