"""Scaling benchmark (issue 17): 2,000 to 128,000 sensors at constant density, every stage timed.

The field is square, side 5 km * sqrt(M / 2000) (the paper's density: 2,000 sensors per
25 km^2), the rest of the scenario is the paper's Table I. Docks (``--docks``):

- ``grid``: a dock at the centre of every 5 km cell (``field.dock_grid_m``, one per
  25 km^2: 1, 4, 16 and 64 docks at 2,000, 8,000, 32,000 and 128,000 sensors);
- ``one``: one dock at the centre of the field (the paper's setting, grown).

Each (M, docks) run is its own process, so its peak memory is its own, and a run that
passes ``--wall-limit`` is killed and recorded as over time (with the stage it was in).
Inside a run each stage is timed alone through the package's public functions, so a
rerun measures whatever the package does then:

1. ``field``: :func:`milp_uav.field.generate_field`;
2. ``clustering``: :func:`milp_uav.clustering.cluster` with ``--clustering``;
3. ``instance``: :func:`milp_uav.problems.uav.uav_multi_depot_instance` over its CHs;
4. ``routing``: :func:`milp_uav.routing.multi_depot.route_from_depots` with ``--router``;
5. ``document`` and ``check``: the solution document
   (:func:`milp_uav.pipeline.documented_plan`, as ``run_pipeline`` builds it) and the
   independent checker; with several docks, when the document or the checker handles
   one dock only, the row says so instead (``check = not available for several docks``).

Rows (``results.csv`` and ``results.json`` beside this file, merged by (M, docks,
pipeline) so a partial rerun updates its rows only): CHs, CHs some dock reaches, CHs
served, the share served among the reachable, UAVs, energy, the routing record
(termination, status, objective, bound, gap), depot components and how many are coupled,
each stage's time and the peak memory after it, the whole run's wall time and peak RSS.

    nice python benchmarks/scale/run.py --sizes 2000,8000,32000 --docks both
    python benchmarks/scale/report.py
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import command_line, machine_info  # noqa: E402

SIZES = (2000, 8000, 32000, 128000)
DOCKS = ("grid", "one")
STAGES = ("field", "clustering", "instance", "routing", "document", "check")
# the paper's density: 2,000 sensors on 5 x 5 km
BASE_SENSORS = 2000
BASE_SIDE_M = 5000.0
KEY = ("sensors", "docks", "pipeline")
FIELDS = [
    *KEY,
    "side_m",
    "n_docks",
    "outcome",
    "chs",
    "chs_reachable",
    "chs_served",
    "served_share",
    "sensors_in_served_chs",
    "uavs",
    "energy_kj",
    "routing_termination",
    "routing_status",
    "routing_objective",
    "routing_bound",
    "routing_gap",
    "routing_proven",
    "components",
    "coupled",
    "check",
    "check_detail",
    "violations",
    "imports_s",
    *(f"{s}_s" for s in STAGES),
    *(f"{s}_peak_mb" for s in STAGES),
    "wall_s",
    "peak_mb",
    "stage_at_end",
    "routing_time_limit_s",
    "workers",
    "dock_grid_m",
    "error",
]


def side_m(sensors: int) -> float:
    """The side of the square field holding ``sensors`` at the paper's density."""
    return BASE_SIDE_M * math.sqrt(sensors / BASE_SENSORS)


def scenario_of(sensors: int, docks: str, dock_grid_m: float) -> Any:
    """The paper's scenario on the grown square field with the chosen docks."""
    from milp_uav.scenario import Scenario

    side = side_m(sensors)
    changes: dict[str, Any] = {
        "field.n_sensors": sensors,
        "field.width_m": side,
        "field.height_m": side,
    }
    if docks == "grid":
        changes["field.dock_grid_m"] = dock_grid_m
    return Scenario().replace(**changes)


def _peak_mb() -> float:
    """Peak RSS of this process and of any worker processes it waited for, MB."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return round(max(own, workers) / 1024.0, 1)


class _Progress:
    """The row so far, rewritten to a file after each stage (read if the run is killed)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.row: dict[str, Any] = {}
        self.began = time.perf_counter()

    def stage(self, name: str) -> None:
        self.row["stage_at_end"] = name
        self._write()

    def done(self, name: str, seconds: float) -> None:
        self.row[f"{name}_s"] = round(seconds, 6)  # a small field takes microseconds
        self.row[f"{name}_peak_mb"] = _peak_mb()
        self._write()

    def _write(self) -> None:
        if self.path is not None:
            self.path.write_text(json.dumps(self.row))


def _load_solvers() -> None:
    """Import the solver libraries the stages load on first use, so that a stage's time is
    its work and not a one-off import (several seconds on a loaded machine)."""
    import importlib

    for name in (
        "scipy.spatial",
        "highspy",
        "pyomo.environ",
        "ortools.constraint_solver.pywrapcp",
        "cvxpy",
        "clarabel",
    ):
        with contextlib.suppress(ImportError):  # an optional one absent: nothing to load
            importlib.import_module(name)


