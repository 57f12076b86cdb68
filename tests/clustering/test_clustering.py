"""P2 methods: Algorithm 1 as the paper writes it, its baselines, and the exact MILP.

Every clustering goes through the independent checker."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from milp_uav.check import check_solution
from milp_uav.clustering import CLUSTERING_METHODS, cluster
from milp_uav.clustering.algorithm1 import capacitated_nearest_assignment
from milp_uav.clustering.exact import (
    ExactClusteringOptions,
    assignment_instance,
    grid_sites,
    solve_assignment,
)
from milp_uav.clustering.relocation import move_towards_dock
from milp_uav.field import SensorField, generate_field
from milp_uav.pipeline import clustering_document
from milp_uav.problems.clustering import UNASSIGNED
from milp_uav.scenario import Scenario

SMALL = Scenario().replace(
    n_sensors=150, width_m=1500.0, height_m=1500.0, capacity=25, range_m=300.0, seed=3
)


@pytest.fixture(scope="module")
def small_field() -> SensorField:
    return generate_field(SMALL)


def test_nearest_assignment_equals_the_papers_sequential_loop() -> None:
    """Lines 10-20 of Algorithm 1, run literally sensor by sensor, give the same result."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        sensors = rng.uniform(0, 1000, size=(60, 2))
        centres = rng.uniform(0, 1000, size=(5, 2))
        fast = capacitated_nearest_assignment(sensors, centres, 350.0, 8)
        members = {c: 0 for c in range(5)}
        literal = np.full(60, UNASSIGNED)
        for s in range(60):
            d = np.linalg.norm(centres - sensors[s], axis=1)
            c0 = int(np.argmin(d))
            if d[c0] <= 350.0 and members[c0] + 1 <= 8:
                literal[s] = c0
                members[c0] += 1
        assert np.array_equal(fast, literal)


@pytest.mark.solver
@pytest.mark.parametrize("method", [m for m in CLUSTERING_METHODS if m != "milp"])
def test_every_heuristic_passes_the_checker(method: str, small_field: SensorField) -> None:
    c = cluster(SMALL, small_field, method)
    assert c.unassigned().size == 0
    assert check_solution(clustering_document(SMALL, small_field, c)) == []
    assert c.info is not None and c.info.objective == c.n_chs


def test_algorithm1_is_reproducible_and_starts_at_m_over_f(small_field: SensorField) -> None:
    a = cluster(SMALL, small_field, "algo1-short")
    b = cluster(SMALL, small_field, "algo1-short")
    assert np.array_equal(a.ch_positions, b.ch_positions)
    assert a.info is not None and a.info.details["k_start"] == 6  # ceil(150 / 25)
    assert a.n_chs >= 6


@pytest.mark.solver
def test_relocation_moves_chs_towards_the_dock_keeping_members_in_range(
    small_field: SensorField,
) -> None:
    short = cluster(SMALL, small_field, "algo1-short")
    socp = move_towards_dock(SMALL, small_field, short, "socp")
    steps = move_towards_dock(SMALL, small_field, short, "stepwise", step_m=1.0)
    dock = np.array(small_field.dock)
    d_short = np.linalg.norm(short.ch_positions - dock, axis=1)
    d_socp = np.linalg.norm(socp.ch_positions - dock, axis=1)
    d_steps = np.linalg.norm(steps.ch_positions - dock, axis=1)
    assert np.all(d_socp <= d_short + 1e-6)
    # the exact cone program is never beaten by the paper's straight-line steps
    assert np.all(d_socp <= d_steps + 1e-3)
    assert d_socp.sum() < d_steps.sum()
    for moved in (socp, steps):
        assert np.nanmax(moved.distances(small_field.sensors)) <= SMALL.cluster.range_m
        assert check_solution(clustering_document(SMALL, small_field, moved)) == []


@pytest.mark.solver
def test_relocation_reaches_the_dock_when_every_member_is_in_range_of_it() -> None:
    sc = Scenario().replace(n_sensors=3, width_m=1000.0, height_m=1000.0)
    field = SensorField(
        np.array([[450.0, 500.0], [550.0, 520.0], [700.0, 700.0]]), 1000.0, 1000.0, (500.0, 500.0)
    )
    short = cluster(sc, field, "algo1-short")
    moved = move_towards_dock(sc, field, short, "socp")
    assert np.allclose(moved.ch_positions, [[500.0, 500.0]], atol=1e-3)


