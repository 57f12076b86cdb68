"""Options objects built from keyword arguments, with a one-line error for a foreign keyword."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypedDict, TypeVar

from milp_uav.errors import InputError

_Options = TypeVar("_Options")


class SolverKeywords(TypedDict, total=False):
    """The fields of :class:`milp_uav.solve.SolverOptions` but the time limit, as keywords:
    every exact method takes them (the typed keywords of routers and clustering methods
    extend this)."""

    mip_rel_gap: float
    threads: int | None
    log: bool
    highs_options: Mapping[str, Any]
    solver: str
    solver_options: Mapping[str, Any]


def option_names(cls: type) -> tuple[str, ...]:
    """The keyword names an options dataclass takes, in field order."""
    return tuple(f.name for f in dataclasses.fields(cls))


def options_object(cls: type[_Options], what: str, kwargs: dict[str, Any]) -> _Options:
    """``cls(**kwargs)``; a keyword that is not a field of ``cls`` is refused by name.

    ``what`` names the method in the message (``router 'tabu'``).
    """
    refuse_foreign(what, kwargs, option_names(cls))
    return cls(**kwargs)


def refuse_foreign(what: str, kwargs: dict[str, Any], names: tuple[str, ...]) -> None:
    """Refuse, by name, a keyword that is not one of ``names``."""
    foreign = [k for k in kwargs if k not in names]
    if foreign:
        options = ", ".join(names) if names else "none"
        raise InputError(f"{what} takes no option {', '.join(foreign)}; its options: {options}")
