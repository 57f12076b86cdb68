"""The scenario: every parameter of the paper's system model, validated and immutable.

Defaults are the paper's Table I. What the paper leaves open (dock position,
battery voltage, safety reserve, bits per KByte, the rotor constants of Zeng et
al. 2019, the reading of the collection-time equation) is an explicit parameter
here, documented beside its default; ``formulations/physics.md`` explains each
choice.

A scenario is written in TOML with one table per group::

    seed = 1
    [field]
    n_sensors = 2000
    [uav]
    speed_mps = 30.0

``Scenario.from_toml`` reads such a file (every key optional, unknown keys
rejected), ``with_overrides`` applies ``--set key=value`` strings, where the key
is either dotted (``uav.speed_mps``) or a parameter name that is unique across
groups (``speed_mps``).
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, get_type_hints

from milp_uav.errors import ScenarioError
from milp_uav.io import parse_toml, read_text_file

DEFAULT_SCENARIO_NAME = "paper-default.toml"

# Upper limits on sizes, so that a typo (10**18 sensors) is refused before it allocates
# memory: each is far above the paper's scale (2,000 sensors, 5 km, 240 s in 0.1 s slots).
MAX_SENSORS = 200_000  # a city-size field (the scaling benchmark goes to 128,000)
MAX_DOCKS = 10_000
MAX_SIDE_M = 1.0e6  # a 1,000 km square
MAX_UAVS = 10_000  # the OR-Tools routers allocate one vehicle per UAV allowed
MAX_TIME_SLOTS = 10_000_000  # the trajectory check samples every slot of the mission
MAX_SEED = 2**63 - 1  # a signed 64-bit integer, which every JSON reader can hold
MAX_HOVER_RADIUS_M = 1.0e5  # the hover offsets are tabulated every 5 cm up to the radius
MAX_ROTOR_SPEED_MPS = 1.0e4  # far above any rotor; beyond, eq. 13 overflows


def param(
    default: Any,
    doc: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with its documentation and its admissible range."""
    return field(
        default=default,
        metadata={"doc": doc, "gt": gt, "ge": ge, "le": le, "choices": choices},
    )


@dataclass(frozen=True)
class _Group:
    """Shared validation for the parameter groups (checked in ``__post_init__``)."""

    group_name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        hints = get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            _check_value(f"{self.group_name}.{f.name}", value, hints[f.name], f.metadata)
            if getattr(hints[f.name], "__origin__", None) is tuple:  # points, as float pairs
                value = tuple((float(x), float(y)) for x, y in value)
                object.__setattr__(self, f.name, value)
            if isinstance(value, int) and float in getattr(
                hints[f.name], "__args__", (hints[f.name],)
            ):
                object.__setattr__(self, f.name, float(value))  # 2500 and 2500.0 are one value
        self._check_relations()

    def _check_relations(self) -> None:
        """Checks that involve several fields of the group."""


def _type_name(value: Any) -> str:
    return type(value).__name__


