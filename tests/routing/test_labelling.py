"""The compiled labelling pricer against an independent enumeration of every ng-route.

The enumeration below shares no code with the pricer: a depth-first search over customer
sequences with the ng-memory rule, the time and resource checks of the route itself, and
the subset-row penalties counted visit by visit (with their limited memories). The
pricer's minimum reduced cost must equal the enumeration's, and every route it returns
must be an ng-route whose stated reduced cost is its true one.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from milp_uav.errors import InputError
from milp_uav.problems.routing import FEASIBILITY_TOL, RoutingInstance
from milp_uav.problems.solomon import read_solomon
from milp_uav.routing.column_generation import ng_neighbourhoods, price, price_reference
from milp_uav.routing.labelling import NEGATIVE, LabellingData, price_routes

Cut = tuple[frozenset[int], float, frozenset[int] | None]  # set, penalty, memory (None: full)


def random_instance(rng: np.random.Generator, n_customers: int, metric: bool) -> RoutingInstance:
    """Random windows and resources; ``metric`` False: travel times far from metric."""
    n = n_customers + 1
    if metric:
        xy = rng.uniform(0, 15, size=(n, 2))
        tt = np.linalg.norm(xy[:, None] - xy[None, :], axis=2)
    else:
        tt = rng.uniform(1, 15, size=(n, n)) * rng.choice([0.2, 1.0, 3.0], size=(n, n))
    np.fill_diagonal(tt, 0.0)
    resource = rng.uniform(1, 3, size=(n, n))
    np.fill_diagonal(resource, 0.0)
    horizon = 120.0
    ready = rng.uniform(0, 80, size=n) * (rng.random(n) < 0.5)
    due = np.minimum(ready + rng.uniform(20, 100, size=n), horizon)
    ready[0], due[0] = 0.0, horizon
    return RoutingInstance(
        name="random",
        travel_time=tt,
        cost=tt,
        resource=resource,
        capacity=float(rng.uniform(10, 18)),
        ready=ready,
        due=due,
        service=rng.uniform(0, 3, size=n),
        horizon=horizon,
        objective="cost",
    )


def enumerate_routes(
    inst: RoutingInstance,
    customers: list[int],
    neighbours: dict[int, set[int]],
    arc_rc: np.ndarray,
    allowed: np.ndarray,
    cuts: list[Cut],
) -> dict[tuple[int, ...], float]:
    """Every ng-route (closing by its direct arc home) and its reduced cost."""
    tol = FEASIBILITY_TOL
    out: dict[tuple[int, ...], float] = {}

    def visit(path: tuple[int, ...], t: float, used: float, rc: float, memory: set[int],
              states: tuple[int, ...]) -> None:  # fmt: skip
        node = path[-1] if path else 0
        for j in customers:
            if not allowed[node, j] or j in memory:
                continue
            start = max(t + inst.service[node] + inst.travel_time[node, j], inst.ready[j])
            r = used + inst.resource[node, j]
            if start > inst.due[j] + tol or r > inst.capacity + tol:
                continue
            new_states, paid = [], 0.0
            for (members, penalty, remembered), s in zip(cuts, states, strict=True):
                if j in members:
                    s += 1
                    if s == 2:
                        paid, s = paid + penalty, 0
                elif remembered is not None and j not in remembered:
                    s = 0
                new_states.append(s)
            c = rc + arc_rc[node, j] + paid
            route = (*path, j)
            back = start + inst.service[j] + inst.travel_time[j, 0]
            if (
                allowed[j, 0]
                and back <= inst.horizon + tol
                and r + inst.resource[j, 0] <= inst.capacity + tol
            ):
                out[route] = c + arc_rc[j, 0]
            visit(route, start, r, c, (memory & neighbours[j]) | {j}, tuple(new_states))

    visit((), float(inst.ready[0]), 0.0, 0.0, set(), tuple(0 for _ in cuts))
    return out


def neighbour_sets(inst: RoutingInstance, customers: list[int], size: int | None) -> dict:
    if size is None:
        return {j: set(customers) for j in customers}
    masks = ng_neighbourhoods(inst, customers, size)
    return {j: {k for k in customers if mask >> k & 1} for j, mask in masks.items()}


def random_case(seed: int) -> tuple:
    rng = np.random.default_rng(seed)
    inst = random_instance(rng, 5 + seed % 5, metric=seed % 2 == 0)
    n = inst.n_nodes
    customers = [j for j in inst.customers if rng.random() < 0.9] or [1]
    arc_rc = inst.cost - rng.uniform(0, 25, size=n)[None, :] + rng.uniform(-3, 3, size=(n, n))
    allowed = rng.random((n, n)) < 0.85
    m = int(rng.integers(0, 6))
    sets = np.array(
        [rng.choice(customers, size=3, replace=len(customers) < 3) for _ in range(m)],
        dtype=np.int32,
    ).reshape(m, 3)
    penalties = rng.uniform(0, 8, size=m) * (rng.random(m) < 0.8)
    memory = rng.random((m, n)) < 0.5 if seed % 3 else None
    return inst, customers, arc_rc, allowed, sets, penalties, memory


def cuts_of(sets: np.ndarray, penalties: np.ndarray, memory: np.ndarray | None) -> list[Cut]:
    return [
        (
            frozenset(int(j) for j in sets[k]),
            float(penalties[k]),
            None if memory is None else frozenset(np.flatnonzero(memory[k]).tolist()),
        )
        for k in range(len(sets))
    ]


@pytest.mark.parametrize("completion_bounds", [True, False])
@pytest.mark.parametrize("ng_size", [None, 1, 2, 4])
@pytest.mark.parametrize("seed", range(14))
def test_minimum_and_routes_match_the_enumeration(
    seed: int, ng_size: int | None, completion_bounds: bool
) -> None:
    """Exact minimum without completion bounds; with them, exact whenever it is 0 or less
    (every fourth case has its duals shrunk so that some minima are positive)."""
    inst, customers, arc_rc, allowed, sets, penalties, memory = random_case(seed)
    if seed % 4 == 3:
        arc_rc = arc_rc + 12.0
    data = LabellingData.of(inst, customers, ng_size)
    result = price_routes(
        data,
        arc_rc,
        allowed,
        sets,
        penalties,
        memory,
        keep=1000,
        completion_bounds=completion_bounds,
    )
    truth = enumerate_routes(
        inst,
        customers,
        neighbour_sets(inst, customers, ng_size),
        arc_rc,
        allowed,
        cuts_of(sets, penalties, memory),
    )
    least = min(truth.values(), default=math.inf)
    assert result.min_reduced_cost is not None
    if completion_bounds and least > 0:
        assert result.min_reduced_cost > 0
    else:
        assert result.min_reduced_cost == pytest.approx(least)
    stated = [rc for _, rc in result.routes]
    assert stated == sorted(stated)
    assert len({r for r, _ in result.routes}) == len(result.routes)
    for route, rc in result.routes:
        assert route in truth
        assert rc == pytest.approx(truth[route], abs=1e-9)
        assert rc < NEGATIVE
    if result.min_reduced_cost < NEGATIVE:
        assert stated[0] == pytest.approx(result.min_reduced_cost)


@pytest.mark.parametrize("seed", range(4))
def test_keep_limits_the_routes_to_the_best(seed: int) -> None:
    inst, customers, arc_rc, allowed, sets, penalties, memory = random_case(100 + seed)
    data = LabellingData.of(inst, customers, 3)
    every = price_routes(data, arc_rc, allowed, sets, penalties, memory, keep=1000)
    few = price_routes(data, arc_rc, allowed, sets, penalties, memory, keep=2)
    assert few.routes == every.routes[:2]
    assert few.min_reduced_cost == every.min_reduced_cost


def test_label_budget_and_deadline_give_no_minimum() -> None:
    inst, customers, arc_rc, allowed, sets, penalties, memory = random_case(7)
    data = LabellingData.of(inst, customers, 4)
    full = price_routes(data, arc_rc, allowed, sets, penalties, memory)
    assert full.min_reduced_cost is not None and full.labels > 2
    exact = price_routes(data, arc_rc, allowed, sets, penalties, memory, max_labels=full.labels)
    assert exact.min_reduced_cost == full.min_reduced_cost
    short = price_routes(data, arc_rc, allowed, sets, penalties, memory, max_labels=full.labels - 1)
    assert short.min_reduced_cost is None and short.labels == full.labels - 1
    late = price_routes(
        data, arc_rc, allowed, sets, penalties, memory, deadline=time.perf_counter() - 1.0
    )
    assert late.min_reduced_cost is None and late.labels == 1


def test_no_allowed_arc_means_no_route() -> None:
    inst, customers, arc_rc, _, sets, penalties, memory = random_case(3)
    data = LabellingData.of(inst, customers, None)
    allowed = np.ones_like(arc_rc, dtype=bool)
    allowed[0, :] = False
    result = price_routes(data, arc_rc, allowed, sets, penalties, memory)
    assert result.routes == [] and result.min_reduced_cost == math.inf and result.labels == 1


def test_bad_input_is_refused() -> None:
    inst, customers, arc_rc, allowed, sets, penalties, _ = random_case(2)
    with pytest.raises(InputError, match="customers"):
        LabellingData.of(inst, [0, 1], 4)
    data = LabellingData.of(inst, customers, 4)
    with pytest.raises(InputError, match="arc_reduced"):
        price_routes(data, arc_rc[:-1], allowed, sets, penalties)
    with pytest.raises(InputError, match="src_penalties"):
        price_routes(data, arc_rc, allowed, sets, -np.ones(len(sets)) - 1.0)
    big = random_instance(np.random.default_rng(0), 65, metric=True)
    with pytest.raises(InputError, match="at most 64"):
        LabellingData.of(big, list(big.customers), None)


@pytest.mark.data
@pytest.mark.parametrize("name", ["C101", "R101"])
def test_solomon_minimum_matches_the_python_pricer(data_dir: Path, name: str) -> None:
    inst = read_solomon(data_dir / "solomon" / f"{name}.txt", customers=25)
    customers = list(inst.customers)
    rng = np.random.default_rng(5)
    # prizes a little above the round trip: long routes of negative reduced cost
    duals = {j: float(inst.cost[0, j] * rng.uniform(0.6, 1.2)) for j in customers}
    arc_rc = inst.cost - np.array([0.0, *(duals[j] for j in customers)])[None, :]
    data = LabellingData.of(inst, customers, 8)
    allowed = np.ones_like(arc_rc, dtype=bool)
    ours = price_routes(data, arc_rc, allowed, np.zeros((0, 3), np.int32), np.zeros(0))
    theirs = price_reference(
        inst,
        customers,
        duals,
        vehicle_cost=0.0,
        arc_costs=True,
        ng=ng_neighbourhoods(inst, customers, 8),
        max_labels=2_000_000,
        keep=60,
    )
    assert ours.min_reduced_cost is not None and theirs.min_reduced_cost is not None
    assert ours.min_reduced_cost == pytest.approx(theirs.min_reduced_cost, abs=1e-7)
    assert ours.min_reduced_cost < NEGATIVE
    assert ours.routes[0][1] == pytest.approx(theirs.routes[0][1], abs=1e-7)


@pytest.mark.parametrize("ng_size", [None, 3])
@pytest.mark.parametrize("seed", range(6))
def test_column_generation_pricing_matches_its_python_reference(
    seed: int, ng_size: int | None
) -> None:
    rng = np.random.default_rng(200 + seed)
    inst = random_instance(rng, 6 + seed % 4, metric=seed % 2 == 1)
    customers = list(inst.customers)
    duals = {j: float(rng.uniform(0, 30)) for j in customers}
    ng = ng_neighbourhoods(inst, customers, ng_size) if ng_size else None
    terms = {"vehicle_cost": float(rng.uniform(0, 5)), "arc_costs": seed % 3 != 0, "ng": ng}
    ours = price(inst, customers, duals, max_labels=100_000, keep=10, **terms)
    theirs = price_reference(inst, customers, duals, max_labels=100_000, keep=10, **terms)
    assert ours.min_reduced_cost == pytest.approx(theirs.min_reduced_cost)
    assert [rc for _, rc in ours.routes][:1] == pytest.approx([rc for _, rc in theirs.routes][:1])


def test_a_stopped_column_generation_pricing_puts_elementary_routes_first() -> None:
    inst = random_instance(np.random.default_rng(0), 7, metric=False)
    customers = list(inst.customers)
    duals = {j: 15.0 for j in customers}
    ng = ng_neighbourhoods(inst, customers, 1)  # ng-cycles abound
    terms = {"vehicle_cost": 0.0, "arc_costs": True, "ng": ng, "keep": 5}
    full = price(inst, customers, duals, max_labels=100_000, **terms)
    assert full.min_reduced_cost is not None
    stopped = price(inst, customers, duals, max_labels=full.labels // 2, **terms)
    assert stopped.min_reduced_cost is None and len(stopped.routes) == 5
    elementary = [len(set(r)) == len(r) for r, _ in stopped.routes]
    assert elementary == sorted(elementary, reverse=True)
    assert elementary[0] and not elementary[-1]


def test_warm_up_compiles_every_kernel_the_pricing_runs() -> None:
    """After the warm-up, pricing a real instance compiles nothing new: the kernels the
    routers call were compiled for the same argument types before their clocks start."""
    import numba

    from milp_uav.routing import labelling

    labelling.warm_up()
    kernels = {
        name: obj
        for name, obj in vars(labelling).items()
        if isinstance(obj, numba.core.registry.CPUDispatcher)
    }
    before = {name: len(k.signatures) for name, k in kernels.items()}
    assert before["_label"] >= 1
    rng = np.random.default_rng(5)
    xy = rng.random((7, 2)) * 10
    travel = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    instance = RoutingInstance(
        name="random",
        travel_time=travel,
        cost=travel,
        resource=travel,
        capacity=30.0,
        ready=np.zeros(7),
        due=np.full(7, 25.0),
        service=np.ones(7),
        horizon=40.0,
    )
    data = labelling.LabellingData.of(instance, list(range(1, 7)), 3)
    allowed = np.ones((7, 7), dtype=bool)
    cuts = np.array([[1, 2, 3]], dtype=np.int32), np.array([1.0])
    labelling.price_routes(data, travel - 8.0, allowed, *cuts)
    labelling.completion_bounds(data, travel - 8.0, allowed)
    assert {name: len(k.signatures) for name, k in kernels.items()} == before
