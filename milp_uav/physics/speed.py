"""Flight speed as a decision: the least-energy speeds of one route (formulations/speed.md).

A leg of length d flown at speed v takes d / v and costs d P(v) / v (eq. 13 per metre).
Above the power curve's inflection point (about 4.1 m/s with the Zeng constants) P is
convex, so a leg's energy t P(d / t) is convex in its duration t (the perspective of a
convex function): with a floor ``min_speed`` at or above that point, the least-energy
speeds of a route whose order is fixed solve a convex program in the leg times,

    min  sum_l d_l P(v_l) / v_l                                                   [SPEED.obj]
    s.t. sum_{l <= i} d_l / v_l <= A_i   (stop i's deadline; the last row: T_F)   [SPEED.prefix]
         min_speed <= v_l <= max_speed                                           [SPEED.box]

where A_i is the time stop i leaves for flying (its latest service start less the
collections before it). The per-metre cost P(v) / v is least at the *free speed* v_f
(the max-range speed, 18.3 m/s with the Zeng constants, clipped to the box). The KKT
conditions give every leg under the same multiplier the same speed (v P'(v) - P(v) is
the multiplier, increasing in v), so the optimum is a sequence of blocks of equal
speed, non-increasing along the route: the first block runs to the stop whose prefix
needs the highest average speed sum_{l <= i} d_l / A_i, at that speed if it exceeds v_f;
the rest repeats from there (the intensity rule of Yao, Demers and Shenker for jobs
released together, which is optimal for any convex cost). :func:`least_energy_speeds`
computes it in O(k^2) for k legs, compiled; no generic solver is needed per route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from milp_uav.errors import ScenarioError
from milp_uav.scenario import RotorParams, Scenario

SPEED_PROFILES = ("fixed", "optimal")
# Relative slack on a block's speed above max_speed (round-off on a route feasible at it).
_SPEED_TOL = 1e-9


@dataclass(frozen=True)
class PowerCurve:
    """P(v) of eq. 13 as five numbers (blade, tip speed, induced, v0, parasite factor)."""

    blade_w: float
    tip_speed_mps: float
    induced_w: float
    induced_velocity_mps: float
    parasite_w_s3pm3: float  # d0 rho s A / 2

    @classmethod
    def of(cls, rotor: RotorParams) -> PowerCurve:
        return cls(
            rotor.blade_profile_power_w,
            rotor.tip_speed_mps,
            rotor.induced_power_w,
            rotor.mean_induced_velocity_mps,
            0.5
            * rotor.fuselage_drag_ratio
            * rotor.air_density_kgpm3
            * rotor.rotor_solidity
            * rotor.rotor_disc_area_m2,
        )

    @property
    def coefficients(self) -> NDArray[np.float64]:
        return np.array(
            [
                self.blade_w,
                self.tip_speed_mps,
                self.induced_w,
                self.induced_velocity_mps,
                self.parasite_w_s3pm3,
            ]
        )

    def power_w(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        v = np.asarray(speed_mps, dtype=float)
        x = np.sqrt(1.0 + v**4 / (4.0 * self.induced_velocity_mps**4))
        y = v**2 / (2.0 * self.induced_velocity_mps**2)
        blade = self.blade_w * (1.0 + 3.0 * v**2 / self.tip_speed_mps**2)
        return blade + self.induced_w * np.sqrt(1.0 / (x + y)) + self.parasite_w_s3pm3 * v**3

    def convex_from_mps(self, up_to_mps: float) -> float:
        """The least speed from which P is convex up to ``up_to_mps`` (its inflection point).

        P'' is found by finite differences on a 1 cm/s grid; the inflection point is the
        last sign change below ``up_to_mps`` (0 when P is convex throughout).
        """
        v = np.arange(0.0, up_to_mps + 0.02, 0.01)
        p = self.power_w(v)
        second = p[2:] - 2.0 * p[1:-1] + p[:-2]
        concave = np.nonzero(second < -1e-12 * np.maximum(1.0, np.abs(p[1:-1])))[0]
        return 0.0 if concave.size == 0 else float(v[concave[-1] + 2])


@dataclass(frozen=True)
class SpeedModel:
    """What a route's speeds may be and what they cost: the box and the power curve."""

    curve: PowerCurve
    min_speed_mps: float
    max_speed_mps: float

    def __post_init__(self) -> None:
        if not 0 < self.min_speed_mps <= self.max_speed_mps:
            raise ScenarioError(
                f"uav.min_speed_mps: must be in (0, uav.max_speed_mps = "
                f"{self.max_speed_mps:g}], got {self.min_speed_mps:g}",
                key="uav.min_speed_mps",
            )
        floor = self.curve.convex_from_mps(self.max_speed_mps)
        if self.min_speed_mps < floor:
            raise ScenarioError(
                f"uav.min_speed_mps: {self.min_speed_mps:g} m/s lies where the power curve "
                f"is concave (below {floor:.2f} m/s), where least-energy speeds are no longer "
                "a convex problem; set it to at least that",
                key="uav.min_speed_mps",
            )

    @cached_property
    def free_speed_mps(self) -> float:
        """The speed in the box where energy per metre P(v) / v is least."""
        return _free_speed(self.curve, self.min_speed_mps, self.max_speed_mps)

    @cached_property
    def free_energy_per_metre_j(self) -> float:
        """P(v_f) / v_f: the least energy per metre in the box."""
        return float(self.energy_per_metre_j(self.free_speed_mps))

    def energy_per_metre_j(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        v = np.asarray(speed_mps, dtype=float)
        return self.curve.power_w(v) / v

    def least_energy_speeds(
        self, distances_m: ArrayLike, available_s: ArrayLike
    ) -> NDArray[np.float64]:
        """Each leg's least-energy speed; see :func:`least_energy_speeds`."""
        return least_energy_speeds(
            np.asarray(distances_m, dtype=float),
            np.asarray(available_s, dtype=float),
            self.free_speed_mps,
            self.max_speed_mps,
        )

    def flight_energy_j(self, distances_m: ArrayLike, speeds_mps: ArrayLike) -> float:
        """Energy of the legs flown at the given speeds, sum d P(v) / v."""
        d = np.asarray(distances_m, dtype=float)
        v = np.asarray(speeds_mps, dtype=float)
        return float(_flight_energy(d, v, self.curve.coefficients))


def speed_model(scenario: Scenario) -> SpeedModel | None:
    """The scenario's speed model: None when every leg is flown at the cruise speed."""
    uav = scenario.uav
    if uav.speed_profile == "fixed":
        return None
    return SpeedModel(PowerCurve.of(scenario.rotor), uav.min_speed_mps, uav.max_speed_mps)


def _free_speed(curve: PowerCurve, low: float, high: float) -> float:
    c = curve.coefficients

    def slope(v: float) -> float:  # d/dv (P / v) * v^2 = v P'(v) - P(v), increasing on the box
        h = 1e-6 * max(1.0, v)
        return v * (_power(v + h, c) - _power(v - h, c)) / (2 * h) - _power(v, c)

    if high - low < 1e-12 or slope(low) >= 0:
        return low
    if slope(high) <= 0:
        return high
    try:
        return float(brentq(slope, low, high, xtol=1e-12))
    except ValueError:  # pragma: no cover - the slope changes sign by the checks above
        res = minimize_scalar(lambda v: _power(v, c) / v, bounds=(low, high), method="bounded")
        return float(res.x)


@numba.njit(cache=True)
def _power(v: float, c: NDArray[np.float64]) -> float:
    """Eq. 13 with the induced term written as 1 / (x + y) (accurate at high speed)."""
    x = math.sqrt(1.0 + v**4 / (4.0 * c[3] ** 4))
    y = v**2 / (2.0 * c[3] ** 2)
    return c[0] * (1.0 + 3.0 * v**2 / c[1] ** 2) + c[2] * math.sqrt(1.0 / (x + y)) + c[4] * v**3


@numba.njit(cache=True)
def _flight_energy(d: NDArray[np.float64], v: NDArray[np.float64], c: NDArray[np.float64]) -> float:
    total = 0.0
    for leg in range(d.size):
        if d[leg] > 0.0:
            total += d[leg] * _power(v[leg], c) / v[leg]
    return total


@numba.njit(cache=True)
def _block_speeds(
    d: NDArray[np.float64],
    available: NDArray[np.float64],
    free: float,
    fastest: float,
    speeds: NDArray[np.float64],
) -> bool:
    """Fill ``speeds`` block by block [SPEED.block]; False when no speeds fit."""
    legs = d.size
    pos = 0
    used = 0.0
    while pos < legs:
        best = free
        bind = -1
        flown = 0.0
        block = 0.0
        for i in range(pos, legs):
            flown += d[i]
            if flown <= 0.0:
                continue
            slack = available[i] - used
            if slack <= 0.0:
                return False
            need = flown / slack
            if need >= best:
                best = need
                bind = i
                block = flown
        if bind < 0:
            for i in range(pos, legs):
                speeds[i] = free
            return True
        if best > fastest * (1.0 + _SPEED_TOL):
            return False
        best = min(best, fastest)
        for i in range(pos, bind + 1):
            speeds[i] = best
        used += block / best
        pos = bind + 1
    return True


def least_energy_speeds(
    distances_m: NDArray[np.float64],
    available_s: NDArray[np.float64],
    free_speed_mps: float,
    max_speed_mps: float,
) -> NDArray[np.float64]:
    """The least-energy speed of each leg of one route, in order [SPEED.prefix, SPEED.box].

    ``available_s[i]`` is the flight time the route may have used by the end of leg i
    (cumulative; the last entry is the return). Raises ValueError when even
    ``max_speed_mps`` misses a row.
    """
    d = np.ascontiguousarray(distances_m, dtype=float)
    a = np.ascontiguousarray(available_s, dtype=float)
    if d.shape != a.shape or d.ndim != 1:
        raise ValueError("one available time per leg")
    speeds = np.empty_like(d)
    if not _block_speeds(d, a, float(free_speed_mps), float(max_speed_mps), speeds):
        raise ValueError("no speeds up to the maximum keep the deadlines")
    return speeds
