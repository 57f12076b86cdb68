"""The exact P2 region by region: a valid joined clustering, and a bound that stays below
the whole field's optimum (formulations/p2-regions.md)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from milp_uav.clustering import cluster
from milp_uav.clustering.options import ExactClusteringOptions
from milp_uav.clustering.regions import RegionGrid, region_grid, uses_regions
from milp_uav.errors import InputError
from milp_uav.field import SensorField, generate_field
from milp_uav.scenario import Scenario

ROOT = Path(__file__).resolve().parents[2]


def small_scenario(seed: int, n: int = 110, side: float = 1000.0) -> Scenario:
    return Scenario().replace(
        **{
            "field.n_sensors": n,
            "field.width_m": side,
            "field.height_m": side,
            "cluster.range_m": 150.0,
            "cluster.capacity": 30,
            "seed": seed,
        }
    )


def violations(scenario: Scenario, field: SensorField, clustering: object) -> list[str]:
    """Range, capacity and assignment checked from the raw positions (not the solver's record)."""
    a = np.asarray(clustering.assignment)  # type: ignore[attr-defined]
    chs = np.asarray(clustering.ch_positions)  # type: ignore[attr-defined]
    out = []
    if (a < 0).any() or len(a) != field.n_sensors:
        out.append("a sensor has no CH")
    d = np.hypot(*(field.sensors - chs[np.maximum(a, 0)]).T)
    if (d > scenario.cluster.range_m * (1 + 1e-9)).any():
        out.append(f"a sensor is {d.max():.3f} m from its CH")
    if np.bincount(a[a >= 0], minlength=len(chs)).max() > scenario.cluster.capacity:
        out.append("a CH above capacity")
    return out


def whole_field_optimum(scenario: Scenario, field: SensorField) -> int:
    """The fewest CHs with CHs on a 50 m grid, proven by HiGHS (the plane's optimum is no
    higher, so a bound for CHs anywhere must be below it)."""
    from milp_uav.clustering.exact import assignment_instance, candidate_sites
    from milp_uav.models.p2_assignment import build_p2_model
    from milp_uav.solve import SolverOptions, solve

    sites = candidate_sites(scenario, field, ExactClusteringOptions(grid_step_m=50.0))
    instance = assignment_instance(scenario, field, sites)
    model = build_p2_model(instance, linking="aggregated", cover_rows=True, objective="count")
    info = solve(model, SolverOptions(time_limit_s=300.0))
    assert info.proven_optimal, info.summary()
    return round(info.objective or 0)


def test_interiors_of_different_regions_are_more_than_two_ranges_apart() -> None:
    """Every pair of sensors from two interiors is farther apart than 2 d_th (brute force)."""
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 1000, size=(600, 2))
    field = SensorField(points, 1000.0, 1000.0, (500.0, 500.0))
    grid = region_grid(field, 300.0)
    assert grid.shape == (4, 4)
    of = grid.region_of(points)
    r = 60.0
    inner = np.zeros(len(points), dtype=bool)
    for k in range(grid.n_regions):
        x0, y0, x1, y1 = grid.bounds(k)
        members = np.flatnonzero(of == k)
        p = points[members]
        assert ((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)).all()
        inner[members] = grid.interior(p, k, r)
    assert 0 < inner.sum() < len(points)
    ip, ik = points[inner], of[inner]
    d = np.hypot(*(ip[:, None, :] - ip[None, :, :]).transpose(2, 0, 1))
    other = ik[:, None] != ik[None, :]
    assert d[other].min() > 2 * r


def test_grid_counts_whole_regions_and_auto_switch() -> None:
    """A 10 km side in 5 km regions gives 2 x 2; 'auto' decomposes only above 4,000 sensors."""
    grid = RegionGrid(np.linspace(0, 10_000, 3), np.linspace(0, 10_000, 3))
    big = generate_field(
        Scenario().replace(
            **{"field.n_sensors": 8000, "field.width_m": 10_000.0, "field.height_m": 10_000.0}
        )
    )
    assert region_grid(big).shape == grid.shape
    assert uses_regions(ExactClusteringOptions(regions="auto"), big)
    paper = generate_field(Scenario())
    assert not uses_regions(ExactClusteringOptions(regions="auto"), paper)
    assert not uses_regions(ExactClusteringOptions(regions="on"), paper)  # one region
    assert not uses_regions(ExactClusteringOptions(), big)  # off by default


