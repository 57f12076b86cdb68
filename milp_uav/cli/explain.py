"""``milp-uav explain``: print a model's sets, variables, constraint families and LP bound."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK


def add_parser(sub: Any) -> None:
    from milp_uav.explain import DEFAULT_TIME_LIMIT_S
    from milp_uav.export import PROBLEMS

    p = sub.add_parser(
        "explain",
        help="print a model: sets, variables, constraint families, tags, LP bound",
        description="Build the P2 or P4 model of a scenario and print its sets and sizes, its "
        "variables by kind, every constraint family with its tag, row count and the place in "
        "formulations/ where it is documented, and its LP relaxation bound against the "
        "integer optimum.",
    )
    opt.add_scenario_options(p)
    opt.add_sensor_options(p)
    p.add_argument("--problem", choices=PROBLEMS, required=True)
    p.add_argument(
        "--chs",
        type=opt.count,
        default=None,
        help="P4: N of the CHs, drawn at random with the scenario's seed (as instance --chs)",
    )
    opt.add_p2_model_options(p)
    opt.add_solver_options(
        p,
        time_limit_default=DEFAULT_TIME_LIMIT_S,
        time_limit_help=f"time limit of the LP and the MILP (default {DEFAULT_TIME_LIMIT_S:g})",
    )
    p.add_argument("--no-solve", action="store_true", help="describe only, solve nothing")
    opt.add_verbose(p, "HiGHS")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from milp_uav.explain import explain_model, problem_model

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    model, title = problem_model(
        scenario if sensor_file is None else sensor_file.scenario,
        args.problem,
        chs=args.chs,
        grid_step_m=args.grid_step,
        linking=args.linking,
        field=None if sensor_file is None else sensor_file.field,
    )
    text = explain_model(
        model,
        title=title,
        lp_and_mip=not args.no_solve,
        time_limit_s=args.time_limit,
        log=args.verbose,
        **opt.solver_choice(args, True, "explain"),
    )
    print(text)
    return EXIT_OK