def run_one(args: argparse.Namespace, sensors: int, docks: str) -> dict[str, Any]:
    """One run in this process: each stage timed, the row of results."""
    began = time.perf_counter()
    from milp_uav.check import check_solution
    from milp_uav.clustering import cluster
    from milp_uav.errors import ScenarioError
    from milp_uav.field import generate_field
    from milp_uav.pipeline import depot_route_records, depot_unvisited_records, documented_plan
    from milp_uav.problems.uav import uav_multi_depot_instance
    from milp_uav.routing.multi_depot import route_from_depots

    _load_solvers()
    progress = _Progress(Path(args.progress) if args.progress else None)
    row = progress.row
    row["imports_s"] = round(time.perf_counter() - began, 3)  # loading the package, not a stage
    scenario = scenario_of(sensors, docks, args.dock_grid_m)
    row["n_docks"] = scenario.field.n_docks

    progress.stage("field")
    t = time.perf_counter()
    field = generate_field(scenario)
    progress.done("field", time.perf_counter() - t)

    progress.stage("clustering")
    t = time.perf_counter()
    clustering = cluster(scenario, field, args.clustering)
    progress.done("clustering", time.perf_counter() - t)
    row["chs"] = clustering.n_chs

    progress.stage("instance")
    t = time.perf_counter()
    members = [clustering.members(c) for c in range(clustering.n_chs)]
    instance = uav_multi_depot_instance(
        scenario,
        clustering.ch_positions,
        ch_packets=field.ch_packets(members),
        ch_deadlines_s=field.ch_deadlines_s(members),
    )
    progress.done("instance", time.perf_counter() - t)
    # untimed: which CHs some dock reaches, asked of the instance (not of the router's record)
    reachable: set[int] = set()
    for d in instance.depots:
        reachable.update(int(j) for j in instance.reachable_from(d))
    row["chs_reachable"] = len(reachable)

    progress.stage("routing")
    t = time.perf_counter()
    solution = route_from_depots(
        instance, args.router, time_limit_s=args.routing_time_limit, workers=args.workers
    )
    progress.done("routing", time.perf_counter() - t)
    info = solution.info
    served = {j for _, r in solution.routes for j in r}
    row.update(
        {
            "chs_served": len(served),
            "served_share": round(len(served) / len(reachable), 4) if reachable else 1.0,
            "sensors_in_served_chs": sum(len(members[j - instance.n_depots]) for j in served),
            "uavs": solution.value.vehicles,
            "energy_kj": round(float(solution.value.cost) / 1e3, 3),
            "routing_termination": info.termination.value,
            "routing_status": info.status.value,
            "routing_objective": info.objective,
            "routing_bound": info.best_bound,
            "routing_gap": info.gap,
            "routing_proven": info.proven_optimal,
            "components": len(info.details.get("components", [])),
            "coupled": sum(len(c["depots"]) > 1 for c in info.details.get("components", [])),
        }
    )
    if served - reachable:
        raise RuntimeError(f"routes serve CHs no dock reaches: {sorted(served - reachable)[:5]}")

    progress.stage("document")
    t = time.perf_counter()
    try:
        planned = documented_plan(
            scenario,
            field,
            clustering,
            info,
            depot_route_records(instance, solution.routes),
            depot_unvisited_records(instance, solution, args.router),
            solution.value.violations,
        )
    except ScenarioError as err:
        if "one dock" not in str(err):
            raise
        row["check"] = "not available for several docks"
        row["check_detail"] = f"document: {err}"[:300]
        return row
    progress.done("document", time.perf_counter() - t)

    progress.stage("check")
    t = time.perf_counter()
    try:
        violations = check_solution(planned.document)
    except ScenarioError as err:
        if "one dock" not in str(err):
            raise
        row["check"] = "not available for several docks"
        row["check_detail"] = f"check: {err}"[:300]
        return row
    progress.done("check", time.perf_counter() - t)
    row["violations"] = len(violations)
    row["check"] = "valid" if not violations else "invalid"
    if violations:
        row["check_detail"] = str(violations[0])[:300]
    return row


def _child(args: argparse.Namespace) -> None:
    sensors_text, docks = args.one.split(",")
    began = time.perf_counter()
    try:
        row = run_one(args, int(sensors_text), docks)
        row["outcome"] = "done"
    except Exception as err:  # a failure is a row, never a lost benchmark
        import traceback

        traceback.print_exc()
        row = {"outcome": "error", "error": f"{type(err).__name__}: {err}"[:300]}
    row["wall_s"] = round(time.perf_counter() - began, 3)
    row["peak_mb"] = _peak_mb()
    print(json.dumps(row, default=float))


