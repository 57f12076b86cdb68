"""P4 from several docks as a depot-indexed arc MILP (``formulations/multi-dock.md``).

The model of a coupled dock component (docks sharing CHs): one block per dock d holding
the one-dock arc model of :mod:`milp_uav.models.p4_arc` on d's view (node 0 = dock d,
the component's CHs that d reaches), so every bound, big-M and arc reduction is that
dock's own; the blocks are coupled only by serving each CH at most once over all docks,
the fleet limits and the lexicographic level rows.

Sets
    DOCKS                the component's docks (that reach a CH)
    CUSTOMERS            the CHs some dock reaches
    dock[d].ARCS         dock d's view: d <-> R_d and within R_d, reduced     [MD.arc.arcs]
Variables (of the block of dock d, in the view's nodes)
    dock[d].x[i, j]      1 if a vehicle of dock d flies i -> j
    dock[d].visit[c]     1 if dock d serves CH c
    dock[d].vehicles     vehicles leaving dock d
    dock[d].start[c]     service start at c on a route from d, in [e^d_c, L^d_c]
    dock[d].used[c]      energy used by the end of c's service, in [lb^d_c, ub^d_c]
Constraints
    dock[d].visit_in     sum_i x_dic = v_dc                                   [MD.arc.in]
    dock[d].visit_out    sum_k x_dck = v_dc                                   [MD.arc.flow]
    dock[d].depot_out/in sum_c x_ddc = sum_c x_dcd = u_d                      [MD.arc.depot]
    once[c]              sum_d v_dc <= 1  (= 1 with ``partition``)            [MD.arc.once]
    dock[d].time_prop    tau_dj >= tau_di + s_i + t_ij - M^d_ij (1 - x_dij)   [MD.arc.time]
    dock[d].depart_time, return_time: the legs from and to the dock           [MD.arc.time0]
    dock[d].energy_prop, first_leg: q_dj >= q_di + r_ij - R^d_ij (1 - x_dij)  [MD.arc.energy]
    dock[d].return_energy  the battery on the way back                        [MD.arc.energy0]
    dock[d].fleet_energy, fleet_time: sum r x <= Q u_d, sum (s+t) x <= H u_d  [MD.arc.aggregate]
    dock[d].fleet_deadline: sum_(j != d) (s+t) x <= sum_c (L^d_c - ready_d) x_dcd  [MD.arc.deadline]
    dock[d].two_cycle    x_dij + x_dji <= v_di                                [MD.arc.cycle]
    dock_limit[d], fleet_limit: u_d <= U_d, sum_d u_d <= U                    [MD.arc.limit]
    level_served, level_vehicles: the earlier lexicographic levels            [MD.arc.lex]
Objectives (one active at a time)
    served               max sum_dc v_dc                                      [MD.arc.obj.served]
    fleet                min sum_d u_d                                        [MD.arc.obj.fleet]
    total_cost           min sum_d (sum c_ij x_dij + F u_d)                   [MD.arc.obj.cost]

Why service starts per (dock, CH) rather than per CH with big-M links across docks:
each copy keeps the bounds and big-Ms of its own dock's view (shortest paths from and
to that dock), so the LP relaxation of each block is exactly the one-dock model's on
that view; one start per CH would need the loosest window over the docks and big-Ms
valid for every dock. The copies cost sum_d |R_d| variables, a few per CH.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pyomo.environ as pyo
from numpy.typing import NDArray

from milp_uav.models.p4_arc import (
    NEGLIGIBLE,
    ArcModelData,
    _add_energy,
    _add_fleet_rows,
    _add_flow,
    _add_sets_and_variables,
    _add_time,
    _add_two_cycle_rows,
    arc_model_data,
    routes_from_model,
    start_values,
)
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance
from milp_uav.problems.routing import RoutingInstance

MD_ARC_OBJECTIVES = ("served", "fleet", "total_cost")
# The one-dock rows of a dock's block, under the tags of their depot-indexed equations.
_BLOCK_TAGS = {
    "P4.arcs": "MD.arc.arcs",
    "P4.a": "MD.arc.in",
    "P4.flow": "MD.arc.flow",
    "P4.b": "MD.arc.depot",
    "P4.c": "MD.arc.time",
    "P4.c0": "MD.arc.time0",
    "P4.d": "MD.arc.energy",
    "P4.d0": "MD.arc.energy0",
    "P4.fleet": "MD.arc.aggregate",
    "P4.cycle": "MD.arc.cycle",
}


@dataclass(frozen=True)
class DockArcData:
    """One dock's view over the component's CHs it reaches, and its arc data."""

    depot: int
    view: RoutingInstance
    nodes: NDArray[np.intp]  # view node k >= 1 is customer nodes[k - 1] of the whole instance
    data: ArcModelData

    def whole(self, local: int) -> int:
        """The whole instance's node of view customer ``local``."""
        return int(self.nodes[local - 1])


