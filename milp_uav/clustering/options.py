"""Options of the exact P2 solve and the choices they take, shared by both formulations
(the assignment MILP in :mod:`milp_uav.clustering.exact`, the cover decomposition in
:mod:`milp_uav.clustering.cover`), and the candidate grid both start from."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.errors import InputError
from milp_uav.models import LINKING_VARIANTS
from milp_uav.solve import SolverOptions

OBJECTIVE_MODES = ("lexicographic", "weighted")
FORMULATIONS = ("auto", "assignment", "cover")
# How the assignment formulation is solved: the compact MILP on HiGHS, or
# branch-and-price over (site, sensor set) columns (milp_uav.clustering.branch_price).
ALGORITHMS = ("milp", "branch_price")
# Above this many sensors, or sensor-site pairs, 'auto' uses the cover decomposition
# (the assignment model's root LP no longer finishes in minutes at the paper's scale).
AUTO_COVER_SENSORS = 500
AUTO_COVER_PAIRS = 100_000
# Most grid cells a candidate grid may have.
MAX_GRID_SITES = 1_000_000
# A solve is not started with less time than this left (seconds).
MIN_SOLVE_S = 0.2
# Share of the cover decomposition's time kept for level 2 (the sum of squared distances).
LEVEL2_SHARE = 0.1
# The regional decomposition (milp_uav.clustering.regions): 'off', always 'on', or 'auto'
# (on above AUTO_REGION_SENSORS sensors). Without region_size_m a region is the square
# that holds REGION_SENSORS sensors at the field's density (the paper's field and count).
REGION_MODES = ("off", "on", "auto")
REGION_SENSORS = 2000
AUTO_REGION_SENSORS = 4000


@dataclass(frozen=True)
class ExactClusteringOptions(SolverOptions):
    """The solver settings of the exact P2 solve (``time_limit_s`` bounds both levels
    together) and its model options. ``algorithm="branch_price"`` solves the assignment
    formulation by branch-and-price (never the cover decomposition), each level's search
    stopping after ``node_limit`` nodes at most. ``regions="on"`` solves a field that
    spans more than one region (of side ``region_size_m``) region by region, ``workers``
    at once, with a bound for the whole field (:mod:`milp_uav.clustering.regions`); a
    field of one region is solved whole."""

    time_limit_s: float = 120.0
    grid_step_m: float = 100.0
    sensor_sites: bool = False
    linking: str = LINKING_VARIANTS[0]
    cover_rows: bool = True
    objective: str = "lexicographic"
    level1_share: float = 0.75
    formulation: str = "auto"
    bound_share: float = 0.375  # cover: share of the time for the continuous LP bound
    algorithm: str = "milp"
    node_limit: int = 1_000_000  # branch_price: most nodes of each level's search tree
    regions: str = "off"  # decompose the field into a grid of regions (REGION_MODES)
    region_size_m: float | None = None  # side of a region; None: REGION_SENSORS per region
    workers: int = 1  # regions solved at once, in as many processes

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.formulation not in FORMULATIONS:
            raise InputError(
                f"formulation {self.formulation!r} not understood; use one of "
                f"{', '.join(FORMULATIONS)}"
            )
        if not (self.grid_step_m > 0 and math.isfinite(self.grid_step_m)):
            raise InputError(
                f"grid step: must be a positive number of metres, got {self.grid_step_m!r}"
            )
        if self.linking not in LINKING_VARIANTS:
            raise InputError(
                f"linking {self.linking!r} not understood; use one of {', '.join(LINKING_VARIANTS)}"
            )
        if self.objective not in OBJECTIVE_MODES:
            raise InputError(
                f"objective {self.objective!r} not understood; use one of "
                f"{', '.join(OBJECTIVE_MODES)}"
            )
        if self.algorithm not in ALGORITHMS:
            raise InputError(
                f"algorithm {self.algorithm!r} not understood; use one of {', '.join(ALGORITHMS)}"
            )
        if self.algorithm == "branch_price" and self.formulation == "cover":
            raise InputError(
                "algorithm 'branch_price' solves the assignment formulation; use "
                "formulation='assignment' or 'auto' with it"
            )
        if isinstance(self.node_limit, bool) or not (
            isinstance(self.node_limit, int) and self.node_limit >= 1
        ):
            raise InputError(f"node_limit: must be a positive integer, got {self.node_limit!r}")
        if self.regions not in REGION_MODES:
            raise InputError(
                f"regions {self.regions!r} not understood; use one of {', '.join(REGION_MODES)}"
            )
        if self.region_size_m is not None and not (
            isinstance(self.region_size_m, (int, float))
            and self.region_size_m > 0
            and math.isfinite(self.region_size_m)
        ):
            raise InputError(
                f"region_size_m: must be a positive number of metres, got {self.region_size_m!r}"
            )
        if isinstance(self.workers, bool) or not (
            isinstance(self.workers, int) and self.workers >= 1
        ):
            raise InputError(f"workers: must be a positive integer, got {self.workers!r}")
        if not 0 < self.level1_share <= 1:
            raise InputError(f"level1_share: must be in (0, 1], got {self.level1_share!r}")


def grid_sites(width_m: float, height_m: float, step_m: float) -> NDArray[np.float64]:
    """Cell centres of a grid with the given step covering the area (at most 1e6 cells)."""
    nx, ny = _grid_shape(width_m, height_m, step_m)
    if nx * ny > MAX_GRID_SITES:
        step = 10.0 ** math.ceil(math.log10(math.sqrt(width_m * height_m / MAX_GRID_SITES)))
        while math.prod(_grid_shape(width_m, height_m, step)) > MAX_GRID_SITES:
            step *= 10.0
        raise InputError(
            f"grid step: {step_m:g} m over a {width_m:g} x {height_m:g} m area gives "
            f"{float(nx) * ny:.3g} candidate sites, more than {MAX_GRID_SITES:g}; choose a "
            f"grid step of at least {step:g} m"
        )
    xs = (np.arange(nx) + 0.5) * (width_m / nx)
    ys = (np.arange(ny) + 0.5) * (height_m / ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _grid_shape(width_m: float, height_m: float, step_m: float) -> tuple[int, int]:
    return max(1, math.ceil(width_m / step_m)), max(1, math.ceil(height_m / step_m))
