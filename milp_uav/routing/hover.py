"""Hover points for "Algorithm 1 (Range)": a UAV may collect from anywhere within a radius.

Hovering away from the point above a CH shortens the flight but slows the upload (the
rate falls with distance, eq. 8), so the collection takes more slots (eq. 10). For a
route with a fixed order, and a chosen number of slots s_k at each stop, the admissible
hover points of stop k form a disc around its CH whose radius rho_k(s_k) is the largest
offset that still uploads in s_k slots (capped by ``uav.hover_radius_m``). Given those
discs, the hover points that minimise the flight are the solution of a small
second-order cone program (cvxpy, Clarabel):

    min  sum_k ||h_k - h_{k-1}|| + ||dock - h_K||
    s.t. ||h_k - c_k|| <= rho_k(s_k)
         sum_{m <= k} (||h_m - h_{m-1}|| / v + s_m delta) <= T_d        (deadlines)
         total flight / v + sum_m s_m delta <= T_F                       (mission time)
         P_fly total flight / v + P_hov sum_m s_m delta <= S_u(0) - S_min (battery)

The slot counts are chosen by coordinate descent, each move checked on the SOCP and
kept only if the route's exact energy (recomputed with the paper's equations, ceilings
included) falls. Then the CHs are routed again with the new hover points, and the two
steps alternate while the lexicographic value improves. Every result is re-checked on
the exact model by the independent checker.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.objective import LexValue
from milp_uav.physics.collection import collection_time_s
from milp_uav.physics.energy import hover_power_w, propulsion_power_w
from milp_uav.quiet_imports import import_cvxpy
from milp_uav.routing.base import MultiDepotSolution, RoutingSolution
from milp_uav.scenario import Scenario

# Clarabel is given a time limit too: no solver call runs unbounded.
CONE_TIME_LIMIT_S = 30.0

_RADIUS_TOL_M = 1e-6


def slot_radii(scenario: Scenario) -> list[tuple[int, float]]:
    """(slots, largest offset that uploads in that many slots), for offsets up to the radius."""
    delta = scenario.data.slot_s
    radius = scenario.uav.hover_radius_m
    offsets = np.linspace(0.0, radius, max(2, int(radius / 0.05) + 1))
    slots = np.rint(collection_time_s(offsets, scenario) / delta).astype(int)
    out: list[tuple[int, float]] = []
    for s in np.unique(slots):
        out.append((int(s), float(offsets[slots <= s].max())))
    return out


@dataclass(frozen=True)
class HoverPlan:
    """Hover points of one route and their exact timeline and energy."""

    points: NDArray[np.float64]
    collection_s: NDArray[np.float64]
    completion_s: NDArray[np.float64]
    return_s: float
    energy_j: float
    feasible: bool


def evaluate_hover(
    scenario: Scenario,
    chs: NDArray[np.float64],
    points: NDArray[np.float64],
    dock: tuple[float, float] | None = None,
) -> HoverPlan:
    """The exact timeline of a route through the given hover points (eqs. 8-17).

    ``dock``: where the route takes off and lands; None: the scenario's one dock (refused
    in one line when it has several)."""
    home = np.asarray(scenario.field.dock if dock is None else dock, dtype=float)
    v = scenario.uav.speed_mps
    path = np.vstack([home, points, home])
    legs = np.linalg.norm(np.diff(path, axis=0), axis=1) / v
    offsets = np.linalg.norm(points - chs, axis=1)
    collect = np.asarray(collection_time_s(offsets, scenario), dtype=float)
    completion = np.cumsum(legs[:-1] + collect)
    back = float(completion[-1] + legs[-1]) if len(points) else 0.0
    fly = float(propulsion_power_w(v, scenario.rotor))
    energy = fly * float(legs.sum()) + hover_power_w(scenario.rotor) * float(collect.sum())
    ok = (
        bool(np.all(completion <= scenario.mission.deadline_s + 1e-7))
        and back <= scenario.mission.mission_time_s + 1e-7
        and energy <= scenario.uav.usable_energy_j + 1e-7
        and bool(np.all(offsets <= scenario.uav.hover_radius_m + _RADIUS_TOL_M))
    )
    return HoverPlan(points, collect, completion, back, energy, ok)


class _RouteSocp:
    """The hover-point cone program of one route, compiled once, re-solved per slot choice.

    Radii and collection times are cvxpy parameters (they enter affinely), so changing the
    slot counts does not rebuild the problem.
    """

    def __init__(
        self,
        scenario: Scenario,
        chs: NDArray[np.float64],
        dock: tuple[float, float] | None = None,
    ) -> None:
        cp = import_cvxpy()

        k = len(chs)
        home = np.asarray(scenario.field.dock if dock is None else dock, dtype=float)
        v = scenario.uav.speed_mps
        self.chs = chs
        self.h = cp.Variable((k, 2))
        self.radii = cp.Parameter(k, nonneg=True)
        self.collect = cp.Parameter(k, nonneg=True)
        h = self.h
        legs = [cp.norm(h[0] - home)] + [cp.norm(h[i] - h[i - 1]) for i in range(1, k)]
        flight = cp.sum(cp.hstack([*legs, cp.norm(home - h[k - 1])]))
        cons = [cp.norm(h[i] - chs[i]) <= self.radii[i] for i in range(k)]
        elapsed = 0
        for i in range(k):
            elapsed = elapsed + legs[i] / v + self.collect[i]
            cons.append(elapsed <= scenario.mission.deadline_s)
        total_collect = cp.sum(self.collect)
        cons.append(flight / v + total_collect <= scenario.mission.mission_time_s)
        fly = float(propulsion_power_w(v, scenario.rotor))
        cons.append(
            fly * flight / v + hover_power_w(scenario.rotor) * total_collect
            <= scenario.uav.usable_energy_j
        )
        self.problem = cp.Problem(cp.Minimize(flight), cons)

    def solve(
        self,
        radii: NDArray[np.float64],
        collect: NDArray[np.float64],
        time_limit_s: float = CONE_TIME_LIMIT_S,
    ) -> NDArray[np.float64] | None:
        cp = import_cvxpy()

        self.radii.value = radii
        self.collect.value = collect
        try:
            with warnings.catch_warnings():
                # an inaccurate answer is fine: every plan is re-evaluated on the exact model
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=cp.CLARABEL, time_limit=max(time_limit_s, 0.01))
        except cp.error.SolverError:
            return None
        if self.problem.status not in ("optimal", "optimal_inaccurate") or self.h.value is None:
            return None
        points = np.asarray(self.h.value, dtype=float)
        for i in range(len(points)):  # a hair outside its disc (solver tolerance): back onto it
            off = points[i] - self.chs[i]
            norm = float(np.linalg.norm(off))
            if norm > radii[i]:
                points[i] = self.chs[i] + off * (radii[i] / norm)
        return points


def optimise_route_hover(
    scenario: Scenario,
    chs: NDArray[np.float64],
    max_passes: int = 3,
    *,
    start: NDArray[np.float64] | None = None,
    deadline: float | None = None,
    dock: tuple[float, float] | None = None,
) -> HoverPlan:
    """Hover points for one route (CHs in visiting order) within the scenario's radius.

    ``start`` holds the hover points the route was found with (default: above the CHs);
    the result is the best feasible plan among them, the points above the CHs and the
    search's, so a route that was feasible through ``start`` stays feasible. ``deadline``
    (a ``time.perf_counter()`` instant) stops the search with the best plan so far; each
    cone program is limited to the time left. ``dock``: the route's own dock (None: the
    scenario's one dock).
    """
    chs = np.asarray(chs, dtype=float).reshape(-1, 2)
    above = evaluate_hover(scenario, chs, chs.copy(), dock)
    given = (
        above if start is None else evaluate_hover(scenario, chs, np.asarray(start, float), dock)
    )
    # the plan to fall back on: the cheaper feasible one of the two, else the route's own
    feasible = [p for p in (given, above) if p.feasible]
    fallback = min(feasible, key=lambda p: p.energy_j) if feasible else given
    if scenario.uav.hover_radius_m <= 0 or len(chs) == 0:
        return fallback
    levels = slot_radii(scenario)
    delta = scenario.data.slot_s
    best = fallback
    program = _RouteSocp(scenario, chs, dock)
    # start from the largest radius (fewest flight metres) and walk the levels down
    choice = [len(levels) - 1] * len(chs)
    for _ in range(max_passes):
        improved = False
        for k in range(len(chs)):
            for candidate in sorted(
                {
                    choice[k],
                    max(choice[k] - 1, 0),
                    min(choice[k] + 1, len(levels) - 1),
                    0,
                    len(levels) - 1,
                }
            ):
                trial = list(choice)
                trial[k] = candidate
                left = math.inf if deadline is None else deadline - time.perf_counter()
                if left <= 0:
                    return best
                radii = np.array([levels[c][1] for c in trial])
                collect = np.array([levels[c][0] * delta for c in trial])
                points = program.solve(radii, collect, time_limit_s=min(CONE_TIME_LIMIT_S, left))
                if points is None:
                    continue
                plan = evaluate_hover(scenario, chs, points, dock)
                if plan.feasible and (not best.feasible or plan.energy_j < best.energy_j - 1e-6):
                    best, choice, improved = plan, trial, True
        if not improved:
            break
    return best


__all__ = ["HoverPlan", "evaluate_hover", "optimise_route_hover", "slot_radii"]


@dataclass(frozen=True)
class RangeResult:
    """Routes (node tuples over the CHs, CH ``c`` is node ``c + 1``) with a hover plan per
    route, the dock each route flies from, and the solve record (a one-dock or, with
    several docks, a several-dock solution over the hover points it was routed with)."""

    routes: tuple[tuple[int, ...], ...]
    plans: tuple[HoverPlan, ...]
    solution: RoutingSolution | MultiDepotSolution
    rounds: int
    docks: tuple[int, ...]

    @property
    def energy_j(self) -> float:
        return float(sum(p.energy_j for p in self.plans))

    @property
    def lex(self) -> LexValue:
        """The value in P4's order, with the energy of the optimised hover points."""
        return LexValue.of(sum(len(r) for r in self.routes), len(self.routes), self.energy_j)


