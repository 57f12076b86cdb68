"""P4 by VRPSolverEasy, a peer exact router (BaPCod's branch-cut-and-price on CLP).

:func:`solve_vrpsolver` hands a cost-only instance to VRPSolverEasy (version 0.1.3,
the optional extra ``milp-uav[peer]``; 0.1.4's wheel lacks its shared library), then
re-evaluates the routes it returns on the instance. It is a second, independent exact
solver to hold the project's own exact routers against.

Which instances
---------------
Only those it expresses exactly: ``objective == "cost"`` (every customer served, least
cost), at most :data:`MAX_CUSTOMERS` customers, and a resource that is either

- ``"unbinding"``: no route can use more than the capacity (the sum, over the depot and
  every customer, of the largest resource of an arc into it is within the capacity; a
  zero resource matrix for one), so the peer gets no capacity at all; or
- ``"demand"``: each column of ``resource`` constant off the diagonal (the demand of the
  arc's head, Solomon), with whole-number demands (VRPSolverEasy's demands and capacity
  are integers); a constant resource into the depot is used once per route and taken
  off the capacity, which is then rounded down (exact for whole demands).

Anything else (the lexicographic UAV instances above all) raises
:class:`~milp_uav.errors.InputError` with one line that names the reason.

Times
-----
The peer takes floats. Each link's time is the service at its tail plus the travel, the
points' own service times are zero, and the customers' windows bound the service start
(the arrival, waiting allowed): the instance's conventions exactly, whatever the peer's
own service convention. The vehicles leave the depot at ``ready[0]`` and are back by
the horizon. The solve runs in a scratch working directory (BaPCod writes a file
there), its output kept in ``details["peer_log"]`` unless ``log`` lets it through, and
in a forked child process where the OS can fork: BaPCod ends its process on some
internal errors, which then give an ``error`` result naming the exit code and the
peer's last line instead of ending the caller's process.

Outcome
-------
The peer's status maps onto the record: "optimal" only when it says so
(``OPTIMAL_SOL_FOUND``), with its best lower bound (never above the cost found) and the
gap; a solution found within the time limit but not proven is ``FEASIBLE``; no solution
better than the (strict) upper bound given is a proof of infeasibility. Routes that
break the instance give status ``NONE`` with the violations in the message.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.problems.routing import (
    FEASIBILITY_TOL,
    RoutingInstance,
    evaluate_routes,
    unreachable_customers,
)
from milp_uav.result import SolutionStatus, SolveInfo, Termination
from milp_uav.routing.base import RoutingSolution

INSTALL_MESSAGE = "the 'vrpsolver' router needs VRPSolverEasy 0.1.3: pip install 'milp-uav[peer]'"
# VRPSolverEasy refuses customer ids above this
MAX_CUSTOMERS = 1022
# its integers (capacity, demands) go to C ints
MAX_INTEGER = 2**31 - 1
# VRPSolverEasy's solution statuses (``VRPSolverEasy.src.constants``)
OPTIMAL_SOL_FOUND = 0
BETTER_SOL_FOUND = 1
BETTER_SOL_DOES_NOT_EXISTS = 2
BETTER_SOL_NOT_FOUND = 3
INFEASIBLE = -2
METHOD = "vrpsolver"
# How long past its own time limit the peer's process may take to answer.
CHILD_GRACE_S = 30.0


@dataclass(frozen=True)
class VrpSolverOptions:
    """The time limit of :func:`solve_vrpsolver`, and whether to show the peer's log."""

    time_limit_s: float = 60.0
    log: bool = False  # BaPCod's output; otherwise it is kept in details["peer_log"]

    def __post_init__(self) -> None:
        t = self.time_limit_s
        if (
            isinstance(t, bool)
            or not isinstance(t, int | float)
            or not (math.isfinite(t) and t > 0)
        ):
            raise InputError(
                f"VrpSolverOptions.time_limit_s: expected a positive number, got {t!r}"
            )


@dataclass(frozen=True)
class PeerModel:
    """What the peer is given: demands and capacity (integers), and why they are exact."""

    mapping: str
    demand: list[int]  # per node, 0 for the depot
    capacity: int
    upper_bound: float


def _import_peer() -> Any:
    try:
        from VRPSolverEasy.src import solver
    except ImportError:
        raise InputError(INSTALL_MESSAGE) from None
    return solver