def measure(args: argparse.Namespace, sensors: int, docks: str) -> dict[str, Any]:
    """Run one (M, docks) in a child process within the wall limit; its row."""
    with tempfile.TemporaryDirectory() as tmp:
        out, err, progress = (Path(tmp) / n for n in ("out", "err", "progress.json"))
        child = [sys.executable, str(Path(__file__).resolve()), "--one", f"{sensors},{docks}"]
        child += ["--progress", str(progress), *_child_options(args)]
        began = time.perf_counter()
        with out.open("w") as fout, err.open("w") as ferr:
            # its own session: a run killed for time takes its worker processes with it
            proc = subprocess.Popen(child, stdout=fout, stderr=ferr, start_new_session=True)
            usage, killed = _wait(proc, args.wall_limit)
        wall = time.perf_counter() - began
        peak_mb = round(usage.ru_maxrss / 1024.0, 1)
        if killed:
            row = json.loads(progress.read_text()) if progress.exists() else {}
            stage = row.get("stage_at_end", "start")
            row.update(
                {
                    "outcome": "over time",
                    "error": f"killed after {args.wall_limit:g} s, in stage {stage}",
                }
            )
        else:
            lines = out.read_text().strip().splitlines()
            try:
                row = json.loads(lines[-1])
            except (IndexError, json.JSONDecodeError):
                tail = (err.read_text().strip().splitlines() or ["no output"])[-1]
                row = {"outcome": "error", "error": tail[:300]}
        # the parent's measures: the child's wall time and its peak RSS (wait4)
        row["wall_s"] = round(wall, 2)
        row["peak_mb"] = max(peak_mb, float(row.get("peak_mb") or 0.0))
    return row


def _wait(proc: subprocess.Popen[bytes], limit_s: float) -> tuple[Any, bool]:
    """Reap the child with its own resource usage; kill its session past the limit."""
    deadline = time.monotonic() + limit_s
    killed = False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid == proc.pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return usage, killed
        if not killed and time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
        time.sleep(0.05 if limit_s < 5 else 0.5)


def _child_options(args: argparse.Namespace) -> list[str]:
    out = ["--clustering", args.clustering, "--router", args.router]
    out += ["--workers", str(args.workers), "--dock-grid-m", str(args.dock_grid_m)]
    if args.routing_time_limit is not None:
        out += ["--routing-time-limit", str(args.routing_time_limit)]
    return out


def pipeline_name(args: argparse.Namespace) -> str:
    name = f"{args.clustering}+{args.router}"
    if args.routing_time_limit is not None:
        name += f"@{args.routing_time_limit:g}s"
    return name


def merge(out_dir: Path, rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    """Merge rows into results.json / results.csv by (sensors, docks, pipeline)."""
    import csv

    path = out_dir / "results.json"
    old = json.loads(path.read_text()) if path.exists() else {"runs": [], "meta": []}
    by_key = {tuple(str(r.get(k)) for k in KEY): r for r in old["runs"]}
    for r in rows:
        by_key[tuple(str(r.get(k)) for k in KEY)] = r
    runs = sorted(by_key.values(), key=lambda r: (r["pipeline"], r["docks"], int(r["sensors"])))
    metas = [*old.get("meta", []), meta] if meta else old.get("meta", [])
    out_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"runs": runs, "meta": metas}, indent=1, default=float) + "\n")
    with (out_dir / "results.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, FIELDS, extrasaction="ignore")
        writer.writeheader()
        for r in runs:
            writer.writerow({k: _fmt(r.get(k)) for k in FIELDS})


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def main() -> None:
    from milp_uav.clustering import CLUSTERING_METHODS
    from milp_uav.routing import ROUTERS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes", default="2000,8000,32000", help="sensor counts M, comma-separated"
    )
    parser.add_argument("--docks", choices=(*DOCKS, "both"), default="both")
    parser.add_argument("--clustering", choices=CLUSTERING_METHODS, default="algo1")
    parser.add_argument("--router", choices=ROUTERS, default="tabu")
    parser.add_argument(
        "--routing-time-limit",
        type=float,
        default=None,
        help="routing time limit for all docks together, s (default: each router's own per "
        "dock component, as run_pipeline)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes for dock components")
    parser.add_argument("--dock-grid-m", type=float, default=5000.0, help="grid docks' cell side")
    parser.add_argument("--wall-limit", type=float, default=900.0, help="per run, s")
    parser.add_argument("--out-dir", default=str(HERE))
    parser.add_argument("--one", help=argparse.SUPPRESS)  # "M,docks": a child run
    parser.add_argument("--progress", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        _child(args)
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    settings = DOCKS if args.docks == "both" else (args.docks,)
    began = time.perf_counter()
    machine = machine_info()
    pipeline = pipeline_name(args)
    for sensors in sizes:
        for docks in settings:
            key = {"sensors": sensors, "docks": docks, "pipeline": pipeline}
            row = {
                **key,
                "side_m": round(side_m(sensors), 1),
                "routing_time_limit_s": args.routing_time_limit,
                "workers": args.workers,
                "dock_grid_m": args.dock_grid_m if docks == "grid" else None,
                **measure(args, sensors, docks),
            }
            merge(Path(args.out_dir), [row], {})
            shown = {k: row.get(k) for k in ("outcome", "chs", "chs_served", "wall_s", "peak_mb")}
            print(sensors, docks, pipeline, shown, flush=True)
    meta = {
        "command": command_line(),
        "machine": machine,
        "load_at_end": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "total_s": round(time.perf_counter() - began, 1),
    }
    merge(Path(args.out_dir), [], meta)


if __name__ == "__main__":
    main()
