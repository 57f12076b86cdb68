"""The routing oracle's least-energy speeds (its own hull rule) against scipy's SLSQP on
the convex program of formulations/speed.md, and its optimum on speed instances against
set partitioning, the one router that prices least-energy speeds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

from milp_uav.problems.uav import uav_routing_instance
from milp_uav.scenario import Scenario
from milp_uav.testing.oracle import (
    check_route,
    free_speed,
    least_flight_energy,
    power_curve_w,
    routing_optimum,
)

ROTOR = Scenario().rotor
CONSTANTS = (
    ROTOR.blade_profile_power_w,
    ROTOR.tip_speed_mps,
    ROTOR.induced_power_w,
    ROTOR.mean_induced_velocity_mps,
    0.5
    * ROTOR.fuselage_drag_ratio
    * ROTOR.air_density_kgpm3
    * ROTOR.rotor_solidity
    * ROTOR.rotor_disc_area_m2,
)


def slsqp_energy(d: np.ndarray, available: np.ndarray, v_min: float, v_max: float) -> float:
    """min sum t_l P(d_l / t_l) over leg times t_l in [d / v_max, d / v_min] with prefix sums
    within ``available`` (legs of length 0 drop out), from two starts."""
    moving = d > 0
    dm = d[moving]
    rows = np.cumsum(moving) - 1
    power = np.vectorize(lambda v: power_curve_w(float(v), CONSTANTS))

    def energy(t: np.ndarray) -> float:
        return float(np.sum(t * power(dm / t)))

    cons = [
        {"type": "ineq", "fun": lambda t, i=i, k=k: available[i] - np.sum(t[: k + 1])}
        for i, k in enumerate(rows)
        if k >= 0
    ]
    lo, hi = dm / v_max, dm / v_min
    best = np.inf
    for x0 in (lo, np.clip(dm / 18.0, lo, hi)):
        res = minimize(
            energy,
            x0,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=cons,
            options={"ftol": 1e-13, "maxiter": 1000},
        )
        if all(c["fun"](res.x) >= -1e-6 for c in cons):
            best = min(best, float(res.fun))
    return best


def test_free_speed_is_the_least_energy_per_metre() -> None:
    """Within the box it beats every speed of a fine grid; clipped to the box otherwise."""
    v = free_speed(CONSTANTS, 5.0, 30.0)
    grid = np.linspace(5.0, 30.0, 25_001)
    per_m = [power_curve_w(float(s), CONSTANTS) / s for s in grid]
    assert 17.0 < v < 20.0
    assert power_curve_w(v, CONSTANTS) / v <= min(per_m) + 1e-12
    assert free_speed(CONSTANTS, 20.0, 30.0) == 20.0
    assert free_speed(CONSTANTS, 5.0, 12.0) == 12.0


@pytest.mark.parametrize("seed", range(30))
def test_hull_rule_matches_slsqp(seed: int) -> None:
    rng = np.random.default_rng([7, seed])
    legs = int(rng.integers(1, 7))
    d = rng.uniform(50.0, 2500.0, legs)
    if seed % 5 == 0:
        d[rng.integers(legs)] = 0.0  # a stop at the previous one
    v_min = float(rng.uniform(5.0, 15.0))
    v_max = float(rng.uniform(20.0, 40.0))
    fastest = np.cumsum(d / v_max)
    available = fastest + np.cumsum(rng.uniform(0.0, 120.0, legs)) * rng.uniform(0.0, 1.5)
    v_free = free_speed(CONSTANTS, v_min, v_max)
    mine = least_flight_energy(d, available, CONSTANTS, v_free, v_max)
    reference = slsqp_energy(d, available, v_min, v_max)
    assert mine == pytest.approx(reference, rel=1e-6)
    at_free = float(d.sum()) * power_curve_w(v_free, CONSTANTS) / v_free
    assert (
        at_free - 1e-6
        <= mine
        <= float(sum(x * power_curve_w(v_max, CONSTANTS) / v_max for x in d)) + 1e-6
    )


def speed_instance(seed: int, deadline: float) -> object:
    rng = np.random.default_rng([11, seed])
    sc = Scenario().replace(
        speed_profile="optimal",
        **{
            "mission.deadline_s": deadline,
            "uav.min_speed_mps": float(rng.uniform(5.0, 15.0)),
            "uav.max_speed_mps": 30.0,
            "uav.battery_mah": float(rng.uniform(300.0, 1500.0)),
        },
    )
    chs = np.asarray(sc.field.dock) + rng.uniform(-700.0, 700.0, (5, 2))
    return uav_routing_instance(sc, chs)


@pytest.mark.parametrize("seed", range(4))
def test_oracle_route_costs_agree_with_the_package(seed: int) -> None:
    """Every feasible order of up to 3 CHs: the same energy as the package's evaluation."""
    from milp_uav.problems.routing import evaluate_route

    inst = speed_instance(seed, 60.0 + 20.0 * seed)
    checked = sped_up = 0
    for k in range(1, 4):
        for r in itertools.permutations(range(1, 6), k):
            mine, theirs = check_route(inst, r), evaluate_route(inst, r)  # type: ignore[arg-type]
            assert bool(mine.problems) == bool(theirs.violations), (r, mine, theirs)
            if not mine.problems:
                checked += 1
                assert mine.cost == pytest.approx(theirs.cost, rel=1e-9)
                nodes = (0, *r, 0)
                at_free = sum(float(inst.cost[i, j]) for i, j in itertools.pairwise(nodes))  # type: ignore[attr-defined]
                sped_up += mine.cost > at_free + 1.0  # a deadline makes some leg faster
    assert checked > 0 and sped_up > 0


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(3))
def test_oracle_optimum_matches_set_partitioning(seed: int) -> None:
    from milp_uav.routing import route

    inst = speed_instance(seed, 50.0 + 25.0 * seed)
    opt = routing_optimum(inst)  # type: ignore[arg-type]
    sp = route(inst, "sp", time_limit_s=20.0)  # type: ignore[arg-type]
    assert (sp.value.served, sp.value.vehicles) == (opt.served, opt.vehicles)
    assert sp.value.cost == pytest.approx(opt.cost, rel=1e-6)


