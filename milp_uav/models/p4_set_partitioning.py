"""P4 as a set-partitioning (set-packing) MILP over enumerated routes.

See ``formulations/p4-set-partitioning.md`` for the model and the argument for its
exactness.

Sets
    ROUTES            feasible routes, one cheapest order per customer subset
    CUSTOMERS         customers that some route serves
Parameters
    c_r               cost of route r (energy, fixed cost included)
    a_jr              1 if route r serves customer j
Variables
    use[r]            1 if route r is flown
Constraints
    cover[j]          sum_r a_jr use[r] <= 1 (= 1: every customer served)  [P4SP.cover]
    fleet_limit       sum_r use[r] <= U_max                                [P4SP.limit]
    level_served      sum_r |r| use[r] >= S*                               [P4SP.lex]
    level_vehicles    sum_r use[r] <= U*                                   [P4SP.lex]
Objectives
    served            max sum_r |r| use[r]                                 [P4SP.obj.served]
    fleet             min sum_r use[r]                                     [P4SP.obj.fleet]
    total_cost        min sum_r c_r use[r]                                 [P4SP]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyomo.environ as pyo
from scipy import sparse

from milp_uav.solve import CompiledModel

SP_OBJECTIVES = ("served", "fleet", "total_cost")


def build_p4_sp_model(
    routes: Sequence[tuple[int, ...]],
    costs: Sequence[float],
    *,
    partition: bool = False,
    objective: str = "total_cost",
    min_served: int | None = None,
    max_vehicles: int | None = None,
    fleet_limit: int | None = None,
    relax: bool = False,
    name: str = "",
) -> pyo.ConcreteModel:
    """The set-partitioning model over the given routes.

    ``partition``: every customer served by some route must be covered exactly once
    (the Solomon convention, or P4 once level 1 has shown that all can be served);
    otherwise at most once. ``relax`` makes ``use`` continuous (the LP master of column
    generation).
    """
    if objective not in SP_OBJECTIVES:
        raise ValueError(f"objective {objective!r} not understood; use one of {SP_OBJECTIVES}")
    m = pyo.ConcreteModel(name=f"P4 set partitioning {name}".strip())
    m.ROUTES = pyo.RangeSet(0, len(routes) - 1, doc="enumerated routes")
    customers = sorted({j for r in routes for j in r})
    m.CUSTOMERS = pyo.Set(initialize=customers, ordered=True, doc="customers some route serves")
    m.cost = pyo.Param(m.ROUTES, initialize=dict(enumerate(float(c) for c in costs)))
    m.size = pyo.Param(m.ROUTES, initialize={k: len(r) for k, r in enumerate(routes)})
    domain = pyo.UnitInterval if relax else pyo.Binary
    m.use = pyo.Var(m.ROUTES, domain=domain, doc="route r is flown")
    serving: dict[int, list[int]] = {j: [] for j in customers}
    for k, r in enumerate(routes):
        for j in r:
            serving[j].append(k)
    m._routes = list(routes)
    m._index = {frozenset(r): k for k, r in enumerate(routes)}  # customer set -> route
    m._serving = serving
    m._partition = partition
    m._most_vehicles = min((v for v in (max_vehicles, fleet_limit) if v is not None), default=None)
    m._min_served = min_served

    # [snippet p4sp-cover]
    def cover(m: Any, j: int) -> Any:
        total = sum(m.use[k] for k in m._serving[j])
        return total == 1 if partition else total <= 1

    m.cover = pyo.Constraint(m.CUSTOMERS, rule=cover, doc="P4SP.cover")
    # [end snippet]
    flown = sum(m.use[k] for k in m.ROUTES)
    served = sum(m.size[k] * m.use[k] for k in m.ROUTES)
    if fleet_limit is not None:
        m.fleet_limit = pyo.Constraint(expr=flown <= fleet_limit, doc="P4SP.limit")
    if min_served is not None:
        m.level_served = pyo.Constraint(expr=served >= min_served, doc="P4SP.lex")
    if max_vehicles is not None:
        m.level_vehicles = pyo.Constraint(expr=flown <= max_vehicles, doc="P4SP.lex")
    m.served = pyo.Objective(expr=served, sense=pyo.maximize, doc="P4SP.obj.served")
    m.fleet = pyo.Objective(expr=flown, doc="P4SP.obj.fleet")
    m.total_cost = pyo.Objective(expr=sum(m.cost[k] * m.use[k] for k in m.ROUTES), doc="P4SP")
    for obj in SP_OBJECTIVES:
        getattr(m, obj).deactivate()
    getattr(m, objective).activate()
    return m


def chosen_routes(m: Any) -> list[tuple[int, ...]]:
    """The routes a solved model flies."""
    return [m._routes[k] for k in m.ROUTES if (m.use[k].value or 0.0) > 0.5]


def start_is_feasible(m: Any, routes: Sequence[tuple[int, ...]]) -> bool:
    """Whether these routes are a feasible point of the model: each one a listed route,
    disjoint, covering every customer when the model partitions, within its fleet and
    served levels. Only such a start bounds the model's optimum."""
    if any(frozenset(r) not in m._index for r in routes):
        return False
    served = [j for r in routes for j in r]
    if len(served) != len(set(served)):
        return False
    if m._partition and set(served) != set(m.CUSTOMERS):
        return False
    if m._min_served is not None and len(served) < m._min_served:
        return False
    return m._most_vehicles is None or len(routes) <= m._most_vehicles


