"""Routing from several depots (formulations/multi-dock.md).

:func:`route_from_depots` splits a :class:`MultiDepotInstance` into *depot components*:
two depots are in one component when some customer is reachable from both
(:meth:`MultiDepotInstance.reachable_from`), and a component holds every customer its
depots reach [MD.split]. Components share no customer, so without a fleet limit over all
depots the lexicographic optimum (most served, fewest vehicles, least cost) is the sum of
the components' optima, level by level [MD.sum]; with one, the sum is optimal whenever it
keeps the limit (the components solve a relaxation), and otherwise every component is
solved as one coupled problem.

- A component with one depot is that depot's single-depot view, solved by any router of
  :func:`milp_uav.routing.route` with its own proof, bound and gap.
- A component with several depots (a *coupled* one) is solved exactly by set partitioning
  over the routes enumerated from each of its depots (``exact``, ``sp``: the depot serving
  each customer is the optimiser's choice) [MD.sp], by the depot-indexed arc MILP
  (``milp``, :mod:`milp_uav.routing.multi_depot_arc`); OR-Tools and PyVRP plan every dock of
  it at once [MD.native] (up to ``NATIVE_MAX_CUSTOMERS`` customers); ``bpc`` and ``cg``
  solve it by column generation priced per dock, with a bound per level
  (:mod:`milp_uav.routing.multi_depot_pricing`; ``exact`` too when the enumeration is
  incomplete); beyond, and for the other routers (``vrpsolver``; ``bpc``, ``cg`` with
  least-energy speeds), a heuristic assigns each customer to its nearest reaching depot,
  routes each depot alone, and offers the customers left unserved to their other depots
  [MD.assign] (no bound).

Independent components can run in parallel processes (``workers``) or on a Dask cluster
(``scheduler``), through the package's one executor (:mod:`milp_uav.parallel`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.objective import LexValue
from milp_uav.parallel import check_jobs, completed
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.routing import RouteSetValue
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import DepotComponent, MultiDepotSolution
from milp_uav.routing.lexicographic import LevelKind, LevelRecord, levels_of
from milp_uav.routing.multi_depot_master import (
    DEFAULT_COUPLED_TIME_S,
    CoupledMaster,
    depot_columns,
    levels_info,
    lex_text,
    since,
    sp_cost_level,
    sp_fleet_level,
    sp_served_level,
)
from milp_uav.routing.set_partitioning import SetPartitioningOptions

COUPLED_EXACT_ROUTERS = ("exact", "sp")
# routers whose coupled components are solved by column generation priced per dock
COUPLED_PRICED_ROUTERS = ("bpc", "cg")
# Above this many customers a coupled component is not searched at once by OR-Tools or
# PyVRP: the model holds a vehicle slot per reachable customer of every dock (about 1,600
# slots for 16 docks over 833 CHs), and the per-dock searches of assign-then-route get the
# whole time instead.
NATIVE_MAX_CUSTOMERS = 400
# the coupled set partitioning starts from assign-then-route with this router and share
WARM_START_ROUTER = "gls"
WARM_START_SHARE = 0.1


def depot_components(instance: MultiDepotInstance) -> tuple[DepotComponent, ...]:
    """The depot components [MD.split], depots in order; depots that reach no customer
    are left out (they fly nothing)."""
    reach = [instance.reachable_from(d) for d in instance.depots]
    parent = list(instance.depots)

    def root(d: int) -> int:
        while parent[d] != d:
            parent[d] = parent[parent[d]]
            d = parent[d]
        return d

    first_depot: dict[int, int] = {}
    for d, customers in enumerate(reach):
        for j in customers.tolist():
            other = first_depot.setdefault(j, d)
            if other != d:
                parent[root(d)] = root(other)
    groups: dict[int, list[int]] = {}
    for d in instance.depots:
        if len(reach[d]):
            groups.setdefault(root(d), []).append(d)
    out = []
    for depots in groups.values():
        customers = np.unique(np.concatenate([reach[d] for d in depots]))
        out.append(DepotComponent(tuple(depots), tuple(int(j) for j in customers)))
    return tuple(sorted(out, key=lambda c: c.depots))


def route_from_depots(
    instance: MultiDepotInstance,
    router: str = "exact",
    *,
    time_limit_s: float | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    **options: Any,
) -> MultiDepotSolution:
    """Route the vehicles of every depot (module docstring); ``options`` go to the router.

    ``time_limit_s`` is shared among the components in proportion to their customers
    (time a component leaves unused passes to the next ones when they run in turn);
    None: each router's own default per component. ``workers`` processes, or the Dask
    cluster at ``scheduler``, run the independent components at once
    (:mod:`milp_uav.parallel`).
    """
    from milp_uav.routing import PRICING_ROUTERS, ROUTERS

    if router not in ROUTERS:
        raise InputError(f"router {router!r} not understood; use one of {', '.join(ROUTERS)}")
    if instance.objective != "lexicographic":
        raise InputError("several depots: only the lexicographic objective is handled")
    check_jobs(workers, "workers")
    if router in PRICING_ROUTERS:
        from milp_uav.routing.labelling import warm_up

        warm_up()  # before the clock: compiling once is not the routing's time
    started = time.perf_counter()
    components = depot_components(instance)
    outcomes = _solve_components(
        instance, components, router, time_limit_s, workers, scheduler, options
    )
    routes = [r for rs, _ in outcomes for r in rs]
    if instance.max_vehicles is not None and len(routes) > instance.max_vehicles:
        # the components solved a relaxation of the fleet limit: solve them as one [MD.sum]
        whole = DepotComponent(
            tuple(d for c in components for d in c.depots),
            tuple(sorted(j for c in components for j in c.customers)),
        )
        left = None if time_limit_s is None else max(time_limit_s - since(started), 1.0)
        components = (whole,)
        outcomes = [_solve_component(instance, whole, router, left, options)]
        routes = [r for rs, _ in outcomes for r in rs]
    infos = tuple(info for _, info in outcomes)
    value = evaluate_depot_routes(instance, routes)
    info = _joined_info(instance, router, components, infos, value, started, time_limit_s)
    return MultiDepotSolution(tuple(routes), value, info, components, infos)


def _solve_components(
    instance: MultiDepotInstance,
    components: Sequence[DepotComponent],
    router: str,
    time_limit_s: float | None,
    workers: int,
    scheduler: str | None,
    options: dict[str, Any],
) -> list[tuple[list[DepotRoute], SolveInfo]]:
    total = sum(len(c.customers) for c in components) or 1
    if (workers > 1 or scheduler) and len(components) > 1:
        # fixed shares: the components run at once, none can pass time on
        tasks = [
            (
                instance.restricted(c.depots, c.customers),
                _renumbered(c),
                router,
                None if time_limit_s is None else time_limit_s * len(c.customers) / total,
                options,
            )
            for c in components
        ]
        results: dict[int, tuple[list[DepotRoute], SolveInfo]] = dict(
            completed(_solve_task, tasks, jobs=workers, scheduler=scheduler)
        )
        return [
            (_back_to(instance, c, results[k][0]), results[k][1]) for k, c in enumerate(components)
        ]
    outcomes = []
    started = time.perf_counter()
    left_customers = total
    for c in components:
        share = None
        if time_limit_s is not None:
            remaining = max(time_limit_s - since(started), 0.0)
            share = max(remaining * len(c.customers) / left_customers, 0.1)
        outcomes.append(_solve_component(instance, c, router, share, options))
        left_customers -= len(c.customers)
    return outcomes


def _solve_task(
    task: tuple[MultiDepotInstance, DepotComponent, str, float | None, dict[str, Any]],
) -> tuple[list[DepotRoute], SolveInfo]:
    return _solve_component(*task)


def _renumbered(component: DepotComponent) -> DepotComponent:
    """The component in its restricted instance (depots first, customers after)."""
    d = len(component.depots)
    return DepotComponent(tuple(range(d)), tuple(range(d, d + len(component.customers))))


def _back_to(
    instance: MultiDepotInstance, component: DepotComponent, routes: list[DepotRoute]
) -> list[DepotRoute]:
    """Routes of the restricted instance in the nodes of the whole one."""
    d = len(component.depots)
    return [
        (component.depots[depot], tuple(component.customers[j - d] for j in route))
        for depot, route in routes
    ]


def _solve_component(
    instance: MultiDepotInstance,
    component: DepotComponent,
    router: str,
    time_limit_s: float | None,
    options: dict[str, Any],
) -> tuple[list[DepotRoute], SolveInfo]:
    """One component's routes (nodes of ``instance``) and its record."""
    from milp_uav.routing import route

    if not component.coupled:
        depot = component.depots[0]
        customers = np.asarray(component.customers, dtype=np.intp)
        solution = route(
            instance.view(depot, customers), router, time_limit_s=time_limit_s, **options
        )
        routes = [(depot, tuple(int(customers[j - 1]) for j in r)) for r in solution.routes]
        return routes, solution.info
    if router in COUPLED_EXACT_ROUTERS:
        return _coupled_set_partitioning(instance, component, time_limit_s, options, router)
    if router in COUPLED_PRICED_ROUTERS and instance.speeds is None:
        return _coupled_by_pricing(instance, component, router, time_limit_s, options)
    if router == "milp":  # the depot-indexed arc MILP [MD.arc.once]
        from milp_uav.routing.multi_depot_arc import solve_coupled_arc_milp

        def assigned_then_routed(router: str, seconds: float) -> list[DepotRoute]:
            return _assigned_then_routed(instance, component, router, seconds, {})[0]

        return solve_coupled_arc_milp(
            instance,
            component.depots,
            component.customers,
            time_limit_s,
            options,
            assigned_then_routed,
        )
    from milp_uav.routing import ORTOOLS_ROUTERS

    native = router in ORTOOLS_ROUTERS or router == "pyvrp"
    if native and len(component.customers) <= NATIVE_MAX_CUSTOMERS:
        return _native(instance, component, router, time_limit_s, options)
    return _assigned_then_routed(instance, component, router, time_limit_s, options)


