"""The listing of the routes in a gap [BPC.enum]: its subset-row penalties against the
cuts' own count and exhaustive search, and its compiled kernel against the Python loop."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from routing_bruteforce import best_route_per_subset
from test_routing_agreement import random_instance

from milp_uav.problems.routing import RoutingInstance, unreachable_customers
from milp_uav.routing import enumerate as listing
from milp_uav.routing.cuts import SubsetRowCut
from milp_uav.routing.enumerate import (
    EnumerationBudget,
    ReducedCostLimit,
    SubsetRowPenalties,
)
from milp_uav.routing.labelling import LabellingData, completion_bounds


def _random_cuts(
    n: int, rng: np.random.Generator, count: int
) -> tuple[list[SubsetRowCut], np.ndarray]:
    """Cuts over random triples of customers 1..n-1, each memory its triple and a random
    few others; penalties >= 0, some 0."""
    cuts = []
    for _ in range(count):
        triple = tuple(sorted(int(j) for j in rng.choice(np.arange(1, n), 3, replace=False)))
        others = {int(j) for j in np.flatnonzero(rng.random(n) < 0.4) if j > 0}
        cuts.append(SubsetRowCut(triple, frozenset(others | set(triple))))  # type: ignore[arg-type]
    penalties = rng.uniform(0.0, 1.0, count) * (rng.random(count) < 0.8)
    return cuts, penalties


def _arrays(cuts: list[SubsetRowCut], n: int) -> tuple[np.ndarray, np.ndarray]:
    triples = np.array([c.triple for c in cuts], dtype=np.int32).reshape(-1, 3)
    memory = np.zeros((len(cuts), n), dtype=bool)
    for k, c in enumerate(cuts):
        memory[k, list(c.memory)] = True
    return triples, memory


def _penalty(cuts: list[SubsetRowCut], penalties: np.ndarray, route: tuple[int, ...]) -> float:
    return float(sum(p * c.coefficient(route) for c, p in zip(cuts, penalties, strict=True)))


@pytest.mark.parametrize("seed", range(20))
def test_the_penalties_a_route_collects_are_the_cuts_count(seed: int) -> None:
    """Read customer by customer, the bit-set states add up what SubsetRowCut.coefficient
    counts (with limited memory), for 70 cuts: two 64-bit words."""
    rng = np.random.default_rng(seed)
    n = 12
    cuts, penalties = _random_cuts(n, rng, 70)
    rows = SubsetRowPenalties.of(*_arrays(cuts, n), penalties, n)
    assert rows is not None
    for _ in range(30):
        route = tuple(int(j) for j in rng.integers(1, n, int(rng.integers(1, 9))))
        state, total = 0, 0.0
        for j in route:
            state, added = rows.step(state, j)
            total += added
        assert total == pytest.approx(_penalty(cuts, penalties, route), abs=1e-12)


def test_no_positive_penalty_means_no_cut_state() -> None:
    rng = np.random.default_rng(0)
    cuts, _ = _random_cuts(6, rng, 3)
    assert SubsetRowPenalties.of(*_arrays(cuts, 6), np.zeros(3), 6) is None


def _duals(inst: RoutingInstance, rng: np.random.Generator) -> np.ndarray:
    """Arc reduced costs of random sign-feasible duals: the cost less a prize at each head
    and a fleet dual on the depot's arcs."""
    n = inst.n_nodes
    arc = inst.cost.copy()
    arc[0, 1:] += inst.fixed_vehicle_cost
    scale = float(np.mean(inst.cost))
    prize = np.zeros(n)
    prize[1:] = rng.uniform(0.0, 2.0 * scale, n - 1)
    arc -= prize[None, :]
    arc[0, 1:] += rng.uniform(0.0, scale)
    return arc


def _limit_for(inst: RoutingInstance, arc: np.ndarray, rng: np.random.Generator, **rows: object):
    customers = [j for j in inst.customers if j not in unreachable_customers(inst)]
    allowed = np.isfinite(arc)
    np.fill_diagonal(allowed, False)
    bound, t0, per_bucket = completion_bounds(
        LabellingData.of(inst, customers, 8), np.where(allowed, arc, np.inf), allowed
    )
    return bound, t0, per_bucket


def _entering(arc: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
    """Capacity cuts' duals (>= 0) as the master prices them: less on every arc into
    each cut's random set from outside it (so orders of one set differ in reduced cost
    by more than their cost)."""
    n = arc.shape[0]
    out = arc.copy()
    scale = float(np.abs(arc[np.isfinite(arc)]).mean())
    for _ in range(count):
        inside = rng.random(n) < 0.5
        inside[0] = False
        out[np.outer(~inside, inside)] -= rng.uniform(0.0, scale)
    return out


@pytest.mark.parametrize("seed", range(16))
@pytest.mark.parametrize("capacity_cuts", [0, 3])
def test_the_listing_with_cuts_keeps_every_set_within_the_limit(
    seed: int, capacity_cuts: int
) -> None:
    """Random duals, subset-row cuts (and capacity cuts), the limit the median of the
    sets' reduced costs (cheapest order, its penalties counted): every set within it is
    listed with a cheapest order, and every listed route is within it."""
    inst = random_instance(3000 + seed)
    rng = np.random.default_rng(seed)
    n = inst.n_nodes
    if n < 4 or not [j for j in inst.customers if j not in unreachable_customers(inst)]:
        pytest.skip("too few reachable customers for a cut")
    arc = _entering(_duals(inst, rng), rng, capacity_cuts)
    cuts, penalties = _random_cuts(n, rng, 6)
    penalties *= float(np.mean(inst.cost))
    cheapest = best_route_per_subset(inst)
    truth = {}
    for mask, (_, order) in cheapest.items():
        stops = (0, *order, 0)
        truth[mask] = sum(arc[a, b] for a, b in itertools.pairwise(stops)) + _penalty(
            cuts, penalties, order
        )
    limit = float(np.median(list(truth.values())))
    bound, t0, per_bucket = _limit_for(inst, arc, rng)
    rows = SubsetRowPenalties.of(*_arrays(cuts, n), penalties, n)
    listed = listing.enumerate_routes(
        inst, reduced=ReducedCostLimit(arc, bound, t0, per_bucket, limit + 1e-9, rows)
    )
    assert listed.complete
    got = {}
    for route, cost in zip(listed.routes, listed.costs, strict=True):
        got[sum(1 << (j - 1) for j in route)] = cost
        stops = (0, *route, 0)
        rc = sum(arc[a, b] for a, b in itertools.pairwise(stops)) + _penalty(cuts, penalties, route)
        assert rc <= limit + 1e-6
    want = {m for m, rc in truth.items() if rc <= limit + 1e-9}
    assert want <= set(got)
    for mask in want:  # elsewhere a dearer order of fewer penalties may be listed
        assert got[mask] == pytest.approx(cheapest[mask][0], rel=1e-9, abs=1e-9)
    assert want


def _random_limit(inst: RoutingInstance, rng: np.random.Generator) -> ReducedCostLimit:
    """Random duals, cuts, banned arcs and limit, for the kernel against the loop."""
    n = inst.n_nodes
    arc = _entering(_duals(inst, rng), rng, int(rng.integers(0, 3)))
    banned = rng.random((n, n)) < 0.1
    np.fill_diagonal(banned, False)
    arc[banned] = np.inf
    bound, t0, per_bucket = _limit_for(inst, arc, rng)
    rows = None
    if n >= 4:
        cuts, penalties = _random_cuts(n, rng, int(rng.integers(1, 80)))
        rows = SubsetRowPenalties.of(*_arrays(cuts, n), penalties * float(np.mean(inst.cost)), n)
    finite = arc[np.isfinite(arc)]
    limit = float(rng.uniform(0.0, 3.0)) * float(np.abs(finite).mean()) if finite.size else 0.0
    return ReducedCostLimit(arc, bound, t0, per_bucket, limit, rows)


@pytest.mark.parametrize("seed", range(40))
def test_the_compiled_listing_lists_what_the_python_loop_lists(seed: int) -> None:
    """Same routes (same orders), costs, resources, return times, label count and stop,
    under random duals, cuts and banned arcs, with and without a route or length budget."""
    inst = random_instance(5000 + seed)
    rng = np.random.default_rng(seed)
    reduced = _random_limit(inst, rng)
    budgets = [EnumerationBudget(), EnumerationBudget(max_routes=int(rng.integers(1, 6)))]
    budgets.append(EnumerationBudget(max_length=int(rng.integers(1, 4))))
    for budget in budgets:
        python = listing._enumerate(inst, budget, reduced)
        compiled = listing._enumerate_compiled(inst, budget, reduced)
        assert compiled.routes == python.routes
        for field in ("costs", "resources", "return_times"):
            np.testing.assert_allclose(getattr(compiled, field), getattr(python, field))
        assert (compiled.complete, compiled.stop_reason) == (python.complete, python.stop_reason)
        assert compiled.labels_created == python.labels_created


def test_the_kernel_takes_a_uav_field_of_a_hundred_customers() -> None:
    """100 CHs (the high word of the sets in use): the same list as the Python loop."""
    from uav_instances import random_uav_instance

    inst = random_uav_instance(11, 100, deadline_s=90.0, range_m=400.0)
    rng = np.random.default_rng(11)
    reduced = dataclasses.replace(_random_limit(inst, rng), subset_rows=None)
    reduced = dataclasses.replace(reduced, limit=0.05 * abs(reduced.limit))
    budget = EnumerationBudget(max_routes=3000)
    python = listing._enumerate(inst, budget, reduced)
    compiled = listing._enumerate_compiled(inst, budget, reduced)
    assert compiled.routes == python.routes
    assert any(max(r) > 64 for r in compiled.routes)
    assert compiled.stop_reason == python.stop_reason
