"""The choices the paper leaves open, and what each does to the results (issue 7).

On the default field (Algorithm 1, seed 1): the dock at the centre or at a corner, the
battery voltage (2S 7.4 V, 3S 11.1 V, 4S 14.8 V; at 3500 and at 1500 mAh), the
collection-time reading (the whole volume rounded up once, or the literal per-packet
rounding) and the battery capacity at which the results saturate. Routed by Tabu search
(as in the paper, 5 s) and exactly (set partitioning).

    python benchmarks/paper/choices.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import CsvLog  # noqa: E402


def main() -> None:
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field
    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.routing import route
    from milp_uav.scenario import Scenario

    log = CsvLog(
        HERE / "choices.csv",
        ["choice", "value", "chs", "router", "served", "uavs", "energy_kj", "proven", "seconds"],
    )
    base = Scenario()
    cases = [
        ("dock", "centre", {}),
        ("dock", "corner (0, 0)", {"dock_x_m": 0.0, "dock_y_m": 0.0}),
        ("battery_voltage_v", "7.4 (2S)", {"battery_voltage_v": 7.4}),
        ("battery_voltage_v", "11.1 (3S)", {}),
        ("battery_voltage_v", "14.8 (4S)", {"battery_voltage_v": 14.8}),
        ("collection_time_model", "volume", {}),
        ("collection_time_model", "per-packet", {"collection_time_model": "per-packet"}),
    ]
    # at 3500 mAh no mission can empty even a 2S pack (240 s x 356 W = 85.5 kJ < 93.2 kJ):
    # the voltage matters where the battery binds
    for volts, label in ((7.4, "2S"), (11.1, "3S"), (14.8, "4S")):
        cases.append(
            (
                "battery_voltage_v at 1500 mAh",
                f"{volts:g} ({label})",
                {"battery_voltage_v": volts, "battery_mah": 1500.0},
            )
        )
    for mah in (1500.0, 2000.0, 2250.0, 2500.0, 3500.0):
        cases.append(("battery_mah (11.1 V)", f"{mah:g}", {"battery_mah": mah}))
    for choice, value, changes in cases:
        sc = base.replace(**changes) if changes else base
        c = cluster(sc, generate_field(sc), "algo1")
        inst = uav_routing_instance(sc, c.ch_positions)
        for router, limit in (("tabu", 5.0), ("sp", 120.0)):
            start = time.perf_counter()
            sol = route(inst, router, time_limit_s=limit)
            log.write(
                {
                    "choice": choice,
                    "value": value,
                    "chs": c.n_chs,
                    "router": router,
                    "served": sol.value.served,
                    "uavs": sol.value.vehicles,
                    "energy_kj": round(sol.value.cost / 1e3, 3),
                    "proven": sol.info.proven_optimal if router == "sp" else "",
                    "seconds": round(time.perf_counter() - start, 2),
                }
            )
            print(
                choice,
                value,
                router,
                sol.value.served,
                sol.value.vehicles,
                round(sol.value.cost / 1e3, 1),
                flush=True,
            )


if __name__ == "__main__":
    main()
