"""Human-readable summaries: derived quantities of a scenario, a run's summary."""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import numpy as np

from milp_uav.physics.collection import collection_time_s
from milp_uav.physics.energy import hover_power_w, propulsion_power_w
from milp_uav.physics.radio import rate_bps
from milp_uav.scenario import Scenario

if TYPE_CHECKING:
    from milp_uav.pipeline import PipelineResult

SHOWN_DOCKS = 8  # docks listed by position on the summary's one line


def derived_quantities(scenario: Scenario) -> list[tuple[str, str]]:
    """Quantities that follow from the parameters, as (label, formatted value)."""
    uav = scenario.uav
    fly_w = float(propulsion_power_w(uav.speed_mps, scenario.rotor))
    hover_w = hover_power_w(scenario.rotor)
    rate = float(rate_bps(uav.altitude_m, uav.altitude_m, scenario.radio))
    t_above = float(collection_time_s(0.0, scenario))
    endurance = uav.usable_energy_j / fly_w
    reach = 0.5 * (scenario.mission.mission_time_s - t_above) * uav.speed_mps
    docks = np.array(scenario.field.dock_positions, dtype=float)
    corners = np.array(
        [
            [0, 0],
            [scenario.field.width_m, 0],
            [0, scenario.field.height_m],
            [scenario.field.width_m, scenario.field.height_m],
        ]
    )
    if len(docks) == 1:
        dock = docks[0]
        farthest = float(np.max(np.linalg.norm(corners - dock, axis=1)))
        where = ("dock", f"({dock[0]:g}, {dock[1]:g}) m; farthest corner {farthest:.0f} m away")
    else:
        gaps = np.linalg.norm(corners[:, None, :] - docks[None, :, :], axis=2).min(axis=1)
        where = (
            f"docks ({len(docks)})",
            f"{docks_text(scenario.field.dock_positions)}; farthest corner "
            f"{float(gaps.max()):.0f} m from its nearest dock",
        )
    return [
        where,
        ("upload rate directly above a CH (eq. 8)", f"{rate / 1e6:.2f} Mbit/s"),
        (
            f"collection time directly above a CH (eq. 10, {scenario.data.collection_time_model})",
            f"{t_above:.1f} s",
        ),
        (f"propulsion power at {uav.speed_mps:g} m/s (eq. 13)", f"{fly_w:.2f} W"),
        ("hover power (eq. 14)", f"{hover_w:.2f} W"),
        (
            "battery S_u(0)",
            f"{uav.battery_j / 1e3:.2f} kJ; usable above S_min {uav.usable_energy_j / 1e3:.2f} kJ",
        ),
        ("flight endurance on the usable battery", f"{endurance:.0f} s"),
        (
            "farthest CH a UAV can collect and return from within T_F",
            f"{reach:.0f} m from the dock",
        ),
        (
            "farthest CH reachable within the deadline",
            f"{(scenario.mission.deadline_s - t_above) * uav.speed_mps:.0f} m from the dock",
        ),
    ]


def docks_text(docks: tuple[tuple[float, float], ...] | list[tuple[float, float]]) -> str:
    """Docks on one line: each '(x, y)' with its index, the first ``SHOWN_DOCKS`` only."""
    shown = ", ".join(f"{k}: ({x:g}, {y:g})" for k, (x, y) in enumerate(docks[:SHOWN_DOCKS]))
    more = f", ... ({len(docks) - SHOWN_DOCKS} more)" if len(docks) > SHOWN_DOCKS else ""
    return shown + more


def print_run_summary(result: PipelineResult) -> None:
    doc = result.document
    sc = result.scenario
    several = len(doc.docks) > 1
    if several:
        where = f"{len(doc.docks)} docks"
    else:
        where = f"dock at ({doc.docks[0][0]:g}, {doc.docks[0][1]:g})"
    print(
        f"scenario '{sc.name}': {sc.field.n_sensors} sensors in {sc.field.width_m:g} x "
        f"{sc.field.height_m:g} m, {where}, seed {sc.seed}"
    )
    if several:
        print(f"docks: {docks_text(doc.docks)}")
    cl = result.clustering
    sizes = cl.sizes()
    far = float(np.nanmax(cl.distances(result.field.sensors))) if cl.n_sensors else 0.0
    print(
        f"clustering ({cl.method}): {cl.n_chs} CHs, largest cluster {int(sizes.max())} sensors "
        f"(F = {sc.cluster.capacity}), farthest sensor {far:.1f} m from its CH "
        f"(d_th = {sc.cluster.range_m:g} m)"
    )
    t = doc.totals
    print(
        f"routing: {t.uavs_used} UAVs, {t.chs_visited} of {len(doc.cluster_heads)} CHs visited, "
        f"total energy {t.energy_j / 1e3:.2f} kJ, data {t.data_collected_bits / 8e9:.2f} GB"
    )
    if several:
        per_dock = Counter(r.dock for r in doc.routes if r.chs)
        print(
            "UAVs per dock: "
            + (", ".join(f"dock {k}: {n}" for k, n in sorted(per_dock.items())) or "none")
            + f" ({len(per_dock)} of {len(doc.docks)} docks used)"
        )
    for r in doc.routes:
        chs = " ".join(str(c) for c in r.chs)
        leaves = f"leaves at {r.departure_s:.1f} s, " if r.departure_s > 0 else ""
        home = f" (dock {r.dock})" if several else ""
        print(
            f"  UAV {r.uav}{home}: CHs {chs}; {r.energy_j / 1e3:.2f} kJ, {leaves}back at "
            f"{r.return_time_s:.1f} s, last collection ends {max(r.completion_times_s):.1f} s"
        )
    for u in doc.unvisited:
        print(f"  CH {u.ch} unvisited: {u.reason}")
    for stage, info in doc.solver.items():
        print(f"{stage}: {info.summary()}")
        if info.details.get("gap_level"):
            print(f"  gap open at the '{info.details['gap_level']}' level")
    stage_lines = {stage.line for stage in result.stages}
    for stage in result.stages:
        print(f"best plan, {stage.name} ({stage.seconds:.1f} s): {stage.line}")
    for note in doc.notes:
        if not any(line in note for line in stage_lines):
            print(f"note: {note}")
