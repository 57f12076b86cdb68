"""The scaling benchmark's plot and tables: scale.png and the results part of README.md.

    python benchmarks/scale/report.py [--pipeline algo1+tabu]

``scale.png``: time against sensors on log-log axes, one line per stage and dock setting,
each stage's least-squares exponent (slope of log t on log M over the completed runs) in
the legend. README.md keeps its hand-written parts; the part between the ``results``
markers is rewritten from ``results.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table  # noqa: E402

STAGES = ("field", "clustering", "instance", "routing", "document", "check")
BEGIN, END = "<!-- results: begin (report.py) -->", "<!-- results: end -->"
# the targets at the largest size
TARGET_SENSORS = 128000
TARGET_WALL_S = 600.0
TARGET_MEMORY_MB = 4096.0
TARGET_EXPONENT = 1.2
# a stage this fast on every size is timed mostly by the machine's load, not its work
NOISE_S = 0.01


def fit_exponent(points: list[tuple[float, float]]) -> float | None:
    """Least-squares slope of log(time) on log(sensors); None with fewer than two sizes."""
    pts = [(math.log(m), math.log(t)) for m, t in points if m > 0 and t > 0]
    if len({x for x, _ in pts}) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    return sum((x - mx) * (y - my) for x, y in pts) / sxx


def stage_points(runs: list[dict[str, Any]], docks: str, stage: str) -> list[tuple[float, float]]:
    """(sensors, seconds) of a stage over the completed runs of a dock setting."""
    out = []
    for r in runs:
        if r["docks"] != docks or r.get("outcome") != "done":
            continue
        t = total_s(r) if stage == "total" else r.get(f"{stage}_s")
        if t is not None and t > 0:
            out.append((float(r["sensors"]), float(t)))
    return sorted(out)


def total_s(run: dict[str, Any]) -> float:
    """The stages' times added up (the pipeline's work without loading the package)."""
    return sum(float(run.get(f"{s}_s") or 0.0) for s in STAGES)


def over_time_points(runs: list[dict[str, Any]], docks: str) -> list[tuple[str, float, float]]:
    """(stage, sensors, at least seconds) of the stage each killed run was in: its wall
    limit less the stages it finished and the loading of the package (not fitted)."""
    out = []
    for r in runs:
        stage = r.get("stage_at_end")
        if r["docks"] != docks or r.get("outcome") != "over time" or stage not in STAGES:
            continue
        before = sum(float(r.get(f"{s}_s") or 0.0) for s in STAGES if s != stage)
        at_least = float(r["wall_s"]) - before - float(r.get("imports_s") or 0.0)
        out.append((stage, float(r["sensors"]), at_least))
    return out


def exponents(runs: list[dict[str, Any]]) -> dict[tuple[str, str], float | None]:
    out = {}
    for docks in dict.fromkeys(r["docks"] for r in runs):
        for stage in (*STAGES, "total"):
            out[docks, stage] = fit_exponent(stage_points(runs, docks, stage))
    return out


def plot(runs: list[dict[str, Any]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(12, 6))
    styles = {"grid": "-", "one": "--"}
    colours = dict(zip((*STAGES, "total"), plt.get_cmap("tab10").colors, strict=False))
    fits = exponents(runs)
    for docks in dict.fromkeys(r["docks"] for r in runs):
        for stage in (*STAGES, "total"):
            pts = stage_points(runs, docks, stage)
            if not pts:
                continue
            b = fits[docks, stage]
            label = f"{stage}, {docks} dock{'s' if docks == 'grid' else ''}: " + (
                "one size" if b is None else f"M^{b:.2f}"
            )
            ax.plot(
                [m for m, _ in pts],
                [t for _, t in pts],
                styles.get(docks, ":"),
                marker="o",
                color=colours[stage],
                lw=2.5 if stage == "total" else 1.5,
                label=label,
            )
        for stage, m, t in over_time_points(runs, docks):
            ax.plot([m], [t], "^", color=colours[stage], ms=9, mfc="none")
    if any(r.get("outcome") == "over time" for r in runs):
        ax.plot([], [], "^", color="grey", mfc="none", label="killed at the wall limit: at least")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("sensors M (constant density: 2,000 per 25 km^2)")
    ax.set_ylabel("wall time of the stage, s")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _g(value: Any, digits: int = 3) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def tables(runs: list[dict[str, Any]], meta: list[dict[str, Any]]) -> list[str]:
    cols = [
        "sensors",
        "docks",
        "n_docks",
        "outcome",
        "chs",
        "chs_reachable",
        "chs_served",
        "served_share",
        "uavs",
        "energy_kj",
        "routing",
        "components",
        "coupled",
        "check",
        *(f"{s}_s" for s in STAGES),
        "wall_s",
        "peak_mb",
    ]
    rows = []
    for r in runs:
        rows.append(
            {
                **{c: _g(r.get(c)) for c in cols},
                "routing": _routing(r),
                "energy_kj": _g(r.get("energy_kj"), 6),
                "served_share": _g(r.get("served_share"), 4),
                "outcome": r.get("outcome", "")
                + (f" ({r['error']})" if r.get("outcome") != "done" and r.get("error") else ""),
            }
        )
    fits = exponents(runs)
    settings = list(dict.fromkeys(r["docks"] for r in runs))
    exp_rows = []
    for stage in (*STAGES, "total"):
        row = {"stage": stage}
        for docks in settings:
            b = fits.get((docks, stage))
            sizes = [int(m) for m, _ in stage_points(runs, docks, stage)]
            row[docks] = "" if b is None else f"{b:.2f} (M = {', '.join(map(str, sizes))})"
            if b is not None and max(t for _, t in stage_points(runs, docks, stage)) < NOISE_S:
                row[docks] += ", all under 10 ms: timer noise"
        exp_rows.append(row)
    out = [
        BEGIN,
        "",
        "### Runs",
        "",
        markdown_table(rows, cols),
        "",
        "`routing`: termination / status of the routing record, with its bound and gap when it "
        "has them. Stage times in s; `wall_s` is the run's process from start to end (loading "
        "Python and the package included), `peak_mb` its peak RSS.",
        "",
        "### Fitted exponents (time ~ M^b, least squares on the completed runs)",
        "",
        markdown_table(exp_rows, ["stage", *settings]),
        "",
        "### Runs of the benchmark",
        "",
    ]
    for m in meta:
        mach = m.get("machine", {})
        out.append(
            f"- `{m.get('command')}`: {m.get('total_s')} s, {mach.get('date')}, "
            f"{mach.get('cpus')} cores, load {mach.get('load_at_start')} at the start and "
            f"{m.get('load_at_end')} at the end; Python {mach.get('python')}, HiGHS "
            f"{mach.get('highs')}, OR-Tools {mach.get('ortools')}, numpy {mach.get('numpy')}"
        )
    out += ["", END]
    return out


def _routing(r: dict[str, Any]) -> str:
    if not r.get("routing_termination"):
        return ""
    text = f"{r['routing_termination']} / {r.get('routing_status')}"
    if r.get("routing_bound") is not None:
        text += f", bound {_g(r['routing_bound'], 6)}"
    if r.get("routing_gap") is not None:
        text += f", gap {_g(100 * r['routing_gap'])} %"
    return text


def targets(runs: list[dict[str, Any]]) -> list[str]:
    """The issue's targets against the grid runs, one line each."""
    grid = [r for r in runs if r["docks"] == "grid"]
    big = next((r for r in grid if int(r["sensors"]) == TARGET_SENSORS), None)
    fits = exponents(runs)
    out = []
    if big is None or big.get("outcome") != "done":
        why = "not run" if big is None else f"{big.get('outcome')}: {big.get('error', '')}"
        out.append(f"- {TARGET_SENSORS:,} sensors with a dock per 25 km^2: {why}.")
    else:
        out.append(
            f"- {TARGET_SENSORS:,} sensors, {big['n_docks']} docks: pipeline "
            f"{total_s(big):.0f} s of stages, {big['wall_s']:.0f} s wall (target "
            f"{TARGET_WALL_S:.0f} s), peak {big['peak_mb']:.0f} MB (target "
            f"{TARGET_MEMORY_MB:.0f} MB), {big['chs_served']} of {big['chs_reachable']} "
            "reachable CHs served."
        )
    worst = [
        (stage, b)
        for (d, stage), b in fits.items()
        if d == "grid"
        and b
        and b > TARGET_EXPONENT
        and max(t for _, t in stage_points(runs, d, stage)) >= NOISE_S
    ]
    out.append(
        "- Exponents above 1.2 (grid docks, stages of 10 ms or more): "
        + (", ".join(f"{s} {b:.2f}" for s, b in worst) if worst else "none")
        + "."
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pipeline", default="algo1+tabu")
    parser.add_argument("--dir", default=str(HERE))
    parser.add_argument("--readme", action=argparse.BooleanOptionalAction, default=True)
    args = parser.parse_args()
    here = Path(args.dir)
    data = json.loads((here / "results.json").read_text())
    runs = [r for r in data["runs"] if r["pipeline"] == args.pipeline]
    if not runs:
        raise SystemExit(f"no runs of pipeline {args.pipeline!r} in {here / 'results.json'}")
    plot(runs, here / "scale.png", f"Stage times, pipeline {args.pipeline}, 2 cores (shared)")
    lines = tables(runs, data.get("meta", []))
    lines[-1:-1] = ["### Against the issue's targets", "", *targets(runs), ""]
    print("\n".join(lines))
    readme = here / "README.md"
    if args.readme and readme.exists():
        text = readme.read_text()
        if BEGIN in text and END in text:
            head, rest = text.split(BEGIN, 1)
            _, tail = rest.split(END, 1)
            readme.write_text(head + "\n".join(lines) + tail)


if __name__ == "__main__":
    main()