@pytest.mark.parametrize(
    "bad",
    [{"regions": "yes"}, {"region_size_m": -1.0}, {"workers": 0}, {"workers": True}],
)
def test_bad_region_options_are_refused(bad: dict[str, object]) -> None:
    with pytest.raises(InputError, match=next(iter(bad))):
        ExactClusteringOptions(**bad)  # type: ignore[arg-type]


@pytest.mark.solver
@pytest.mark.parametrize("seed", [5, pytest.param(11, marks=pytest.mark.slow)])
def test_regional_bound_is_below_the_whole_field_optimum(seed: int) -> None:
    """On 2 x 2 regions of random fields: a valid clustering, and bound <= proven optimum."""
    scenario = small_scenario(seed)
    field = generate_field(scenario)
    result = cluster(scenario, field, "milp", regions="on", region_size_m=500.0, time_limit_s=10)
    info = result.info
    assert info is not None and info.details["formulation"] == "regions"
    assert violations(scenario, field, result) == []
    assert len(info.details["regions"]) == 4
    optimum = whole_field_optimum(scenario, field)
    bound = info.best_bound
    assert bound is not None and bound <= optimum <= result.n_chs
    # the interiors' bound does the work here, not ceil(M / F)
    assert info.details["separated_bound"] > info.details["capacity_bound"]
    assert info.gap == pytest.approx((result.n_chs - bound) / result.n_chs)
    assert sum(r["chs"] for r in info.details["regions"]) == result.n_chs


@pytest.mark.solver
def test_summing_the_regions_own_bounds_is_not_valid() -> None:
    """Two sensors 20 m apart across a border: one CH serves both, yet each region needs one.

    The sum of the regions' own bounds (2) exceeds the whole field's optimum (1); the
    separated bound (the interiors are empty here: ceil(M / F) = 1) does not.
    """
    scenario = Scenario().replace(
        **{"cluster.range_m": 50.0, "cluster.capacity": 10, "field.width_m": 2000.0}
    )
    sensors = np.array([[990.0, 500.0], [1010.0, 500.0]])
    field = SensorField(sensors, 2000.0, 1000.0, (1000.0, 500.0))
    result = cluster(scenario, field, "milp", regions="on", region_size_m=1000.0, time_limit_s=20)
    info = result.info
    assert info is not None and len(info.details["regions"]) == 2
    assert violations(scenario, field, result) == []
    optimum = whole_field_optimum(scenario, field)
    assert optimum == 1
    assert info.details["sum_of_region_bounds"] == 2 > optimum
    assert info.best_bound == 1 and result.n_chs == 2


@pytest.mark.slow
@pytest.mark.solver
def test_regions_in_two_processes() -> None:
    """workers=2 runs the regions in processes and joins them as one valid clustering."""
    scenario = small_scenario(7)
    field = generate_field(scenario)
    result = cluster(
        scenario, field, "milp", regions="on", region_size_m=500.0, time_limit_s=10, workers=2
    )
    assert result.info is not None and result.info.details["workers"] == 2
    assert violations(scenario, field, result) == []
    assert (result.info.best_bound or 0) <= whole_field_optimum(scenario, field)


def test_region_tags_match_the_code_both_ways() -> None:
    """Every P2REG tag of formulations/p2-regions.md is cited in the code, and back."""
    text = (ROOT / "formulations/p2-regions.md").read_text()
    in_doc = set(re.findall(r"\\tag\{(P2REG\.[\w.]+)\}", text))
    code = "".join(p.read_text() for p in (ROOT / "milp_uav").rglob("*.py"))
    in_code = set(re.findall(r"\[(P2REG\.[\w.]+)\]", code))
    assert in_doc and in_doc == in_code


@pytest.mark.solver
def test_the_cluster_command_solves_by_regions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``milp-uav cluster --method milp --regions on``: one line per region, a JSON document
    whose record is the regional one, and a clustering the independent checker accepts."""
    from milp_uav.check import check_solution
    from milp_uav.cli import EXIT_OK, main
    from milp_uav.solution import SolutionDocument

    out_json = tmp_path / "regions.json"
    changes = ["field.n_sensors=60", "field.width_m=800", "field.height_m=800"]
    changes += ["cluster.range_m=150", "cluster.capacity=20"]
    args = ["cluster", "--method", "milp", "--regions", "on", "--region-size", "400"]
    args += ["--time-limit", "8", "--json", str(out_json)]
    args += [token for change in changes for token in ("--set", change)]
    assert main(args) == EXIT_OK
    out = capsys.readouterr().out
    assert out.count("  region ") == 4 and "bound of the interiors" in out
    document = json.loads(out_json.read_text())
    assert "regions" in json.dumps(document)
    assert check_solution(SolutionDocument.read(out_json)) == []  # the independent checker
