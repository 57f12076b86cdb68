"""``milp-uav export``: write the MILP of P2 or P4 as .lp or .mps."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK
from milp_uav.cli.outputs import Outputs


def add_parser(sub: Any) -> None:
    from milp_uav.export import (
        EXPORT_FORMATS,
        P2_EXPORT_OBJECTIVES,
        P4_EXPORT_OBJECTIVES,
        PROBLEMS,
    )

    p = sub.add_parser(
        "export",
        help="write a model as .lp or .mps",
        description="Build the MILP of a problem for the scenario and write it in LP or MPS "
        "format, exactly as it is passed to HiGHS.",
    )
    opt.add_scenario_options(p)
    opt.add_sensor_options(p)
    p.add_argument("--problem", choices=PROBLEMS, required=True, help="which model")
    p.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        default=None,
        help="file format (default: from the suffix of --out)",
    )
    p.add_argument("--out", required=True, metavar="FILE", help="output file")
    p.add_argument(
        "--objective",
        choices=tuple(dict.fromkeys((*P2_EXPORT_OBJECTIVES, *P4_EXPORT_OBJECTIVES))),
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
    opt.add_clustering_option(p, "P4: clustering method of the scenario")
    opt.add_p2_model_options(p)
    p.set_defaults(handler=run, outputs=outputs)


def outputs(args: argparse.Namespace) -> Outputs:
    from milp_uav.export import export_path

    return [(str(export_path(args.out, args.format)[0]), "--out", "file")]


def run(args: argparse.Namespace) -> int:
    from milp_uav.export import default_objective, export_problem

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    objective = args.objective or default_objective(args.problem)
    path, summary = export_problem(
        scenario if sensor_file is None else sensor_file.scenario,
        args.problem,
        args.out,
        fmt=args.format,
        grid_step_m=args.grid_step,
        linking=args.linking,
        objective=objective,
        clustering=args.clustering,
        instance_path=args.instance,
        field=None if sensor_file is None else sensor_file.field,
    )
    print(f"{args.problem.upper()} ({objective}) written to {path}: {summary}")
    return EXIT_OK
