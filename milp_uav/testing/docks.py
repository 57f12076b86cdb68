"""The multi-dock cases of the differential harness (:mod:`milp_uav.testing.harness`).

Every router runs on the case's :class:`~milp_uav.problems.depots.MultiDepotInstance`
through :func:`milp_uav.routing.multi_depot.route_from_depots` (the separate depot
components by the router itself; the coupled ones by set partitioning for ``exact`` and
``sp``, column generation priced per dock for ``bpc`` and ``cg``, each other router's own
way), and each result is judged against the dock oracle
(:mod:`milp_uav.testing.dock_oracle`, which shares no code with it):

- ``invalid``: routes that break the instance by the oracle's check (a route from no
  dock, a CH twice or not reachable from its dock, a deadline, T_F or the battery
  missed, a fleet limit over all docks or per dock broken), with a solution or without
  one (serving nobody is always feasible, so routes handed over must be flyable); a
  reported served, UAVs or energy (or objective) other than the oracle's recomputation;
- ``disagreement``: an "optimal" claim that is not the oracle's optimum (served, UAVs,
  energy within a relative 1e-6), termination and status that contradict each other, a
  run that ends (not at a time limit) without a solution, an "infeasible" claim, a level
  proven at another value than the optimum's, a bound on the wrong side of the optimum,
  any result better than it; and the instance itself: a feasible route through a CH not
  reachable alone from its dock (the package serves only reachable CHs, which the
  triangle inequality makes exact);
- ``crash`` and ``overtime`` as for every kind (a documented refusal is ``declined``).
"""

from __future__ import annotations

import math
import time
from typing import Any

from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.testing.dock_oracle import (
    MAX_DOCK_ORACLE_CHS,
    DockOptimum,
    DockRoute,
    DockSetCheck,
    check_dock_routes,
    dock_optimum,
)
from milp_uav.testing.instances import Case
from milp_uav.testing.judging import (
    CLAIM_GAP,
    COST_REL_TOL,
    CaseReport,
    Judge,
    Limits,
    RunRecord,
    documented_refusal,
    error_line,
    router_options,
    router_time_limit,
)

__all__ = ["dock_summary", "judge_docks_run", "run_docks_case"]


def _cost_tol(value: float) -> float:
    return COST_REL_TOL * max(1.0, abs(value)) + 1e-9


def _key(value: DockSetCheck | DockOptimum) -> tuple[int, int, float]:
    return (value.served, value.vehicles, value.cost)


def _better(a: tuple[int, int, float], b: tuple[int, int, float]) -> bool:
    """Whether (served, UAVs, energy) a is strictly better than b in P4's order."""
    if a[0] != b[0]:
        return a[0] > b[0]
    if a[1] != b[1]:
        return a[1] < b[1]
    return a[2] < b[2] - _cost_tol(b[2])


def _equal(a: tuple[int, int, float], b: tuple[int, int, float]) -> bool:
    return a[:2] == b[:2] and abs(a[2] - b[2]) <= _cost_tol(b[2])


def _levels(info: SolveInfo) -> dict[str, dict[str, Any]]:
    levels = info.details.get("levels") if isinstance(info.details, dict) else None
    if not isinstance(levels, dict):
        return {}
    return {str(k): v for k, v in levels.items() if isinstance(v, dict)}


def judge_docks_run(
    judge: Judge,
    instance: Any,
    method: str,
    routes: tuple[DockRoute, ...] | list[DockRoute],
    reported: tuple[int, int, float],
    info: SolveInfo,
    oracle: DockOptimum | None,
) -> DockSetCheck:
    """Feasibility, reports, claims and bounds of one multi-dock result (module docstring)."""
    value = check_dock_routes(instance, routes)
    has = info.status is not SolutionStatus.NONE
    if has and not value.feasible:
        judge.fail(method, "invalid", "infeasible", "; ".join(value.problems[:4]))
    elif has:
        if not _equal(reported, _key(value)):
            judge.fail(
                method,
                "invalid",
                "misreported",
                f"reports {reported[0]} served, {reported[1]} UAVs, energy {reported[2]!r}; "
                f"recomputed {value.served}, {value.vehicles}, {value.cost!r}",
            )
        if info.objective is not None and abs(info.objective - value.cost) > _cost_tol(value.cost):
            judge.fail(
                method,
                "invalid",
                "misreported",
                f"objective {info.objective!r}, recomputed energy {value.cost!r}",
            )
    elif routes and not value.feasible:
        # what the user is handed cannot be flown, though serving nobody always can
        judge.fail(
            method,
            "invalid",
            "no solution",
            f"status none with routes that break the instance: {'; '.join(value.problems[:3])}",
        )
    elif info.termination in (Termination.COMPLETED, Termination.OPTIMAL):
        judge.fail(
            method,
            "disagreement",
            "no solution",
            f"ends {info.termination.value} without a solution; serving nobody is feasible",
        )
    claims = info.termination is Termination.OPTIMAL or info.status is SolutionStatus.OPTIMAL
    if (info.termination is Termination.OPTIMAL) != (info.status is SolutionStatus.OPTIMAL):
        judge.fail(
            method,
            "disagreement",
            "claim",
            f"termination {info.termination.value} with status {info.status.value}",
        )
    if claims and info.gap is not None and info.gap > CLAIM_GAP:
        judge.fail(method, "disagreement", "claim", f"optimal with a gap of {info.gap!r}")
    if info.termination is Termination.INFEASIBLE:
        judge.fail(method, "disagreement", "claim", "infeasible, but serving nobody is feasible")
    if oracle is None:
        return value
    best = _key(oracle)
    if claims and (not value.feasible or not _equal(_key(value), best)):
        judge.fail(
            method,
            "disagreement",
            "wrong optimum",
            f"claims optimal with ({value.served}, {value.vehicles}, {value.cost!r}); the oracle "
            f"has {best} with routes {oracle.routes} (margin {oracle.margin:.3g})",
        )
    if value.feasible and _better(_key(value), best):
        judge.fail(
            method,
            "disagreement",
            "better than the optimum",
            f"({value.served}, {value.vehicles}, {value.cost!r}) beats the oracle's {best} "
            f"with routes {tuple(routes)}",
        )
    _judge_levels(judge, method, value, info, oracle)
    return value


