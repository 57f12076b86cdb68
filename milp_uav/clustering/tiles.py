"""Tiles of a large field: the clustering heuristics run on each, their CHs put together.

The K-means family searches the number of CHs k from ceil(M / F) upwards, a K-means over
all M sensors at each k: about M / F runs of cost M each, M^2 in all. HCA needs every
pairwise distance: M^2 memory. Beyond ``max_sensors`` sensors the field is therefore cut
into tiles of at most that many, each clustered on its own (with its own random starts),
and the CHs of all tiles kept: cost and memory grow as M times the tile size.

A tile is a rectangle; the area is halved across its longer side at the median sensor
(ties split by index) until every tile has at most ``max_sensors`` sensors. A field of
at most ``max_sensors`` sensors is one tile, the whole area: the method runs exactly as
on the whole field. Every CH is the mean of members of one tile, so it lies in its
tile and every constraint (range, capacity) holds tile by tile, hence on the field; a
tiled clustering may have a few more CHs than one over the whole field would (clusters
do not cross tile borders) or fewer (each tile's search for k stops at its own first
success).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

# Largest tile: twice the paper's field (2,000 sensors), so that its fields are one tile.
DEFAULT_TILE_SENSORS = 4000


@dataclass(frozen=True)
class Tile:
    """The sensors of one tile (indices into the field, increasing) and its rectangle."""

    index: NDArray[np.int64]
    origin: tuple[float, float]
    size: tuple[float, float]


def split_tiles(
    sensors: NDArray[np.float64], area: tuple[float, float], max_sensors: int
) -> list[Tile]:
    """Tiles of at most ``max_sensors`` sensors covering the area (one if the field fits)."""
    whole = Tile(np.arange(len(sensors), dtype=np.int64), (0.0, 0.0), (area[0], area[1]))
    pending, done = [whole], []
    while pending:
        tile = pending.pop()
        if len(tile.index) <= max_sensors:
            done.append(tile)
            continue
        axis = 0 if tile.size[0] >= tile.size[1] else 1
        coord = sensors[tile.index, axis]
        order = np.argsort(coord, kind="stable")
        half = len(order) // 2
        cut = 0.5 * (coord[order[half - 1]] + coord[order[half]])
        low, high = np.sort(tile.index[order[:half]]), np.sort(tile.index[order[half:]])
        start, width = tile.origin[axis], tile.size[axis]
        for part, lo, hi in ((low, start, cut), (high, cut, start + width)):
            origin = list(tile.origin)
            size = list(tile.size)
            origin[axis], size[axis] = lo, hi - lo
            pending.append(Tile(part, (origin[0], origin[1]), (size[0], size[1])))
    return sorted(done, key=lambda t: int(t.index[0]))


def tile_seed(seed: int, tile: int, n_tiles: int) -> int | np.random.SeedSequence:
    """The seed of a tile's random starts: the scenario's if the field is one tile."""
    return seed if n_tiles == 1 else np.random.SeedSequence([seed, tile])


def join_tiles(
    parts: list[tuple[Tile, NDArray[np.float64], NDArray[np.int64]]], n_sensors: int
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The CHs of all tiles (in tile order) and each sensor's CH among them."""
    centres = [c for _, c, _ in parts]
    assignment = np.empty(n_sensors, dtype=np.int64)
    offset = 0
    for tile, c, a in parts:
        assignment[tile.index] = np.where(a >= 0, a + offset, a)
        offset += len(c)
    return np.vstack(centres) if centres else np.zeros((0, 2)), assignment
