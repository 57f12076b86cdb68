"""``milp-uav scenario``: print the resolved scenario and what follows from it, or every key."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "scenario",
        help="print the resolved scenario and derived quantities",
        description="Print a scenario as TOML (after --scenario and --set) with "
        "the quantities derived from it, or list every parameter with --keys.",
    )
    opt.add_scenario_options(p)
    p.add_argument(
        "--keys", action="store_true", help="list every parameter, its default, its meaning"
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from milp_uav.scenario import parameter_docs

    if args.keys:
        for key, default, doc in parameter_docs():
            shown = "(centre)" if default is None and "dock" in key else default
            shown = "(unlimited)" if default is None and "max_uavs" in key else shown
            print(f"{key:34s} {shown!s:>12s}  {doc}")
        return EXIT_OK
    scenario = opt.load_scenario(args)
    print(scenario.to_toml(), end="")
    from milp_uav.report import derived_quantities

    print("\n# derived from the parameters above")
    for label, value in derived_quantities(scenario):
        print(f"# {label}: {value}")
    return EXIT_OK
