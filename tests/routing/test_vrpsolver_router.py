"""The peer router ``vrpsolver`` (VRPSolverEasy): its refusals, and its optima against ``sp``.

The tests that solve skip without VRPSolverEasy (the optional extra ``milp-uav[peer]``);
the refusals and the missing-package message are tested either way.
"""

from __future__ import annotations

import builtins
import dataclasses
import importlib.util
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from routing_bruteforce import optimum
from uav_instances import random_uav_instance

from milp_uav.errors import InputError
from milp_uav.problems.routing import RoutingInstance
from milp_uav.result import SolutionStatus, Termination
from milp_uav.routing import ROUTERS, route
from milp_uav.routing.vrpsolver_router import peer_model
from milp_uav.testing.instances import random_routing_case
from milp_uav.testing.judging import documented_refusal

HAVE_PEER = importlib.util.find_spec("VRPSolverEasy") is not None
needs_peer = pytest.mark.skipif(
    not HAVE_PEER, reason="VRPSolverEasy is absent: pip install 'milp-uav[peer]'"
)


def _line(n: int, **changes: Any) -> RoutingInstance:
    """n customers on a line at 1, 2, ..., n from the depot; unit demands; cost objective."""
    x = np.arange(n + 1, dtype=float)
    dist = np.abs(x[:, None] - x[None, :])
    demand = np.broadcast_to(np.r_[0.0, np.ones(n)], dist.shape).copy()
    np.fill_diagonal(demand, 0.0)
    data: dict[str, Any] = {
        "name": "line",
        "travel_time": dist,
        "cost": dist,
        "resource": demand,
        "capacity": float(n),
        "ready": np.zeros(n + 1),
        "due": np.full(n + 1, 100.0),
        "service": np.zeros(n + 1),
        "horizon": 100.0,
        "objective": "cost",
    }
    data.update(changes)
    return RoutingInstance(**data)


def _expressible(seed: int) -> RoutingInstance | None:
    """The random cost instance of this seed with whole-number demands, or None (lexicographic)."""
    inst = random_routing_case(seed).routing
    assert inst is not None
    if inst.objective != "cost":
        return None
    n = inst.n_nodes
    rng = np.random.default_rng(seed)
    demand = np.r_[0.0, rng.integers(1, 10, n - 1).astype(float)]
    resource = np.broadcast_to(demand[None, :], (n, n)).copy()
    np.fill_diagonal(resource, 0.0)
    capacity = float(max(demand.max(), math.floor(0.6 * demand.sum())))
    return dataclasses.replace(inst, resource=resource, capacity=capacity)


def test_the_peer_is_a_router() -> None:
    assert "vrpsolver" in ROUTERS


def test_a_lexicographic_instance_is_refused_in_one_line() -> None:
    with pytest.raises(InputError, match="cannot express the instance") as err:
        peer_model(_line(3, objective="lexicographic"))
    assert "\n" not in str(err.value)
    assert "'lexicographic'" in str(err.value)


def test_the_uav_mission_is_declined_in_one_line() -> None:
    """Lexicographic: refused (or, without the package, the install line), never a crash."""
    inst = random_uav_instance(3, 5)
    with pytest.raises(InputError) as err:
        route(inst, "vrpsolver", time_limit_s=5.0)
    assert documented_refusal("vrpsolver", err.value), str(err.value)
    assert "\n" not in str(err.value)


def test_a_binding_arc_resource_is_refused_in_one_line() -> None:
    inst = _line(3)
    energy = 0.5 * inst.cost  # depends on the tail: not a node demand
    with pytest.raises(InputError, match="not a node demand") as err:
        peer_model(dataclasses.replace(inst, resource=energy, capacity=2.0))
    assert "\n" not in str(err.value)


def test_fractional_demands_are_refused_unless_they_cannot_bind() -> None:
    inst = _line(3)
    with pytest.raises(InputError, match="whole numbers"):
        peer_model(dataclasses.replace(inst, resource=inst.resource * 0.5, capacity=1.0))
    # the same demands within the capacity: no capacity needed at all
    assert peer_model(dataclasses.replace(inst, resource=inst.resource * 0.5)).mapping == (
        "unbinding"
    )
    assert peer_model(dataclasses.replace(inst, capacity=2.0)).mapping == "demand"


