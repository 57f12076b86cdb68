"""Lines 32-34 of Algorithm 1: move each CH towards the dock while its members stay in range.

Exact version (default): for each CH c with members A_c, the point nearest the dock
inside the intersection of the members' range discs (and the area),

    min ||q - dock||  s.t.  ||q - q_s|| <= d_th  for all s in A_c,  0 <= q <= (W, H),

a small second-order cone program, solved with cvxpy and Clarabel. The CHs are
independent, so all of them go into one separable problem.

Stepwise version (the paper's loop, to compare): move the CH along the straight line
to the dock by ``step_m`` at a time while the farthest member stays within d_th.

With several docks each CH moves towards the dock nearest its site before the move (the
paper has one dock; the nearest is the one a route from it is likeliest to fly from).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import Clustering
from milp_uav.quiet_imports import import_cvxpy
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.scenario import Scenario

# Clarabel is given a time limit too: no solver call runs unbounded.
CONE_TIME_LIMIT_S = 30.0

RELOCATION_METHODS = ("socp", "stepwise")
DEFAULT_RELOCATION = "socp"


def member_lists(clustering: Clustering) -> list[NDArray[np.int64]]:
    """Every CH's members in increasing order, as ``clustering.members(c)`` for each c,
    from one sort (O(M log M)) instead of one pass over the sensors per CH (O(M K))."""
    order = np.argsort(clustering.assignment, kind="stable")
    bounds = np.searchsorted(clustering.assignment[order], np.arange(clustering.n_chs + 1))
    return [order[bounds[c] : bounds[c + 1]] for c in range(clustering.n_chs)]


def solve_cone(problem: Any, time_limit_s: float) -> None:
    """Solve a cvxpy problem with Clarabel, its "may be inaccurate" warning kept quiet: the
    callers accept 'optimal_inaccurate' and re-check every point they keep (nothing from a
    solver reaches the output)."""
    import warnings

    import cvxpy as cp

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        problem.solve(solver=cp.CLARABEL, time_limit=time_limit_s)


def relocate_socp(
    sensors: NDArray[np.float64],
    clustering: Clustering,
    dock: tuple[float, float] | NDArray[np.float64],
    range_m: float,
    area: tuple[float, float],
) -> NDArray[np.float64]:
    """Exact relocation: per CH, the point nearest the dock within all members' discs.

    ``dock``: one (x, y) for every CH, or one per CH (k x 2)."""
    cp = import_cvxpy()

    k = clustering.n_chs
    q = cp.Variable((k, 2))
    d = np.asarray(dock, dtype=float)
    targets = d[None, :] if d.ndim == 1 else d
    constraints = [q >= 0, q[:, 0] <= area[0], q[:, 1] <= area[1]]
    for c, index in enumerate(member_lists(clustering)):
        members = sensors[index]
        if len(members):
            constraints.append(
                cp.norm(members - cp.reshape(q[c], (1, 2), order="C"), 2, axis=1) <= range_m
            )
    objective = cp.Minimize(cp.sum(cp.norm(q - targets, 2, axis=1)))
    problem = cp.Problem(objective, constraints)
    try:
        solve_cone(problem, CONE_TIME_LIMIT_S)
    except cp.error.SolverError as err:  # pragma: no cover - solver failure
        raise InputError(f"CH relocation: Clarabel failed: {err}") from None
    if problem.status not in ("optimal", "optimal_inaccurate") or q.value is None:
        raise InputError(f"CH relocation: the cone program ended with status {problem.status}")
    new = np.asarray(q.value, dtype=float)
    return _keep_feasible(sensors, clustering, new, range_m, area)


def project_onto_discs(
    members: NDArray[np.float64],
    target: NDArray[np.float64],
    range_m: float,
    area: tuple[float, float],
    feasible: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """The point nearest ``target`` within range of every member and inside the area.

    It minimises both the distance and the squared distance to the target (a projection
    onto a convex set), so it serves the move towards the dock and the best centre of a
    cluster (target = the members' mean) alike. ``feasible`` is a point known to be in the
    set (the current CH): the solver's answer is pulled back towards it by bisection if
    it lies a hair outside. None if the solver fails.
    """
    target = np.asarray(target, dtype=float)
    inside = 0 <= target[0] <= area[0] and 0 <= target[1] <= area[1]
    if inside and np.all(np.linalg.norm(members - target, axis=1) <= range_m):
        return target
    cp = import_cvxpy()

    q = cp.Variable(2)
    cons = [
        cp.norm(members - cp.reshape(q, (1, 2), order="C"), 2, axis=1) <= range_m,
        q >= 0,
        q[0] <= area[0],
        q[1] <= area[1],
    ]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(q - target)), cons)
    try:
        solve_cone(problem, CONE_TIME_LIMIT_S)
    except cp.error.SolverError:
        return None
    if q.value is None:
        return None
    point = np.asarray(q.value, dtype=float)

    def ok(p: NDArray[np.float64]) -> bool:
        in_area = 0 <= p[0] <= area[0] and 0 <= p[1] <= area[1]
        return in_area and bool(np.all(np.linalg.norm(members - p, axis=1) <= range_m))

    if ok(point):
        return point
    base = np.asarray(feasible, dtype=float)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if ok(base + mid * (point - base)):
            lo = mid
        else:
            hi = mid
    return base + lo * (point - base)


def relocate_stepwise(
    sensors: NDArray[np.float64],
    clustering: Clustering,
    dock: tuple[float, float] | NDArray[np.float64],
    range_m: float,
    step_m: float = 1.0,
) -> NDArray[np.float64]:
    """The paper's loop: step towards the dock while the farthest member stays in range
    (``dock``: one (x, y) for every CH, or one per CH)."""
    if not step_m > 0:
        raise InputError(f"relocation step: must be > 0 m, got {step_m}")
    docks = np.asarray(dock, dtype=float)
    out = clustering.ch_positions.copy()
    for c, index in enumerate(member_lists(clustering)):
        d = docks if docks.ndim == 1 else docks[c]
        members = sensors[index]
        position = out[c]
        while True:
            gap = d - position
            dist = float(np.linalg.norm(gap))
            if dist == 0.0:
                break
            candidate = d if dist <= step_m else position + gap * (step_m / dist)
            if len(members) and np.max(np.linalg.norm(members - candidate, axis=1)) > range_m:
                break
            position = candidate
        out[c] = position
    return out


def _keep_feasible(
    sensors: NDArray[np.float64],
    clustering: Clustering,
    new: NDArray[np.float64],
    range_m: float,
    area: tuple[float, float],
) -> NDArray[np.float64]:
    """Pull back, along the segment from the old position, any point that breaks range or area.

    An interior-point solver may end a hair outside a disc. The old position is feasible
    and the feasible set is convex, so the largest feasible step along the segment is
    found by bisection; the loss is at the scale of the solver's tolerance.
    """

    lists = member_lists(clustering)

    def feasible(c: int, point: NDArray[np.float64]) -> bool:
        members = sensors[lists[c]]
        far = float(np.max(np.linalg.norm(members - point, axis=1))) if len(members) else 0.0
        return far <= range_m and 0 <= point[0] <= area[0] and 0 <= point[1] <= area[1]

    out = new.copy()
    for c in range(clustering.n_chs):
        old = clustering.ch_positions[c]
        if feasible(c, out[c]):
            continue
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if feasible(c, old + mid * (new[c] - old)):
                lo = mid
            else:
                hi = mid
        out[c] = old + lo * (new[c] - old)
    return out


def dock_targets(field: SensorField, sites: NDArray[np.float64]) -> NDArray[np.float64]:
    """Where each CH moves towards: the one dock (x, y), or with several, the dock nearest
    each site (k x 2)."""
    if field.n_docks == 1:
        return np.asarray(field.docks[0], dtype=float)
    docks = np.asarray(field.docks, dtype=float)
    return docks[field.nearest_docks(sites)].reshape(-1, 2)


def move_towards_dock(
    scenario: Scenario,
    field: SensorField,
    clustering: Clustering,
    method: str = DEFAULT_RELOCATION,
    step_m: float = 1.0,
) -> Clustering:
    """Algorithm 1's last step applied to a clustering; members do not change."""
    if method not in RELOCATION_METHODS:
        raise InputError(
            f"relocation: method {method!r} not understood; use one of "
            f"{', '.join(RELOCATION_METHODS)}"
        )
    start = time.perf_counter()
    sensors = np.asarray(field.sensors, dtype=float)
    dock = dock_targets(field, clustering.ch_positions)
    if method == "socp":
        moved = relocate_socp(
            sensors,
            clustering,
            dock,
            scenario.cluster.range_m,
            (field.width_m, field.height_m),
        )
    else:
        moved = relocate_stepwise(sensors, clustering, dock, scenario.cluster.range_m, step_m)
    before = clustering.ch_positions
    gain = np.linalg.norm(before - dock, axis=1) - np.linalg.norm(moved - dock, axis=1)
    base = clustering.info
    details = dict(base.details) if base else {}
    details.update(
        {
            "relocation": method,
            "relocation_s": time.perf_counter() - start,
            "mean_move_towards_dock_m": float(gain.mean()) if len(gain) else 0.0,
            "total_move_towards_dock_m": float(gain.sum()),
        }
    )
    result = Clustering(moved, clustering.assignment, "algo1")
    details["sum_squared_distances_m2"] = result.sum_squared_distances(sensors)
    info = SolveInfo(
        method="algo1",
        termination=Termination.COMPLETED,
        status=SolutionStatus.FEASIBLE,
        objective=float(result.n_chs),
        runtime_s=(base.runtime_s if base else 0.0) + details["relocation_s"],
        message=base.message if base else "",
        details=details,
    )
    return Clustering(moved, clustering.assignment, "algo1", info)


# A CH that shifts less than this has not moved (the solver's round-off).
MOVED_M = 1e-6


def moved_record(
    clustering: Clustering,
    moved: NDArray[np.float64],
    mode: str,
    seconds: float,
    sensors: NDArray[np.float64],
    **extra: object,
) -> SolveInfo:
    """The clustering's record after its sites moved: what moved, how far, how long it took.

    The method's own claims (termination, CH count, bound) stand: members and the number
    of CHs do not change; only its distances do (a note says so).
    """
    old = clustering.ch_positions
    shift = np.linalg.norm(moved - old, axis=1) if len(old) else np.zeros(0)
    details: dict[str, object] = dict(clustering.info.details) if clustering.info else {}
    details.update(
        {
            "moved_chs": mode,
            "moved_chs_count": int(np.count_nonzero(shift > MOVED_M)),
            "total_move_m": float(shift.sum()),
            "max_move_m": float(shift.max(initial=0.0)),
            "move_s": float(seconds),
            "sum_squared_distances_m2": Clustering(
                moved, clustering.assignment, clustering.method
            ).sum_squared_distances(sensors),
            **extra,
        }
    )
    note = f"CH sites then moved ({mode}): {details['moved_chs_count']} moved"
    base = clustering.info
    if base is None:
        return SolveInfo(
            clustering.method,
            Termination.COMPLETED,
            SolutionStatus.FEASIBLE,
            objective=float(clustering.n_chs),
            runtime_s=seconds,
            message=note,
            details=details,
        )
    return dataclasses.replace(
        base,
        runtime_s=base.runtime_s + seconds,
        message=(base.message + "; " if base.message else "") + note,
        details=details,
    )


def move_chs_towards_dock(
    scenario: Scenario, field: SensorField, clustering: Clustering
) -> Clustering:
    """Any method's clustering with each CH at the point nearest the dock within its
    members' range (the exact SOCP of :func:`relocate_socp`); members do not change."""
    start = time.perf_counter()
    sensors = np.asarray(field.sensors, dtype=float)
    dock = dock_targets(field, clustering.ch_positions)
    moved = relocate_socp(
        sensors, clustering, dock, scenario.cluster.range_m, (field.width_m, field.height_m)
    )
    gain = np.linalg.norm(clustering.ch_positions - dock, axis=1) - np.linalg.norm(
        moved - dock, axis=1
    )
    record = moved_record(
        clustering,
        moved,
        "dock",
        time.perf_counter() - start,
        sensors,
        total_move_towards_dock_m=float(gain.sum()),
    )
    return Clustering(moved, clustering.assignment, clustering.method, record)
