"""Pictures of a solution: sensors by cluster, CHs with their range discs, the docks, and
the UAV trajectories, each from its own dock (like the paper's Fig. 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.io import write_bytes_atomic
from milp_uav.solution import SolutionDocument

MAX_DOCK_LABELS = 64  # beyond, the docks are drawn without their numbers


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_solution(
    doc: SolutionDocument, path: str | Path, *, title: str | None = None, discs: bool = True
) -> Path:
    """Draw the document's field, clusters and routes into an image file (PNG by default).

    The format follows the file's suffix (.png, .pdf, .svg, ...); written atomically.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    draw_solution(ax, doc, title=title, discs=discs)
    fig.tight_layout()
    return save_figure(fig, path)


def draw_solution(
    ax: Any, doc: SolutionDocument, *, title: str | None = None, discs: bool = True
) -> None:
    """Sensors coloured by cluster, CHs, range discs, the docks and the routes, on an axis.

    Every dock is drawn with one marker (numbered when there are several); each route
    starts and ends at its own dock."""
    plt = _pyplot()
    sc = doc.scenario
    sensors = np.asarray(doc.sensors, dtype=float).reshape(-1, 2)
    owner = np.full(len(sensors), -1)
    for k, c in enumerate(doc.cluster_heads):
        owner[[s for s in c.members if 0 <= s < len(sensors)]] = k
    cmap = plt.get_cmap("tab20")
    colours = np.where(owner[:, None] >= 0, cmap(np.mod(owner, 20))[:, :3], 0.6)
    ax.scatter(sensors[:, 0], sensors[:, 1], s=3, c=colours, linewidths=0, label="sensors")
    for k, c in enumerate(doc.cluster_heads):
        if discs:
            ax.add_patch(
                plt.Circle(
                    (c.x, c.y),
                    sc.cluster.range_m,
                    fill=False,
                    lw=0.4,
                    color=cmap(k % 20),
                    alpha=0.5,
                )
            )
    if doc.cluster_heads:
        chs = np.array([[c.x, c.y] for c in doc.cluster_heads])
        ax.scatter(
            chs[:, 0], chs[:, 1], marker="^", s=28, c="black", label="cluster heads", zorder=3
        )
    docks = np.asarray(doc.docks, dtype=float).reshape(-1, 2)
    route_colours = plt.get_cmap("turbo")(np.linspace(0.05, 0.95, max(len(doc.routes), 1)))
    for k, r in enumerate(doc.routes):
        home = doc.route_dock(r)
        if home is None:  # a dock that does not exist: the checker reports it; no line drawn
            continue
        dock = np.asarray(home, dtype=float)
        path_xy = np.vstack([dock, np.asarray(r.hover_points).reshape(-1, 2), dock])
        ax.plot(
            path_xy[:, 0],
            path_xy[:, 1],
            "-",
            lw=1.4,
            color=route_colours[k],
            zorder=4,
            label=f"UAV {r.uav}" if k < 12 else None,
        )
    visited = {c for r in doc.routes for c in r.chs}
    missed = [c for c in doc.cluster_heads if doc.routes and c.id not in visited]
    if missed:
        xy = np.array([[c.x, c.y] for c in missed])
        ax.scatter(xy[:, 0], xy[:, 1], marker="x", s=60, c="red", label="unvisited CHs", zorder=5)
    several = len(docks) > 1
    ax.scatter(
        docks[:, 0],
        docks[:, 1],
        marker="*",
        s=260 if len(docks) <= 16 else 120,
        c="gold",
        edgecolors="black",
        label=f"docks ({len(docks)})" if several else "dock",
        zorder=6,
    )
    if several and len(docks) <= MAX_DOCK_LABELS:
        for k, (x, y) in enumerate(docks):
            ax.annotate(
                str(k), (x, y), xytext=(5, 5), textcoords="offset points", fontsize=7, zorder=7
            )
    ax.set_xlim(0, sc.field.width_m)
    ax.set_ylim(0, sc.field.height_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    method = doc.solver.get("clustering")
    routing = doc.solver.get("routing")
    default_title = f"{len(doc.cluster_heads)} CHs"
    if method is not None:
        default_title += f" ({method.method})"
    if doc.routes:
        default_title += (
            f", {doc.totals.uavs_used} UAVs, {doc.totals.chs_visited} CHs visited, "
            f"{doc.totals.energy_j / 1e3:.1f} kJ"
        )
        if routing is not None:
            default_title += f" ({routing.method})"
    ax.set_title(title or default_title, fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def image_format(path: str | Path) -> str:
    """The image format a file name asks for, by its suffix (png, pdf, svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    suffix = path.suffix.lower().lstrip(".")
    formats = FigureCanvasBase.get_supported_filetypes()
    if suffix not in formats:
        raise InputError(
            f"{path}: unknown image format {path.suffix or '(no suffix)'!r}; end the name with "
            f"one of {', '.join('.' + f for f in sorted(formats))}"
        )
    return suffix


def save_figure(fig: Any, path: str | Path) -> Path:
    """Save a figure atomically, in the format of the file's suffix, and close it."""
    import io

    plt = _pyplot()
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format=image_format(path), dpi=130)
    finally:
        plt.close(fig)
    return write_bytes_atomic(path, buffer.getvalue())
