"""Staggered departures: UAVs keep d_safe apart (P1.d) by waiting at the dock.

The routers plan each UAV as if it flew alone (P4 has no separation rows). Waiting on the
ground before take-off costs no energy, and delaying a whole route by whole slots keeps its
order, hover points and energy; the route must still end its last collection by the
deadline and land within the mission time. Each route is sampled every slot delta, as the
checker samples it. Routes are placed one by one, least slack first, each at the earliest
departure at which none of its samples comes within d_safe of a route already placed while
both UAVs are farther than d_safe from their own docks (the UAVs of a dock take off from and
land at it, which the model treats as a point). With several docks the rule is the same:
UAVs of one dock are spaced as with one, and UAVs of different docks wait only where their
sampled trajectories would come within d_safe (the checker's rule). When some route fits
no departure, other orders are tried (the route that failed first); when none fits all,
the failing route gives up CHs, the one whose removal frees a departure first, else the one
with the most close encounters, until it fits; a CH given up gets a UAV of its own from the
same dock where the fleet limits (in all, and per dock) leave one. The CHs still unserved
are returned with the reason, for the unvisited list.

The search is greedy: it keeps every route the router found whenever staggering alone
separates them, and otherwise it is not optimal (no CH is moved to another route).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from milp_uav.routing.hover import HoverPlan, evaluate_hover
from milp_uav.scenario import Scenario
from milp_uav.solution import RouteRecord

# Samples nearer than d_safe + margin count as a conflict, and samples farther from the dock
# than d_safe - margin as airborne: the checker's own sampling may differ by round-off.
SEPARATION_MARGIN_M = 1e-3
# Beyond this many samples in all the search is skipped (the checker refuses such missions).
MAX_SAMPLES = 5_000_000
_ORDERS_TRIED = 6
_CHUNK = 4096


@dataclass(frozen=True)
class Departures:
    """Route records with their departures, the CHs given up and why, and what happened."""

    routes: tuple[RouteRecord, ...]
    dropped: tuple[int, ...]
    reason: str
    message: str
    reshaped: bool = False  # routes lost CHs (given up, or flown by UAVs of their own)

    @property
    def staggered(self) -> int:
        return sum(1 for r in self.routes if r.departure_s > 0)


@dataclass(frozen=True)
class _Track:
    """One route's record and its positions at every slot from take-off to landing."""

    record: RouteRecord
    samples: NDArray[np.float64]  # (n, 2), sample k at k delta after take-off
    away: NDArray[np.bool_]  # farther than d_safe from its own dock
    slack_slots: int  # how many whole slots it may wait and still meet every limit

    @cached_property
    def away_slots(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.away)

    @cached_property
    def away_tree(self) -> cKDTree:
        """A k-d tree of the airborne samples, built once: every later route queries it."""
        return cKDTree(self.samples[self.away_slots])


def stagger_departures(
    scenario: Scenario,
    ch_positions: NDArray[np.float64],
    routes: list[RouteRecord] | tuple[RouteRecord, ...],
) -> Departures:
    """Departures that keep every pair of airborne UAVs d_safe apart at every slot.

    ``ch_positions`` holds the CHs' (x, y) by CH id; ``routes`` the routes as planned
    (all leaving at time 0). Routes without CHs are kept as they are.
    """
    d_safe = scenario.uav.safety_distance_m
    routes = tuple(routes)
    flying = [r for r in routes if r.chs]
    if d_safe <= 0 or len(flying) < 2:
        return Departures(routes, (), "", "")
    delta = scenario.data.slot_s
    chs = np.asarray(ch_positions, dtype=float).reshape(-1, 2)
    tracks = [_track(scenario, chs, r) for r in flying]
    if sum(len(t.samples) for t in tracks) > MAX_SAMPLES:
        return Departures(routes, (), "", "departures not staggered: too many slots to sample")
    order = sorted(
        range(len(tracks)), key=lambda i: (tracks[i].slack_slots, -len(tracks[i].samples))
    )
    placed, failed = _place(tracks, order, d_safe)
    for _ in range(_ORDERS_TRIED - 1):
        if failed is None:
            break
        order = [failed] + [i for i in order if i != failed]
        trial, trial_failed = _place(tracks, order, d_safe)
        if trial_failed is None:
            placed, failed = trial, None
    dropped: list[int] = []
    given_up = 0
    if failed is not None:
        placed, given = _place_giving_up_chs(scenario, chs, tracks, order, d_safe)
        given_up = len(given)
        dropped = _serve_alone(scenario, chs, placed, given, d_safe)
    out = [_shifted(track.record, wait * delta) for track, wait in placed]
    reason = (
        f"separation (P1.d): no departure within the deadline and the mission time keeps its "
        f"UAV d_safe = {d_safe:g} m from the others"
    )
    moved = sum(1 for _, m in placed if m > 0)
    message = f"{moved} of {len(placed)} UAVs wait at the dock to keep d_safe = {d_safe:g} m"
    if given_up > len(dropped):
        message += f"; {given_up - len(dropped)} CHs moved to UAVs of their own"
    if dropped:
        message += f"; {len(dropped)} CHs given up for separation"
    reason = reason if dropped else ""
    return Departures(tuple(out), tuple(dropped), reason, message, reshaped=given_up > 0)


