"""The paper's numerical results, Figs. 1-6 (``milp-uav figures``).

- Fig. 1: average number of CHs against the range d_th, over several sensor fields, for
  Algorithm 1, the K-means of Alfattani et al. 2019, HCA and the exact P2 MILP (its best
  solution within the limit, with its proven bounds).
- Fig. 2: one field, Algorithm 1 and Algorithm 1 (Short): clusters and trajectories
  (Tabu search, as in the paper), with the proven optimum of the same routing.
- Figs. 3-4: total energy, CHs visited and UAVs against the battery capacity for Tabu,
  SA, GLS and the proven optimum (set partitioning).
- Figs. 5-6: the same against the deadline for Algorithm 1, Algorithm 1 (Short) and
  Algorithm 1 (Range), routed by Tabu and exactly.

With ``best_plan_s`` > 0 (``milp-uav figures --best-plan S``), Figs. 3-6 also draw the
package's best plan (:func:`milp_uav.planner.best_plan` within S seconds per point: its
own CHs, least-energy speeds, route-aware moves) beside the paper's curves.

Every data point is one cached task (``<out>/cache``): an interrupted run resumes, and
the same tasks run in a local process pool or on a Dask cluster.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from milp_uav.errors import InputError
from milp_uav.scenario import Scenario

FIGURES = (1, 2, 3, 4, 5, 6)
HEURISTIC_ROUTERS = ("tabu", "sa", "gls")
VARIANTS = ("algo1", "algo1-short", "algo1-range")


@dataclass(frozen=True)
class FigureConfig:
    """Grids and limits of the figure sweeps (defaults: the paper's axes)."""

    scenarios: int = 10  # sensor fields averaged in Fig. 1
    routing_fields: int = 1  # fields of Figs. 3-6 (the paper: the one field of Fig. 2)
    ranges_m: tuple[float, ...] = (300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 900.0)
    batteries_mah: tuple[float, ...] = tuple(float(b) for b in range(1000, 3501, 250))
    deadlines_s: tuple[float, ...] = tuple(float(d) for d in range(60, 241, 20))
    heuristic_time_s: float = 3.0
    exact_time_s: float = 60.0
    milp_clustering_time_s: float = 15.0
    range_radius_m: float = 150.0
    best_plan_s: float = 0.0  # > 0: the best plan's curve in Figs. 3-6, this budget a point

    def __post_init__(self) -> None:
        if self.scenarios < 1:
            raise InputError(f"--scenarios: must be >= 1, got {self.scenarios}")
        if self.routing_fields < 1:
            raise InputError(f"--routing-fields: must be >= 1, got {self.routing_fields}")
        for name in ("heuristic_time_s", "exact_time_s", "milp_clustering_time_s"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name}: must be a positive number of seconds")
        if not self.best_plan_s >= 0:
            raise InputError(
                f"--best-plan: must be 0 (none) or a number of seconds, got {self.best_plan_s!r}"
            )


def figure_tasks(scenario: Scenario, figures: list[int], config: FigureConfig) -> list[Any]:
    """The cached tasks that produce the requested figures."""
    from milp_uav.experiments.sweep import Task

    base = scenario.to_dict()
    conf = asdict(config)
    tasks = []
    best = f"-best{config.best_plan_s:g}" if config.best_plan_s > 0 else ""
    # fields: the scenario's own seed first (Fig. 2's field), then the next ones
    seeds = [scenario.seed + i for i in range(config.scenarios)]
    routing_seeds = (
        seeds[: config.routing_fields]
        if config.routing_fields <= len(seeds)
        else [scenario.seed + i for i in range(config.routing_fields)]
    )
    if 1 in figures:
        for seed in seeds:
            for r in config.ranges_m:
                tasks.append(
                    Task(
                        f"fig1-seed{seed}-range{r:g}-milp{config.milp_clustering_time_s:g}",
                        {
                            "kind": "fig1",
                            "scenario": base,
                            "seed": seed,
                            "range_m": r,
                            "config": conf,
                        },
                    )
                )
    if 2 in figures:
        tasks.append(
            Task(
                f"fig2-seed{scenario.seed}-t{config.heuristic_time_s:g}",
                {"kind": "fig2", "scenario": base, "seed": scenario.seed, "config": conf},
            )
        )
    if 3 in figures or 4 in figures:
        for seed in routing_seeds:
            for b in config.batteries_mah:
                tasks.append(
                    Task(
                        f"fig34-seed{seed}-battery{b:g}-t{config.heuristic_time_s:g}{best}",
                        {
                            "kind": "fig34",
                            "scenario": base,
                            "seed": seed,
                            "battery_mah": b,
                            "config": conf,
                        },
                    )
                )
    if 5 in figures or 6 in figures:
        for seed in routing_seeds:
            for d in config.deadlines_s:
                for variant in VARIANTS:
                    tasks.append(
                        Task(
                            f"fig56-seed{seed}-deadline{d:g}-{variant}-t{config.heuristic_time_s:g}"
                            + (best if variant == "algo1" else ""),
                            {
                                "kind": "fig56",
                                "scenario": base,
                                "seed": seed,
                                "deadline_s": d,
                                "variant": variant,
                                "config": conf,
                            },
                        )
                    )
    return tasks


def _summary(solution: Any, energy_j: float | None = None) -> dict[str, Any]:
    value = solution.value
    return {
        "served": value.served,
        "uavs": value.vehicles,
        "energy_kj": (value.cost if energy_j is None else energy_j) / 1e3,
        "feasible": value.feasible,
        "termination": solution.info.termination.value,
        "runtime_s": solution.info.runtime_s,
    }


def figure_worker(payload: dict[str, Any]) -> dict[str, Any]:
    """Compute one data point of a figure."""
    kind = payload["kind"]
    fields: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in payload["config"].items()
    }
    config = FigureConfig(**fields)
    scenario = Scenario.from_dict(payload["scenario"]).replace(seed=payload["seed"])
    if kind == "fig1":
        return _fig1_point(scenario.replace(range_m=payload["range_m"]), config)
    if kind == "fig2":
        return _fig2_point(scenario, config)
    if kind == "fig34":
        return _routing_point(scenario, "algo1", config, battery_mah=payload["battery_mah"])
    if kind == "fig56":
        return _routing_point(
            scenario, payload["variant"], config, deadline_s=payload["deadline_s"]
        )
    raise ValueError(f"unknown figure task {kind!r}")


