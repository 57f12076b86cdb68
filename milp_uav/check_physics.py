"""The checker's own physics: a second implementation of the paper's eqs. (3)-(17).

Written again from the paper, scalar by scalar with :mod:`math`, and sharing no code
with :mod:`milp_uav.physics` (which the solvers use), so that an error there cannot pass
the checker unseen. ``tests/test_check_physics.py`` holds a table of values computed
with ``bc`` (``tests/check_physics_table.bc``) that both implementations must match, and
compares the two on random inputs.

The conventions are the package's documented readings (``formulations/physics.md``):

- the LoS probability (4) takes the elevation angle in degrees, with the sign of
  Al-Hourani et al. (2014), 1 / (1 + a exp(-b (theta - a))), which grows with the angle;
- the collection time (9)-(10) has two readings: ``"volume"``, ceil(Q_c S_p / (R delta))
  slots, and ``"per-packet"``, Q_c ceil(S_p / (R delta)) slots (the literal one);
- an amount of slots within 1e-9 of a whole number counts as that whole number, so that
  round-off does not add a slot;
- energy is mAh x 3.6 x V.
"""

from __future__ import annotations

import math

from milp_uav.scenario import DataParams, RadioParams, RotorParams, Scenario, UavParams

# Slots within this amount above a whole number are rounded down to it (round-off only).
WHOLE_SLOT_SLACK = 1e-9


def slant_distance_m(horizontal_offset_m: float, altitude_m: float) -> float:
    """Distance from a UAV at altitude H to a CH on the ground at a horizontal offset."""
    return math.hypot(horizontal_offset_m, altitude_m)


def elevation_deg(altitude_m: float, slant_m: float) -> float:
    """theta = (180 / pi) arcsin(H / d), in degrees (after eq. 5)."""
    return math.degrees(math.asin(min(1.0, altitude_m / slant_m)))


def los_probability(theta_deg: float, a: float, b: float) -> float:
    """Pr_LoS = 1 / (1 + a exp(-b (theta - a))) (eq. 4, Al-Hourani's sign)."""
    exponent = -b * (theta_deg - a)
    if exponent > 700.0:  # exp would overflow: the probability is 0 to double precision
        return 0.0
    return 1.0 / (1.0 + a * math.exp(exponent))


def free_space_loss_db(slant_m: float, radio: RadioParams) -> float:
    """20 log(4 pi f_c / V) + 20 log(d), the part of eq. 5 before beta_m, dB."""
    # a sum of logarithms of positive numbers: no product to overflow or underflow
    return 20.0 * (
        math.log10(4.0 * math.pi)
        + math.log10(radio.carrier_frequency_hz)
        + math.log10(slant_m)
        - math.log10(radio.speed_of_light_mps)
    )


def path_loss_db(horizontal_offset_m: float, altitude_m: float, radio: RadioParams) -> float:
    """Average path loss Lambda = Pr_LoS l_LoS + (1 - Pr_LoS) l_NLoS, dB (eqs. 3 and 5)."""
    d = slant_distance_m(horizontal_offset_m, altitude_m)
    free_space = free_space_loss_db(d, radio)
    p_los = los_probability(elevation_deg(altitude_m, d), radio.los_a, radio.los_b)
    return free_space + p_los * radio.excess_loss_los_db + (1.0 - p_los) * radio.excess_loss_nlos_db


def rate_bps(horizontal_offset_m: float, altitude_m: float, radio: RadioParams) -> float:
    """R = W log2(1 + 10^(P/10) / sigma^2) with P = P_CH - Lambda (eqs. 6 and 8), bit/s."""
    received_dbm = radio.ch_power_dbm - path_loss_db(horizontal_offset_m, altitude_m, radio)
    snr_db = received_dbm - radio.noise_power_dbm
    snr = 10.0 ** (snr_db / 10.0) if snr_db < 3000.0 else math.inf
    return radio.bandwidth_hz * math.log2(1.0 + snr)


def ch_bits(data: DataParams, packets: int | None = None) -> float:
    """Data volume of one CH, Q_c S_p, in bits (S_p in KByte times bits per KByte); Q_c is
    ``packets`` when given (a CH's own volume), else the scenario's packets per CH."""
    q = data.packets_per_ch if packets is None else packets
    return _real(q) * data.packet_size_kbyte * _real(data.bits_per_kbyte)


def _real(n: int) -> float:
    """An integer as a float; infinity beyond the float range (instead of an exception)."""
    try:
        return float(n)
    except OverflowError:
        return math.inf


def _whole_slots(amount: float) -> float:
    if not math.isfinite(amount):
        return math.inf
    # any data at all takes a slot, however fast the link
    return float(max(math.ceil(amount - WHOLE_SLOT_SLACK), 1)) if amount > 0 else 0.0


def collection_slots(rate: float, data: DataParams, packets: int | None = None) -> float:
    """Slots to upload one CH's Q_c packets at rate R (eqs. 9-10), in the scenario's reading
    (Q_c = ``packets`` when given)."""
    per_slot = rate * data.slot_s  # bits uploaded per slot
    if not per_slot > 0.0:
        return math.inf
    packet_bits = data.packet_size_kbyte * _real(data.bits_per_kbyte)
    if data.collection_time_model == "per-packet":
        q = data.packets_per_ch if packets is None else packets
        return _real(q) * _whole_slots(packet_bits / per_slot)
    return _whole_slots(ch_bits(data, packets) / per_slot)


def collection_time_s(
    horizontal_offset_m: float, scenario: Scenario, packets: int | None = None
) -> float:
    """Time in s to collect a CH's data hovering at a horizontal offset from it (eq. 10 x delta);
    ``packets``: the CH's own Q_c, else the scenario's."""
    rate = rate_bps(horizontal_offset_m, scenario.uav.altitude_m, scenario.radio)
    return collection_slots(rate, scenario.data, packets) * scenario.data.slot_s


def flight_time_s(distance_m: float, speed_mps: float) -> float:
    """T_f delta = ||q' - q|| / v_u, in s (eq. 12)."""
    return distance_m / speed_mps


def propulsion_power_w(speed_mps: float, rotor: RotorParams) -> float:
    """P_prop(v), W (eq. 13):

    zeta_I (sqrt(1 + v^4 / (4 v0^4)) - v^2 / (2 v0^2))^(1/2) + zeta_B (1 + 3 v^2 / U_tip^2)
    + d0 psi r A v^3 / 2.
    """
    # ratios first, then products (which may reach infinity, but never raise)
    v = speed_mps
    r0 = v / rotor.mean_induced_velocity_mps
    w = r0 * r0 / 2.0  # v^2 / (2 v0^2)
    # sqrt(sqrt(1 + w^2) - w) loses its digits to cancellation at high speed; with
    # w = sinh(u), sqrt(1 + w^2) - w = cosh(u) - sinh(u) = exp(-u), exactly and stably
    induced = rotor.induced_power_w * math.exp(-0.5 * math.asinh(w))
    r_tip = v / rotor.tip_speed_mps
    blade = rotor.blade_profile_power_w * (1.0 + 3.0 * r_tip * r_tip)
    parasite = (
        rotor.fuselage_drag_ratio
        * rotor.air_density_kgpm3
        * rotor.rotor_solidity
        * rotor.rotor_disc_area_m2
        * v
        * v
        * v
        / 2.0
    )
    return induced + blade + parasite


def hover_power_w(rotor: RotorParams) -> float:
    """P_hov = P_prop(0) (eq. 14; equal to zeta_B + zeta_I)."""
    return propulsion_power_w(0.0, rotor)


def energy_j(power_w: float, duration_s: float) -> float:
    """E = P T (eq. 15)."""
    return power_w * duration_s


def usable_energy_j(uav: UavParams) -> float:
    """S_u(0) - S_min in J: the battery above the reserve, mAh x 3.6 x V (P1.b, P4.d)."""
    return (uav.battery_mah - uav.reserve_mah) * 3.6 * uav.battery_voltage_v