def _shown(value: Any) -> str:
    """A value for a one-line message: huge integers and long strings are abridged."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 100:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # beyond Python's limit on converting integers to text
            return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _as_float(value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:  # an integer beyond the range of a float
        return math.inf


def _check_value(key: str, value: Any, hint: Any, meta: Any) -> None:
    optional = type(None) in getattr(hint, "__args__", ())
    if value is None:
        if optional:
            return
        raise ScenarioError(f"{key}: a value is required", key=key)
    base = next((a for a in getattr(hint, "__args__", (hint,)) if a is not type(None)), hint)
    if getattr(hint, "__origin__", None) is tuple:
        _check_points(key, value)
        return
    if base is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(
                f"{key}: expected a number, got {_shown(value)} ({_type_name(value)})", key=key
            )
        if not math.isfinite(_as_float(value)):
            raise ScenarioError(f"{key}: must be finite, got {_shown(value)}", key=key)
    elif base is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(
                f"{key}: expected an integer, got {_shown(value)} ({_type_name(value)})", key=key
            )
    elif base is str:
        if not isinstance(value, str):
            raise ScenarioError(
                f"{key}: expected a string, got {_shown(value)} ({_type_name(value)})", key=key
            )
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ScenarioError(
                f"{key}: must be one of {', '.join(choices)}; got {_shown(value)}", key=key
            )
        return
    for bound, holds in (
        ("gt", lambda b: value > b),
        ("ge", lambda b: value >= b),
        ("le", lambda b: value <= b),
    ):
        if meta.get(bound) is not None and not holds(meta[bound]):
            sign = {"gt": ">", "ge": ">=", "le": "<="}[bound]
            raise ScenarioError(
                f"{key}: must be {sign} {_bound_text(meta[bound])}, got {_shown(value)}", key=key
            )


def _check_points(key: str, value: Any) -> None:
    """A list of [x, y] pairs of finite numbers (at most MAX_DOCKS)."""
    if not isinstance(value, list | tuple):
        raise ScenarioError(
            f"{key}: expected a list of [x, y] pairs, got {_shown(value)} ({_type_name(value)})",
            key=key,
        )
    if len(value) > MAX_DOCKS:
        raise ScenarioError(f"{key}: {len(value):,} points; at most {MAX_DOCKS:,}", key=key)
    for k, point in enumerate(value):
        if (
            not isinstance(point, list | tuple)
            or len(point) != 2
            or any(isinstance(c, bool) or not isinstance(c, int | float) for c in point)
            or not all(math.isfinite(_as_float(c)) for c in point)
        ):
            raise ScenarioError(
                f"{key}[{k}]: expected [x, y], two finite numbers, got {_shown(point)}", key=key
            )


def _bound_text(bound: float) -> str:
    return f"{int(bound):,}" if float(bound).is_integer() and abs(bound) >= 10_000 else f"{bound:g}"


def admissible_range(meta: Any) -> str:
    """The range a parameter's metadata admits, as text ('> 0', '1 to 100,000'), or ''."""
    low = (
        f"> {_bound_text(meta['gt'])}"
        if meta.get("gt") is not None
        else f">= {_bound_text(meta['ge'])}"
        if meta.get("ge") is not None
        else ""
    )
    if meta.get("le") is None:
        return low
    high = f"<= {_bound_text(meta['le'])}"
    return f"{low}, {high}" if low else high


@dataclass(frozen=True)
class FieldParams(_Group):
    """The sensor field (Section V): sensors uniform in a rectangle, and the dock."""

    group_name: ClassVar[str] = "field"

    n_sensors: int = param(2000, "number of sensors M", ge=1, le=MAX_SENSORS)
    width_m: float = param(5000.0, "width of the area (x), m", gt=0, le=MAX_SIDE_M)
    height_m: float = param(5000.0, "height of the area (y), m", gt=0, le=MAX_SIDE_M)
    dock_x_m: float | None = param(
        None,
        "dock x position, m; omitted: the centre of the area (the paper does not give it; "
        "from a corner, far CHs are unreachable within a 140 s deadline)",
    )
    dock_y_m: float | None = param(None, "dock y position, m; omitted: the centre of the area")
    docks: tuple[tuple[float, float], ...] = param(
        (),
        "several docks as [[x, y], ...] in m (each UAV starts and lands at its own dock); "
        "omitted: the one dock of dock_x_m/dock_y_m [at most 10,000 docks]",
    )
    dock_grid_m: float | None = param(
        None,
        "a dock at the centre of every square cell of this side, m (for studies); omitted: no grid",
        gt=0,
    )

    def _check_relations(self) -> None:
        single = self.dock_x_m is not None or self.dock_y_m is not None
        given = [
            k
            for k, v in (
                ("dock_x_m/dock_y_m", single),
                ("docks", bool(self.docks)),
                ("dock_grid_m", self.dock_grid_m is not None),
            )
            if v
        ]
        if len(given) > 1:
            raise ScenarioError(
                f"field: give the docks one way, not {' and '.join(given)}",
                key="field.docks" if self.docks else "field.dock_grid_m",
            )
        if self.dock_grid_m is not None:
            cells = math.ceil(self.width_m / self.dock_grid_m) * math.ceil(
                self.height_m / self.dock_grid_m
            )
            if cells > MAX_DOCKS:
                raise ScenarioError(
                    f"field.dock_grid_m: {self.dock_grid_m:g} m cells make {cells:,} docks; at "
                    f"most {MAX_DOCKS:,}",
                    key="field.dock_grid_m",
                )
        for k, (x, y) in enumerate(self.dock_positions):
            if not (0.0 <= x <= self.width_m and 0.0 <= y <= self.height_m):
                key = "field.docks" if self.docks else "field.dock_x_m"
                which = f"dock {k} " if self.docks else "the dock "
                raise ScenarioError(
                    f"{key}: {which}({x:g}, {y:g}) lies outside the "
                    f"{self.width_m:g} x {self.height_m:g} m area",
                    key=key,
                )

    @property
    def dock_positions(self) -> tuple[tuple[float, float], ...]:
        """Every dock (x, y) in m, in order (dock k of a plan is this k-th entry)."""
        if self.docks:
            return self.docks
        if self.dock_grid_m is not None:
            step = self.dock_grid_m
            nx, ny = math.ceil(self.width_m / step), math.ceil(self.height_m / step)
            # the centre of each cell, clipped to the area for a last partial cell
            return tuple(
                (min((i + 0.5) * step, self.width_m), min((j + 0.5) * step, self.height_m))
                for j in range(ny)
                for i in range(nx)
            )
        x = self.width_m / 2 if self.dock_x_m is None else self.dock_x_m
        y = self.height_m / 2 if self.dock_y_m is None else self.dock_y_m
        return ((float(x), float(y)),)

    @property
    def n_docks(self) -> int:
        return len(self.dock_positions)

    @property
    def dock(self) -> tuple[float, float]:
        """The one dock (x, y) in m (the centre of the area unless set).

        A step that knows one dock only asks for this; with several docks it refuses in one
        line rather than plan from the wrong dock.
        """
        docks = self.dock_positions
        if len(docks) > 1:
            raise ScenarioError(
                f"field: this step plans from one dock only; the scenario has {len(docks)} "
                "(field.docks / field.dock_grid_m)",
                key="field.docks",
            )
        return docks[0]


