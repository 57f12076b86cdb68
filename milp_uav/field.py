"""Sensor fields: M sensors uniform in the area (Section V), or read from a user's file.

A field read from a file (:mod:`milp_uav.sensor_files`) may carry, per sensor, a data
volume (a count of packets of the scenario's size S_p) and a deadline, and the frame its
local metres came from (:class:`FieldFrame`), so that a plan can be written back in the
file's own coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.scenario import Scenario


@dataclass(frozen=True)
class FieldFrame:
    """How the field's local metres (the area starts at (0, 0)) map back to the source's.

    ``shift_m`` is added to a local point to get the source's metres: the file's own x, y
    for a CSV, the projected frame for a GeoJSON file. ``proj`` is the PROJ string of that
    projected frame (an azimuthal equidistant projection on WGS84), None for metric files.
    """

    shift_m: tuple[float, float]
    proj: str | None = None

    def to_source(self, points: Any) -> NDArray[np.float64]:
        """Local points (n x 2) in the source's coordinates: lon/lat (degrees) with a
        projection, else the source's metres."""
        xy = np.asarray(points, dtype=float).reshape(-1, 2) + np.asarray(self.shift_m)
        if self.proj is None:
            return xy
        from pyproj import Transformer

        back = Transformer.from_crs(self.proj, "EPSG:4326", always_xy=True)
        lon, lat = back.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([lon, lat]).astype(float)

    def to_dict(self) -> dict[str, Any]:
        return {"shift_m": [float(v) for v in self.shift_m], "proj": self.proj}


@dataclass(frozen=True, eq=False)
class SensorField:
    """Sensor positions (M x 2, m), the area and the dock.

    ``packets`` (per sensor, whole packets of S_p) and ``deadlines_s`` (per sensor, s) are
    None unless a file gave them; ``frame`` is None for a generated field; ``source`` names
    where the field came from ("" for a generated one).
    """

    sensors: NDArray[np.float64]
    width_m: float
    height_m: float
    dock: tuple[float, float]
    packets: NDArray[np.int64] | None = None
    deadlines_s: NDArray[np.float64] | None = None
    frame: FieldFrame | None = None
    source: str = ""

    @property
    def n_sensors(self) -> int:
        return int(self.sensors.shape[0])

    def ch_packets(self, members: Sequence[Any]) -> NDArray[np.int64] | None:
        """Each CH's packets, the sum of its members' (None without per-sensor packets)."""
        if self.packets is None:
            return None
        return np.array([int(self.packets[np.asarray(m, dtype=int)].sum()) for m in members])

    def ch_deadlines_s(self, members: Sequence[Any]) -> NDArray[np.float64] | None:
        """Each CH's deadline, the least of its members' (None without per-sensor ones)."""
        if self.deadlines_s is None:
            return None
        return np.array(
            [float(self.deadlines_s[np.asarray(m, dtype=int)].min(initial=np.inf)) for m in members]
        )


def generate_field(scenario: Scenario) -> SensorField:
    """The scenario's sensor field: positions drawn from ``numpy.random.default_rng(seed)``.

    The same scenario (same seed) always gives the same positions.
    """
    f = scenario.field
    rng = np.random.default_rng(scenario.seed)
    sensors = rng.uniform(0.0, 1.0, size=(f.n_sensors, 2)) * np.array([f.width_m, f.height_m])
    sensors.setflags(write=False)
    return SensorField(
        sensors=sensors, width_m=f.width_m, height_m=f.height_m, dock=f.dock_positions[0]
    )
