"""Valid inequalities of the route master (``formulations/p4-branch-price-cut.md``).

Two families, each with its separation from a fractional master solution:

- **subset-row cuts** (Jepsen et al. 2008) over triples S of customers, multiplier 1/2:
  sum_r floor(|r ∩ S| / 2) x_r <= 1 [BPC.src]. An elementary route visits each of the
  three at most once, so two routes that each hold two of them share one: at most one
  such route is flown. The coefficient is counted with a *limited memory* M ⊇ S (Pecin
  et al. 2017): the count of visits to S restarts at 0 when the route enters a node
  outside M, which can only lower a coefficient, so the limited-memory cut is implied by
  the full one and is valid too, while the pricing's dominance stays stronger;
- **rounded capacity cuts** over customer sets S: the routes enter S at least
  ceil(d(S) / Q) times [BPC.rcc], with d_j = min_i resource[i, j] the least resource any
  route spends on its way into j (the battery energy of the flight and the hover; a
  Solomon demand) and Q the capacity. Valid when every customer must be served.

Coefficients count the visits of a route as listed, so they stay well defined for the
ng-routes of the relaxation (which may revisit a customer).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Route = tuple[int, ...]
VIOLATION_TOL = 1e-4


@dataclass(frozen=True)
class SubsetRowCut:
    """sum_r floor(|r ∩ S| / 2) x_r <= 1 over ``triple`` S, counted with ``memory`` (⊇ S)."""

    triple: tuple[int, int, int]
    memory: frozenset[int]

    def coefficient(self, route: Route) -> int:
        count = total = 0
        for j in route:
            if j not in self.memory:
                count = 0
            if j in self.triple:
                count += 1
                if count == 2:
                    total += 1
                    count = 0
        return total


@dataclass(frozen=True)
class CapacityCut:
    """The routes enter ``customers`` at least ``rhs`` times (rhs = ceil(d(S) / Q))."""

    customers: frozenset[int]
    rhs: int

    def coefficient(self, route: Route) -> int:
        nodes = (0, *route)
        return sum(
            1
            for a, b in itertools.pairwise(nodes)
            if b in self.customers and a not in self.customers
        )

    def arcs(self, n_nodes: int) -> NDArray[np.bool_]:
        """The arcs into the set from outside it, as an (n, n) mask."""
        inside = np.zeros(n_nodes, dtype=bool)
        inside[list(self.customers)] = True
        return np.outer(~inside, inside)


def separate_subset_rows(
    routes: Sequence[Route],
    values: NDArray[np.float64],
    n_nodes: int,
    *,
    max_cuts: int = 30,
    known: set[tuple[int, int, int]] | None = None,
) -> list[SubsetRowCut]:
    """The most violated subset-row cuts of a master solution, each over a new triple.

    Every triple of customers visited by the fractional routes is tried exactly
    (vectorised per pair); the memory of a cut is the set of nodes that the routes with a
    positive coefficient visit between their first and last visit to the triple, so the
    current solution violates the limited-memory cut as much as the full one.
    """
    frac = [k for k, v in enumerate(values) if VIOLATION_TOL < v < 1.0 - VIOLATION_TOL]
    if not frac:
        return []
    visits = np.zeros((len(frac), n_nodes))
    for row, k in enumerate(frac):
        for j in routes[k]:
            visits[row, j] += 1.0
    visits[:, 0] = 0.0  # the depot is in no triple
    found = violated_triples(visits, values[frac], known)
    cuts = []
    for _, triple in spread_triples(found, max_cuts):
        memory = set(triple)
        for k in frac:
            route = routes[k]
            hits = [p for p, j in enumerate(route) if j in triple]
            if len(hits) >= 2:
                memory.update(route[hits[0] : hits[-1] + 1])
        cuts.append(SubsetRowCut(triple, frozenset(memory)))
    return cuts


def violated_triples(
    visits: NDArray[np.float64],
    x: NDArray[np.float64],
    known: set[tuple[int, int, int]] | None = None,
) -> list[tuple[float, tuple[int, int, int]]]:
    """(lhs, triple) of every triple S of columns of ``visits`` (routes x nodes, visit
    counts) whose subset-row cut sum_r floor(|r ∩ S| / 2) x_r <= 1 the weights ``x``
    violate, most violated first; exact, vectorised per pair of nodes."""
    support = [j for j in range(visits.shape[1]) if visits[:, j].any()]
    found: list[tuple[float, tuple[int, int, int]]] = []
    sub = visits[:, support]
    for a, b in itertools.combinations(range(len(support)), 2):
        pair = sub[:, a] + sub[:, b]
        rest = np.arange(b + 1, len(support))
        if not len(rest):
            continue
        coeff = np.floor((pair[:, None] + sub[:, rest]) / 2.0)
        lhs = x @ coeff
        for c in np.flatnonzero(lhs > 1.0 + VIOLATION_TOL):
            triple = (support[a], support[b], support[int(rest[c])])
            if known is None or triple not in known:
                found.append((float(lhs[c]), triple))
    found.sort(key=lambda item: -item[0])
    return found


def spread_triples(
    found: list[tuple[float, tuple[int, int, int]]], max_cuts: int
) -> list[tuple[float, tuple[int, int, int]]]:
    """The most violated first, each customer in at most a few cuts of one round."""
    used: dict[int, int] = {}
    out: list[tuple[float, tuple[int, int, int]]] = []
    for item in found:
        if len(out) >= max_cuts:
            break
        if any(used.get(j, 0) >= 3 for j in item[1]):
            continue
        for j in item[1]:
            used[j] = used.get(j, 0) + 1
        out.append(item)
    return out


def least_demands(resource: NDArray[np.float64]) -> NDArray[np.float64]:
    """d_j: the least resource of an arc into j (0 for the depot)."""
    r = resource.astype(float).copy()
    np.fill_diagonal(r, np.inf)
    out = r.min(axis=0)
    out[0] = 0.0
    return out


def separate_capacity(
    arc_flow: NDArray[np.float64],
    demands: NDArray[np.float64],
    capacity: float,
    *,
    max_cuts: int = 20,
    known: set[frozenset[int]] | None = None,
) -> list[CapacityCut]:
    """Violated rounded capacity cuts, by greedy growth of sets along the heaviest flows.

    From each customer, the set grows by the outside customer with the most flow to and
    from it; every set on the way is checked: x(δ⁻(S)) < ceil(d(S) / Q).
    """
    n = len(demands)
    both = arc_flow + arc_flow.T
    found: dict[frozenset[int], tuple[float, int]] = {}  # violation, rhs
    for seed in range(1, n):
        members = [seed]
        inside = np.zeros(n, dtype=bool)
        inside[seed] = True
        for _ in range(min(n - 2, 30)):
            weight = both[inside].sum(axis=0)
            weight[inside] = -1.0
            weight[0] = -1.0
            nxt = int(np.argmax(weight))
            if weight[nxt] <= VIOLATION_TOL:
                break
            members.append(nxt)
            inside[nxt] = True
            rhs = int(np.ceil(demands[inside].sum() / capacity - 1e-9))
            entering = float(arc_flow[~inside][:, inside].sum())
            violation = rhs - entering
            key = frozenset(members)
            if violation > VIOLATION_TOL and (known is None or key not in known):
                found[key] = max(found.get(key, (0.0, rhs)), (violation, rhs))
    ranked = sorted(found.items(), key=lambda item: -item[1][0])[:max_cuts]
    return [CapacityCut(s, rhs) for s, (_, rhs) in ranked]
