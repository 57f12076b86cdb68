"""Route enumeration and the set-partitioning router against exhaustive search and the arc MILP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from routing_bruteforce import best_route_per_subset, optimum
from uav_instances import REGIMES, random_uav_instance

from milp_uav.errors import InputError
from milp_uav.problems.solomon import read_solomon
from milp_uav.routing import route
from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning


@pytest.mark.parametrize("seed", range(8))
def test_enumeration_lists_every_feasible_subset_with_its_cheapest_order(seed: int) -> None:
    inst = random_uav_instance(700 + seed, 4 + seed % 4, **REGIMES[seed % len(REGIMES)])
    brute = best_route_per_subset(inst)
    listed = enumerate_routes(inst)
    assert listed.complete
    by_mask = {
        sum(1 << (j - 1) for j in r): (c, r)
        for r, c in zip(listed.routes, listed.costs, strict=True)
    }
    assert set(by_mask) == set(brute)
    for mask, (cost, _) in brute.items():
        assert by_mask[mask][0] == pytest.approx(cost, rel=1e-9)


@pytest.mark.solver
@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize("seed", range(3))
def test_set_partitioning_equals_exhaustive_search_and_the_arc_milp(seed: int, regime: int) -> None:
    inst = random_uav_instance(900 + 10 * regime + seed, 4 + (seed + regime) % 4, **REGIMES[regime])
    served, vehicles, cost, _ = optimum(inst)
    warm = route(inst, "gls", time_limit_s=1.0, solution_limit=50)
    for sol in (solve_set_partitioning(inst), solve_set_partitioning(inst, warm_start=warm)):
        assert sol.info.proven_optimal, sol.info.summary()
        assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
        assert sol.value.cost == pytest.approx(cost, rel=1e-7)
    arc = solve_arc_milp(inst)
    assert arc.value.cost == pytest.approx(cost, rel=1e-7)


@pytest.mark.data
def test_enumeration_budget_stops_a_loose_instance(data_dir: Path) -> None:
    """C101's clustered customers admit hundreds of thousands of subsets: the budget stops it."""
    inst = read_solomon(data_dir / "solomon" / "C101.txt", customers=25)
    listed = enumerate_routes(inst, EnumerationBudget(max_routes=5000, max_seconds=30))
    assert not listed.complete and "route budget of 5000" in listed.stop_reason
    assert 5000 <= len(listed) < 20000


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(4))
def test_incomplete_enumeration_is_never_worse_than_its_warm_start(seed: int) -> None:
    """Found on a 90-CH field: the warm start's routes were not listed, its partial image
    "proved" a fleet of 5 for 20 of 90 CHs. The warm start must stay representable."""
    from milp_uav.problems.routing import evaluate_routes

    inst = random_uav_instance(40 + seed, 8, deadline_s=200.0)
    warm = route(inst, "gls", time_limit_s=0.5)
    sol = solve_set_partitioning(inst, SetPartitioningOptions(max_routes=4), warm_start=warm)
    assert not sol.info.details["enumeration_complete"]
    assert sol.info.details["warm_start_routes_added"] >= 1
    assert sol.lex <= warm.lex, (sol.value, warm.value)
    assert evaluate_routes(inst, list(sol.routes)).feasible


def test_a_start_is_feasible_only_when_the_model_has_its_routes_and_rows() -> None:
    from milp_uav.models.p4_set_partitioning import build_p4_sp_model, start_is_feasible

    routes, costs = [(1,), (2,), (3,), (1, 2)], [1.0, 1.0, 1.0, 1.5]
    partition = build_p4_sp_model(routes, costs, partition=True, objective="fleet")
    assert start_is_feasible(partition, [(1, 2), (3,)])
    assert not start_is_feasible(partition, [(1, 2)])  # leaves 3 out of a partition
    assert not start_is_feasible(partition, [(2, 3), (1,)])  # (2, 3) is not listed
    assert not start_is_feasible(partition, [(1, 2), (2,), (3,)])  # 2 twice
    packing = build_p4_sp_model(routes, costs, min_served=2, max_vehicles=1)
    assert start_is_feasible(packing, [(1, 2)])
    assert not start_is_feasible(packing, [(1,), (3,)])  # two UAVs, one allowed
    assert not start_is_feasible(packing, [(3,)])  # one CH served, two asked for


