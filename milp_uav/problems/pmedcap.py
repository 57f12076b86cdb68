"""Reader for the Osman-Christofides capacitated p-median instances (OR-Library pmedcap1).

File format: line 1 ``problem_number optimal_value``; line 2 ``n p Q``; then n rows
``id x y demand``. Every node is a candidate median; the cost of assigning a customer
to a median is the Euclidean distance rounded down to an integer (the convention of the
published optima).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from milp_uav.errors import InstanceError
from milp_uav.io import read_text_file
from milp_uav.problems.clustering import ClusteringInstance


@dataclass(frozen=True)
class PmedcapFile:
    instance: ClusteringInstance
    problem_number: int
    optimal_value: int


def read_pmedcap(path: str | Path) -> PmedcapFile:
    """Read a pmedcap file into a p-median :class:`ClusteringInstance`."""
    path = Path(path)
    lines = read_text_file(path, error=InstanceError).splitlines()
    rows = [(number, line.split()) for number, line in enumerate(lines, start=1) if line.strip()]
    if len(rows) < 3:
        raise InstanceError(f"{path}: too short for a pmedcap file (needs a header and nodes)")
    (ln1, head), (ln2, sizes) = rows[0], rows[1]
    problem, optimum = _ints(path, ln1, head, 2)
    n, p, capacity = _ints(path, ln2, sizes, 3)
    if capacity <= 0:
        raise InstanceError(f"{path}:{ln2}: the capacity Q must be > 0, got {capacity}")
    nodes = rows[2:]
    if len(nodes) != n:
        raise InstanceError(f"{path}:{ln2}: header announces {n} nodes, the file has {len(nodes)}")
    coords = np.zeros((n, 2))
    demands = np.zeros(n)
    for k, (number, fields) in enumerate(nodes):
        if len(fields) != 4:
            raise InstanceError(f"{path}:{number}: expected 'id x y demand', got {_shown(fields)}")
        try:
            coords[k] = [float(fields[1]), float(fields[2])]
            demands[k] = float(fields[3])
        except ValueError:
            raise InstanceError(f"{path}:{number}: not a number in {_shown(fields)}") from None
        if not (np.all(np.isfinite(coords[k])) and np.isfinite(demands[k])):
            raise InstanceError(f"{path}:{number}: must be finite numbers, got {_shown(fields)}")
        if demands[k] < 0:
            raise InstanceError(f"{path}:{number}: the demand must be non-negative")
    if not 1 <= p <= n:
        raise InstanceError(f"{path}:{ln2}: p = {p} must be between 1 and n = {n}")
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    pairs = np.column_stack([i.ravel(), j.ravel()])
    dist = np.linalg.norm(coords[pairs[:, 0]] - coords[pairs[:, 1]], axis=1)
    instance = ClusteringInstance(
        points=coords,
        demands=demands,
        sites=coords.copy(),
        capacity=float(capacity),
        pairs=pairs,
        pair_cost=np.floor(dist + 1e-9),
        n_medians=p,
        name=path.stem,
    )
    return PmedcapFile(instance, problem, optimum)


def _ints(path: Path, number: int, fields: list[str], count: int) -> tuple[int, ...]:
    if len(fields) != count:
        raise InstanceError(f"{path}:{number}: expected {count} integers, got {_shown(fields)}")
    try:
        return tuple(int(f) for f in fields)
    except ValueError:  # not an integer, or one of more digits than Python converts
        raise InstanceError(f"{path}:{number}: expected integers, got {_shown(fields)}") from None


def _shown(fields: list[str]) -> str:
    """A line's fields for a one-line message, abridged when long."""
    text = repr(" ".join(fields))
    return text if len(text) <= 60 else text[:57] + "..."
