"""Every sub-command prints only what milp-uav says: no dependency's log, banner or warning.

Each command runs as a user runs it, in a fresh process with Python's default warning
filters, plus one: deprecation warnings raised at milp-uav's own calls are shown (they
are hidden by default, and become errors or changed behaviour in a later release of the
dependency). Then stderr must be empty and stdout free of what Pyomo, HiGHS, OR-Tools,
PyVRP, cvxpy/Clarabel, Dask or matplotlib print when they are let through.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from noise import NOISE

pytestmark = pytest.mark.solver

# milp-uav's main() in a fresh interpreter, showing deprecations raised at its own calls
DRIVER = """
import sys, warnings
for kind in (DeprecationWarning, PendingDeprecationWarning):
    warnings.filterwarnings("always", category=kind, module=r"milp_uav(\\.|$)")
from milp_uav.cli import main
sys.exit(main(sys.argv[1:]))
"""

TINY = [
    *("--set", "n_sensors=60", "--set", "width_m=1000", "--set", "height_m=1000"),
    *("--set", "capacity=15", "--set", "range_m=300"),
]
SMALL = [*("--set", "n_sensors=150", "--set", "width_m=2000", "--set", "height_m=2000")]
SMALL += ["--set", "capacity=25"]


def run_quietly(args: list[str], cwd: Path, preamble: str = "") -> subprocess.CompletedProcess[str]:
    """Run ``milp-uav ARGS`` (after ``preamble``); fail unless it succeeds, quietly."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONWARNINGS", "PYTHONDEVMODE")}
    proc = subprocess.run(
        [sys.executable, "-c", preamble + DRIVER, *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", proc.stderr
    noise = [line for line in proc.stdout.splitlines() if NOISE.search(line)]
    assert noise == [], noise
    assert proc.stdout.strip(), "the command printed nothing at all"
    return proc


@pytest.mark.parametrize(
    "line",
    [
        "WARNING: DEPRECATED: The `slack_form` and `mixed_form` parameters are",  # Pyomo 6.11
        "Running HiGHS 1.16.0 (git hash: f3f113d): Copyright (c) 2026 under MIT licence terms",
        "Coefficient ranges:",
        "(CVXPY) Dec 15 09:02:25 PM: Encountered unexpected exception importing solver GLOP:",
        "I0000 00:00:1734301345.123 12345 search.cc:285] Start search (memory used = 12 MB)",
        "PyVRP v0.14.1",
        "/x/site-packages/matplotlib/_mathtext.py:45: PyparsingDeprecationWarning: 'enablePackrat'",
    ],
)
def test_noise_is_recognised(line: str) -> None:
    assert NOISE.search(line)


@pytest.mark.parametrize(
    "line",
    [
        "routing: highs-arc: time_limit, objective 61368.7, gap 50%, 20.55 s",
        "  gap open at the 'vehicles' level",
        "milp: 7 CHs, largest cluster 25 sensors (F = 25), largest sensor-CH distance 600.0 m",
        "independent check: valid",
    ],
)
def test_what_milp_uav_says_is_not_noise(line: str) -> None:
    assert not NOISE.search(line)


def test_a_deprecation_at_milp_uavs_own_call_is_seen(tmp_path: Path) -> None:
    """Hidden by Python's default filters, shown (and failing) here."""
    preamble = """
import warnings
import milp_uav.scenario as scenario
source = "def to_toml(self):\\n    warnings.warn('old API', DeprecationWarning)\\n"
source += "    return old(self)"
space = {"__name__": "milp_uav.scenario", "warnings": warnings, "old": scenario.Scenario.to_toml}
exec(source, space)
scenario.Scenario.to_toml = space["to_toml"]
"""
    plain = subprocess.run(
        [sys.executable, "-c", preamble + "from milp_uav.cli import main\nmain(['scenario'])"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert plain.returncode == 0 and plain.stderr == ""  # what a user would see: nothing
    with pytest.raises(AssertionError, match="old API"):
        run_quietly(["scenario"], tmp_path, preamble)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the tiny scenario's routing instance, written by ``instance``."""
    path = tmp_path_factory.mktemp("quiet")
    run_quietly(["instance", *TINY, "--out", "tiny.json"], path)
    return path


def test_run_on_the_default_scenario_then_check(tmp_path: Path) -> None:
    run_quietly(["run", "--budget", "20", "--json", "solution.json", "--plot", "map.png"], tmp_path)
    proc = run_quietly(["check", "solution.json"], tmp_path)
    assert "valid" in proc.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["run", *SMALL, "--router", "cg", "--time-limit", "10"],
        ["run", *TINY, "--router", "milp", "--time-limit", "10"],
        ["run", *TINY, "--router", "pyvrp", "--time-limit", "1"],
        ["run", *TINY, "--router", "gls", "--clustering", "kmeans", "--time-limit", "1"],
    ],
    ids=["cg-small", "milp-tiny", "pyvrp-tiny", "kmeans-gls-tiny"],
)
def test_run(args: list[str], tmp_path: Path) -> None:
    if "pyvrp" in args:
        pytest.importorskip("pyvrp")
    run_quietly(args, tmp_path)


@pytest.mark.parametrize("router", ["milp", "sp", "cg", "sa", "pyvrp"])
def test_route(router: str, workdir: Path) -> None:
    if router == "pyvrp":
        pytest.importorskip("pyvrp")
    args = ["route", "--instance", "tiny.json", "--router", router, "--time-limit", "5"]
    run_quietly(args, workdir)


@pytest.mark.data
def test_route_a_solomon_instance(data_dir: Path, tmp_path: Path) -> None:
    path = data_dir / "solomon" / "C101.txt"
    if not path.exists():
        pytest.skip(f"{path} not found")
    args = ["route", "--instance", str(path), "--customers", "10", "--router", "sp"]
    run_quietly([*args, "--json", "c101.json"], tmp_path)


@pytest.mark.parametrize(
    "args",
    [
        ["--method", "milp", "--time-limit", "10"],
        ["--method", "algo1", "--relocation", "stepwise", "--plot", "clusters.png"],
        ["--method", "hca"],
    ],
    ids=["milp", "algo1-stepwise", "hca"],
)
def test_cluster(args: list[str], tmp_path: Path) -> None:
    run_quietly(["cluster", *TINY, *args], tmp_path)


@pytest.mark.parametrize(
    "args",
    [
        ["export", "--problem", "p2", "--out", "p2.lp"],
        ["export", "--problem", "p4", "--out", "p4.mps"],
        ["explain", "--problem", "p2", "--grid-step", "250"],
        ["explain", "--problem", "p4", "--chs", "4"],
        ["scenario"],
    ],
    ids=["export-p2", "export-p4", "explain-p2", "explain-p4", "scenario"],
)
def test_models_and_scenario(args: list[str], tmp_path: Path) -> None:
    run_quietly([*args[:1], *TINY, *args[1:]], tmp_path)


def test_scenario_keys(tmp_path: Path) -> None:
    run_quietly(["scenario", "--keys"], tmp_path)


GAP = ["gap", *TINY, "--chs", "3", "--seeds", "1", "--time-limits", "0.2"]
GAP += ["--exact-time-limit", "10"]


def test_gap(tmp_path: Path) -> None:
    methods = "tabu,pyvrp" if _has("pyvrp") else "tabu"
    run_quietly([*GAP, "--methods", methods, "--out", "gap"], tmp_path)


def test_figures(tmp_path: Path) -> None:
    args = ["figures", *TINY, "--fig", "2", "--scenarios", "1", "--heuristic-time", "0.2"]
    run_quietly([*args, "--exact-time", "5", "--milp-time", "2", "--out", "fig"], tmp_path)


@pytest.fixture
def dask_scheduler() -> Iterator[str]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler_address


def test_gap_on_a_dask_cluster(dask_scheduler: str, tmp_path: Path) -> None:
    args = [*GAP, "--methods", "tabu", "--out", "gap", "--scheduler", dask_scheduler]
    run_quietly(args, tmp_path)


def test_cvxpy_keeps_quiet_about_an_ortools_it_does_not_know(tmp_path: Path) -> None:
    """cvxpy logs each solver package it cannot load, as an OR-Tools newer than it knows.

    Every cvxpy release names the newest OR-Tools it accepts, and OR-Tools often releases
    first; milp-uav uses only Clarabel: algo1's cone program must still print nothing.
    """
    preamble = "import ortools\nortools.__version__ = '99.0.0'\n"
    run_quietly(["cluster", *TINY, "--method", "algo1", "--relocation", "socp"], tmp_path, preamble)


def _has(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True
