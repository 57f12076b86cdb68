"""MILP solvers other than the built-in HiGHS path, reached through Pyomo's solver interfaces.

``SolverOptions(solver=...)`` picks the solver of every model solve. ``"highs"`` (the
default) is :mod:`milp_uav.solve`'s own path: the model compiled to matrices and
handed to ``highspy``. Any other name in :data:`SOLVER_NAMES` runs the Pyomo model
through Pyomo:

* the current interfaces of ``pyomo.contrib.solver`` (Pyomo >= 6.7.1; SCIP, HiGHS,
  Gurobi and Xpress there from 6.9 on), asked for the incumbent and the best bound
  directly;
* otherwise the classic ``pyomo.environ.SolverFactory`` (CBC, GLPK, CPLEX, the appsi
  interfaces, and SCIP or Gurobi on older Pyomo), whose results give the bound as
  ``problem.lower_bound`` (or ``upper_bound`` for a maximisation) where the solver
  reports one.

Solutions are never loaded by the interface itself (``load_solutions=False``): a
time limit or an infeasible model is a termination in the returned
:class:`~milp_uav.result.SolveInfo`, never an exception (appsi_highs, for one, raises
on a model without a feasible solution otherwise).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from milp_uav.errors import InputError
from milp_uav.objective import relative_gap
from milp_uav.result import SolutionStatus, SolveInfo, Termination

DEFAULT_SOLVER = "highs"
V2 = "pyomo.contrib.solver"
LEGACY = "pyomo.environ.SolverFactory"

# our name -> Pyomo's interfaces to try, best first: (API, Pyomo's name)
_CANDIDATES: dict[str, tuple[tuple[str, str], ...]] = {
    "appsi_highs": ((LEGACY, "appsi_highs"),),
    "pyomo_highs": ((V2, "highs"),),
    "scip": ((V2, "scip_direct"), (LEGACY, "scip")),
    "gurobi": ((V2, "gurobi_direct"), (LEGACY, "gurobi_direct"), (LEGACY, "gurobi")),
    "xpress": ((V2, "xpress_direct"), (LEGACY, "xpress_direct")),
    "cplex": ((LEGACY, "cplex_direct"), (LEGACY, "cplex")),
    "cbc": ((LEGACY, "cbc"),),
    "glpk": ((LEGACY, "glpk"),),
}
SOLVER_NAMES: tuple[str, ...] = (DEFAULT_SOLVER, *_CANDIDATES)

# the classic interfaces take solver-specific option names for the common limits
_LEGACY_OPTION_NAMES: dict[str, dict[str, str]] = {
    "cbc": {"time_limit": "sec", "rel_gap": "ratio", "abs_gap": "allow", "threads": "threads"},
    "glpk": {"time_limit": "tmlim", "rel_gap": "mipgap"},
    "cplex": {
        "time_limit": "timelimit",
        "rel_gap": "mip_tolerances_mipgap",
        "abs_gap": "mip_tolerances_absmipgap",
        "threads": "threads",
    },
    "gurobi": {
        "time_limit": "TimeLimit",
        "rel_gap": "MIPGap",
        "abs_gap": "MIPGapAbs",
        "threads": "Threads",
    },
    "scip": {"time_limit": "limits/time", "rel_gap": "limits/gap", "abs_gap": "limits/absgap"},
    "xpress": {
        "time_limit": "maxtime",
        "rel_gap": "miprelstop",
        "abs_gap": "mipabsstop",
        "threads": "threads",
    },
    "highs": {"rel_gap": "mip_rel_gap", "abs_gap": "mip_abs_gap", "threads": "threads"},
}

_V2_TERMINATIONS = {
    "convergenceCriteriaSatisfied": Termination.OPTIMAL,
    "maxTimeLimit": Termination.TIME_LIMIT,
    "iterationLimit": Termination.ITERATION_LIMIT,
    "objectiveLimit": Termination.ITERATION_LIMIT,
    "minStepLength": Termination.ITERATION_LIMIT,
    "provenInfeasible": Termination.INFEASIBLE,
    "locallyInfeasible": Termination.INFEASIBLE,
    "infeasibleOrUnbounded": Termination.INFEASIBLE,
    "interrupted": Termination.INTERRUPTED,
}
_LEGACY_TERMINATIONS = {
    "optimal": Termination.OPTIMAL,
    "globallyOptimal": Termination.OPTIMAL,
    "locallyOptimal": Termination.OPTIMAL,
    "maxTimeLimit": Termination.TIME_LIMIT,
    "maxIterations": Termination.ITERATION_LIMIT,
    "maxEvaluations": Termination.ITERATION_LIMIT,
    "minFunctionValue": Termination.ITERATION_LIMIT,
    "minStepLength": Termination.ITERATION_LIMIT,
    "infeasible": Termination.INFEASIBLE,
    "infeasibleOrUnbounded": Termination.INFEASIBLE,
    "userInterrupt": Termination.INTERRUPTED,
    "resourceInterrupt": Termination.INTERRUPTED,
}
# pyomo.contrib.solver interfaces that skip integer variables without a value in a MIP
# start (Pyomo 6.11's scip_direct passes them on as None and fails)
_V2_PARTIAL_STARTS = ("highs", "gurobi_direct", "gurobi_persistent")
_NO_SOLUTION = ("infeasible", "unbounded", "error", "unknown", "unsure")


class SolverUnavailableError(InputError):
    """The chosen MILP solver is unknown or not installed here."""


@dataclass(frozen=True)
class PyomoSolver:
    """One of our solver names, resolved to an installed Pyomo interface."""

    name: str
    api: str  # V2 or LEGACY
    pyomo_name: str

    @property
    def family(self) -> str:
        """The solver behind the interface ('cbc', 'gurobi', ...): it names the options."""
        base = self.pyomo_name.removeprefix("appsi_")
        return next((f for f in _LEGACY_OPTION_NAMES if base.startswith(f)), base)

    @property
    def is_highs(self) -> bool:
        return self.family == "highs"


def check_solver_name(name: str) -> None:
    """Refuse a name that is none of :data:`SOLVER_NAMES` (installed or not)."""
    if name not in SOLVER_NAMES:
        raise SolverUnavailableError(
            f"solver {name!r} not understood; use one of {', '.join(SOLVER_NAMES)}"
        )


def require_solver(name: str) -> None:
    """Fail now, in one line, when the solver is unknown or not installed (before any work)."""
    if name != DEFAULT_SOLVER:
        resolve_solver(name)


@cache
def resolve_solver(name: str) -> PyomoSolver:
    """The installed Pyomo interface for one of our names, or a one-line error."""
    check_solver_name(name)
    if name == DEFAULT_SOLVER:
        raise ValueError("'highs' is solved by milp_uav.solve itself, not through Pyomo")
    for api, pyomo_name in _CANDIDATES[name]:
        if _interface_available(api, pyomo_name):
            return PyomoSolver(name, api, pyomo_name)
    installed = ", ".join(available_solvers())
    raise SolverUnavailableError(
        f"solver {name!r} is not available here (installed: {installed}); "
        "'pip install milp-uav[solvers]' adds SCIP"
    )


def available_solvers() -> tuple[str, ...]:
    """Our names of the solvers installed here, the default first."""
    found = [DEFAULT_SOLVER]
    for name, candidates in _CANDIDATES.items():
        if any(_interface_available(api, pyomo_name) for api, pyomo_name in candidates):
            found.append(name)
    return tuple(found)


@cache
def _interface_available(api: str, pyomo_name: str) -> bool:
    try:
        with _quiet(True):
            solver = _new_interface(api, pyomo_name)
            if solver is None:
                return False
            if api == V2:
                return bool(solver.available())
            return bool(solver.available(exception_flag=False))
    except Exception:  # an interface whose library is missing or broken is not installed
        return False


def _v2_factory() -> Any:
    import pyomo.environ  # noqa: F401  (registers the plugins)

    try:
        from pyomo.contrib.solver.common.factory import SolverFactory
    except ImportError:  # Pyomo < 6.9.2
        try:
            from pyomo.contrib.solver.factory import SolverFactory
        except ImportError:
            return None
    return SolverFactory


def _new_interface(api: str, pyomo_name: str) -> Any:
    if api == V2:
        factory = _v2_factory()
        if factory is None or pyomo_name not in getattr(factory, "_cls", {}):
            return None
        return factory(pyomo_name)
    import pyomo.environ as pyo

    if pyomo_name not in set(pyo.SolverFactory):  # an unknown name would fall back to ASL
        return None
    return pyo.SolverFactory(pyomo_name)


@dataclass(frozen=True)
class Limits:
    """What one solve may use: the common options, in our units."""

    time_limit_s: float
    rel_gap: float
    threads: int | None = None
    log: bool = False
    abs_gap: float | None = None


def solve_with_pyomo(
    model: Any,
    name: str,
    limits: Limits,
    *,
    solver_options: Mapping[str, Any] | None = None,
    highs_options: Mapping[str, Any] | None = None,
    warm_start: list[tuple[Any, float]] | None = None,
    method: str = "",
) -> SolveInfo:
    """Solve a linear (mixed-integer) Pyomo model with a solver named in :data:`SOLVER_NAMES`.

    ``highs_options`` reach HiGHS-based interfaces only; ``solver_options`` are passed
    through to the solver as they are. With a solution, values are loaded into the
    model's variables (integers rounded) and the incumbent is the objective at them.
    """
    import pyomo.environ as pyo

    solver = resolve_solver(name)
    objective = _single_objective(model)
    maximise = objective.sense == pyo.maximize
    integral = integral_pyomo_objective(objective)
    if integral and limits.abs_gap is None:
        # as on the HiGHS path: an integer objective is proven once incumbent - bound < 1
        limits = Limits(limits.time_limit_s, limits.rel_gap, limits.threads, limits.log, 1 - 1e-6)
    options = dict(highs_options or {}) if solver.is_highs else {}
    options.update(solver_options or {})
    warm = _set_start(warm_start) if warm_start else False
    with _quiet(not limits.log):
        if solver.api == V2:
            outcome = _run_v2(model, solver, limits, options, warm)
        else:
            outcome = _run_legacy(model, solver, limits, options, warm)
    if outcome.termination is Termination.INTERRUPTED:
        raise KeyboardInterrupt(f"{name} was interrupted")
    return _record(model, objective, solver, outcome, method, maximise, integral, limits)


@dataclass(frozen=True)
class _Outcome:
    termination: Termination
    has_solution: bool  # and loaded into the model's variables
    bound: float | None
    raw: str  # the interface's own termination, for messages
    warm_start_used: bool


def _run_v2(
    model: Any, solver: PyomoSolver, limits: Limits, options: dict[str, Any], warm: bool
) -> _Outcome:
    interface = _new_interface(V2, solver.pyomo_name)
    if warm and solver.pyomo_name not in _V2_PARTIAL_STARTS and _unset_integer(model):
        warm = False  # this interface would pass None for a variable the start leaves out
    wanted: dict[str, Any] = {
        "tee": limits.log,
        "load_solutions": False,
        "raise_exception_on_nonoptimal_result": False,
        "time_limit": limits.time_limit_s,
        "rel_gap": limits.rel_gap,
        "abs_gap": limits.abs_gap,
        "threads": limits.threads,
        "solver_options": options,
        "warmstart_discrete_vars": warm,
    }
    known = interface.config
    config = {k: v for k, v in wanted.items() if v is not None and k in known}
    results = interface.solve(model, **config)
    raw = results.termination_condition.name
    has_solution = results.solution_status.name in ("feasible", "optimal")
    if has_solution:
        results.solution_loader.load_vars()
    bound = _finite(results.objective_bound)
    used = bool(config.get("warmstart_discrete_vars"))
    return _Outcome(_V2_TERMINATIONS.get(raw, Termination.ERROR), has_solution, bound, raw, used)


def _run_legacy(
    model: Any, solver: PyomoSolver, limits: Limits, options: dict[str, Any], warm: bool
) -> _Outcome:
    import pyomo.environ as pyo

    interface = _new_interface(LEGACY, solver.pyomo_name)
    kwargs: dict[str, Any] = {"tee": limits.log, "load_solutions": False}
    native = {**_legacy_limits(solver, limits), **options}
    if solver.pyomo_name.startswith("appsi_"):
        kwargs["timelimit"] = limits.time_limit_s
    kwargs["options"] = native
    if warm and _takes_warm_start(interface):
        kwargs["warmstart"] = True
    results = interface.solve(model, **kwargs)
    raw = str(results.solver.termination_condition)
    solutions = list(results.solution) if results.solution is not None else []
    has_solution = bool(solutions) and str(solutions[0].status) not in _NO_SOLUTION
    if has_solution:
        model.solutions.load_from(results)
    maximise = _single_objective(model).sense == pyo.maximize
    bound = _finite(results.problem.upper_bound if maximise else results.problem.lower_bound)
    termination = _LEGACY_TERMINATIONS.get(raw, Termination.ERROR)
    if termination is Termination.ERROR and has_solution and raw in ("feasible", "other"):
        termination = Termination.TIME_LIMIT  # stopped with a solution by some limit
    return _Outcome(termination, has_solution, bound, raw, "warmstart" in kwargs)


def _takes_warm_start(interface: Any) -> bool:
    """Whether a classic interface uses the variables' values as a MIP start.

    The appsi wrappers of recent Pyomo name ``warmstart`` in their signature; the
    others take any keyword and say so by ``warm_start_capable()``.
    """
    import inspect

    if "warmstart" in inspect.signature(interface.solve).parameters:
        return True
    if type(interface).__module__.startswith("pyomo.contrib.appsi"):
        return False
    capable = getattr(interface, "warm_start_capable", None)
    return bool(capable()) if capable is not None else False


def _legacy_limits(solver: PyomoSolver, limits: Limits) -> dict[str, Any]:
    names = _LEGACY_OPTION_NAMES.get(solver.family, {})
    values: dict[str, Any] = {
        "time_limit": math.ceil(limits.time_limit_s)
        if solver.family == "glpk"
        else limits.time_limit_s,
        "rel_gap": limits.rel_gap,
        "abs_gap": limits.abs_gap,
        "threads": limits.threads,
    }
    if solver.pyomo_name.startswith("appsi_"):
        values.pop("time_limit")  # given to the interface's own config
    native = {names[k]: v for k, v in values.items() if v is not None and k in names}
    if solver.family == "cbc":
        native["timeMode"] = "elapsed"  # CBC's time limit is of CPU time otherwise
    return native


def _record(
    model: Any,
    objective: Any,
    solver: PyomoSolver,
    outcome: _Outcome,
    method: str,
    maximise: bool,
    integral: bool,
    limits: Limits,
) -> SolveInfo:
    import pyomo.environ as pyo

    incumbent: float | None = None
    if outcome.has_solution:
        _round_integers(model)
        incumbent = float(pyo.value(objective))
    bound = outcome.bound
    termination = outcome.termination
    if termination is Termination.OPTIMAL and bound is None:
        bound = incumbent
    if bound is not None and integral:
        bound = float(math.floor(bound + 1e-6) if maximise else math.ceil(bound - 1e-6))
    if termination is Termination.INFEASIBLE:
        status = SolutionStatus.NONE
    elif termination is Termination.OPTIMAL and outcome.has_solution:
        status = SolutionStatus.OPTIMAL
    else:
        status = SolutionStatus.FEASIBLE if outcome.has_solution else SolutionStatus.NONE
    message = f"{solver.name}: {outcome.raw}" if termination is Termination.ERROR else ""
    details: dict[str, Any] = {
        "solver": solver.name,
        "interface": f"{solver.api} {solver.pyomo_name!r}",
        "termination_reported": outcome.raw,
    }
    if outcome.warm_start_used:
        details["warm_start"] = True
    return SolveInfo(
        method=method or solver.name,
        termination=termination,
        status=status,
        objective=incumbent,
        best_bound=bound,
        gap=relative_gap(incumbent, bound, maximise=maximise),
        time_limit_s=limits.time_limit_s,
        message=message,
        details=details,
    )


def _single_objective(model: Any) -> Any:
    import pyomo.environ as pyo

    objectives = list(model.component_data_objects(pyo.Objective, active=True))
    if len(objectives) != 1:
        raise ValueError(f"the model must have exactly one active objective, has {len(objectives)}")
    return objectives[0]


def integral_pyomo_objective(objective: Any) -> bool:
    """True when the (linear) objective takes an integer value at every integer point.

    Every variable with a nonzero coefficient is integer, and the coefficients and the
    constant are integers.
    """
    from pyomo.repn import generate_standard_repn

    repn = generate_standard_repn(objective.expr, quadratic=False)
    if not repn.is_linear():
        return False
    pairs = [(v, float(c)) for v, c in zip(repn.linear_vars, repn.linear_coefs, strict=True) if c]
    if not pairs or not all(v.is_integer() or v.is_binary() for v, _ in pairs):
        return False
    values = [c for _, c in pairs] + [float(repn.constant)]
    return all(abs(c - round(c)) < 1e-12 for c in values)


def _set_start(start: list[tuple[Any, float]]) -> bool:
    for var, value in start:
        var.set_value(round(value) if var.is_integer() or var.is_binary() else value)
    return True


def _unset_integer(model: Any) -> bool:
    import pyomo.environ as pyo

    return any(
        var.value is None and not var.fixed
        for var in model.component_data_objects(pyo.Var, active=True)
        if var.is_integer() or var.is_binary()
    )


def _round_integers(model: Any) -> None:
    import pyomo.environ as pyo

    for var in model.component_data_objects(pyo.Var, active=True):
        if var.value is not None and (var.is_integer() or var.is_binary()):
            var.set_value(round(var.value), skip_validation=True)


def _finite(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):  # None, or Pyomo's UndefinedData
        return None
    return x if math.isfinite(x) and abs(x) < 1e30 else None


@contextmanager
def _quiet(quiet: bool) -> Iterator[None]:
    """Send what the solver library prints on file descriptor 1 to /dev/null when quiet.

    Some print a banner or their log whatever the interface is told (HiGHS's
    copyright line when its first instance is made).
    """
    if not quiet:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with Path(os.devnull).open("w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