def _refuse(instance: RoutingInstance, reason: str) -> InputError:
    return InputError(
        f"VRPSolverEasy cannot express the instance {instance.name!r}: {reason}; "
        "use the 'sp' or 'milp' router"
    )


def peer_model(instance: RoutingInstance) -> PeerModel:
    """The exact peer model of ``instance`` (see the module docstring), or InputError."""
    if instance.objective != "cost":
        raise _refuse(instance, f"its objective is {instance.objective!r}, not 'cost'")
    n = instance.n_nodes
    if n - 1 > MAX_CUSTOMERS:
        raise _refuse(instance, f"{n - 1} customers, more than {MAX_CUSTOMERS}")
    off = ~np.eye(n, dtype=bool)
    into = np.where(off, instance.resource, 0.0).max(axis=0) if n > 1 else np.zeros(1)
    bound = _upper_bound(instance)
    if float(into.sum()) <= instance.capacity + FEASIBILITY_TOL:
        return PeerModel("unbinding", [0] * n, 1, bound)
    constant = all(np.allclose(np.delete(instance.resource[:, k], k), into[k]) for k in range(n))
    if not constant:
        raise _refuse(
            instance,
            "its resource may bind and is not a node demand (resource[i, j] depends on i)",
        )
    demand = np.rint(into)
    if not np.allclose(demand, into, rtol=0.0, atol=1e-9) or demand.max() > MAX_INTEGER:
        raise _refuse(instance, "its demands are not whole numbers below 2**31")
    capacity = math.floor(instance.capacity - float(into[0]) + FEASIBILITY_TOL)
    demand[0] = 0
    return PeerModel("demand", [int(d) for d in demand], min(max(capacity, 0), MAX_INTEGER), bound)


def _upper_bound(instance: RoutingInstance) -> float:
    """A cost above every route set (one arc out of each customer, n out of the depot)."""
    n = instance.n_nodes - 1
    cost = instance.cost.copy()
    np.fill_diagonal(cost, 0.0)
    worst = n * (instance.fixed_vehicle_cost + float(cost[0].max())) + float(
        cost[1:].max(axis=1).sum()
    )
    return 1.0 + 1.01 * worst


def solve_vrpsolver(
    instance: RoutingInstance, options: VrpSolverOptions | None = None
) -> RoutingSolution:
    """Route ``instance`` with VRPSolverEasy; see the module docstring.

    Raises :class:`InputError` when VRPSolverEasy is not installed or cannot express the
    instance; a run that finds nothing returns no routes and status ``NONE``.
    """
    opts = options if options is not None else VrpSolverOptions()
    peer = _import_peer()
    data = peer_model(instance)
    started = time.perf_counter()
    details: dict[str, Any] = {"mapping": data.mapping, "capacity_given": data.capacity}
    n = instance.n_nodes
    fleet = instance.max_vehicles if instance.max_vehicles is not None else n - 1
    why = _proven_infeasible(instance, data, fleet)
    if n == 1 or why:
        done = n == 1
        info = SolveInfo(
            METHOD,
            Termination.OPTIMAL if done else Termination.INFEASIBLE,
            SolutionStatus.OPTIMAL if done else SolutionStatus.NONE,
            objective=0.0 if done else None,
            best_bound=0.0 if done else None,
            gap=0.0 if done else None,
            runtime_s=time.perf_counter() - started,
            time_limit_s=opts.time_limit_s,
            message="no customer" if done else why,
            details=details,
        )
        return RoutingSolution.of(instance, [], info)
    outcome = _solve_apart(peer, instance, data, fleet, opts)
    details.update(peer_status=outcome.status, peer_message=outcome.message)
    if outcome.log:
        details["peer_log"] = outcome.log[-2000:]
    return _result(instance, outcome, details, started, opts)


@dataclass(frozen=True)
class PeerOutcome:
    """What a peer solve returned, as plain values (it crosses a process boundary)."""

    status: int
    message: str
    found: bool
    routes: list[tuple[int, ...]]
    best_lb: float | None
    nodes: int | None
    log: str = ""
    died: str = ""  # why the solving process ended without an answer, if it did


