"""Rerun one case of the differential harness: ``python -m milp_uav.testing --kind K --seed S``.

Prints the case, the oracle's optimum, every run and every failure; exit status 1 when
anything failed. ``--method`` (repeatable) runs only those methods.
"""

from __future__ import annotations

import argparse
import json
import sys

from milp_uav.testing.harness import Limits, run_case
from milp_uav.testing.instances import KINDS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m milp_uav.testing", description=__doc__)
    parser.add_argument("--kind", required=True, choices=KINDS)
    parser.add_argument("--seed", required=True, type=int)
    parser.add_argument("--method", action="append", help="only this method (repeatable)")
    parser.add_argument("--time-limit", type=float, default=Limits.time_limit_s)
    parser.add_argument("--json", action="store_true", help="print the whole report as JSON")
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
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
