"""The paper's equations against values worked out by hand from Table I."""

from __future__ import annotations

import math

import numpy as np
import pytest

from milp_uav.physics import (
    battery_status_j,
    collection_slots,
    collection_time_s,
    elevation_angle_deg,
    energy_j,
    flight_time_s,
    hover_power_w,
    los_probability,
    max_distance_per_slot_m,
    mission_energy_j,
    path_loss_db,
    propulsion_power_w,
    rate_bps,
    slots_per_packet,
    sn_range_m,
)
from milp_uav.scenario import Scenario, mah_to_joules

SC = Scenario()


def test_propulsion_power_at_cruise_speed_is_356_29_w() -> None:
    """Eq. 13 at 30 m/s with Zeng's constants, term by term."""
    v, v0 = 30.0, 4.03
    blade = 79.86 * (1 + 3 * v**2 / 120**2)
    induced = 88.63 * math.sqrt(math.sqrt(1 + v**4 / (4 * v0**4)) - v**2 / (2 * v0**2))
    parasite = 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * v**3
    by_hand = blade + induced + parasite
    assert float(propulsion_power_w(30.0, SC.rotor)) == pytest.approx(by_hand, rel=1e-9)
    assert round(by_hand, 2) == 356.29


def test_hover_power_is_the_sum_of_blade_and_induced_power() -> None:
    """Eq. 14: P(0) = P0 + Pi = 168.49 W, and eq. 13 at v = 0 agrees."""
    assert hover_power_w(SC.rotor) == pytest.approx(168.49)
    assert float(propulsion_power_w(0.0, SC.rotor)) == pytest.approx(168.49)


def test_power_has_the_classic_bathtub_shape() -> None:
    """Rotary-wing power first falls with speed (induced power), then rises (parasite)."""
    p = propulsion_power_w(np.array([0.0, 10.0, 30.0]), SC.rotor)
    assert p[1] < p[0] < p[2]


def test_los_probability_uses_degrees() -> None:
    """Overhead (90 degrees) LoS is near 1; read in radians (pi/2) it would be 0.028."""
    assert float(los_probability(90.0, 9.61, 0.16)) > 0.9999
    radians_reading = 1 / (1 + 9.61 * math.exp(-0.16 * (math.pi / 2 - 9.61)))
    assert radians_reading == pytest.approx(0.028, abs=1e-3)
    assert float(elevation_angle_deg(100.0, 100.0)) == pytest.approx(90.0)
    assert float(elevation_angle_deg(100.0, 200.0)) == pytest.approx(30.0)


def test_path_loss_directly_above_a_ch() -> None:
    """Free space at 100 m and 2 GHz is 78.46 dB; LoS excess 1 dB on top (eqs. 3, 5)."""
    fspl = 20 * math.log10(4 * math.pi * 2e9 / 3e8) + 20 * math.log10(100.0)
    assert round(fspl, 2) == 78.46
    assert float(path_loss_db(100.0, 100.0, SC.radio)) == pytest.approx(fspl + 1.0, abs=1e-3)


def test_rate_directly_above_a_ch_is_about_98_1_mbit_s() -> None:
    """SNR = 0 - 79.46 + 109 = 29.54 dB, W log2(1 + SNR) (eq. 8)."""
    snr = 10 ** ((0 - 79.4628 + 109) / 10)
    by_hand = 10e6 * math.log2(1 + snr)
    rate = float(rate_bps(100.0, 100.0, SC.radio))
    assert rate == pytest.approx(by_hand, rel=1e-4)
    assert rate / 1e6 == pytest.approx(98.1, abs=0.1)


def test_rate_falls_with_distance() -> None:
    rates = rate_bps(np.array([100.0, 150.0, 300.0, 1000.0]), 100.0, SC.radio)
    assert np.all(np.diff(rates) < 0)


def test_collection_time_both_readings() -> None:
    """Volume: ceil(50,000 x 8192 / (98.14e6 x 0.1)) = 42 slots = 4.2 s; literal: 5,000 s."""
    rate = float(rate_bps(100.0, 100.0, SC.radio))
    assert float(slots_per_packet(rate, 8192, 0.1)) == 1
    assert float(collection_slots(rate, 50_000, 8192, 0.1, "volume")) == 42
    assert float(collection_slots(rate, 50_000, 8192, 0.1, "per-packet")) == 50_000
    assert float(collection_time_s(0.0, SC)) == pytest.approx(4.2)
    literal = SC.replace(collection_time_model="per-packet")
    assert float(collection_time_s(0.0, literal)) == pytest.approx(5000.0)