def _outcome(model: Any) -> PeerOutcome:
    status = int(model.status)
    found = status in (OPTIMAL_SOL_FOUND, BETTER_SOL_FOUND) and bool(model.solution.is_defined())
    routes = [tuple(int(p) for p in r.point_ids if int(p) != 0) for r in model.solution.routes]
    lb = nodes = None
    if status in (OPTIMAL_SOL_FOUND, BETTER_SOL_FOUND, BETTER_SOL_NOT_FOUND):
        lb = float(model.statistics.best_lb)
        nodes = int(model.statistics.nb_branch_and_bound_nodes)
    return PeerOutcome(status, str(model.message), found, routes, lb, nodes)


def _solve_apart(
    peer: Any, instance: RoutingInstance, data: PeerModel, fleet: int, opts: VrpSolverOptions
) -> PeerOutcome:
    """Build and solve the peer's model in a child process where the OS can fork.

    BaPCod ends its process on some internal errors (``RCSP error: construction of
    rank-1 cut rowset is buggy!``, seen on a 3-customer instance, exit code 1): in a
    child, that is an error of this run, not the end of the caller's process.
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        return _solve_here(peer, instance, data, fleet, opts)
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    with tempfile.TemporaryDirectory(prefix="vrpsolver-") as scratch:
        child = context.Process(
            target=_child_solve,
            args=(send, peer, instance, data, fleet, opts, scratch),
            daemon=True,
        )
        child.start()
        send.close()
        answer: PeerOutcome | None = None
        try:
            # the peer keeps its own time limit; the wait allows for its start and end
            if receive.poll(opts.time_limit_s + CHILD_GRACE_S):
                answer = receive.recv()
        except EOFError:
            answer = None  # the child ended without sending
        finally:
            child.join(timeout=5.0)
            if child.is_alive():
                child.kill()
                child.join()
            receive.close()
        if answer is not None:
            return answer
        # the child's output so far, which names the peer's last error
        log_file = Path(scratch) / "output.log"
        log = log_file.read_bytes().decode("utf-8", "replace") if log_file.exists() else ""
    code = child.exitcode
    last = next((line for line in reversed(log.splitlines()) if line.strip()), "")
    died = (
        f"VRPSolverEasy's process ended with exit code {code}"
        if code is not None and code >= 0
        else f"VRPSolverEasy's process was stopped (signal {-code if code else '?'})"
    )
    died += f" ({last.strip()[:200]})" if last else ""
    return PeerOutcome(-99, died, False, [], None, None, log=log, died=died)


def _solve_here(
    peer: Any,
    instance: RoutingInstance,
    data: PeerModel,
    fleet: int,
    opts: VrpSolverOptions,
    scratch: str | None = None,
) -> PeerOutcome:
    """Build and solve the peer's model in this process; its outcome and log."""
    model = _build_model(peer, instance, data, fleet, opts)
    with _sandbox(not opts.log, scratch) as captured:
        model.solve()
    return dataclasses.replace(_outcome(model), log=captured[0] if captured else "")


def _child_solve(
    send: Any,
    peer: Any,
    instance: RoutingInstance,
    data: PeerModel,
    fleet: int,
    opts: VrpSolverOptions,
    scratch: str,
) -> None:
    send.send(_solve_here(peer, instance, data, fleet, opts, scratch))
    send.close()


def _proven_infeasible(instance: RoutingInstance, data: PeerModel, fleet: int) -> str:
    """Why no route set serves every customer, when a simple argument proves it, else ''."""
    if instance.n_nodes == 1:
        return ""
    if fleet == 0:
        return "infeasible: the fleet limit is 0"
    lost = unreachable_customers(instance)
    if lost:
        j = min(lost)
        return f"infeasible: customer {j} cannot be served ({lost[j]})"
    if sum(data.demand) > fleet * data.capacity:  # the peer refuses such a model
        return f"infeasible: the demand exceeds {fleet} vehicles' capacity"
    return ""