def test_bad_budget_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="max_routes must be >= 1"):
        EnumerationBudget(max_routes=0)
    with pytest.raises(InputError, match="max_seconds"):
        SetPartitioningOptions(enumeration_seconds=-1)


@pytest.mark.data
@pytest.mark.solver
@pytest.mark.parametrize(("name", "optimal"), [("R101", 617.1), ("R102", 547.1), ("RC105", 411.3)])
def test_solomon_25_by_enumeration(data_dir: Path, name: str, optimal: float) -> None:
    inst = read_solomon(data_dir / "solomon" / f"{name}.txt", customers=25)
    sol = solve_set_partitioning(inst)
    assert sol.info.proven_optimal and sol.value.served == 25
    assert sol.value.cost == pytest.approx(optimal, abs=1e-6)


@pytest.mark.solver
def test_an_lp_stopped_by_its_time_limit_proves_and_removes_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The LP of reduced-cost elimination stops on its time limit holding a feasible, far
    from optimal point: its value bounds nothing. Here it holds the warm start itself (one
    UAV per CH); trusting it 'proved' that fleet optimal by the ceiling of the LP value."""
    import dataclasses

    import milp_uav.routing.set_partitioning as sp
    from milp_uav.result import SolutionStatus, SolveInfo, Termination
    from milp_uav.routing.base import RoutingSolution

    inst = random_uav_instance(5, 6)
    served, vehicles, cost, _ = optimum(inst)
    singles = [(j,) for j in inst.customers]
    assert served == len(singles) and vehicles < len(singles)
    warm = RoutingSolution.of(
        inst, singles, SolveInfo("singles", Termination.COMPLETED, SolutionStatus.FEASIBLE)
    )
    real = sp.solve_lp_compiled

    def stopped_early(compiled, options=None):  # type: ignore[no-untyped-def]
        lp = real(compiled, options)
        cover = [i for i, name in enumerate(compiled.rows) if str(name).startswith("cover")]
        single = np.asarray((compiled.matrix.toarray()[cover] != 0).sum(axis=0) == 1, float)
        info = dataclasses.replace(
            lp.info,
            termination=Termination.TIME_LIMIT,
            status=SolutionStatus.FEASIBLE,
            objective=float(compiled.cost @ single),
            best_bound=None,
        )
        return dataclasses.replace(lp, info=info, values=single)

    monkeypatch.setattr(sp, "solve_lp_compiled", stopped_early)
    sol = solve_set_partitioning(inst, warm_start=warm)
    assert sol.info.proven_optimal
    assert sol.info.best_bound is not None and sol.info.best_bound <= cost * (1 + 1e-9)
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)
    eliminated = [v for k, v in sol.info.details.items() if k.startswith("elimination_")]
    assert eliminated and all(not e.get("proven_by_lp") for e in eliminated)
    assert all(e.get("routes_removed", 0) == 0 for e in eliminated)


def test_the_matrix_model_is_the_pyomo_model() -> None:
    """The router solves sp_matrices; the documented model is build_p4_sp_model."""
    from milp_uav.models.p4_set_partitioning import build_p4_sp_model, sp_matrices
    from milp_uav.solve import compile_model

    routes, costs = [(1,), (2,), (3,), (1, 2), (2, 3), (1, 2, 3)], [4.0, 5.0, 6.0, 7.5, 8.0, 12.0]
    cases = [
        {"objective": "served", "fleet_limit": 1},
        {"objective": "fleet", "min_served": 2},
        {"objective": "fleet", "partition": True},
        {"objective": "total_cost", "partition": True, "max_vehicles": 2, "fleet_limit": 3},
    ]
    for kw in cases:
        mine = sp_matrices(routes, costs, **kw)  # type: ignore[arg-type]
        theirs = compile_model(build_p4_sp_model(routes, costs, **kw))  # type: ignore[arg-type]
        order = [int(v.index()) for v in theirs.columns]  # Pyomo's column k is route order[k]
        assert np.allclose(mine.cost[order], theirs.cost) and mine.maximise == theirs.maximise
        assert np.array_equal(mine.integer[order], theirs.integer)

        def rows(c, cols):  # type: ignore[no-untyped-def]
            a = c.matrix.toarray()[:, cols] if cols is not None else c.matrix.toarray()
            return sorted(
                (tuple(a[i]), lo, up)
                for i, (lo, up) in enumerate(zip(c.row_lower, c.row_upper, strict=True))
            )

        assert rows(mine, order) == rows(theirs, None), kw
