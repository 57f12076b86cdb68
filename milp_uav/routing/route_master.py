"""The route master LP of branch-price-and-cut: columns are routes, rows grow with cuts.

One LP per lexicographic level, held by HiGHS (:class:`milp_uav.solve.LpMaster`) for
the whole tree: a node only changes bounds (its banned arcs fix the columns that use
them to 0; its fleet branch moves the fleet row's bounds). Rows, in this order:

- one per customer: covered exactly once (``partition``) or at most once [P4SP.cover];
- the fleet row: routes flown, within the level's limit and the node's branch
  [P4SP.limit] [BPC.branch.fleet];
- with ``min_served``: customers served, at least that many [P4SP.lex];
- the cuts (:mod:`milp_uav.routing.cuts`), added as they are separated [BPC.src] [BPC.rcc].

Every customer has an artificial column (cost ``big_m``, covers it, no vehicle) so that
every node's LP is feasible; the artificials only relax the master, so every bound
stays valid, and a node whose LP optimum is at least ``big_m`` (more than any solution
costs) has no solution [BPC.artificial].
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from milp_uav.problems.routing import RouteSetValue, RoutingInstance
from milp_uav.routing.cuts import CapacityCut, SubsetRowCut
from milp_uav.routing.lexicographic import LevelKind
from milp_uav.solve import LpMaster

Route = tuple[int, ...]


@dataclass(frozen=True)
class LevelSpec:
    """One level's master: its objective and the rows that fix the earlier levels.

    ``name``: 'served' (maximise customers served), 'fleet' (minimise vehicles) or
    'cost'. ``partition``: every customer covered exactly once (else at most once).
    ``vehicle_cap``: the fleet limit and the earlier vehicles level, whichever is less.
    """

    name: str
    partition: bool
    min_served: int | None = None
    vehicle_cap: int | None = None

    @property
    def kind(self) -> LevelKind:
        return LevelKind.VEHICLES if self.name == "fleet" else LevelKind(self.name)

    def admits(self, value: RouteSetValue, n_customers: int) -> bool:
        """Whether evaluated routes are a solution of this level (of ``n_customers``)."""
        return (
            value.feasible
            and (self.vehicle_cap is None or value.vehicles <= self.vehicle_cap)
            and (self.min_served is None or value.served >= self.min_served)
            and (not self.partition or value.served == n_customers)
        )

    def level_value(self, value: RouteSetValue) -> float:
        """The level's own value of evaluated routes: served, vehicles or cost."""
        if self.name == "served":
            return float(value.served)
        return float(value.vehicles) if self.name == "fleet" else float(value.cost)

    def minimised(self, value: RouteSetValue) -> float:
        """The level's value in the masters' minimising sense (minus the served)."""
        own = self.level_value(value)
        return -own if self.name == "served" else own


@dataclass
class LpPoint:
    """A master LP optimum: value, route column values, row duals."""

    value: float
    routes: NDArray[np.float64]  # one per route column, in the master's order
    artificial: float  # total value of the artificial columns
    duals: NDArray[np.float64]


@dataclass
class PricingTerms:
    """The reduced cost of a route, split as the pricer takes it."""

    arc_reduced: NDArray[np.float64]
    src_penalties: NDArray[np.float64]