def test_judge_holds_speed_runs_to_the_speed_optimum() -> None:
    """On a speed instance: the oracle's routes priced at their speeds pass for 'sp'; the
    same value at the matrices' sum is misreported; a re-timed router's proof, bound or
    level bounds are flagged."""
    from milp_uav.result import SolutionStatus, SolveInfo, Termination
    from milp_uav.testing.harness import Judge, judge_routing_run
    from milp_uav.testing.instances import make_case
    from milp_uav.testing.oracle import check_route_set

    inst = speed_instance(1, 80.0)
    oracle = routing_optimum(inst)  # type: ignore[arg-type]
    case = make_case("uav", 0)
    v = check_route_set(inst, oracle.routes)  # type: ignore[arg-type]
    at_free = sum(
        float(inst.cost[i, j])  # type: ignore[attr-defined]
        for r in oracle.routes
        for i, j in itertools.pairwise((0, *r, 0))
    )
    assert v.cost > at_free + 1.0  # the deadlines make some legs faster than the free speed

    def verdict(method: str, reported: tuple[int, int, float], info: SolveInfo) -> set[str]:
        judge = Judge(case)
        judge_routing_run(judge, inst, method, oracle.routes, reported, info, oracle)  # type: ignore[arg-type]
        return {f.check for f in judge.failures}

    key = (v.served, v.vehicles, v.cost)
    proven = SolveInfo(
        "planted", Termination.OPTIMAL, SolutionStatus.OPTIMAL, v.cost, best_bound=v.cost
    )
    feasible = SolveInfo("planted", Termination.COMPLETED, SolutionStatus.FEASIBLE, v.cost)
    assert verdict("kmeans+sp", key, proven) == set()
    assert verdict("tabu", key, feasible) == set()
    assert verdict("tabu", key, proven) == {"re-timed claim"}
    with_levels = SolveInfo(
        "planted",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE,
        v.cost,
        details={"levels": {"served": {"value": v.served, "bound": v.served}}},
    )
    assert verdict("milp", key, with_levels) == {"re-timed claim"}
    low = SolveInfo("planted", Termination.COMPLETED, SolutionStatus.FEASIBLE, at_free)
    assert "misreported" in verdict("sp", (v.served, v.vehicles, at_free), low)
