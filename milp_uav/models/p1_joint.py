"""Pyomo builder of the joint model of small fields: CH sites, members and routes at once.

Set partitioning over routes whose stops are candidate CH sites, with the assignment of
sensors to the visited sites (``formulations/p1-joint.md``, tags P1J.*): every sensor is
served by one visited site within range, a site serves at most F sensors and at least
one, and is visited at most once. Build only; solving is :mod:`milp_uav.solve`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pyomo.environ as pyo
from numpy.typing import NDArray

JOINT_OBJECTIVES = ("fleet", "energy")


def build_p1_joint_model(
    routes: Sequence[tuple[int, ...]],
    costs: Sequence[float],
    pairs: NDArray[np.int64],
    n_sensors: int,
    capacity: int,
    *,
    objective: str = "fleet",
    max_vehicles: int | None = None,
) -> pyo.ConcreteModel:
    """The joint model over ``routes`` (tuples of site indices) with their ``costs``.

    ``pairs`` (P x 2) lists the admissible (sensor, site) pairs (within range). Objective
    'fleet' (level 1: fewest UAVs) or 'energy' (level 2: least energy, with at most
    ``max_vehicles`` UAVs).
    """
    if objective not in JOINT_OBJECTIVES:
        raise ValueError(f"objective {objective!r} not understood; use one of {JOINT_OBJECTIVES}")
    m = pyo.ConcreteModel(name="P1 joint sites and routes")
    m.ROUTES = pyo.RangeSet(0, len(routes) - 1, doc="enumerated routes over candidate sites")
    m.SENSORS = pyo.RangeSet(0, n_sensors - 1, doc="sensors")
    pair_list = [(int(i), int(j)) for i, j in np.asarray(pairs).reshape(-1, 2)]
    m.PAIRS = pyo.Set(initialize=pair_list, dimen=2, ordered=True, doc="P1J.range")
    sites = sorted({j for r in routes for j in r} | {j for _, j in pair_list})
    m.SITES = pyo.Set(initialize=sites, ordered=True, doc="candidate sites")
    m.fly = pyo.Var(m.ROUTES, domain=pyo.Binary, doc="lambda_r: route r is flown")
    m.assign = pyo.Var(m.PAIRS, domain=pyo.Binary, doc="x_ij: sensor i served at site j")
    visits: dict[int, list[int]] = {j: [] for j in sites}
    for k, r in enumerate(routes):
        for j in r:
            visits[j].append(k)
    members: dict[int, list[int]] = {j: [] for j in sites}
    sites_of: dict[int, list[int]] = {i: [] for i in range(n_sensors)}
    for i, j in pair_list:
        members[j].append(i)
        sites_of[i].append(j)
    m._routes, m._visits, m._members = list(routes), visits, members

    # v_j as a variable of its own: written out in every P1J.link row, the sum over the
    # routes through j made HiGHS's presolve take 17 of 23 s on 8 sensors and about
    # 11,800 routes (9.6 s in all with v_j)
    m.visit = pyo.Var(m.SITES, bounds=(0.0, 1.0), doc="v_j: site j visited")

    def visited(m: Any, j: int) -> Any:
        return m.visit[j]

    # [snippet p1j-rows]
    def visit(m: Any, j: int) -> Any:
        return m.visit[j] == sum(m.fly[k] for k in m._visits[j])

    def once(m: Any, j: int) -> Any:
        return visited(m, j) <= 1 if m._visits[j] else pyo.Constraint.Skip

    def assign(m: Any, i: int) -> Any:
        if not sites_of[i]:
            return pyo.Constraint.Infeasible
        return sum(m.assign[i, j] for j in sites_of[i]) == 1

    def capacity_row(m: Any, j: int) -> Any:
        if not m._members[j]:
            return pyo.Constraint.Skip
        return sum(m.assign[i, j] for i in m._members[j]) <= capacity * visited(m, j)

    def nonempty(m: Any, j: int) -> Any:
        if not m._visits[j]:
            return pyo.Constraint.Skip
        return visited(m, j) <= sum(m.assign[i, j] for i in m._members[j])

    m.visit_def = pyo.Constraint(m.SITES, rule=visit, doc="P1J.visit")
    m.visit_once = pyo.Constraint(m.SITES, rule=once, doc="P1J.once")
    m.assign_once = pyo.Constraint(m.SENSORS, rule=assign, doc="P1J.assign")
    m.capacity = pyo.Constraint(m.SITES, rule=capacity_row, doc="P1J.capacity")
    m.link = pyo.Constraint(
        m.PAIRS, rule=lambda m, i, j: m.assign[i, j] <= visited(m, j), doc="P1J.link"
    )
    m.nonempty = pyo.Constraint(m.SITES, rule=nonempty, doc="P1J.nonempty")
    # [end snippet]
    flown = sum(m.fly[k] for k in m.ROUTES)
    if max_vehicles is not None:
        m.level_fleet = pyo.Constraint(expr=flown <= max_vehicles, doc="P1J.lex")
    m.fleet = pyo.Objective(expr=flown, doc="P1J.obj.fleet")
    energy = sum(float(costs[k]) * m.fly[k] for k in m.ROUTES)
    m.energy = pyo.Objective(expr=energy, doc="P1J")
    (m.energy if objective == "fleet" else m.fleet).deactivate()
    return m


def flown_routes(m: Any) -> list[tuple[int, ...]]:
    """The routes the solved model flies (site indices)."""
    return [m._routes[k] for k in m.ROUTES if (m.fly[k].value or 0.0) > 0.5]


def assignment_of(m: Any, n_sensors: int) -> NDArray[np.int64]:
    """Each sensor's site in the solved model (-1 if none)."""
    out = np.full(n_sensors, -1, dtype=np.int64)
    for i, j in m.PAIRS:
        if (m.assign[i, j].value or 0.0) > 0.5:
            out[i] = j
    return out
