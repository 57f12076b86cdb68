"""Branch-price-and-cut and the `exact` router against exhaustive search, its cuts against
every feasible route set, its bounds against published optima and its limits."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np
import pytest
from routing_bruteforce import optimum
from test_routing_agreement import invalid_bounds, random_instance

from milp_uav.datasets import find_data_dir
from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance, evaluate_route, evaluate_routes
from milp_uav.problems.solomon import read_solomon
from milp_uav.routing import route
from milp_uav.routing.branch_price_cut import BranchPriceCutOptions, solve_branch_price_cut
from milp_uav.routing.cuts import (
    CapacityCut,
    SubsetRowCut,
    least_demands,
    separate_capacity,
    separate_subset_rows,
)
from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes

TIME_LIMIT_S = 60.0


def _agrees(inst: RoutingInstance, sol: object) -> list[str]:
    info = sol.info  # type: ignore[attr-defined]
    routes = sol.routes  # type: ignore[attr-defined]
    try:
        served, vehicles, cost, _ = optimum(inst)
    except ValueError:
        ok = info.termination == "infeasible" and not info.has_solution
        return [] if ok else [f"{info.summary()} on an infeasible instance"]
    out = invalid_bounds(info.details, (served, vehicles, cost))
    value = evaluate_routes(inst, routes)
    if not value.feasible:
        out.append(f"infeasible routes {value.violations[:2]}")
    if not info.proven_optimal:
        out.append(f"not proven: {info.summary()}")
    same = value.served == served and np.isclose(value.cost, cost, rtol=1e-6, atol=1e-9)
    if inst.objective == "lexicographic":
        same = same and value.vehicles == vehicles
    if not same:
        out.append(
            f"{(value.served, value.vehicles, value.cost)} against {(served, vehicles, cost)}"
        )
    return out


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(24))
def test_bpc_agrees_with_exhaustive_search(seed: int) -> None:
    """Small ng-sets and no cuts force branching on some seeds; dual smoothing runs on
    others; the defaults on the rest."""
    inst = random_instance(1000 + seed)
    settings: list[dict[str, Any]] = [{}, {"ng_size": 2, "cut_rounds": 0}, {"smoothing": 0.6}]
    options = BranchPriceCutOptions(time_limit_s=TIME_LIMIT_S, **settings[seed % 3])
    assert _agrees(inst, solve_branch_price_cut(inst, options)) == []


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("max_routes", [1, 200_000])
def test_exact_router_agrees_either_way(seed: int, max_routes: int) -> None:
    """With a budget of one route the enumeration stops and BPC decides."""
    inst = random_instance(2000 + seed)
    sol = route(inst, "exact", time_limit_s=TIME_LIMIT_S, max_routes=max_routes)
    assert _agrees(inst, sol) == []
    path = sol.info.details["exact_path"]
    listed = len(enumerate_routes(inst, EnumerationBudget(max_routes=200_000)))
    if max_routes == 1 and listed > 1:
        assert path.startswith("branch-price-and-cut"), path
    elif listed <= max_routes:
        assert path.startswith("set partitioning"), path


# --- the cuts hold for every feasible route set --------------------------------------


def _all_route_sets(inst: RoutingInstance) -> list[list[tuple[int, ...]]]:
    """Every set of feasible elementary routes that serves every customer exactly once."""
    customers = list(inst.customers)
    feasible = [
        order
        for size in range(1, len(customers) + 1)
        for subset in itertools.combinations(customers, size)
        for order in itertools.permutations(subset)
        if evaluate_route(inst, order).feasible
    ]
    by_first: dict[int, list[tuple[int, ...]]] = {}
    for r in feasible:
        by_first.setdefault(min(r), []).append(r)
    out: list[list[tuple[int, ...]]] = []

    def extend(left: frozenset[int], chosen: list[tuple[int, ...]]) -> None:
        if not left:
            out.append(list(chosen))
            return
        first = min(left)
        for r in by_first.get(first, []):
            if set(r) <= left:
                extend(left - set(r), [*chosen, r])

    extend(frozenset(customers), [])
    return out


@pytest.mark.parametrize("seed", range(12))
def test_no_feasible_route_set_violates_a_cut(seed: int) -> None:
    rng = np.random.default_rng(seed)
    inst = random_instance(3000 + seed)
    sets = _all_route_sets(inst)
    customers = list(inst.customers)
    demands = least_demands(inst.resource)
    checked = 0
    for route_set in sets[:200]:
        for triple in itertools.combinations(customers, 3):
            extra = rng.choice(customers, size=int(rng.integers(0, len(customers) + 1)))
            cut = SubsetRowCut(triple, frozenset(triple) | {int(j) for j in extra})
            assert sum(cut.coefficient(r) for r in route_set) <= 1
            checked += 1
        for size in range(1, len(customers) + 1):
            for subset in itertools.combinations(customers, size):
                rhs = math.ceil(demands[list(subset)].sum() / inst.capacity - 1e-9)
                entries = CapacityCut(frozenset(subset), rhs)
                assert sum(entries.coefficient(r) for r in route_set) >= rhs
                checked += 1
    assert checked or not sets or len(customers) < 3


def test_a_subset_row_cut_counts_by_its_memory() -> None:
    cut = SubsetRowCut((1, 2, 3), frozenset({1, 2, 3, 4}))
    assert cut.coefficient((1, 4, 2)) == 1  # 4 is remembered: the two visits count
    assert cut.coefficient((1, 5, 2)) == 0  # 5 is not: the count restarts
    assert cut.coefficient((1, 2, 3, 1, 2)) == 2  # an ng-route may revisit
    assert SubsetRowCut((1, 2, 3), frozenset({1, 2, 3})).coefficient((3, 2)) == 1


def test_separation_returns_violated_cuts_only() -> None:
    # three routes, each over two of the triple, at 1/2: the subset-row cut has lhs 3/2
    routes = [(1, 2), (2, 3), (1, 3), (4,)]
    values = np.array([0.5, 0.5, 0.5, 1.0])
    cuts = separate_subset_rows(routes, values, 5)
    assert [c.triple for c in cuts] == [(1, 2, 3)]
    lhs = sum(v * cuts[0].coefficient(r) for r, v in zip(routes, values, strict=True))
    assert lhs == pytest.approx(1.5)
    # one vehicle's flow into {1, 2} of 1/2 each way, demands 6 + 6 with capacity 10
    flow = np.zeros((4, 4))
    flow[0, 1] = flow[1, 2] = flow[2, 0] = 1.0
    flow[0, 3] = flow[3, 0] = 1.0
    demands = np.array([0.0, 6.0, 6.0, 1.0])
    found = separate_capacity(0.5 * flow, demands, 10.0)
    assert any(c.customers == frozenset({1, 2}) and c.rhs == 2 for c in found)
    for c in found:
        entering = sum(
            0.5 * flow[i, j] for i in range(4) for j in c.customers if i not in c.customers
        )
        assert entering < c.rhs


# --- the routes that fit in the gap (BPC.enum) ----------------------------------------


@pytest.mark.parametrize("seed", range(16))
@pytest.mark.parametrize("form", ["cost", "fleet"])
def test_listing_by_reduced_cost_keeps_exactly_the_subsets_within_the_limit(
    seed: int, form: str
) -> None:
    """Random duals and a limit in the middle of the reduced costs: the listing keeps a
    customer set exactly when its cheapest order (exhaustive search) is within the limit."""
    from routing_bruteforce import best_route_per_subset

    from milp_uav.problems.routing import unreachable_customers
    from milp_uav.routing.enumerate import ReducedCostLimit
    from milp_uav.routing.labelling import LabellingData, completion_bounds

    inst = random_instance(3000 + seed)
    rng = np.random.default_rng(seed)
    n = inst.n_nodes
    customers = [j for j in inst.customers if j not in unreachable_customers(inst)]
    if not customers:
        pytest.skip("no reachable customer")
    arc = np.zeros((n, n))
    if form == "cost":
        arc += inst.cost
        arc[0, 1:] += inst.fixed_vehicle_cost
    else:
        arc[0, 1:] += 1.0
    scale = float(np.mean(inst.cost)) if form == "cost" else 0.5
    prize = np.zeros(n)
    prize[1:] = rng.uniform(0.0, 2.0 * scale, n - 1)
    arc -= prize[None, :]
    arc[0, 1:] += rng.uniform(0.0, scale)  # a fleet row's dual (<= 0) on the depot's arcs
    truth = {}
    for mask, (_, order) in best_route_per_subset(inst).items():
        stops = (0, *order, 0)
        truth[mask] = sum(arc[a, b] for a, b in itertools.pairwise(stops))
    limit = float(np.median(list(truth.values())))
    allowed = ~np.eye(n, dtype=bool)
    bound, t0, per_bucket = completion_bounds(LabellingData.of(inst, customers, None), arc, allowed)
    listed = enumerate_routes(
        inst, reduced=ReducedCostLimit(arc, bound, t0, per_bucket, limit + 1e-9)
    )
    assert listed.complete
    got = {sum(1 << (j - 1) for j in r) for r in listed.routes}
    want = {m for m, rc in truth.items() if rc <= limit + 1e-9}
    assert got == want
    assert want  # the limit is the median: some set is within it


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(12))
def test_bpc_closed_by_the_listing_agrees_with_exhaustive_search(seed: int) -> None:
    """No dive, no cuts: where the root is fractional, the MILP over the routes in the
    root's gap decides the level; the optimum is still the exhaustive one."""
    inst = random_instance(4000 + seed)
    options = BranchPriceCutOptions(time_limit_s=TIME_LIMIT_S, dive_nodes=0, cut_rounds=0)
    assert _agrees(inst, solve_branch_price_cut(inst, options)) == []


