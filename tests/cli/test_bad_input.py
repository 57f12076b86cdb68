"""The bad-input catalogue: each case gives a clear one-line message, never a traceback."""

from __future__ import annotations

import errno
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from milp_uav.cli import EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, main
from milp_uav.clustering.exact import (
    ExactClusteringOptions,
    assignment_instance,
    grid_sites,
    solve_assignment,
)
from milp_uav.errors import InputError
from milp_uav.field import generate_field
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing import route
from milp_uav.scenario import Scenario

INSTANCE = Path(__file__).resolve().parents[2] / "instances" / "paper-default-12chs.json"
SOLOMON = """TINY

VEHICLE
NUMBER     CAPACITY
  2         50

CUSTOMER
CUST NO.  XCOORD.   YCOORD.    DEMAND   READY TIME  DUE DATE   SERVICE   TIME

    0      40         50          0          0       1000          0
    1      45         68         10          0        900         10
    2      45.7       70.9       10          0        900         10
"""
NESTED_JSON = "[" * 100_000 + "]" * 100_000
HUGE_INT_JSON = '{"format": "milp-uav-solution",\n "version": ' + "9" * 5000 + "}"
BINARY = bytes(range(256)) * 4


def one_line_error(args: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def routing_instance(edit: Callable[[dict[str, Any]], Any]) -> str:
    """The committed 12-CH instance as JSON text, edited."""
    data = json.loads(INSTANCE.read_text())
    edit(data)
    return json.dumps(data)


def solomon_line(old: str, new: str) -> str:
    assert old in SOLOMON
    return SOLOMON.replace(old, new)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "--set", "n_sensors=0"], "field.n_sensors: must be >= 1"),
        (["run", "--set", "speed_mps=-30"], "uav.speed_mps: must be > 0"),
        (["run", "--set", "width_m=0"], "field.width_m: must be > 0"),
        (["run", "--set", "deadline_s=nan"], "mission.deadline_s: must be finite"),
        (["run", "--set", "battery_mah=inf"], "uav.battery_mah: must be finite"),
        (["run", "--set", "capacity=ten"], "cluster.capacity: expected an integer"),
        (["run", "--set", "colour=red"], "unknown key 'colour'"),
        (["gap", "--vary", "deadline_s=9:1"], "LO <= HI"),
        (["route", "--instance", "nowhere.txt"], "nowhere.txt: no such file"),
    ],
)
def test_cli_rejects_with_one_line(
    args: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert message in one_line_error(args, capsys)


@pytest.mark.solver
def test_unreachable_chs_are_reported_not_errors() -> None:
    sc = Scenario().replace(deadline_s=30.0)
    inst = uav_routing_instance(sc, np.array([[2600.0, 2500.0], [4900.0, 4900.0]]))
    sol = route(inst, "tabu", solution_limit=20)
    assert sol.routes == ((1,),)
    assert sol.info.details["unreachable"] == {
        "2": "deadline: cannot be reached in time"
    } or sol.info.details["unreachable"] == {2: "deadline: cannot be reached in time"}


@pytest.mark.solver
def test_time_limit_without_an_incumbent_is_reported() -> None:
    sc = Scenario().replace(
        n_sensors=800, width_m=3000.0, height_m=3000.0, capacity=40, range_m=400.0
    )
    field = generate_field(sc)
    inst = assignment_instance(sc, field, grid_sites(3000.0, 3000.0, 50.0))
    result = solve_assignment(inst, ExactClusteringOptions(time_limit_s=0.05))
    info = result.info
    assert info.termination in ("time_limit", "optimal")
    if not info.has_solution:
        assert info.objective is None and info.gap is None


def test_missing_highspy_gives_a_clear_message(monkeypatch: pytest.MonkeyPatch) -> None:
    from milp_uav import solve as solve_module

    monkeypatch.setitem(sys.modules, "highspy", None)
    with pytest.raises(InputError, match="HiGHS is not available"):
        solve_module._highspy()


def test_missing_ortools_gives_a_clear_message(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ortools.constraint_solver", None)
    inst = uav_routing_instance(Scenario(), np.array([[2600.0, 2500.0]]))
    with pytest.raises(InputError, match="OR-Tools"):
        route(inst, "tabu")


@pytest.mark.solver
def test_ctrl_c_during_a_solve_exits_cleanly_and_writes_nothing_half_done(tmp_path: Path) -> None:
    import shutil
    import signal
    import subprocess
    import time

    exe = shutil.which("milp-uav") or str(Path(sys.executable).with_name("milp-uav"))
    if not Path(exe).exists():
        pytest.skip("milp-uav console script not installed")
    out = tmp_path / "solution.json"
    proc = subprocess.Popen(
        [
            exe,
            "cluster",
            "--method",
            "milp",
            "--time-limit",
            "120",
            "--json",
            str(out),
            "--set",
            "n_sensors=900",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(12)
    proc.send_signal(signal.SIGINT)
    start = time.time()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert time.time() - start < 20
    assert "milp-uav: interrupted" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


# Each case: the files to create in the working folder (a name ending in / is a folder, in |
# a FIFO), the command, and what its one line on stderr must hold. Every case exits with
# status 2. (No case writes to a device: the old atomic write replaced /dev/null by a file.)
FILE = "previous contents\n"
CATALOGUE: list[tuple[dict[str, str | bytes], list[str], str]] = [
    # output paths, refused before any work
    (
        {"i.json": INSTANCE.read_text(), "out/": ""},
        ["route", "--instance", "i.json", "--json", "out"],
        "--json out: is a directory",
    ),
    ({"f.txt": FILE}, ["run", "--json", "f.txt/out.json"], "f.txt is a file, not a folder"),
    ({"f.txt": FILE}, ["cluster", "--plot", "f.txt/sub/map.png"], "f.txt is a file, not a folder"),
    ({"pipe|": ""}, ["instance", "--out", "pipe"], "--out pipe: not a regular file (a FIFO"),
    (
        {"i.json": INSTANCE.read_text()},
        ["route", "--instance", "i.json", "--json", "i.json"],
        "--json i.json: is also an input file",
    ),
    ({}, ["cluster", "--plot", "map.pngx"], "unknown image format '.pngx'"),
    ({"f.txt": FILE}, ["gap", "--out", "f.txt"], "--out f.txt: is a file, not a folder"),
    ({"f.txt": FILE}, ["figures", "--out", "f.txt/figs"], "f.txt is a file, not a folder"),
    ({"m.lp/": ""}, ["export", "--problem", "p2", "--out", "m.lp"], "--out m.lp: is a directory"),
    # absurd scenario values
    ({}, ["run", "--set", "n_sensors=1000000000000000000"], "field.n_sensors: must be <= 200,000"),
    ({}, ["scenario", "--set", "max_uavs=1000000000"], "mission.max_uavs: must be <= 10,000"),
    ({}, ["scenario", "--set", "width_m=1e400"], "field.width_m: must be finite, got inf"),
    ({}, ["scenario", "--set", "slot_s=1e-9"], "makes 2.4e+11 time slots; at most 10,000,000"),
    ({}, ["scenario", "--set", "n_sensors=" + "9" * 5000], "an integer of more than 4300 digits"),
    (
        {},
        ["scenario", "--set", "packets_per_ch=" + "9" * 4000],
        "data.packets_per_ch: must be <= 1,000,000,000,000, got an integer of 4000 digits",
    ),
    ({}, ["scenario", "--set", "seed=" + "9" * 30], "seed: expected a non-negative integer up to"),
    # absurd options
    (
        {},
        ["instance", "--out", "i.json", "--chs", "-1"],
        "argument --chs: must be between 1 and 10,000, got '-1'",
    ),
    (
        {},
        ["explain", "--problem", "p2", "--grid-step", "1e-3"],
        "--grid-step 0.001: about 2.5e+13 candidate sites",
    ),
    ({}, ["explain", "--problem", "p2", "--grid-step", "15"], "sensor-site pairs within d_th"),
    (
        {},
        ["explain", "--problem", "p2", "--no-solve", "--grid-step", "1e20"],
        "sensors have no candidate site within d_th = 600 m; give a step of at most 848.5 m",
    ),
    (
        {},
        ["export", "--problem", "p2", "--grid-step", "3000", "--out", "m.lp"],
        "sensors have no candidate site within d_th",
    ),
    (
        {},
        ["export", "--problem", "p2", "--objective", "served", "--out", "m.lp"],
        "--objective 'served': P2 exports with one of count, cost, weighted",
    ),
    ({}, ["export", "--problem", "p2", "--out", "m.txt"], "give --format lp|mps"),
    ({}, ["run", "--time-limit", "nan"], "argument --time-limit: must be a positive number"),
    ({}, ["run", "--time-limit", "-1"], "argument --time-limit: must be a positive number"),
    ({}, ["run", "--time-limit", "1e400"], "argument --time-limit: must be a positive number"),
    ({}, ["route", "--instance", "x.json", "--time-limit", "1e300"], "must be at most 1e+07 s"),
    ({}, ["cluster", "--threads", "0"], "argument --threads: must be between 1 and 1,024"),
    ({}, ["cluster", "--method", "hca", "--linkage", "nope"], "argument --linkage: invalid choice"),
    ({}, ["gap", "--jobs", "0"], "argument --jobs: must be between 1 and 128"),
    ({}, ["gap", "--jobs", "1000000"], "argument --jobs: must be between 1 and 128"),
    ({}, ["gap", "--seeds", "0"], "argument --seeds: must be between 1"),
    ({}, ["gap", "--chs", "5,0"], "argument --chs: in '5,0': must be between 1"),
    ({}, ["gap", "--time-limits", "5,nan"], "argument --time-limits: in '5,nan'"),
    ({}, ["figures", "--fig", "7"], "argument --fig: expected all or figure numbers 1-6"),
    ({}, ["figures", "--scenarios", "-5"], "argument --scenarios: must be between 1"),
    (
        {"s.txt": SOLOMON},
        ["route", "--instance", "s.txt", "--customers", "0"],
        "argument --customers: must be between 1",
    ),
    (
        {"s.txt": SOLOMON},
        ["route", "--instance", "s.txt", "--customers", "5"],
        "asked for 5 customers, the file has 2",
    ),
    ({}, ["run", "--router", "nope"], "argument --router: invalid choice: 'nope'"),
    ({}, ["export", "--out", "m.lp"], "the following arguments are required: --problem"),
    ({}, ["nope"], "argument COMMAND: invalid choice: 'nope'"),
    # hostile scenario files
    (
        {"s.toml": "a = " + "[" * 5000 + "]" * 5000},
        ["scenario", "--scenario", "s.toml"],
        "s.toml: malformed TOML: nested too deeply",
    ),
    (
        {"s.toml": "[field]\nn_sensors = " + "9" * 5000},
        ["scenario", "--scenario", "s.toml"],
        "s.toml:2: malformed TOML: an integer of more than 4300 digits",
    ),
    (
        {"s.toml": "[field]\nwidth_m = 1e999\n"},
        ["run", "--scenario", "s.toml"],
        "s.toml:2: field.width_m: must be finite",
    ),
    (
        {"s.toml": "[field]\nwidth_m = " + "9" * 400 + "\n"},
        ["run", "--scenario", "s.toml"],
        "s.toml:2: field.width_m: must be finite, got an integer of 400 digits",
    ),
    ({"s.toml": BINARY}, ["run", "--scenario", "s.toml"], "s.toml:2: not a UTF-8 text file"),
    ({"s.toml": ""}, ["run", "--scenario", "s.toml"], "s.toml: empty file"),
    ({"dir.toml/": ""}, ["run", "--scenario", "dir.toml"], "dir.toml: is a directory"),
    # hostile solution documents
    ({"d.json": NESTED_JSON}, ["check", "d.json"], "d.json: malformed JSON: nested too deeply"),
    (
        {"d.json": HUGE_INT_JSON},
        ["check", "d.json"],
        "d.json:2: malformed JSON: an integer of more than 4300 digits",
    ),
    ({"d.json": BINARY}, ["check", "d.json"], "d.json:2: not a UTF-8 text file"),
    ({"d.json": ""}, ["check", "d.json"], "d.json: empty file"),
    ({}, ["check", os.devnull], "not a regular file"),
    # hostile routing-instance files
    ({"i.json": NESTED_JSON}, ["route", "--instance", "i.json"], "i.json: malformed JSON: nested"),
    ({"i.json": HUGE_INT_JSON}, ["route", "--instance", "i.json"], "more than 4300 digits"),
    ({"i.json": BINARY}, ["route", "--instance", "i.json"], "i.json:2: not a UTF-8 text file"),
    ({"i.json": " \n"}, ["route", "--instance", "i.json"], "i.json: empty file"),
    ({"i.json": "[1, 2]"}, ["route", "--instance", "i.json"], "i.json: expected a JSON object"),
    # routing-instance values
    (
        {"i.json": routing_instance(lambda d: d["service"].__setitem__(3, -5.0))},
        ["route", "--instance", "i.json"],
        "i.json: service[3]: must be non-negative, got -5",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(capacity=-1))},
        ["route", "--instance", "i.json"],
        "i.json: capacity: must be > 0, got -1",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(capacity=1e999))},
        ["route", "--instance", "i.json"],
        "i.json: capacity: must be finite",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(horizon=0))},
        ["route", "--instance", "i.json"],
        "i.json: horizon: must be > 0, got 0",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(version=99))},
        ["route", "--instance", "i.json"],
        "i.json: version: 99 is newer than this milp-uav reads",
    ),
    (
        {"i.json": routing_instance(lambda d: d.pop("version"))},
        ["route", "--instance", "i.json"],
        "i.json: missing keys version",
    ),
    (
        {"i.json": routing_instance(lambda d: d["cost"][1].__setitem__(2, float("nan")))},
        ["route", "--instance", "i.json"],
        "i.json: cost[1, 2]: must be finite, got nan",
    ),
    (
        {"i.json": routing_instance(lambda d: d["travel_time"][4].__setitem__(0, -1.0))},
        ["route", "--instance", "i.json"],
        "i.json: travel_time[4, 0]: must be non-negative",
    ),
    (
        {"i.json": routing_instance(lambda d: d["resource"].pop())},
        ["route", "--instance", "i.json"],
        "i.json: resource: expected a 13 x 13 matrix of numbers",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(ready=d["ready"][:5]))},
        ["route", "--instance", "i.json"],
        "i.json: ready: expected one number per node (13)",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(labels=[-1, 4]))},
        ["route", "--instance", "i.json"],
        "i.json: labels: needs one entry per node (13), has 2",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(coordinates=[[0.0, 1.0]]))},
        ["route", "--instance", "i.json"],
        "i.json: coordinates: expected a 13 x 2 matrix",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(horizn=3))},
        ["route", "--instance", "i.json"],
        "i.json: unknown key 'horizn' (did you mean 'horizon'?)",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(max_vehicles=10**9))},
        ["route", "--instance", "i.json"],
        "i.json: max_vehicles: expected null or an integer",
    ),
    (
        {"i.json": routing_instance(lambda d: d.update(fixed_vehicle_cost=-2))},
        ["route", "--instance", "i.json"],
        "i.json: fixed_vehicle_cost: must be non-negative",
    ),
    # hostile and malformed Solomon files
    ({"s.txt": BINARY}, ["route", "--instance", "s.txt"], "s.txt:2: not a UTF-8 text file"),
    ({"s.txt": ""}, ["route", "--instance", "s.txt"], "s.txt: empty file"),
    (
        {"s.txt": solomon_line("45.7", "1e999")},
        ["route", "--instance", "s.txt"],
        "s.txt:12: must be finite, got '1e999'",
    ),
    (
        {"s.txt": solomon_line("45.7", "9" * 5000)},
        ["route", "--instance", "s.txt"],
        "s.txt:12: must be finite",
    ),
    (
        {"s.txt": solomon_line("    2      45.7", "    7      45.7")},
        ["route", "--instance", "s.txt"],
        "s.txt:12: customer number 7 where 2 was expected",
    ),
    (
        {"s.txt": solomon_line("  2         50", "  2         -50")},
        ["route", "--instance", "s.txt"],
        "s.txt:5: the capacity must be > 0, got -50",
    ),
    (
        {"s.txt": solomon_line("  2         50", "  2         0")},
        ["route", "--instance", "s.txt"],
        "s.txt:5: the capacity must be > 0",
    ),
]


