"""Column generation: its bound never exceeds a known optimum; its solutions are feasible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from routing_bruteforce import optimum
from uav_instances import REGIMES, random_uav_instance

from milp_uav.problems.routing import RoutingInstance
from milp_uav.problems.solomon import read_solomon
from milp_uav.routing.column_generation import (
    ColumnGenerationOptions,
    ng_neighbourhoods,
    solve_column_generation,
)

UNLIMITED = [r for r in REGIMES if "max_uavs" not in r]


@pytest.mark.solver
@pytest.mark.parametrize("ng_size", [None, 3])
@pytest.mark.parametrize("seed", range(6))
def test_bound_never_exceeds_the_optimum(seed: int, ng_size: int | None) -> None:
    inst = random_uav_instance(1300 + seed, 5 + seed % 3, **UNLIMITED[seed % len(UNLIMITED)])
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_column_generation(inst, ColumnGenerationOptions(time_limit_s=30, ng_size=ng_size))
    assert sol.value.feasible and sol.value.served == served
    levels = sol.info.details["levels"]
    assert levels["vehicles"]["bound"] <= vehicles <= sol.value.vehicles
    if sol.value.vehicles == vehicles:
        assert levels["cost"]["bound"] <= cost * (1 + 1e-9)
        assert sol.value.cost >= cost * (1 - 1e-9)
    if sol.info.proven_optimal:
        assert sol.value.vehicles == vehicles
        assert sol.value.cost == pytest.approx(cost, rel=1e-6)


@pytest.mark.data
@pytest.mark.solver
@pytest.mark.parametrize(
    ("name", "optimal"),
    [("C101", 191.3), ("C201", 214.7), pytest.param("R201", 463.3, marks=pytest.mark.slow)],
)
def test_solomon_bounds(data_dir: Path, name: str, optimal: float) -> None:
    inst = read_solomon(data_dir / "solomon" / f"{name}.txt", customers=25)
    sol = solve_column_generation(inst, ColumnGenerationOptions(time_limit_s=40))
    assert sol.value.feasible and sol.value.served == 25
    assert sol.info.best_bound is not None and sol.info.best_bound <= optimal + 1e-6
    assert sol.value.cost >= optimal - 1e-6
    if sol.info.proven_optimal:
        assert sol.value.cost == pytest.approx(optimal, abs=1e-6)


def test_ng_neighbourhoods_hold_the_nearest_customers() -> None:
    inst = random_uav_instance(3, 6)
    ng = ng_neighbourhoods(inst, list(inst.customers), 3)
    for j, mask in ng.items():
        assert mask >> j & 1 and bin(mask).count("1") == 3


@pytest.mark.solver
@pytest.mark.parametrize("router", ["milp", "sp", "cg"])
def test_the_fleet_limit_holds_for_a_cost_objective(router: str) -> None:
    """Two customers, one vehicle: one route serving both, although two cost less. Column
    generation's integer master dropped the fleet limit of 'cost' instances and returned
    the two routes as optimal (no warm start here: one would have hidden it)."""
    from milp_uav.routing.exact import solve_arc_milp
    from milp_uav.routing.set_partitioning import solve_set_partitioning

    t = np.array([[0.0, 10.0, 10.0], [10.0, 0.0, 25.0], [10.0, 25.0, 0.0]])
    inst = RoutingInstance(
        name="two",
        travel_time=t,
        cost=t.copy(),
        resource=np.ones((3, 3)) - np.eye(3),
        capacity=10.0,
        ready=np.zeros(3),
        due=np.full(3, 100.0),
        service=np.zeros(3),
        horizon=100.0,
        objective="cost",
        max_vehicles=1,
    )
    solver = {
        "milp": solve_arc_milp,
        "sp": solve_set_partitioning,
        "cg": solve_column_generation,
    }[router]
    sol = solver(inst)
    assert sol.value.vehicles == 1 and sol.value.feasible
    assert sol.info.proven_optimal and sol.value.cost == pytest.approx(45.0)


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(4))
def test_fleet_limited_lexicographic_instances_match_exhaustive_search(seed: int) -> None:
    inst = random_uav_instance(1500 + seed, 5 + seed % 3, deadline_s=100.0, max_uavs=2)
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_column_generation(inst, ColumnGenerationOptions(time_limit_s=30))
    assert sol.value.feasible and sol.value.vehicles <= 2
    levels = sol.info.details["levels"]
    assert levels["served"]["bound"] >= served >= sol.value.served
    if sol.info.proven_optimal:
        assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
        assert sol.value.cost == pytest.approx(cost, rel=1e-6)
