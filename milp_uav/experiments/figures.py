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

Every data point is one cached task (``<out>/cache``): an interrupted run resumes, and
the same tasks run in a local process pool or on a Dask cluster.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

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

    def __post_init__(self) -> None:
        if self.scenarios < 1:
            raise InputError(f"--scenarios: must be >= 1, got {self.scenarios}")
        if self.routing_fields < 1:
            raise InputError(f"--routing-fields: must be >= 1, got {self.routing_fields}")
        for name in ("heuristic_time_s", "exact_time_s", "milp_clustering_time_s"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name}: must be a positive number of seconds")


def figure_tasks(scenario: Scenario, figures: list[int], config: FigureConfig) -> list[Any]:
    """The cached tasks that produce the requested figures."""
    from milp_uav.experiments.sweep import Task

    base = scenario.to_dict()
    conf = asdict(config)
    tasks = []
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
                        f"fig34-seed{seed}-battery{b:g}-t{config.heuristic_time_s:g}",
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
                            f"fig56-seed{seed}-deadline{d:g}-{variant}-t{config.heuristic_time_s:g}",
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
    return out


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
        files += _write_fig1(by_kind["fig1"], out)
    if 2 in figures and by_kind.get("fig2"):
        files += _write_fig2(by_kind["fig2"][0], out)
    if (3 in figures or 4 in figures) and by_kind.get("fig34"):
        files += _write_fig34(by_kind["fig34"], out, figures)
    if (5 in figures or 6 in figures) and by_kind.get("fig56"):
        files += _write_fig56(by_kind["fig56"], out, figures)
    return FiguresRun(
        files, report.seconds, report.ran, report.skipped, report.failed, report.interrupted
    )


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> Path:
    import csv
    import io

    from milp_uav.io import write_text_atomic

    buffer = io.StringIO()
    fields = list(rows[0]) if rows else []
    writer = csv.DictWriter(buffer, fields)
    writer.writeheader()
    writer.writerows(rows)
    return write_text_atomic(path, buffer.getvalue())


def _band(ax: Any, xs: list[float], values: list[list[float]], label: str, **style: Any) -> None:
    mean = [float(np.mean(v)) if v else np.nan for v in values]
    line = ax.plot(xs, mean, marker="o", ms=3, label=label, **style)[0]
    if any(len(v) > 1 for v in values):
        ax.fill_between(
            xs,
            [float(np.min(v)) if v else np.nan for v in values],
            [float(np.max(v)) if v else np.nan for v in values],
            color=line.get_color(),
            alpha=0.12,
        )