def brute_force_p2(sensors: np.ndarray, sites: np.ndarray, r: float, f: int) -> tuple[int, float]:
    """Fewest sites, then least squared distance, by enumerating site subsets (tiny cases)."""
    d2 = ((sensors[:, None, :] - sites[None, :, :]) ** 2).sum(axis=2)
    allowed = d2 <= r * r
    for k in range(1, len(sites) + 1):
        best = np.inf
        for subset in itertools.combinations(range(len(sites)), k):
            cols = np.repeat(np.array(subset), f)  # each open site offers f slots
            cost = np.where(allowed[:, cols], d2[:, cols], 1e12)
            if len(cols) < len(sensors):
                continue
            rows, chosen = linear_sum_assignment(cost)
            total = cost[rows, chosen].sum()
            if total < 1e12:
                best = min(best, total)
        if best < np.inf:
            return k, float(best)
    raise AssertionError("infeasible")


@pytest.mark.solver
@pytest.mark.parametrize("linking", ["aggregated", "strong"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_milp_equals_brute_force_on_tiny_instances(linking: str, seed: int) -> None:
    sc = Scenario().replace(
        n_sensors=9, width_m=600.0, height_m=600.0, capacity=3, range_m=260.0, seed=seed
    )
    field = generate_field(sc)
    sites = grid_sites(600.0, 600.0, 200.0)  # 9 sites
    inst = assignment_instance(sc, field, sites)
    options = ExactClusteringOptions(linking=linking, time_limit_s=30)
    result = solve_assignment(inst, options)
    k, cost = brute_force_p2(field.sensors, sites, 260.0, 3)
    assert result.info.proven_optimal
    assert result.info.objective == k
    assert result.info.details["sum_squared_distances_m2"] == pytest.approx(cost, rel=1e-6)
    assert len(result.open_sites) == k


@pytest.mark.solver
def test_weighted_objective_gives_the_lexicographic_optimum() -> None:
    sc = Scenario().replace(
        n_sensors=9, width_m=600.0, height_m=600.0, capacity=3, range_m=260.0, seed=4
    )
    field = generate_field(sc)
    inst = assignment_instance(sc, field, grid_sites(600.0, 600.0, 200.0))
    lex = solve_assignment(inst, ExactClusteringOptions(time_limit_s=30))
    weighted = solve_assignment(
        inst, ExactClusteringOptions(time_limit_s=30, objective="weighted", mip_rel_gap=0.0)
    )
    sq = ((field.sensors - inst.sites[weighted.assignment]) ** 2).sum()
    assert len(weighted.open_sites) == lex.info.objective
    assert sq == pytest.approx(lex.info.details["sum_squared_distances_m2"], rel=1e-6)


@pytest.mark.solver
def test_milp_warm_started_from_algorithm1_is_never_worse(small_field: SensorField) -> None:
    milp = cluster(SMALL, small_field, "milp", time_limit_s=20, grid_step_m=100.0)
    algo1 = cluster(SMALL, small_field, "algo1")
    assert milp.info is not None and milp.info.best_bound is not None
    assert milp.info.best_bound <= milp.n_chs <= algo1.n_chs
    assert milp.info.best_bound >= 6  # ceil(M / F)
    assert check_solution(clustering_document(SMALL, small_field, milp)) == []


@pytest.mark.solver
def test_time_limit_returns_the_best_solution_with_bound_and_gap(small_field: SensorField) -> None:
    milp = cluster(SMALL, small_field, "milp", time_limit_s=1.0, grid_step_m=50.0)
    info = milp.info
    assert info is not None and info.has_solution
    assert info.best_bound is not None and info.gap is not None
    assert info.runtime_s < 30


def test_uncoverable_sensor_is_reported_infeasible() -> None:
    sc = Scenario().replace(n_sensors=4, width_m=1000.0, height_m=1000.0, range_m=30.0)
    field = generate_field(sc)
    inst = assignment_instance(sc, field, grid_sites(1000.0, 1000.0, 500.0))
    result = solve_assignment(inst, ExactClusteringOptions())
    assert result.info.termination == "infeasible"
    assert "infeasible because" in result.info.message


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 40),
    cap=st.integers(1, 12),
    r=st.floats(50.0, 700.0),
    seed=st.integers(0, 10_000),
)
def test_algorithm1_short_always_meets_range_and_capacity(
    n: int, cap: int, r: float, seed: int
) -> None:
    """Started at sensors, Algorithm 1 always ends with a valid clustering (by k = M at worst);
    started uniformly in the area it may stall (see its docstring), then restarts at sensors."""
    sc = Scenario().replace(
        n_sensors=n, width_m=800.0, height_m=800.0, capacity=cap, range_m=r, seed=seed
    )
    field = generate_field(sc)
    c = cluster(sc, field, "algo1-short", init="sensors")
    assert check_solution(clustering_document(sc, field, c)) == []
    literal = cluster(sc, field, "algo1-short")
    assert check_solution(clustering_document(sc, field, literal)) == []
    assert literal.info is not None
    assert (literal.info.details["init"] == "sensors") == bool(literal.info.message)


