"""The joint model of small fields against brute force, the checker and the loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import COLLECT_S, FLY_W, HOVER_W

from milp_uav.check import check_solution
from milp_uav.clustering import cluster
from milp_uav.field import SensorField, generate_field
from milp_uav.improve import improve_plan
from milp_uav.joint import candidate_sites, joint_document, joint_optimum
from milp_uav.objective import LexValue
from milp_uav.problems.routing import evaluate_route
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver


def _tiny(seed: int, n: int = 8) -> Scenario:
    return Scenario().replace(
        n_sensors=n,
        width_m=800.0,
        height_m=800.0,
        seed=seed,
        capacity=3,
        **{"cluster.range_m": 200.0, "mission.deadline_s": 30.0},
    )


def test_the_tiny_instance_of_the_formulation_by_hand() -> None:
    """Two sensors 300 m apart: one visit of their midpoint serves both."""
    sc = _tiny(1).replace(n_sensors=2, capacity=2)
    dock = sc.field.dock
    sensors = np.array([[dock[0] + 100.0, dock[1] + 250.0], [dock[0] + 400.0, dock[1] + 250.0]])
    field = SensorField(sensors, sc.field.width_m, sc.field.height_m, dock)
    middle = sensors.mean(axis=0)
    plan = joint_optimum(sc, field, np.vstack([sensors, middle]))
    assert plan.proven and plan.uavs == 1
    np.testing.assert_allclose(plan.clustering.ch_positions, [middle])
    leg = float(np.linalg.norm(middle - np.asarray(dock))) / sc.uav.speed_mps
    assert plan.energy_j == pytest.approx(2 * leg * FLY_W + COLLECT_S * HOVER_W, rel=1e-6)


def _set_partitions(items: list[int]):  # type: ignore[no-untyped-def]
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for part in _set_partitions(rest):
        for k in range(len(part)):
            yield [*part[:k], [first, *part[k]], *part[k + 1 :]]
        yield [[first], *part]


def _brute_force(sc: Scenario, field: SensorField, sites: np.ndarray) -> LexValue | None:
    """Every subset of sites that can serve every sensor (a valid assignment), every
    partition of it into routes, every order: the best (UAVs, energy)."""
    sensors = np.asarray(field.sensors)
    near = np.linalg.norm(sensors[:, None] - sites[None], axis=2) <= sc.cluster.range_m
    instance = uav_routing_instance(sc, sites)
    best: LexValue | None = None
    for size in range(1, len(sites) + 1):
        for subset in itertools.combinations(range(len(sites)), size):
            if not _assignable(near, list(subset), sc.cluster.capacity):
                continue
            for part in _set_partitions(list(subset)):
                energy = 0.0
                for block in part:
                    costs = [
                        ev.cost
                        for order in itertools.permutations(block)
                        if (ev := evaluate_route(instance, tuple(j + 1 for j in order))).feasible
                    ]
                    if not costs:
                        break
                    energy += min(costs)
                else:
                    value = LexValue.of(0, len(part), energy)
                    best = value if best is None or value.better_than(best) else best
    return best


def _assignable(near: np.ndarray, subset: list[int], capacity: int) -> bool:
    """Some assignment of every sensor to a site of ``subset`` in range, each site with
    1..capacity sensors."""
    options = [[j for j in subset if near[i, j]] for i in range(len(near))]
    for choice in itertools.product(*options):
        counts = np.bincount(np.array(choice, dtype=int), minlength=near.shape[1])[subset]
        if np.all(counts >= 1) and np.all(counts <= capacity):
            return True
    return False


@pytest.mark.parametrize(
    ("seed", "n", "step"), [(1, 4, 400.0), (2, 4, 400.0), (3, 4, 400.0), (2, 5, 300.0)]
)
def test_the_joint_model_matches_a_brute_force_on_tiny_fields(
    seed: int, n: int, step: float
) -> None:
    sc = _tiny(seed, n=n)
    field = generate_field(sc)
    sites = candidate_sites(sc, field, grid_step_m=step)
    assert 6 <= len(sites) <= 10  # a choice to make, and the brute force stays small
    plan = joint_optimum(sc, field, sites)
    best = _brute_force(sc, field, sites)
    assert best is not None and plan.proven
    assert plan.uavs == best.uavs
    assert plan.energy_j == pytest.approx(best.energy_j, rel=1e-9)
    assert check_solution(joint_document(sc, field, plan)) == []


@pytest.mark.parametrize(
    "seed", [1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow)]
)
def test_the_loop_is_never_better_than_the_joint_optimum_over_its_own_sites(seed: int) -> None:
    sc = _tiny(seed)
    field = generate_field(sc)
    start = cluster(sc, field, "algo1-short")
    loop = improve_plan(sc, field, start, "exact")
    # the loop serves every sensor here (regrouping can change the number of CHs)
    assert loop.best.served == loop.clustering.n_chs
    assert np.all(loop.clustering.assignment >= 0)
    extra = np.vstack([start.ch_positions, loop.clustering.ch_positions])
    plan = joint_optimum(sc, field, candidate_sites(sc, field, 200.0, extra))
    assert plan.proven
    assert check_solution(joint_document(sc, field, plan)) == []
    joint = LexValue.of(0, plan.uavs, plan.energy_j)
    assert not LexValue.of(0, loop.best.uavs, loop.best.energy_j).better_than(joint)
    assert plan.clustering.info.details["sites"] == plan.candidate_sites