def _write_fig1(results: list[dict[str, Any]], out: Path) -> list[Path]:
    from milp_uav.plots import _pyplot, save_figure

    rows = []
    for r in results:
        row = {"seed": r["seed"], "range_m": r["range_m"]}
        for m in ("algo1", "kmeans", "hca", "milp"):
            row[f"{m}_chs"] = r[m]["chs"]
        row["milp_bound"] = r["milp"].get("bound")
        row["continuous_bound"] = r["milp"].get("continuous_bound")
        rows.append(row)
    rows.sort(key=lambda x: (x["range_m"], x["seed"]))
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ranges = sorted({row["range_m"] for row in rows})
    labels = {
        "algo1": "Algorithm 1",
        "kmeans": "K-means (Alfattani 2019)",
        "hca": "HCA",
        "milp": "exact MILP (best found)",
    }
    for m, label in labels.items():
        _band(
            ax, ranges, [[x[f"{m}_chs"] for x in rows if x["range_m"] == r] for r in ranges], label
        )
    for key, label, style in (
        ("milp_bound", "MILP bound (candidate sites)", "--"),
        ("continuous_bound", "bound, any CH positions", ":"),
    ):
        # a bound of 0 is what a time limit leaves before the first master solve: not shown
        vals = [
            [x[key] for x in rows if x["range_m"] == r and x[key] not in (None, "") and x[key] > 0]
            for r in ranges
        ]
        if any(vals):
            _band(ax, ranges, vals, label, linestyle=style, color="black")
    ax.set_xlabel("range d_th (m)")
    ax.set_ylabel("number of CHs")
    ax.set_title(
        f"Fig. 1: CHs against d_th, mean and spread over {len({x['seed'] for x in rows})} fields",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return [_write_rows(out / "fig1.csv", rows), save_figure(fig, out / "fig1.png")]


def _write_fig2(result: dict[str, Any], out: Path) -> list[Path]:
    from milp_uav.plots import _pyplot, draw_solution, save_figure
    from milp_uav.solution import SolutionDocument

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.6))
    rows = []
    for ax, variant in zip(axes, ("algo1", "algo1-short"), strict=True):
        tabu = result[f"{variant}/tabu"]
        exact = result[f"{variant}/sp"]
        doc = SolutionDocument.from_dict(tabu["document"])
        title = (
            f"{'Algorithm 1' if variant == 'algo1' else 'Algorithm 1 (Short)'}: {tabu['chs']} CHs; "
            f"Tabu {tabu['uavs']} UAVs {tabu['energy_kj']:.1f} kJ; optimum {exact['uavs']} UAVs "
            f"{exact['energy_kj']:.1f} kJ"
        )
        draw_solution(ax, doc, title=title, discs=False)
        for label, rec in (("tabu", tabu), ("sp", exact)):
            rows.append(
                {
                    "variant": variant,
                    "router": label,
                    "chs": rec["chs"],
                    "uavs": rec["uavs"],
                    "served": rec["served"],
                    "energy_kj": round(rec["energy_kj"], 4),
                    "valid": rec["valid"],
                }
            )
    fig.tight_layout()
    return [_write_rows(out / "fig2.csv", rows), save_figure(fig, out / "fig2.png")]


def _routing_rows(results: list[dict[str, Any]], axis: str) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        for router in ("tabu", "sa", "gls", "sp"):
            if router in r:
                rec = r[router]
                rows.append(
                    {
                        "seed": r["seed"],
                        "variant": r.get("variant", "algo1"),
                        axis: r[axis],
                        "router": router,
                        "chs": r["chs"],
                        "served": rec["served"],
                        "uavs": rec["uavs"],
                        "energy_kj": round(rec["energy_kj"], 4),
                        "proven": rec.get("proven", ""),
                        "runtime_s": round(rec["runtime_s"], 2),
                    }
                )
    rows.sort(key=lambda x: (x["variant"], x["router"], x[axis], x["seed"]))
    return rows


