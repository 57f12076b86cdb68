"""The arc-based MILP (P4) against exhaustive search on small random UAV instances, and on
hand-checkable cases."""

from __future__ import annotations

import numpy as np
import pytest
from routing_bruteforce import optimum
from uav_instances import REGIMES, random_uav_instance

from milp_uav.problems.routing import evaluate_routes, unreachable_customers
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing.exact import ArcMilpOptions, solve_arc_milp
from milp_uav.scenario import Scenario


@pytest.mark.solver
@pytest.mark.parametrize("regime", range(len(REGIMES)))
@pytest.mark.parametrize("seed", range(4))
def test_milp_equals_exhaustive_search(seed: int, regime: int) -> None:
    n = 3 + (seed + regime) % 5  # 3 to 7 CHs
    inst = random_uav_instance(100 * regime + seed, n, **REGIMES[regime])
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_arc_milp(inst, ArcMilpOptions(time_limit_s=60))
    assert sol.info.proven_optimal, sol.info.summary()
    assert sol.value.feasible
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)
    assert sol.info.objective == pytest.approx(cost, rel=1e-7)


@pytest.mark.solver
def test_two_chs_on_opposite_sides_need_two_uavs() -> None:
    """2 km west and 2 km east of the dock: the first collection ends at 66.7 + 4.2 s, the
    second would end at 70.9 + 133.3 + 4.2 = 208.4 s, past the 140 s deadline."""
    sc = Scenario()
    inst = uav_routing_instance(sc, np.array([[500.0, 2500.0], [4500.0, 2500.0]]))
    assert unreachable_customers(inst) == {}
    sol = solve_arc_milp(inst)
    assert sol.value.vehicles == 2 and sol.value.served == 2
    expected = 2 * (356.28865091975035 * 4000 / 30 + 168.49 * 4.2)
    assert sol.value.cost == pytest.approx(expected, rel=1e-9)


@pytest.mark.solver
def test_unreachable_ch_is_left_out_with_its_reason() -> None:
    sc = Scenario().replace(deadline_s=60.0)
    # 2 km from the dock: 66.7 s of flight alone, past the 60 s deadline
    inst = uav_routing_instance(sc, np.array([[4500.0, 2500.0], [2600.0, 2500.0]]))
    assert unreachable_customers(inst) == {1: "deadline: cannot be reached in time"}
    sol = solve_arc_milp(inst)
    assert sol.routes == ((2,),) and sol.info.proven_optimal


@pytest.mark.solver
def test_fleet_limit_serves_fewer_chs() -> None:
    inst = random_uav_instance(7, 6, deadline_s=80.0, max_uavs=1)
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_arc_milp(inst)
    assert sol.value.vehicles <= 1
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)


@pytest.mark.solver
def test_time_limit_returns_a_solution_with_an_open_gap() -> None:
    inst = random_uav_instance(3, 30)
    sol = solve_arc_milp(inst, ArcMilpOptions(time_limit_s=2.0))
    assert sol.info.termination in ("time_limit", "optimal")
    if sol.info.termination == "time_limit":
        assert sol.info.details["gap_level"] in ("vehicles", "cost")
        assert sol.info.gap is not None and sol.info.gap > 0
    assert evaluate_routes(inst, sol.routes).feasible


@pytest.mark.solver
def test_battery_too_small_for_any_ch_gives_an_empty_valid_solution() -> None:
    inst = random_uav_instance(1, 4, battery_mah=50.0)
    assert len(unreachable_customers(inst)) == 4
    sol = solve_arc_milp(inst)
    assert sol.routes == () and sol.value.feasible and sol.info.proven_optimal


def random_field_instance(seed: int):  # type: ignore[no-untyped-def]
    """The routing instance of a random small field (20-60 sensors on 1.5-2.5 km squares,
    central or random dock, deadline 40-140 s, battery 400-3500 mAh, mission 120-240 s),
    clustered by Algorithm 1, as 'milp-uav run --set ...' would build it."""
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import instance_from_clustering

    rng = np.random.default_rng(seed)
    side = float(rng.uniform(1500, 2500))
    sets = [
        f"seed={seed}",
        f"field.n_sensors={int(rng.integers(20, 61))}",
        f"field.width_m={side}",
        f"field.height_m={side}",
        f"mission.deadline_s={float(rng.uniform(40, 140))}",
        f"uav.battery_mah={float(rng.uniform(400, 3500))}",
        f"mission.mission_time_s={float(rng.uniform(120, 240))}",
    ]
    if rng.random() < 0.5:
        sets += [f"field.dock_x_m={rng.uniform(0, side)}", f"field.dock_y_m={rng.uniform(0, side)}"]
    sc = Scenario.default().with_overrides(sets)
    return instance_from_clustering(sc, cluster(sc, generate_field(sc), "algo1"))


def smallest_coefficient(inst, **levels: object) -> float:  # type: ignore[no-untyped-def]
    from milp_uav.models.p4_arc import build_p4_arc_model
    from milp_uav.solve import compile_model

    out = np.inf
    for objective in ("served", "fleet", "total_cost"):
        model = build_p4_arc_model(inst, objective=objective, **levels)  # type: ignore[arg-type]
        data = compile_model(model).matrix.data
        out = min(out, float(np.abs(data).min(initial=np.inf)))
    return out


@pytest.mark.solver
def test_a_ch_on_the_dock_leaves_no_round_off_coefficient() -> None:
    """A CH 1e-10 m from the dock: t_0j ~ 3e-12 s and the return's energy ~ 1e-9 J would
    enter the fleet rows; HiGHS drops such entries with a warning the old code took for a
    refusal (RuntimeError). No coefficient below 1e-9 may reach the matrix."""
    sc = Scenario()
    x, y = sc.field.dock
    chs = np.array([[x + 1e-10, y], [x + 600.0, y], [x, y + 600.0]])
    inst = uav_routing_instance(sc, chs)
    assert smallest_coefficient(inst, min_served=1) >= 1e-9
    served, vehicles, cost, _ = optimum(inst)
    sol = solve_arc_milp(inst)
    assert sol.info.proven_optimal and (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)


@pytest.mark.solver
@pytest.mark.parametrize("seed", [0, 4, 7])
def test_random_small_fields_compile_cleanly_and_solve(seed: int) -> None:
    """Seeds on which 'milp-uav run --router milp' raised 'HiGHS refused the model' (each
    has a CH within 1e-7 m of the dock)."""
    from milp_uav.routing.set_partitioning import solve_set_partitioning

    inst = random_field_instance(seed)
    assert smallest_coefficient(inst, min_served=1) >= 1e-9
    sol = solve_arc_milp(inst, ArcMilpOptions(time_limit_s=30))
    assert sol.value.feasible
    reference = solve_set_partitioning(inst)
    assert reference.info.proven_optimal
    if sol.info.proven_optimal:
        assert (sol.value.served, sol.value.vehicles) == (
            reference.value.served,
            reference.value.vehicles,
        )
        assert sol.value.cost == pytest.approx(reference.value.cost, rel=1e-7)
    else:
        assert not sol.lex.better_than(reference.lex)