def start_from_routes(m: Any, routes: Sequence[tuple[int, ...]]) -> list[tuple[Any, float]]:
    """A MIP start: use the model's route for each given route's customer set (if listed)."""
    chosen = {m._index[frozenset(r)] for r in routes if frozenset(r) in m._index}
    return [(m.use[k], 1.0 if k in chosen else 0.0) for k in m.ROUTES]


def sp_matrices(
    routes: Sequence[tuple[int, ...]],
    costs: Sequence[float],
    *,
    partition: bool = False,
    objective: str = "total_cost",
    min_served: int | None = None,
    max_vehicles: int | None = None,
    fleet_limit: int | None = None,
) -> CompiledModel:
    """The model of :func:`build_p4_sp_model` directly in matrix form (no Pyomo).

    The same columns (one per route, in order), rows and objective; it is what the
    router solves, because building and compiling the Pyomo model of a few hundred
    thousand routes takes longer than many time limits (a test checks that both give
    the same matrices). Columns are the route indices.
    """
    if objective not in SP_OBJECTIVES:
        raise ValueError(f"objective {objective!r} not understood; use one of {SP_OBJECTIVES}")
    n = len(routes)
    customers = sorted({j for r in routes for j in r})
    row_of = {j: k for k, j in enumerate(customers)}
    sizes = np.array([len(r) for r in routes], dtype=float)
    extra: list[tuple[np.ndarray, float, float]] = []  # (coefficients, lower, upper)
    if fleet_limit is not None:
        extra.append((np.ones(n), -math.inf, float(fleet_limit)))
    if min_served is not None:
        extra.append((sizes, float(min_served), math.inf))
    if max_vehicles is not None:
        extra.append((np.ones(n), -math.inf, float(max_vehicles)))
    rows, cols, vals = [], [], []
    for k, r in enumerate(routes):
        for j in set(r):
            rows.append(row_of[j])
            cols.append(k)
            vals.append(float(r.count(j)))
    for e, (coefficients, _, _) in enumerate(extra):
        nonzero = np.flatnonzero(coefficients)
        rows += [len(customers) + e] * len(nonzero)
        cols += nonzero.tolist()
        vals += coefficients[nonzero].tolist()
    n_rows = len(customers) + len(extra)
    matrix = sparse.csc_array((vals, (rows, cols)), shape=(n_rows, n))
    matrix.sort_indices()
    cover_lower = 1.0 if partition else -math.inf
    cost = {"served": sizes, "fleet": np.ones(n), "total_cost": np.asarray(costs, dtype=float)}
    return CompiledModel(
        columns=list(range(n)),
        rows=[f"cover[{j}]" for j in customers] + ["level"] * len(extra),
        cost=cost[objective].copy(),
        offset=0.0,
        maximise=objective == "served",
        col_lower=np.zeros(n),
        col_upper=np.ones(n),
        integer=np.ones(n, dtype=bool),
        row_lower=np.array([cover_lower] * len(customers) + [lo for _, lo, _ in extra]),
        row_upper=np.array([1.0] * len(customers) + [up for _, _, up in extra]),
        matrix=matrix,
    )


def n_cover_rows(compiled: CompiledModel) -> int:
    """How many of the model's first rows are the ``cover[j]`` rows :func:`sp_matrices`
    writes (the levels' and callers' rows follow them)."""
    n = 0
    for name in compiled.rows:
        if not str(name).startswith("cover["):
            break
        n += 1
    return n