def dock_arc_data(
    instance: MultiDepotInstance, depots: tuple[int, ...], customers: tuple[int, ...]
) -> tuple[DockArcData, ...]:
    """The arc data of each dock of a component that reaches one of its CHs."""
    wanted = set(customers)
    out = []
    for d in depots:
        nodes = np.array(
            [j for j in instance.reachable_from(d).tolist() if j in wanted], dtype=np.intp
        )
        if not len(nodes):
            continue
        view = instance.view(d, nodes)
        data = arc_model_data(view)
        if data.customers:
            out.append(DockArcData(d, view, nodes, data))
    return tuple(out)


def build_md_arc_model(
    instance: MultiDepotInstance,
    docks: tuple[DockArcData, ...],
    *,
    objective: str = "total_cost",
    min_served: int | None = None,
    max_vehicles: int | None = None,
    partition: bool = False,
    fleet_rows: bool = True,
    two_cycle_rows: bool = True,
) -> pyo.ConcreteModel:
    """The depot-indexed model of a component (``docks`` from :func:`dock_arc_data`).

    ``objective``: 'served', 'fleet' or 'total_cost'. ``min_served`` and ``max_vehicles``
    fix earlier levels; ``partition`` serves every CH (once every reachable one is served).
    """
    if objective not in MD_ARC_OBJECTIVES:
        raise ValueError(f"objective {objective!r} not understood; use one of {MD_ARC_OBJECTIVES}")
    m = pyo.ConcreteModel(name=f"P4 arc from docks {instance.name}")
    by_depot = {dock.depot: dock for dock in docks}
    m._docks = by_depot
    m.DOCKS = pyo.Set(initialize=list(by_depot), ordered=True, doc="docks reaching a CH")

    def dock_block(b: Any, d: int) -> None:
        dock = by_depot[d]
        b._arc_data = dock.data  # what start_values reads
        _add_sets_and_variables(b, dock.view, dock.data)
        _add_flow(b, dock.view)
        _add_time(b, dock.view, dock.data)
        _add_energy(b, dock.view, dock.data)
        if fleet_rows:
            _add_fleet_rows(b, dock.view)
            _add_deadline_row(b, dock.view, dock.data)
        if two_cycle_rows:
            _add_two_cycle_rows(b)
        for kind in (pyo.Constraint, pyo.Set):
            for component in b.component_objects(kind, descend_into=False):
                if component.doc in _BLOCK_TAGS:
                    component.doc = _BLOCK_TAGS[component.doc]

    m.dock = pyo.Block(m.DOCKS, rule=dock_block)
    visits: dict[int, list[Any]] = {}
    for d, dock in by_depot.items():
        for k in dock.data.customers:
            visits.setdefault(dock.whole(k), []).append(m.dock[d].visit[k])
    m.CUSTOMERS = pyo.Set(initialize=sorted(visits), ordered=True, doc="CHs some dock reaches")

    def once(m: Any, c: int) -> Any:
        served = sum(visits[c])
        return served == 1 if partition else served <= 1

    m.once = pyo.Constraint(m.CUSTOMERS, rule=once, doc="MD.arc.once")
    _add_limits_and_levels(m, instance, min_served, max_vehicles)
    _add_objectives(m, instance)
    for name in MD_ARC_OBJECTIVES:
        getattr(m, name).deactivate()
    getattr(m, objective).activate()
    return m