@dataclass(frozen=True)
class ClusterParams(_Group):
    """Cluster-head placement (problem P2)."""

    group_name: ClassVar[str] = "cluster"

    range_m: float = param(600.0, "sensor-to-CH range d_th (eq. 2, P2.a), m", gt=0)
    capacity: int = param(120, "most sensors per CH, F (P2.b)", ge=1, le=MAX_SENSORS)


@dataclass(frozen=True)
class RadioParams(_Group):
    """The CH-to-UAV air-to-ground channel (eqs. 3-8) and the SN-to-CH link (eqs. 1-2)."""

    group_name: ClassVar[str] = "radio"

    carrier_frequency_hz: float = param(2.0e9, "carrier frequency f_c, Hz", gt=0)
    speed_of_light_mps: float = param(3.0e8, "speed of light V, m/s", gt=0)
    los_a: float = param(9.61, "environment constant a of eq. 4 (urban, Al-Hourani 2014)", gt=0)
    los_b: float = param(0.16, "environment constant b of eq. 4 (urban, Al-Hourani 2014)", gt=0)
    excess_loss_los_db: float = param(1.0, "excess path loss beta_LoS (eq. 5), dB", ge=0)
    excess_loss_nlos_db: float = param(20.0, "excess path loss beta_NLoS (eq. 5), dB", ge=0)
    ch_power_dbm: float = param(0.0, "CH transmit power P_CH (eq. 6), dBm")
    noise_power_dbm: float = param(-109.0, "noise power sigma^2, dBm")
    bandwidth_hz: float = param(10.0e6, "channel bandwidth W (eq. 8), Hz", gt=0)
    path_loss_exponent: float = param(2.7, "SN-to-CH path-loss exponent alpha (eqs. 1-2)", gt=0)


