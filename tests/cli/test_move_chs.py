"""``--move-chs`` on ``milp-uav cluster`` and ``milp-uav run``: every method, bad values."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from milp_uav.cli import EXIT_INPUT, EXIT_OK, main
from milp_uav.clustering import CLUSTERING_METHODS

pytestmark = pytest.mark.solver
SMALL = ["--set", "n_sensors=80", "--set", "width_m=2500", "--set", "height_m=2500"]
SMALL += ["--set", "deadline_s=60"]


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("method", CLUSTERING_METHODS)
@pytest.mark.parametrize("move", ["dock", "routes", "dock+routes"])
def test_cluster_moves_the_sites_of_every_method(
    method: str, move: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_file = tmp_path / "c.json"
    args = ["cluster", "--method", method, "--move-chs", move, *SMALL, "--json", str(out_file)]
    if method == "milp":
        args += ["--time-limit", "3"]
    if move != "dock":
        args += ["--move-budget", "20"]
    code, out, err = _cli(args, capsys)
    assert code == EXIT_OK, err
    record = json.loads(out_file.read_text())["solver"]["clustering"]["details"]
    if move == "dock":
        assert record["moved_chs"] == "dock"
    else:  # the loop keeps its start's sites when no round improves the plan
        kept = "dock" if move == "dock+routes" else "none"
        assert record["moved_chs"] in (move, kept, "regrouped")
        assert "routes (exact) before the move:" in out
    shown = f"CH sites moved ({record['moved_chs']})" in out
    assert shown == (record["moved_chs"] != "none")
    code, out, err = _cli(["check", str(out_file)], capsys)
    assert code == EXIT_OK, out + err


def test_run_with_the_loop_prints_its_rounds_and_passes_the_check(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = tmp_path / "plan.json"
    args = ["run", "--clustering", "algo1-short", "--router", "exact", "--move-chs", "routes"]
    code, out, err = _cli([*args, *SMALL, "--json", str(doc)], capsys)
    assert code == EXIT_OK, err
    assert "round 0:" in out and "round 1:" in out
    assert "independent check: valid" in out
    rounds = json.loads(doc.read_text())["solver"]["routing"]["details"]["improvement_history"]
    assert rounds[0]["round"] == 0 and isinstance(rounds[-1]["improved"], bool)
    code, out, err = _cli(["check", str(doc)], capsys)
    assert code == EXIT_OK, out + err


def test_cluster_moves_the_sites_from_several_docks_dock_by_dock(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """With two docks, ``cluster --move-chs routes`` routes from both, runs the loop dock
    by dock and writes a clustering that is no worse for the routes and passes the check."""
    out_file = tmp_path / "c.json"
    sets = ["n_sensors=60", "width_m=3000", "height_m=1500", "capacity=20", "range_m=300"]
    sets += ["deadline_s=60", "mission_time_s=120", "field.docks=[[500, 750], [2500, 750]]"]
    args = ["cluster", "--method", "algo1", "--move-chs", "routes", "--move-budget", "20"]
    args += [a for s in sets for a in ("--set", s)] + ["--json", str(out_file)]
    code, out, err = _cli(args, capsys)
    assert code == EXIT_OK, err
    line = next(x for x in out.splitlines() if x.startswith("routes (exact) from 2 docks"))
    before, after = (part.split(":")[1].split(",") for part in line.split("; after"))
    # the loop may regroup the members (fewer CHs for the same sensors: seen once under
    # load, 23 CHs before and 20 after), so what holds is that every CH written is served
    written = json.loads(out_file.read_text())
    assert int(after[0].split()[0]) == len(written["cluster_heads"])
    assert int(after[1].split()[0]) <= int(before[1].split()[0])  # no more UAVs
    code, out, err = _cli(["check", str(out_file)], capsys)
    assert code == EXIT_OK, out + err


def test_run_without_the_option_is_unchanged(capsys: pytest.CaptureFixture[str]) -> None:
    code, plain, _ = _cli(["run", "--paper", *SMALL], capsys)
    code_none, none, _ = _cli(["run", "--paper", "--move-chs", "none", *SMALL], capsys)
    assert code == code_none == EXIT_OK
    drop_times = [line for line in plain.splitlines() if " s" not in line]
    assert drop_times == [line for line in none.splitlines() if " s" not in line]
    assert "CH sites moved" not in plain


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "--move-chs", "sideways"], "invalid choice: 'sideways'"),
        (["cluster", "--move-chs", "up"], "invalid choice: 'up'"),
        (["run", "--move-chs", "routes", "--move-rounds", "-1"], "--move-rounds"),
        (["run", "--move-chs", "routes", "--move-budget", "0"], "--move-budget"),
        (["run", "--paper", "--move-rounds", "2"], "applies to --move-chs routes or dock+routes"),
        (
            ["cluster", "--move-chs", "dock", "--move-budget", "5"],
            "applies to --move-chs routes or dock+routes",
        ),
        (
            ["run", "--paper", "--move-chs", "routes", "--set", "uav.hover_radius_m=50"],
            "hover points directly above",
        ),
        (["cluster", "--move-chs", "routes", "--move-router", "nope"], "invalid choice: 'nope'"),
    ],
)
def test_bad_move_options_give_one_line_and_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _cli(args, capsys)
    assert code == EXIT_INPUT
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
