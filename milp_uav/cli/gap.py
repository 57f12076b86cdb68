"""``milp-uav gap``: optimality gaps of the metaheuristics against proven optima and bounds."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_INTERRUPTED, EXIT_OK
from milp_uav.cli.outputs import sweep_outputs

# instance sizes (CHs drawn from each field) and fields per size, unless told
DEFAULT_SIZES = (5, 10, 15, 20, 25)
DEFAULT_SEEDS = 10


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "gap",
        help="optimality gaps of the metaheuristics against proven optima and bounds",
        description="For each instance run every metaheuristic under each time budget and the "
        "exact methods (set partitioning, else the arc MILP, else column generation for a bound); "
        "report each method level by level (CHs served, UAVs, energy) against the proven bound. "
        "Results are cached per instance in OUT/cache: an interrupted run resumes.",
    )
    opt.add_scenario_options(p)
    _add_instance_options(p)
    _add_method_and_limit_options(p)
    opt.add_sweep_options(p, "instances solved in parallel (default 1)", "out/gap")
    p.set_defaults(handler=run, outputs=sweep_outputs)


def _add_instance_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("instances")
    g.add_argument(
        "--chs",
        type=opt.int_list,
        default=list(DEFAULT_SIZES),
        metavar="K,K,...",
        help="instance sizes: CHs drawn at random from each field "
        f"(default {','.join(str(k) for k in DEFAULT_SIZES)})",
    )
    g.add_argument(
        "--seeds",
        type=opt.count,
        default=DEFAULT_SEEDS,
        help=f"fields (seeds 0..N-1) per size (default {DEFAULT_SEEDS})",
    )
    g.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="draw a parameter per instance uniformly, e.g. --vary battery_mah=1000:2000",
    )
    opt.add_clustering_option(g, "clustering of each field (default {default})")
    g.add_argument(
        "--instances",
        nargs="+",
        metavar="FILE",
        help="instance files instead (Solomon .txt or milp-uav .json)",
    )
    g.add_argument("--customers", type=opt.count, default=None, help="Solomon: first N customers")


def _add_method_and_limit_options(p: argparse.ArgumentParser) -> None:
    from milp_uav.experiments.gaps import GapConfig

    defaults = GapConfig()
    g = p.add_argument_group("methods and limits")
    g.add_argument(
        "--methods",
        default=",".join(defaults.methods),
        help="metaheuristics, comma-separated (default: all OR-Tools ones; pyvrp adds PyVRP)",
    )
    g.add_argument(
        "--time-limits",
        type=opt.time_limit_list,
        default=list(defaults.time_limits_s),
        metavar="S,S,...",
        help="time budget(s) per heuristic run in seconds "
        f"(default {','.join(f'{t:g}' for t in defaults.time_limits_s)})",
    )
    g.add_argument(
        "--exact-time-limit",
        type=opt.time_limit,
        default=defaults.exact_time_limit_s,
        metavar="S",
        help=f"time for the exact reference per instance (default {defaults.exact_time_limit_s:g})",
    )


def run(args: argparse.Namespace) -> int:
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
        scenario = opt.load_scenario(args)
        instances = generated_instances(
            scenario, args.chs, args.seeds, parse_vary(args.vary), args.clustering
        )
    out = Path(args.out)
    print(
        f"gap study: {len(instances)} instances x {len(config.methods)} methods x "
        f"{len(config.time_limits_s)} budgets; exact reference within "
        f"{config.exact_time_limit_s:g} s per instance; results in {out}"
    )
    study = run_gap(instances, config, out, jobs=args.jobs, scheduler=args.scheduler)
    print(format_table(study.summary))
    for failure in study.failures:
        print(f"failed: {failure.get('task_key')}: {failure.get('error')}")
    print(
        f"{study.ran} instances run, {study.skipped} taken from the cache, "
        f"{len(study.failures)} failed, {study.seconds:.1f} s"
    )
    print(
        f"rows: {study.csv_path}; summary: {study.summary_path}"
        + (f"; plot: {study.plot_path}" if study.plot_path else "")
    )
    if study.interrupted:
        print(
            "interrupted: finished instances are saved; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK
