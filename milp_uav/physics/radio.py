"""Radio links of the paper (eqs. 1-8): the SN range and the CH-to-UAV channel.

All functions are pure and vectorised: distances may be numpy arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from milp_uav.scenario import RadioParams

FloatArray = NDArray[np.float64]


def db_to_linear(db: ArrayLike) -> FloatArray:
    """10^(x/10): a power ratio (or a power in dBm to mW)."""
    with np.errstate(over="ignore"):  # beyond the float range: infinity
        return np.power(10.0, np.asarray(db, dtype=float) / 10.0)


def sn_snr(
    sn_power_dbm: float, distance_m: ArrayLike, noise_dbm: float, alpha: float
) -> FloatArray:
    """SNR at a CH of a sensor's signal, P_SN d^-alpha / sigma^2, linear (eq. 1)."""
    d = np.asarray(distance_m, dtype=float)
    return db_to_linear(sn_power_dbm - noise_dbm) * d ** (-alpha)


def sn_range_m(
    sn_power_dbm: float, noise_dbm: float, snr_threshold_db: float, alpha: float
) -> float:
    """Largest sensor-to-CH distance with SNR >= gamma_th (eq. 2).

    d_th = (P_SN / (sigma^2 gamma_th))^(1/alpha).
    """
    ratio = db_to_linear(sn_power_dbm - noise_dbm - snr_threshold_db)
    return float(ratio ** (1.0 / alpha))


def slant_distance_m(horizontal_m: ArrayLike, altitude_m: float) -> FloatArray:
    """Distance between a UAV at altitude H and a CH on the ground at a horizontal offset."""
    return np.hypot(np.asarray(horizontal_m, dtype=float), altitude_m)


def elevation_angle_deg(altitude_m: float, distance_m: ArrayLike) -> FloatArray:
    """Elevation angle theta = (180/pi) arcsin(H / d), in degrees (after eq. 5)."""
    d = np.asarray(distance_m, dtype=float)
    return np.degrees(np.arcsin(np.clip(altitude_m / d, -1.0, 1.0)))


def los_probability(elevation_deg: ArrayLike, a: float, b: float) -> FloatArray:
    """Line-of-sight probability 1 / (1 + a exp(-b (theta - a))), theta in degrees (eq. 4).

    The paper prints exp(b (theta - a)); the sign of Al-Hourani et al. 2014 is used,
    under which the probability grows with the elevation angle (and with the paper's
    sign, LoS would vanish right above a CH).
    """
    theta = np.asarray(elevation_deg, dtype=float)
    return 1.0 / (1.0 + a * np.exp(-b * (theta - a)))


def free_space_path_loss_db(distance_m: ArrayLike, radio: RadioParams) -> FloatArray:
    """20 log10(4 pi f_c / V) + 20 log10(d), the distance part of eq. 5, dB."""
    d = np.asarray(distance_m, dtype=float)
    wavenumber = 4.0 * np.pi * radio.carrier_frequency_hz / radio.speed_of_light_mps
    return 20.0 * np.log10(wavenumber) + 20.0 * np.log10(d)


def path_loss_db(distance_m: ArrayLike, altitude_m: float, radio: RadioParams) -> FloatArray:
    """Average air-to-ground path loss Pr_LoS l_LoS + Pr_NLoS l_NLoS, dB (eqs. 3-5)."""
    fspl = free_space_path_loss_db(distance_m, radio)
    p_los = los_probability(elevation_angle_deg(altitude_m, distance_m), radio.los_a, radio.los_b)
    return p_los * (fspl + radio.excess_loss_los_db) + (1.0 - p_los) * (
        fspl + radio.excess_loss_nlos_db
    )


def received_power_dbm(distance_m: ArrayLike, altitude_m: float, radio: RadioParams) -> FloatArray:
    """Power received at the UAV, P_CH - Lambda, dBm (eq. 6)."""
    return radio.ch_power_dbm - path_loss_db(distance_m, altitude_m, radio)


def snr(distance_m: ArrayLike, altitude_m: float, radio: RadioParams) -> FloatArray:
    """SNR at the UAV, linear: 10^(P/10) / sigma^2 with both in mW (before eq. 9)."""
    return db_to_linear(received_power_dbm(distance_m, altitude_m, radio) - radio.noise_power_dbm)


def rate_bps(distance_m: ArrayLike, altitude_m: float, radio: RadioParams) -> FloatArray:
    """Upload rate W log2(1 + SNR), bit/s (eq. 8)."""
    return radio.bandwidth_hz * np.log2(1.0 + snr(distance_m, altitude_m, radio))
