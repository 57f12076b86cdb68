"""The gap definition and the gap study on tiny instances."""

from __future__ import annotations

from pathlib import Path

import pytest

from milp_uav.cli import main
from milp_uav.errors import InputError, ScenarioError
from milp_uav.experiments.gaps import (
    GapConfig,
    gap_worker,
    generated_instances,
    parse_vary,
)
from milp_uav.objective import LexReference, lexicographic_gap
from milp_uav.scenario import Scenario

REF = LexReference(
    served=10, vehicles=3, energy=100.0, served_bound=10, vehicles_bound=3, energy_bound=100.0
)


def test_gap_is_read_level_by_level() -> None:
    assert lexicographic_gap(10, 3, 100.0, REF).level == "optimal"
    g = lexicographic_gap(10, 3, 125.0, REF)
    assert (g.level, g.energy_gap, g.proven) == ("energy", pytest.approx(0.2), True)
    g = lexicographic_gap(10, 5, 90.0, REF)  # less energy but more UAVs: worse, by 2 UAVs
    assert (g.level, g.excess_vehicles, g.energy_gap) == ("vehicles", 2, None)
    g = lexicographic_gap(8, 2, 50.0, REF)
    assert (g.level, g.served_short) == ("served", 2)


def test_gap_to_an_unproven_bound_says_so() -> None:
    ref = LexReference(10, 4, 120.0, 10, 3, None)
    g = lexicographic_gap(10, 4, 130.0, ref)
    assert g.level == "vehicles" and g.excess_vehicles == 1 and g.proven
    g = lexicographic_gap(10, 3, 130.0, LexReference(10, 3, 120.0, 10, None, None))
    assert g.level == "energy" and not g.proven


def test_vary_and_sizes_are_validated() -> None:
    assert parse_vary(["battery_mah=1000:2000"]) == {"battery_mah": (1000.0, 2000.0)}
    with pytest.raises(InputError, match="LO <= HI"):
        parse_vary(["battery_mah=2000:1000"])
    with pytest.raises(InputError, match="KEY=LO:HI"):
        parse_vary(["battery_mah=1:x"])
    with pytest.raises(ScenarioError, match="unknown key"):
        generated_instances(Scenario(), [5], 1, {"batery_mah": (1.0, 2.0)})
    with pytest.raises(InputError, match="--methods"):
        GapConfig(methods=("tabu", "ant-colony"))


@pytest.mark.solver
def test_worker_compares_every_heuristic_with_a_proven_reference() -> None:
    small = Scenario().replace(n_sensors=300, capacity=30)
    [payload] = generated_instances(small, [7], 1, {"deadline_s": (90.0, 120.0)})
    config = GapConfig(methods=("tabu", "gls"), time_limits_s=(0.5,), exact_time_limit_s=30.0)
    from dataclasses import asdict

    result = gap_worker({"instance": payload, "config": asdict(config)})
    rows = result["rows"]
    assert [r["method"] for r in rows] == ["tabu", "gls"]
    for r in rows:
        assert r["ref_proven"] and r["feasible"]
        assert r["chs"] == 7
        assert r["level"] in ("optimal", "energy", "vehicles", "served")
        assert r["uavs"] >= r["ref_uavs_bound"]
        if r["level"] == "optimal":
            assert r["energy_kj"] == pytest.approx(r["ref_energy_kj"], rel=1e-6)
    assert 90.0 <= float(rows[0]["params"].split("=")[1]) <= 120.0


@pytest.mark.solver
def test_gap_command_writes_table_csv_plot_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [
        "gap",
        "--set",
        "n_sensors=300",
        "--set",
        "capacity=30",
        "--chs",
        "4,6",
        "--seeds",
        "1",
        "--methods",
        "tabu,gls",
        "--time-limits",
        "0.3",
        "--exact-time-limit",
        "20",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "2 instances run, 0 taken from the cache" in out
    assert (tmp_path / "gaps.csv").read_text().count("\n") == 1 + 2 * 2
    assert (tmp_path / "gaps.png").stat().st_size > 5000
    assert main(args) == 0
    assert "0 instances run, 2 taken from the cache" in capsys.readouterr().out


def test_summary_groups_by_the_size_asked_for_and_shows_what_the_fields_had() -> None:
    from milp_uav.experiments.gaps import summary_rows

    def row(chs: int, seed: int, level: str, gap: float | None) -> dict[str, object]:
        return {
            "size": 48,
            "chs": chs,
            "seed": seed,
            "method": "tabu",
            "budget_s": 1.0,
            "runtime_s": 0.5,
            "level": level,
            "served_short": 0,
            "excess_uavs": 1 if level == "vehicles" else 0,
            "energy_gap": gap,
            "ref_proven": True,
        }

    [summary] = summary_rows([row(42, 0, "optimal", 0.0), row(46, 1, "vehicles", None)])
    assert (summary["size"], summary["chs"], summary["instances"]) == (48, "42-46", 2)
    assert summary["optimal"] == 1 and summary["mean_excess_uavs"] == 0.5
