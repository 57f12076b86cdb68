"""Judging one run of the differential harness: limits, records, the judge and its rules.

The categories (``crash``, ``invalid``, ``disagreement``, and ``overtime``, which is not a
wrong answer) are described in :mod:`milp_uav.testing.harness`; the routing cases are
judged here against :mod:`milp_uav.testing.oracle`, the UAV and clustering cases by
:mod:`milp_uav.testing.scenarios` with these same records.
"""

from __future__ import annotations

import math
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.testing.instances import Case
from milp_uav.testing.oracle import (
    MAX_ORACLE_CUSTOMERS,
    RouteSetCheck,
    RoutingOptimum,
    check_route_set,
    routing_optimum,
)

CATEGORIES = ("crash", "invalid", "disagreement")
# Not a wrong answer, but a broken promise: a run much longer than its time limit.
OVERTIME = "overtime"
# Relative tolerance on the cost level when comparing two values (the MILPs' gap is 1e-6).
COST_REL_TOL = 1e-6
# The largest gap an "optimal" claim may carry (HiGHS' relative gap tolerance is 1e-6).
CLAIM_GAP = 1e-5
# Refusals a method documents: (method, words of its message). Anything else that raises
# is a crash. The peer router is optional: without its package it declines every case.
DOCUMENTED_REFUSALS = (
    ("pyvrp", "cannot express the instance"),
    ("vrpsolver", "cannot express the instance"),
    ("vrpsolver", "pip install 'milp-uav[peer]'"),
)


def own_warm_start(seed: int) -> bool:
    """Whether the exact routers make their own warm start, else get a bounded GLS run's.

    One block of 20 cases (every kind) in 20: cases 0-19, 400-419, 800-819, ...
    """
    return (seed // 20) % 20 == 0


@dataclass(frozen=True)
class Limits:
    """Budgets of every run: short, and deterministic for the heuristics."""

    time_limit_s: float = 10.0  # exact routers
    # the heuristics' safety cap: OR-Tools may not count solutions on a tiny instance
    heuristic_time_limit_s: float = 1.0
    solution_limit: int = 200  # OR-Tools
    pyvrp_iterations: int = 300
    clustering_time_limit_s: float = 10.0
    oracle_customers: int = MAX_ORACLE_CUSTOMERS


@dataclass(frozen=True)
class Failure:
    """One thing found wrong: where (kind, seed, method), what (category, check) and details."""

    kind: str
    seed: int
    method: str
    category: str
    check: str
    message: str

    @property
    def reproducer(self) -> str:
        return (
            f"python -m milp_uav.testing --kind {self.kind} --seed {self.seed} "
            f"--method {self.method}"
        )

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "reproducer": self.reproducer}


@dataclass
class RunRecord:
    """What one method returned on one case, in a few numbers (or its error).

    Routing: customers served, vehicles, cost and the cost bound. Clustering: ``chs``,
    ``cost`` the sum of squared distances (m^2), ``bound`` the reported bound on the CHs.
    """

    method: str
    seconds: float
    termination: str = ""
    status: str = ""
    served: int | None = None
    vehicles: int | None = None
    cost: float | None = None
    bound: float | None = None
    chs: int | None = None
    violations: int | None = None  # checker violations of the solution document
    error: str = ""
    declined: bool = False


@dataclass
class CaseReport:
    """The verdict on one case: its runs, the oracle's optimum, every failure."""

    kind: str
    seed: int
    description: str
    size: int = 0  # customers, CHs or sensors
    skipped: str = ""
    oracle: dict[str, Any] = field(default_factory=dict)
    runs: list[RunRecord] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["failures"] = [f.to_dict() for f in self.failures]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CaseReport:
        failures = [
            Failure(**{k: v for k, v in f.items() if k != "reproducer"}) for f in data["failures"]
        ]
        runs = [RunRecord(**r) for r in data["runs"]]
        return cls(**{**data, "failures": failures, "runs": runs})