def test_collection_time_grows_with_the_hover_offset() -> None:
    times = collection_time_s(np.array([0.0, 50.0, 150.0, 400.0]), SC)
    assert np.all(np.diff(times) >= 0) and times[-1] > times[0]


def test_flight_time_energy_and_battery() -> None:
    """3 km at 30 m/s is 100 s (eq. 12); energy P T (eq. 15); battery falls slot by slot (16)."""
    assert float(flight_time_s(3000.0, 30.0)) == pytest.approx(100.0)
    assert float(energy_j(30.0, 100.0, SC.rotor)) == pytest.approx(35628.865, rel=1e-6)
    status = battery_status_j(1000.0, [100.0, 50.0, 25.0])
    assert status.tolist() == [900.0, 850.0, 825.0]
    assert max_distance_per_slot_m(30.0, 0.1) == pytest.approx(3.0)


def test_mission_energy_sums_hover_and_flight_legs() -> None:
    """Eq. 17 for dock -> CH -> dock, 300 m each way, 4.2 s hover."""
    e = mission_energy_j([10.0, 10.0], [4.2], 30.0, SC.rotor)
    assert e == pytest.approx(356.28865092 * 20 + 168.49 * 4.2, rel=1e-8)
    with pytest.raises(ValueError, match="K \\+ 1"):
        mission_energy_j([10.0], [4.2], 30.0, SC.rotor)


def test_battery_in_joules_and_the_2250_mah_saturation() -> None:
    """3500 mAh at 11.1 V is 139.86 kJ; 2250 mAh (89.9 kJ) covers a 240 s flight (85.5 kJ)."""
    assert SC.uav.battery_j == pytest.approx(139_860.0)
    full_mission = float(propulsion_power_w(30.0, SC.rotor)) * 240
    assert full_mission == pytest.approx(85_509, rel=1e-3)
    assert mah_to_joules(2250, 11.1) > full_mission > mah_to_joules(2100, 11.1)


def test_sn_range_inverts_the_snr_threshold() -> None:
    """Eq. 2: at d = d_th the SNR of eq. 1 equals the threshold."""
    d = sn_range_m(sn_power_dbm=0.0, noise_dbm=-109.0, snr_threshold_db=10.0, alpha=2.7)
    snr_db = 0.0 + 109.0 - 10 * 2.7 * math.log10(d)
    assert snr_db == pytest.approx(10.0)


def test_any_data_takes_at_least_one_slot() -> None:
    """However fast the link, a CH with data needs a whole slot (the round-off slack must not
    round a tiny positive amount down to none); without data, none."""
    from milp_uav.physics.collection import collection_slots

    slots = collection_slots(np.array([1e300, 1e12, 1e6]), 50_000, 8192.0, 0.1)
    assert list(slots) == [1.0, 1.0, math.ceil(50_000 * 8192 / 1e5)]
    assert list(collection_slots(np.array([1e6]), 0, 8192.0, 0.1)) == [0.0]


@pytest.mark.parametrize(
    "changes",
    [
        {"noise_power_dbm": 1e9},
        {"excess_loss_los_db": 1e9, "excess_loss_nlos_db": 1e9},
        {"altitude_m": 1e300},
        {"speed_mps": 1e-300},
        {"bandwidth_hz": 1e-300},
    ],
)
def test_physics_beyond_any_link_gives_a_finite_instance_without_warnings(
    changes: dict[str, float],
) -> None:
    """No radio link or an endless flight: every CH is unservable, the instance is finite and
    numpy says nothing."""
    import warnings

    from milp_uav.problems.routing import unreachable_customers
    from milp_uav.problems.uav import uav_routing_instance

    scenario = Scenario().replace(**changes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inst = uav_routing_instance(scenario, np.array([[2600.0, 2500.0], [4000.0, 1000.0]]))
        assert sorted(unreachable_customers(inst)) == [1, 2]
    for a in (inst.travel_time, inst.cost, inst.resource, inst.service, inst.due):
        assert np.all(np.isfinite(a))