@pytest.mark.solver
def test_cover_decomposition_adds_hall_cuts_when_capacity_binds() -> None:
    """6 sensors in one tight group and 3 lone sensors far apart, F = 3, d_th = 100 m: a cover
    needs 4 discs (and ceil(9 / 3) = 3), but the group needs 2 CHs: 5 in all."""
    sc = Scenario().replace(n_sensors=9, width_m=1000.0, height_m=1000.0, capacity=3, range_m=100.0)
    rng = np.random.default_rng(0)
    group = 200 + rng.uniform(-10, 10, size=(6, 2))
    lone = np.array([[800.0, 200.0], [200.0, 800.0], [800.0, 800.0]])
    field = SensorField(np.vstack([group, lone]), 1000.0, 1000.0, (500.0, 500.0))
    c = cluster(sc, field, "milp", formulation="cover", time_limit_s=30, grid_step_m=100.0)
    assert c.n_chs == 5 and c.info is not None
    # The count is proven; the sum of squared distances (a local search) is not.
    assert c.info.details["levels_proven"] == {"count": True, "sum_squared_distances": False}
    assert c.info.details["level1"]["termination"] == "optimal"
    assert not c.info.proven_optimal and c.info.status == "feasible"
    assert c.info.details["hall_cuts"] >= 1
    assert check_solution(clustering_document(sc, field, c)) == []


@pytest.mark.solver
def test_cover_decomposition_beats_algorithm1_with_valid_bounds() -> None:
    sc = Scenario().replace(
        n_sensors=400, width_m=2500.0, height_m=2500.0, capacity=60, range_m=400.0, seed=5
    )
    field = generate_field(sc)
    milp = cluster(sc, field, "milp", formulation="cover", time_limit_s=20, grid_step_m=100.0)
    algo1 = cluster(sc, field, "algo1")
    info = milp.info
    assert info is not None and info.best_bound is not None
    assert info.details["continuous_bound"] <= milp.n_chs
    assert info.best_bound <= milp.n_chs <= algo1.n_chs
    assert check_solution(clustering_document(sc, field, milp)) == []


@pytest.mark.solver
def test_with_several_docks_each_ch_moves_towards_its_nearest_dock(
    small_field: SensorField,
) -> None:
    """Two docks: each CH ends where the one-dock move towards its nearest dock puts it."""
    short = cluster(SMALL, small_field, "algo1-short")
    docks = ((0.25 * small_field.width_m, 0.5 * small_field.height_m), (small_field.width_m, 0.0))
    two = dataclasses.replace(small_field, docks=docks)
    moved = move_towards_dock(SMALL, two, short, "stepwise", step_m=1.0)
    nearest = np.argmin(
        np.linalg.norm(short.ch_positions[:, None, :] - np.asarray(docks)[None], axis=2), axis=1
    )
    assert set(nearest) == {0, 1}  # both docks draw CHs
    for k, dock in enumerate(docks):
        alone = move_towards_dock(
            SMALL, dataclasses.replace(small_field, docks=(dock,)), short, "stepwise", step_m=1.0
        )
        mine = nearest == k
        assert np.array_equal(moved.ch_positions[mine], alone.ch_positions[mine])
    socp = move_towards_dock(SMALL, two, short, "socp")
    target = np.asarray(docks)[nearest]
    assert np.all(
        np.linalg.norm(socp.ch_positions - target, axis=1)
        <= np.linalg.norm(moved.ch_positions - target, axis=1) + 1e-3
    )
    assert np.nanmax(socp.distances(small_field.sensors)) <= SMALL.cluster.range_m
