"""What every router returns: routes over a generic instance, re-evaluated, with a solve record."""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from milp_uav.objective import LexValue
from milp_uav.problems.depots import DepotRoute, MultiDepotInstance, evaluate_depot_routes
from milp_uav.problems.routing import RouteSetValue, RoutingInstance, evaluate_routes
from milp_uav.result import SolutionStatus, SolveInfo, Termination


@dataclass(frozen=True)
class RoutingSolution:
    """Routes as tuples of customer nodes (1..n, depot excluded), the float evaluation, the record.

    ``value`` is recomputed on the exact (float) instance, whatever the router computed
    internally (OR-Tools works on scaled integers).
    """

    routes: tuple[tuple[int, ...], ...]
    value: RouteSetValue
    info: SolveInfo

    @classmethod
    def of(
        cls,
        instance: RoutingInstance,
        routes: list[tuple[int, ...]] | tuple[tuple[int, ...], ...],
        info: SolveInfo,
    ) -> RoutingSolution:
        kept = tuple(tuple(int(j) for j in r) for r in routes if len(r))
        return cls(kept, evaluate_routes(instance, kept), info)

    @property
    def lex(self) -> LexValue:
        """The value in P4's lexicographic order (more served, fewer vehicles, less cost)."""
        return LexValue.of(self.value.served, self.value.vehicles, self.value.cost)


@dataclass(frozen=True)
class DepotComponent:
    """Depots linked by the customers they share, and every customer they reach."""

    depots: tuple[int, ...]
    customers: tuple[int, ...]

    @property
    def coupled(self) -> bool:
        return len(self.depots) > 1


@dataclass(frozen=True)
class MultiDepotSolution:
    """Routes as (depot, customer nodes), their float evaluation, and the solve record:
    what every router returns over several depots.

    ``value`` is recomputed on the exact (float) instance by :func:`evaluate_depot_routes`,
    whatever the router computed internally. ``components`` and ``component_infos`` are
    the depot components and their records when the routes come from
    :func:`~milp_uav.routing.multi_depot.route_from_depots` (empty from one back-end run);
    ``info.details["components"]`` then holds one summary per component.
    """

    routes: tuple[DepotRoute, ...]
    value: RouteSetValue
    info: SolveInfo
    components: tuple[DepotComponent, ...] = ()
    component_infos: tuple[SolveInfo, ...] = field(default=(), repr=False)

    @classmethod
    def of(
        cls,
        instance: MultiDepotInstance,
        routes: Iterable[DepotRoute],
        info: SolveInfo,
    ) -> MultiDepotSolution:
        kept = nonempty_depot_routes(routes)
        return cls(kept, evaluate_depot_routes(instance, kept), info)

    @property
    def lex(self) -> LexValue:
        """The value in P4's lexicographic order (more served, fewer vehicles, less cost)."""
        return LexValue.of(self.value.served, self.value.vehicles, self.value.cost)


def nonempty_depot_routes(routes: Iterable[DepotRoute]) -> tuple[DepotRoute, ...]:
    """The routes that visit a customer, as plain integers."""
    return tuple((int(d), tuple(int(j) for j in r)) for d, r in routes if len(r))


def nothing_to_route(
    instance: RoutingInstance, method: str, started: float, details: dict[str, Any]
) -> RoutingSolution:
    """The proven-optimal empty answer when no customer can be served by any vehicle."""
    info = SolveInfo(
        method,
        Termination.OPTIMAL,
        SolutionStatus.OPTIMAL,
        objective=0.0,
        best_bound=0.0,
        gap=0.0,
        runtime_s=time.perf_counter() - started,
        message="no customer can be served by any vehicle",
        details=details,
    )
    return RoutingSolution.of(instance, [], info)
