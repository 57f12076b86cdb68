"""The clustering heuristics that scale (search over k, per-k starts, tiles) against today's
implementation, kept verbatim in ``reference_clustering`` as the oracle.

On the paper's fields (one tile) Algorithm 1, K-means and HCA must give today's clustering
to the bit; elsewhere every deliberate difference (bisection, tiles) must keep every
constraint and the stated relation to the linear search.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_clustering as ref

from milp_uav.clustering.algorithm1 import (
    Algorithm1Options,
    Starts,
    algorithm1_short,
    initial_centres,
    settle,
)
from milp_uav.clustering.baselines import hca, kmeans_alfattani
from milp_uav.clustering.relocation import member_lists
from milp_uav.clustering.tiles import split_tiles
from milp_uav.field import SensorField, generate_field
from milp_uav.problems.clustering import UNASSIGNED, Clustering
from milp_uav.scenario import Scenario

PAPER = Scenario()  # the embedded default: Table I, 2,000 sensors on 5 x 5 km


def same(a: Clustering, b: Clustering) -> bool:
    return np.array_equal(a.ch_positions, b.ch_positions) and np.array_equal(
        a.assignment, b.assignment
    )


def assert_valid(scenario: Scenario, field: SensorField, c: Clustering) -> None:
    """Every sensor assigned, within d_th of its CH, at most F per CH (P2.a, P2.b)."""
    assert c.unassigned().size == 0
    assert np.nanmax(c.distances(np.asarray(field.sensors))) <= scenario.cluster.range_m
    assert c.sizes().max() <= scenario.cluster.capacity


def small(seed: int, **changes: object) -> Scenario:
    base = {"n_sensors": 300, "width_m": 2000.0, "height_m": 2000.0, "range_m": 350.0}
    return Scenario().replace(**{**base, "capacity": 40, "seed": seed, **changes})


@pytest.mark.parametrize("seed", range(8))
def test_algorithm1_equals_todays_on_small_random_fields(seed: int) -> None:
    scenario = small(seed, range_m=[250.0, 350.0, 500.0][seed % 3], capacity=[20, 40][seed % 2])
    field = generate_field(scenario)
    new = algorithm1_short(scenario, field)
    old = ref.algorithm1_short(scenario, field)
    assert same(new, old)
    assert new.info is not None and old.info is not None
    for key in ("k_start", "k_final", "iterations", "k_values_hitting_iteration_cap"):
        assert new.info.details[key] == old.info.details[key], key


def test_algorithm1_equals_todays_on_the_paper_default() -> None:
    field = generate_field(PAPER)
    new, old = algorithm1_short(PAPER, field), ref.algorithm1_short(PAPER, field)
    assert same(new, old) and new.n_chs == old.n_chs
    assert new.info is not None and new.info.details["tiles"] == 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes",
    [
        {"seed": 2},
        {"seed": 3},
        {"seed": 4, "mission.deadline_s": 80.0},  # deadlines do not enter P2: same field
        {"cluster.range_m": 400.0},
        {"cluster.range_m": 800.0, "seed": 5},
        {"cluster.capacity": 60, "seed": 6},
    ],
)
def test_algorithm1_and_kmeans_equal_todays_on_paper_fields(changes: dict[str, object]) -> None:
    scenario = PAPER.replace(**changes)
    field = generate_field(scenario)
    assert same(algorithm1_short(scenario, field), ref.algorithm1_short(scenario, field))
    assert same(kmeans_alfattani(scenario, field), ref.kmeans_alfattani(scenario, field))


@pytest.mark.parametrize("seed", range(4))
def test_kmeans_equals_todays_on_small_random_fields(seed: int) -> None:
    scenario = small(seed)
    field = generate_field(scenario)
    assert same(kmeans_alfattani(scenario, field), ref.kmeans_alfattani(scenario, field))


def test_kmeans_and_hca_equal_todays_on_the_paper_default() -> None:
    field = generate_field(PAPER)
    assert same(kmeans_alfattani(PAPER, field), ref.kmeans_alfattani(PAPER, field))
    assert same(hca(PAPER, field), ref.hca(PAPER, field))


@pytest.mark.parametrize("method", ["algo1", "kmeans"])
def test_the_fallback_start_at_sensors_equals_todays(method: str) -> None:
    # d_th = 1 m: the area start fails at every k, the start at sensors follows it
    scenario = Scenario().replace(n_sensors=60, range_m=1.0)
    field = generate_field(scenario)
    if method == "algo1":
        new, old = algorithm1_short(scenario, field), ref.algorithm1_short(scenario, field)
    else:
        new, old = kmeans_alfattani(scenario, field), ref.kmeans_alfattani(scenario, field)
    assert same(new, old)
    assert new.info is not None and new.info.details["init"] == "sensors"


@pytest.mark.parametrize("init", ["area", "sensors"])
def test_starts_of_any_k_are_the_linear_searchs_draws(init: str) -> None:
    """The start of each k, reached by advancing or replaying the generator in any order,
    is what one generator drawing k0, k0 + 1, ... in turn gives (after every area start,
    for the sensor start that follows it)."""
    sensors = np.random.default_rng(9).uniform(0, 1000, size=(80, 2))
    ks = range(4, 31)
    rng = np.random.default_rng(17)
    sequential = {}
    for start in ("area", "sensors"):
        for k in ks:
            sequential[start, k] = initial_centres(sensors, k, rng, (1000.0, 900.0), start)
    starts = Starts(sensors, (1000.0, 900.0), 17, ks, ("area", "sensors"))
    for k in np.random.default_rng(3).permutation(list(ks)):
        assert np.array_equal(starts.centres(init, int(k)), sequential[init, int(k)])


def test_sensor_first_starts_are_drawn_from_the_seed() -> None:
    sensors = np.random.default_rng(1).uniform(0, 1000, size=(50, 2))
    rng = np.random.default_rng(5)
    sequential = [initial_centres(sensors, k, rng, (1e3, 1e3), "sensors") for k in range(2, 12)]
    starts = Starts(sensors, (1e3, 1e3), 5, range(2, 12), ("sensors",))
    for k in (7, 3, 11, 2):
        assert np.array_equal(starts.centres("sensors", k), sequential[k - 2])


def test_a_run_stopped_on_an_unchanged_assignment_equals_the_full_run() -> None:
    options = Algorithm1Options()
    for seed in range(10):
        sensors = np.random.default_rng(100 + seed).uniform(0, 1500, size=(200, 2))
        area = (1500.0, 1500.0)
        centres = initial_centres(sensors, 12, np.random.default_rng(seed), area, "area")
        got = settle(sensors, centres, 400.0, 25, options)
        want = ref.capacitated_kmeans(
            sensors, 12, 400.0, 25, np.random.default_rng(seed), area, options
        )
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert got[2] == want[2]


@pytest.mark.parametrize("seed", range(4))
def test_bisection_meets_every_constraint_and_never_beats_the_linear_search(seed: int) -> None:
    scenario = small(seed)
    field = generate_field(scenario)
    linear = algorithm1_short(scenario, field)
    bisect = algorithm1_short(scenario, field, Algorithm1Options(search="bisect"))
    assert_valid(scenario, field, bisect)
    assert linear.info is not None and bisect.info is not None
    k, k_linear = bisect.info.details["k_final"], linear.info.details["k_final"]
    assert isinstance(k, int) and isinstance(k_linear, int) and k >= k_linear
    # each k is run from the linear search's own start: k succeeds, k - 1 does not
    sensors = np.asarray(field.sensors)
    starts = Starts(sensors, (2000.0, 2000.0), seed, range(math.ceil(300 / 40), 301), ("area",))
    r, f = scenario.cluster.range_m, scenario.cluster.capacity
    at_k = settle(sensors, starts.centres("area", k), r, f, Algorithm1Options())
    assert not np.any(at_k[1] == UNASSIGNED)
    used = np.unique(at_k[1])
    assert np.array_equal(bisect.ch_positions, at_k[0][used])
    if k > math.ceil(300 / 40):
        below = settle(sensors, starts.centres("area", k - 1), r, f, Algorithm1Options())
        assert np.any(below[1] == UNASSIGNED)


def test_tiles_partition_the_field_within_their_rectangles() -> None:
    rng = np.random.default_rng(2)
    sensors = rng.uniform(0, 1, size=(5000, 2)) * [3000.0, 1000.0]
    sensors[:700] = [10.0, 10.0]  # many ties at one point
    tiles = split_tiles(sensors, (3000.0, 1000.0), 600)
    index = np.concatenate([t.index for t in tiles])
    assert np.array_equal(np.sort(index), np.arange(5000))
    assert sum(t.size[0] * t.size[1] for t in tiles) == pytest.approx(3e6)
    for t in tiles:
        assert 0 < len(t.index) <= 600
        low, high = np.asarray(t.origin), np.asarray(t.origin) + np.asarray(t.size)
        assert np.all(sensors[t.index] >= low - 1e-9) and np.all(sensors[t.index] <= high + 1e-9)
    assert len(split_tiles(sensors, (3000.0, 1000.0), 5000)) == 1


@pytest.mark.parametrize("method", ["algo1", "kmeans", "hca"])
def test_tiled_clustering_meets_every_constraint(method: str) -> None:
    scenario = Scenario().replace(
        n_sensors=1200, width_m=4000.0, height_m=3000.0, range_m=350.0, capacity=30, seed=8
    )
    field = generate_field(scenario)
    if method == "hca":
        c = hca(scenario, field, tile_sensors=250)
    else:
        run = algorithm1_short if method == "algo1" else kmeans_alfattani
        c = run(scenario, field, Algorithm1Options(tile_sensors=250))
    assert_valid(scenario, field, c)
    assert c.info is not None and c.info.details["tiles"] == 8  # 1200 -> 600 -> 300 -> 150


def test_members_grouped_once_equal_the_members_of_each_ch() -> None:
    rng = np.random.default_rng(0)
    assignment = rng.integers(-1, 7, size=400)
    assignment[assignment == 3] = 2  # a CH without members
    c = Clustering(rng.uniform(0, 1, size=(7, 2)), assignment, "test")
    lists = member_lists(c)
    assert len(lists) == 7
    for ch in range(7):
        assert np.array_equal(lists[ch], c.members(ch))