def _native(
    instance: MultiDepotInstance,
    component: DepotComponent,
    router: str,
    time_limit_s: float | None,
    options: dict[str, Any],
) -> tuple[list[DepotRoute], SolveInfo]:
    """A coupled component by OR-Tools or PyVRP over every dock at once [MD.native]: each
    vehicle at its dock, the CHs a dock does not reach barred from its vehicles, started
    from the assign-then-route plan (half the time; on large components the per-dock
    searches find far better plans in the same time: 197 CHs and 4 docks, tabu 51 UAVs
    against 54 planned at once), so the search may move CHs between docks and never ends
    worse than that plan. They plan at v_max; with per-leg speeds the routes are evaluated
    (re-timed) on the speed model."""
    from milp_uav.options import options_object
    from milp_uav.routing import ORTOOLS_ROUTERS

    started = time.perf_counter()
    half = None if time_limit_s is None else time_limit_s / 2
    start_routes, start_info = _assigned_then_routed(instance, component, router, half, options)
    sub = instance.restricted(component.depots, component.customers)
    local = {j: k for k, j in enumerate(component.customers, start=len(component.depots))}
    depot_index = {d: k for k, d in enumerate(component.depots)}
    warm = [(depot_index[d], tuple(local[j] for j in r)) for d, r in start_routes if r]
    given = dict(options)
    if time_limit_s is not None:
        given["time_limit_s"] = max(time_limit_s - since(started), 0.1)
    what = f"router {router!r}"
    if router in ORTOOLS_ROUTERS:
        from milp_uav.routing.ortools_multi_depot import solve_ortools_multi_depot
        from milp_uav.routing.ortools_router import OrToolsOptions

        found = solve_ortools_multi_depot(
            sub, options_object(OrToolsOptions, what, given), warm, metaheuristic=router
        )
    else:
        from milp_uav.routing.pyvrp_multi_depot import solve_pyvrp_multi_depot
        from milp_uav.routing.pyvrp_router import PyvrpOptions

        given.pop("solution_limit", None)  # PyVRP's deterministic budget is max_iterations
        found = solve_pyvrp_multi_depot(sub, options_object(PyvrpOptions, what, given), warm)
    routes = _back_to(instance, component, list(found.routes))
    value = evaluate_depot_routes(instance, routes)  # re-timed under least-energy speeds
    start_value = evaluate_depot_routes(instance, start_routes)
    if not value.feasible or (
        start_value.feasible
        and LexValue.of(start_value.served, start_value.vehicles, start_value.cost)
        < LexValue.of(value.served, value.vehicles, value.cost)
    ):
        routes, value = start_routes, start_value
        kept = "the assign-then-route plan (the search over every dock found no better)"
    else:
        kept = "the search over every dock"
    info = dataclasses.replace(
        found.info,
        method=f"{found.info.method}-docks",
        objective=float(value.cost) if value.feasible else None,
        status=SolutionStatus.FEASIBLE if value.feasible else SolutionStatus.NONE,
        runtime_s=since(started),
        time_limit_s=time_limit_s,
        message="; ".join(m for m in (found.info.message, f"kept {kept}") if m),
        details={
            **found.info.details,
            "start": lex_text(start_value),
            "start_method": start_info.method,
            "served": value.served,
            "vehicles": value.vehicles,
        },
    )
    return routes, info


