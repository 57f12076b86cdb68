"""``milp-uav figures``: reproduce the paper's Figs. 1-6 (PNG and CSV)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_INTERRUPTED, EXIT_OK
from milp_uav.cli.outputs import sweep_outputs


def figure_list(text: str) -> str | list[int]:
    from milp_uav.experiments.figures import FIGURES

    if text == "all":
        return "all"
    figures = [x for x in text.split(",") if x.strip()]
    try:
        chosen = [int(x) for x in figures]
    except ValueError:
        chosen = []
    if not chosen or any(f not in FIGURES for f in chosen):
        raise argparse.ArgumentTypeError(
            f"expected all or figure numbers {FIGURES[0]}-{FIGURES[-1]}, got {text[:40]!r}"
        )
    return chosen


def add_parser(sub: Any) -> None:
    from milp_uav.experiments.figures import FigureConfig

    defaults = FigureConfig()
    p = sub.add_parser(
        "figures",
        help="reproduce the paper's Figs. 1-6 (PNG and CSV)",
        description="Sweep the paper's axes (d_th, battery, deadline) over several sensor "
        "fields and write each figure as PNG and CSV. Every data point is cached in OUT/cache: "
        "an interrupted run resumes.",
    )
    opt.add_scenario_options(p)
    p.add_argument(
        "--fig",
        default="all",
        type=figure_list,
        help="which figures: all, or e.g. 1,3,5 (default all)",
    )
    p.add_argument(
        "--scenarios",
        type=opt.count,
        default=defaults.scenarios,
        help=f"sensor fields averaged in Fig. 1 (default {defaults.scenarios}; the paper: 100)",
    )
    p.add_argument(
        "--routing-fields",
        type=opt.count,
        default=defaults.routing_fields,
        help=f"fields of Figs. 3-6 (default {defaults.routing_fields}: the field of Fig. 2, "
        "as in the paper)",
    )
    for option, default, text in (
        ("--heuristic-time", defaults.heuristic_time_s, "time of each Tabu/SA/GLS run in seconds"),
        ("--exact-time", defaults.exact_time_s, "time limit of each exact routing"),
        ("--milp-time", defaults.milp_clustering_time_s, "time limit of each P2 MILP in Fig. 1"),
    ):
        p.add_argument(
            option,
            type=opt.time_limit,
            default=default,
            metavar="S",
            help=f"{text} (default {default:g})",
        )
    p.add_argument(
        "--best-plan",
        type=opt.time_limit,
        default=None,
        metavar="S",
        help="also draw the best plan (milp-uav run) in Figs. 3-6, S seconds a point "
        "(default: the paper's curves only)",
    )
    opt.add_sweep_options(p, "data points computed in parallel (default 1)", "out/figures")
    p.set_defaults(handler=run, outputs=sweep_outputs)


def run(args: argparse.Namespace) -> int:
    from milp_uav.experiments.figures import FIGURES, FigureConfig, run_figures

    figures = list(FIGURES) if args.fig == "all" else args.fig
    config = FigureConfig(
        scenarios=args.scenarios,
        routing_fields=args.routing_fields,
        heuristic_time_s=args.heuristic_time,
        exact_time_s=args.exact_time,
        milp_clustering_time_s=args.milp_time,
        best_plan_s=args.best_plan or 0.0,
    )
    scenario = opt.load_scenario(args)
    out = Path(args.out)
    print(
        f"figures {', '.join(str(f) for f in figures)}: Fig. 1 over {config.scenarios} fields, "
        f"Figs. 3-6 over {config.routing_fields}; results in {out}"
    )
    sweep = run_figures(scenario, figures, config, out, jobs=args.jobs, scheduler=args.scheduler)
    for path in sweep.files:
        print(f"  {path}")
    print(
        f"{sweep.ran} data points computed, {sweep.skipped} from the cache, {sweep.failed} failed, "
        f"{sweep.seconds:.1f} s"
    )
    if sweep.interrupted:
        print(
            "interrupted: finished data points are saved; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK
