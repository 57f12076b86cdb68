"""Column generation priced per dock on coupled components (routers ``cg``, ``bpc`` and the
fall-back of ``exact``), against the exhaustive dock oracle, which shares no code with it:
every level's bound is on the right side of the optimum, and an optimality claim is the
optimum; the reduced-cost enumeration against the plain enumeration."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from multi_dock_oracle import REGIMES, check_routes, multi_dock

from milp_uav.errors import InputError
from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.routing.enumerate import enumerate_routes
from milp_uav.routing.labelling import LabellingData
from milp_uav.routing.lexicographic import LevelKind, LevelRecord, levels_of
from milp_uav.routing.multi_depot import MultiDepotSolution, depot_components, route_from_depots
from milp_uav.routing.multi_depot_pricing import enumerate_below, solve_coupled_by_pricing
from milp_uav.testing.dock_oracle import DockOptimum, dock_optimum

REL = 1e-6


def _coupled(seed: int, n_chs: int = 7) -> MultiDepotInstance:
    """A random instance with a coupled component (the next seed that gives one)."""
    for k in range(50):
        md = multi_dock(
            seed * 100 + k, n_chs, 2 + (seed + k) % 3, REGIMES[(seed + k) % len(REGIMES)]
        )
        if any(c.coupled for c in depot_components(md)):
            return md
    raise AssertionError("no coupled instance")


def _assert_bounds_hold(records: list[LevelRecord], opt: DockOptimum) -> None:
    """Each level's bound is on the right side of the oracle's optimum; a level is bounded
    against the optimum only when the levels before it are proven (it fixes their values)."""
    levels = {lv.kind: lv for lv in records}
    served, vehicles = levels.get(LevelKind.SERVED), levels.get(LevelKind.VEHICLES)
    if served is not None and served.bound is not None:
        assert served.bound >= opt.served - REL
    if served is None or not served.proven:
        return
    assert served.value == opt.served
    if vehicles is not None and vehicles.bound is not None:
        assert vehicles.bound <= opt.vehicles + REL
    if vehicles is None or not vehicles.proven:
        return
    assert vehicles.value == opt.vehicles
    cost = levels.get(LevelKind.COST)
    if cost is not None and cost.bound is not None:
        assert cost.bound <= opt.cost * (1 + REL) + REL
    if cost is not None and cost.proven:
        assert cost.value == pytest.approx(opt.cost, rel=REL)


def _check(md: MultiDepotInstance, sol: MultiDepotSolution, opt: DockOptimum) -> None:
    check_routes(md, sol.routes)
    value = sol.value
    assert (value.served, -value.vehicles, -value.cost) <= (
        opt.served,
        -opt.vehicles,
        -opt.cost * (1 - REL) + REL,
    )
    _assert_bounds_hold(levels_of(sol.info), opt)
    if sol.info.proven_optimal:
        assert (value.served, value.vehicles) == (opt.served, opt.vehicles)
        assert value.cost == pytest.approx(opt.cost, rel=REL)


@pytest.mark.solver
@pytest.mark.parametrize("router", ["cg", "bpc"])
@pytest.mark.parametrize("seed", range(4))
def test_coupled_pricing_bounds_the_optimum_and_proves_it(router: str, seed: int) -> None:
    md = _coupled(seed + 10 * (router == "bpc"))
    opt = dock_optimum(md)
    sol = route_from_depots(md, router, time_limit_s=20)
    _check(md, sol, opt)
    coupled = [i for c, i in zip(sol.components, sol.component_infos, strict=True) if c.coupled]
    assert coupled and all(i.method == f"{router}-docks" for i in coupled)
    # every coupled level solved has a bound now (assign-then-route had none)
    assert all(lv.bound is not None for i in coupled for lv in levels_of(i))


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(2))
def test_exact_falls_back_to_pricing_when_the_enumeration_is_incomplete(seed: int) -> None:
    md = _coupled(20 + seed)
    opt = dock_optimum(md)
    sol = route_from_depots(md, "exact", time_limit_s=20, max_routes=3)
    _check(md, sol, opt)
    coupled = [i for c, i in zip(sol.components, sol.component_infos, strict=True) if c.coupled]
    assert coupled and all(i.method == "exact-docks" for i in coupled)
    assert all("enumeration incomplete" in i.message for i in coupled)


@pytest.mark.solver
@pytest.mark.parametrize("options", [{"max_labels": 1}, {"columns_per_dock": 1}])
def test_stopped_or_slow_pricing_keeps_only_valid_bounds(options: dict[str, int]) -> None:
    """A label budget stops every pricing (no bound at all, never an optimum claimed beyond
    the trivial served level), or one column per dock and round: bounds still valid."""
    for seed in range(2):
        md = _coupled(30 + seed)
        opt = dock_optimum(md)
        component = next(c for c in depot_components(md) if c.coupled)
        _, info = solve_coupled_by_pricing(
            md, component.depots, component.customers, "cg", 20.0, options, []
        )
        levels = levels_of(info)
        _assert_bounds_hold(levels, opt)
        if options.get("max_labels") == 1:
            assert (
                all(lv.bound is None for lv in levels if lv.kind is not LevelKind.SERVED)
                or not info.proven_optimal
            )


def test_unknown_options_are_refused_in_one_line() -> None:
    md = _coupled(0)
    component = next(c for c in depot_components(md) if c.coupled)
    with pytest.raises(InputError, match="cut_rounds"):
        solve_coupled_by_pricing(
            md, component.depots, component.customers, "bpc", 5.0, {"cut_rounds": 3}, []
        )


@pytest.mark.parametrize("seed", range(6))
def test_reduced_cost_enumeration_lists_every_route_under_the_threshold(seed: int) -> None:
    """Against the plain enumeration: with per-customer prizes and a vehicle term, a route's
    reduced cost is its cost less its prizes plus the term; the sets under the threshold
    are the same."""
    md = _coupled(40 + seed, 8)
    rng = np.random.default_rng(seed)
    for d in md.depots:
        view = md.view(d, md.reachable_from(d))
        if view.n_nodes <= 1:
            continue
        listed = enumerate_routes(view)
        assert listed.complete
        prize = np.zeros(view.n_nodes)
        prize[1:] = rng.uniform(0, 1.5, view.n_nodes - 1) * float(np.mean(listed.costs))
        term = float(rng.uniform(-0.2, 0.2) * np.mean(listed.costs))
        arc = view.cost - prize[None, :]
        arc[0, 1:] += term + view.fixed_vehicle_cost
        rc = {
            frozenset(r): float(c) - float(prize[list(r)].sum()) + term
            for r, c in zip(listed.routes, listed.costs, strict=True)
        }
        threshold = float(np.quantile(list(rc.values()), 0.3))
        data = LabellingData.of(view, range(1, view.n_nodes), 8)
        found, complete = enumerate_below(view, data, arc, threshold, 10_000, math.inf)
        assert complete
        assert {frozenset(r) for r in found} == {s for s, v in rc.items() if v <= threshold}
        for r in found:  # the least reduced cost's order is the cheapest
            nodes = (0, *r, 0)
            here = sum(arc[a, b] for a, b in itertools.pairwise(nodes))
            assert here == pytest.approx(rc[frozenset(r)], rel=1e-9, abs=1e-6)
        _, stopped = enumerate_below(view, data, arc, threshold, 0, math.inf)
        assert not stopped or not any(v <= threshold for v in rc.values())