def test_without_the_package_the_error_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def no_peer(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("VRPSolverEasy"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_peer)
    with pytest.raises(InputError) as err:
        route(_line(2), "vrpsolver")
    assert "pip install 'milp-uav[peer]'" in str(err.value)
    assert "\n" not in str(err.value)
    assert documented_refusal("vrpsolver", err.value)  # the harness counts it as declined


@needs_peer
def test_tiny_line_by_hand(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    # capacity 2 on a line 1, 2, 3, 4: the best is (3, 4) and (1, 2): 8 + 4
    sol = route(_line(4, capacity=2.0), "vrpsolver", time_limit_s=10.0)
    assert list(tmp_path.iterdir()) == []  # BaPCod's tree file went to a scratch directory
    assert Path.cwd() == tmp_path
    assert capfd.readouterr().out == ""  # and its output into the details
    assert sol.info.termination is Termination.OPTIMAL
    assert sol.info.status is SolutionStatus.OPTIMAL
    assert sol.value.feasible
    assert sol.value.cost == pytest.approx(12.0)
    assert sorted(tuple(sorted(r)) for r in sol.routes) == [(1, 2), (3, 4)]
    assert sol.info.best_bound is not None
    assert sol.info.best_bound <= sol.value.cost + 1e-9


@needs_peer
def test_service_times_and_windows_follow_the_instance() -> None:
    # 1 (due 1.5) takes 5 to serve, 2 is due at 3: neither order serves both in time
    # (without the service, (1, 2) would reach 2 at 2)
    inst = _line(
        2,
        capacity=2.0,
        service=np.array([0.0, 5.0, 0.0]),
        due=np.array([100.0, 1.5, 3.0]),
        fixed_vehicle_cost=1.0,
    )
    sol = route(inst, "vrpsolver", time_limit_s=10.0)
    assert sol.info.proven_optimal
    assert sorted(sol.routes) == [(1,), (2,)]
    assert sol.value.cost == pytest.approx(optimum(inst)[2])


@needs_peer
def test_a_fleet_too_small_is_proven_infeasible() -> None:
    sol = route(_line(3, capacity=1.0, max_vehicles=2), "vrpsolver", time_limit_s=10.0)
    assert sol.info.termination is Termination.INFEASIBLE
    assert sol.info.status is SolutionStatus.NONE
    assert sol.routes == ()


COST_SEEDS = [s for s in range(80) if _expressible(s) is not None][:24]


@needs_peer
@pytest.mark.parametrize("seed", COST_SEEDS)
def test_random_cost_instances_agree_with_set_partitioning(seed: int) -> None:
    inst = _expressible(seed)
    assert inst is not None
    peer = route(inst, "vrpsolver", time_limit_s=10.0)
    sp = route(inst, "sp", time_limit_s=10.0)
    assert peer.info.termination in (Termination.OPTIMAL, Termination.INFEASIBLE)
    if sp.info.termination is Termination.INFEASIBLE:
        assert peer.info.termination is Termination.INFEASIBLE
        with pytest.raises(ValueError, match="infeasible"):
            optimum(inst)  # the brute force agrees
        return
    assert sp.info.proven_optimal
    assert peer.info.proven_optimal, peer.info.summary()
    assert peer.value.feasible
    assert peer.value.cost == pytest.approx(sp.value.cost, rel=1e-6, abs=1e-9)
    assert peer.value.cost == pytest.approx(optimum(inst)[2], rel=1e-6, abs=1e-9)
    assert peer.info.gap is not None and peer.info.gap <= 1e-5


@needs_peer
@pytest.mark.parametrize("seed", COST_SEEDS[:8])
def test_an_arc_energy_that_cannot_bind_is_solved_without_capacity(seed: int) -> None:
    inst = _expressible(seed)
    assert inst is not None
    energy = 3.0 * inst.travel_time + 2.0 * inst.service[None, :]  # the UAV's, per arc
    np.fill_diagonal(energy, 0.0)
    loose = dataclasses.replace(inst, resource=energy, capacity=float(energy.max(axis=0).sum()))
    assert peer_model(loose).mapping == "unbinding"
    with pytest.raises(InputError, match="cannot express the instance"):
        peer_model(dataclasses.replace(loose, capacity=0.5 * loose.capacity))
    peer = route(loose, "vrpsolver", time_limit_s=10.0)
    sp = route(loose, "sp", time_limit_s=10.0)
    assert peer.info.termination is sp.info.termination
    assert peer.info.time_limit_s == 10.0
    if sp.info.proven_optimal:
        assert peer.value.cost == pytest.approx(sp.value.cost, rel=1e-6, abs=1e-9)


class _EndingModel:
    """A stand-in for the peer's model whose solve ends its process, or never returns."""

    def __init__(self, how: str) -> None:
        self.how = how

    def solve(self) -> None:
        import os
        import time

        os.write(1, b"RCSP error: a stand-in's last words\n")  # as the C library writes
        if self.how == "exit":
            os._exit(3)
        time.sleep(60)


@needs_peer
@pytest.mark.parametrize("how", ["exit", "hang"])
def test_a_peer_that_ends_its_process_is_an_error_of_the_run(
    monkeypatch: pytest.MonkeyPatch, how: str
) -> None:
    """BaPCod exits its process on some internal errors (seen: exit code 1 on a
    3-customer instance); the solve runs in a child process, so the caller gets an
    'error' result naming it, and goes on. A child that never answers is stopped."""
    import multiprocessing

    from milp_uav.routing import vrpsolver_router

    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("the peer is solved in-process where the OS cannot fork")
    monkeypatch.setattr(vrpsolver_router, "_build_model", lambda *a: _EndingModel(how))
    monkeypatch.setattr(vrpsolver_router, "CHILD_GRACE_S", 1.0)
    sol = route(_line(3), "vrpsolver", time_limit_s=1.0)
    assert sol.info.termination == Termination.ERROR
    assert not sol.info.has_solution and len(sol.routes) == 0
    if how == "exit":
        assert "exit code 3" in sol.info.message
        assert "a stand-in's last words" in sol.info.message
    else:
        assert "stopped" in sol.info.message