class Judge:
    """Collects the failures of one case."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.failures: list[Failure] = []

    def timed(self, method: str, seconds: float, limit_s: float) -> None:
        """An overtime record when a run took more than twice its time limit plus 5 s."""
        if seconds > 2 * limit_s + 5.0:
            message = f"{seconds:.1f} s with a time limit of {limit_s:g} s"
            self.fail(method, OVERTIME, "time limit", message)

    def fail(self, method: str, category: str, check: str, message: str) -> None:
        assert category in (*CATEGORIES, OVERTIME)
        self.failures.append(
            Failure(self.case.kind, self.case.seed, method, category, check, message[:600])
        )


def error_line(err: BaseException) -> str:
    """The exception in one line: type, message, and the file and line that raised it."""
    where = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
    at = f" at {'/'.join(Path(where.filename).parts[-2:])}:{where.lineno}" if where else ""
    return f"{type(err).__name__}: {err}{at}"[:600]


def documented_refusal(method: str, err: BaseException) -> bool:
    from milp_uav.errors import InputError

    name = method.split("+")[-1]
    return isinstance(err, InputError) and any(
        name == m and words in str(err) for m, words in DOCUMENTED_REFUSALS
    )


def router_time_limit(router: str, limits: Limits) -> float:
    from milp_uav.routing import EXACT_ROUTERS, PEER_ROUTERS

    exact = router in EXACT_ROUTERS + PEER_ROUTERS
    return limits.time_limit_s if exact else limits.heuristic_time_limit_s


def router_options(router: str, limits: Limits) -> dict[str, Any]:
    """The options that make a router's run short (and, for a heuristic, deterministic)."""
    from milp_uav.routing import EXACT_ROUTERS, PEER_ROUTERS

    if router == "pyvrp":
        return {"max_iterations": limits.pyvrp_iterations, "seed": 0}
    if router in EXACT_ROUTERS + PEER_ROUTERS:
        return {}
    return {"solution_limit": limits.solution_limit}


# -- judging a routing result --------------------------------------------------------------


def _cost_tol(value: float) -> float:
    return COST_REL_TOL * max(1.0, abs(value)) + 1e-9


def _better(instance: RoutingInstance, a: RouteSetCheck, b: tuple[int, int, float]) -> bool:
    """Whether route set value a is strictly better than (served, vehicles, cost) b."""
    served, vehicles, cost = b
    if instance.objective == "cost":
        return a.cost < cost - _cost_tol(cost)
    if a.served != served:
        return a.served > served
    if a.vehicles != vehicles:
        return a.vehicles < vehicles
    return a.cost < cost - _cost_tol(cost)


def _equal(instance: RoutingInstance, a: RouteSetCheck, b: tuple[int, int, float]) -> bool:
    served, vehicles, cost = b
    same_cost = abs(a.cost - cost) <= _cost_tol(cost)
    if instance.objective == "cost":
        return same_cost
    return a.served == served and a.vehicles == vehicles and same_cost


def _claims_optimal(info: SolveInfo) -> bool:
    return info.termination is Termination.OPTIMAL or info.status is SolutionStatus.OPTIMAL


def judge_routing_run(
    judge: Judge,
    instance: RoutingInstance,
    method: str,
    routes: tuple[tuple[int, ...], ...],
    reported: tuple[int, int, float],
    info: SolveInfo,
    oracle: RoutingOptimum | None,
) -> RouteSetCheck:
    """Feasibility, reports, claims and bounds of one routing result; returns its evaluation."""
    value = check_route_set(instance, routes)
    has = info.status is not SolutionStatus.NONE
    if has and not value.feasible:
        judge.fail(method, "invalid", "infeasible", "; ".join(value.problems[:4]))
    elif has:
        served, vehicles, cost = reported
        if (served, vehicles) != (value.served, value.vehicles) or abs(
            cost - value.cost
        ) > _cost_tol(value.cost):
            judge.fail(
                method,
                "invalid",
                "misreported",
                f"reports {served} served, {vehicles} vehicles, cost {cost!r}; recomputed "
                f"{value.served}, {value.vehicles}, {value.cost!r}",
            )
        if info.objective is not None and abs(info.objective - value.cost) > _cost_tol(value.cost):
            judge.fail(
                method,
                "invalid",
                "misreported",
                f"objective {info.objective!r}, recomputed cost {value.cost!r}",
            )
    _judge_claims(judge, instance, method, value, info, oracle)
    _judge_retimed(judge, instance, method, info)
    if oracle is not None and oracle.feasible:
        _judge_bounds(judge, instance, method, value, info, oracle)
        if value.feasible and _better(instance, value, _key(oracle)):
            judge.fail(
                method,
                "disagreement",
                "better than the optimum",
                f"({value.served}, {value.vehicles}, {value.cost!r}) beats the oracle's "
                f"{_key(oracle)} with routes {routes}",
            )
    return value


