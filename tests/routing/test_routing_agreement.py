"""The three exact routers against each other and against exhaustive search, on random
instances nobody tuned for: UAV-like (metric) and generic ones whose matrices break the
triangle inequality, with time windows, service times, resources, fleet limits, fixed
vehicle costs and both objectives.

Run more instances than the test does with ``python tests/routing/test_routing_agreement.py 200``
(prints the tally and every disagreement).
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

import numpy as np
import pytest
from routing_bruteforce import optimum
from uav_instances import random_uav_instance

from milp_uav.problems.routing import RoutingInstance, evaluate_routes
from milp_uav.routing.column_generation import (
    ColumnGenerationOptions,
    solve_column_generation,
)
from milp_uav.routing.exact import ArcMilpOptions, solve_arc_milp
from milp_uav.routing.set_partitioning import (
    SetPartitioningOptions,
    solve_set_partitioning,
)

TIME_LIMIT_S = 60.0


def random_generic_instance(seed: int) -> RoutingInstance:
    """A small generic instance; most break the triangle inequality in time, resource and cost."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    points = rng.uniform(0, 100, size=(n + 1, 2))
    distance = np.linalg.norm(points[:, None] - points[None, :], axis=2)
    metric = rng.random() < 0.25
    if metric:
        travel = distance.copy()
        resource = 0.2 * distance + rng.uniform(1, 5, size=n + 1)[None, :]
        cost = distance.copy()
    else:
        travel = 1.0 + distance * rng.uniform(0.2, 2.5, size=(n + 1, n + 1))
        shortcuts = rng.random((n + 1, n + 1)) < 0.2
        travel[shortcuts] = rng.uniform(1.0, 5.0, size=int(shortcuts.sum()))
        resource = rng.uniform(1, 25, size=(n + 1, n + 1))
        cost = rng.uniform(1, 60, size=(n + 1, n + 1))
    for a in (travel, resource, cost):
        np.fill_diagonal(a, 0.0)
    service = rng.uniform(0, 15, size=n + 1)
    service[0] = 0.0
    ready = rng.uniform(0, 80, size=n + 1) * (rng.random(n + 1) < 0.6)
    ready[0] = 0.0
    due = ready + rng.uniform(20, 200, size=n + 1)
    horizon = float(rng.uniform(120, 400))
    objective = "cost" if rng.random() < 0.35 else "lexicographic"
    max_vehicles = int(rng.integers(1, n + 1)) if rng.random() < 0.4 else None
    capacity = float(rng.uniform(20, 90))
    if objective == "cost":  # every customer must be served: mostly feasible, some not
        due += 100.0
        horizon += 100.0
        capacity *= 2.0
        max_vehicles = None if max_vehicles is None else max_vehicles + 1
    due[0] = horizon
    return RoutingInstance(
        name=f"generic-{seed}",
        travel_time=travel,
        cost=cost,
        resource=resource,
        capacity=capacity,
        ready=ready,
        due=due,
        service=service,
        horizon=horizon,
        objective=objective,
        max_vehicles=max_vehicles,
        fixed_vehicle_cost=float(rng.choice([0.0, rng.uniform(0, 100)])),
    )


UAV_REGIMES: list[dict[str, Any]] = [
    {"deadline_s": 90.0},
    {"battery_mah": 1200.0},
    {"deadline_s": 100.0, "battery_mah": 1500.0, "max_uavs": 2},
    {"deadline_s": 70.0, "max_uavs": 1},
]


def random_instance(seed: int) -> RoutingInstance:
    """Even seeds: generic (mostly non-metric); odd seeds: UAV-like, some as 'cost' instances."""
    if seed % 2 == 0:
        return random_generic_instance(seed)
    rng = np.random.default_rng(seed)
    inst = random_uav_instance(
        seed, int(rng.integers(3, 8)), **UAV_REGIMES[int(rng.integers(len(UAV_REGIMES)))]
    )
    if rng.random() < 0.3:
        inst = dataclasses.replace(inst, objective="cost", max_vehicles=None)
    return inst


