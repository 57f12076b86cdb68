"""The along-the-routes move (RR.1-RR.6) against brute force, and its acceptance rule."""

from __future__ import annotations

import numpy as np
import pytest

from milp_uav.check import check_solution
from milp_uav.clustering import CLUSTERING_METHODS, cluster
from milp_uav.clustering import route_relocation as rr
from milp_uav.clustering.relocation import move_chs_towards_dock, relocate_socp
from milp_uav.clustering.route_relocation import (
    RouteTimes,
    SiteRegion,
    move_along_routes,
    relocate_along_routes,
    route_lengths,
)
from milp_uav.errors import InputError
from milp_uav.field import generate_field
from milp_uav.pipeline import run_pipeline
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.uav import instance_from_clustering
from milp_uav.routing import route
from milp_uav.scenario import Scenario

pytestmark = pytest.mark.solver
AREA = (1000.0, 1000.0)
DOCK = (500.0, 500.0)
RANGE = 150.0


def _grid(members: np.ndarray, step: float) -> np.ndarray:
    """Every grid point (of spacing ``step``) within RANGE of all members and in the area."""
    lo = np.maximum(members.max(axis=0) - RANGE, 0.0)
    hi = np.minimum(members.min(axis=0) + RANGE, AREA)
    xs = np.arange(lo[0], hi[0] + step, step)
    ys = np.arange(lo[1], hi[1] + step, step)
    pts = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    ok = np.all(np.linalg.norm(pts[:, None, :] - members[None], axis=2) <= RANGE, axis=1)
    ok &= np.all((pts >= 0) & (pts <= AREA), axis=1)
    return pts[ok]


def _region(sensors: np.ndarray, assignment: list[int], sites: np.ndarray) -> SiteRegion:
    clustering = Clustering(sites, np.array(assignment), "test")
    return SiteRegion(sensors, clustering, RANGE, AREA)


def _times(n: int, latest: list[float], speed: float = 10.0) -> RouteTimes:
    return RouteTimes(np.full(n, 2.0), np.array(latest, dtype=float), 1e4, speed)


def test_one_ch_on_its_own_route_lands_nearest_the_dock_as_a_grid_search_finds() -> None:
    members = np.array([[760.0, 520.0], [700.0, 640.0], [800.0, 610.0]])
    region = _region(members, [0, 0, 0], members.mean(axis=0, keepdims=True))
    sites = relocate_along_routes(region, [[0]], DOCK, _times(1, [1e4]))
    grid = _grid(members, 0.5)
    best = 2 * np.linalg.norm(grid - DOCK, axis=1).min()
    found = float(route_lengths(sites, [[0]], DOCK).sum())
    assert found <= best + 1e-6  # the cone program is exact, the grid only approximates
    assert found >= best - 2 * 0.5 * np.sqrt(2)
    assert np.all(np.linalg.norm(members - sites[0], axis=1) <= RANGE)


def _two_ch_brute_force(members_a: np.ndarray, members_b: np.ndarray, times: RouteTimes):
    """Least length of dock -> A -> B -> dock over grids of both regions, deadlines kept."""
    step = 4.0
    a, b = _grid(members_a, step), _grid(members_b, step)
    d = np.asarray(DOCK)
    to_a = np.linalg.norm(a - d, axis=1)
    ab = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    total = to_a[:, None] + ab + np.linalg.norm(b - d, axis=1)[None, :]
    v, s = times.speed_mps, times.service_s
    ok = (to_a / v + s[0] <= times.latest_completion_s[0])[:, None]
    ok = ok & ((to_a[:, None] + ab) / v + s[0] + s[1] <= times.latest_completion_s[1])
    return float(total[ok].min()), step


