"""The P2 master's start search (row-weighting local search) against a brute-force cover."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
import scipy.sparse as sp

from milp_uav.clustering.cover_search import weighted_cover_search


def _random_cover(seed: int) -> sp.csr_matrix:
    """Sites x sensors: discs of random radius around random sites over random sensors,
    with every sensor covered (a site on each sensor left out)."""
    rng = np.random.default_rng(seed)
    n_sites, n_sensors = int(rng.integers(6, 13)), int(rng.integers(8, 30))
    sites, sensors = rng.random((n_sites, 2)), rng.random((n_sensors, 2))
    radius = rng.uniform(0.2, 0.45)
    within = np.hypot(*(sites[:, None, :] - sensors[None, :, :]).transpose(2, 0, 1)) <= radius
    lonely = np.flatnonzero(~within.any(axis=0))
    own = np.zeros((len(lonely), n_sensors), dtype=bool)
    own[np.arange(len(lonely)), lonely] = True
    return sp.csr_matrix(np.vstack([within, own]).astype(np.int8))


def _fewest_sites(cover: sp.csr_matrix) -> int:
    """The smallest cover by trying every subset in order of size (the oracle)."""
    dense = cover.toarray().astype(bool)
    for k in range(1, dense.shape[0] + 1):
        for subset in itertools.combinations(range(dense.shape[0]), k):
            if dense[list(subset)].any(axis=0).all():
                return k
    raise AssertionError("no cover at all")


def _covers(cover: sp.csr_matrix, sites: np.ndarray) -> bool:
    return bool(np.all(np.asarray(cover[sites].sum(axis=0)).ravel() > 0))


@pytest.mark.parametrize("seed", range(40))
def test_the_search_finds_the_smallest_cover_of_small_random_instances(seed: int) -> None:
    cover = _random_cover(seed)
    found = weighted_cover_search(cover, np.arange(cover.shape[0]), steps=2_000, runs=2)
    assert _covers(cover, found.sites)
    assert len(found.sites) == _fewest_sites(cover)


def test_the_same_seed_gives_the_same_cover_and_a_run_never_worsens_the_start() -> None:
    cover = _random_cover(99)
    start = np.arange(cover.shape[0])
    first = weighted_cover_search(cover, start, steps=500, runs=1, seed=7)
    again = weighted_cover_search(cover, start, steps=500, runs=1, seed=7)
    assert np.array_equal(first.sites, again.sites)
    assert len(first.sites) <= len(start)
    assert (first.steps, first.runs) == (500, 1)
    none = weighted_cover_search(cover, start, steps=0, runs=1)
    assert np.array_equal(none.sites, start)


def test_a_deadline_in_the_past_returns_the_start_and_says_so() -> None:
    cover = _random_cover(3)
    start = np.arange(cover.shape[0])
    found = weighted_cover_search(cover, start, deadline=time.perf_counter() - 1.0)
    assert found.stopped_by_time and found.runs == 0
    assert np.array_equal(found.sites, start)


def test_no_run_is_begun_that_the_last_runs_time_would_take_past_the_deadline(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A clock that ticks 1 s per reading: the first run "takes" 1 s and ends at 3 s; at
    4 s a second run would end at 5 s, past the deadline of 4.5 s, so it is not begun
    (it was, when only a deadline already passed stopped the runs)."""
    import milp_uav.clustering.cover_search as search

    class TickingClock:
        now = -1.0

        def perf_counter(self) -> float:
            self.now += 1.0
            return self.now

    monkeypatch.setattr(search, "time", TickingClock())
    cover = _random_cover(3)
    found = search.weighted_cover_search(
        cover, np.arange(cover.shape[0]), steps=50, runs=3, deadline=4.5
    )
    assert found.runs == 1 and found.stopped_by_time


def test_an_uncoverable_sensor_or_a_start_that_is_no_cover_is_refused() -> None:
    cover = sp.csr_matrix(np.array([[1, 0, 0], [0, 1, 0]], dtype=np.int8))
    with pytest.raises(ValueError, match="covered by no candidate site"):
        weighted_cover_search(cover, [0, 1])
    cover = sp.csr_matrix(np.array([[1, 0], [0, 1]], dtype=np.int8))
    with pytest.raises(ValueError, match="does not cover every sensor"):
        weighted_cover_search(cover, [0])


