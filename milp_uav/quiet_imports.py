"""Dependencies imported without the noise they make about other packages.

cvxpy, on import, tries every solver package it knows and reports each one it cannot
use: an OR-Tools release newer than those it was tested with, say. Older releases log
"Encountered unexpected exception importing solver GLOP: ... Unrecognized new version of
ortools" on stdout through their own handler; newer ones raise a UserWarning
("Unrecognized version of ortools"). milp-uav solves its cone programs with Clarabel only
and installs OR-Tools for routing, so whenever OR-Tools is newer than the installed cvxpy
knows, every run would print these lines. Warnings raised while cvxpy imports and its
log of solver packages it cannot load are dropped; every other cvxpy message (a solve
with ``verbose=True``, a warning about a solve) is kept.
"""

from __future__ import annotations

import logging
import sys
import warnings
from typing import Any

CVXPY_LOGGER = "__cvxpy__"
_SOLVER_PROBE = "Encountered unexpected exception importing solver"


class _DropSolverProbes(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(_SOLVER_PROBE)


def import_cvxpy() -> Any:
    """``import cvxpy``, without its reports on solver packages milp-uav does not use."""
    logger = logging.getLogger(CVXPY_LOGGER)  # the very logger cvxpy configures on import
    if not any(isinstance(f, _DropSolverProbes) for f in logger.filters):
        logger.addFilter(_DropSolverProbes())  # kept: cvxpy may probe solvers again later
    if "cvxpy" in sys.modules:
        return sys.modules["cvxpy"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import cvxpy
    return cvxpy