def _fig1_point(scenario: Scenario, config: FigureConfig) -> dict[str, Any]:
    from milp_uav.clustering import cluster
    from milp_uav.field import generate_field

    field = generate_field(scenario)
    out: dict[str, Any] = {"range_m": scenario.cluster.range_m, "seed": scenario.seed}
    for method in ("algo1", "kmeans", "hca", "milp"):
        start = time.perf_counter()
        options = {"time_limit_s": config.milp_clustering_time_s} if method == "milp" else {}
        c = cluster(scenario, field, method, **options)
        out[method] = {"chs": c.n_chs, "seconds": time.perf_counter() - start}
        if method == "milp" and c.info is not None:
            out[method].update(
                {
                    "bound": c.info.best_bound,
                    "continuous_bound": c.info.details.get("continuous_bound"),
                    "termination": c.info.termination.value,
                }
            )
    return out


def _fig2_point(scenario: Scenario, config: FigureConfig) -> dict[str, Any]:
    from milp_uav.check import check_solution
    from milp_uav.pipeline import run_pipeline

    out: dict[str, Any] = {"seed": scenario.seed}
    for variant in ("algo1", "algo1-short"):
        result = run_pipeline(
            scenario, variant, "tabu", routing_time_limit_s=config.heuristic_time_s
        )
        exact = run_pipeline(scenario, variant, "sp", routing_time_limit_s=config.exact_time_s)
        for label, res in (("tabu", result), ("sp", exact)):
            doc = res.document
            out[f"{variant}/{label}"] = {
                "chs": len(doc.cluster_heads),
                "uavs": doc.totals.uavs_used,
                "served": doc.totals.chs_visited,
                "energy_kj": doc.totals.energy_j / 1e3,
                "valid": not check_solution(doc),
                "document": doc.to_dict() if label == "tabu" else None,
            }
    return out