@pytest.mark.solver
def test_the_master_starts_from_the_search_and_records_it() -> None:
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.scenario import Scenario

    scenario = Scenario.default().replace(
        n_sensors=300, width_m=2000.0, height_m=2000.0, range_m=300.0, capacity=40
    )
    field = generate_field(scenario)
    clustering = cluster(scenario, field, "milp", time_limit_s=20, formulation="cover")
    assert clustering.info is not None
    start = clustering.info.details["start"]
    assert start["local_search_chs"] <= start["greedy_chs"]
    assert start["master_start_chs"] <= start["greedy_chs"]
    assert clustering.n_chs <= start["master_start_chs"]


def _other_covers_field():
    """A 400-sensor cover-scale field for the other covers' tests, and its sensors."""
    from milp_uav.field import generate_field
    from milp_uav.scenario import Scenario

    scenario = Scenario.default().replace(
        n_sensors=400, width_m=2500.0, height_m=2500.0, range_m=300.0, capacity=30
    )
    field = generate_field(scenario)
    return scenario, field, np.asarray(field.sensors, dtype=float)


def _assert_in_range_and_capacity(clustering, scenario, sensors: np.ndarray) -> None:
    """Every sensor assigned, within d_th of its CH, no CH beyond F."""
    assigned = clustering.assignment
    assert np.all(assigned >= 0)
    far = np.hypot(*(sensors - clustering.ch_positions[assigned]).T)
    assert far.max() <= scenario.cluster.range_m * (1 + 1e-9)
    assert np.bincount(assigned).max() <= scenario.cluster.capacity


@pytest.mark.solver
def test_other_covers_are_distinct_capacity_feasible_clusterings_in_range() -> None:
    from milp_uav.clustering.cover import iter_alternative_covers

    scenario, field, sensors = _other_covers_field()
    found = list(iter_alternative_covers(scenario, field, [1, 2, 3], time.perf_counter() + 60.0))
    assert found
    sites = {tuple(np.round(c.ch_positions, 6).ravel()) for c in found}
    assert len(sites) == len(found)
    for clustering in found:
        assert clustering.method == "cover-search"
        assert clustering.info is not None and not clustering.info.proven_optimal
        _assert_in_range_and_capacity(clustering, scenario, sensors)
    assert list(iter_alternative_covers(scenario, field, [1], time.perf_counter() - 1.0)) == []


@pytest.mark.solver
def test_other_covers_search_the_p2_candidates_when_given() -> None:
    from milp_uav.clustering import cluster
    from milp_uav.clustering.cover import iter_alternative_covers

    scenario, field, sensors = _other_covers_field()
    p2 = cluster(scenario, field, "milp", time_limit_s=20, formulation="cover")
    candidates = p2.candidate_sites
    assert candidates is not None and p2.info is not None
    assert len(candidates) == p2.info.details["candidate_sites"]
    assert np.all((candidates >= 0) & (candidates <= [field.width_m, field.height_m]))
    nearest = np.hypot(*(sensors[:, None, :] - candidates[None, :, :]).transpose(2, 0, 1))
    assert nearest.min(axis=1).max() <= scenario.cluster.range_m * (1 + 1e-9)
    found = list(
        iter_alternative_covers(
            scenario, field, [1, 2], time.perf_counter() + 60.0, candidates=candidates
        )
    )
    assert found
    for other in found:
        assert other.info is not None
        assert other.info.details["candidates"] == "given"
        assert other.info.details["candidate_sites"] <= len(candidates)
        assert other.n_chs >= math.ceil(p2.info.best_bound - 1e-9)
        _assert_in_range_and_capacity(other, scenario, sensors)
    # candidates that leave a sensor out of every disc give no cover at all
    corner = candidates[np.hypot(*(candidates - [0.0, 0.0]).T) > 1500.0]
    lonely = list(
        iter_alternative_covers(scenario, field, [1], time.perf_counter() + 60.0, candidates=corner)
    )
    assert lonely == []
