"""Pricing over every disc position for the P2 continuous bound, without a coverage matrix.

Any sensor set a d_th-disc covers is covered by a disc centred on a sensor or on a
circle of radius d_th through two sensors (:func:`~milp_uav.clustering.cover.pair_circle_centres`),
so the pricing problem of the set-cover LP over all disc positions is a maximum over
those centres of the dual weight they cover. At the paper's scale there are 579,000 of
them covering 84 sensors each: stored as a sparse matrix, with its duplicates removed,
they took 7 s and about 1 GB to build, which left a 60 s plan no time to price at all.
Here the sensors are bucketed on a grid of cells of side d_th and each centre sums the
weights of the sensors in its 3 x 3 cells (compiled; about 0.2 s per pricing there).

The discs are taken a hair larger (:data:`PRICING_REL_TOL`) than the coverage matrix's
(:data:`~milp_uav.clustering.cover.COVER_REL_TOL`), so that a priced disc never covers
less than the disc it stands for: the prices can only be too high, and Farley's bound
computed from them stays valid.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

# Relative radius of a priced disc: above the coverage matrix's 1e-9, so that a sensor on
# a pair circle counts in both (the squared test here and cKDTree's differ in rounding).
PRICING_REL_TOL = 1e-7


@numba.njit(cache=True)
def _disc_values(
    centres: NDArray[np.float64],
    xs: NDArray[np.float64],
    ys: NDArray[np.float64],
    order_weights: NDArray[np.float64],
    cell_start: NDArray[np.int64],
    nx: int,
    ny: int,
    x0: float,
    y0: float,
    cell: float,
    radius_sq: float,
) -> NDArray[np.float64]:
    """Per centre, the sum of the weights of the (cell-sorted) sensors within the radius."""
    out = np.zeros(len(centres))
    for c in range(len(centres)):
        cx, cy = centres[c, 0], centres[c, 1]
        i = int((cx - x0) // cell)
        j = int((cy - y0) // cell)
        total = 0.0
        for a in range(max(i - 1, 0), min(i + 2, nx)):
            for b in range(max(j - 1, 0), min(j + 2, ny)):
                k = a * ny + b
                for s in range(cell_start[k], cell_start[k + 1]):
                    dx = xs[s] - cx
                    dy = ys[s] - cy
                    if dx * dx + dy * dy <= radius_sq:
                        total += order_weights[s]
        out[c] = total
    return out


class DiscPricing:
    """The dual weight each of ``centres`` covers within ``radius`` of ``sensors``."""

    def __init__(
        self, centres: NDArray[np.float64], sensors: NDArray[np.float64], radius: float
    ) -> None:
        sensors = np.asarray(sensors, dtype=float).reshape(-1, 2)
        self.centres = np.ascontiguousarray(np.asarray(centres, dtype=float).reshape(-1, 2))
        reach = radius * (1 + PRICING_REL_TOL)
        self._radius_sq = reach * reach
        # a cell no smaller than the reach: a disc's sensors lie in its 3 x 3 cells
        self._cell = max(reach, 1e-9)
        self._x0 = float(sensors[:, 0].min()) if len(sensors) else 0.0
        self._y0 = float(sensors[:, 1].min()) if len(sensors) else 0.0
        ix = np.floor((sensors[:, 0] - self._x0) / self._cell).astype(np.int64)
        iy = np.floor((sensors[:, 1] - self._y0) / self._cell).astype(np.int64)
        self._nx = int(ix.max()) + 1 if len(sensors) else 1
        self._ny = int(iy.max()) + 1 if len(sensors) else 1
        key = ix * self._ny + iy
        self._order = np.argsort(key, kind="stable")
        counts = np.bincount(key, minlength=self._nx * self._ny)
        self._cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._xs = np.ascontiguousarray(sensors[self._order, 0])
        self._ys = np.ascontiguousarray(sensors[self._order, 1])

    def __len__(self) -> int:
        return len(self.centres)

    def values(self, weights: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per centre, the sum of ``weights`` (one per sensor) over the sensors it covers."""
        w = np.ascontiguousarray(np.asarray(weights, dtype=float)[self._order])
        return _disc_values(self.centres, self._xs, self._ys, w, self._cell_start, self._nx,
                            self._ny, self._x0, self._y0, self._cell,
                            self._radius_sq)  # fmt: skip


def warm_up() -> None:
    """Compile (or load from numba's cache) the pricing kernel on two sensors."""
    two = np.array([[0.0, 0.0], [1.0, 0.0]])
    DiscPricing(two, two, 1.0).values(np.ones(2))


__all__ = ["PRICING_REL_TOL", "DiscPricing", "warm_up"]