def _routing_point(
    scenario: Scenario, variant: str, config: FigureConfig, **changes: float
) -> dict[str, Any]:
    from milp_uav.experiments.fields import clustered_field
    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.routing import route
    from milp_uav.routing.hover import route_with_hover_range

    method = "algo1-short" if variant == "algo1-short" else "algo1"
    _, clustering = clustered_field(scenario, method)
    routed = scenario.replace(**changes)
    out: dict[str, Any] = {
        "seed": scenario.seed,
        "variant": variant,
        **changes,
        "chs": clustering.n_chs,
    }
    if variant == "algo1-range":
        ranged = routed.replace(hover_radius_m=config.range_radius_m)
        for router, limit in (("tabu", config.heuristic_time_s), ("sp", config.exact_time_s)):
            result = route_with_hover_range(
                ranged, clustering.ch_positions, router, rounds=1, time_limit_s=limit
            )
            out[router] = _summary(result.solution, result.energy_j)
            out[router].update(
                {"served": sum(len(r) for r in result.routes), "uavs": len(result.routes)}
            )
        return out
    instance = uav_routing_instance(routed, clustering.ch_positions)
    routers = HEURISTIC_ROUTERS if "battery_mah" in changes else ("tabu",)
    best = None
    for router in routers:
        sol = route(instance, router, time_limit_s=config.heuristic_time_s)
        out[router] = _summary(sol)
        if sol.value.feasible and (best is None or sol.lex < best.lex):
            best = sol
    exact = route(instance, "sp", time_limit_s=config.exact_time_s, warm_start=best)
    out["sp"] = _summary(exact)
    out["sp"]["proven"] = exact.info.proven_optimal
    if config.best_plan_s > 0 and variant == "algo1":
        out["best"] = _best_plan_point(routed, config.best_plan_s)
    return out


def _best_plan_point(scenario: Scenario, budget_s: float) -> dict[str, Any]:
    """The best plan's point: its own CHs (their count in ``chs``), UAVs, energy."""
    from milp_uav.planner import BestPlanOptions, best_plan

    result = best_plan(scenario, BestPlanOptions(budget_s))
    doc = result.document
    routing = doc.solver["routing"]
    return {
        "served": doc.totals.chs_visited,
        "uavs": doc.totals.uavs_used,
        "energy_kj": doc.totals.energy_j / 1e3,
        "feasible": True,
        "termination": routing.termination.value,
        "runtime_s": result.timings_s.get("total", 0.0),
        "chs": len(doc.cluster_heads),
    }


@dataclass(frozen=True)
class FiguresRun:
    files: list[Path]
    seconds: float
    ran: int
    skipped: int
    failed: int
    interrupted: bool


def run_figures(
    scenario: Scenario,
    figures: list[int],
    config: FigureConfig,
    out: Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
) -> FiguresRun:
    """Compute (or resume) the figures' data, then write their CSVs and PNGs into ``out``."""
    from milp_uav.experiments.figure_plots import (
        write_fig1,
        write_fig2,
        write_fig34,
        write_fig56,
    )
    from milp_uav.experiments.sweep import run_sweep

    bad = [f for f in figures if f not in FIGURES]
    if bad:
        raise InputError(f"--fig: figures are numbered 1 to 6, got {bad}")
    tasks = figure_tasks(scenario, figures, config)
    report = run_sweep(
        tasks,
        figure_worker,
        out / "cache",
        jobs=jobs,
        scheduler=scheduler,
        description="figure data points",
    )
    files: list[Path] = []
    kind_of = {task.key: task.payload["kind"] for task in tasks}
    by_kind: dict[str, list[dict[str, Any]]] = {}
    for result in report.results:
        if result.get("ok", True):
            by_kind.setdefault(kind_of[result["task_key"]], []).append(result)
    if 1 in figures and by_kind.get("fig1"):
        files += write_fig1(by_kind["fig1"], out)
    if 2 in figures and by_kind.get("fig2"):
        files += write_fig2(by_kind["fig2"][0], out)
    if (3 in figures or 4 in figures) and by_kind.get("fig34"):
        files += write_fig34(by_kind["fig34"], out, figures)
    if (5 in figures or 6 in figures) and by_kind.get("fig56"):
        files += write_fig56(by_kind["fig56"], out, figures)
    return FiguresRun(
        files, report.seconds, report.ran, report.skipped, report.failed, report.interrupted
    )
