"""The differential harness: every router and clustering method on a random case, judged.

:func:`run_case` builds the case of a kind and seed (:mod:`milp_uav.testing.instances`),
runs every method on it through the package's public entry points only
(:func:`milp_uav.routing.route`, :func:`milp_uav.clustering.cluster`,
:func:`milp_uav.pipeline.run_pipeline`, :func:`milp_uav.check.check_solution`), and
judges each result against the oracles of :mod:`milp_uav.testing.oracle`:

- ``crash``: the method raised (a refusal the method documents, such as column
  PyVRP on an instance whose cost is not its resource, or the peer ``vrpsolver`` on an
  instance it does not express or without its optional package, is ``declined`` instead);
- ``invalid``: a result that claims a solution breaks the instance (the oracle's own
  evaluation), its reported value differs from the recomputed one, a solution document
  has checker violations or does not read back, a clustering breaks range, capacity or
  assignment;
- ``disagreement``: an "optimal" claim that is not the oracle's optimum (served,
  vehicles, cost within a relative 1e-6), an "infeasible" claim on a feasible instance,
  termination and status that contradict each other, a bound on the wrong side of the
  optimum, any result better than the optimum (or than another method's proven one),
  two proven optima that differ, a clustering with fewer CHs than the fewest possible,
  and, on an instance whose legs' speeds are decisions, a router that plans at v_max and
  re-times (all but 'sp' and 'exact') claiming a proof, a bound or a level bound (the
  oracle prices every route at its least-energy speeds, so what they claim of the
  fixed-speed restriction is judged against the speed optimum);
- ``overtime`` (not a wrong answer, but recorded): a run that took more than twice its
  time limit plus 5 s.

The multi-dock cases (``--kind docks``) are judged by :mod:`milp_uav.testing.docks`
against the dock oracle, by the same categories.

Every failure carries a reproducer: ``python -m milp_uav.testing --kind K --seed S
--method M`` reruns that case and method and prints the verdict.
"""

from __future__ import annotations

import time
from typing import Any

from milp_uav.result import SolveInfo
from milp_uav.testing.docks import run_docks_case
from milp_uav.testing.instances import Case, make_case
from milp_uav.testing.judging import (
    OVERTIME,
    CaseReport,
    Failure,
    Judge,
    Limits,
    RunRecord,
    documented_refusal,
    error_line,
    judge_against_each_other,
    judge_routing_run,
    oracle_for,
    oracle_summary,
    own_warm_start,
    router_options,
    router_time_limit,
    run_record,
)
from milp_uav.testing.oracle import RouteSetCheck
from milp_uav.testing.scenarios import run_clustering_case, run_uav_case

__all__ = ["CaseReport", "Failure", "Limits", "RunRecord", "case_list", "run_case", "tally"]

# Kinds of cases 0, 1, 2, ...: case i has the kind SCHEDULE[i % 20] and the seed i.
SCHEDULE = (
    ("routing",) * 6 + ("nonmetric",) * 4 + ("solomon",) * 3 + ("uav",) * 3 + ("clustering",) * 4
)


def case_list(count: int, first: int = 0) -> list[tuple[str, int]]:
    """(kind, seed) of the cases numbered first .. first + count - 1 (see :data:`SCHEDULE`)."""
    return [(SCHEDULE[i % len(SCHEDULE)], i) for i in range(first, first + count)]