@pytest.mark.parametrize("tight", [False, True])
def test_two_chs_on_one_route_match_a_grid_search_with_and_without_a_binding_deadline(
    tight: bool,
) -> None:
    members_a = np.array([[780.0, 480.0], [760.0, 540.0]])
    members_b = np.array([[480.0, 780.0], [540.0, 760.0], [500.0, 820.0]])
    sensors = np.vstack([members_a, members_b])
    sites = np.array([members_a.mean(axis=0), members_b.mean(axis=0)])
    region = _region(sensors, [0, 0, 1, 1, 1], sites)
    loose = _times(2, [1e4, 1e4])
    free = relocate_along_routes(region, [[0, 1]], DOCK, loose)
    times = loose
    if tight:  # A's deadline halfway between its nearest reach and the free optimum
        nearest = relocate_socp(sensors, region.clustering, DOCK, RANGE, AREA)[0]
        reach = [np.linalg.norm(p - DOCK) / 10.0 + 2.0 for p in (nearest, free[0])]
        assert reach[1] > reach[0] + 1.0  # the free optimum leans away from the dock
        times = _times(2, [0.5 * (reach[0] + reach[1]), 1e4])
        # start from sites that keep it (as a router's routes do)
        start = relocate_socp(sensors, region.clustering, DOCK, RANGE, AREA)
        region = _region(sensors, [0, 0, 1, 1, 1], start)
    sites_found = relocate_along_routes(region, [[0, 1]], DOCK, times)
    found = float(route_lengths(sites_found, [[0, 1]], DOCK).sum())
    best, step = _two_ch_brute_force(members_a, members_b, times)
    assert found <= best + 1e-6
    assert found >= best - 4 * step
    arrival = np.linalg.norm(sites_found[0] - DOCK) / 10.0 + 2.0
    assert arrival <= times.latest_completion_s[0]
    if tight:
        assert arrival == pytest.approx(times.latest_completion_s[0], abs=1e-3)  # it binds
        assert found > float(route_lengths(free, [[0, 1]], DOCK).sum()) + 1.0


def test_chs_on_no_route_move_to_the_point_nearest_the_dock() -> None:
    members = np.array([[760.0, 520.0], [700.0, 640.0], [300.0, 200.0], [260.0, 250.0]])
    region = _region(members, [0, 0, 1, 1], np.array([[730.0, 580.0], [280.0, 225.0]]))
    sites = relocate_along_routes(region, [[0]], DOCK, _times(2, [1e4, 1e4]))
    nearest = relocate_socp(members, region.clustering, DOCK, RANGE, AREA)
    # the same distance to the dock (to the solvers' tolerance), the same point near enough
    dist = [float(np.linalg.norm(p - DOCK)) for p in (sites[1], nearest[1])]
    assert dist[0] == pytest.approx(dist[1], abs=1e-3)
    np.testing.assert_allclose(sites[1], nearest[1], atol=0.05)


def _small(seed: int = 3) -> Scenario:
    return Scenario().replace(
        n_sensors=80, width_m=2500.0, height_m=2500.0, seed=seed, **{"mission.deadline_s": 60.0}
    )


def test_the_move_keeps_members_in_range_shortens_routes_and_records_it() -> None:
    sc = _small()
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    solution = route(instance_from_clustering(sc, clustering), "exact", time_limit_s=30)
    routes = [[j - 1 for j in r] for r in solution.routes]
    move = move_along_routes(sc, field, clustering, routes)
    assert move.accepted
    assert move.after is not None and not move.before.better_than(move.after)
    assert move.distance_after_m < move.distance_before_m
    far = np.nanmax(move.clustering.distances(np.asarray(field.sensors)))
    assert far <= sc.cluster.range_m
    np.testing.assert_array_equal(move.clustering.assignment, clustering.assignment)
    details = move.clustering.info.details
    assert details["moved_chs"] == "routes" and details["moved_chs_count"] > 0
    assert details["route_distance_after_m"] == pytest.approx(move.distance_after_m)


