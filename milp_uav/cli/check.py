"""``milp-uav check``: verify a solution document independently."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli.exits import EXIT_OK, EXIT_VIOLATIONS


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "check",
        help="verify a solution document independently",
        description="Recompute times, energy and every constraint of a solution "
        "document from its scenario and positions; print every violation. Exit "
        "status 1 if there is any.",
    )
    p.add_argument("solution", metavar="SOLUTION.json")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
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