# -- the coupled exact model [MD.sp] ----------------------------------------------------------


def _coupled_set_partitioning(
    instance: MultiDepotInstance,
    component: DepotComponent,
    time_limit_s: float | None,
    options: dict[str, Any],
    router: str = "sp",
) -> tuple[list[DepotRoute], SolveInfo]:
    """Set partitioning over every route of every depot of the component, level by level,
    from the assign-then-route heuristic's plan (its routes are columns, so the result is
    never worse than it); routes that cannot beat the incumbent are eliminated by reduced
    cost before each minimisation (:func:`solve_with_column_elimination`).

    With ``router`` 'exact', a component whose enumeration is incomplete is solved by
    column generation priced per dock instead (:mod:`milp_uav.routing.multi_depot_pricing`),
    which has a bound where the set partitioning over a partial enumeration has none."""
    started = time.perf_counter()
    known = {"max_routes", "enumeration_seconds", "time_limit_s", "mip_rel_gap", "threads", "log"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise InputError(
            f"several depots: option {unknown[0]!r} is not taken by the coupled set partitioning"
        )
    limit = time_limit_s if time_limit_s is not None else DEFAULT_COUPLED_TIME_S
    sp_options = SetPartitioningOptions(**{**options, "time_limit_s": limit})
    deadline = started + limit
    start_routes, _ = _assigned_then_routed(
        instance, component, WARM_START_ROUTER, WARM_START_SHARE * limit, {}
    )
    columns = depot_columns(instance, component, sp_options, deadline)
    if not columns.complete and router == "exact" and instance.speeds is None:
        from milp_uav.routing.multi_depot_pricing import solve_coupled_by_pricing

        taken = ("mip_rel_gap", "threads", "max_routes", "log")
        priced = {k: v for k, v in options.items() if k in taken}
        return solve_coupled_by_pricing(
            instance,
            component.depots,
            component.customers,
            "exact",
            limit,
            priced,
            start_routes,
            started=started,
            note=f"route enumeration incomplete ({len(columns.routes)} routes): priced per dock",
        )
    columns.add(instance, start_routes)
    run = CoupledMaster(
        instance,
        columns,
        sp_options,
        deadline,
        incumbent=[r for r in start_routes if r[1]],
        details={
            "routes": len(columns.routes),
            "enumeration_complete": columns.complete,
            "depots": list(component.depots),
            "start": lex_text(evaluate_depot_routes(instance, start_routes)),
        },
    )
    served = sp_served_level(run)
    fleet = None if served is None else sp_fleet_level(run, served)
    if served is not None and fleet is not None:
        sp_cost_level(run, served, fleet)
    if not columns.routes and columns.complete:
        run.levels = [LevelRecord(k, 0.0, 0.0, None, 0.0, True) for k in LevelKind]
    message = "" if columns.complete else "route enumeration incomplete: no bound"
    value = evaluate_depot_routes(instance, run.incumbent)
    info = levels_info("sp-depots", value, run.levels, started, limit, run.details, message)
    return run.incumbent, info


def _coupled_by_pricing(
    instance: MultiDepotInstance,
    component: DepotComponent,
    router: str,
    time_limit_s: float | None,
    options: dict[str, Any],
) -> tuple[list[DepotRoute], SolveInfo]:
    """Column generation priced per dock [MD.cg.master], from the assign-then-route plan."""
    from milp_uav.routing.multi_depot_pricing import solve_coupled_by_pricing

    started = time.perf_counter()
    limit = time_limit_s if time_limit_s is not None else DEFAULT_COUPLED_TIME_S
    start_routes, _ = _assigned_then_routed(
        instance, component, WARM_START_ROUTER, WARM_START_SHARE * limit, {}
    )
    return solve_coupled_by_pricing(
        instance,
        component.depots,
        component.customers,
        router,
        limit,
        options,
        start_routes,
        started=started,
    )


# -- the coupled heuristic [MD.assign] --------------------------------------------------------


def _assigned_then_routed(
    instance: MultiDepotInstance,
    component: DepotComponent,
    router: str,
    time_limit_s: float | None,
    options: dict[str, Any],
) -> tuple[list[DepotRoute], SolveInfo]:
    """Each customer to the reaching depot of the shortest round trip [MD.assign]; each
    depot routed alone; the customers left unserved offered to their other depots in turn."""
    from milp_uav.routing import route

    started = time.perf_counter()
    reach = {d: set(instance.reachable_from(d).tolist()) for d in component.depots}
    assigned: dict[int, list[int]] = {d: [] for d in component.depots}
    for j in component.customers:
        options_j = [d for d in component.depots if j in reach[d]]
        best = min(options_j, key=lambda d: instance.travel_time[d, j] + instance.travel_time[j, d])
        assigned[best].append(j)
    n = max(len(component.customers), 1)
    budget: Callable[[int], float | None] = (
        (lambda k: None)
        if time_limit_s is None
        else (lambda k: max(time_limit_s * k / (2 * n), 0.1))
    )
    routes: dict[int, list[tuple[int, ...]]] = {}
    infos: list[SolveInfo] = []

    def solve_depot(d: int, customers: list[int]) -> list[tuple[int, ...]]:
        if not customers:
            return []
        nodes = np.asarray(customers, dtype=np.intp)
        solution = route(
            instance.view(d, nodes), router, time_limit_s=budget(len(nodes)), **options
        )
        infos.append(solution.info)
        return [tuple(int(nodes[j - 1]) for j in r) for r in solution.routes]

    for d in component.depots:
        routes[d] = solve_depot(d, assigned[d])
    cap = instance.max_vehicles
    routes = _within_fleet(instance, routes, cap)
    served = {j for rs in routes.values() for r in rs for j in r}
    deadline = None if time_limit_s is None else started + time_limit_s
    for j in component.customers:
        if j in served:
            continue
        if deadline is not None and time.perf_counter() >= deadline:
            break
        for d in sorted(component.depots, key=lambda d: instance.travel_time[d, j]):
            if j not in reach[d] or j in assigned[d]:
                continue
            trial = solve_depot(d, [*assigned[d], j])
            if cap is not None:  # the other depots' routes stay: trim the trial to the rest
                others = sum(len(rs) for e, rs in routes.items() if e != d)
                trial = _within_fleet(instance, {d: trial}, cap - others)[d]
            if sum(len(r) for r in trial) > sum(len(r) for r in routes[d]):
                assigned[d].append(j)
                routes[d] = trial
                served = {i for rs in routes.values() for r in rs for i in r}
                break
    flat = [(d, r) for d in component.depots for r in routes[d]]
    value = evaluate_depot_routes(instance, flat)
    info = SolveInfo(
        f"{router}-assigned",
        Termination.COMPLETED,
        SolutionStatus.FEASIBLE if value.feasible else SolutionStatus.NONE,
        objective=float(value.cost),
        runtime_s=since(started),
        time_limit_s=time_limit_s,
        message="customers assigned to their nearest reaching dock, then routed per dock "
        "(a heuristic: no bound)",
        details={
            "depots": list(component.depots),
            "served": value.served,
            "vehicles": value.vehicles,
            "solves": len(infos),
        },
    )
    return flat, info


def _within_fleet(
    instance: MultiDepotInstance, routes: dict[int, list[tuple[int, ...]]], cap: int | None
) -> dict[int, list[tuple[int, ...]]]:
    """The routes with the least useful dropped until at most ``cap`` fly: fewest
    customers first, then the costliest (routed per depot, the fleet over all depots is
    no depot's constraint)."""
    flat = [(d, r) for d, rs in routes.items() for r in rs if r]
    if cap is None or len(flat) <= cap:
        return routes
    cost = {(d, r): evaluate_depot_routes(instance, [(d, r)]).cost for d, r in flat}
    kept = sorted(flat, key=lambda dr: (-len(dr[1]), cost[dr]))[: max(cap, 0)]
    return {d: [r for e, r in kept if e == d] for d in routes}


# -- the joined record ------------------------------------------------------------------------


def _joined_info(
    instance: MultiDepotInstance,
    router: str,
    components: Sequence[DepotComponent],
    infos: Sequence[SolveInfo],
    value: RouteSetValue,
    started: float,
    time_limit_s: float | None,
) -> SolveInfo:
    """The record of the whole: each level's value and bound are the components' sums, and
    a level is proven when it is in every component [MD.sum]."""
    levels = []
    per = [{lv.kind: lv for lv in levels_of(info)} for info in infos]
    for kind in LevelKind:
        records = [p.get(kind) for p in per]
        if not infos:
            levels.append(LevelRecord(kind, 0.0, 0.0, None, 0.0, True))
            continue
        if any(r is None for r in records):
            break
        got = [r for r in records if r is not None]
        total = (
            None if any(r.value is None for r in got) else float(sum(r.value or 0.0 for r in got))
        )
        bound = (
            None if any(r.bound is None for r in got) else float(sum(r.bound or 0.0 for r in got))
        )
        proven = all(r.proven for r in got)
        stops = [r.termination for r in got if r.termination is not None]
        worst = next(
            (t for t in (Termination.INTERRUPTED, Termination.TIME_LIMIT) if t in stops),
            stops[0] if stops else None,
        )
        levels.append(
            LevelRecord(
                kind, total, bound, worst, max((r.runtime_s for r in got), default=0.0), proven
            )
        )
    summaries = [
        {
            "depots": list(c.depots),
            "customers": len(c.customers),
            "method": info.method,
            "termination": info.termination.value,
            "objective": info.objective,
            "best_bound": info.best_bound,
            "runtime_s": round(info.runtime_s, 3),
        }
        for c, info in zip(components, infos, strict=True)
    ]
    unreachable = len(instance.customers) - sum(len(c.customers) for c in components)
    details = {"components": summaries, "unreachable": unreachable}
    message = f"{len(components)} depot component(s), {sum(c.coupled for c in components)} coupled"
    if not levels:  # heuristics record no levels: the record of a heuristic
        stops = [i.termination for i in infos]
        worst = next(
            (t for t in (Termination.INTERRUPTED, Termination.TIME_LIMIT) if t in stops),
            Termination.COMPLETED,
        )
        return SolveInfo(
            f"{router} by depot",
            worst,
            SolutionStatus.FEASIBLE if value.feasible else SolutionStatus.NONE,
            objective=float(value.cost),
            runtime_s=since(started),
            time_limit_s=time_limit_s,
            message=message,
            details={**details, "served": value.served, "vehicles": value.vehicles},
        )
    return levels_info(f"{router} by depot", value, levels, started, time_limit_s, details, message)
