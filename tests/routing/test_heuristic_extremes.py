"""Every heuristic router on extreme but valid scenarios: a plan, never an internal error.

Absurd altitudes, speeds, batteries, deadlines and areas make CHs unreachable (listed
with the reason) or push the integer scales of OR-Tools and PyVRP past 64 bits (the
routers then lower their own scales and say so). Each search is bounded by a
solution or iteration limit, so each case takes a fraction of a second.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyvrp")

from milp_uav.problems.routing import evaluate_route, unreachable_customers
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.result import SolutionStatus
from milp_uav.routing import ORTOOLS_ROUTERS, route
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver

HEURISTICS = (*ORTOOLS_ROUTERS, "pyvrp")
BASE = Scenario().replace(n_sensors=10, width_m=2000.0, height_m=2000.0)
# The dock at (1000, 1000), one CH right above it, eight scattered over the 2 km square.
CHS = np.vstack([[[1000.0, 1000.0]], np.random.default_rng(3).uniform(0, 2000, (8, 2))])

EXTREMES = {
    "altitude 1e9 m": {"altitude_m": 1e9},
    "speed 1e-9 m/s": {"speed_mps": 1e-9},
    "speed 1e9 m/s": {"speed_mps": 1e9, "max_speed_mps": 1e9},
    "battery 1e-300 mAh": {"battery_mah": 1e-300},
    "battery 1e300 mAh": {"battery_mah": 1e300},
    "deadline 1e-9 s": {"deadline_s": 1e-9},
    # the scenario allows at most 10^7 time slots: long missions come with long slots
    "deadlines 1e300 s": {"deadline_s": 1e300, "mission_time_s": 1e300, "slot_s": 1e294},
    "slow, long, huge battery": {
        "speed_mps": 1e-6,
        "deadline_s": 1e15,
        "mission_time_s": 1e15,
        "slot_s": 1e8,
        "battery_mah": 1e300,
    },
    "area 1000 km": {
        "width_m": 1e6,
        "height_m": 1e6,
        "deadline_s": 1e12,
        "mission_time_s": 1e12,
        "slot_s": 1e5,
        "battery_mah": 1e12,
    },
}


def _limits(router: str) -> dict[str, int]:
    return {"max_iterations": 50} if router == "pyvrp" else {"solution_limit": 20}


@pytest.mark.parametrize("case", list(EXTREMES))
@pytest.mark.parametrize("router", HEURISTICS)
def test_extreme_scenario_gets_a_plan(router: str, case: str) -> None:
    changes = EXTREMES[case]
    scenario = BASE.replace(**changes)
    chs = CHS * (changes.get("width_m", 2000.0) / 2000.0)
    instance = uav_routing_instance(scenario, chs)
    sol = route(instance, router, time_limit_s=2.0, **_limits(router))
    assert sol.info.status is SolutionStatus.FEASIBLE, sol.info.message
    assert sol.value.feasible
    unreachable = unreachable_customers(instance)
    assert sol.info.details["unreachable"] == unreachable
    served = {j for r in sol.routes for j in r}
    assert not served & set(unreachable)
    # A CH some UAV can serve alone is served, or left out by the search, never lost.
    assert not sol.info.details["lost_to_rounding"]
    for r in sol.routes:
        assert evaluate_route(instance, r).feasible


@pytest.mark.parametrize("router", HEURISTICS)
def test_unreachable_chs_are_listed_with_the_reason(router: str) -> None:
    # 1e9 m up, no CH can be heard in time (the collection alone outlasts every deadline).
    instance = uav_routing_instance(BASE.replace(altitude_m=1e9), CHS)
    sol = route(instance, router, time_limit_s=2.0, **_limits(router))
    assert sol.routes == ()
    assert sol.info.has_solution
    reasons = sol.info.details["unreachable"]
    assert set(reasons) == set(instance.customers)
    assert all("deadline" in why for why in reasons.values())
    assert "OrToolsOptions" not in sol.info.message and "Options" not in sol.info.message


def test_exact_router_warm_start_survives_an_absurd_scenario() -> None:
    # The exact routers start from an OR-Tools search; at 1e9 m it has nothing to route.
    instance = uav_routing_instance(BASE.replace(altitude_m=1e9), CHS)
    sol = route(instance, "sp", time_limit_s=10.0)
    assert sol.routes == () and sol.info.has_solution
