"""Random UAV routing instances shared by the routing tests."""

from __future__ import annotations

import numpy as np

from milp_uav.problems.uav import uav_routing_instance
from milp_uav.scenario import Scenario


def random_uav_instance(seed: int, n: int, **changes: object):  # type: ignore[no-untyped-def]
    """n CHs uniform in a 5 x 5 km field, dock at the centre; tighter physics by ``changes``."""
    rng = np.random.default_rng(seed)
    sc = Scenario().replace(**changes) if changes else Scenario()
    chs = rng.uniform(0, 5000, size=(n, 2))
    return uav_routing_instance(sc, chs, name=f"random-{seed}-{n}")


REGIMES = [
    {},
    {"deadline_s": 90.0},
    {"battery_mah": 1200.0},
    {"deadline_s": 100.0, "battery_mah": 1500.0, "max_uavs": 2},
]