def _key(oracle: RoutingOptimum) -> tuple[int, int, float]:
    return (oracle.served, oracle.vehicles, oracle.cost)


def _judge_claims(
    judge: Judge,
    instance: RoutingInstance,
    method: str,
    value: RouteSetCheck,
    info: SolveInfo,
    oracle: RoutingOptimum | None,
) -> None:
    if (info.termination is Termination.OPTIMAL) != (info.status is SolutionStatus.OPTIMAL):
        judge.fail(
            method,
            "disagreement",
            "claim",
            f"termination {info.termination.value} with status {info.status.value}",
        )
    if _claims_optimal(info) and info.gap is not None and info.gap > CLAIM_GAP:
        judge.fail(method, "disagreement", "claim", f"optimal with a gap of {info.gap!r}")
    if info.termination is Termination.INFEASIBLE:
        if instance.objective == "lexicographic":
            judge.fail(
                method, "disagreement", "claim", "infeasible, but serving nobody is feasible"
            )
        elif oracle is not None and oracle.feasible:
            judge.fail(
                method,
                "disagreement",
                "wrong infeasible",
                f"claims infeasible; the oracle serves all at cost {oracle.cost!r}: "
                f"{oracle.routes}",
            )
    if not _claims_optimal(info) or oracle is None:
        return
    if not oracle.feasible:
        judge.fail(
            method, "disagreement", "wrong optimum", "claims optimal on an infeasible instance"
        )
    elif not value.feasible or not _equal(instance, value, _key(oracle)):
        judge.fail(
            method,
            "disagreement",
            "wrong optimum",
            f"claims optimal with ({value.served}, {value.vehicles}, {value.cost!r}); the oracle "
            f"has {_key(oracle)} with routes {oracle.routes} (margin {oracle.margin:.3g})",
        )


def retimed_router(instance: RoutingInstance, method: str) -> bool:
    """Whether the method plans at v_max and re-times (per-leg speeds it cannot price)."""
    from milp_uav.routing import SPEED_ROUTERS

    return instance.speeds is not None and method.split("+")[-1] not in SPEED_ROUTERS


def _judge_retimed(judge: Judge, instance: RoutingInstance, method: str, info: SolveInfo) -> None:
    """A re-timed run proved something of the fixed-speed restriction only: no claim, no bound."""
    if not retimed_router(instance, method):
        return
    bounds = {name: b for name, (_, b) in _level_bounds(info).items() if b is not None}
    if _claims_optimal(info) or info.best_bound is not None or info.gap is not None or bounds:
        judge.fail(
            method,
            "disagreement",
            "re-timed claim",
            f"planned at v_max and re-timed, yet termination {info.termination.value}, status "
            f"{info.status.value}, bound {info.best_bound!r}, gap {info.gap!r}, level bounds "
            f"{bounds}",
        )


def _level_bounds(info: SolveInfo) -> dict[str, tuple[float | None, float | None]]:
    """(value, bound) per lexicographic level, as the exact routers record them."""
    levels = info.details.get("levels") if isinstance(info.details, dict) else None
    out: dict[str, tuple[float | None, float | None]] = {}
    if isinstance(levels, dict):
        for name, level in levels.items():
            if isinstance(level, dict):
                out[str(name)] = (level.get("value"), level.get("bound"))
    return out