@pytest.mark.parametrize(
    ("files", "args", "message"),
    CATALOGUE,
    ids=[f"{' '.join(a)[:50]}" for _, a, _ in CATALOGUE],
)
def test_catalogue_one_line_and_exit_2(
    files: dict[str, str | bytes],
    args: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Every case of the README's catalogue: exit status 2 and one line, no traceback."""
    monkeypatch.chdir(tmp_path)
    for name, content in files.items():
        path = tmp_path / name
        if name.endswith("/"):
            path.mkdir()
        elif name.endswith("|"):
            os.mkfifo(tmp_path / name[:-1])
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    code = main(args)
    err = capsys.readouterr().err
    assert code == EXIT_INPUT, err
    assert err.startswith("milp-uav: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert message in err
    for name, content in files.items():  # no input is ever changed or replaced
        if name.endswith("|"):
            assert (tmp_path / name[:-1]).is_fifo()
        elif not name.endswith("/") and isinstance(content, str):
            assert (tmp_path / name).read_text() == content


def test_a_read_only_output_folder_is_refused_before_solving(
    read_only_dir: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from milp_uav import routing

    monkeypatch.setattr(routing, "route", lambda *a, **k: pytest.fail("solved anyway"))
    out = read_only_dir / "solution.json"
    err = one_line_error(["route", "--instance", str(INSTANCE), "--json", str(out)], capsys)
    assert "cannot write in" in err


def test_bad_output_paths_are_refused_before_any_solving(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from milp_uav import pipeline, routing

    monkeypatch.setattr(routing, "route", lambda *a, **k: pytest.fail("solved anyway"))
    monkeypatch.setattr(pipeline, "run_pipeline", lambda *a, **k: pytest.fail("solved anyway"))
    (tmp_path / "taken").mkdir()
    one_line_error(["route", "--instance", str(INSTANCE), "--json", str(tmp_path)], capsys)
    one_line_error(["run", "--plot", str(tmp_path / "taken")], capsys)
    one_line_error(["run", "--json", str(tmp_path), "--set", "n_sensors=100"], capsys)


@pytest.mark.solver
def test_a_full_disk_at_the_end_is_one_line_and_keeps_the_previous_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "solution.json"
    out.write_text("previous\n")

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    args = ["route", "--instance", str(INSTANCE), "--router", "greedy", "--json", str(out)]
    err = one_line_error(args, capsys)
    assert "No space left on device; the previous file is kept" in err
    assert out.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["solution.json"]


def test_solomon_coordinates_with_decimals_are_read_as_numbers(tmp_path: Path) -> None:
    from milp_uav.problems.solomon import read_solomon

    path = tmp_path / "s.txt"
    path.write_text(SOLOMON)
    inst = read_solomon(path)
    assert inst.coordinates is not None
    assert inst.coordinates[2].tolist() == [45.7, 70.9]
    # distance 1 -> 2 truncated to one decimal: sqrt(0.7^2 + 2.9^2) = 2.983... -> 2.9
    assert inst.travel_time[1, 2] == 2.9
    assert inst.capacity == 50.0 and inst.details["vehicles_in_file"] == 2


@pytest.mark.data
def test_the_solomon_reader_agrees_with_vrplib_on_every_file(data_dir: Path) -> None:
    """An independent reader (vrplib) gives the same numbers on the published files."""
    import vrplib

    from milp_uav.problems.solomon import read_solomon

    files = sorted((data_dir / "solomon").glob("*.txt"))
    assert len(files) >= 50
    for path in files:
        ours = read_solomon(path)
        theirs = vrplib.read_instance(str(path), instance_format="solomon")
        assert ours.coordinates is not None
        assert np.array_equal(ours.coordinates, theirs["node_coord"]), path.name
        assert np.array_equal(ours.resource[0], theirs["demand"]), path.name
        assert np.array_equal(ours.ready, theirs["time_window"][:, 0]), path.name
        assert np.array_equal(ours.due, theirs["time_window"][:, 1]), path.name
        assert np.array_equal(ours.service, theirs["service_time"]), path.name
        assert ours.capacity == theirs["capacity"], path.name


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (BINARY, "p.txt:2: not a UTF-8 text file"),
        (b"", "p.txt: empty file"),
        (b"1 713\n2 1 " + b"9" * 5000 + b"\n1 0 0 5\n2 1 1 5\n", "p.txt:2: expected integers"),
        (b"1 713\n2 1 120\n1 0 1e999 5\n2 1 1 5\n", "p.txt:3: must be finite numbers"),
        (b"1 713\n2 1 120\n1 0 0 -5\n2 1 1 5\n", "p.txt:3: the demand must be non-negative"),
        (b"1 713\n2 1 0\n1 0 0 5\n2 1 1 5\n", "p.txt:2: the capacity Q must be > 0"),
    ],
)
def test_hostile_pmedcap_files(data: bytes, message: str, tmp_path: Path) -> None:
    from milp_uav.errors import InstanceError
    from milp_uav.problems.pmedcap import read_pmedcap

    path = tmp_path / "p.txt"
    path.write_bytes(data)
    with pytest.raises(InstanceError, match=message) as err:
        read_pmedcap(path)
    assert len(str(err.value)) < 200 and "\n" not in str(err.value)


def test_an_internal_error_is_one_line_with_its_own_exit_status(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from milp_uav import report

    def broken(scenario: Scenario) -> list[tuple[str, str]]:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(report, "derived_quantities", broken)
    monkeypatch.delenv("MILP_UAV_DEBUG", raising=False)
    assert main(["scenario"]) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("milp-uav: internal error: ZeroDivisionError: float division by zero")
    assert "please report it" in err and "milp-uav --version" in err and "--debug" in err
    assert main(["--debug", "scenario"]) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("milp-uav: internal")
    monkeypatch.setenv("MILP_UAV_DEBUG", "1")
    assert main(["scenario"]) == EXIT_INTERNAL
    assert "Traceback" in capsys.readouterr().err


def test_ctrl_c_anywhere_exits_130_with_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from milp_uav import report

    def interrupted(scenario: Scenario) -> list[tuple[str, str]]:
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "derived_quantities", interrupted)
    assert main(["scenario"]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "milp-uav: interrupted\n"


@pytest.mark.solver
def test_verbose_lets_the_solver_log_through_and_nothing_comes_without_it(
    capfd: pytest.CaptureFixture[str],
) -> None:
    args = ["route", "--instance", str(INSTANCE), "--router", "sp", "--time-limit", "30"]
    assert main(args) == 0
    quiet = capfd.readouterr().out
    assert main([*args, "--verbose"]) == 0
    loud = capfd.readouterr().out
    assert "HiGHS" in loud and len(loud.splitlines()) > len(quiet.splitlines()) + 5
    assert "HiGHS" not in quiet
    assert all(line.startswith(("paper-default", "  ")) for line in quiet.splitlines()), quiet


def test_a_window_that_closes_before_it_opens_is_an_unservable_customer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Not bad input: the customer is left unserved, with the reason, and the rest is routed."""
    path = tmp_path / "i.json"
    path.write_text(
        routing_instance(lambda d: (d["ready"].__setitem__(2, 90.0), d["due"].__setitem__(2, 10.0)))
    )
    out_json = tmp_path / "out.json"
    assert main(["route", "--instance", str(path), "--router", "sp", "--json", str(out_json)]) == 0
    result = json.loads(out_json.read_text())
    served = {j for r in result["routes"] for j in r}
    assert 2 not in served and len(served) == 11