def disagreements(inst: RoutingInstance, *, cg_proof: bool = False) -> list[str]:
    """What the routers get wrong on one instance (empty: all agree with the oracle).

    Every returned route set must be feasible and every level bound valid against the
    oracle's optimum; the arc MILP and set partitioning must prove the optimum (these
    instances are small). Column generation proves a level only when its LP bound meets
    the integer value, which an integrality gap prevents: unless ``cg_proof``, its
    values must agree only when it claims a proof.
    """
    try:
        served, vehicles, cost, _ = optimum(inst)
        expected: tuple[int, int, float] | None = (served, vehicles, cost)
    except ValueError:
        expected = None  # a 'cost' instance with no feasible route set
    results = {
        "milp": solve_arc_milp(inst, ArcMilpOptions(time_limit_s=TIME_LIMIT_S)),
        "sp": solve_set_partitioning(inst, SetPartitioningOptions(time_limit_s=TIME_LIMIT_S)),
        "cg": solve_column_generation(inst, ColumnGenerationOptions(time_limit_s=TIME_LIMIT_S)),
    }
    out = []
    for name, sol in results.items():
        value = evaluate_routes(inst, sol.routes)
        if expected is None:
            if sol.info.termination != "infeasible" or sol.info.has_solution:
                out.append(f"{name}: {sol.info.summary()} on an infeasible instance")
            continue
        if not value.feasible:
            out.append(f"{name}: infeasible routes {value.violations[:2]}")
        out += [f"{name}: {p}" for p in invalid_bounds(sol.info.details, expected)]
        must_prove = name != "cg" or cg_proof
        if must_prove and not sol.info.proven_optimal:
            out.append(f"{name}: not proven ({sol.info.summary()})")
        if not (must_prove or sol.info.proven_optimal):
            continue
        got = (value.served, value.vehicles, value.cost)
        same = got[0] == expected[0] and np.isclose(got[2], expected[2], rtol=1e-6, atol=1e-9)
        if inst.objective == "lexicographic":
            same = same and got[1] == expected[1]
        if not same:
            out.append(f"{name}: {got} against the optimum {expected}")
    return out


def invalid_bounds(details: dict[str, Any], expected: tuple[int, int, float]) -> list[str]:
    """Level bounds that cut off the optimum (a bound of a level holds given the earlier
    levels' values, so it is checked only where those equal the optimum's)."""
    levels = details.get("levels", {})
    out = []
    served = levels.get("served", {})
    if served.get("bound") is not None and served["bound"] < expected[0]:
        out.append(f"served bound {served['bound']} below the optimum {expected[0]}")
    vehicles = levels.get("vehicles", {})
    bound = vehicles.get("bound")
    if served.get("value") in (None, expected[0]) and bound is not None and bound > expected[1]:
        out.append(f"vehicles bound {vehicles['bound']} above the optimum {expected[1]}")
    cost = levels.get("cost", {})
    earlier = vehicles.get("value") in (None, expected[1]) and served.get("value") in (
        None,
        expected[0],
    )
    bound = cost.get("bound")
    if earlier and bound is not None and bound > expected[2] * (1 + 1e-6) + 1e-9:
        out.append(f"cost bound {bound} above the optimum {expected[2]}")
    for name, level in levels.items():
        if level.get("proven") and level.get("bound") is None and level.get("value") is None:
            out.append(f"level {name} proven without a value")
    return out


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(20))
def test_exact_routers_agree_with_exhaustive_search(seed: int) -> None:
    inst = random_instance(seed)
    assert disagreements(inst) == []


def _tally(count: int, first: int) -> None:
    """Solve seeds first.. first + count - 1; print each disagreement and the tally."""
    from collections import Counter

    tally: Counter[str] = Counter()
    for seed in range(first, first + count):
        inst = random_instance(seed)
        tally["generic" if inst.name.startswith("generic") else "uav"] += 1
        tally[f"objective {inst.objective}"] += 1
        tally["fleet limit" if inst.max_vehicles is not None else "no fleet limit"] += 1
        try:
            optimum(inst)
        except ValueError:
            tally["infeasible"] += 1
        cg = solve_column_generation(inst, ColumnGenerationOptions(time_limit_s=TIME_LIMIT_S))
        tally["cg proven"] += cg.info.proven_optimal
        problems = disagreements(inst)
        tally["with a disagreement"] += bool(problems)
        for problem in problems:
            print(
                f"seed {seed} ({inst.name}, {inst.objective}, fleet {inst.max_vehicles}): {problem}"
            )
    print(
        f"{count} instances (seeds {first}..{first + count - 1}): "
        + ", ".join(f"{k} {v}" for k, v in sorted(tally.items()))
    )


if __name__ == "__main__":
    _tally(
        int(sys.argv[1]) if len(sys.argv) > 1 else 200, int(sys.argv[2]) if len(sys.argv) > 2 else 0
    )