def route_with_hover_range(
    scenario: Scenario,
    ch_positions: NDArray[np.float64],
    router: str,
    *,
    rounds: int = 2,
    time_limit_s: float | None = None,
    **route_options: Any,
) -> RangeResult:
    """Route, optimise the hover points of each route, route again through them; keep the best.

    The value compared is the lexicographic one (CHs served, UAVs, exact energy with the
    optimised hover points). Each round's routing uses the hover points of the best plan
    so far (CHs not yet visited hover above themselves). ``time_limit_s`` bounds the whole
    call, every round and cone program included (default: the router's own limit): each
    round's routing gets an equal share of what is left, and no round starts without time.
    With several docks each round routes from all of them
    (:func:`~milp_uav.routing.multi_depot.route_from_depots`, which decides the dock of
    every CH) and each route's hover points are optimised from its own dock.
    """
    budget = time_limit_s if time_limit_s is not None else default_time_limit_s(router)
    deadline = time.perf_counter() + budget
    chs = np.asarray(ch_positions, dtype=float).reshape(-1, 2)
    docks = scenario.field.dock_positions
    hover = chs.copy()
    best: RangeResult | None = None
    for round_no in range(rounds + 1):
        left = deadline - time.perf_counter()
        if best is not None and left <= 0.05 * budget:
            break
        share = max(left / (rounds + 1 - round_no), 0.1)
        solution, routes, route_docks = _routed(scenario, chs, hover, router, share, route_options)
        plans = tuple(
            optimise_route_hover(
                scenario,
                chs[np.array(r) - 1],
                start=hover[np.array(r) - 1],
                deadline=deadline,
                dock=docks[d],
            )
            for r, d in zip(routes, route_docks, strict=True)
        )
        candidate = RangeResult(routes, plans, solution, round_no, route_docks)
        feasible = all(p.feasible for p in plans)
        if best is not None and not (feasible and candidate.lex.better_than(best.lex)):
            break
        best = candidate
        hover = chs.copy()
        for r, plan in zip(best.routes, best.plans, strict=True):
            hover[np.array(r) - 1] = plan.points
    assert best is not None
    return best


