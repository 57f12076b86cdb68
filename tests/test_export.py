"""Export: an .lp baseline guards the P2 formulation; .mps read back by highspy solves alike."""

from __future__ import annotations

from pathlib import Path

import pytest
from lp_files import read_model_file
from tiny_instances import tiny_instance

from milp_uav.cli import main
from milp_uav.models.p2_assignment import build_p2_model
from milp_uav.solve import SolverOptions, export_model, solve

BASELINES = Path(__file__).parent / "baselines"


@pytest.mark.solver
def test_lp_baseline_of_a_tiny_p2_model(tmp_path: Path) -> None:
    """The exact rows of the strong model with cover rows; regenerate only on purpose.

    Models are compared, not text: the file and the baseline are read back by HiGHS, so a
    new layout of HiGHS's LP writer passes and a changed name, bound or coefficient fails.
    """
    model = build_p2_model(tiny_instance(), linking="strong", cover_rows=True, objective="count")
    path = export_model(model, tmp_path / "p2_tiny.lp")
    baseline = read_model_file(BASELINES / "p2_tiny.lp")
    assert baseline.differences(read_model_file(path)) == []
    assert len(baseline.rows) == 13 and len(baseline.columns) == 6  # the baseline was read


@pytest.mark.solver
def test_the_lp_comparison_ignores_layout_and_sees_the_model(tmp_path: Path) -> None:
    """Another writer's layout of the same model is the same; one changed number is not."""
    text = (BASELINES / "p2_tiny.lp").read_text()
    # the same model as another writer may lay it out: one term per line, terms reordered,
    # no empty sections, other spacing
    relaid = text.replace(
        " +1 assign(1_0) +1 assign(1_1) = +1", "\n  +1 assign(1_1)\n  + assign(1_0) = 1"
    )
    relaid = relaid.replace("gen\nsemi\n", "").replace(" <= +0", " <= 0")
    assert relaid != text
    (tmp_path / "relaid.lp").write_text(relaid)
    (tmp_path / "changed.lp").write_text(text.replace("-2 open_site(1)", "-3 open_site(1)"))
    baseline = read_model_file(BASELINES / "p2_tiny.lp")
    assert baseline.differences(read_model_file(tmp_path / "relaid.lp")) == []
    [difference] = baseline.differences(read_model_file(tmp_path / "changed.lp"))
    assert difference.startswith("row capacity(1):")


@pytest.mark.solver
@pytest.mark.parametrize("objective", ["count", "cost"])
def test_mps_read_back_by_highspy_gives_the_same_optimum(objective: str, tmp_path: Path) -> None:
    import highspy

    model = build_p2_model(tiny_instance(), objective=objective, max_sites=2)
    info = solve(model)
    path = export_model(model, tmp_path / "p2.mps")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(path))
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    assert h.getInfo().objective_function_value == pytest.approx(info.objective)


@pytest.mark.solver
def test_export_command_for_a_small_scenario(tmp_path: Path) -> None:
    import highspy

    out = tmp_path / "p2"
    code = main(
        [
            "export",
            "--problem",
            "p2",
            "--format",
            "mps",
            "--out",
            str(out),
            "--set",
            "n_sensors=30",
            "--set",
            "width_m=800",
            "--set",
            "height_m=800",
            "--set",
            "range_m=300",
            "--set",
            "capacity=8",
            "--grid-step",
            "200",
        ]
    )
    assert code == 0
    written = tmp_path / "p2.mps"
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(written))
    assert h.getNumCol() > 30 and h.getNumRow() > 30
    h.setOptionValue("time_limit", 30.0)
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    assert h.getInfo().objective_function_value >= 4  # ceil(30 / 8)


@pytest.mark.solver
def test_solves_with_changing_thread_counts() -> None:
    """HiGHS keeps its first thread count process-wide; the wrapper resets it on a change."""
    for threads in (1, 2, None, 1, None):
        model = build_p2_model(tiny_instance(), objective="count")
        info = solve(model, SolverOptions(threads=threads))
        assert info.proven_optimal and info.objective == 2
