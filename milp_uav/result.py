"""The typed result every method returns: why it stopped, what it holds, how good it is.

Termination (why the method stopped) is kept apart from the solution status (what
it holds), as in Pyomo: a time limit may stop a MILP with a feasible incumbent, a
heuristic completes without any proof. An exact method always reports its
incumbent, its best bound and the gap between them (see
:func:`milp_uav.objective.relative_gap`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from milp_uav.errors import DocumentError


class Termination(StrEnum):
    """Why a method stopped."""

    OPTIMAL = "optimal"  # proven optimal (within the stated gap tolerance)
    INFEASIBLE = "infeasible"  # proven that no solution exists
    TIME_LIMIT = "time_limit"
    SOLUTION_LIMIT = "solution_limit"
    ITERATION_LIMIT = "iteration_limit"
    INTERRUPTED = "interrupted"  # Ctrl-C or a user interrupt
    COMPLETED = "completed"  # a heuristic ran to its own end, nothing proven
    NOT_RUN = "not_run"  # the stage does not exist yet or was skipped
    ERROR = "error"


class SolutionStatus(StrEnum):
    """What a method holds when it stops."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    NONE = "none"


@dataclass(frozen=True)
class SolveInfo:
    """The outcome of one solve: termination, solution status, incumbent, bound, gap, time.

    ``objective`` and ``best_bound`` are in the units of the method's (final) objective;
    ``gap`` is their relative gap, ``None`` when either is missing. ``details`` holds
    JSON-able extras (node counts, the levels of a lexicographic objective, ...).
    """

    method: str
    termination: Termination
    status: SolutionStatus
    objective: float | None = None
    best_bound: float | None = None
    gap: float | None = None
    runtime_s: float = 0.0
    time_limit_s: float | None = None
    message: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def has_solution(self) -> bool:
        return self.status is not SolutionStatus.NONE

    @property
    def proven_optimal(self) -> bool:
        return self.termination is Termination.OPTIMAL and self.status is SolutionStatus.OPTIMAL

    def summary(self) -> str:
        """One line: method, termination, incumbent, bound and gap."""
        parts = [f"{self.method}: {self.termination.value}"]
        if self.objective is not None:
            parts.append(f"objective {self.objective:.6g}")
        if self.best_bound is not None:
            parts.append(f"bound {self.best_bound:.6g}")
        if self.gap is not None:
            parts.append(f"gap {100 * self.gap:.3g}%" if math.isfinite(self.gap) else "gap inf")
        parts.append(f"{self.runtime_s:.2f} s")
        if self.message:
            parts.append(self.message)
        return ", ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "termination": self.termination.value,
            "status": self.status.value,
            "objective": _finite_or_none(self.objective),
            "best_bound": _finite_or_none(self.best_bound),
            "gap": _finite_or_none(self.gap),
            "runtime_s": self.runtime_s,
            "time_limit_s": self.time_limit_s,
            "message": self.message,
            "details": self.details,
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "solver") -> SolveInfo:
        if not isinstance(data, dict):
            raise DocumentError(f"{where}: expected an object, got {type(data).__name__}")
        try:
            termination = Termination(data["termination"])
            status = SolutionStatus(data["status"])
        except KeyError as err:
            raise DocumentError(f"{where}: missing key {err}") from None
        except ValueError as err:
            raise DocumentError(f"{where}: {err}") from None
        details = data.get("details", {})
        if not isinstance(details, dict):
            raise DocumentError(f"{where}.details: expected an object")
        return cls(
            method=str(data.get("method", "")),
            termination=termination,
            status=status,
            objective=_optional_float(data.get("objective"), f"{where}.objective"),
            best_bound=_optional_float(data.get("best_bound"), f"{where}.best_bound"),
            gap=_optional_float(data.get("gap"), f"{where}.gap"),
            runtime_s=_optional_float(data.get("runtime_s", 0.0), f"{where}.runtime_s") or 0.0,
            time_limit_s=_optional_float(data.get("time_limit_s"), f"{where}.time_limit_s"),
            message=str(data.get("message", "")),
            details=details,
        )


def not_run(method: str, message: str) -> SolveInfo:
    """The record of a stage that did not run, saying why."""
    return SolveInfo(method, Termination.NOT_RUN, SolutionStatus.NONE, message=message)


def _finite_or_none(x: float | None) -> float | None:
    # JSON has no infinity: an infinite gap (an incumbent of 0 above a bound) is stored as null.
    return x if x is not None and math.isfinite(x) else None


def _optional_float(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DocumentError(f"{where}: expected a number or null, got {value!r:.60}")
    if not math.isfinite(value):  # written as null when not finite (JSON has no infinity)
        raise DocumentError(f"{where}: must be a finite number or null, got {value!r}")
    return float(value)