def _judge_levels(
    judge: Judge, method: str, value: DockSetCheck, info: SolveInfo, oracle: DockOptimum
) -> None:
    """Each level's bound on its side of the optimum; a proven level at the optimum's value."""
    served, vehicles, cost = _key(oracle)
    levels = _levels(info)
    at_optimum_levels = (value.served, value.vehicles) == (served, vehicles)
    bound = info.best_bound
    if (
        bound is not None
        and math.isfinite(bound)
        and at_optimum_levels
        and bound > cost + _cost_tol(cost)
    ):
        judge.fail(
            method, "disagreement", "invalid bound", f"energy bound {bound!r} above {cost!r}"
        )
    s = levels.get("served", {})
    if s.get("bound") is not None and s["bound"] < served - 1e-6:
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"served bound {s['bound']!r} below the optimum {served}",
        )
    served_fixed = s.get("value") is not None and round(s["value"]) == served
    v = levels.get("vehicles", {})
    if served_fixed and v.get("bound") is not None and v["bound"] > vehicles + 1e-6:
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"UAV bound {v['bound']!r} above the optimum {vehicles}",
        )
    c = levels.get("cost", {})
    if c.get("bound") is not None and at_optimum_levels and c["bound"] > cost + _cost_tol(cost):
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"energy level bound {c['bound']!r} above the optimum {cost!r}",
        )
    targets = {"served": float(served), "vehicles": float(vehicles), "cost": cost}
    for name, level in levels.items():
        # a level proven is the optimum's value (the earlier levels proven with it)
        if name in targets and level.get("proven") and level.get("value") is not None:
            want = targets[name]
            if abs(float(level["value"]) - want) > _cost_tol(want):
                judge.fail(
                    method,
                    "disagreement",
                    "wrong level",
                    f"level '{name}' proven at {level['value']!r}; the optimum has {want!r}",
                )


def dock_summary(oracle: DockOptimum | None, reason: str) -> dict[str, Any]:
    """The oracle's optimum in the report (``served`` etc. as for the routing kinds)."""
    if oracle is None:
        return {"skipped": reason}
    return {
        "feasible": True,
        "served": oracle.served,
        "vehicles": oracle.vehicles,
        "cost": oracle.cost,
        "routes": [[d, list(r)] for d, r in oracle.routes],
        "routes_enumerated": oracle.routes_enumerated,
        "components": oracle.components,
        "coupled": oracle.coupled,
    }


def run_docks_case(
    case: Case, limits: Limits, methods: tuple[str, ...] | None = None
) -> CaseReport:
    """Every router from every dock of a multi-dock instance, judged against the oracle."""
    from milp_uav.routing import ROUTERS
    from milp_uav.routing.multi_depot import route_from_depots

    instance = case.depots
    assert instance is not None
    n = instance.n_nodes - instance.n_depots
    report = CaseReport(case.kind, case.seed, case.description, size=n)
    judge = Judge(case)
    oracle = None
    if n <= min(limits.oracle_customers, MAX_DOCK_ORACLE_CHS):
        oracle = dock_optimum(instance)
        if oracle.detour_routes:
            judge.fail(
                "instance",
                "disagreement",
                "unreachable CH served",
                f"{oracle.detour_routes} feasible routes serve a CH not reachable alone from "
                "their dock, which every router leaves out",
            )
    report.oracle = dock_summary(oracle, f"{n} CHs, above the oracle's {limits.oracle_customers}")
    for router in ROUTERS:
        if methods and router not in methods:
            continue
        limit = router_time_limit(router, limits)
        start = time.perf_counter()
        try:
            solution = route_from_depots(
                instance, router, time_limit_s=limit, **router_options(router, limits)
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
        judge.timed(router, seconds, limit)
        reported = (solution.value.served, solution.value.vehicles, solution.value.cost)
        value = judge_docks_run(
            judge, instance, router, solution.routes, reported, solution.info, oracle
        )
        info = solution.info
        report.runs.append(
            RunRecord(
                router,
                round(seconds, 3),
                info.termination.value,
                info.status.value,
                value.served,
                value.vehicles,
                value.cost,
                info.best_bound,
            )
        )
    report.failures = judge.failures
    return report
