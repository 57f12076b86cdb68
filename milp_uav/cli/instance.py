"""``milp-uav instance``: write a scenario's routing instance (dock + CHs) as JSON."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.cli.exits import EXIT_OK
from milp_uav.cli.outputs import file_outputs


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "instance",
        help="write the routing instance of a scenario as JSON",
        description="Cluster the scenario and write the routing instance (dock + CHs) in the "
        "project's JSON format, optionally keeping a seeded random subset of CHs.",
    )
    opt.add_scenario_options(p)
    opt.add_sensor_options(p)
    p.add_argument("--out", required=True, metavar="FILE.json")
    opt.add_clustering_option(p, "clustering method (default {default})")
    p.add_argument(
        "--chs",
        type=opt.count,
        default=None,
        metavar="N",
        help="keep N CHs chosen at random (seeded by the scenario's seed)",
    )
    p.set_defaults(handler=run, outputs=file_outputs("out"))


def run(args: argparse.Namespace) -> int:
    from milp_uav.problems.routing_io import write_routing_instance
    from milp_uav.scenario_models import scenario_routing_instance

    scenario = opt.load_scenario(args)
    sensor_file = opt.load_field(args, scenario)
    if sensor_file is not None:
        scenario = sensor_file.scenario
    field = None if sensor_file is None else sensor_file.field
    instance = scenario_routing_instance(scenario, args.clustering, args.chs, field)
    path = write_routing_instance(instance, args.out)
    print(f"routing instance {instance.name} ({instance.n_nodes - 1} CHs) written to {path}")
    return EXIT_OK
