"""The integer-scaling layer of the heuristic routers, on instances small enough to check by hand.

No search runs here: the layer is checked through its own functions and the OR-Tools
back-end's integer model (pure numpy, no OR-Tools needed).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance, evaluate_routes
from milp_uav.result import SolutionStatus, Termination
from milp_uav.routing.ortools_router import IntegerData, OrToolsOptions, integer_data
from milp_uav.routing.scaling import (
    LOST_TO_ROUNDING,
    MAX_UNITS,
    HeuristicRun,
    ScaledInstance,
    ScaleOverflow,
    down,
    fit_scales,
    objective_weights,
    scale_instance,
    scaled_windows,
    starting_scales,
    up,
)


def toy(**changes: object) -> RoutingInstance:
    """A depot and two customers 10 ms apart from each other and from the depot.

    Every window is [0, 10] s, no service, horizon 10 s, resource = travel time,
    capacity 10, cost 1 per arc.
    """
    travel = np.full((3, 3), 0.01) * (1 - np.eye(3))
    data: dict[str, object] = {
        "name": "toy",
        "travel_time": travel,
        "cost": (1 - np.eye(3)),
        "resource": travel,
        "capacity": 10.0,
        "ready": np.zeros(3),
        "due": np.full(3, 10.0),
        "service": np.zeros(3),
        "horizon": 10.0,
    }
    data.update(changes)
    return RoutingInstance(**data)  # type: ignore[arg-type]


# Customer 2 opens at 0.1 ms and closes at 0.2 ms: feasible on the float instance (it
# is reached after 0.01 ms), empty at 1000 units per second (ready rounds up to 1 unit,
# due down to 0).
NARROW = {
    "travel_time": np.full((3, 3), 1e-5) * (1 - np.eye(3)),
    "ready": np.array([0.0, 0.0, 1e-4]),
    "due": np.array([10.0, 10.0, 2e-4]),
}


def scaled_toy(**changes: object) -> ScaledInstance[IntegerData]:
    """The toy scaled for OR-Tools at the default scales."""
    inst = toy(**changes)
    return scale_instance(
        inst,
        lambda nodes, n_vehicles, scales: integer_data(inst, nodes, n_vehicles, scales),
        OrToolsOptions(),
        "OrToolsOptions",
    )


def run_of(scaled: ScaledInstance[IntegerData]) -> HeuristicRun[IntegerData]:
    """A run record for a back-end called 'Test'."""
    return HeuristicRun(scaled, "test", "Test", 0.0, 1.0, {})


def test_consumption_rounds_up_and_budgets_down_after_the_snap() -> None:
    """0.1 s is 100 ms either way; 0.1004 s consumes 101 ms, a 0.2006 s budget allows 200."""
    assert int(up(0.1, 1000.0)) == 100
    assert int(up(0.1004, 1000.0)) == 101
    assert down(0.2006, 1000.0) == 200
    assert down(0.2 - 1e-12, 1000.0) == 200  # within the snap of 200 units
    assert down(math.inf, 1000.0) == MAX_UNITS
    assert up(np.array([5.0, 1e30]), 1.0, cap=11).tolist() == [5, 11]


def test_an_automatic_scale_falls_to_the_largest_power_of_ten_that_fits() -> None:
    """A value of 5e6 under a limit of 1e8 units: 1000 units are 50 times too many, 10 fit."""

    def build(scales: dict[str, float]) -> float:
        units = 5e6 * scales["cost_scale"]
        if units > 1e8:
            raise ScaleOverflow("cost_scale", units / 1e8, "a cost overflows")
        return units

    units, scales, notes = fit_scales(build, {"cost_scale": 1000.0}, set(), "Owner")
    assert scales == {"cost_scale": 10.0}
    assert units == 5e7
    assert notes == [
        "cost_scale lowered from 1000 to 10 units so that the integer model fits in 64 bits "
        "(coarser rounding)"
    ]
    with pytest.raises(InputError, match=r"^Owner\.cost_scale: a cost overflows; choose a "):
        fit_scales(build, {"cost_scale": 1000.0}, {"cost_scale"}, "Owner")


def test_starting_scales_are_the_defaults_unless_chosen() -> None:
    """1000 units per second and per cost unit; 10 units per J for the paper's battery."""
    scales, chosen = starting_scales(OrToolsOptions(), 139_860.0)
    assert scales == {"time_scale": 1000.0, "resource_scale": 10.0, "cost_scale": 1000.0}
    assert chosen == set()
    scales, chosen = starting_scales(OrToolsOptions(time_scale=1e6), 200.0)
    assert scales == {"time_scale": 1e6, "resource_scale": 1e4, "cost_scale": 1000.0}
    assert chosen == {"time_scale"}


def test_a_horizon_no_route_reaches_is_cut_to_what_routes_can_use() -> None:
    """Horizon 1e6 s; routes over the toy end by 0.03 s, so 30 units + 3 arcs + 1 bound it."""
    inst = toy(horizon=1e6, due=np.array([1e6, 1e6, 0.0123]))
    horizon, ready, due = scaled_windows(inst, [0, 1, 2], 0.03, 1000.0, 3)
    assert horizon == 30 + 3 + 1
    assert ready.tolist() == [0, 0, 0]
    assert due.tolist() == [34, 34, 12]