def _judge_bounds(
    judge: Judge,
    instance: RoutingInstance,
    method: str,
    value: RouteSetCheck,
    info: SolveInfo,
    oracle: RoutingOptimum,
) -> None:
    """Every bound on its side of the optimum (see the module docstring)."""
    served, vehicles, cost = _key(oracle)
    at_optimum_levels = instance.objective == "cost" or (value.served, value.vehicles) == (
        served,
        vehicles,
    )
    bound = info.best_bound
    if (
        bound is not None
        and math.isfinite(bound)
        and at_optimum_levels
        and bound > cost + _cost_tol(cost)
    ):
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"cost bound {bound!r} above the optimum {cost!r}",
        )
    levels = _level_bounds(info)
    _, c_bound = levels.get("cost", (None, None))
    if c_bound is not None and at_optimum_levels and c_bound > cost + _cost_tol(cost):
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"cost level bound {c_bound!r} above the optimum {cost!r}",
        )
    if instance.objective == "cost":
        return
    s_value, s_bound = levels.get("served", (None, None))
    if s_bound is not None and s_bound < served - 1e-6:
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"served bound {s_bound!r} below the optimum {served}",
        )
    served_target = s_value if s_value is not None else None
    _, v_bound = levels.get("vehicles", (None, None))
    if (
        v_bound is not None
        and served_target is not None
        and round(served_target) == served
        and v_bound > vehicles + 1e-6
    ):
        judge.fail(
            method,
            "disagreement",
            "invalid bound",
            f"vehicle bound {v_bound!r} above the optimum {vehicles}",
        )


def judge_against_each_other(
    judge: Judge,
    instance: RoutingInstance,
    results: dict[str, tuple[RouteSetCheck, SolveInfo]],
) -> None:
    """Without an oracle: proven optima must agree, and nothing may beat one."""
    proven = {m: v for m, (v, info) in results.items() if _claims_optimal(info) and v.feasible}
    if not proven:
        return
    reference_method, ref = next(iter(proven.items()))
    ref_key = (ref.served, ref.vehicles, ref.cost)
    for m, v in proven.items():
        if not _equal(instance, v, ref_key):
            judge.fail(
                m,
                "disagreement",
                "exact methods disagree",
                f"proven ({v.served}, {v.vehicles}, {v.cost!r}), "
                f"{reference_method} proven {ref_key}",
            )
    for m, (v, info) in results.items():
        if info.status is not SolutionStatus.NONE and v.feasible and _better(instance, v, ref_key):
            judge.fail(
                reference_method,
                "disagreement",
                "beaten",
                f"claims optimal with {ref_key}; {m} found ({v.served}, {v.vehicles}, {v.cost!r})",
            )


# -- routing cases ---------------------------------------------------------------------------


def run_record(method: str, seconds: float, info: SolveInfo, value: RouteSetCheck) -> RunRecord:
    return RunRecord(
        method,
        round(seconds, 3),
        info.termination.value,
        info.status.value,
        value.served,
        value.vehicles,
        value.cost,
        info.best_bound,
    )


def oracle_summary(oracle: RoutingOptimum | None, reason: str) -> dict[str, Any]:
    if oracle is None:
        return {"skipped": reason}
    return {
        "feasible": oracle.feasible,
        "served": oracle.served,
        "vehicles": oracle.vehicles,
        "cost": oracle.cost,
        "routes": [list(r) for r in oracle.routes],
        "routes_enumerated": oracle.routes_enumerated,
    }


def oracle_for(instance: RoutingInstance, limits: Limits) -> tuple[RoutingOptimum | None, str]:
    n = instance.n_nodes - 1
    if n > limits.oracle_customers:
        return None, f"{n} customers, above the oracle's {limits.oracle_customers}"
    return routing_optimum(instance), ""