def _dock_of(scenario: Scenario, record: RouteRecord) -> tuple[float, float]:
    """Where the route takes off and lands: its dock of the scenario's."""
    docks = scenario.field.dock_positions
    if not 0 <= record.dock < len(docks):
        raise ValueError(f"UAV {record.uav}: dock {record.dock} is not one of the scenario's")
    return docks[record.dock]


def _track(scenario: Scenario, chs: NDArray[np.float64], record: RouteRecord) -> _Track:
    """Positions every slot (straight legs, hovering while collecting) and the slack."""
    home = _dock_of(scenario, record)
    dock = np.asarray(home, dtype=float)
    points = np.asarray(record.hover_points, dtype=float).reshape(-1, 2)
    plan = evaluate_hover(scenario, chs[list(record.chs)], points, home)
    arrivals = plan.completion_s - plan.collection_s
    knots_t = np.concatenate(
        [[0.0], np.column_stack([arrivals, plan.completion_s]).ravel(), [plan.return_s]]
    )
    knots_p = np.vstack([dock, np.repeat(points, 2, axis=0), dock])
    delta = scenario.data.slot_s
    times = np.arange(math.ceil(plan.return_s / delta - 1e-9) + 1) * delta
    samples = np.column_stack(
        [np.interp(times, knots_t, knots_p[:, 0]), np.interp(times, knots_t, knots_p[:, 1])]
    )
    away = np.hypot(*(samples - dock).T) > scenario.uav.safety_distance_m - SEPARATION_MARGIN_M
    end = float(plan.completion_s.max(initial=0.0))
    slack = min(scenario.mission.deadline_s - end, scenario.mission.mission_time_s - plan.return_s)
    slack_slots = max(math.floor(slack / delta + 1e-9), 0) if math.isfinite(slack) else 0
    return _Track(record, samples, away, slack_slots)


def _forbidden(track: _Track, other: _Track, other_shift: int, d_safe: float) -> NDArray[np.int64]:
    """The waits (in slots) of ``track`` at which it comes within d_safe of ``other``."""
    mine, theirs = track.away_slots, other.away_slots
    if not len(mine) or not len(theirs):
        return np.empty(0, dtype=np.int64)
    tree = other.away_tree
    found = []
    for first in range(0, len(mine), _CHUNK):
        idx = mine[first : first + _CHUNK]
        near = cKDTree(track.samples[idx]).sparse_distance_matrix(
            tree, d_safe + SEPARATION_MARGIN_M, output_type="ndarray"
        )
        # my sample i meets their sample j when I wait (j + their wait) - i slots
        waits = theirs[near["j"]] + other_shift - idx[near["i"]]
        found.append(np.unique(waits[(waits >= 0) & (waits <= track.slack_slots)]))
    return np.unique(np.concatenate(found)) if found else np.empty(0, dtype=np.int64)


def _earliest(track: _Track, placed: list[tuple[_Track, int]], d_safe: float) -> int | None:
    """The least wait that keeps the track clear of every placed one, or None."""
    free = np.ones(track.slack_slots + 1, dtype=bool)
    for other, shift in placed:
        free[_forbidden(track, other, shift, d_safe)] = False
        if not free.any():
            return None
    return int(np.argmax(free))


def _place(
    tracks: list[_Track], order: list[int], d_safe: float
) -> tuple[list[tuple[_Track, int]], int | None]:
    """Waits of every track placed in this order, and the first that fits none (or None)."""
    placed: dict[int, tuple[_Track, int]] = {}
    failed = None
    for i in order:
        wait = _earliest(tracks[i], list(placed.values()), d_safe)
        if wait is None:
            failed = i if failed is None else failed
            continue
        placed[i] = (tracks[i], wait)
    waits = [(tracks[i], placed[i][1] if i in placed else 0) for i in range(len(tracks))]
    return waits, failed


def _place_giving_up_chs(
    scenario: Scenario,
    chs: NDArray[np.float64],
    tracks: list[_Track],
    order: list[int],
    d_safe: float,
) -> tuple[list[tuple[_Track, int]], list[tuple[int, int]]]:
    """Place in order; a route that fits no wait gives up CHs one by one until it fits
    (the CHs given up, each with the dock of its route)."""
    placed: dict[int, tuple[_Track, int]] = {}
    dropped: list[tuple[int, int]] = []  # (CH, the dock of the route that gave it up)
    for i in order:
        track = tracks[i]
        wait = _earliest(track, list(placed.values()), d_safe)
        while wait is None:
            track, wait, gone = _give_up_one(scenario, chs, track, list(placed.values()), d_safe)
            dropped.append((gone, track.record.dock))
        placed[i] = (track, wait)
    return [placed[i] for i in range(len(tracks))], dropped