def _add_deadline_row(b: Any, view: RoutingInstance, data: ArcModelData) -> None:
    """The time of each route up to its last service start is within that CH's latest start.

    On a route d -> c_1 -> ... -> c_k -> d, start(c_k) >= ready_d + the steps s_i + t_ij of
    its arcs into CHs (waiting only adds) and start(c_k) <= L^d_ck; summed over routes, the
    last CH being the tail of the arc back. Where deadlines bind before the horizon, this
    bounds the fleet far better than the horizon row of P4.fleet.
    """
    ready = view.ready[0]
    steps = sum(
        (view.service[i] + view.travel_time[i, j]) * b.x[i, j]
        for i, j in b.ARCS
        if j != 0 and view.service[i] + view.travel_time[i, j] > NEGLIGIBLE
    )
    last = sum(
        max(float(data.latest[j]) - ready, 0.0) * b.x[j, 0] for j in b.CUSTOMERS if (j, 0) in b.ARCS
    )
    b.fleet_deadline = pyo.Constraint(expr=steps <= last, doc="MD.arc.deadline")


def _add_limits_and_levels(
    m: Any, instance: MultiDepotInstance, min_served: int | None, max_vehicles: int | None
) -> None:
    vehicles = sum(m.dock[d].vehicles for d in m.DOCKS)
    if instance.max_vehicles_per_depot is not None:
        limit = instance.max_vehicles_per_depot
        m.dock_limit = pyo.Constraint(
            m.DOCKS, rule=lambda m, d: m.dock[d].vehicles <= limit, doc="MD.arc.limit"
        )
    if instance.max_vehicles is not None:
        m.fleet_limit = pyo.Constraint(expr=vehicles <= instance.max_vehicles, doc="MD.arc.limit")
    if min_served is not None:
        m.level_served = pyo.Constraint(expr=_served(m) >= min_served, doc="MD.arc.lex")
    if max_vehicles is not None:
        m.level_vehicles = pyo.Constraint(expr=vehicles <= max_vehicles, doc="MD.arc.lex")


def _served(m: Any) -> Any:
    return sum(m.dock[d].visit[k] for d in m.DOCKS for k in m.dock[d].CUSTOMERS)


def _add_objectives(m: Any, instance: MultiDepotInstance) -> None:
    vehicles = sum(m.dock[d].vehicles for d in m.DOCKS)
    cost = 0
    for d in m.DOCKS:
        b, view = m.dock[d], m._docks[d].view
        cost += sum(view.cost[i, j] * b.x[i, j] for i, j in b.ARCS)
    m.served = pyo.Objective(expr=_served(m), sense=pyo.maximize, doc="MD.arc.obj.served")
    m.fleet = pyo.Objective(expr=vehicles, doc="MD.arc.obj.fleet")
    m.total_cost = pyo.Objective(
        expr=cost + instance.fixed_vehicle_cost * vehicles, doc="MD.arc.obj.cost"
    )


def md_routes_from_model(m: Any) -> list[DepotRoute]:
    """The (dock, route) pairs of a solved model, in the whole instance's nodes."""
    out = []
    for d in m.DOCKS:
        dock = m._docks[d]
        out += [(d, tuple(dock.whole(k) for k in r)) for r in routes_from_model(m.dock[d])]
    return out


def md_start_values(m: Any, routes: list[DepotRoute]) -> list[tuple[Any, float]]:
    """A full MIP start from feasible (dock, route) pairs of the model's docks."""
    values: list[tuple[Any, float]] = []
    for d in m.DOCKS:
        dock = m._docks[d]
        local = {j: k for k, j in enumerate(dock.nodes.tolist(), start=1)}
        mine = [tuple(local[j] for j in r) for depot, r in routes if depot == d and r]
        values += start_values(m.dock[d], dock.view, mine)
    return values
