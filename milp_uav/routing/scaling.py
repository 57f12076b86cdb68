"""Integer scales for the routers that work on 64-bit integers (OR-Tools, PyVRP).

Every quantity is multiplied by a scale (units per second, per resource unit, per cost
unit) and rounded *conservatively*: what a route consumes is rounded up (:func:`up`),
what it may spend rounded down (:func:`down`). A value within ``snap(scale)`` units of
an integer is first taken for it, so that 0.1 * 1000 counts as 100 and not 101; the
snap is at most 1e-6 units and at most 1e-3 of the checker's tolerance
(:data:`~milp_uav.problems.routing.FEASIBILITY_TOL`) in the instance's own units, so
the error it admits stays far below that tolerance at any scale.

A scale left to the router (``None`` in its options) starts at a default and is lowered
by powers of ten until the integer model fits the library's limits (:func:`fit_scales`);
a scale the user set is kept, and a model that does not fit it is an
:class:`~milp_uav.errors.InputError` naming the option. A lowered scale is coarser: more
customers may be lost to rounding, the cost level is approximate to one unit per arc;
the result's message says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.problems.routing import FEASIBILITY_TOL

# Largest scaled budget (a double holds every integer up to 2**53).
MAX_UNITS = 2**53
# Largest snap, in scaled units.
SNAP = 1e-6
# The capacity's target size in resource units when the resource scale is automatic.
RESOURCE_UNITS = 1e7

Data = TypeVar("Data")


class ScaleOverflow(Exception):
    """Raised while building integer data: ``option``'s scale is ``excess`` times too large."""

    def __init__(self, option: str, excess: float, what: str) -> None:
        super().__init__(what)
        self.option = option
        self.excess = excess
        self.what = what


def snap(scale: float) -> float:
    """How close (in units) to an integer a scaled value is taken for that integer."""
    return min(SNAP, 1e-3 * FEASIBILITY_TOL * scale)


def up(
    values: NDArray[np.float64] | float, scale: float, cap: float | None = None
) -> NDArray[np.int64]:
    """Consumption in integer units, rounded up; values beyond ``cap`` units become ``cap``.

    A consumption capped at one unit more than the budget stays infeasible, so the cap
    keeps the model exact while bounding every integer.
    """
    scaled = np.asarray(values, dtype=float) * scale
    if cap is not None:
        scaled = np.minimum(scaled, cap)
    return np.ceil(scaled - snap(scale)).astype(np.int64)


def down(value: float, scale: float) -> int:
    """A budget in integer units, rounded down; an infinite or huge budget is capped."""
    scaled = value * scale
    if not scaled < MAX_UNITS:  # also catches inf and nan
        return MAX_UNITS
    return math.floor(scaled + snap(scale))


def auto_resource_scale(capacity: float) -> float:
    """The largest power of ten that maps ``capacity`` to at most 1e7 units (1 if degenerate)."""
    if not math.isfinite(capacity) or capacity <= 0:
        return 1.0
    ratio = RESOURCE_UNITS / capacity
    if not math.isfinite(ratio):  # a subnormal capacity
        return 1e300
    return float(10.0 ** min(math.floor(math.log10(ratio)), 300))


def time_span(ready: NDArray[np.float64], transit: NDArray[np.float64]) -> float:
    """The latest time any route over these nodes can end, whatever the horizon.

    A route's service starts are at most the latest ready time plus every arc's
    transit (service plus travel) on the way, and each node is the tail of at most one
    arc of a route, so it ends by ``max(ready)`` plus the sum of each node's largest
    outgoing transit. ``transit`` is zero on its diagonal.
    """
    span = float(np.max(ready, initial=0.0)) + resource_span(transit)
    return span if math.isfinite(span) else math.inf


def resource_span(resource: NDArray[np.float64]) -> float:
    """The most resource any route over these nodes can use, whatever the capacity.

    Each node is the tail of at most one arc of a route: the sum of each node's
    largest outgoing arc resource. ``resource`` is zero on its diagonal.
    """
    span = float(np.sum(np.max(resource, axis=1))) if resource.size else 0.0
    return span if math.isfinite(span) else math.inf


def effective_capacity(capacity: float, resource: NDArray[np.float64]) -> float:
    """The capacity the automatic resource scale is fitted to.

    A capacity more than a thousand times what any route over these nodes can use
    (:func:`resource_span`) is fitted as if it were that: it never binds, and the arc
    resources keep a useful resolution (PyVRP's cost is the resource).
    """
    used = resource_span(resource)
    return min(capacity, 1000.0 * used) if used > 0 else capacity


def budget_units(budget: float, span: float, scale: float, n_arcs: int) -> int:
    """A budget in integer units, lowered to what any integer route over the nodes needs.

    Rounding up adds less than one unit per arc, so an integer route uses at most
    ``span * scale + n_arcs`` units: a budget beyond that never binds.
    """
    units = down(budget, scale)
    if math.isfinite(span * scale):
        units = min(units, math.ceil(span * scale) + n_arcs + 1)
    return units


def fit_scales(
    build: Callable[[dict[str, float]], Data],
    scales: dict[str, float],
    chosen: set[str],
    owner: str,
) -> tuple[Data, dict[str, float], list[str]]:
    """``build(scales)``, lowering each automatic scale until the integer data fits.

    ``build`` raises :class:`ScaleOverflow` naming the scale at fault; a scale in
    ``chosen`` (set by the user) is never changed: :class:`InputError` names
    ``owner.option`` instead. Returns the data, the scales used and a note per scale
    lowered.
    """
    scales = dict(scales)
    start = dict(scales)
    for _ in range(64):
        try:
            data = build(scales)
        except ScaleOverflow as err:
            if err.option in chosen:
                raise InputError(
                    f"{owner}.{err.option}: {err.what}; choose a smaller scale"
                ) from None
            excess = min(err.excess, 1e300)  # inf when a scaled value overflowed a double
            steps = max(1, math.ceil(math.log10(max(excess, 1.0))))
            scales[err.option] /= 10.0**steps
            continue
        notes = [
            f"{name} lowered from {start[name]:g} to {scales[name]:g} units so that the "
            "integer model fits in 64 bits (coarser rounding)"
            for name in scales
            if scales[name] != start[name]
        ]
        return data, scales, notes
    raise RuntimeError(f"{owner}: no integer scales fit the instance")  # pragma: no cover