@dataclass
class RouteMaster:
    instance: RoutingInstance
    customers: list[int]
    spec: LevelSpec
    log: bool = False
    routes: list[Route] = field(default_factory=list)
    costs: list[float] = field(default_factory=list)
    subset_rows: list[tuple[SubsetRowCut, int]] = field(default_factory=list)
    capacity_cuts: list[tuple[CapacityCut, int]] = field(default_factory=list)
    capacity_arcs: list[NDArray[np.bool_]] = field(default_factory=list)  # into each set

    def __post_init__(self) -> None:
        inst, spec = self.instance, self.spec
        self.n = inst.n_nodes
        self.row_of = {j: k for k, j in enumerate(self.customers)}
        lower = [1.0 if spec.partition else -math.inf] * len(self.customers)
        upper = [1.0] * len(self.customers)
        self.fleet_row = len(lower)
        lower.append(-math.inf)
        upper.append(float(spec.vehicle_cap) if spec.vehicle_cap is not None else math.inf)
        self.served_row: int | None = None
        if spec.min_served is not None:
            self.served_row = len(lower)
            lower.append(float(spec.min_served))
            upper.append(math.inf)
        self.lp = LpMaster(lower, upper, log=self.log)
        self.row_lower, self.row_upper = lower, upper
        self.arc_objective = self._arc_objective()
        self.big_m = self._big_m()
        self.n_artificial = 0
        if spec.partition or spec.min_served is not None:
            for j in self.customers:
                rows, values = [self.row_of[j]], [1.0]
                if self.served_row is not None:
                    rows.append(self.served_row)
                    values.append(1.0)
                self.lp.add_column(self.big_m, rows, values)
                self.n_artificial += 1
        self.arc_i: list[NDArray[np.int64]] = []
        self.arc_j: list[NDArray[np.int64]] = []
        self.index: dict[Route, int] = {}
        self._flat: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]] | None = None

    def _arc_objective(self) -> NDArray[np.float64]:
        """The level's column cost split over the arcs of a route."""
        inst, n = self.instance, self.instance.n_nodes
        out = np.zeros((n, n))
        if self.spec.name == "cost":
            out += inst.cost
            out[0, 1:] += inst.fixed_vehicle_cost
        elif self.spec.name == "fleet":
            out[0, 1:] += 1.0
        else:  # served: minimise minus the customers served
            out[:, 1:] -= 1.0
        return out

    def _big_m(self) -> float:
        """More than the level's objective of any elementary route set, plus one."""
        if self.spec.name == "fleet":
            return float(len(self.customers) + 1)
        if self.spec.name == "served":
            return 1.0
        into = self.arc_objective.copy()
        np.fill_diagonal(into, -np.inf)
        worst = into[:, self.customers].max(axis=0).clip(min=0.0).sum()
        back = max(float(into[self.customers, 0].max()), 0.0)
        return float(1.0 + worst + len(self.customers) * back)

    def route_cost(self, route: Route) -> float:
        return _along(self.arc_objective, route)

    def add_route(self, route: Route) -> int:
        """The route as a new column (its index among the route columns)."""
        if route in self.index:
            return self.index[route]
        counts: dict[int, float] = {}
        for j in route:
            counts[self.row_of[j]] = counts.get(self.row_of[j], 0.0) + 1.0
        rows, values = list(counts), list(counts.values())
        rows.append(self.fleet_row)
        values.append(1.0)
        if self.served_row is not None:
            rows.append(self.served_row)
            values.append(float(len(route)))
        for cuts in (self.subset_rows, self.capacity_cuts):
            for cut, row in cuts:
                a = cut.coefficient(route)
                if a:
                    rows.append(row)
                    values.append(float(a))
        cost = self.route_cost(route)
        self.lp.add_column(cost, rows, values)
        nodes = np.array((0, *route, 0))
        self.arc_i.append(nodes[:-1])
        self.arc_j.append(nodes[1:])
        self.routes.append(route)
        self.costs.append(cost)
        self.index[route] = len(self.routes) - 1
        return self.index[route]

    def _add_cut_row(self, cut: SubsetRowCut | CapacityCut, lower: float, upper: float) -> int:
        columns, values = [], []
        for k, route in enumerate(self.routes):
            a = cut.coefficient(route)
            if a:
                columns.append(self.n_artificial + k)
                values.append(float(a))
        self.row_lower.append(lower)
        self.row_upper.append(upper)
        return self.lp.add_row(lower, upper, columns, values)

    def add_subset_row(self, cut: SubsetRowCut) -> None:
        self.subset_rows.append((cut, self._add_cut_row(cut, -math.inf, 1.0)))

    def add_capacity_cut(self, cut: CapacityCut) -> None:
        self.capacity_cuts.append((cut, self._add_cut_row(cut, float(cut.rhs), math.inf)))
        self.capacity_arcs.append(cut.arcs(self.n))

    def set_node(self, banned: NDArray[np.bool_], fleet: tuple[float, float]) -> None:
        """Fix to 0 the columns over banned arcs (free the others); the fleet row's bounds."""
        if self.routes:
            flat_i, flat_j, starts = self._flat_arcs()
            uses = np.logical_or.reduceat(banned[flat_i, flat_j], starts)
            columns = self.n_artificial + np.arange(len(self.routes))
            self.lp.set_uppers(columns, np.where(uses, 0.0, np.inf))
        cap = self.spec.vehicle_cap
        upper = min(fleet[1], float(cap)) if cap is not None else fleet[1]
        self.lp.set_row_bounds(self.fleet_row, fleet[0], upper)
        self.row_lower[self.fleet_row], self.row_upper[self.fleet_row] = fleet[0], upper

    def _flat_arcs(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Every route's arcs end to end, and where each route's start (cached)."""
        if self._flat is None or len(self._flat[2]) != len(self.routes):
            lengths = np.array([len(a) for a in self.arc_i])
            starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
            self._flat = (np.concatenate(self.arc_i), np.concatenate(self.arc_j), starts)
        return self._flat

    def solve(self, time_limit_s: float) -> LpPoint | None:
        if self.lp.n_columns == 0:  # HiGHS calls an empty model no LP: its optimum is 0
            rows = int(self.lp.h.getNumRow())
            return LpPoint(0.0, np.zeros(0), 0.0, np.zeros(rows))
        # HiGHS's clock adds up every run of the master: the limit is on this run alone
        _status, z, x, y = self.lp.solve(self.lp.run_time_s + time_limit_s)
        if z is None:
            return None
        a = self.n_artificial
        return LpPoint(float(z), np.asarray(x[a:]), float(np.sum(x[:a])), np.asarray(y))

    def dual_value(self, duals: NDArray[np.float64]) -> float | None:
        """The rows' part of the Lagrangian at these duals (:func:`rows_dual_value`)."""
        return rows_dual_value(duals, self.row_lower, self.row_upper)

    def reduced_cost(self, route: Route, terms: PricingTerms) -> float:
        """The reduced cost of a route under the duals the terms were made of."""
        value = _along(terms.arc_reduced, route)
        for k, (cut, _) in enumerate(self.subset_rows):
            if terms.src_penalties[k]:
                value += terms.src_penalties[k] * cut.coefficient(route)
        return value

    def pricing_terms(self, duals: NDArray[np.float64]) -> PricingTerms:
        """Reduced cost of an arc (and the subset-row penalties) under HiGHS's duals.

        A column's reduced cost is c - A^T y: each visit to j takes y_j (and y_served), each
        route y_fleet, each entry into a capacity cut's set its y, each second visit to a
        subset-row cut's triple its y (<= 0, so a penalty -y >= 0).
        """
        arc = self.arc_objective.copy()
        prize = np.zeros(self.n)
        for j, row in self.row_of.items():
            prize[j] = duals[row]
        if self.served_row is not None:
            prize[self.customers] += duals[self.served_row]
        arc -= prize[None, :]
        arc[0, 1:] -= duals[self.fleet_row]
        for (_, row), into in zip(self.capacity_cuts, self.capacity_arcs, strict=True):
            if duals[row] != 0.0:
                arc[into] -= duals[row]
        penalties = np.array([max(-duals[row], 0.0) for _, row in self.subset_rows])
        return PricingTerms(arc, penalties)

    def src_arrays(self) -> tuple[NDArray[np.int32], NDArray[np.bool_] | None]:
        """The subset-row cuts' triples and memories as the pricer takes them."""
        sets = np.array([cut.triple for cut, _ in self.subset_rows], dtype=np.int32).reshape(-1, 3)
        memory = np.zeros((len(self.subset_rows), self.n), dtype=bool)
        for k, (cut, _) in enumerate(self.subset_rows):
            memory[k, list(cut.memory)] = True
        return sets, memory

    def arc_flows(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        flow = np.zeros((self.n, self.n))
        for k in np.flatnonzero(values > 1e-9):
            np.add.at(flow, (self.arc_i[k], self.arc_j[k]), values[k])
        return flow


def _along(matrix: NDArray[np.float64], route: Route) -> float:
    """The sum of an arc matrix over the route's arcs, depot to depot."""
    nodes = (0, *route, 0)
    return float(sum(matrix[a, b] for a, b in itertools.pairwise(nodes)))


def rows_dual_value(
    duals: NDArray[np.float64], lower: Sequence[float], upper: Sequence[float]
) -> float | None:
    """The rows' part of the Lagrangian at these duals: each row's active side times its
    dual (None when a dual has the sign of an infinite side: no bound there)."""
    total = 0.0
    for y, low, up in zip(duals, lower, upper, strict=True):
        if abs(y) <= 1e-12:
            continue
        side = low if y > 0 else up
        if not math.isfinite(side):
            return None
        total += y * side
    return total
