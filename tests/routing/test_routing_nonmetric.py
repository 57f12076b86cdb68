"""Routing instances whose matrices break the triangle inequality: the exact routers stay
exact (shortest-path bounds, timed depot legs, unreachable only when provably so)."""

from __future__ import annotations

import numpy as np
import pytest
from routing_bruteforce import optimum

from milp_uav.problems.routing import (
    RoutingInstance,
    evaluate_route,
    evaluate_routes,
    shortest_from,
    shortest_paths,
    unreachable_customers,
)
from milp_uav.routing.column_generation import solve_column_generation
from milp_uav.routing.enumerate import enumerate_routes
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.routing.set_partitioning import solve_set_partitioning

EXACT = {
    "milp": solve_arc_milp,
    "sp": solve_set_partitioning,
    "cg": solve_column_generation,
}


def instance(
    travel: list[list[float]],
    due: list[float],
    *,
    resource: list[list[float]] | None = None,
    capacity: float = 10.0,
    horizon: float = 100.0,
) -> RoutingInstance:
    """Depot 0 and customers 1..n, service 1 each, cost = travel time, resource 1 per arc
    unless given."""
    t = np.array(travel, dtype=float)
    n = len(t)
    r = np.ones((n, n)) if resource is None else np.array(resource, dtype=float)
    np.fill_diagonal(r, 0.0)
    return RoutingInstance(
        name="non-metric",
        travel_time=t,
        cost=t.copy(),
        resource=r,
        capacity=capacity,
        ready=np.zeros(n),
        due=np.array(due, dtype=float),
        service=np.array([0.0] + [1.0] * (n - 1)),
        horizon=horizon,
    )


def slow_direct_leg() -> RoutingInstance:
    """0 -> 1 takes 10, but 0 -> 2 -> 1 only 1 + 1 + 1 = 3: the quickest way to 1 is not the
    direct arc. Customer 3 is due by 12; after 1 (reached directly at 10, served 1, then 3
    to fly) service at 3 would start at 14. Customer 2 cannot be combined with any other
    (the arcs 2 <-> 1, 2 <-> 3 use 100 of a capacity of 10). So no two customers share a
    vehicle: 3 vehicles. The arc MILP used to take start_1 >= 3 (the shortest path) with
    no row for the arc 0 -> 1, and 'proved' 2 vehicles with 0 -> 1 -> 3 arriving late."""
    big = 100.0
    resource = [
        [0, 1, 1, 1],
        [1, 0, big, 1],
        [1, big, 0, big],
        [1, 1, big, 0],
    ]
    travel = [
        [0, 10, 1, 11],
        [10, 0, 5, 3],
        [1, 1, 0, 5],
        [11, 20, 5, 0],
    ]
    return instance(travel, [100, 20, 50, 12], resource=resource)


@pytest.mark.solver
@pytest.mark.parametrize("router", sorted(EXACT))
def test_a_slow_direct_leg_is_timed(router: str) -> None:
    inst = slow_direct_leg()
    assert not evaluate_route(inst, (1, 3)).feasible  # 14 > 12
    assert optimum(inst)[:2] == (3, 3)
    sol = EXACT[router](inst)
    assert sol.value.feasible, sol.value.violations
    assert sol.info.proven_optimal
    assert (sol.value.served, sol.value.vehicles) == (3, 3)


def customer_reachable_only_through_another() -> RoutingInstance:
    """The way back from 1 is expensive directly (resource 50 of 10) but cheap through 2
    (1 + 1): customer 1 cannot be served alone, only as 0 -> 1 -> 2 -> 0. And customer 2
    is late when reached directly (t_02 = 30 > due 25) but in time through 1."""
    resource = [
        [0, 1, 1],
        [50, 0, 1],
        [1, 1, 0],
    ]
    travel = [
        [0, 5, 30],
        [5, 0, 5],
        [5, 5, 0],
    ]
    return instance(travel, [100, 50, 25], resource=resource)


def test_unreachable_means_no_route_at_all() -> None:
    inst = customer_reachable_only_through_another()
    assert not evaluate_route(inst, (1,)).feasible and not evaluate_route(inst, (2,)).feasible
    assert evaluate_route(inst, (1, 2)).feasible
    assert unreachable_customers(inst) == {}
    assert enumerate_routes(inst).routes == ((1, 2),)
    # and a customer even the quickest path cannot reach in time is still unreachable
    late = instance([[0, 5, 30], [5, 0, 5], [5, 5, 0]], [100, 50, 5])
    assert unreachable_customers(late) == {2: "deadline: cannot be reached in time"}


@pytest.mark.solver
@pytest.mark.parametrize("router", sorted(EXACT))
def test_a_customer_reachable_only_through_another_is_served(router: str) -> None:
    inst = customer_reachable_only_through_another()
    sol = EXACT[router](inst)
    assert sol.routes == ((1, 2),) and sol.info.proven_optimal


@pytest.mark.solver
@pytest.mark.parametrize("router", sorted(EXACT))
def test_a_latest_start_uses_the_quickest_way_back(router: str) -> None:
    """Back from 1 directly takes 60 (past the horizon of 40) but through 2 only 5 + 1 + 5;
    the old latest start (direct return) ruled 1 out although 0 -> 1 -> 2 -> 0 fits."""
    travel = [[0, 5, 5], [60, 0, 5], [5, 5, 0]]
    inst = instance(travel, [40, 30, 30], horizon=40.0)
    assert evaluate_routes(inst, [(1, 2)]).feasible
    sol = EXACT[router](inst)
    assert sol.routes == ((1, 2),) and sol.info.proven_optimal


@pytest.mark.parametrize("seed", range(30))
def test_depot_shortest_paths_equal_the_all_pairs_ones(seed: int) -> None:
    """Dijkstra from and to the depot gives the depot's row and column of an independent
    all-pairs computation (a Bellman-Ford fixed point written here), on non-metric
    matrices with zero and very long arcs."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    weight = rng.exponential(10.0, (n, n)) * (rng.random((n, n)) < 0.8)
    weight[rng.random((n, n)) < 0.2] = 1e6
    np.fill_diagonal(weight, 0.0)
    reference = weight.copy()
    for _ in range(n):
        reference = np.min(reference[:, :, None] + weight[None, :, :], axis=1)
    np.testing.assert_allclose(shortest_from(weight, 0), reference[0], rtol=1e-12)
    np.testing.assert_allclose(shortest_from(weight.T, 0), reference[:, 0], rtol=1e-12)
    np.testing.assert_allclose(shortest_paths(weight)[0], reference[0], rtol=1e-12)


@pytest.mark.parametrize("seed", range(10))
def test_an_instances_depot_bounds_are_its_all_pairs_ones(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(2, 10))
    instance = RoutingInstance(
        name="random",
        travel_time=rng.exponential(5.0, (n, n)),
        cost=rng.exponential(5.0, (n, n)),
        resource=rng.exponential(5.0, (n, n)) * (rng.random((n, n)) < 0.7),
        capacity=30.0,
        ready=np.zeros(n),
        due=np.full(n, 40.0),
        service=rng.exponential(1.0, n),
        horizon=60.0,
    )
    np.testing.assert_allclose(instance.times_from_depot, instance.shortest_times[0])
    np.testing.assert_allclose(instance.times_to_depot, instance.shortest_times[:, 0])
    np.testing.assert_allclose(instance.resources_from_depot, instance.shortest_resources[0])
    np.testing.assert_allclose(instance.resources_to_depot, instance.shortest_resources[:, 0])