def _serve_alone(
    scenario: Scenario,
    chs: NDArray[np.float64],
    placed: list[tuple[_Track, int]],
    dropped: list[tuple[int, int]],
    d_safe: float,
) -> list[int]:
    """Give CHs given up a UAV of their own, from the dock that served them, where the
    fleet limits leave one and a departure fits; returns the CHs still unserved. New
    routes are appended to ``placed``."""
    limit = scenario.mission.max_uavs
    per_dock = scenario.mission.max_uavs_per_dock
    left = []
    for ch, dock in dropped:
        flying = sum(1 for t, _ in placed if t.record.chs)
        at_dock = sum(1 for t, _ in placed if t.record.chs and t.record.dock == dock)
        uav = 1 + max(t.record.uav for t, _ in placed)
        point = (float(chs[ch, 0]), float(chs[ch, 1]))
        new = RouteRecord(uav, (), (), (), 0.0, 0.0, dock=dock)
        full = (limit is not None and flying >= limit) or (
            per_dock is not None and at_dock >= per_dock
        )
        if full:
            left.append(ch)
            continue
        record, plan = _retimed(scenario, chs, new, (ch,), (point,))
        if not plan.feasible:
            left.append(ch)
            continue
        track = _track(scenario, chs, record)
        wait = _earliest(track, placed, d_safe)
        if wait is None:
            left.append(ch)
        else:
            placed.append((track, wait))
    return left


def _give_up_one(
    scenario: Scenario,
    chs: NDArray[np.float64],
    track: _Track,
    placed: list[tuple[_Track, int]],
    d_safe: float,
) -> tuple[_Track, int | None, int]:
    """The route without one CH: the first whose removal lets it fit (least energy), else
    the one leaving the fewest forbidden waits. A route of one CH becomes empty."""
    record = track.record
    best: tuple[tuple[float, float], _Track, int | None, int] | None = None
    for k, ch in enumerate(record.chs):
        shorter = _without_stop(scenario, chs, record, k)
        if not shorter.record.chs:
            return shorter, 0, ch
        wait = _earliest(shorter, placed, d_safe)
        if wait is not None:
            key = (0.0, shorter.record.energy_j)
        else:
            blocked = sum(len(_forbidden(shorter, o, s, d_safe)) for o, s in placed)
            key = (1.0, blocked / (shorter.slack_slots + 1))
        if best is None or key < best[0]:
            best = (key, shorter, wait, ch)
    assert best is not None
    return best[1], best[2], best[3]


def _without_stop(
    scenario: Scenario, chs: NDArray[np.float64], record: RouteRecord, k: int
) -> _Track:
    """The route without its k-th stop, re-timed (a shorter Euclidean route meets every
    limit the longer one met)."""
    keep = [i for i in range(len(record.chs)) if i != k]
    ids = tuple(record.chs[i] for i in keep)
    points = tuple(record.hover_points[i] for i in keep)
    if not ids:
        empty = dataclasses.replace(
            record, chs=(), hover_points=(), completion_times_s=(), return_time_s=0.0, energy_j=0.0
        )
        return _Track(empty, np.empty((0, 2)), np.empty(0, dtype=bool), 0)
    shorter, _ = _retimed(scenario, chs, record, ids, points)
    return _track(scenario, chs, shorter)


def _retimed(
    scenario: Scenario,
    chs: NDArray[np.float64],
    record: RouteRecord,
    ids: tuple[int, ...],
    points: tuple[tuple[float, float], ...],
) -> tuple[RouteRecord, HoverPlan]:
    """The record flying these stops instead, with its timeline and energy, and the plan."""
    plan = evaluate_hover(
        scenario, chs[list(ids)], np.asarray(points, dtype=float), _dock_of(scenario, record)
    )
    retimed = dataclasses.replace(
        record,
        chs=ids,
        hover_points=points,
        completion_times_s=tuple(float(t) for t in plan.completion_s),
        return_time_s=float(plan.return_s),
        energy_j=float(plan.energy_j),
    )
    return retimed, plan


def _shifted(record: RouteRecord, wait_s: float) -> RouteRecord:
    if wait_s <= 0 or not record.chs:
        return record
    return dataclasses.replace(
        record,
        departure_s=record.departure_s + wait_s,
        completion_times_s=tuple(t + wait_s for t in record.completion_times_s),
        return_time_s=record.return_time_s + wait_s,
    )


__all__ = ["Departures", "stagger_departures"]
