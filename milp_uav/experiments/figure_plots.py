"""The drawing of Figs. 1-6 and their CSV files, from the data points that
:mod:`milp_uav.experiments.figures` computes (one writer per figure or pair)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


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


def write_fig1(results: list[dict[str, Any]], out: Path) -> list[Path]:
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


def write_fig2(result: dict[str, Any], out: Path) -> list[Path]:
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
        for router in ("tabu", "sa", "gls", "sp", "best"):
            if router in r:
                rec = r[router]
                rows.append(
                    {
                        "seed": r["seed"],
                        "variant": r.get("variant", "algo1"),
                        axis: r[axis],
                        "router": router,
                        "chs": rec.get("chs", r["chs"]),  # the best plan has its own
                        "served": rec["served"],
                        "uavs": rec["uavs"],
                        "energy_kj": round(rec["energy_kj"], 4),
                        "proven": rec.get("proven", ""),
                        "runtime_s": round(rec["runtime_s"], 2),
                    }
                )
    rows.sort(key=lambda x: (x["variant"], x["router"], x[axis], x["seed"]))
    return rows


def write_fig34(results: list[dict[str, Any]], out: Path, figures: list[int]) -> list[Path]:
    from milp_uav.plots import _pyplot

    rows = _routing_rows(results, "battery_mah")
    plt = _pyplot()
    xs = sorted({row["battery_mah"] for row in rows})
    names = {"tabu": "Tabu", "sa": "SA", "gls": "GLS", "sp": "optimum (set partitioning)"}
    if any(row["router"] == "best" for row in rows):
        names["best"] = BEST_PLAN_LABEL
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
                **_style(router),
            )
        title = f"Fig. 3: energy against battery, {fields} fields"
        axes = (rows, "battery_mah", "battery capacity (mAh)", title)
        files.append(_save_energy_figure(fig, ax, *axes, out / "fig3.png"))
    if 4 in figures:
        lines = [
            (
                label,
                series(router, "served"),
                series(router, "uavs"),
                _style(router),
            )
            for router, label in names.items()
        ]
        title = f"Fig. 4: CHs visited and UAVs against battery, {fields} fields"
        files.append(
            _counts_figure(xs, lines, rows, "battery_mah", title, out / "fig4.png", legend_size=7)
        )
    return files


def write_fig56(results: list[dict[str, Any]], out: Path, figures: list[int]) -> list[Path]:
    from milp_uav.plots import _pyplot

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
    with_best = any(row["router"] == "best" for row in rows)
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
        if with_best:
            _band(ax, xs, series("algo1", "best", "energy_kj"), BEST_PLAN_LABEL, **_style("best"))
        title = f"Fig. 5: energy against deadline, {fields} fields"
        axes = (rows, "deadline_s", "deadline T_d (s)", title)
        files.append(_save_energy_figure(fig, ax, *axes, out / "fig5.png"))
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
        if with_best:
            best = ("algo1", "best")
            lines.append(
                (BEST_PLAN_LABEL, series(*best, "served"), series(*best, "uavs"), _style("best"))
            )
        title = f"Fig. 6: CHs visited and UAVs against deadline, {fields} fields"
        files.append(
            _counts_figure(xs, lines, rows, "deadline_s", title, out / "fig6.png", legend_size=6)
        )
    return files


BEST_PLAN_LABEL = "best plan (milp-uav run; its own CHs)"


def _style(router: str) -> dict[str, Any]:
    """The optimum dashed, the best plan thick and black, the heuristics plain."""
    if router == "best":
        return {"color": "black", "linewidth": 2.2}
    return {"linestyle": "--" if router == "sp" else "-"}


def _save_energy_figure(
    fig: Any, ax: Any, rows: list[dict[str, Any]], axis: str, xlabel: str, title: str, path: Path
) -> Path:
    """Figs. 3 and 5 once their bands are drawn: unproven points marked, labels, saved."""
    from milp_uav.plots import save_figure

    _mark_unproven(ax, rows, axis)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("total energy (kJ)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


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
