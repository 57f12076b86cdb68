"""The map of a plan: every dock drawn, each route from its own dock."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from milp_uav.plots import _pyplot, draw_solution, plot_solution
from milp_uav.solution import SolutionDocument


def test_every_dock_is_drawn_and_numbered_and_routes_leave_from_their_own(
    two_dock_document: SolutionDocument,
) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots()
    try:
        draw_solution(ax, two_dock_document)
        lines = [np.asarray(line.get_xydata()) for line in ax.get_lines()]
        assert [(tuple(p[0]), tuple(p[-1])) for p in lines] == [
            ((200.0, 500.0), (200.0, 500.0)),
            ((800.0, 500.0), (800.0, 500.0)),
        ]
        stars = next(c for c in ax.collections if c.get_label() == "docks (2)")
        assert np.asarray(stars.get_offsets()).tolist() == [[200.0, 500.0], [800.0, 500.0]]
        assert sorted(t.get_text() for t in ax.texts) == ["0", "1"]
    finally:
        plt.close(fig)


def test_one_dock_is_drawn_as_before(tiny_document: SolutionDocument, tmp_path: Path) -> None:
    """One dock: one star labelled 'dock', no numbers; the file is written."""
    plt = _pyplot()
    fig, ax = plt.subplots()
    try:
        draw_solution(ax, tiny_document)
        assert [c.get_label() for c in ax.collections if "dock" in str(c.get_label())] == ["dock"]
        assert len(ax.texts) == 0
    finally:
        plt.close(fig)
    assert plot_solution(tiny_document, tmp_path / "map.png").stat().st_size > 0