def test_a_customer_emptied_by_rounding_is_left_out_and_reported() -> None:
    """Customer 2's window [0.1, 0.2] ms rounds to [1, 0] units: lost, the model keeps 0 and 1."""
    scaled = scaled_toy(**NARROW)
    assert scaled.lost == {2: LOST_TO_ROUNDING}
    assert scaled.unreachable == {}
    assert scaled.model.nodes == [0, 1]
    assert scaled.n_vehicles == 1
    record = scaled.record()
    assert record["lost_to_rounding"] == {2: LOST_TO_ROUNDING}
    # the capacity of 10 maps to 1e7 units
    assert record["scales"] == {"time": 1000.0, "resource": 1e6, "cost": 1000.0}
    # On the float instance customer 2 alone is feasible: rounding alone lost it.
    assert evaluate_routes(toy(**NARROW), [(2,)]).feasible
    result = run_of(scaled).finish([(1,)], Termination.COMPLETED)
    assert result.info.status is SolutionStatus.FEASIBLE
    assert "customers [2] lost to integer rounding; raise time_scale" in result.info.message
    # A finer time scale keeps it.
    inst = toy(**NARROW)
    fine = scale_instance(
        inst,
        lambda nodes, n, s: integer_data(inst, nodes, n, s),
        OrToolsOptions(time_scale=1e6),
        "OrToolsOptions",
    )
    assert fine.lost == {} and fine.model.nodes == [0, 1, 2]


def test_routes_that_break_the_exact_instance_are_reported_not_hidden() -> None:
    """Customer 2 closes at 0.015 s: the route 1 -> 2 reaches it at 0.02 s, too late."""
    scaled = scaled_toy(due=np.array([10.0, 10.0, 0.015]))
    late = run_of(scaled).finish([(1, 2)], Termination.COMPLETED)
    assert late.info.status is SolutionStatus.NONE
    assert late.info.objective is None
    assert "Test's routes violate the exact instance" in late.info.message
    fine = run_of(scaled).finish([(2, 1)], Termination.COMPLETED)
    assert fine.info.status is SolutionStatus.FEASIBLE
    assert fine.info.objective == pytest.approx(3.0)
    assert fine.info.details["served"] == 2 and fine.info.details["vehicles"] == 1


def test_weights_by_hand() -> None:
    """Row maxima 5, 4, 6 and two vehicles: C = 2*5 + 4 + 6 = 20, Fv = 20 + 1 + 7, P = 2*28 + 21."""
    cost = np.array([[0, 3, 5], [2, 0, 4], [6, 1, 0]], dtype=np.int64)
    assert objective_weights(cost, 2, 7, True) == (28, 77, 2 * 77 + 2 * 28 + 20)
    assert objective_weights(cost, 2, 7, False) == (7, 0, 2 * 7 + 20)


def _route_sets(customers: int, vehicles: int) -> list[list[tuple[int, ...]]]:
    """Every set of at most ``vehicles`` disjoint non-empty routes over 1..customers."""
    sets: list[list[tuple[int, ...]]] = [[]]
    nodes = range(1, customers + 1)
    routes = [
        p
        for k in nodes
        for c in itertools.combinations(nodes, k)
        for p in itertools.permutations(c)
    ]
    for n in range(1, vehicles + 1):
        for combo in itertools.combinations(routes, n):
            served = [j for r in combo for j in r]
            if len(served) == len(set(served)):
                sets.append(list(combo))
    return sets


def test_weights_order_served_then_vehicles_then_cost() -> None:
    """Over every route set of 3 customers and 2 vehicles, the integer objective sorts as P4."""
    rng = np.random.default_rng(7)
    cost = rng.integers(0, 50, size=(4, 4)).astype(np.int64)
    np.fill_diagonal(cost, 0)
    fixed = 3
    vehicle_cost, penalty, worst = objective_weights(cost, 2, fixed, True)
    values = []
    for routes in _route_sets(3, 2):
        arcs = sum(int(cost[a, b]) for r in routes for a, b in itertools.pairwise((0, *r, 0)))
        unserved = 3 - sum(len(r) for r in routes)
        integer = penalty * unserved + vehicle_cost * len(routes) + arcs
        assert integer <= worst
        values.append(((unserved, len(routes), fixed * len(routes) + arcs), integer))
    for (lex_a, int_a), (lex_b, int_b) in itertools.combinations(values, 2):
        assert (lex_a < lex_b) == (int_a < int_b)
        assert (lex_a == lex_b) == (int_a == int_b)


def test_a_cost_instance_with_a_customer_lost_has_no_solution() -> None:
    """Every customer must be served, and rounding lost customer 2: no search, no routes."""
    done = run_of(scaled_toy(objective="cost", **NARROW)).early_exit()
    assert done is not None
    assert done.routes == () and done.info.status is SolutionStatus.NONE
    assert done.info.message.startswith("every customer must be served, and [2] cannot be")


def test_a_fleet_of_none_serves_nobody() -> None:
    """Zero vehicles: the empty route set, feasible only when customers may go unserved."""
    lex = run_of(scaled_toy(max_vehicles=0)).early_exit()
    assert lex is not None and lex.routes == ()
    assert lex.info.status is SolutionStatus.FEASIBLE
    assert lex.info.message == "the fleet limit is 0 vehicles"
    cost = run_of(scaled_toy(max_vehicles=0, objective="cost")).early_exit()
    assert cost is not None and cost.info.status is SolutionStatus.NONE


def test_nothing_left_to_route_and_something_to_search() -> None:
    """Both customers lost to rounding: nothing to route; the plain toy needs a search."""
    both_narrow = {
        **NARROW,
        "ready": np.array([0.0, 1e-4, 1e-4]),
        "due": np.array([10.0, 2e-4, 2e-4]),
    }
    done = run_of(scaled_toy(**both_narrow)).early_exit()
    assert done is not None and done.routes == ()
    assert done.info.message.startswith("no customer to route")
    assert run_of(scaled_toy()).early_exit() is None
