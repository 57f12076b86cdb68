"""Work limits (:mod:`milp_uav.work`): counts in place of seconds, applied by the solvers
in the scope of a limit only, and a stop that is no Ctrl-C."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest
from uav_instances import REGIMES, random_uav_instance

from milp_uav.errors import InputError
from milp_uav.result import Termination
from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes, work_budget
from milp_uav.solve import SolverOptions, solve
from milp_uav.work import WORK_PER_UNIT, WorkLimit, active_work, limited_work, note_cap_hit


def _knapsacks(seed: int, n: int = 30, rows: int = 5) -> pyo.ConcreteModel:
    """A random multidimensional 0/1 knapsack: many nodes for HiGHS to prove."""
    rng = np.random.default_rng(seed)
    weights = rng.integers(20, 100, size=(rows, n))
    values = weights.mean(axis=0) + rng.integers(0, 20, size=n)
    m = pyo.ConcreteModel()
    m.ITEMS = pyo.RangeSet(0, n - 1)
    m.take = pyo.Var(m.ITEMS, domain=pyo.Binary)
    m.value = pyo.Objective(expr=sum(float(values[j]) * m.take[j] for j in m.ITEMS), sense=-1)
    m.fits = pyo.Constraint(
        pyo.RangeSet(0, rows - 1),
        rule=lambda m, i: (
            sum(float(weights[i, j]) * m.take[j] for j in m.ITEMS) <= float(weights[i].sum() // 2)
        ),
    )
    return m


def test_a_limit_holds_in_its_scope_only() -> None:
    assert active_work() is None
    note_cap_hit("nothing")  # outside a scope: no log, no error
    with limited_work(WorkLimit(7)) as log:
        assert active_work() == WorkLimit(7)
        assert WorkLimit(7).of("mip_nodes") == 7 * WORK_PER_UNIT["mip_nodes"]
        note_cap_hit("a solve")
        assert log.since(0) == ["a solve"]
    assert active_work() is None


@pytest.mark.parametrize("units", [0, -1, 1.5, True, None, 10**7])
def test_bad_units_are_refused(units: object) -> None:
    with pytest.raises(InputError, match="work_limit: expected a whole number"):
        WorkLimit(units)  # type: ignore[arg-type]


@pytest.mark.solver
def test_a_milp_stopped_by_the_work_limit_is_an_iteration_limit_and_repeats() -> None:
    """One unit: one node and two of HiGHS's limit checks; the stop is reported as an
    iteration limit (not a Ctrl-C) and two runs end at the same point."""
    free = solve(_knapsacks(3), SolverOptions(time_limit_s=60.0, threads=1))
    ends = []
    for _ in range(2):
        model = _knapsacks(3)
        with limited_work(WorkLimit(1)):
            info = solve(model, SolverOptions(time_limit_s=60.0))
        assert info.termination in (Termination.ITERATION_LIMIT, Termination.SOLUTION_LIMIT)
        assert info.details["nodes"] <= 1
        ends.append((info.objective, info.best_bound, [model.take[j].value for j in model.ITEMS]))
    assert ends[0] == ends[1]
    assert free.details["nodes"] > 1  # the limit did cut a longer search short


def test_the_enumeration_stops_at_its_label_budget() -> None:
    """Under a work limit the enumeration counts labels; what it lists is a subset of the
    complete list, marked incomplete."""
    inst = random_uav_instance(707, 7, **REGIMES[0])
    complete = enumerate_routes(inst)
    assert complete.complete and complete.labels_created > 20
    with limited_work(WorkLimit(1)):
        budget = work_budget(10**6, 60.0)
    assert budget.max_labels == WORK_PER_UNIT["enumeration_labels"]
    cut = enumerate_routes(inst, EnumerationBudget(max_labels=complete.labels_created // 3))
    assert not cut.complete and cut.stop_reason.startswith("label budget")
    assert set(cut.routes) <= set(complete.routes)
    assert work_budget(10, 5.0).max_labels is None  # outside a scope: no label budget