@dataclass(frozen=True)
class DataParams(_Group):
    """The data each CH holds and how its upload time is counted (eqs. 9-10)."""

    group_name: ClassVar[str] = "data"

    packets_per_ch: int = param(50_000, "packets per CH, Q_c", ge=1, le=10**12)
    packet_size_kbyte: float = param(1.0, "packet size S_p, KByte", gt=0)
    bits_per_kbyte: int = param(
        8192, "bits in one KByte (8 x 1024; the paper does not say)", ge=1, le=10**6
    )
    slot_s: float = param(0.1, "time slot delta, s", gt=0)
    collection_time_model: str = param(
        "volume",
        "reading of eqs. 9-10: 'volume' = ceil(Q_c S_p / (R delta)) slots (about 4.2 s "
        "above a CH); 'per-packet' = Q_c ceil(S_p / (R delta)) slots, the literal reading "
        "(5,000 s, which no 140 s deadline admits)",
        choices=("volume", "per-packet"),
    )

    @property
    def packet_bits(self) -> float:
        """Packet size S_p in bits."""
        return self.packet_size_kbyte * self.bits_per_kbyte

    @property
    def ch_bits(self) -> float:
        """Data volume of one CH, Q_c S_p, in bits."""
        return self.packets_per_ch * self.packet_bits


@dataclass(frozen=True)
class UavParams(_Group):
    """The rotary-wing UAVs: flight, battery, and where they may hover."""

    group_name: ClassVar[str] = "uav"

    altitude_m: float = param(100.0, "flight and hover altitude H, m", gt=0)
    speed_mps: float = param(30.0, "cruise speed v_u, m/s", gt=0)
    max_speed_mps: float = param(30.0, "speed limit v_max (P1.e), m/s", gt=0)
    battery_mah: float = param(3500.0, "battery capacity S_u(0), mAh", gt=0)
    battery_voltage_v: float = param(
        11.1, "battery voltage for mAh to J (a 3S pack; the paper does not say), V", gt=0
    )
    reserve_mah: float = param(0.0, "safety reserve S_min kept in the battery, mAh", ge=0)
    hover_radius_m: float = param(
        0.0,
        "how far from the point above its CH a UAV may hover ('Range' variant), m",
        ge=0,
        le=MAX_HOVER_RADIUS_M,
    )
    safety_distance_m: float = param(0.0, "least separation between UAVs d_safe (P1.d), m", ge=0)
    speed_profile: str = param(
        "fixed",
        "'fixed': every leg at the cruise speed v_u (the paper); 'optimal': each leg's speed "
        "chosen between uav.min_speed_mps and v_max for the least energy that keeps the "
        "deadlines (formulations/speed.md)",
        choices=("fixed", "optimal"),
    )
    min_speed_mps: float = param(
        10.0,
        "least flight speed with speed_profile 'optimal', m/s; at least the power curve's "
        "inflection point (about 4.1 m/s), where P(v) turns convex",
        gt=0,
    )

    def _check_relations(self) -> None:
        if self.reserve_mah >= self.battery_mah:
            raise ScenarioError(
                f"uav.reserve_mah: the reserve ({self.reserve_mah:g} mAh) must be below the "
                f"battery capacity ({self.battery_mah:g} mAh)",
                key="uav.reserve_mah",
            )
        if self.speed_profile == "optimal":
            self._check_optimal_speeds()
        if self.speed_mps > self.max_speed_mps:
            raise ScenarioError(
                f"uav.speed_mps: the cruise speed ({self.speed_mps:g} m/s) exceeds "
                f"uav.max_speed_mps ({self.max_speed_mps:g} m/s)",
                key="uav.speed_mps",
            )

    def _check_optimal_speeds(self) -> None:
        if self.min_speed_mps > self.max_speed_mps:
            raise ScenarioError(
                f"uav.min_speed_mps: the least speed ({self.min_speed_mps:g} m/s) exceeds "
                f"uav.max_speed_mps ({self.max_speed_mps:g} m/s)",
                key="uav.min_speed_mps",
            )
        # Both would need the speed profile inside their own searches (hover points, and
        # departures that keep d_safe); until then they stay with the paper's fixed speed.
        for key, value in (
            ("hover_radius_m", self.hover_radius_m),
            ("safety_distance_m", self.safety_distance_m),
        ):
            if value > 0:
                raise ScenarioError(
                    f"uav.speed_profile: 'optimal' needs uav.{key} = 0 (got {value:g}); "
                    "use speed_profile 'fixed' with it",
                    key="uav.speed_profile",
                )

    @property
    def battery_j(self) -> float:
        """Battery capacity S_u(0) in J (mAh x 3.6 x V)."""
        return mah_to_joules(self.battery_mah, self.battery_voltage_v)

    @property
    def reserve_j(self) -> float:
        """Safety reserve S_min in J."""
        return mah_to_joules(self.reserve_mah, self.battery_voltage_v)

    @property
    def usable_energy_j(self) -> float:
        """Energy a UAV may spend on its mission, S_u(0) - S_min, in J (P4.d)."""
        return self.battery_j - self.reserve_j


