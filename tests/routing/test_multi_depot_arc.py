"""Router 'milp' on coupled dock components (the depot-indexed arc MILP), against the
brute-force oracle and the coupled set partitioning of router 'exact'."""

from __future__ import annotations

import numpy as np
import pytest
from multi_depot_bruteforce import brute_force

from milp_uav.errors import InputError
from milp_uav.problems.depots import MultiDepotInstance
from milp_uav.problems.uav import uav_multi_depot_instance
from milp_uav.routing.lexicographic import levels_of
from milp_uav.routing.multi_depot import depot_components, route_from_depots
from milp_uav.scenario import Scenario

DOCKS = [[1500, 2500], [3500, 2500]]
# fleet limits: none, over all docks, per dock, both
LIMITS: list[dict[str, object]] = [
    {},
    {"max_uavs": 2},
    {"max_uavs_per_dock": 1},
    {"max_uavs": 2, "max_uavs_per_dock": 1},
]


def _coupled(seed: int, n: int, **changes: object) -> MultiDepotInstance:
    """Two docks 2 km apart, ``n`` CHs between them: one coupled component."""
    rng = np.random.default_rng(seed)
    sc = Scenario().replace(**{"field.docks": DOCKS, "deadline_s": 90.0, **changes})
    md = uav_multi_depot_instance(sc, rng.uniform(1000, 4000, size=(n, 2)), name=f"mda-{seed}")
    assert [c.depots for c in depot_components(md)] == [(0, 1)]
    return md


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(8))
def test_milp_finds_the_brute_force_optimum_and_agrees_with_exact(seed: int) -> None:
    md = _coupled(700 + seed, 4 + seed % 2, **LIMITS[seed % len(LIMITS)])
    served, vehicles, cost = brute_force(md)
    milp = route_from_depots(md, "milp", time_limit_s=20)
    exact = route_from_depots(md, "exact", time_limit_s=20)
    assert milp.value.feasible, milp.value.violations
    assert milp.info.proven_optimal, milp.info.message
    assert (milp.value.served, milp.value.vehicles) == (served, vehicles)
    assert milp.value.cost == pytest.approx(cost, rel=1e-7, abs=1e-6)
    assert milp.info.best_bound == pytest.approx(cost, rel=1e-6, abs=1e-6)
    assert (milp.value.served, milp.value.vehicles) == (exact.value.served, exact.value.vehicles)
    assert milp.value.cost == pytest.approx(exact.value.cost, rel=1e-7)
    assert all(lv.proven for lv in levels_of(milp.info))
    assert milp.info.details["components"][0]["method"] == "highs-arc-depots"


@pytest.mark.solver
def test_a_fleet_limit_over_separate_components_is_solved_as_one_model() -> None:
    rng = np.random.default_rng(12)
    sc = Scenario().replace(
        **{"field.docks": [[300, 300], [4700, 4700]], "deadline_s": 80.0, "max_uavs": 1}
    )
    md = uav_multi_depot_instance(sc, rng.uniform(0, 5000, size=(6, 2)))
    assert len(depot_components(md)) == 2
    served, vehicles, cost = brute_force(md)
    sol = route_from_depots(md, "milp", time_limit_s=20)
    assert sol.value.feasible and sol.info.proven_optimal, sol.info.message
    assert (sol.value.served, sol.value.vehicles) == (served, vehicles)
    assert sol.value.cost == pytest.approx(cost, rel=1e-7)


@pytest.mark.solver
def test_a_time_limit_too_short_proves_nothing_but_keeps_a_feasible_plan() -> None:
    md = _coupled(11, 12, max_uavs_per_dock=2)
    sol = route_from_depots(md, "milp", time_limit_s=0.05)
    assert sol.value.feasible, sol.value.violations
    assert not sol.info.proven_optimal
    assert sol.info.message


def test_least_energy_speeds_are_refused_in_one_line() -> None:
    md = _coupled(3, 4, **{"uav.speed_profile": "optimal"})
    assert md.speeds is not None
    with pytest.raises(InputError, match="least-energy speeds are not modelled"):
        route_from_depots(md, "milp", time_limit_s=5)
