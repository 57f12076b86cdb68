"""P2 as a capacitated assignment MILP (see ``formulations/p2-clustering.md``).

Sets
    POINTS            sensors (or customers) i
    SITES             candidate CH sites j
    PAIRS             admissible (i, j): site j within range of point i          [P2.a]
Parameters
    q_i               demand of point i (1 for a sensor)
    F                 capacity of a site
    c_ij              cost of assigning i to j (squared distance; p-median: distance)
Variables
    open_site[j]      1 if a CH is placed at site j
    assign[i, j]      1 if point i is assigned to site j, for (i, j) in PAIRS
Constraints
    assign_once[i]        sum_j assign[i, j] = 1                              [P2.assign]
    capacity[j]           sum_i q_i assign[i, j] <= F open_site[j]            [P2.b]
    link[i, j]            assign[i, j] <= open_site[j]   (strong variant)      [P2.link]
    cover[i]              sum_{j in N(i)} open_site[j] >= 1  (optional)        [P2.cover]
    fewest_sites          sum_j open_site[j] >= ceil(sum_i q_i / F)            [P2.min]
    site_count            sum_j open_site[j] <= K (level 2) or = p (p-median)   [P2.count]
Objectives (one active at a time)
    number_of_sites       min sum_j open_site[j]                               [P2.obj.count]
    assignment_cost       min sum_(i,j) c_ij assign[i, j]                      [P2]
    weighted              min sum_j open_site[j] + w sum c_ij assign[i, j]      [P2.obj.weighted]
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyomo.environ as pyo

from milp_uav.models import LINKING_VARIANTS
from milp_uav.problems.clustering import ClusteringInstance


def build_p2_model(
    instance: ClusteringInstance,
    *,
    linking: str = "strong",
    cover_rows: bool = False,
    objective: str = "count",
    max_sites: int | None = None,
    weight: float | None = None,
) -> pyo.ConcreteModel:
    """The P2 assignment model of an instance.

    ``linking``: 'strong' adds x_ij <= y_j to the capacity rows; 'aggregated' keeps only
    the capacity rows. ``objective``: 'count' (fewest sites), 'cost' (least assignment
    cost; with ``max_sites`` = K for the second lexicographic level) or 'weighted' (one
    objective, count + ``weight`` x cost). In p-median mode (``instance.n_medians``) the
    number of sites is fixed and the objective must be 'cost'.
    """
    if linking not in LINKING_VARIANTS:
        raise ValueError(f"linking {linking!r} not understood; use one of {LINKING_VARIANTS}")
    if objective not in ("count", "cost", "weighted"):
        raise ValueError(f"objective {objective!r} not understood; use count, cost or weighted")
    m = pyo.ConcreteModel(name=f"P2 {instance.name}".strip())
    _add_sets_and_variables(m, instance)
    _add_assignment(m)
    _add_capacity(m, instance)
    if linking == "strong":
        _add_strong_linking(m)
    if cover_rows:
        _add_cover(m, instance)
    _add_site_count(m, instance, max_sites)
    _add_objectives(m, instance, objective, weight)
    return m


def _add_sets_and_variables(m: pyo.ConcreteModel, inst: ClusteringInstance) -> None:
    m.POINTS = pyo.RangeSet(0, inst.n_points - 1, doc="points (sensors)")
    m.SITES = pyo.RangeSet(0, inst.n_sites - 1, doc="candidate CH sites")
    pairs = [(int(i), int(j)) for i, j in inst.pairs]
    m.PAIRS = pyo.Set(initialize=pairs, dimen=2, ordered=True, doc="P2.a")
    m.demand = pyo.Param(m.POINTS, initialize=dict(enumerate(inst.demands.tolist())))
    m.cost = pyo.Param(m.PAIRS, initialize=dict(zip(pairs, inst.pair_cost.tolist(), strict=True)))
    m.open_site = pyo.Var(m.SITES, domain=pyo.Binary, doc="y_j: a CH at site j")
    m.assign = pyo.Var(m.PAIRS, domain=pyo.Binary, doc="x_ij: point i served by site j")
    by_point: dict[int, list[int]] = {i: [] for i in range(inst.n_points)}
    by_site: dict[int, list[int]] = {j: [] for j in range(inst.n_sites)}
    for i, j in pairs:
        by_point[i].append(j)
        by_site[j].append(i)
    m._sites_of = by_point
    m._points_of = by_site


# [snippet p2-assignment]
def _add_assignment(m: pyo.ConcreteModel) -> None:
    def assign_once(m: Any, i: int) -> Any:
        sites = m._sites_of[i]
        if not sites:
            return pyo.Constraint.Infeasible
        return sum(m.assign[i, j] for j in sites) == 1

    m.assign_once = pyo.Constraint(m.POINTS, rule=assign_once, doc="P2.assign")


# [end snippet]


# [snippet p2-capacity]
def _add_capacity(m: pyo.ConcreteModel, inst: ClusteringInstance) -> None:
    def capacity(m: Any, j: int) -> Any:
        points = m._points_of[j]
        if not points:
            return pyo.Constraint.Skip
        return sum(m.demand[i] * m.assign[i, j] for i in points) <= inst.capacity * m.open_site[j]

    m.capacity = pyo.Constraint(m.SITES, rule=capacity, doc="P2.b")


# [end snippet]


# [snippet p2-link]
def _add_strong_linking(m: pyo.ConcreteModel) -> None:
    def link(m: Any, i: int, j: int) -> Any:
        return m.assign[i, j] <= m.open_site[j]

    m.link = pyo.Constraint(m.PAIRS, rule=link, doc="P2.link")


# [end snippet]


def _add_cover(m: pyo.ConcreteModel, inst: ClusteringInstance) -> None:
    def cover(m: Any, i: int) -> Any:
        return sum(m.open_site[j] for j in m._sites_of[i]) >= 1

    m.cover = pyo.Constraint(m.POINTS, rule=cover, doc="P2.cover")


def _add_site_count(m: pyo.ConcreteModel, inst: ClusteringInstance, max_sites: int | None) -> None:
    total = sum(m.open_site[j] for j in m.SITES)
    least = math.ceil(float(inst.demands.sum()) / inst.capacity - 1e-9)
    m.fewest_sites = pyo.Constraint(expr=total >= least, doc="P2.min")
    if inst.n_medians is not None:
        m.site_count = pyo.Constraint(expr=total == inst.n_medians, doc="P2.count")
    elif max_sites is not None:
        m.site_count = pyo.Constraint(expr=total <= max_sites, doc="P2.count")


def _add_objectives(
    m: pyo.ConcreteModel, inst: ClusteringInstance, objective: str, weight: float | None
) -> None:
    count = sum(m.open_site[j] for j in m.SITES)
    cost = sum(m.cost[p] * m.assign[p] for p in m.PAIRS)
    m.number_of_sites = pyo.Objective(expr=count, doc="P2.obj.count")
    m.assignment_cost = pyo.Objective(expr=cost, doc="P2")
    w = weight if weight is not None else lexicographic_weight(inst)
    m.weighted = pyo.Objective(expr=count + w * cost, doc="P2.obj.weighted")
    active = {"count": m.number_of_sites, "cost": m.assignment_cost, "weighted": m.weighted}
    if inst.n_medians is not None and objective != "cost":
        raise ValueError("p-median mode fixes the number of sites: use objective='cost'")
    for obj in (m.number_of_sites, m.assignment_cost, m.weighted):
        obj.deactivate()
    active[objective].activate()


def lexicographic_weight(inst: ClusteringInstance) -> float:
    """A weight w with w x (largest possible assignment cost) < 1.

    Any assignment costs at most C = sum_i max_j c_ij; with w = 1 / (2C), one site fewer
    always outweighs any change of cost, so the weighted objective ranks solutions as the
    lexicographic order does (argument in ``formulations/p2-clustering.md``).
    """
    worst = np.zeros(inst.n_points)
    np.maximum.at(worst, inst.pairs[:, 0], inst.pair_cost)
    total = float(worst.sum())
    return 1.0 / (2.0 * total) if total > 0 else 1.0
