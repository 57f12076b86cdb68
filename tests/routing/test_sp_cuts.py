"""Subset-row cuts over a set-partitioning level (milp_uav.routing.sp_cuts): on a
hand-checkable model, and on random instances against exhaustive search (every route set,
every packing), so that no cut removes a feasible route set and the bound stays one."""

from __future__ import annotations

import numpy as np
import pytest
from routing_bruteforce import best_route_per_subset, optimum
from uav_instances import random_uav_instance

from milp_uav.models.p4_set_partitioning import n_cover_rows, sp_matrices
from milp_uav.routing.set_partitioning import solve_with_column_elimination
from milp_uav.routing.sp_cuts import tighten_with_subset_rows
from milp_uav.solve import SolverOptions, solve_lp_compiled

pytestmark = pytest.mark.solver


def test_three_pairs_at_a_half_are_cut_to_the_integer_optimum() -> None:
    """Customers 1-3, the pairs cost 1 and the singles 1.5, each served once: the LP flies
    each pair at 1/2 (1.5); the cut over {1, 2, 3} allows one pair, then a single (2.5)."""
    routes = [(1, 2), (2, 3), (1, 3), (1,), (2,), (3,)]
    compiled = sp_matrices(routes, [1.0, 1.0, 1.0, 1.5, 1.5, 1.5], partition=True)
    assert solve_lp_compiled(compiled).info.objective == pytest.approx(1.5)
    tight = tighten_with_subset_rows(compiled, SolverOptions(), upper=2.5, seconds=10.0)
    assert tight.record["lp_bound_before"] == pytest.approx(1.5)
    assert tight.objective == pytest.approx(2.5)
    assert tight.record["cuts"] == 1
    cut = tight.compiled.matrix.toarray()[n_cover_rows(compiled) :]
    assert cut.tolist() == [[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]]
    assert tight.compiled.row_upper[-1] == 1.0


def random_field(seed: int):  # type: ignore[no-untyped-def]
    """7 CHs, long deadlines and a big battery: routes of several CHs, fractional LPs."""
    return random_uav_instance(
        3100 + seed, 7, deadline_s=400.0, mission_time_s=1200.0, battery_mah=5000.0
    )


def _packings(masks: list[int]) -> list[list[int]]:
    """Every set of pairwise disjoint masks (as lists of indices into ``masks``)."""
    out: list[list[int]] = []

    def grow(start: int, used: int, chosen: list[int]) -> None:
        out.append(list(chosen))
        for k in range(start, len(masks)):
            if not masks[k] & used:
                chosen.append(k)
                grow(k + 1, used | masks[k], chosen)
                chosen.pop()

    grow(0, 0, [])
    return out