@dataclass(frozen=True)
class RotorParams(_Group):
    """Rotary-wing propulsion constants of Zeng, Xu and Zhang (2019), used by eq. 13."""

    group_name: ClassVar[str] = "rotor"

    blade_profile_power_w: float = param(79.86, "blade profile power P0 (zeta_B), W", ge=0)
    induced_power_w: float = param(88.63, "induced power in hover Pi (zeta_I), W", ge=0)
    tip_speed_mps: float = param(
        120.0, "rotor blade tip speed U_tip, m/s", gt=0, le=MAX_ROTOR_SPEED_MPS
    )
    mean_induced_velocity_mps: float = param(
        4.03, "mean rotor induced velocity v0, m/s", gt=0, le=MAX_ROTOR_SPEED_MPS
    )
    fuselage_drag_ratio: float = param(0.6, "fuselage drag ratio d0", ge=0)
    air_density_kgpm3: float = param(1.225, "air density rho (psi), kg/m^3", gt=0)
    rotor_solidity: float = param(0.05, "rotor solidity s (r)", gt=0)
    rotor_disc_area_m2: float = param(0.503, "rotor disc area A, m^2", gt=0)


@dataclass(frozen=True)
class MissionParams(_Group):
    """Deadlines, mission time and fleet (P1.c, P4.b-P4.d)."""

    group_name: ClassVar[str] = "mission"

    deadline_s: float = param(
        140.0, "deadline T_d,c of every CH, counted from the mission start (eq. 11), s", gt=0
    )
    mission_time_s: float = param(240.0, "mission time T_F: every UAV back at the dock, s", gt=0)
    max_uavs: int | None = param(
        None, "fleet limit; omitted: as many UAVs as needed", ge=1, le=MAX_UAVS
    )
    max_uavs_per_dock: int | None = param(
        None, "most UAVs from any one dock; omitted: no limit per dock", ge=1, le=MAX_UAVS
    )


def mah_to_joules(mah: float, voltage_v: float) -> float:
    """Battery energy in J of a capacity in mAh at a voltage: mAh x 3.6 x V."""
    return mah * 3.6 * voltage_v


_GROUPS: dict[str, type[_Group]] = {
    "field": FieldParams,
    "cluster": ClusterParams,
    "radio": RadioParams,
    "data": DataParams,
    "uav": UavParams,
    "rotor": RotorParams,
    "mission": MissionParams,
}
_TOP_LEVEL = ("name", "seed")


