"""The sweep executor: cache, resume, failures, parallel workers and an interrupt."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sweep_worker import square

from milp_uav.errors import InputError
from milp_uav.experiments.sweep import Task, run_sweep


def tasks(n: int, **extra: object) -> list[Task]:
    return [Task(f"t{x}", {"x": x, **extra}) for x in range(n)]


def test_results_are_cached_and_a_rerun_skips_them(tmp_path: Path) -> None:
    first = run_sweep(tasks(4), square, tmp_path, progress=False)
    assert (first.ran, first.skipped) == (4, 0)
    assert [r["y"] for r in first.results] == [0, 1, 4, 9]
    again = run_sweep(tasks(6), square, tmp_path, progress=False)
    assert (again.ran, again.skipped) == (2, 4)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"t{x}.json" for x in range(6)]


def test_a_failing_task_is_reported_and_the_others_run(tmp_path: Path) -> None:
    work = [*tasks(3), Task("bad", {"x": 9, "fail": True})]
    report = run_sweep(work, square, tmp_path, progress=False)
    assert report.failed == 1 and report.ran == 4
    bad = next(r for r in report.results if r["task_key"] == "bad")
    assert not bad["ok"] and "fails on purpose" in bad["error"]


def test_parallel_pool_gives_the_same_results(tmp_path: Path) -> None:
    report = run_sweep(tasks(6), square, tmp_path, jobs=2, progress=False)
    assert [r["y"] for r in report.results] == [x * x for x in range(6)]


def test_broken_cache_entry_is_recomputed(tmp_path: Path) -> None:
    run_sweep(tasks(2), square, tmp_path, progress=False)
    (tmp_path / "t1.json").write_text("{not json")
    report = run_sweep(tasks(2), square, tmp_path, progress=False)
    assert report.ran == 1 and report.results[1]["y"] == 1


def test_bad_jobs() -> None:
    with pytest.raises(InputError, match="--jobs"):
        run_sweep(tasks(1), square, Path("unused"), jobs=0)


SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from sweep_worker import square
from milp_uav.experiments.sweep import Task, run_sweep
report = run_sweep([Task(f"t{{x}}", {{"x": x, "sleep": 0.5}}) for x in range(12)], square,
                   Path({cache!r}), progress=False)
print("interrupted" if report.interrupted else "finished", report.ran, flush=True)
"""


def test_interrupt_keeps_finished_results_and_a_rerun_completes(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    script = SCRIPT.format(tests=str(Path(__file__).parent.parent), cache=str(cache))
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.time() + 60
    while time.time() < deadline and len(list(cache.glob("*.json"))) < 3:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert out.startswith("interrupted")
    finished = sorted(cache.glob("*.json"))
    assert 3 <= len(finished) < 12
    for path in finished:  # every saved result is whole
        assert json.loads(path.read_text())["ok"]
    rerun = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert rerun.stdout.split() == ["finished", str(12 - len(finished))]
    assert len(list(cache.glob("*.json"))) == 12


def test_the_same_sweep_runs_on_a_local_dask_cluster(tmp_path: Path) -> None:
    """A Dask scheduler and worker on loopback run the tasks and the cache fills as locally."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        report = run_sweep(
            tasks(4), dict, tmp_path, scheduler=cluster.scheduler_address, progress=False
        )
    assert report.ran == 4 and report.failed == 0
    assert [r["x"] for r in report.results] == [0, 1, 2, 3]
    again = run_sweep(tasks(4), dict, tmp_path, progress=False)
    assert again.skipped == 4


def test_unreachable_scheduler_is_a_clear_error(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    with pytest.raises(InputError, match="cannot connect to the Dask scheduler"):
        run_sweep(tasks(1), dict, tmp_path, scheduler="tcp://127.0.0.1:9", progress=False)
