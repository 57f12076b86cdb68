"""Seeded sensor fields."""

from __future__ import annotations

import numpy as np
import pytest

from milp_uav.errors import ScenarioError
from milp_uav.field import SensorField, generate_field
from milp_uav.scenario import Scenario


def test_same_seed_same_field_and_other_seed_other_field() -> None:
    a = generate_field(Scenario())
    b = generate_field(Scenario())
    c = generate_field(Scenario().replace(seed=2))
    assert np.array_equal(a.sensors, b.sensors)
    assert not np.array_equal(a.sensors, c.sensors)


def test_sensors_lie_in_the_area_and_fill_it() -> None:
    f = generate_field(Scenario().replace(width_m=3000.0, height_m=1000.0))
    assert f.sensors.shape == (2000, 2)
    assert f.sensors[:, 0].min() >= 0 and f.sensors[:, 0].max() <= 3000
    assert f.sensors[:, 1].min() >= 0 and f.sensors[:, 1].max() <= 1000
    # uniform: each quarter of the x range holds about a quarter of the sensors
    counts = np.histogram(f.sensors[:, 0], bins=4, range=(0, 3000))[0]
    assert counts.min() > 400 and f.dock == (1500.0, 500.0)


def test_a_field_holds_every_dock_and_refuses_one_dock_questions_with_several() -> None:
    sc = Scenario().replace(width_m=3000.0, height_m=1000.0, dock_grid_m=1000.0)
    f = generate_field(sc)
    assert f.docks == sc.field.dock_positions and f.n_docks == 3
    assert np.array_equal(
        f.sensors, generate_field(Scenario().replace(width_m=3000.0, height_m=1000.0)).sensors
    )
    with pytest.raises(ScenarioError, match="this step plans from one dock only; the field has 3"):
        _ = f.dock


def test_one_dock_pair_is_read_as_one_dock() -> None:
    f = SensorField(np.zeros((1, 2)), 10.0, 10.0, (5.0, 4.0))  # type: ignore[arg-type]
    assert f.docks == ((5.0, 4.0),) and f.dock == (5.0, 4.0)
    with pytest.raises(ValueError, match="docks: expected"):
        SensorField(np.zeros((1, 2)), 10.0, 10.0, ())


def test_the_nearest_dock_is_found_as_by_brute_force() -> None:
    """Random points and docks on a coarse grid (so that ties occur): the index of least
    distance, ties to the lower index, as numpy's argmin over all docks gives it."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        docks = rng.integers(0, 5, size=(int(rng.integers(2, 9)), 2)).astype(float)
        points = rng.integers(0, 5, size=(50, 2)).astype(float) + 0.5 * rng.integers(0, 2, (50, 1))
        f = SensorField(points, 5.0, 5.0, tuple(map(tuple, docks)))
        d2 = ((points[:, None, :] - docks[None, :, :]) ** 2).sum(axis=2)
        expected = np.argmin(d2, axis=1)
        assert f.nearest_docks(points).tolist() == expected.tolist()
