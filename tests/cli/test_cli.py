"""The command line: sub-commands, one-line errors with a non-zero exit, never a traceback."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from milp_uav.cli import EXIT_INPUT, EXIT_OK, EXIT_VIOLATIONS, build_parser, main
from milp_uav.solution import SolutionDocument


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_every_subcommand_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert {"run", "check", "scenario"} <= set(commands)
    for name in commands:
        with pytest.raises(SystemExit) as stop:
            main([name, "--help"])
        assert stop.value.code == 0
        assert "usage: milp-uav" in capsys.readouterr().out


def test_scenario_prints_toml_and_derived_quantities(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["scenario", "--set", "uav.battery_mah=2500"], capsys)
    assert code == EXIT_OK
    assert "battery_mah = 2500.0" in out
    assert "collection time directly above a CH" in out and "4.2 s" in out
    code, out, _ = run_cli(["scenario", "--keys"], capsys)
    assert code == EXIT_OK and "uav.battery_voltage_v" in out


def test_check_valid_and_broken_documents(
    tiny_document: SolutionDocument, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tiny_document.write(tmp_path / "good.json")
    code, out, _ = run_cli(["check", str(good)], capsys)
    assert code == EXIT_OK and "valid" in out
    data = tiny_document.to_dict()
    data["scenario"]["mission"]["deadline_s"] = 20.0
    data["cluster_heads"][0]["members"].append(42)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code, out, _ = run_cli(["check", str(bad)], capsys)
    assert code == EXIT_VIOLATIONS
    assert (
        "[deadline] route 0 (UAV 0), stop 1 (CH 1): collection ends at 32.542 s, deadline 20 s"
        in out
    )
    assert "member sensor 42 does not exist" in out


@pytest.mark.parametrize(
    ("files", "args", "message"),
    [
        (
            {"s.toml": "[uav]\nspeed_mps = -1\n"},
            ["run", "--scenario", "s.toml"],
            "s.toml:2: uav.speed_mps: must be > 0, got -1",
        ),
        (
            {"s.toml": "[uav]\nwarp = 9\n"},
            ["scenario", "--scenario", "s.toml"],
            "unknown key 'uav.warp'",
        ),
        ({}, ["run", "--set", "altitude_m=0"], "uav.altitude_m: must be > 0"),
        ({}, ["run", "--set", "n_sensors=nan"], "field.n_sensors: expected an integer"),
        ({}, ["run", "--scenario", "missing.toml"], "missing.toml: no such scenario file"),
        ({"x.json": "{\n\n  oops\n}"}, ["check", "x.json"], "x.json:3: malformed JSON"),
        ({"x.json": "[]"}, ["check", "x.json"], "document: expected an object"),
    ],
)
def test_bad_input_gives_one_line_and_exit_2(
    files: dict[str, str],
    args: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    code, _, err = run_cli(args, capsys)
    assert code == EXIT_INPUT
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_console_script_is_installed() -> None:
    """The entry point works as a program (not only as a function)."""
    exe = shutil.which("milp-uav") or str(Path(sys.executable).with_name("milp-uav"))
    if not Path(exe).exists():
        pytest.skip("milp-uav console script not on PATH (package not installed)")
    proc = subprocess.run(
        [exe, "scenario", "--set", "speed_mps=-3"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == EXIT_INPUT
    assert proc.stderr.strip() == "milp-uav: error: --set: uav.speed_mps: must be > 0, got -3"


def _console_script() -> str:
    exe = shutil.which("milp-uav") or str(Path(sys.executable).with_name("milp-uav"))
    if not Path(exe).exists():
        pytest.skip("milp-uav console script not on PATH (package not installed)")
    return exe


@pytest.mark.solver
def test_a_closed_pipe_ends_quietly() -> None:
    """``milp-uav ... --verbose | head -1``: no traceback, not even from a solver's logger."""
    instance = Path(__file__).resolve().parents[2] / "instances" / "paper-default-12chs.json"
    args = ["route", "--instance", str(instance), "--router", "pyvrp", "--time-limit", "0.5"]
    proc = subprocess.Popen(
        [_console_script(), *args, "--verbose"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.readline()
    proc.stdout.close()  # as head does after its first line
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == EXIT_OK
    assert "Traceback" not in err and "Logging error" not in err


def test_usage_errors_are_one_line_without_the_usage_block(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = run_cli(["route", "--router", "tabu"], capsys)
    assert code == EXIT_INPUT and out == ""
    assert err == (
        "milp-uav: error: the following arguments are required: --instance "
        "(see 'milp-uav route --help')\n"
    )