def _build_model(
    peer: Any, instance: RoutingInstance, data: PeerModel, fleet: int, opts: VrpSolverOptions
) -> Any:
    """The VRPSolverEasy model of ``instance``: node ids are the instance's."""
    n = instance.n_nodes
    depart, horizon = float(instance.ready[0]), float(instance.horizon)
    model = peer.Model()
    model.add_vehicle_type(
        id=1,
        start_point_id=0,
        end_point_id=0,
        max_number=int(fleet),
        capacity=data.capacity,
        fixed_cost=float(instance.fixed_vehicle_cost),
        var_cost_dist=1.0,
        tw_begin=depart,
        tw_end=max(horizon, depart),
    )
    model.add_depot(id=0, tw_begin=depart, tw_end=max(horizon, depart))
    for j in range(1, n):
        ready, due = float(instance.ready[j]), float(instance.due[j])
        model.add_customer(
            id=j,
            demand=data.demand[j],
            service_time=0.0,
            tw_begin=ready,
            tw_end=due,  # every window is open: a closed one is refused as infeasible first
        )
    step = instance.service[:, None] + instance.travel_time
    for a in range(n):
        for b in range(n):
            if a != b:
                model.add_link(
                    start_point_id=a,
                    end_point_id=b,
                    is_directed=True,
                    distance=float(instance.cost[a, b]),
                    time=float(step[a, b]),
                )
    model.set_parameters(
        time_limit=float(opts.time_limit_s),
        upper_bound=data.upper_bound,
        print_level=0 if opts.log else -2,
    )
    return model


@contextmanager
def _sandbox(capture: bool, directory: str | None = None) -> Iterator[list[str]]:
    """Run the C library in a scratch directory, its stdout and stderr into the list
    (and into ``output.log`` there: ``directory`` is the caller's, else a temporary one).

    BaPCod writes its branch-and-price tree (``BaPTree.dot``) into the working
    directory, so the process's working directory is a temporary one during the solve
    (process-wide where the solve is not in a child process: do not route with this
    router from two threads at once there).
    """
    out: list[str] = []
    here = Path.cwd()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)] if capture else []
    with contextlib.ExitStack() as stack:
        scratch = directory or stack.enter_context(tempfile.TemporaryDirectory(prefix="vrpsolver-"))
        sink = Path(scratch) / "output.log"
        try:
            os.chdir(scratch)
            if capture:
                with sink.open("wb") as f:
                    os.dup2(f.fileno(), 1)
                    os.dup2(f.fileno(), 2)
            yield out
        finally:
            for fd, saved_fd in zip((1, 2), saved, strict=False):
                os.dup2(saved_fd, fd)
                os.close(saved_fd)
            os.chdir(here)
            if capture:
                out.append(sink.read_bytes().decode("utf-8", "replace"))


def _result(
    instance: RoutingInstance,
    outcome: PeerOutcome,
    details: dict[str, Any],
    started: float,
    opts: VrpSolverOptions,
) -> RoutingSolution:
    """The solution of a solved peer model, re-evaluated on the instance."""
    status, found = outcome.status, outcome.found
    routes = [r for r in outcome.routes if r] if found else []
    value = evaluate_routes(instance, routes)
    bound = None
    if outcome.best_lb is not None:
        bound = outcome.best_lb if math.isfinite(outcome.best_lb) else None
        details["peer_nodes"] = outcome.nodes
    message = ""
    if outcome.died:
        termination = Termination.ERROR
        message = outcome.died
    elif status in (INFEASIBLE, BETTER_SOL_DOES_NOT_EXISTS):
        termination = Termination.INFEASIBLE
        message = "infeasible: no route set serves every customer"
        bound = None
    elif status == OPTIMAL_SOL_FOUND and found:
        termination = Termination.OPTIMAL
    elif status in (BETTER_SOL_FOUND, BETTER_SOL_NOT_FOUND):
        termination = Termination.TIME_LIMIT
        message = "" if found else "no solution found within the time limit"
    else:
        termination = Termination.ERROR
        message = f"VRPSolverEasy status {status}: {' '.join(outcome.message.split())}"
    solution_status = SolutionStatus.NONE
    if found and value.feasible:
        optimal = termination is Termination.OPTIMAL
        solution_status = SolutionStatus.OPTIMAL if optimal else SolutionStatus.FEASIBLE
    elif found:
        # never hidden, never claimed: the peer's routes do not hold on the instance
        termination = Termination.ERROR
        message = "the peer's routes break the instance: " + "; ".join(value.violations[:5])
    objective = value.cost if solution_status is not SolutionStatus.NONE else None
    gap = None
    if objective is not None and bound is not None:
        bound = min(bound, objective)  # a bound above a feasible cost is the peer's rounding
        gap = (objective - bound) / abs(objective) if objective else 0.0
    info = SolveInfo(
        METHOD,
        termination,
        solution_status,
        objective=objective,
        best_bound=bound,
        gap=gap,
        runtime_s=time.perf_counter() - started,
        time_limit_s=opts.time_limit_s,
        message=message,
        details=details,
    )
    return RoutingSolution.of(instance, routes, info)