def run_routing_case(
    case: Case, limits: Limits, methods: tuple[str, ...] | None = None
) -> CaseReport:
    """Every router on a generic instance, each judged against the oracle."""
    from milp_uav.routing import EXACT_ROUTERS, ROUTERS, route

    assert case.routing is not None
    instance = case.routing
    report = CaseReport(case.kind, case.seed, case.description, size=instance.n_nodes - 1)
    judge = Judge(case)
    oracle, why = oracle_for(instance, limits)
    report.oracle = oracle_summary(oracle, why)
    warm = None
    if not own_warm_start(case.seed):
        try:
            warm = route(
                instance,
                "gls",
                time_limit_s=limits.heuristic_time_limit_s,
                **router_options("gls", limits),
            )
        except Exception:
            warm = None  # the gls run below reports the crash
    results: dict[str, tuple[RouteSetCheck, SolveInfo]] = {}
    for router in ROUTERS:
        if methods and router not in methods:
            continue
        start = time.perf_counter()
        try:
            extra = {"warm_start": warm} if router in EXACT_ROUTERS and warm is not None else {}
            solution = route(
                instance,
                router,
                time_limit_s=router_time_limit(router, limits),
                **extra,
                **router_options(router, limits),
            )
        except Exception as err:  # every exception is a finding, never a stop
            declined = documented_refusal(router, err)
            if not declined:
                judge.fail(router, "crash", "exception", error_line(err))
            report.runs.append(
                RunRecord(
                    router,
                    round(time.perf_counter() - start, 3),
                    error=error_line(err),
                    declined=declined,
                )
            )
            continue
        seconds = time.perf_counter() - start
        judge.timed(router, seconds, router_time_limit(router, limits))
        reported = (solution.value.served, solution.value.vehicles, solution.value.cost)
        value = judge_routing_run(
            judge, instance, router, solution.routes, reported, solution.info, oracle
        )
        results[router] = (value, solution.info)
        report.runs.append(run_record(router, seconds, solution.info, value))
    if oracle is None:
        judge_against_each_other(judge, instance, results)
    report.failures = judge.failures
    return report


def run_case(
    kind: str, seed: int, limits: Limits | None = None, methods: tuple[str, ...] | None = None
) -> CaseReport:
    """Build the case of a kind and seed, run every method (or those named), judge them."""
    limits = limits or Limits()
    start = time.perf_counter()
    try:
        case = make_case(kind, seed)
    except Exception as err:
        report = CaseReport(kind, seed, "")
        report.failures.append(
            Failure(kind, seed, "generator", "crash", "exception", error_line(err))
        )
        return report
    if case.skip_reason:
        report = CaseReport(kind, seed, case.description, skipped=case.skip_reason)
    elif case.routing is not None:
        report = run_routing_case(case, limits, methods)
    elif case.depots is not None:
        report = run_docks_case(case, limits, methods)
    elif kind == "uav":
        report = run_uav_case(case, limits, methods)
    else:
        report = run_clustering_case(case, limits, methods)
    report.seconds = round(time.perf_counter() - start, 3)
    return report


def tally(reports: list[CaseReport]) -> list[dict[str, Any]]:
    """Per kind and in all: instances, skipped, runs, declined, crashes, invalid, disagreements.

    Each failure counts once (a run may have several); ``declined`` counts documented
    refusals and ``overtime`` runs far beyond their time limit, neither a wrong answer.
    """
    kinds = sorted({r.kind for r in reports})
    rows = []
    for kind in [*kinds, "all"]:
        chosen = [r for r in reports if kind in ("all", r.kind)]
        failures = [f for r in chosen for f in r.failures]
        rows.append(
            {
                "kind": kind,
                "instances": sum(1 for r in chosen if not r.skipped),
                "skipped": sum(1 for r in chosen if r.skipped),
                "runs": sum(len(r.runs) for r in chosen),
                "declined": sum(1 for r in chosen for run in r.runs if run.declined),
                "crashes": sum(1 for f in failures if f.category == "crash"),
                "invalid": sum(1 for f in failures if f.category == "invalid"),
                "disagreements": sum(1 for f in failures if f.category == "disagreement"),
                "overtime": sum(1 for f in failures if f.category == OVERTIME),
                "seconds": round(sum(r.seconds for r in chosen), 1),
                "slowest_run_s": max((run.seconds for r in chosen for run in r.runs), default=0.0),
            }
        )
    return rows
