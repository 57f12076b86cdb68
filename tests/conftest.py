"""Shared fixtures: tiny hand-checkable cases, and the public benchmark data when present."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from milp_uav.datasets import find_data_dir
from milp_uav.scenario import Scenario
from milp_uav.solution import ClusterHead, RouteRecord, SolutionDocument

# Powers of the default rotor (eqs. 13-14), computed by hand in test_physics.py.
FLY_W = 356.2886509197
HOVER_W = 168.49
COLLECT_S = 4.2  # volume reading directly above a CH at H = 100 m


# Every MILP solver a test may be run with; the absent ones are skipped (pytest_runtest_setup).
MILP_SOLVERS = ("highs", "appsi_highs", "pyomo_highs", "scip", "cbc", "glpk", "gurobi", "cplex")


def pytest_runtest_setup(item: pytest.Item) -> None:
    """``@pytest.mark.solver("scip")`` skips the test when that MILP solver is not installed.

    A bare ``@pytest.mark.solver`` (HiGHS, Clarabel or OR-Tools: dependencies) skips nothing.
    """
    names = [name for mark in item.iter_markers("solver") for name in mark.args]
    if names:
        from milp_uav.solvers import available_solvers

        missing = [name for name in names if name not in available_solvers()]
        if missing:
            pytest.skip(f"MILP solver {', '.join(missing)} not installed here")


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """Compile the numba kernels (or load them from numba's cache) once, before any test:
    after a fresh install the first call compiles for seconds, which a test that times a
    time limit must not count."""
    from milp_uav.planner import compile_kernels

    compile_kernels()


@pytest.fixture(params=[pytest.param(n, marks=pytest.mark.solver(n)) for n in MILP_SOLVERS])
def milp_solver(request: pytest.FixtureRequest) -> str:
    """Each MILP solver name in turn; the ones not installed here are skipped, by name."""
    return str(request.param)


@pytest.fixture(scope="session")
def tiny_scenario() -> Scenario:
    """6 sensors in a 1 x 1 km area, dock at its centre (500, 500), capacity 2 per CH."""
    return Scenario().replace(n_sensors=6, width_m=1000.0, height_m=1000.0, capacity=2, name="tiny")


@pytest.fixture()
def tiny_document(tiny_scenario: Scenario) -> SolutionDocument:
    """Three CHs east (A), north (B) and west (C) of the dock, 300 m away; two UAVs.

    UAV 0 flies dock -> A -> B -> dock: legs of 300, 300 sqrt(2) and 300 m at 30 m/s and two
    4.2 s collections; UAV 1 flies dock -> C -> dock. Every number below is written by hand.
    """
    sensors = np.array(
        [[800, 550], [750, 500], [500, 850], [450, 750], [200, 450], [250, 500]], dtype=float
    )
    heads = (
        ClusterHead(0, 800.0, 500.0, (0, 1)),
        ClusterHead(1, 500.0, 800.0, (2, 3)),
        ClusterHead(2, 200.0, 500.0, (4, 5)),
    )
    diag_s = 300 * math.sqrt(2) / 30
    t_a = 10 + COLLECT_S
    t_b = t_a + diag_s + COLLECT_S
    r0 = RouteRecord(
        0,
        (0, 1),
        ((800.0, 500.0), (500.0, 800.0)),
        (t_a, t_b),
        t_b + 10,
        FLY_W * (20 + diag_s) + HOVER_W * 2 * COLLECT_S,
    )
    r1 = RouteRecord(1, (2,), ((200.0, 500.0),), (t_a,), t_a + 10, FLY_W * 20 + HOVER_W * COLLECT_S)
    return SolutionDocument.build(tiny_scenario, sensors, heads, routes=(r0, r1))


@pytest.fixture(scope="session")
def two_dock_scenario() -> Scenario:
    """6 sensors in a 1 x 1 km area, dock 0 at (200, 500) and dock 1 at (800, 500)."""
    return Scenario().replace(
        n_sensors=6,
        width_m=1000.0,
        height_m=1000.0,
        capacity=2,
        name="two-docks",
        docks=[[200.0, 500.0], [800.0, 500.0]],
    )


@pytest.fixture()
def two_dock_document(two_dock_scenario: Scenario) -> SolutionDocument:
    """CH A 300 m north of dock 0, CHs B and C 300 m north and south of dock 1; two UAVs.

    UAV 0 flies dock 0 -> A -> dock 0: legs of 300 m each at 30 m/s (10 s) and one 4.2 s
    collection. UAV 1 flies dock 1 -> B -> C -> dock 1: legs of 300, 600 and 300 m (10, 20
    and 10 s) and two collections. Every number below is written by hand.
    """
    sensors = np.array(
        [[200, 850], [250, 800], [800, 850], [750, 800], [800, 150], [750, 200]], dtype=float
    )
    heads = (
        ClusterHead(0, 200.0, 800.0, (0, 1)),
        ClusterHead(1, 800.0, 800.0, (2, 3)),
        ClusterHead(2, 800.0, 200.0, (4, 5)),
    )
    t_a = 10 + COLLECT_S
    r0 = RouteRecord(
        0, (0,), ((200.0, 800.0),), (t_a,), t_a + 10, FLY_W * 20 + HOVER_W * COLLECT_S, dock=0
    )
    t_c = t_a + 20 + COLLECT_S
    r1 = RouteRecord(
        1,
        (1, 2),
        ((800.0, 800.0), (800.0, 200.0)),
        (t_a, t_c),
        t_c + 10,
        FLY_W * 40 + HOVER_W * 2 * COLLECT_S,
        dock=1,
    )
    return SolutionDocument.build(two_dock_scenario, sensors, heads, routes=(r0, r1))


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The public benchmark data (../shared/data or $MILP_UAV_DATA); skips when absent."""
    found = find_data_dir()
    if found is None:
        pytest.skip("benchmark data not found: set MILP_UAV_DATA or place it at ../shared/data")
    return found


@pytest.fixture()
def read_only_dir(tmp_path: Path) -> Path:
    """A folder no file can be created in: mode 555, or /sys when running as root."""
    import os

    from milp_uav.errors import OutputError
    from milp_uav.io import check_output_file

    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    if not os.access(folder, os.W_OK):
        return folder
    try:
        check_output_file(Path("/sys") / "milp-uav.json")
    except OutputError:
        return Path("/sys")  # sysfs refuses new files even to root
    pytest.skip("no folder here refuses new files (root, and no sysfs)")