def _routed(
    scenario: Scenario,
    chs: NDArray[np.float64],
    hover: NDArray[np.float64],
    router: str,
    time_limit_s: float,
    options: dict[str, Any],
) -> tuple[RoutingSolution | MultiDepotSolution, tuple[tuple[int, ...], ...], tuple[int, ...]]:
    """One round's routing through ``hover``: the solution, its routes over nodes ``c + 1``
    and each route's dock."""
    from milp_uav.problems.uav import uav_multi_depot_instance, uav_routing_instance
    from milp_uav.routing import route
    from milp_uav.routing.multi_depot import route_from_depots

    if scenario.field.n_docks == 1:
        instance = uav_routing_instance(scenario, chs, hover_points=hover, name=scenario.name)
        solution = route(instance, router, time_limit_s=time_limit_s, **options)
        return solution, solution.routes, (0,) * len(solution.routes)
    several = uav_multi_depot_instance(scenario, chs, hover_points=hover, name=scenario.name)
    from_docks = route_from_depots(several, router, time_limit_s=time_limit_s, **options)
    n = several.n_depots
    routes = tuple(tuple(j - n + 1 for j in r) for _, r in from_docks.routes)
    return from_docks, routes, tuple(d for d, _ in from_docks.routes)


def default_time_limit_s(router: str) -> float:
    """The time limit a router applies when it is given none (its options' default)."""
    from milp_uav.routing import EXACT_ROUTERS, PEER_ROUTERS

    if router in PEER_ROUTERS:
        from milp_uav.routing.vrpsolver_router import VrpSolverOptions

        return VrpSolverOptions().time_limit_s
    if router in EXACT_ROUTERS:
        from milp_uav.routing.exact import ArcMilpOptions

        return ArcMilpOptions().time_limit_s
    from milp_uav.routing.ortools_router import OrToolsOptions

    return OrToolsOptions().time_limit_s