@pytest.mark.solver
def test_the_listing_closes_some_levels() -> None:
    closed = 0
    for seed in range(30):
        inst = random_instance(4000 + seed)
        options = BranchPriceCutOptions(time_limit_s=TIME_LIMIT_S, dive_nodes=0, cut_rounds=0)
        sol = solve_branch_price_cut(inst, options)
        assert _agrees(inst, sol) == []
        closed += sum(
            v.get("stop", "").startswith("closed by the MILP")
            for k, v in sol.info.details.items()
            if k.startswith("bpc_")
        )
    assert closed >= 1


@pytest.mark.solver
def test_node_listings_settle_nodes_and_agree_with_set_partitioning(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Fields of 18 CHs, a root budget of 60 routes so that the root's listing fails, and
    the listing below it (its own budget, the subset-row cuts in its reduced costs) tried
    at every node: optima as set partitioning's over every route, and some nodes settled."""
    from uav_instances import random_uav_instance

    import milp_uav.routing.branch_price_cut as bpc
    from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning

    monkeypatch.setattr(bpc, "LISTING_RETRY", math.inf)
    settled = 0
    for regime in ({"deadline_s": 140.0, "range_m": 400.0}, {"deadline_s": 180.0}):
        for seed in range(30):
            inst = random_uav_instance(seed, 18, **regime)
            options = BranchPriceCutOptions(
                time_limit_s=TIME_LIMIT_S, dive_nodes=0, enumeration_routes=60
            )
            sol = solve_branch_price_cut(inst, options)
            sp = solve_set_partitioning(inst, SetPartitioningOptions(time_limit_s=TIME_LIMIT_S))
            assert sol.info.proven_optimal and sp.info.proven_optimal
            assert evaluate_routes(inst, sol.routes).feasible
            assert (sol.value.served, sol.value.vehicles) == (sp.value.served, sp.value.vehicles)
            assert sol.value.cost == pytest.approx(sp.value.cost, rel=1e-9)
            settled += sum(
                v.get("enumeration", {}).get("nodes", {}).get("settled", 0)
                for k, v in sol.info.details.items()
                if k.startswith("bpc_")
            )
    assert settled >= 1


# --- the root's dive ------------------------------------------------------------------


def _dive_alone(inst: RoutingInstance, **settings: Any) -> tuple[Any, Any]:
    """The cost level's root, priced and dived, with no other source of incumbents; the
    search and the oracle's optimum (served, vehicles, cost, routes)."""
    import time

    from milp_uav.routing.branch_price_cut import _Node, _Search
    from milp_uav.routing.column_generation import level_spec, route_cost
    from milp_uav.routing.labelling import LabellingData
    from milp_uav.routing.lexicographic import LevelKind, LevelTargets

    best = optimum(inst)
    customers = list(inst.customers)
    options = BranchPriceCutOptions(time_limit_s=TIME_LIMIT_S, **settings)
    spec = level_spec(inst, LevelKind.COST, LevelTargets(best[0], best[1]), len(customers))
    pool = {(j,): route_cost(inst, (j,)) for j in customers}
    search = _Search(
        inst,
        customers,
        spec,
        LabellingData.of(inst, customers, options.ng_size),
        pool,
        options,
        time.perf_counter() + TIME_LIMIT_S,
    )
    root = _Node(-math.inf, 0, frozenset(), (-math.inf, math.inf))
    lp = search.solve_node(root)
    if lp.converged and lp.point is not None and lp.point.value < search.master.big_m:
        search.dive(root, lp)
    return search, best


@pytest.mark.solver
def test_the_dive_finds_feasible_incumbents_never_below_the_optimum() -> None:
    """Random fields whose every CH one UAV can serve (so that the cost level alone is the
    problem): whatever the dive returns is a feasible plan of the level, never cheaper than
    the exhaustive optimum; and on some fields it finds one where the root LP is fractional."""
    found = 0
    for seed in range(60):
        inst = dataclasses.replace(random_instance(seed), objective="cost", max_vehicles=None)
        try:
            search, best = _dive_alone(inst, ng_size=2, cut_rounds=0)
        except ValueError:
            continue  # no feasible route set
        if search.best_routes is None:
            continue
        value = evaluate_routes(inst, search.best_routes)
        assert value.feasible, (seed, value.violations[:2])
        assert value.served == len(inst.customers)
        assert value.cost >= best[2] * (1 - 1e-9) - 1e-9, seed
        found += search.stats["dive_incumbents"]
    assert found >= 1


@pytest.mark.solver
def test_no_dive_when_told() -> None:
    inst = random_instance(2)
    sol = solve_branch_price_cut(
        inst, BranchPriceCutOptions(time_limit_s=TIME_LIMIT_S, node_limit=1, dive_nodes=0)
    )
    assert all(v["dive_nodes"] == 0 for k, v in sol.info.details.items() if k.startswith("bpc_"))


# --- limits and bad input ------------------------------------------------------------


def test_bad_options_are_one_line_errors() -> None:
    with pytest.raises(InputError, match="ng_size"):
        BranchPriceCutOptions(ng_size=0)
    with pytest.raises(InputError, match="node_limit"):
        BranchPriceCutOptions(node_limit=0)
    with pytest.raises(InputError, match="cut_rounds"):
        BranchPriceCutOptions(cut_rounds=-1)
    with pytest.raises(InputError, match="dive_nodes"):
        BranchPriceCutOptions(dive_nodes=-1)


def _solomon(name: str, customers: int) -> RoutingInstance:
    root = find_data_dir()
    if root is None:
        pytest.skip("the public benchmark data (../shared/data) is absent")
    return read_solomon(root / "solomon" / f"{name}.txt", customers)


def _published(name: str, customers: int) -> float:
    import csv

    root = find_data_dir()
    assert root is not None
    with (root / "solomon_optimal.csv").open() as handle:
        for row in csv.DictReader(handle):
            if row["instance"] == name and int(row["customers"]) == customers:
                return float(row["optimal_distance"])
    raise AssertionError(f"{name}/{customers} has no published optimum")


@pytest.mark.data
@pytest.mark.solver
@pytest.mark.parametrize(("name", "limit"), [("R203", 2.0), ("RC204", 2.0), ("C101", 30.0)])
def test_a_time_limit_returns_a_valid_bound(name: str, limit: float) -> None:
    inst = _solomon(name, 25)
    best = _published(name, 25)
    sol = route(inst, "bpc", time_limit_s=limit)
    info = sol.info
    assert info.runtime_s <= limit + 5.0
    if info.best_bound is not None:
        assert info.best_bound <= best * (1 + 1e-6)
    if sol.value.feasible and info.has_solution:
        assert sol.value.cost >= best * (1 - 1e-6)  # truncated distances: the published value
    if info.proven_optimal:
        assert sol.value.cost == pytest.approx(best, rel=1e-6)
    else:
        assert info.termination in ("time_limit", "completed")


@pytest.mark.solver
def test_a_node_limit_keeps_the_bound_and_says_so() -> None:
    """One node per level: valid bounds, feasible routes, 'completed' where not proven."""
    stopped = 0
    options = BranchPriceCutOptions(
        time_limit_s=TIME_LIMIT_S, ng_size=2, cut_rounds=0, node_limit=1
    )
    for seed in range(30):
        inst = random_instance(seed)
        sol = solve_branch_price_cut(inst, options)
        problems = _agrees(inst, sol)
        if sol.info.proven_optimal or sol.info.termination == "infeasible":
            assert problems == []
            continue
        stopped += 1
        # unproven: its value may be worse than the optimum, never its bounds or routes
        assert [p for p in problems if not p.startswith(("not proven", "("))] == []
        assert sol.info.termination == "completed"
    assert stopped  # some instance needs more than its root node
