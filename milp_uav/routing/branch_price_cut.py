"""Branch-price-and-cut for P4 (``formulations/p4-branch-price-cut.md``).

Each lexicographic level (served, vehicles, cost; or cost alone) is solved by a best-bound
search over the route master (:mod:`milp_uav.routing.route_master`):

- at a node, column generation prices routes with the duals by the compiled ng-route
  labelling (:mod:`milp_uav.routing.labelling`): cheap passes over each node's cheapest arcs
  first, the complete one when it finds nothing; completion bounds prune the labels
  that cannot lead to a negative reduced cost [BPC.price] [BPC.completion]. Each
  complete pricing gives a valid bound on the node (Lasdon's, or Farley's at the fleet
  level); at convergence the LP optimum is the node's bound [BPC.bound];
- once converged, violated subset-row cuts (limited memory) and rounded capacity cuts
  are added and the node is priced again, while the bound still rises [BPC.src]
  [BPC.rcc];
- a fractional node branches on the number of routes, then on the arc whose flow is
  nearest 1/2 (banned in one child; in the other, every other arc out of its tail and
  into its head is banned) [BPC.branch.fleet] [BPC.branch.arc]; the children inherit
  the node's bound;
- incumbents come from the warm start, integral node LPs, a limited-discrepancy dive
  from the root (fix a route of the LP point, price again, repeat) [BPC.dive] and the
  restricted master solved as a MILP (at the root and every few nodes);
- after the root's dive, and at the nodes below whose gap has shrunk enough, every
  route whose reduced cost (its subset-row penalties counted) fits in the node's gap is
  listed and, if the list completes, the level's MILP over them settles the node (at the
  root, the level) [BPC.enum].

A node whose pricing stops by the label budget or the deadline keeps its parent's bound,
so every bound reported is one: the least over the open nodes.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.problems.routing import (
    RoutingInstance,
    evaluate_routes,
)
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.column_generation import (
    RoutePoolLevels,
    integer_master,
    level_spec,
    route_cost,
    start_route_method,
)
from milp_uav.routing.cuts import least_demands, separate_capacity, separate_subset_rows
from milp_uav.routing.enumerate import (
    ReducedCostLimit,
    SubsetRowPenalties,
    enumerate_routes,
    work_budget,
)
from milp_uav.routing.labelling import LabellingData, completion_bounds, price_routes
from milp_uav.routing.lexicographic import (
    LevelKind,
    LevelOutcome,
    LevelTargets,
    Routes,
    solve_levels,
    time_left,
)
from milp_uav.routing.route_master import LevelSpec, LpPoint, RouteMaster
from milp_uav.solve import SolverOptions
from milp_uav.work import note_cap_hit

METHOD = "bpc"
NEGATIVE_RC = -1e-7
# Out-arcs per node of the heuristic pricing passes, cheapest in reduced cost first.
HEURISTIC_ARCS = (4, 8)
# The share of the time left that listing the routes in the root's gap may take.
ENUMERATION_SHARE = 0.1
# ... and its MILP, of the time left after the listing (the tree search has the rest).
MILP_SHARE = 0.25
# Below the root, a node's gap is listed only when its limit is at most this share of the
# least limit whose listing (or MILP) did not finish: failures are not repeated at once.
LISTING_RETRY = 0.5
INTEGRAL_TOL = 1e-6


@dataclass(frozen=True)
class BranchPriceCutOptions(SolverOptions):
    """Branch-price-and-cut settings (``time_limit_s``: the whole run).

    ``ng_size``: the ng-neighbourhoods of the pricing (None: elementary, at most 64
    customers); ``heuristic_labels``: the label budget of the cheap pricing pass;
    ``max_labels``: of the complete one (hitting it leaves the node's bound unproven);
    ``cut_rounds``: separation rounds per node; ``max_subset_rows``: cuts of that family
    in the master; ``node_limit``: nodes per level; ``master_milp_every``: nodes between
    two restricted-master MILPs; ``smoothing``: the weight of the best-bound duals in
    the pricing's duals (0: none). The root's dive [BPC.dive]: ``dive_nodes`` priced
    nodes in all (0: no dive), ``dive_discrepancy`` other choices than the first along
    a dive, tried in the first ``dive_depth`` fixings only. ``enumeration_routes``: the
    most routes listed in the root's gap for the level's MILP [BPC.enum] (0: no listing),
    ``node_enumeration_routes`` in the gap of a node below it (0: none there).
    """

    ng_size: int | None = 8
    heuristic_labels: int = 30_000
    max_labels: int = 5_000_000
    columns_per_iteration: int = 300
    cut_rounds: int = 12
    max_subset_rows: int = 200
    node_limit: int = 50_000
    master_milp_every: int = 25
    smoothing: float = 0.0
    dive_nodes: int = 60
    dive_discrepancy: int = 2
    dive_depth: int = 3
    enumeration_routes: int = 20_000
    # HiGHS took 29 s (stopped) on one node's 12,137 routes, 0.03-0.65 s on 469-1,655
    node_enumeration_routes: int = 4_000
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ng_size is not None and not 1 <= self.ng_size <= 64:
            raise InputError(f"ng_size: must be between 1 and 64 or None, got {self.ng_size}")
        for name in ("heuristic_labels", "max_labels", "columns_per_iteration", "node_limit"):
            if getattr(self, name) < 1:
                raise InputError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.smoothing < 1.0:
            raise InputError(f"smoothing: must be in [0, 1), got {self.smoothing}")
        for name in (
            "cut_rounds",
            "max_subset_rows",
            "master_milp_every",
            "dive_nodes",
            "dive_discrepancy",
            "dive_depth",
            "enumeration_routes",
            "node_enumeration_routes",
        ):
            if getattr(self, name) < 0:
                raise InputError(f"{name}: must be >= 0, got {getattr(self, name)}")


@dataclass(order=True)
class _Node:
    bound: float
    order: int
    banned: frozenset[tuple[int, int]] = field(compare=False)
    fleet: tuple[float, float] = field(compare=False)
    depth: int = field(compare=False, default=0)


@dataclass
class _NodeLp:
    """What pricing one node gave: its bound and last LP point (None if not converged)."""

    bound: float
    point: LpPoint | None
    converged: bool
    least_reduced_cost: float = 0.0  # of the last complete pricing, when converged


class _Search:
    """One level's best-bound search (all values in the master's minimising sense)."""

    def __init__(
        self,
        instance: RoutingInstance,
        customers: list[int],
        spec: LevelSpec,
        data: LabellingData,
        pool: dict[tuple[int, ...], float],
        options: BranchPriceCutOptions,
        deadline: float,
    ) -> None:
        self.instance = instance
        self.spec = spec
        self.options = options
        self.deadline = deadline
        self.data = data
        self.pool = pool
        self.master = RouteMaster(
            instance,
            customers,
            spec,
            log=options.log,
        )
        for route in pool:
            self.master.add_route(route)
        self.n = instance.n_nodes
        # every solution's value is a multiple of this (None: no such step is known)
        self.grain: float | None = 1.0 if spec.name != "cost" else cost_grain(instance)
        self.best_value = math.inf
        self.best_routes: Routes | None = None
        self.demands = least_demands(instance.resource)
        self.stats: dict[str, Any] = {
            "nodes": 0,
            "pricings": 0,
            "complete_pricings": 0,
            "subset_rows": 0,
            "capacity_cuts": 0,
            "dive_nodes": 0,
            "dive_incumbents": 0,
            "dive_seconds": 0.0,
        }
        # a bound from the MILP over the routes that fit in the root's gap [BPC.enum]
        self.enumeration_bound = -math.inf
        # the least limit whose listing did not complete, or whose MILP did not finish
        self.listing_failed_at = math.inf

    # --- incumbents ------------------------------------------------------------------

    def offer(self, routes: Routes | None) -> None:
        """Keep the routes if they solve the level better than the incumbent."""
        if routes is None:
            return
        value = evaluate_routes(self.instance, routes)
        if not self.spec.admits(value, len(self.master.customers)):
            return
        level = self.spec.minimised(value)
        if level < self.best_value - 1e-9:
            self.best_value = level
            self.best_routes = [tuple(r) for r in routes]

    def prunes(self, bound: float) -> bool:
        """Whether a node with this bound cannot hold a better solution."""
        if not math.isfinite(bound):
            return bound > 0
        if self.grain is not None:
            steps = math.ceil(bound / self.grain - 1e-6)
            return steps * self.grain >= self.best_value - 1e-6 * self.grain
        return bound >= self.best_value - 1e-6 * max(1.0, abs(self.best_value))

    def master_milp(self) -> None:
        left = time_left(self.deadline)
        if left < 0.2:
            return
        solver = self.options.for_solve(min(max(0.1 * left, 0.2), 20.0))
        routes, _, _ = integer_master(
            self.instance,
            self.spec,
            self.pool,
            list(self.master.routes),
            self.best_routes,
            solver,
            len(self.master.customers),
        )
        self.offer(routes)

    # --- one node ----------------------------------------------------------------------

    def kappa(self, fleet: tuple[float, float]) -> float:
        """At most this many routes in any solution of the node (Lasdon's multiplier)."""
        cap = self.spec.vehicle_cap
        upper = min(fleet[1], float(cap)) if cap is not None else fleet[1]
        return float(min(upper, len(self.master.customers)))

    def lagrangian(self, z: float | None, rc: float, fleet: tuple[float, float]) -> float | None:
        """The node's bound from the rows' dual value z and a complete pricing's least
        reduced cost rc at the same duals [BPC.bound]."""
        if z is None:
            return None
        rc = min(rc, 0.0)
        if self.spec.name == "fleet":
            return z / (1.0 - rc)  # Farley: every route costs 1, the artificials more
        return z + self.kappa(fleet) * rc

    def price(
        self, duals: np.ndarray, allowed: np.ndarray
    ) -> tuple[list[tuple[int, ...]], float | None]:
        """New routes of negative reduced cost, and the least reduced cost if proven.

        Heuristic passes first (each node's few cheapest arcs in reduced cost, within a
        small label budget), the complete labelling only when they find nothing new.
        """
        terms = self.master.pricing_terms(duals)
        sets, memory = self.master.src_arrays()
        self.stats["pricings"] += 1
        passes = [
            (_cheapest_arcs(terms.arc_reduced, allowed, k), self.options.heuristic_labels)
            for k in HEURISTIC_ARCS
            if k < self.n - 1
        ]
        passes.append((allowed, self.options.max_labels))
        for arcs, budget in passes:
            result = price_routes(
                self.data,
                terms.arc_reduced,
                arcs,
                sets,
                terms.src_penalties,
                memory,
                max_labels=budget,
                keep=self.options.columns_per_iteration,
                deadline=self.deadline,
            )
            fresh = [r for r, _ in result.routes if r not in self.master.index]
            exact = arcs is allowed and result.min_reduced_cost is not None
            if exact:
                self.stats["complete_pricings"] += 1
            if fresh or exact:
                return fresh, result.min_reduced_cost if exact else None
            if time_left(self.deadline) <= 0:
                break
        return [], None

    def column_generation(self, node: _Node, allowed: np.ndarray) -> _NodeLp:
        """Price the node's LP to convergence (or the deadline); its best bound.

        Duals are smoothed towards the best-bound duals so far (Wentges 1997): the pricing
        runs at alpha * centre + (1 - alpha) * LP duals, and again at the LP duals when
        that finds no route of negative reduced cost there (a mispricing) [BPC.smooth].
        """
        bound = node.bound
        point = None
        centre: np.ndarray | None = None
        centre_value = -math.inf
        while time_left(self.deadline) > 0:
            point = self.master.solve(max(time_left(self.deadline), 0.1))
            if point is None:
                return _NodeLp(bound, None, False)
            fresh: list[tuple[int, ...]] = []
            rc: float | None = None
            smooth = centre is not None and self.options.smoothing > 0.0
            for alpha in (self.options.smoothing, 0.0) if smooth else (0.0,):
                duals = point.duals
                if alpha > 0.0 and centre is not None:
                    duals = alpha * centre + (1.0 - alpha) * point.duals
                fresh, rc = self.price(duals, allowed)
                if rc is not None:
                    value = self.lagrangian(self.master.dual_value(duals), rc, node.fleet)
                    if alpha == 0.0 and value is None:
                        value = self.lagrangian(point.value, rc, node.fleet)
                    if value is not None:
                        bound = max(bound, value)
                        if value > centre_value:
                            centre, centre_value = duals, value
                if alpha > 0.0:
                    now = self.master.pricing_terms(point.duals)
                    fresh = [r for r in fresh if self.master.reduced_cost(r, now) < NEGATIVE_RC]
                if fresh:
                    break
            if self.prunes(bound):
                return _NodeLp(bound, point, False)
            if not fresh:
                if rc is None:
                    return _NodeLp(bound, point, False)
                return _NodeLp(max(bound, point.value), point, True, min(rc, 0.0))
            for route in fresh:
                self.pool.setdefault(route, route_cost(self.instance, route))
                self.master.add_route(route)
        return _NodeLp(bound, point, False)

    def separate(self, point: LpPoint) -> int:
        """Add violated cuts of the node's LP point; how many."""
        master, added = self.master, 0
        room = self.options.max_subset_rows - len(master.subset_rows)
        if room > 0:
            known = {cut.triple for cut, _ in master.subset_rows}
            for cut in separate_subset_rows(
                master.routes, point.routes, self.n, max_cuts=min(room, 40), known=known
            ):
                master.add_subset_row(cut)
                added += 1
                self.stats["subset_rows"] += 1
        if self.spec.partition and point.artificial < INTEGRAL_TOL:
            known_sets = {cut.customers for cut, _ in master.capacity_cuts}
            flow = master.arc_flows(point.routes)
            for capacity_cut in separate_capacity(
                flow, self.demands, self.instance.capacity, known=known_sets
            ):
                master.add_capacity_cut(capacity_cut)
                added += 1
                self.stats["capacity_cuts"] += 1
        return added

    def enter(self, node: _Node) -> np.ndarray:
        """Set the master to the node's bans and fleet bounds; the arcs it allows."""
        banned = np.zeros((self.n, self.n), dtype=bool)
        for i, j in node.banned:
            banned[i, j] = True
        self.master.set_node(banned, node.fleet)
        allowed = ~banned
        np.fill_diagonal(allowed, False)
        return allowed

    def solve_node(self, node: _Node) -> _NodeLp:
        """Column generation and cut rounds at one node."""
        allowed = self.enter(node)
        lp = self.column_generation(node, allowed)
        rounds = 0
        history = [lp.bound]
        while (
            lp.converged
            and lp.point is not None
            and rounds < self.options.cut_rounds
            and not _integral(lp.point)
            and time_left(self.deadline) > 0
        ):
            if not self.separate(lp.point):
                break
            rounds += 1
            lp = self.column_generation(_Node(lp.bound, 0, node.banned, node.fleet), allowed)
            history.append(lp.bound)
            if len(history) >= 4 and history[-1] - history[-4] < 1e-4 * max(1.0, abs(history[-1])):
                break  # tailing off: branch instead
        return lp

    # --- the dive ----------------------------------------------------------------------

    def dive(self, node: _Node, lp: _NodeLp) -> None:
        """Limited-discrepancy diving from a converged fractional node, for incumbents
        [BPC.dive]: fix the routes at 1 and the largest fractional route (their arcs
        forced, as in the arc branch's second child), price the child to convergence,
        repeat until the LP is integral, infeasible or cannot beat the incumbent. In the
        first ``dive_depth`` fixings the next routes of the list are tried as well, at
        most ``dive_discrepancy`` such other choices along a dive. Its nodes never enter
        the search's tree, so no bound comes from them."""
        if self.options.dive_nodes == 0:
            return
        start = time.perf_counter()
        before = self.best_value
        self._dive(node, lp, frozenset(), depth=0, discrepancy=0)
        self.stats["dive_seconds"] += round(time.perf_counter() - start, 3)
        self.stats["dive_incumbents"] += int(self.best_value < before - 1e-9)

    def _dive(
        self,
        node: _Node,
        lp: _NodeLp,
        fixed: frozenset[tuple[int, ...]],
        depth: int,
        discrepancy: int,
    ) -> None:
        assert lp.point is not None
        x = lp.point.routes
        at_one: list[tuple[int, ...]] = []
        fractional: list[tuple[int, ...]] = []
        for k in np.argsort(-x, kind="stable"):
            if x[k] < INTEGRAL_TOL:
                break
            route = self.master.routes[k]
            if route in fixed or len(set(route)) != len(route):
                continue  # a route visiting a CH twice cannot be fixed
            (at_one if x[k] > 1.0 - INTEGRAL_TOL else fractional).append(route)
        for tried, route in enumerate(fractional):
            if tried > 0 and (
                depth >= self.options.dive_depth
                or discrepancy + tried > self.options.dive_discrepancy
            ):
                return
            if self.stats["dive_nodes"] >= self.options.dive_nodes or time_left(self.deadline) <= 0:
                return
            banned = set(node.banned)
            for kept in (*at_one, route):
                banned |= self.forced_route(kept)
            child = _Node(lp.bound, 0, frozenset(banned), node.fleet, node.depth + 1)
            self.stats["dive_nodes"] += 1
            child_lp = self.column_generation(child, self.enter(child))
            point = child_lp.point
            if point is not None and child_lp.converged and point.value < self.master.big_m:
                if _integral(point):
                    self.offer([self.master.routes[k] for k in np.flatnonzero(point.routes > 0.5)])
                elif not self.prunes(child_lp.bound):
                    self._dive(
                        child,
                        child_lp,
                        fixed | {*at_one, route},
                        depth + 1,
                        discrepancy + tried,
                    )
            if self.prunes(lp.bound):
                return

    def forced_arcs(self, i: int, j: int) -> set[tuple[int, int]]:
        """The arcs banned to force arc (i, j): every other one out of i and into j
        (the depot excepted) [BPC.branch.arc]."""
        forced: set[tuple[int, int]] = set()
        for k in range(self.n):
            if i != 0 and k != j:
                forced.add((i, k))
            if j != 0 and k != i:
                forced.add((k, j))
        return forced

    def forced_route(self, route: tuple[int, ...]) -> set[tuple[int, int]]:
        """The arcs banned to force every arc of an elementary route: its CHs then lie on
        this route alone."""
        stops = (0, *route, 0)
        forced: set[tuple[int, int]] = set()
        for i, j in itertools.pairwise(stops):
            forced |= self.forced_arcs(i, j)
        return forced

    # --- the routes that fit in the gap ------------------------------------------------

    def list_gap(self, node: _Node, lp: _NodeLp, root: bool) -> bool:
        """List every route whose reduced cost at the node's duals fits in the gap and
        solve the level's MILP over them [BPC.enum]; True when that settles the node (at
        the root: the level). Otherwise a MILP stopped by its time limit may raise the
        node's bound (``lp.bound``; at the root the search's ``enumeration_bound``).

        For any integer point x of the node and sign-feasible duals y, value(x) >= z(y) +
        sum_r rc_r x_r, and every rc_r >= rc_min (the node's last complete pricing), so a
        route of a node's solution worth at most ``target`` has rc_r <= target - z(y) -
        kappa * rc_min. The node's banned arcs get an infinite reduced cost; the listing
        counts the subset-row penalties (a capacity cut's dual is a term of its arcs), and
        keeps a cheapest order of every customer set whose cheapest orders are within the
        limit: so are those of a set in a solution within it. Since any solution better
        than the incumbent made of listed routes is a solution of the level, the MILP's
        optimum settles the node whatever its fleet: no better solution lies there, or
        the MILP found it.
        """
        info = self.stats.setdefault("enumeration", {})
        point = lp.point
        budget = self.options.enumeration_routes if root else self.options.node_enumeration_routes
        if not budget or point is None or self.best_routes is None:
            return False
        if self.spec.name == "served" or self.instance.speeds is not None:
            info["skipped"] = "served level or per-leg speeds"
            return False
        # HiGHS may leave a dual of the wrong sign on a row's infinite side (noise): set
        # to 0 it makes the duals sign-feasible and moves any column's reduced cost by at
        # most 2 * its size (a coefficient is at most 2), which the limit takes in
        duals = point.duals.copy()
        lower, upper = self.master.row_lower, self.master.row_upper
        wrong = np.array(
            [
                (y > 0 and not math.isfinite(lo)) or (y < 0 and not math.isfinite(up))
                for y, lo, up in zip(duals, lower, upper, strict=True)
            ]
        )
        moved = 2.0 * float(np.abs(duals[wrong]).sum()) if wrong.any() else 0.0
        duals[wrong] = 0.0
        z = self.master.dual_value(duals)
        if z is None:
            info["skipped"] = "no dual value at the node's duals"
            return False
        least = lp.least_reduced_cost - moved
        target = self.best_value - (self.grain or 0.0)
        slack = 1e-6 * (1.0 + abs(self.best_value))
        limit = target - z - self.kappa(node.fleet) * least + slack
        left = time_left(self.deadline)
        if limit < 0.0 or left < 1.0:
            if root:
                info["skipped"] = "no gap" if limit < 0.0 else "no time left"
            return False
        if not root and limit > LISTING_RETRY * self.listing_failed_at:
            return False
        start = time.perf_counter()
        terms = self.master.pricing_terms(duals)
        allowed = np.ones((self.n, self.n), dtype=bool)
        np.fill_diagonal(allowed, False)
        for i, j in node.banned:
            allowed[i, j] = False
        arc_reduced = np.where(allowed, terms.arc_reduced, np.inf)
        bound, t0, per_bucket = completion_bounds(self.data, arc_reduced, allowed)
        triples, memory = self.master.src_arrays()
        rows = SubsetRowPenalties.of(triples, memory, terms.src_penalties, self.n)
        routes = enumerate_routes(
            self.instance,
            work_budget(budget, ENUMERATION_SHARE * left),
            reduced=ReducedCostLimit(arc_reduced, bound, t0, per_bucket, limit, rows),
        )
        listing_s = time.perf_counter() - start
        tally = info.setdefault("nodes", {"tried": 0, "listed": 0, "settled": 0, "seconds": 0.0})
        if root:
            info |= {
                "limit": round(limit, 6),
                "wrong_sign_duals": round(moved / 2.0, 12),
                "routes": len(routes),
                "complete": routes.complete,
                "stop": routes.stop_reason,
                "listing_s": round(listing_s, 3),
            }
        else:
            tally["tried"] += 1
        if not routes.complete:
            self.listing_failed_at = min(self.listing_failed_at, limit)
            if not root:
                tally["seconds"] = round(tally["seconds"] + listing_s, 3)
            return False
        left = time_left(self.deadline)
        if left < 0.2:
            return False
        solved, _, milp = integer_master(
            self.instance,
            self.spec,
            self.pool,
            list(routes.routes),
            self.best_routes,
            self.options.for_solve(MILP_SHARE * left),
            len(self.master.customers),
        )
        self.offer(solved)
        if root:
            info |= {"milp": milp.termination.value, "milp_s": round(milp.runtime_s or 0.0, 3)}
        else:
            tally["listed"] += 1
            tally["seconds"] = round(tally["seconds"] + time.perf_counter() - start, 3)
        if milp.termination is Termination.OPTIMAL:
            tally["settled"] += int(not root)
            return True
        self.listing_failed_at = min(self.listing_failed_at, limit)
        if milp.best_bound is not None and math.isfinite(milp.best_bound):
            # every solution better than the incumbent is a point of this MILP
            if root:
                self.enumeration_bound = max(self.enumeration_bound, float(milp.best_bound))
            lp.bound = max(lp.bound, float(milp.best_bound))
        return False

    # --- the tree ----------------------------------------------------------------------

    def children(self, node: _Node, lp: _NodeLp) -> list[_Node]:
        """Branch on the routes flown if fractional, else on the most fractional arc."""
        assert lp.point is not None
        x = lp.point.routes
        flown = float(x.sum())
        if abs(flown - round(flown)) > 1e-4:
            low, high = math.floor(flown), math.ceil(flown)
            return [
                _Node(lp.bound, 0, node.banned, (node.fleet[0], float(low)), node.depth + 1),
                _Node(lp.bound, 0, node.banned, (float(high), node.fleet[1]), node.depth + 1),
            ]
        flow = self.master.arc_flows(x)
        np.fill_diagonal(flow, 0.0)
        score = np.abs(flow - 0.5)
        score[(flow < 1e-6) | (flow > 1.0 - 1e-6)] = np.inf
        where = np.unravel_index(int(np.argmin(score)), score.shape)
        i, j = int(where[0]), int(where[1])
        if not math.isfinite(score[i, j]):
            return []  # integral arc flows on fractional routes: the caller stops, honestly
        forced = set(node.banned) | self.forced_arcs(i, j)
        return [
            _Node(lp.bound, 0, node.banned | {(i, j)}, node.fleet, node.depth + 1),
            _Node(lp.bound, 0, frozenset(forced), node.fleet, node.depth + 1),
        ]

    def run(self) -> tuple[float | None, bool]:
        """The search; the level's bound (None when there is none) and whether it is exact."""
        counter = 0
        root = _Node(-math.inf, 0, frozenset(), (-math.inf, math.inf))
        heap = [root]
        milp_due = 0
        self.stats["stop"] = "search closed"
        while heap:
            if time_left(self.deadline) <= 0:
                self.stats["stop"] = "time limit"
                break
            if self.stats["nodes"] >= self.options.node_limit:
                self.stats["stop"] = f"node limit ({self.options.node_limit})"
                break
            node = heapq.heappop(heap)
            if self.prunes(node.bound):
                continue
            self.stats["nodes"] += 1
            lp = self.solve_node(node)
            if lp.point is not None and lp.converged and lp.point.value >= self.master.big_m:
                continue  # no solution at this node
            if lp.point is not None and lp.converged and _integral(lp.point):
                self.offer([self.master.routes[k] for k in np.flatnonzero(lp.point.routes > 0.5)])
                continue
            if self.prunes(lp.bound):
                continue
            if self.stats["nodes"] == 1 and lp.converged and lp.point is not None:
                self.dive(node, lp)
                self.enter(node)  # the dive left the master at its last node
                if self.prunes(lp.bound):
                    continue
                if self.list_gap(node, lp, root=True):
                    heap.clear()
                    self.stats["stop"] = "closed by the MILP over the routes in the gap"
                    break
            elif lp.converged and lp.point is not None and self.list_gap(node, lp, root=False):
                continue  # the MILP over the routes in the node's gap settled it
            children = self.children(node, lp) if lp.converged and lp.point is not None else []
            if not children:
                node.bound = lp.bound
                heapq.heappush(heap, node)  # unfinished: it stays open with its bound
                self.stats["stop"] = (
                    "time limit"
                    if time_left(self.deadline) <= 0
                    else "label budget of a complete pricing"
                    if not lp.converged
                    else "no branching candidate"
                )
                break
            if self.stats["nodes"] >= milp_due:
                self.master_milp()
                milp_due = self.stats["nodes"] + self.options.master_milp_every
                if self.prunes(lp.bound):
                    continue
            for child in children:
                counter += 1
                child.order = counter
                heapq.heappush(heap, child)
        self.stats["open_nodes"] = len(heap)
        if not heap:
            return (self.best_value if self.best_routes is not None else math.inf), True
        bound = max(min(n.bound for n in heap), self.enumeration_bound)
        if self.prunes(bound):
            return self.best_value, True
        return (bound if math.isfinite(bound) else None), False


def cost_grain(instance: RoutingInstance) -> float | None:
    """The step of which every route set's cost is a multiple, if the arc and vehicle costs
    are multiples of 1, 0.1, 0.01 or 0.001 (Solomon's truncated distances: 0.1).

    A bound then rounds up to the next multiple, which closes the last fraction of the
    gap without pricing it.
    """
    values = np.append(instance.cost.ravel(), instance.fixed_vehicle_cost)
    for grain in (1.0, 0.1, 0.01, 0.001):
        scaled = values / grain
        if np.all(np.abs(scaled - np.round(scaled)) < 1e-9 * np.maximum(1.0, np.abs(scaled))):
            return grain
    return None


def _cheapest_arcs(arc_reduced: np.ndarray, allowed: np.ndarray, k: int) -> np.ndarray:
    """The allowed arcs among each node's k cheapest out-arcs in reduced cost, and every
    allowed arc back to the depot: the graph of a heuristic pricing pass."""
    masked = np.where(allowed, arc_reduced, np.inf)
    masked[:, 0] = np.inf
    order = np.argsort(masked, axis=1, kind="stable")[:, :k]
    keep = np.zeros_like(allowed)
    np.put_along_axis(keep, order, True, axis=1)
    keep &= allowed
    keep[:, 0] = allowed[:, 0]
    return keep


def _integral(point: LpPoint) -> bool:
    x = point.routes
    return point.artificial < INTEGRAL_TOL and bool(
        np.all((x < INTEGRAL_TOL) | (x > 1.0 - INTEGRAL_TOL))
    )


class _BpcLevels(RoutePoolLevels):
    """Each level searched by branch-price-and-cut (a :class:`LevelSolve`)."""

    def __init__(
        self,
        instance: RoutingInstance,
        customers: list[int],
        options: BranchPriceCutOptions,
        details: dict[str, Any],
    ) -> None:
        super().__init__(instance, customers, details)
        self.options = options
        self.data = LabellingData.of(instance, customers, options.ng_size)

    def solve(
        self, kind: LevelKind, targets: LevelTargets, deadline: float, incumbent: Routes | None
    ) -> LevelOutcome:
        start = time.perf_counter()
        spec = level_spec(self.instance, kind, targets, len(self.customers))
        search = _Search(
            self.instance, self.customers, spec, self.data, self.pool, self.options, deadline
        )
        search.offer(incumbent)
        bound, closed = search.run()
        self.details[f"bpc_{spec.name}"] = {
            **search.stats,
            "columns": len(search.master.routes),
            "seconds": round(time.perf_counter() - start, 3),
        }
        value = search.best_value if search.best_routes is not None else None
        if closed and value is None:
            info = SolveInfo(f"bpc-{spec.name}", Termination.INFEASIBLE, SolutionStatus.NONE)
            return LevelOutcome(None, None, [], info, infeasible=True)
        sign = -1.0 if spec.name == "served" else 1.0
        own_value = None if value is None else sign * value
        own_bound = None if bound is None else sign * bound
        if closed:
            own_bound = own_value
        proven = kind.meets(own_value, kind.integral_bound(own_bound))
        if proven:
            termination = Termination.OPTIMAL
        elif time_left(deadline) <= 0:
            termination = Termination.TIME_LIMIT
            note_cap_hit(f"bpc-{spec.name}")
        else:
            termination = Termination.COMPLETED  # a node or label budget
        info = SolveInfo(
            f"bpc-{spec.name}",
            termination,
            SolutionStatus.FEASIBLE if value is not None else SolutionStatus.NONE,
            own_value,
            own_bound,
            kind.gap(own_value, own_bound),
            time.perf_counter() - start,
        )
        return LevelOutcome(
            own_value, own_bound, search.best_routes or incumbent, info, proven=proven
        )


def solve_branch_price_cut(
    instance: RoutingInstance,
    options: BranchPriceCutOptions | None = None,
    warm_start: RoutingSolution | None = None,
    *,
    started: float | None = None,
) -> RoutingSolution:
    """Branch-price-and-cut, level by level; see the module docstring.

    ``started``: when the caller's clock started (its warm start counts against the limit).
    """
    options = options or BranchPriceCutOptions()
    start = start_route_method(instance, options, warm_start, started, METHOD)
    if start.finished is not None:
        return start.finished
    clock, details, incumbent = start.clock, start.details, start.incumbent
    levels = _BpcLevels(instance, start.customers, options, details)
    for r in incumbent or []:
        levels.pool[r] = route_cost(instance, r)
    return solve_levels(
        instance,
        levels,
        incumbent,
        method=METHOD,
        clock=clock,
        details=details,
        min_level_s=None,
        share_time=True,
    )
