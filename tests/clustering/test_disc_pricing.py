"""The P2 continuous bound's pricing over every disc position, against plain numpy sums."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_uav.clustering.cover import continuous_lp_bound, pair_circle_centres
from milp_uav.clustering.disc_pricing import DiscPricing


def _brute_values(centres: np.ndarray, sensors: np.ndarray, radius: float, w: np.ndarray):
    d = np.sqrt(((centres[:, None, :] - sensors[None, :, :]) ** 2).sum(axis=2))
    return (d <= radius * (1 + 1e-7)) @ w


@pytest.mark.parametrize("seed", range(12))
def test_disc_values_equal_a_direct_sum_over_the_sensors_in_range(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 120))
    side = float(rng.uniform(50, 3000))
    radius = float(rng.uniform(10, 800))
    sensors = rng.uniform(0, side, size=(n, 2))
    # the centres the bound prices, and points off the field (a centre may lie outside)
    centres = np.vstack(
        [sensors, pair_circle_centres(sensors, radius), rng.uniform(-side, 2 * side, (50, 2))]
    )
    weights = rng.exponential(size=n)
    got = DiscPricing(centres, sensors, radius).values(weights)
    assert np.allclose(got, _brute_values(centres, sensors, radius, weights), rtol=1e-12)


def test_a_pair_circle_prices_both_sensors_on_its_boundary() -> None:
    """The sensors through which a circle passes lie on its boundary, up to rounding: both
    must count, or the pricing would miss the disc the bound's argument relies on."""
    rng = np.random.default_rng(7)
    sensors = rng.uniform(0, 1000, size=(60, 2))
    radius = 150.0
    pairs = [(p, q) for p, q in itertools.combinations(range(60), 2)]
    pricing = DiscPricing(pair_circle_centres(sensors, radius), sensors, radius)
    close = [(p, q) for p, q in pairs if np.linalg.norm(sensors[p] - sensors[q]) <= 2 * radius]
    assert len(pricing) == 2 * len(close)
    for p, q in close[:40]:
        w = np.zeros(60)
        w[[p, q]] = 1.0
        assert pricing.values(w).max() == 2.0


def _fewest_discs(sensors: np.ndarray, radius: float) -> int:
    """The fewest discs of the radius covering every sensor, anywhere in the plane: over
    the discs centred on a sensor or on a circle through two (the bound's own argument),
    by trying every subset of growing size."""
    centres = np.vstack([sensors, pair_circle_centres(sensors, radius)])
    d = np.sqrt(((centres[:, None, :] - sensors[None, :, :]) ** 2).sum(axis=2))
    masks = {int(sum(1 << s for s in np.flatnonzero(row <= radius * (1 + 1e-9)))) for row in d}
    everyone = (1 << len(sensors)) - 1
    for k in range(1, len(sensors) + 1):
        for chosen in itertools.combinations(masks, k):
            total = 0
            for m in chosen:
                total |= m
            if total == everyone:
                return k
    raise AssertionError("every sensor covers itself")


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(10))
def test_the_continuous_bound_never_passes_the_fewest_discs(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(4, 11))
    sensors = rng.uniform(0, 1000, size=(n, 2))
    radius = float(rng.uniform(120, 400))
    grid = rng.uniform(0, 1000, size=(3, 2))
    lp = continuous_lp_bound(sensors, radius, np.vstack([grid, sensors]), time_limit_s=30)
    fewest = _fewest_discs(sensors, radius)
    assert lp.bound <= fewest + 1e-9
    if lp.converged and lp.lp_value is not None:
        assert lp.lp_value <= fewest + 1e-9
