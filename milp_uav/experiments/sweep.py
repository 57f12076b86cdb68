"""One executor for long runs: many independent tasks, in parallel, cached on disk.

Each task has a key; its result (a JSON-able dict) is written to ``<cache>/<key>.json``
atomically as soon as the task finishes, so an interrupted run loses nothing and a
rerun skips what is done. Tasks run through :mod:`milp_uav.parallel`: a local process
pool (``jobs``) with a progress bar, or a Dask cluster (``scheduler``: its address) for
users who outgrow one machine. A task that raises is recorded as a failure (with its
message) and the run goes on.
"""

from __future__ import annotations

import functools
import json
import re
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from milp_uav.io import write_text_atomic
from milp_uav.parallel import check_jobs, completed

_SAFE = re.compile(r"[^A-Za-z0-9_.=@+-]+")


@dataclass(frozen=True)
class Task:
    """One unit of work: a key (its cache file name) and the arguments of the worker."""

    key: str
    payload: dict[str, Any]

    @property
    def filename(self) -> str:
        return _SAFE.sub("_", self.key) + ".json"


@dataclass(frozen=True)
class SweepReport:
    results: list[dict[str, Any]]
    ran: int
    skipped: int
    failed: int
    interrupted: bool
    seconds: float


def _run_one(worker: Callable[[dict[str, Any]], dict[str, Any]], task: Task) -> dict[str, Any]:
    start = time.perf_counter()
    try:
        result = worker(task.payload)
        result.setdefault("ok", True)
    except KeyboardInterrupt:
        raise
    except Exception as err:  # one failing task is reported and the sweep goes on
        result = {
            "ok": False,
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(limit=5),
        }
    result["task_key"] = task.key
    result["task_seconds"] = time.perf_counter() - start
    return result


def load_cached(cache: Path, task: Task) -> dict[str, Any] | None:
    path = cache / task.filename
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None  # a broken cache entry (truncated, binary, hostile) is recomputed
    return data if isinstance(data, dict) and data.get("task_key") == task.key else None


def run_sweep(
    tasks: Sequence[Task],
    worker: Callable[[dict[str, Any]], dict[str, Any]],
    cache: Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    description: str = "tasks",
    progress: bool = True,
    retry_failed: bool = False,
) -> SweepReport:
    """Run every task not yet in the cache; return every result (cached and new)."""
    check_jobs(jobs)
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError("task keys must be unique")
    cache.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    todo: list[Task] = []
    for task in tasks:
        cached = load_cached(cache, task)
        if cached is not None and (cached.get("ok", True) or not retry_failed):
            results[task.key] = cached
        else:
            todo.append(task)
    skipped = len(results)
    bar = _progress_bar(len(tasks), skipped, description, progress)
    interrupted = False

    def store(result: dict[str, Any]) -> None:
        write_text_atomic(
            cache / Task(result["task_key"], {}).filename,
            json.dumps(result, indent=1, default=_json_default) + "\n",
        )
        results[result["task_key"]] = result
        if bar is not None:
            bar.update(1)

    try:
        names = [f"milp-uav-{t.filename}" for t in todo]
        run = functools.partial(_run_one, worker)
        for _, result in completed(run, todo, jobs=jobs, scheduler=scheduler, keys=names):
            store(result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    ordered = [results[k] for k in keys if k in results]
    failed = sum(1 for r in ordered if not r.get("ok", True))
    return SweepReport(
        ordered, len(ordered) - skipped, skipped, failed, interrupted, time.perf_counter() - start
    )


def _progress_bar(total: int, done: int, description: str, enabled: bool) -> Any:
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=done,
        desc=description,
        unit="task",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        dynamic_ncols=True,
    )


def _json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-able: {type(value).__name__}")