def _write_fig34(results: list[dict[str, Any]], out: Path, figures: list[int]) -> list[Path]:
    from milp_uav.plots import _pyplot, save_figure

    rows = _routing_rows(results, "battery_mah")
    plt = _pyplot()
    xs = sorted({row["battery_mah"] for row in rows})
    names = {"tabu": "Tabu", "sa": "SA", "gls": "GLS", "sp": "optimum (set partitioning)"}
    files = [_write_rows(out / "fig34.csv", rows)]
    fields = len({row["seed"] for row in rows})

    def series(router: str, key: str) -> list[list[float]]:
        return [
            [x[key] for x in rows if x["router"] == router and x["battery_mah"] == b] for b in xs
        ]

    if 3 in figures:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for router, label in names.items():
            _band(
                ax,
                xs,
                series(router, "energy_kj"),
                label,
                linestyle="--" if router == "sp" else "-",
            )
        _mark_unproven(ax, rows, "battery_mah")
        ax.set_xlabel("battery capacity (mAh)")
        ax.set_ylabel("total energy (kJ)")
        ax.set_title(f"Fig. 3: energy against battery, {fields} fields", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        files.append(save_figure(fig, out / "fig3.png"))
    if 4 in figures:
        lines = [
            (
                label,
                series(router, "served"),
                series(router, "uavs"),
                {"linestyle": "--" if router == "sp" else "-"},
            )
            for router, label in names.items()
        ]
        title = f"Fig. 4: CHs visited and UAVs against battery, {fields} fields"
        files.append(
            _counts_figure(xs, lines, rows, "battery_mah", title, out / "fig4.png", legend_size=7)
        )
    return files


def _write_fig56(results: list[dict[str, Any]], out: Path, figures: list[int]) -> list[Path]:
    from milp_uav.plots import _pyplot, save_figure

    rows = _routing_rows(results, "deadline_s")
    plt = _pyplot()
    xs = sorted({row["deadline_s"] for row in rows})
    labels = {
        "algo1": "Algorithm 1",
        "algo1-short": "Algorithm 1 (Short)",
        "algo1-range": "Algorithm 1 (Range)",
    }
    files = [_write_rows(out / "fig56.csv", rows)]
    fields = len({row["seed"] for row in rows})

    def series(variant: str, router: str, key: str) -> list[list[float]]:
        return [
            [
                x[key]
                for x in rows
                if x["variant"] == variant and x["router"] == router and x["deadline_s"] == d
            ]
            for d in xs
        ]

    colours = {"algo1": "tab:blue", "algo1-short": "tab:orange", "algo1-range": "tab:green"}
    if 5 in figures:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for variant, label in labels.items():
            _band(
                ax,
                xs,
                series(variant, "tabu", "energy_kj"),
                f"{label}, Tabu",
                color=colours[variant],
            )
            _band(
                ax,
                xs,
                series(variant, "sp", "energy_kj"),
                f"{label}, {_exact_label(variant)}",
                color=colours[variant],
                linestyle="--",
            )
        _mark_unproven(ax, rows, "deadline_s")
        ax.set_xlabel("deadline T_d (s)")
        ax.set_ylabel("total energy (kJ)")
        ax.set_title(f"Fig. 5: energy against deadline, {fields} fields", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        files.append(save_figure(fig, out / "fig5.png"))
    if 6 in figures:
        lines = [
            (
                f"{label}, {'Tabu' if router == 'tabu' else _exact_label(variant)}",
                series(variant, router, "served"),
                series(variant, router, "uavs"),
                {"color": colours[variant], "linestyle": style},
            )
            for variant, label in labels.items()
            for router, style in (("tabu", "-"), ("sp", "--"))
        ]
        title = f"Fig. 6: CHs visited and UAVs against deadline, {fields} fields"
        files.append(
            _counts_figure(xs, lines, rows, "deadline_s", title, out / "fig6.png", legend_size=6)
        )
    return files


def _counts_figure(
    xs: list[float],
    lines: list[tuple[str, list[list[float]], list[list[float]], dict[str, Any]]],
    rows: list[dict[str, Any]],
    axis: str,
    title: str,
    path: Path,
    legend_size: int,
) -> Path:
    """Figs. 4 and 6: CHs visited and UAVs deployed side by side, one line per (label, style)."""
    from milp_uav.plots import _pyplot, save_figure

    fig, (ax1, ax2) = _pyplot().subplots(1, 2, figsize=(11, 4.2))
    for label, served, uavs, style in lines:
        _band(ax1, xs, served, label, **style)
        _band(ax2, xs, uavs, label, **style)
    _mark_unproven(ax1, rows, axis, "served")
    _mark_unproven(ax2, rows, axis, "uavs")
    xlabel = {"battery_mah": "battery capacity (mAh)", "deadline_s": "deadline T_d (s)"}[axis]
    for ax, ylabel in ((ax1, "CHs visited"), (ax2, "UAVs deployed")):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    ax2.legend(fontsize=legend_size)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _mark_unproven(ax: Any, rows: list[dict[str, Any]], axis: str, key: str = "energy_kj") -> None:
    """Ring the exact points whose optimum was not proven within the limit (best found)."""
    points = [(r[axis], r[key]) for r in rows if r["router"] == "sp" and r["proven"] is False]
    if points:
        ax.scatter(
            [x for x, _ in points],
            [y for _, y in points],
            s=90,
            facecolors="none",
            edgecolors="black",
            zorder=5,
            label="not proven within the limit (best found)",
        )


def _exact_label(variant: str) -> str:
    # Range alternates optimal routing with hover-point moves: optimal only for the points given.
    return "set partitioning + hover moves" if variant == "algo1-range" else "optimal routing"
