"""The one executor: every item's result, whatever the order they finish in."""

from __future__ import annotations

import pytest

from milp_uav.errors import InputError
from milp_uav.parallel import completed


def _square(x: int) -> int:
    return x * x


def _fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


@pytest.mark.parametrize("jobs", [1, 2])
def test_every_item_once_with_its_index(jobs: int) -> None:
    items = list(range(7))
    got = dict(completed(_square, items, jobs=jobs))
    assert got == {k: k * k for k in items}


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_task_is_raised(jobs: int) -> None:
    with pytest.raises(ValueError, match="three"):
        dict(completed(_fails_on_three, list(range(6)), jobs=jobs))


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_a_bad_count_of_jobs_is_refused(jobs: object) -> None:
    with pytest.raises(InputError, match="must be an integer >= 1"):
        dict(completed(_square, [1], jobs=jobs))  # type: ignore[arg-type]
