"""The clustering every P2 method returns: CH positions and each sensor's CH."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from milp_uav.result import SolveInfo

UNASSIGNED = -1


@dataclass(frozen=True, eq=False)
class Clustering:
    """CH positions (K x 2, m) and, per sensor, the index of its CH (``UNASSIGNED`` = -1).

    ``info`` is the method's solve record (termination, objective, bound, gap, time).
    ``candidate_sites`` (P x 2, m), where the method chose among finitely many sites (the
    cover decomposition's grid and LP discs), are those sites: other covers of the same
    field can be searched over them. They are not part of the solution document.
    """

    ch_positions: NDArray[np.float64]
    assignment: NDArray[np.int64]
    method: str
    info: SolveInfo | None = None
    candidate_sites: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.ch_positions, dtype=float).reshape(-1, 2)
        assign = np.asarray(self.assignment, dtype=np.int64).ravel()
        if assign.size and (assign.max(initial=-1) >= len(pos) or assign.min() < UNASSIGNED):
            raise ValueError("assignment refers to a CH that does not exist")
        object.__setattr__(self, "ch_positions", pos)
        object.__setattr__(self, "assignment", assign)

    @property
    def n_chs(self) -> int:
        return int(self.ch_positions.shape[0])

    @property
    def n_sensors(self) -> int:
        return int(self.assignment.shape[0])

    def members(self, ch: int) -> NDArray[np.int64]:
        """Sensor indices assigned to CH ``ch``, in increasing order."""
        return np.flatnonzero(self.assignment == ch)

    def sizes(self) -> NDArray[np.int64]:
        """Number of sensors per CH."""
        assigned = self.assignment[self.assignment != UNASSIGNED]
        return np.bincount(assigned, minlength=self.n_chs).astype(np.int64)

    def unassigned(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.assignment == UNASSIGNED)

    def distances(self, sensors: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance of every assigned sensor to its CH (NaN for unassigned sensors)."""
        out = np.full(self.n_sensors, np.nan)
        ok = self.assignment != UNASSIGNED
        out[ok] = np.linalg.norm(sensors[ok] - self.ch_positions[self.assignment[ok]], axis=1)
        return out

    def sum_squared_distances(self, sensors: NDArray[np.float64]) -> float:
        """The P2 objective: sum over assigned sensors of the squared distance to their CH."""
        d = self.distances(sensors)
        return float(np.nansum(d**2))


@dataclass(frozen=True, eq=False)
class ClusteringInstance:
    """A capacitated assignment (facility location) instance: the data of the P2 MILP.

    Points (sensors, or customers) with demands are assigned to candidate sites; a pair
    (point i, site j) is admissible only if listed in ``pairs`` (P2.a: within range),
    with cost ``pair_cost`` (P2: squared distance; p-median: distance). A site serves at
    most ``capacity`` units of demand (P2.b). ``n_medians`` fixes the number of open
    sites (p-median mode); otherwise their number is minimised first.
    """

    points: NDArray[np.float64]
    demands: NDArray[np.float64]
    sites: NDArray[np.float64]
    capacity: float
    pairs: NDArray[np.int64]  # shape (P, 2): (point, site)
    pair_cost: NDArray[np.float64]  # shape (P,)
    n_medians: int | None = None
    name: str = ""
    range_m: float | None = None

    def __post_init__(self) -> None:
        pairs = np.asarray(self.pairs, dtype=np.int64).reshape(-1, 2)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "pair_cost", np.asarray(self.pair_cost, dtype=float).ravel())
        object.__setattr__(self, "demands", np.asarray(self.demands, dtype=float).ravel())
        if len(self.pair_cost) != len(pairs):
            raise ValueError("pair_cost needs one entry per pair")
        if len(self.demands) != len(self.points):
            raise ValueError("demands needs one entry per point")

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_sites(self) -> int:
        return len(self.sites)

    def sites_of_point(self) -> list[NDArray[np.int64]]:
        """For each point, the sites it may be assigned to."""
        order = np.argsort(self.pairs[:, 0], kind="stable")
        split = np.searchsorted(self.pairs[order, 0], np.arange(1, self.n_points))
        return [self.pairs[idx, 1] for idx in np.split(order, split)]

    def uncovered_points(self) -> NDArray[np.int64]:
        """Points with no admissible site: the instance is infeasible if there is any."""
        covered = np.zeros(self.n_points, dtype=bool)
        covered[self.pairs[:, 0]] = True
        return np.flatnonzero(~covered)
