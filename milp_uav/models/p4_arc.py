"""P4 as an arc-based (two-index) MILP (see ``formulations/p4-routing.md``).

Sets
    NODES             depot 0 and the customers (CHs) that some vehicle can serve
    CUSTOMERS         NODES without the depot
    ARCS              (i, j) not excluded up front by time or resource            [P4.arcs]
Parameters
    t_ij, s_i         travel time, service (collection) time
    [e_i, L_i]        earliest and latest service start (L_i leaves time to return)
    r_ij, Q           resource (energy) of arc i -> j, capacity (usable battery)
    c_ij              arc cost (energy), F fixed cost per vehicle
Variables
    x[i, j]           1 if a vehicle flies i -> j
    visit[j]          1 if customer j is served
    vehicles          number of vehicles that leave the depot
    start[j]          service start at j, in [e_j, L_j]
    used[j]           resource used once service at j ends, in [lb_j, Q - back_j]

Bounds come from shortest paths (the matrices need not satisfy the triangle
inequality), and the depot legs get their own rows, which the bounds imply when the
direct arc is the shortest path (then they are not emitted). No row carries a
coefficient below NEGLIGIBLE (round-off): such a row or term is implied within that
amount and left out (see ``_negligible``).
Constraints
    visit_in[j]       sum_i x[i, j] = visit[j]         each CH at most once     [P4.a]
    visit_out[j]      sum_k x[j, k] = visit[j]         flow conservation        [P4.flow]
    depot_out         sum_j x[0, j] = vehicles                                   [P4.b]
    depot_in          sum_i x[i, 0] = vehicles                                   [P4.b]
    time_prop[i, j]   start[j] >= start[i] + s_i + t_ij - M_ij (1 - x[i, j])     [P4.c]
    energy_prop[i, j] used[j] >= used[i] + r_ij - R_ij (1 - x[i, j])              [P4.d]
    first_leg[j]      used[j] >= r_0j x[0, j] + lb_j (1 - x[0, j])               [P4.d]
    depart_time[j]    start[j] >= e_j + (a_j - e_j) x[0, j]                      [P4.c0]
    return_time[j]    start[j] <= L_j - (L_j - H + s_j + t_j0) x[j, 0]          [P4.c0]
    return_energy[j]  used[j] <= ub_j - (r_j0 - (Q - ub_j)) x[j, 0]              [P4.d0]
    fleet_energy      sum r_ij x[i, j] <= Q vehicles                             [P4.fleet]
    fleet_time        sum (s_i + t_ij) x[i, j] <= H vehicles                     [P4.fleet]
    two_cycle[i, j]   x[i, j] + x[j, i] <= visit[i]    (i < j, optional)          [P4.cycle]
    fleet_limit       vehicles <= U_max                                          [P4.limit]
    level_served      sum_j visit[j] >= S*             (lexicographic level)     [P4.lex]
    level_vehicles    vehicles <= U*                   (lexicographic level)     [P4.lex]
Objectives (one active at a time)
    served            max sum_j visit[j]                                         [P4.obj.served]
    fleet             min vehicles                                               [P4.obj.fleet]
    total_cost        min sum c_ij x[i, j] + F vehicles                          [P4]
    weighted          min -W_s served + W_v vehicles + total cost                [P4.obj.weighted]
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyomo.environ as pyo
from numpy.typing import NDArray

from milp_uav.problems.routing import FEASIBILITY_TOL, RoutingInstance, unreachable_customers

P4_OBJECTIVES = ("served", "fleet", "total_cost", "weighted")
# Coefficients at or below this are round-off (HiGHS drops matrix entries below 1e-9
# with a warning): the rows and terms they would carry are left out, see _negligible.
NEGLIGIBLE = 1e-9


def _negligible(coefficient: float) -> bool:
    """Whether a big-M or depot-leg coefficient is round-off, and its row redundant.

    Every such row has the form  y >= y_lb + d x  (or y <= y_ub - d x), with y_lb (y_ub)
    a bound of y that the model already imposes and x binary. With 0 <= d <= NEGLIGIBLE
    the row asks at most NEGLIGIBLE more than the bound, for either value of x: it is
    implied to within that amount (far inside FEASIBILITY_TOL = 1e-7, also along a
    route of a hundred such rows) and leaving it out loses no solution and admits none
    that evaluate_route would reject beyond its tolerance. A negative d (clipped to 0)
    means the row is implied exactly.
    """
    return coefficient <= NEGLIGIBLE


@dataclass(frozen=True)
class ArcModelData:
    """What the builder derives from an instance: reachable customers, bounds and big-Ms."""

    customers: tuple[int, ...]
    unreachable: dict[int, str]
    arcs: tuple[tuple[int, int], ...]
    earliest: NDArray[np.float64]
    latest: NDArray[np.float64]
    used_lb: NDArray[np.float64]
    used_ub: NDArray[np.float64]
    arcs_total: int
    arcs_removed_time: int
    arcs_removed_resource: int


def arc_model_data(instance: RoutingInstance) -> ArcModelData:
    """Reachable customers, time and resource bounds per node, and the arcs that survive.

    Valid reductions only, without assuming the triangle inequality: earliest starts are
    shortest-path lower bounds, latest starts leave time for the shortest way back,
    resource bounds are shortest paths from and to the depot; an arc is removed when
    even these optimistic bounds break a window, the horizon or the capacity.
    """
    unreachable = unreachable_customers(instance)
    customers = tuple(j for j in instance.customers if j not in unreachable)
    earliest = instance.earliest_start
    latest = instance.latest_start
    back = instance.resources_to_depot
    used_lb = instance.resources_from_depot.copy()
    used_ub = instance.capacity - back
    earliest[0] = latest[0] = instance.ready[0]
    used_lb[0] = used_ub[0] = 0.0
    # a customer kept can miss these by at most FEASIBILITY_TOL: no empty interval
    latest = np.maximum(latest, earliest)
    used_ub = np.maximum(used_ub, used_lb)
    nodes = (0, *customers)
    arcs = []
    total = removed_time = removed_res = 0
    for i in nodes:
        for j in nodes:
            if i == j:
                continue
            total += 1
            leave = earliest[i] + instance.service[i] + instance.travel_time[i, j]
            if j != 0:
                arrive = max(leave, instance.ready[j])
                late = arrive > latest[j] + FEASIBILITY_TOL
            else:
                late = leave > instance.horizon + FEASIBILITY_TOL
            if late:
                removed_time += 1
                continue
            back_j = 0.0 if j == 0 else back[j]
            if used_lb[i] + instance.resource[i, j] + back_j > instance.capacity + FEASIBILITY_TOL:
                removed_res += 1
                continue
            arcs.append((i, j))
    return ArcModelData(
        customers,
        unreachable,
        tuple(arcs),
        earliest,
        latest,
        used_lb,
        used_ub,
        total,
        removed_time,
        removed_res,
    )


def build_p4_arc_model(
    instance: RoutingInstance,
    *,
    objective: str = "total_cost",
    min_served: int | None = None,
    max_vehicles: int | None = None,
    fleet_rows: bool = True,
    two_cycle_rows: bool = True,
    data: ArcModelData | None = None,
    tight_big_m: bool = True,
) -> pyo.ConcreteModel:
    """The two-index model of an instance, with one of its objectives active.

    ``tight_big_m=False`` uses the textbook M = horizon + step in the time rows, to compare.
    ``objective``: 'served', 'fleet' or 'total_cost'. ``min_served`` and
    ``max_vehicles`` fix earlier lexicographic levels. For instances whose objective is
    'cost' every reachable customer must be served (and an unreachable one makes the
    model infeasible, which the caller reports).
    """
    if objective not in P4_OBJECTIVES:
        raise ValueError(f"objective {objective!r} not understood; use one of {P4_OBJECTIVES}")
    data = data or arc_model_data(instance)
    m = pyo.ConcreteModel(name=f"P4 arc {instance.name}")
    m._arc_data = data  # not _data: that is the Block's own (len(model) reads it)
    _add_sets_and_variables(m, instance, data)
    _add_flow(m, instance)
    _add_time(m, instance, data, tight_big_m)
    _add_energy(m, instance, data)
    if fleet_rows:
        _add_fleet_rows(m, instance)
    if two_cycle_rows:
        _add_two_cycle_rows(m)
    _add_levels(m, instance, min_served, max_vehicles)
    _add_objectives(m, instance, objective)
    return m


def _add_sets_and_variables(m: Any, inst: RoutingInstance, data: ArcModelData) -> None:
    m.NODES = pyo.Set(initialize=(0, *data.customers), ordered=True, doc="depot and reachable CHs")
    m.CUSTOMERS = pyo.Set(initialize=data.customers, ordered=True, doc="reachable CHs")
    m.ARCS = pyo.Set(initialize=data.arcs, dimen=2, ordered=True, doc="P4.arcs")
    m.x = pyo.Var(m.ARCS, domain=pyo.Binary, doc="b_ij: a vehicle flies i -> j")
    m.visit = pyo.Var(m.CUSTOMERS, domain=pyo.Binary, doc="customer j is served")
    upper = len(data.customers) if inst.max_vehicles is None else inst.max_vehicles
    m.vehicles = pyo.Var(domain=pyo.NonNegativeIntegers, bounds=(0, upper), doc="vehicles used")
    m.start = pyo.Var(
        m.CUSTOMERS, bounds=lambda m, j: (data.earliest[j], data.latest[j]), doc="service start"
    )
    m.used = pyo.Var(
        m.CUSTOMERS,
        bounds=lambda m, j: (data.used_lb[j], data.used_ub[j]),
        doc="resource used by the end of service",
    )
    m._out = {i: [] for i in m.NODES}
    m._in = {j: [] for j in m.NODES}
    for i, j in data.arcs:
        m._out[i].append(j)
        m._in[j].append(i)
    if inst.objective == "cost":
        for j in m.CUSTOMERS:
            m.visit[j].fix(1)


def _add_flow(m: Any, inst: RoutingInstance) -> None:
    def visit_in(m: Any, j: int) -> Any:
        return sum(m.x[i, j] for i in m._in[j]) == m.visit[j]

    def visit_out(m: Any, j: int) -> Any:
        return sum(m.x[j, k] for k in m._out[j]) == m.visit[j]

    m.visit_in = pyo.Constraint(m.CUSTOMERS, rule=visit_in, doc="P4.a")
    m.visit_out = pyo.Constraint(m.CUSTOMERS, rule=visit_out, doc="P4.flow")
    m.depot_out = pyo.Constraint(expr=sum(m.x[0, j] for j in m._out[0]) == m.vehicles, doc="P4.b")
    m.depot_in = pyo.Constraint(expr=sum(m.x[i, 0] for i in m._in[0]) == m.vehicles, doc="P4.b")


def _customer_arcs(m: Any) -> list[tuple[int, int]]:
    return [(i, j) for i, j in m.ARCS if i != 0 and j != 0]


def _add_time(m: Any, inst: RoutingInstance, data: ArcModelData, tight: bool = True) -> None:
    if any(inst.service[i] + inst.travel_time[i, j] <= 0 for i, j in _customer_arcs(m)):
        raise ValueError(
            "time propagation needs s_i + t_ij > 0 on every arc between customers "
            "(it is what rules out subtours)"
        )

    # [snippet p4-time]
    def time_prop(m: Any, i: int, j: int) -> Any:
        step = inst.service[i] + inst.travel_time[i, j]
        # tight: the least M that frees the row when x = 0; naive: the horizon plus the step
        big_m = max(0.0, data.latest[i] + step - data.earliest[j]) if tight else inst.horizon + step
        if _negligible(big_m):  # start[j] >= e_j >= L_i + step - M: implied by the bounds
            return pyo.Constraint.Skip
        return m.start[j] >= m.start[i] + step - big_m * (1 - m.x[i, j])

    m.CUSTOMER_ARCS = pyo.Set(initialize=_customer_arcs(m), dimen=2, ordered=True)
    m.time_prop = pyo.Constraint(m.CUSTOMER_ARCS, rule=time_prop, doc="P4.c")
    # [end snippet]
    _add_depot_time(m, inst, data)


# [snippet p4-depot-time]
def _add_depot_time(m: Any, inst: RoutingInstance, data: ArcModelData) -> None:
    """Times of the legs from and to the depot; implied by the bounds on metric instances."""

    def depart_time(m: Any, j: int) -> Any:
        if (0, j) not in m.ARCS:
            return pyo.Constraint.Skip
        direct = max(inst.ready[0] + inst.service[0] + inst.travel_time[0, j], inst.ready[j])
        extra = direct - data.earliest[j]  # > 0 only if a path through others is quicker
        if _negligible(extra):
            return pyo.Constraint.Skip
        return m.start[j] >= data.earliest[j] + extra * m.x[0, j]

    def return_time(m: Any, j: int) -> Any:
        if (j, 0) not in m.ARCS:
            return pyo.Constraint.Skip
        direct = inst.horizon - inst.service[j] - inst.travel_time[j, 0]
        extra = data.latest[j] - direct  # > 0 only if the way back through others is quicker
        if _negligible(extra):
            return pyo.Constraint.Skip
        return m.start[j] <= data.latest[j] - extra * m.x[j, 0]

    m.depart_time = pyo.Constraint(m.CUSTOMERS, rule=depart_time, doc="P4.c0")
    m.return_time = pyo.Constraint(m.CUSTOMERS, rule=return_time, doc="P4.c0")


# [end snippet]


# [snippet p4-energy]
def _add_energy(m: Any, inst: RoutingInstance, data: ArcModelData) -> None:
    def energy_prop(m: Any, i: int, j: int) -> Any:
        big_m = max(0.0, data.used_ub[i] + inst.resource[i, j] - data.used_lb[j])
        if _negligible(big_m):  # used[j] >= lb_j >= ub_i + r_ij - R: implied by the bounds
            return pyo.Constraint.Skip
        return m.used[j] >= m.used[i] + inst.resource[i, j] - big_m * (1 - m.x[i, j])

    def first_leg(m: Any, j: int) -> Any:
        if (0, j) not in m.ARCS:
            return pyo.Constraint.Skip
        lb = data.used_lb[j]
        extra = inst.resource[0, j] - lb  # > 0 only if a path through others is cheaper
        if _negligible(extra):
            return pyo.Constraint.Skip
        return m.used[j] >= lb + extra * m.x[0, j]

    def return_energy(m: Any, j: int) -> Any:
        if (j, 0) not in m.ARCS:
            return pyo.Constraint.Skip
        ub = data.used_ub[j]
        extra = ub - (inst.capacity - inst.resource[j, 0])  # > 0 only if a cheaper way back
        if _negligible(extra):
            return pyo.Constraint.Skip
        return m.used[j] <= ub - extra * m.x[j, 0]

    m.energy_prop = pyo.Constraint(m.CUSTOMER_ARCS, rule=energy_prop, doc="P4.d")
    m.first_leg = pyo.Constraint(m.CUSTOMERS, rule=first_leg, doc="P4.d")
    m.return_energy = pyo.Constraint(m.CUSTOMERS, rule=return_energy, doc="P4.d0")


# [end snippet]


def _add_fleet_rows(m: Any, inst: RoutingInstance) -> None:
    # Terms of negligible coefficient (a customer at the depot: t_0j ~ 1e-10) are left
    # out: dropping a non-negative term from the left of a <= row only relaxes it.
    def total(weight: Any) -> Any:
        return sum(weight(i, j) * m.x[i, j] for i, j in m.ARCS if weight(i, j) > NEGLIGIBLE)

    m.fleet_energy = pyo.Constraint(
        expr=total(lambda i, j: inst.resource[i, j]) <= inst.capacity * m.vehicles,
        doc="P4.fleet",
    )
    m.fleet_time = pyo.Constraint(
        expr=total(lambda i, j: inst.service[i] + inst.travel_time[i, j])
        <= (inst.horizon - inst.ready[0]) * m.vehicles,
        doc="P4.fleet",
    )


def _add_two_cycle_rows(m: Any) -> None:
    pairs = [(i, j) for i, j in m.CUSTOMER_ARCS if i < j and (j, i) in m.ARCS]
    m.TWO_CYCLES = pyo.Set(initialize=pairs, dimen=2, ordered=True)
    m.two_cycle = pyo.Constraint(
        m.TWO_CYCLES, rule=lambda m, i, j: m.x[i, j] + m.x[j, i] <= m.visit[i], doc="P4.cycle"
    )


def _add_levels(
    m: Any, inst: RoutingInstance, min_served: int | None, max_vehicles: int | None
) -> None:
    if inst.max_vehicles is not None:
        m.fleet_limit = pyo.Constraint(expr=m.vehicles <= inst.max_vehicles, doc="P4.limit")
    if min_served is not None:
        if len(m.CUSTOMERS) == 0:
            if min_served > 0:
                raise ValueError(f"no customer is reachable, so {min_served} cannot be served")
        else:
            m.level_served = pyo.Constraint(
                expr=sum(m.visit[j] for j in m.CUSTOMERS) >= min_served, doc="P4.lex"
            )
    if max_vehicles is not None:
        m.level_vehicles = pyo.Constraint(expr=m.vehicles <= max_vehicles, doc="P4.lex")


def lexicographic_weights(inst: RoutingInstance, data: ArcModelData) -> tuple[float, float]:
    """Weights (W_served, W_vehicle) under which one weighted objective keeps P4's order.

    Any route set costs at most C = V max_j c_0j + sum_i max_j c_ij (each served customer
    is the tail of one arc, the depot of at most V). With W_vehicle = C + F + 1, one
    vehicle fewer outweighs any cost difference; with W_served = V W_vehicle + C + 1, one
    customer more outweighs any change of the other two terms (``formulations/p4-routing.md``).
    """
    nodes = [0, *data.customers]
    v = len(data.customers) if inst.max_vehicles is None else inst.max_vehicles
    cost = inst.cost[np.ix_(nodes, nodes)]
    bound = v * float(cost[0].max(initial=0.0)) + float(cost[1:].max(axis=1, initial=0.0).sum())
    w_vehicle = bound + inst.fixed_vehicle_cost + 1.0
    return v * w_vehicle + bound + 1.0, w_vehicle


def _add_objectives(m: Any, inst: RoutingInstance, objective: str) -> None:
    served = sum(m.visit[j] for j in m.CUSTOMERS)
    cost = (
        sum(inst.cost[i, j] * m.x[i, j] for i, j in m.ARCS) + inst.fixed_vehicle_cost * m.vehicles
    )
    m.served = pyo.Objective(expr=served, sense=pyo.maximize, doc="P4.obj.served")
    m.fleet = pyo.Objective(expr=m.vehicles, doc="P4.obj.fleet")
    m.total_cost = pyo.Objective(expr=cost, doc="P4")
    w_served, w_vehicle = lexicographic_weights(inst, m._arc_data)
    m.weighted = pyo.Objective(
        expr=-w_served * served + w_vehicle * m.vehicles + cost, doc="P4.obj.weighted"
    )
    for name in ("served", "fleet", "total_cost", "weighted"):
        getattr(m, name).deactivate()
    getattr(m, objective).activate()


def routes_from_model(m: Any) -> list[tuple[int, ...]]:
    """Read the routes of a solved model (follow x from the depot)."""
    succ: dict[int, list[int]] = {}
    for i, j in m.ARCS:
        value = m.x[i, j].value
        if value is not None and value > 0.5:
            succ.setdefault(i, []).append(j)
    routes = []
    for first in succ.get(0, []):
        route: list[int] = []
        node = first
        while node != 0 and len(route) <= len(m.CUSTOMERS):
            route.append(node)
            node = succ.get(node, [0])[0]
        routes.append(tuple(route))
    return routes


def start_values(
    m: Any, instance: RoutingInstance, routes: list[tuple[int, ...]] | tuple[tuple[int, ...], ...]
) -> list[tuple[Any, float]]:
    """A full MIP start (x, visit, vehicles, start, used) from feasible routes."""
    from milp_uav.problems.routing import evaluate_route

    arcs: set[tuple[int, int]] = set()
    starts: dict[int, float] = {}
    used: dict[int, float] = {}
    served = set()
    kept = [tuple(r) for r in routes if r]
    for route in kept:
        ev = evaluate_route(instance, route)
        nodes = (0, *route, 0)
        arcs.update(itertools.pairwise(nodes))
        acc = 0.0
        prev = 0
        for j, s in zip(route, ev.starts, strict=True):
            acc += instance.resource[prev, j]
            starts[j] = s
            used[j] = acc
            served.add(j)
            prev = j
    values: list[tuple[Any, float]] = [(m.x[a], 1.0 if a in arcs else 0.0) for a in m.ARCS]
    values += [
        (m.visit[j], 1.0 if j in served else 0.0) for j in m.CUSTOMERS if not m.visit[j].fixed
    ]
    values.append((m.vehicles, float(len(kept))))
    data = m._arc_data
    for j in m.CUSTOMERS:
        values.append((m.start[j], starts.get(j, float(data.earliest[j]))))
        values.append((m.used[j], used.get(j, float(data.used_lb[j]))))
    return values