@pytest.mark.parametrize("seed", range(10))
def test_no_cut_removes_a_route_set_and_the_bound_stays_below_the_optimum(seed: int) -> None:
    inst = random_field(seed)
    subsets = best_route_per_subset(inst)
    masks = sorted(subsets)
    routes = [subsets[m][1] for m in masks]
    costs = [subsets[m][0] for m in masks]
    served, vehicles, cost, _ = optimum(inst)
    assert served == 7
    compiled = sp_matrices(routes, costs, partition=True, max_vehicles=vehicles)
    plain = solve_lp_compiled(compiled).info.objective
    assert plain is not None
    tight = tighten_with_subset_rows(compiled, SolverOptions(), upper=cost, seconds=30.0)
    assert tight.objective is not None
    assert plain - 1e-6 <= tight.objective <= cost * (1 + 1e-9)
    assert n_cover_rows(compiled) == 7  # CH j is cover row j - 1
    cuts = tight.compiled.matrix.toarray()[compiled.matrix.shape[0] :]
    assert len(cuts) == len(tight.triples) == tight.record["cuts"]
    for row, triple in zip(cuts, tight.triples, strict=True):
        chs = {i + 1 for i in triple}
        assert len(chs) == 3
        expected = [len(chs & set(r)) // 2 for r in routes]
        assert row.tolist() == expected
    for chosen in _packings(masks):
        activity = cuts[:, chosen].sum(axis=1) if chosen else np.zeros(len(cuts))
        assert np.all(activity <= 1.0 + 1e-9), f"a cut removes the route set {chosen}"


def test_the_cuts_raise_the_bound_on_some_random_field() -> None:
    """Without this, the test above could hold with no cut ever separated."""
    raised = 0
    for seed in range(10):
        inst = random_field(seed)
        subsets = best_route_per_subset(inst)
        masks = sorted(subsets)
        _, vehicles, cost, _ = optimum(inst)
        compiled = sp_matrices(
            [subsets[m][1] for m in masks],
            [subsets[m][0] for m in masks],
            partition=True,
            max_vehicles=vehicles,
        )
        tight = tighten_with_subset_rows(compiled, SolverOptions(), upper=cost, seconds=30.0)
        assert tight.objective is not None
        raised += tight.objective > tight.record["lp_bound_before"] + 1e-6
    assert raised >= 1


@pytest.mark.parametrize("seed", range(6))
def test_the_level_with_cuts_and_elimination_finds_the_optimum(seed: int) -> None:
    """From the worst start (one UAV per CH, when the fleet allows it), the cost level with
    the cuts and the elimination ends at the exhaustive optimum, proven."""
    inst = random_field(seed)
    subsets = best_route_per_subset(inst)
    masks = sorted(subsets)
    routes = [subsets[m][1] for m in masks]
    compiled = sp_matrices(
        routes, [subsets[m][0] for m in masks], partition=True, max_vehicles=len(routes)
    )
    singles = np.array([1.0 if len(r) == 1 else 0.0 for r in routes])
    if singles.sum() < 7:
        pytest.skip("a CH without a route of its own")
    details: dict[str, object] = {}
    info, values = solve_with_column_elimination(
        compiled, singles, SolverOptions(), "highs-sp-cost", details, subset_rows=True
    )
    assert info.proven_optimal and values is not None
    assert float(compiled.cost @ values) == pytest.approx(optimum_cost(inst), rel=1e-7)
    assert info.best_bound is not None and info.best_bound <= float(compiled.cost @ values) + 1e-6


def optimum_cost(inst: object) -> float:
    """The least cost of serving every CH with any number of UAVs, by DP over subsets."""
    subsets = best_route_per_subset(inst)  # type: ignore[arg-type]
    full = (1 << 7) - 1
    best = {0: 0.0}
    for mask in range(1, full + 1):
        low = mask & -mask  # the lowest CH of mask is in the route that serves it
        options = [
            best[mask & ~sub] + subsets[sub][0]
            for sub in subsets
            if sub & low and sub & mask == sub and (mask & ~sub) in best
        ]
        if options:
            best[mask] = min(options)
    return best[full]


def test_a_cut_lp_stopped_by_its_time_limit_proves_and_removes_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The loop's LP stops on its time limit holding a point whose value would 'prove' the
    one-UAV-per-CH start optimal by its ceiling: it must bound nothing."""
    from milp_uav.solve import LpMaster

    inst = random_field(0)
    subsets = best_route_per_subset(inst)
    masks = sorted(subsets)
    routes = [subsets[m][1] for m in masks]
    _, vehicles, _, _ = optimum(inst)
    compiled = sp_matrices(
        routes, [subsets[m][0] for m in masks], objective="fleet", partition=True
    )
    singles = np.array([1.0 if len(r) == 1 else 0.0 for r in routes])
    assert singles.sum() == 7 and vehicles < 7
    real = LpMaster.solve

    def stopped_early(self, time_limit_s=60.0):  # type: ignore[no-untyped-def]
        _, _, x, duals = real(self, time_limit_s)
        return "kTimeLimit", 7.0, x, duals

    monkeypatch.setattr(LpMaster, "solve", stopped_early)
    details: dict[str, object] = {}
    info, values = solve_with_column_elimination(
        compiled, singles, SolverOptions(), "highs-sp-fleet", details, subset_rows=True
    )
    record = details["elimination_fleet"]
    assert isinstance(record, dict)
    assert not record.get("proven_by_lp") and record.get("lp_used") is False
    assert info.proven_optimal and values is not None
    assert round(float(compiled.cost @ values)) == vehicles


def test_the_coupled_router_with_the_cuts_keeps_the_brute_force_optimum(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two docks, 8 CHs, every model treated as wide (the cuts run on the cost level):
    each field ends at the brute-force optimum, proven, and on some the cuts were added."""
    from multi_depot_bruteforce import brute_force

    from milp_uav.problems.uav import uav_multi_depot_instance
    from milp_uav.routing import multi_depot_master
    from milp_uav.routing.multi_depot import route_from_depots
    from milp_uav.scenario import Scenario

    monkeypatch.setattr(multi_depot_master, "LARGE_MODEL_COLUMNS", 0)
    sc = Scenario().replace(
        **{"field.docks": [[1500.0, 2500.0], [3500.0, 2500.0]], "deadline_s": 150.0}
    )
    cuts = 0
    for seed in range(8):
        chs = np.random.default_rng(3300 + seed).uniform(0, 5000, size=(8, 2))
        md = uav_multi_depot_instance(sc, chs, name=f"cuts-{seed}")
        served, vehicles, cost = brute_force(md)
        sol = route_from_depots(md, "sp", time_limit_s=30)
        assert sol.info.proven_optimal, sol.info.message
        assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
        assert sol.value.cost == pytest.approx(cost, rel=1e-7)
        (component,) = sol.component_infos
        record = component.details["elimination_cost"]
        assert record["lp_bound"] <= cost * (1 + 1e-9)
        cuts += record["cuts"]
    assert cuts > 0


def test_under_a_work_limit_the_cut_loop_does_the_same_twice(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Counted, not timed: two runs under one work limit add the same cuts and give the same
    plan (a field of the test above where the cuts are added)."""
    from milp_uav.problems.uav import uav_multi_depot_instance
    from milp_uav.routing import multi_depot_master
    from milp_uav.routing.multi_depot import route_from_depots
    from milp_uav.scenario import Scenario
    from milp_uav.work import WorkLimit, limited_work

    monkeypatch.setattr(multi_depot_master, "LARGE_MODEL_COLUMNS", 0)
    sc = Scenario().replace(
        **{"field.docks": [[1500.0, 2500.0], [3500.0, 2500.0]], "deadline_s": 150.0}
    )
    chs = np.random.default_rng(3306).uniform(0, 5000, size=(8, 2))
    md = uav_multi_depot_instance(sc, chs, name="cuts-work")
    runs = []
    for _ in range(2):
        with limited_work(WorkLimit(200)):
            sol = route_from_depots(md, "sp", time_limit_s=30)
        (component,) = sol.component_infos
        record = dict(component.details["elimination_cost"])
        record.pop("seconds")
        runs.append((sorted(sol.routes), record))
    assert runs[0] == runs[1]
    assert runs[0][1]["cuts"] > 0
