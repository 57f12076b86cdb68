"""Least-energy speeds (formulations/speed.md) against a generic NLP solver, and in P4.

The oracle shares no code with the package: its own power curve (eq. 13 written out),
leg times as variables, and scipy's SLSQP on the convex program of the formulation.
The exact router's optimum over tiny UAV instances is compared with a brute force over
every order of every subset, each order's energy from that oracle.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from milp_uav.errors import ScenarioError
from milp_uav.physics.speed import PowerCurve, SpeedModel, speed_model
from milp_uav.problems.routing import evaluate_route, evaluate_routes
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing import route
from milp_uav.scenario import Scenario

OPTIMAL = Scenario().replace(speed_profile="optimal")


def oracle_power(v: np.ndarray, sc: Scenario) -> np.ndarray:
    r = sc.rotor
    induced = np.sqrt(
        np.sqrt(1 + v**4 / (4 * r.mean_induced_velocity_mps**4))
        - v**2 / (2 * r.mean_induced_velocity_mps**2)
    )
    drag = r.fuselage_drag_ratio * r.air_density_kgpm3 * r.rotor_solidity * r.rotor_disc_area_m2
    return (
        r.blade_profile_power_w * (1 + 3 * v**2 / r.tip_speed_mps**2)
        + r.induced_power_w * induced
        + drag * v**3 / 2
    )


def oracle_flight_energy(
    d: np.ndarray, available: np.ndarray, sc: Scenario
) -> tuple[float, np.ndarray] | None:
    """min sum_l t_l P(d_l / t_l) over the leg times: prefix sums within ``available``,
    speeds within [v_min, v_max]; None when v_max misses a row. Legs of length 0 drop out."""
    lo_v, hi_v = sc.uav.min_speed_mps, sc.uav.max_speed_mps
    if np.any(np.cumsum(d / hi_v) > available + 1e-9):
        return None
    moving = d > 0
    dm = d[moving]
    if dm.size == 0:
        return 0.0, d / hi_v
    rows = np.cumsum(moving) - 1  # each row's last moving leg

    def energy(t: np.ndarray) -> float:
        return float(np.sum(t * oracle_power(dm / t, sc)))

    cons = [
        {"type": "ineq", "fun": lambda t, i=i, k=k: available[i] - np.sum(t[: k + 1])}
        for i, k in enumerate(rows)
        if k >= 0
    ]
    bounds = [(x / hi_v, x / lo_v) for x in dm]
    best = None
    for start in (np.array([b[0] for b in bounds]), np.array([x / 18.0 for x in dm])):
        x0 = np.clip(start, [b[0] for b in bounds], [b[1] for b in bounds])
        res = minimize(
            energy,
            x0,
            method="SLSQP",
            bounds=bounds,
            constraints=cons,
            options={"ftol": 1e-13, "maxiter": 1000},
        )
        feasible = all(c["fun"](res.x) >= -1e-6 for c in cons)
        if feasible and (best is None or res.fun < best.fun):
            best = res
    assert best is not None
    t = np.zeros_like(d)
    t[moving] = best.x
    return float(best.fun), t


@pytest.mark.parametrize("seed", range(40))
def test_the_block_rule_matches_a_generic_solver(seed: int) -> None:
    rng = np.random.default_rng(seed)
    legs = int(rng.integers(1, 7))
    d = rng.uniform(50, 2500, legs)
    if seed % 5 == 0:
        d[rng.integers(legs)] = 0.0  # a hover point at the previous one
    fastest = np.cumsum(d / 30.0)
    available = fastest + np.cumsum(rng.uniform(0, 120, legs)) * rng.uniform(0, 1.5)
    model = speed_model(OPTIMAL)
    assert model is not None
    v = model.least_energy_speeds(d, available)
    mine = model.flight_energy_j(d, v)
    got = oracle_flight_energy(d, available, OPTIMAL)
    assert got is not None
    theirs, _ = got
    assert mine == pytest.approx(theirs, rel=1e-6, abs=1e-6)
    moving = d > 0
    assert np.all(np.cumsum(np.where(moving, d / v, 0.0)) <= available + 1e-9)
    assert np.all(v <= 30.0 + 1e-9) and np.all(v >= OPTIMAL.uav.min_speed_mps - 1e-9)
    assert np.all(np.diff(v[moving]) <= 1e-9)  # blocks slow down along the route


def test_a_row_missed_at_the_maximum_speed_is_refused() -> None:
    model = speed_model(OPTIMAL)
    assert model is not None
    with pytest.raises(ValueError, match="deadlines"):
        model.least_energy_speeds(np.array([3000.0, 10.0]), np.array([99.0, 200.0]))


def test_the_free_speed_minimises_energy_per_metre() -> None:
    model = speed_model(OPTIMAL)
    assert model is not None
    grid = np.linspace(OPTIMAL.uav.min_speed_mps, 30.0, 20001)
    per_metre = oracle_power(grid, OPTIMAL) / grid
    assert model.free_speed_mps == pytest.approx(grid[np.argmin(per_metre)], abs=2e-3)
    slow = OPTIMAL.replace(max_speed_mps=15.0, speed_mps=15.0)
    assert speed_model(slow).free_speed_mps == pytest.approx(15.0)  # type: ignore[union-attr]


def test_a_floor_where_the_power_curve_is_concave_is_refused() -> None:
    curve = PowerCurve.of(OPTIMAL.rotor)
    inflection = curve.convex_from_mps(30.0)
    second = np.diff(oracle_power(np.linspace(0, 30, 3001), OPTIMAL), 2)
    assert 3.5 < inflection < 4.5 and np.all(second[int(inflection * 100) + 1 :] > -1e-9)
    with pytest.raises(ScenarioError, match=r"uav\.min_speed_mps.*concave"):
        SpeedModel(curve, 3.0, 30.0)
    with pytest.raises(ScenarioError, match=r"uav\.min_speed_mps"):
        Scenario().replace(speed_profile="optimal", min_speed_mps=31.0)


@pytest.mark.parametrize("key", ["hover_radius_m", "safety_distance_m"])
def test_optimal_speeds_with_hover_range_or_separation_are_refused(key: str) -> None:
    with pytest.raises(ScenarioError, match=rf"uav\.{key}"):
        Scenario().replace(speed_profile="optimal", **{key: 100.0})


def _oracle_route(inst, sc: Scenario, order: tuple[int, ...]) -> float | None:  # type: ignore[no-untyped-def]
    """Energy of one order at its least-energy speeds, from positions alone; None if infeasible."""
    points = inst.coordinates
    nodes = (0, *order, 0)
    d = np.array([np.linalg.norm(points[a] - points[b]) for a, b in itertools.pairwise(nodes)])
    service = inst.service  # collection times: physics, not the solver
    available = []
    collected = 0.0
    for j in order:
        available.append(sc.mission.deadline_s - service[j] - collected)
        collected += service[j]
    available.append(sc.mission.mission_time_s - collected)
    got = oracle_flight_energy(d, np.array(available), sc)
    if got is None:
        return None
    hover = (sc.rotor.blade_profile_power_w + sc.rotor.induced_power_w) * collected
    energy = got[0] + hover
    return energy if energy <= sc.uav.usable_energy_j + 1e-6 else None


def _oracle_optimum(inst, sc: Scenario) -> tuple[int, int, float]:  # type: ignore[no-untyped-def]
    n = inst.n_nodes - 1
    best: dict[int, float] = {}
    for size in range(1, n + 1):
        for subset in itertools.combinations(range(1, n + 1), size):
            costs = [_oracle_route(inst, sc, order) for order in itertools.permutations(subset)]
            found = [c for c in costs if c is not None]
            if found:
                best[sum(1 << (j - 1) for j in subset)] = min(found)
    cover: dict[int, dict[int, float]] = {0: {0: 0.0}}
    for mask in range(1, 1 << n):
        out: dict[int, float] = {}
        low = mask & -mask
        sub = mask
        while sub:
            if sub & low and sub in best:
                for v, c in cover.get(mask ^ sub, {}).items():
                    if c + best[sub] < out.get(v + 1, math.inf):
                        out[v + 1] = c + best[sub]
            sub = (sub - 1) & mask
        if out:
            cover[mask] = out
    served, vehicles, cost = max(
        (bin(m).count("1"), -v, -c) for m, vs in cover.items() for v, c in vs.items()
    )
    return served, -vehicles, -cost


@pytest.mark.parametrize("seed", range(8))
def test_set_partitioning_is_exact_with_least_energy_speeds(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    sc = OPTIMAL.replace(
        deadline_s=float(rng.uniform(70, 140)),
        mission_time_s=240.0,
        battery_mah=float(rng.choice([900.0, 1400.0, 3500.0])),
    )
    n = int(rng.integers(3, 6))
    inst = uav_routing_instance(sc, rng.uniform(1000, 4000, size=(n, 2)))
    want = _oracle_optimum(inst, sc)
    for router in ("sp", "exact"):
        sol = route(inst, router, time_limit_s=30.0)
        assert sol.value.feasible and sol.info.proven_optimal
        assert (sol.value.served, sol.value.vehicles) == want[:2]
        assert sol.value.cost == pytest.approx(want[2], rel=1e-6)
        assert sol.info.objective == pytest.approx(want[2], rel=1e-6)


def test_routes_feasible_only_at_least_energy_speeds_are_used() -> None:
    # a battery between one CH's least energy and its energy at v_max: only speed
    # optimisation can serve it
    sc = OPTIMAL.replace(deadline_s=200.0, mission_time_s=400.0)
    chs = np.array([[2500.0, 4400.0]])
    fixed = uav_routing_instance(sc.replace(speed_profile="fixed"), chs)
    free = uav_routing_instance(sc, chs)
    at_vmax = evaluate_route(fixed, (1,)).resource_used
    least = evaluate_route(free.with_free_speeds(), (1,)).resource_used
    battery_mah = (least + at_vmax) / 2 / (3.6 * sc.uav.battery_voltage_v)
    sc = sc.replace(battery_mah=battery_mah)
    inst = uav_routing_instance(sc, chs)
    assert not evaluate_route(inst.at_fixed_speed(), (1,)).feasible
    sol = route(inst, "exact", time_limit_s=10.0)
    assert sol.routes == ((1,),) and sol.info.proven_optimal
    # the restriction serves nobody; the re-timed router gives the CH a route of its own
    tabu = route(inst, "tabu", time_limit_s=1.0)
    assert tabu.routes == ((1,),) and tabu.info.details["lone_routes_added"] == 1
    assert not tabu.info.proven_optimal and tabu.info.best_bound is None
    fleet = dataclasses.replace(inst, max_vehicles=1)
    assert route(fleet, "tabu", time_limit_s=1.0).routes == ((1,),)


@pytest.mark.parametrize("router", ["tabu", "bpc"])
def test_other_routers_are_re_timed_and_never_claim_a_proof(router: str) -> None:
    rng = np.random.default_rng(7)
    inst = uav_routing_instance(OPTIMAL, rng.uniform(0, 5000, size=(9, 2)))
    sol = route(inst, router, time_limit_s=5.0)
    fixed = evaluate_routes(inst.at_fixed_speed(), sol.routes)
    assert sol.value.feasible and sol.value.cost <= fixed.cost
    assert not sol.info.proven_optimal and sol.info.best_bound is None
    assert sol.info.details["speeds"] == "re-timed"
    exact = route(inst, "exact", time_limit_s=30.0)
    assert exact.lex <= sol.lex


@pytest.mark.parametrize("router", ["milp", "bpc"])
def test_re_timed_records_keep_the_restrictions_levels_apart(router: str) -> None:
    """An exact router's levels bound the fixed-speed restriction, not the speed model (with
    speeds it may serve more CHs at less energy): they move under details["fixed_speed"]."""
    from milp_uav.routing.lexicographic import levels_of

    rng = np.random.default_rng(3)
    sc = OPTIMAL.replace(deadline_s=120.0, mission_time_s=240.0, battery_mah=900.0)
    inst = uav_routing_instance(sc, rng.uniform(1000, 4000, size=(4, 2)))
    sol = route(inst, router, time_limit_s=10.0)
    assert levels_of(sol.info) == [] and "gap_level" not in sol.info.details
    fixed = sol.info.details["fixed_speed"]
    assert fixed["levels"]["cost"]["bound"] == pytest.approx(fixed["best_bound"])
    assert sol.info.best_bound is None and sol.value.cost < fixed["levels"]["cost"]["value"]


@pytest.mark.parametrize("router", ["milp", "bpc", "tabu"])
def test_re_timed_routers_never_claim_infeasible_what_speeds_serve(router: str) -> None:
    """A 'cost' instance whose one CH the battery reaches only below v_max: the fixed-speed
    restriction is infeasible, which proves nothing with speeds ('exact' serves it)."""
    from milp_uav.result import Termination

    sc = OPTIMAL.replace(deadline_s=200.0, mission_time_s=400.0)
    chs = np.array([[2500.0, 4400.0]])
    at_vmax = evaluate_route(uav_routing_instance(sc.replace(speed_profile="fixed"), chs), (1,))
    least = evaluate_route(uav_routing_instance(sc, chs).with_free_speeds(), (1,))
    mah = (least.resource_used + at_vmax.resource_used) / 2 / (3.6 * sc.uav.battery_voltage_v)
    inst = dataclasses.replace(
        uav_routing_instance(sc.replace(battery_mah=mah), chs), objective="cost"
    )
    sol = route(inst, router, time_limit_s=10.0)
    assert sol.info.termination is not Termination.INFEASIBLE
    assert sol.info.details["fixed_speed"]["termination"] in ("infeasible", "completed")
    exact = route(inst, "exact", time_limit_s=10.0)
    assert exact.routes == ((1,),) and exact.info.proven_optimal


def test_the_speed_enumeration_keeps_its_time_budget() -> None:
    """Pricing the closed labels at their speeds is the costly part: it counts against the
    budget (it once ran for half a minute after a 4 s budget had run out)."""
    import time

    from milp_uav.routing.enumerate import EnumerationBudget, enumerate_routes

    rng = np.random.default_rng(5)
    sc = OPTIMAL.replace(deadline_s=200.0, mission_time_s=400.0, battery_mah=6000.0)
    chs = np.asarray(sc.field.dock) + rng.uniform(-500.0, 500.0, size=(16, 2))
    inst = uav_routing_instance(sc, chs)
    start = time.perf_counter()
    got = enumerate_routes(inst, EnumerationBudget(max_seconds=0.5))
    seconds = time.perf_counter() - start
    assert not got.complete and "time budget" in got.stop_reason
    assert len(got.routes) > 0 and seconds < 3.0
