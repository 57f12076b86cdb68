"""The time limit of an exact router bounds its whole run (warm start, enumeration, model
building, every level), and every result says which lexicographic levels are proven."""

from __future__ import annotations

import time

import pytest
from routing_bruteforce import optimum
from uav_instances import random_uav_instance

from milp_uav.problems.routing import evaluate_routes
from milp_uav.routing import EXACT_ROUTERS, route
from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning

# generous: this checks that nothing runs unbounded, not how fast anything is
SLACK_S = 3.0


def assert_honest(inst, sol) -> None:  # type: ignore[no-untyped-def]
    """Optimal exactly when every level is proven; otherwise the first open level is named
    and its gap is the one reported. The routes are feasible whatever the outcome."""
    from milp_uav.objective import relative_gap

    info = sol.info
    levels = info.details.get("levels", {})
    order = [name for name in ("served", "vehicles", "cost") if name in levels]
    assert all(isinstance(levels[name]["proven"], bool) for name in order)
    assert (info.termination == "optimal") == (info.status == "optimal")
    if info.termination == "optimal":
        assert order and all(levels[name]["proven"] for name in order)
        assert info.details["gap_level"] is None
    else:
        open_level = info.details["gap_level"]
        assert open_level in ("served", "vehicles", "cost")
        before = order if open_level not in order else order[: order.index(open_level)]
        assert all(levels[name]["proven"] for name in before)
        if open_level in levels:
            level = levels[open_level]
            assert not level["proven"]
            gap = relative_gap(level["value"], level["bound"], maximise=open_level == "served")
            assert info.gap == gap
            if open_level != "cost":
                assert info.best_bound is None  # not in the units of the objective
    assert evaluate_routes(inst, sol.routes).feasible


@pytest.mark.solver
@pytest.mark.parametrize("router", EXACT_ROUTERS)
def test_the_time_limit_bounds_the_whole_run(router: str) -> None:
    """40 CHs with a deadline as long as the mission: routes of a dozen CHs, far too many
    to list, an arc model far too big to prove. Before, 'sp' enumerated for up to 60 s
    and built its model outside the limit, and the 2 s warm start came on top of all."""
    inst = random_uav_instance(11, 40, deadline_s=240.0)
    limit = 2.0
    started = time.perf_counter()
    sol = route(inst, router, time_limit_s=limit)
    wall = time.perf_counter() - started
    assert wall <= limit + SLACK_S, f"{router}: {wall:.1f} s for a {limit} s limit"
    assert sol.value.feasible and sol.value.served > 0
    assert_honest(inst, sol)


@pytest.mark.solver
def test_an_incomplete_enumeration_proves_only_what_its_bounds_prove() -> None:
    """A route budget of 3: the listed routes are a small subset, whose MILP bounds prove
    nothing about P4. Every level bound given must hold against exhaustive search, and a
    level is proven only where it equals the optimum's."""
    inst = random_uav_instance(5, 8)
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_set_partitioning(inst, SetPartitioningOptions(max_routes=3))
    assert not sol.info.details["enumeration_complete"]
    assert_honest(inst, sol)
    levels = sol.info.details["levels"]
    assert levels["served"]["bound"] is None or levels["served"]["bound"] >= served
    if levels["served"]["value"] == served and levels["vehicles"]["bound"] is not None:
        assert levels["vehicles"]["bound"] <= vehicles
    for name, optimal in (("served", served), ("vehicles", vehicles), ("cost", cost)):
        if levels[name]["proven"]:
            assert levels[name]["value"] == pytest.approx(optimal, rel=1e-6)


@pytest.mark.slow
@pytest.mark.data
@pytest.mark.solver
def test_solomon_c101_by_set_partitioning_within_its_limit(data_dir) -> None:  # type: ignore[no-untyped-def]
    """'milp-uav route --instance C101.txt --customers 25 --router sp --time-limit 40' ran
    415 s: the route budget stopped the enumeration, and HiGHS's presolve on 209,138
    routes ignored the limit. Now it stays within the limit, and column generation's
    bound (valid for all routes) can prove the optimum the listed routes contain."""
    from milp_uav.problems.solomon import read_solomon

    inst = read_solomon(data_dir / "solomon" / "C101.txt", customers=25)
    limit = 15.0
    started = time.perf_counter()
    sol = route(inst, "sp", time_limit_s=limit)
    assert time.perf_counter() - started <= limit + SLACK_S + 5.0  # freeing 200k routes
    assert not sol.info.details["enumeration_complete"]
    assert_honest(inst, sol)
    assert sol.value.cost >= 191.3 - 1e-6  # the published optimum
    if sol.info.proven_optimal:
        assert sol.value.cost == pytest.approx(191.3, abs=1e-6)
