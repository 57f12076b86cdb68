"""The one executor of independent work: in this process, a local process pool, or Dask.

:func:`completed` runs ``function(item)`` for every item and yields ``(index, result)`` as
each finishes: in turn (``jobs = 1``), in ``jobs`` local processes, or on the Dask
cluster at ``scheduler`` (an address such as ``tcp://host:8786``) for users who outgrow
one machine. The sweeps (:mod:`milp_uav.experiments.sweep`) and the independent dock
components of :mod:`milp_uav.routing.multi_depot` both run through it, so one option
moves either onto a cluster. ``function`` and the items must pickle (a module-level
function, plain data).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from milp_uav.errors import InputError


def check_jobs(jobs: Any, what: str = "--jobs") -> int:
    """``jobs`` as a count of processes, refused in one line unless an integer >= 1."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"{what}: must be an integer >= 1, got {jobs!r}")
    return jobs


def completed(
    function: Callable[[Any], Any],
    items: Sequence[Any],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    keys: Sequence[str] | None = None,
) -> Iterator[tuple[int, Any]]:
    """``(index, function(items[index]))`` for every item, in the order they finish.

    ``keys`` name the tasks on a Dask scheduler (unique; default generated). An exception
    in a task is raised here; pending tasks are cancelled when the caller stops early
    (including on Ctrl-C).
    """
    check_jobs(jobs)
    if scheduler:
        yield from _on_dask(function, items, scheduler, keys)
    elif jobs == 1 or len(items) <= 1:
        for index, item in enumerate(items):
            yield index, function(item)
    else:
        yield from _in_pool(function, items, jobs)


def _in_pool(
    function: Callable[[Any], Any], items: Sequence[Any], jobs: int
) -> Iterator[tuple[int, Any]]:
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(items)))
    pending: dict[Future[Any], int] = {}
    queue = list(enumerate(items))
    try:
        while queue or pending:
            while queue and len(pending) < jobs:
                index, item = queue.pop(0)
                pending[pool.submit(function, item)] = index
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                index = pending.pop(future)
                yield index, future.result()
    except BaseException:
        for future in pending:
            future.cancel()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _on_dask(
    function: Callable[[Any], Any],
    items: Sequence[Any],
    scheduler: str,
    keys: Sequence[str] | None,
) -> Iterator[tuple[int, Any]]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler needs Dask: pip install 'milp-uav[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except OSError as err:
        raise InputError(
            f"--scheduler {scheduler}: cannot connect to the Dask scheduler: {err}"
        ) from None
    try:
        names = list(keys) if keys is not None else [None] * len(items)
        futures = {
            client.submit(function, item, key=name, pure=False): index
            for index, (item, name) in enumerate(zip(items, names, strict=True))
        }
        for future in as_completed(list(futures)):
            yield futures[future], future.result()
    finally:
        client.close()