def test_a_move_that_makes_the_routes_worse_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = _small()
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1")  # already moved towards the dock
    solution = route(instance_from_clustering(sc, clustering), "exact", time_limit_s=30)
    routes = [[j - 1 for j in r] for r in solution.routes]
    # a "solver" that answers the sites farthest from the dock within range
    away = 2 * clustering.ch_positions - np.asarray(field.dock)

    def farthest(region: SiteRegion, *args: object, **kw: object) -> np.ndarray:
        out = clustering.ch_positions.copy()
        for c in range(len(out)):
            for step in np.linspace(1.0, 0.0, 101):
                p = out[c] + step * (away[c] - out[c])
                if region.contains(c, p):
                    out[c] = p
                    break
        return out

    monkeypatch.setattr(rr, "relocate_along_routes", farthest)
    move = move_along_routes(sc, field, clustering, routes)
    assert not move.accepted
    assert "sites kept" in move.message
    np.testing.assert_array_equal(move.clustering.ch_positions, clustering.ch_positions)
    assert move.clustering.info.details["moved_chs"] == "none"


@pytest.mark.parametrize("routes", [[[0, 0]], [[0], [0]], [[-1]], [[999]]])
def test_routes_that_repeat_or_miss_chs_are_refused(routes: list[list[int]]) -> None:
    sc = _small()
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    with pytest.raises(InputError, match="distinct CHs"):
        move_along_routes(sc, field, clustering, routes)


def test_the_move_needs_hover_points_above_the_chs() -> None:
    sc = _small().replace(**{"uav.hover_radius_m": 50.0})
    field = generate_field(sc)
    clustering = cluster(sc, field, "algo1-short")
    with pytest.raises(InputError, match="hover_radius_m"):
        move_along_routes(sc, field, clustering, [[0]])


@pytest.mark.parametrize("method", CLUSTERING_METHODS)
def test_every_method_moved_towards_the_dock_passes_the_checker(method: str) -> None:
    sc = _small(seed=2)
    options = {"clustering_options": {"time_limit_s": 3.0}} if method == "milp" else {}
    result = run_pipeline(sc, method, "gls", routing_time_limit_s=1.0, move_chs="dock", **options)
    assert check_solution(result.document) == []
    details = result.clustering.info.details
    assert details["moved_chs"] == "dock"
    if method == "milp":  # a time-limited MILP need not find the same CHs twice
        return
    plain = cluster(sc, generate_field(sc), method)
    moved = move_chs_towards_dock(sc, generate_field(sc), plain)
    np.testing.assert_allclose(moved.ch_positions, result.clustering.ch_positions, atol=1e-6)
    dock = np.asarray(result.field.dock)
    gain = (
        np.linalg.norm(plain.ch_positions - dock, axis=1).sum()
        - np.linalg.norm(moved.ch_positions - dock, axis=1).sum()
    )
    assert details["total_move_towards_dock_m"] == pytest.approx(gain, rel=1e-6, abs=1e-6)
    if method != "algo1":  # algo1's sites are already there
        assert gain > 1.0


def test_the_tiny_instance_of_the_formulation_by_hand() -> None:
    """formulations/p2-route-relocation.md: the lens's point nearest the dock, 376.39 m."""
    dock = np.array([1000.0, 1000.0])  # the document's dock at (0, 0), shifted into the area
    members = np.array([[300.0, 100.0], [300.0, -100.0]]) + dock
    clustering = Clustering(np.array([[300.0, 0.0]]) + dock, np.array([0, 0]), "t")
    region = SiteRegion(members, clustering, 150.0, (3000.0, 3000.0))
    loose = RouteTimes(np.array([4.2]), np.array([1e4]), 1e4, 30.0)
    sites = relocate_along_routes(region, [[0]], tuple(dock), loose)
    np.testing.assert_allclose(sites[0] - dock, [300 - np.sqrt(150**2 - 100**2), 0.0], atol=1e-4)
    assert float(route_lengths(sites, [[0]], tuple(dock))[0]) == pytest.approx(376.39, abs=0.01)
    tight = RouteTimes(np.array([4.2]), np.array([4.2 + 5.0]), 1e4, 30.0)
    with pytest.raises(InputError, match="infeasible"):
        relocate_along_routes(region, [[0]], tuple(dock), tight)
