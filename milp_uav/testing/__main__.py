"""Rerun one case of the differential harness: ``python -m milp_uav.testing --kind K --seed S``.

Prints the case, the oracle's optimum, every run and every failure; exit status 1 when
anything failed. ``--method`` (repeatable) runs only those methods. ``--shrink`` (routing
kinds and ``docks``, one method) then drops customers (CHs and docks) and limits while the
same failures persist and prints the smallest instance as Python code.
"""

from __future__ import annotations

import argparse
import json
import sys

from milp_uav.testing.docks import run_docks_case
from milp_uav.testing.harness import CaseReport, Limits, run_case, run_routing_case
from milp_uav.testing.instances import KINDS, Case, make_case
from milp_uav.testing.judging import router_time_limit
from milp_uav.testing.shrink import depot_instance_code, instance_code, shrink, shrink_docks


def shrink_docks_case(case: Case, checks: set[tuple[str, str]], method: str, limits: Limits) -> int:
    """Shrink a failing multi-dock case while ``method`` fails the same checks; print it."""

    def fails(instance: object) -> bool:
        trial = Case(case.kind, case.seed, "shrunk", depots=instance)  # type: ignore[arg-type]
        found = run_docks_case(trial, limits, (method,)).failures
        return checks <= {(f.category, f.check) for f in found if f.method == method}

    assert case.depots is not None
    smallest = shrink_docks(case.depots, fails)
    print(f"# {method} fails {sorted(checks)} on this instance:")
    print(depot_instance_code(smallest))
    print("# from milp_uav.routing.multi_depot import route_from_depots")
    limit = router_time_limit(method, limits)
    print(f"# route_from_depots(instance, {method!r}, time_limit_s={limit!r})")
    return 1


def shrink_case(report: CaseReport, method: str, limits: Limits) -> int:
    """Shrink a failing routing case while ``method`` fails the same checks; print it."""
    case = make_case(report.kind, report.seed)
    checks = {(f.category, f.check) for f in report.failures if f.method == method}
    if case.depots is not None and checks:
        return shrink_docks_case(case, checks, method, limits)
    if case.routing is None or not checks:
        print(f"nothing to shrink: {method} has no failure on a routing instance here")
        return 2

    def fails(instance: object) -> bool:
        trial = Case(case.kind, case.seed, "shrunk", routing=instance)  # type: ignore[arg-type]
        found = run_routing_case(trial, limits, (method,)).failures
        return checks <= {(f.category, f.check) for f in found if f.method == method}

    smallest = shrink(case.routing, fails)
    print(f"# {method} fails {sorted(checks)} on this instance:")
    print(instance_code(smallest))
    print(f"# from milp_uav.routing import route; route(instance, {method!r})")
    return 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m milp_uav.testing", description=__doc__)
    parser.add_argument("--kind", required=True, choices=KINDS)
    parser.add_argument("--seed", required=True, type=int)
    parser.add_argument("--method", action="append", help="only this method (repeatable)")
    parser.add_argument("--time-limit", type=float, default=Limits.time_limit_s)
    parser.add_argument("--json", action="store_true", help="print the whole report as JSON")
    parser.add_argument(
        "--shrink", action="store_true", help="reduce the instance to a minimal reproducer"
    )
    args = parser.parse_args(argv)
    limits = Limits(time_limit_s=args.time_limit)
    report = run_case(args.kind, args.seed, limits, tuple(args.method) if args.method else None)
    if args.json:
        print(json.dumps(report.to_dict(), indent=1, default=str))
        return 1 if report.failures else 0
    print(f"{report.kind} seed {report.seed}: {report.description}")
    if report.skipped:
        print(f"skipped: {report.skipped}")
    print(f"oracle: {report.oracle}")
    for run in report.runs:
        print(
            f"  {run.method:<20} {run.seconds:7.2f} s  {run.termination or '-':<15} "
            f"{run.status or '-':<9} served={run.served} vehicles={run.vehicles} chs={run.chs} "
            f"cost={run.cost} bound={run.bound} violations={run.violations}"
            + (f"  {'declined' if run.declined else 'ERROR'}: {run.error}" if run.error else "")
        )
    for failure in report.failures:
        print(f"FAIL [{failure.category}/{failure.check}] {failure.method}: {failure.message}")
    print(f"{len(report.failures)} failures, {report.seconds:.1f} s")
    if args.shrink:
        if not args.method or len(args.method) != 1:
            parser.error("--shrink needs exactly one --method")
        return shrink_case(report, args.method[0], limits)
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