@dataclass(frozen=True)
class Scenario:
    """All parameters of one scenario; defaults are the paper's Table I."""

    name: str = "paper-default"
    seed: int = 1
    field: FieldParams = dataclasses.field(default_factory=FieldParams)
    cluster: ClusterParams = dataclasses.field(default_factory=ClusterParams)
    radio: RadioParams = dataclasses.field(default_factory=RadioParams)
    data: DataParams = dataclasses.field(default_factory=DataParams)
    uav: UavParams = dataclasses.field(default_factory=UavParams)
    rotor: RotorParams = dataclasses.field(default_factory=RotorParams)
    mission: MissionParams = dataclasses.field(default_factory=MissionParams)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}", key="name")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed <= MAX_SEED
        ):
            raise ScenarioError(
                f"seed: expected a non-negative integer up to 2**63 - 1, got {_shown(self.seed)}",
                key="seed",
            )
        for group_name, cls in _GROUPS.items():
            if not isinstance(getattr(self, group_name), cls):
                raise ScenarioError(f"{group_name}: expected a {cls.__name__}")
        slots = self.mission.mission_time_s / self.data.slot_s
        if slots > MAX_TIME_SLOTS:
            raise ScenarioError(
                f"mission.mission_time_s: {self.mission.mission_time_s:g} s in slots of "
                f"data.slot_s = {self.data.slot_s:g} s makes {slots:.3g} time slots; at most "
                f"{MAX_TIME_SLOTS:,}",
                key="mission.mission_time_s",
            )

    # -- reading and writing ---------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str | None = None) -> Scenario:
        """Build a scenario from nested dicts as read from TOML; every key is optional.

        Unknown keys and bad values raise :class:`ScenarioError` naming the key
        (and ``source``, the file, when given).
        """
        try:
            return cls._from_dict(data)
        except ScenarioError as err:
            if source is None:
                raise
            raise ScenarioError(f"{source}: {err}", key=err.key) from None

    @classmethod
    def _from_dict(cls, data: dict[str, Any]) -> Scenario:
        if not isinstance(data, dict):
            raise ScenarioError(f"a scenario must be a table of groups, got {_type_name(data)}")
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key in _TOP_LEVEL:
                kwargs[key] = value
            elif key in _GROUPS:
                kwargs[key] = _group_from_dict(key, value)
            else:
                raise ScenarioError(f"unknown key '{key}'{_suggest(key)}", key=key)
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file; errors name the file and, where found, the line."""
        path = Path(path)
        text = read_text_file(path, error=ScenarioError, kind="scenario file")
        return cls.from_toml_text(text, source=str(path))

    @classmethod
    def from_toml_text(cls, text: str, *, source: str = "<scenario>") -> Scenario:
        """Parse a scenario from TOML text; ``source`` names it in error messages."""
        data = parse_toml(text, source, error=ScenarioError)
        try:
            return cls._from_dict(data)
        except ScenarioError as err:
            line = _locate_key_line(text, err.key) if err.key else None
            where = f"{source}:{line}" if line else source
            raise ScenarioError(f"{where}: {err}", key=err.key) from None

    @classmethod
    def default(cls) -> Scenario:
        """The embedded default scenario, ``instances/paper-default.toml``."""
        return cls.from_toml(default_scenario_path())

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dicts; optional values that are unset are left out (TOML has no null)."""
        out: dict[str, Any] = {"name": self.name, "seed": self.seed}
        for group_name in _GROUPS:
            group = getattr(self, group_name)
            out[group_name] = {
                f.name: getattr(group, f.name)
                for f in dataclasses.fields(group)
                if getattr(group, f.name) is not None and getattr(group, f.name) != ()
            }
        return out

    def to_toml(self) -> str:
        """The scenario as TOML text that ``from_toml_text`` reads back to an equal scenario."""
        d = self.to_dict()
        lines = [f"name = {_toml_value(d['name'])}", f"seed = {d['seed']}"]
        for group_name in _GROUPS:
            lines.append("")
            lines.append(f"[{group_name}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in d[group_name].items())
        return "\n".join(lines) + "\n"

    # -- overrides -------------------------------------------------------------------------

    def replace(self, **changes: Any) -> Scenario:
        """A copy with parameters changed by name (dotted or unique leaf names).

        ``scenario.replace(battery_mah=2500, **{"mission.deadline_s": 100})``
        """
        data = self.to_dict()
        for key, value in changes.items():
            group_name, name = resolve_key(key)
            if group_name is None:
                data[name] = value
            else:
                data[group_name][name] = value
        return Scenario.from_dict(data)

    def with_overrides(self, assignments: list[str]) -> Scenario:
        """Apply ``key=value`` strings (the ``--set`` option); values are read as TOML."""
        changes: dict[str, Any] = {}
        for text in assignments:
            key, sep, raw = text.partition("=")
            key, raw = key.strip(), raw.strip()
            if not sep or not key:
                raise ScenarioError(f"--set {text!r}: expected key=value", key=key or None)
            changes[key] = _parse_override_value(key, raw)
        try:
            return self.replace(**changes)
        except ScenarioError as err:
            raise ScenarioError(f"--set: {err}", key=err.key) from None


def resolve_key(key: str) -> tuple[str | None, str]:
    """Map a dotted or unique leaf key to (group, name); top-level keys give (None, name)."""
    if key in _TOP_LEVEL:
        return None, key
    if "." in key:
        group_name, _, name = key.partition(".")
        cls = _GROUPS.get(group_name)
        if cls is None:
            raise ScenarioError(f"unknown key '{key}'{_suggest(group_name)}", key=key)
        if name not in {f.name for f in dataclasses.fields(cls)}:
            raise ScenarioError(f"unknown key '{key}'{_suggest(name, group_name)}", key=key)
        return group_name, name
    owners = [g for g, cls in _GROUPS.items() if key in {f.name for f in dataclasses.fields(cls)}]
    if not owners:
        raise ScenarioError(f"unknown key '{key}'{_suggest(key)}", key=key)
    if len(owners) > 1:
        spelled = ", ".join(f"{g}.{key}" for g in owners)
        raise ScenarioError(f"key '{key}' is ambiguous; write one of {spelled}", key=key)
    return owners[0], key


def parameter_docs() -> list[tuple[str, Any, str]]:
    """Every parameter as (dotted key, default, doc), for help texts and the README."""
    rows: list[tuple[str, Any, str]] = [
        ("name", "paper-default", "scenario name, informative"),
        ("seed", 1, "seed of the sensor field and of every randomised method [>= 0, <= 2**63 - 1]"),
    ]
    for group_name, cls in _GROUPS.items():
        for f in dataclasses.fields(cls):
            bounds = admissible_range(f.metadata)
            doc = f.metadata["doc"] + (f" [{bounds}]" if bounds else "")
            if group_name == "mission" and f.name == "mission_time_s":
                doc += f"; at most {MAX_TIME_SLOTS:,} slots of data.slot_s"
            rows.append((f"{group_name}.{f.name}", f.default, doc))
    return rows


def default_scenario_path() -> Path:
    """Where the embedded default scenario lives: packaged data, else the source checkout."""
    packaged = resources.files("milp_uav").joinpath("data", DEFAULT_SCENARIO_NAME)
    if packaged.is_file():
        return Path(str(packaged))
    checkout = Path(__file__).resolve().parent.parent / "instances" / DEFAULT_SCENARIO_NAME
    if checkout.is_file():
        return checkout
    raise ScenarioError(
        f"the embedded default scenario {DEFAULT_SCENARIO_NAME} is missing from the installation"
    )


# -- helpers -------------------------------------------------------------------------------


def _group_from_dict(group_name: str, value: Any) -> _Group:
    cls = _GROUPS[group_name]
    if not isinstance(value, dict):
        raise ScenarioError(
            f"{group_name}: expected a table [{group_name}], got {value!r}", key=group_name
        )
    names = {f.name for f in dataclasses.fields(cls)}
    for key in value:
        if key not in names:
            dotted = f"{group_name}.{key}"
            raise ScenarioError(f"unknown key '{dotted}'{_suggest(key, group_name)}", key=dotted)
    return cls(**value)


def _suggest(key: str, group_name: str | None = None) -> str:
    import difflib

    if group_name is not None:
        candidates = [f.name for f in dataclasses.fields(_GROUPS[group_name])]
    else:
        candidates = [*_TOP_LEVEL, *_GROUPS]
        candidates += [f.name for cls in _GROUPS.values() for f in dataclasses.fields(cls)]
    close = difflib.get_close_matches(key, candidates, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _parse_override_value(key: str, raw: str) -> Any:
    if raw.lower() in ("none", "null", ""):
        return None
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw  # a bare word, e.g. collection_time_model=volume
    except RecursionError:
        raise ScenarioError(f"--set {key}: the value is nested too deeply", key=key) from None
    except ValueError:  # Python's limit on the digits of an integer
        raise ScenarioError(
            f"--set {key}: an integer of more than {sys.get_int_max_str_digits()} digits",
            key=key,
        ) from None


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return str(value)


def _locate_key_line(text: str, dotted_key: str) -> int | None:
    """Line of ``group.key`` (or of the table ``[group]``, or a top-level key) in TOML text."""
    group_name, _, key = dotted_key.rpartition(".")
    table_line: int | None = None
    current = ""
    for number, line in enumerate(text.splitlines(), start=1):
        code = line.split("#", 1)[0].strip()
        header = re.fullmatch(r"\[\s*([A-Za-z0-9_.-]+)\s*\]", code)
        if header:
            current = header.group(1)
            if current == dotted_key:
                table_line = number
            continue
        if current == group_name and re.match(rf"{re.escape(key)}\s*=", code):
            return number
        if not current and re.match(rf"{re.escape(dotted_key)}\s*=", code):
            return number
    return table_line
