"""The text summary of a scenario and of a run, with one dock and with several."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from milp_uav.problems.clustering import Clustering
from milp_uav.report import derived_quantities, print_run_summary
from milp_uav.scenario import Scenario
from milp_uav.solution import SolutionDocument


def test_the_derived_quantities_list_every_dock(two_dock_scenario: Scenario) -> None:
    """Each corner of the 1 km square is sqrt(200^2 + 500^2) = 539 m from its nearest dock."""
    label, value = derived_quantities(two_dock_scenario)[0]
    assert label == "docks (2)"
    assert value.startswith("0: (200, 500), 1: (800, 500)")
    assert f"{math.hypot(200, 500):.0f} m from its nearest dock" in value


def test_one_dock_is_described_as_before(tiny_scenario: Scenario) -> None:
    label, value = derived_quantities(tiny_scenario)[0]
    assert (label, value) == (
        "dock",
        f"(500, 500) m; farthest corner {math.hypot(500, 500):.0f} m away",
    )


def _result(doc: SolutionDocument) -> SimpleNamespace:
    assignment = np.full(len(doc.sensors), -1)
    for k, c in enumerate(doc.cluster_heads):
        assignment[list(c.members)] = k
    positions = np.array([[c.x, c.y] for c in doc.cluster_heads])
    clustering = Clustering(positions, assignment, "test")
    field = SimpleNamespace(sensors=doc.sensors)
    return SimpleNamespace(
        document=doc, scenario=doc.scenario, clustering=clustering, field=field, stages=()
    )


def test_the_run_summary_names_each_routes_dock(
    two_dock_document: SolutionDocument, capsys: pytest.CaptureFixture[str]
) -> None:
    print_run_summary(_result(two_dock_document))  # type: ignore[arg-type]
    out = capsys.readouterr().out
    assert "1000 x 1000 m, 2 docks, seed" in out
    assert "docks: 0: (200, 500), 1: (800, 500)" in out
    assert "UAVs per dock: dock 0: 1, dock 1: 1 (2 of 2 docks used)" in out
    assert "  UAV 0 (dock 0): CHs 0;" in out and "  UAV 1 (dock 1): CHs 1 2;" in out


def test_a_one_dock_run_summary_is_as_before(
    tiny_document: SolutionDocument, capsys: pytest.CaptureFixture[str]
) -> None:
    print_run_summary(_result(tiny_document))  # type: ignore[arg-type]
    out = capsys.readouterr().out
    assert "dock at (500, 500), seed" in out
    assert "per dock" not in out and "(dock " not in out
