"""How far from optimal are the metaheuristics, provably? (``milp-uav gap``)

For each instance every heuristic runs under each stated time budget, and a reference
is built from the exact methods: set partitioning over enumerated routes when the
enumeration completes (proven at the paper's scale), else the arc MILP (warm-started
from the best heuristic), else column generation for a bound. Each heuristic is then
compared with the reference level by level by
:func:`milp_uav.objective.lexicographic_gap` (the one gap definition).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from milp_uav.errors import InputError
from milp_uav.objective import LexReference, lexicographic_gap
from milp_uav.problems.routing import RoutingInstance
from milp_uav.routing.base import RoutingSolution
from milp_uav.routing.lexicographic import LevelKind, levels_of, open_level_of
from milp_uav.scenario import Scenario

HEURISTICS = ("tabu", "sa", "gls", "generic-tabu", "greedy", "auto", "pyvrp")
CSV_FIELDS = [
    "instance",
    "size",  # the size asked for (--chs); "chs" is what the instance has
    "chs",
    "seed",
    "method",
    "budget_s",
    "runtime_s",
    "termination",
    "served",
    "uavs",
    "energy_kj",
    "feasible",
    "level",
    "served_short",
    "excess_uavs",
    "energy_gap",
    "gap_proven",
    "ref_served",
    "ref_uavs",
    "ref_energy_kj",
    "ref_served_bound",
    "ref_uavs_bound",
    "ref_energy_bound_kj",
    "ref_proven",
    "ref_method",
    "params",
]


@dataclass(frozen=True)
class GapConfig:
    """Methods and limits of a gap run."""

    methods: tuple[str, ...] = HEURISTICS[:-1]
    time_limits_s: tuple[float, ...] = (5.0,)
    exact_time_limit_s: float = 120.0
    enumeration_routes: int = 200_000
    enumeration_seconds: float = 60.0

    def __post_init__(self) -> None:
        unknown = [m for m in self.methods if m not in HEURISTICS]
        if unknown:
            raise InputError(
                f"--methods: unknown {', '.join(unknown)}; use some of {', '.join(HEURISTICS)}"
            )
        if not self.time_limits_s or any(
            not (t > 0 and math.isfinite(t)) for t in self.time_limits_s
        ):
            raise InputError("--time-limits: positive numbers of seconds, e.g. 1,5,20")
        if not self.exact_time_limit_s > 0:
            raise InputError("--exact-time-limit: must be a positive number of seconds")


def parse_vary(items: list[str]) -> dict[str, tuple[float, float]]:
    """``KEY=LO:HI`` strings into ranges; each instance draws KEY uniformly from the range."""
    out = {}
    for text in items:
        key, sep, rng = text.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            bounds = (float(lo), float(hi))
        except ValueError:
            raise InputError(f"--vary {text!r}: expected KEY=LO:HI with numbers") from None
        if not sep or not sep2 or not bounds[0] <= bounds[1]:
            raise InputError(f"--vary {text!r}: expected KEY=LO:HI with LO <= HI")
        out[key.strip()] = bounds
    return out


def generated_instances(
    scenario: Scenario,
    sizes: list[int],
    seeds: int,
    vary: dict[str, tuple[float, float]],
    clustering: str = "algo1",
) -> list[dict[str, Any]]:
    """Payloads of instances drawn from a scenario: per seed a field, then k random CHs."""
    if any(k < 1 for k in sizes) or seeds < 1:
        raise InputError("--chs and --seeds: positive integers")
    for key in vary:
        scenario.replace(**{key: 1.0})  # rejects unknown keys before any work
    payloads = []
    for seed in range(seeds):
        rng = np.random.default_rng(10_000 + seed)
        params = {key: round(float(rng.uniform(lo, hi)), 6) for key, (lo, hi) in vary.items()}
        for k in sizes:
            payloads.append(
                {
                    "kind": "scenario",
                    "scenario": scenario.to_dict(),
                    "seed": seed,
                    "chs": k,
                    "params": params,
                    "clustering": clustering,
                    "name": f"{scenario.name}-k{k}-s{seed}",
                }
            )
    return payloads


def file_instances(paths: list[str], customers: int | None) -> list[dict[str, Any]]:
    return [
        {
            "kind": "file",
            "path": str(Path(p).resolve()),
            "customers": customers,
            "name": Path(p).stem + (f".{customers}" if customers else ""),
            "chs": None,
            "seed": None,
            "params": {},
        }
        for p in paths
    ]


def build_instance(payload: dict[str, Any]) -> RoutingInstance:
    """The routing instance a payload describes (a seeded subset of a clustered field)."""
    if payload["kind"] == "file":
        from milp_uav.problems.routing_io import read_routing_instance

        return read_routing_instance(payload["path"], payload.get("customers"))
    from milp_uav.experiments.fields import clustered_field
    from milp_uav.problems.uav import ch_subset, subset_routing_instance

    base = Scenario.from_dict(payload["scenario"]).replace(seed=payload["seed"])
    _, clustering = clustered_field(base, payload["clustering"])
    scenario = base.replace(**payload["params"]) if payload["params"] else base
    k = min(int(payload["chs"]), clustering.n_chs)
    chs = ch_subset(clustering.n_chs, k, payload["seed"])
    return subset_routing_instance(scenario, clustering, chs, payload["name"])


def reference_solution(
    instance: RoutingInstance, config: GapConfig, best: RoutingSolution | None
) -> tuple[LexReference, str, list[dict[str, Any]]]:
    """The best solution and the proven bounds, from the exact methods in turn."""
    from milp_uav.routing.exact import ArcMilpOptions, solve_arc_milp
    from milp_uav.routing.set_partitioning import SetPartitioningOptions, solve_set_partitioning

    records: list[dict[str, Any]] = []
    deadline = time.perf_counter() + config.exact_time_limit_s
    candidates: list[tuple[str, RoutingSolution]] = []
    sp = solve_set_partitioning(
        instance,
        SetPartitioningOptions(
            time_limit_s=config.exact_time_limit_s,
            max_routes=config.enumeration_routes,
            enumeration_seconds=config.enumeration_seconds,
        ),
        warm_start=best,
    )
    candidates.append(("sp", sp))
    records.append(_exact_record("sp", sp))
    if not sp.info.proven_optimal and time.perf_counter() < deadline:
        start = best if best is not None and (sp.routes == () or best.lex < sp.lex) else sp
        arc = solve_arc_milp(
            instance,
            ArcMilpOptions(time_limit_s=max(deadline - time.perf_counter(), 1.0)),
            warm_start=start,
        )
        candidates.append(("milp", arc))
        records.append(_exact_record("milp", arc))
    if (
        not any(s.info.proven_optimal for _, s in candidates)
        and instance.max_vehicles is None
        and time.perf_counter() < deadline
    ):
        from milp_uav.routing.column_generation import (
            ColumnGenerationOptions,
            solve_column_generation,
        )

        cg = solve_column_generation(
            instance,
            ColumnGenerationOptions(time_limit_s=max(deadline - time.perf_counter(), 5.0)),
            warm_start=best,
        )
        candidates.append(("cg", cg))
        records.append(_exact_record("cg", cg))
    pool = [(name, s) for name, s in candidates if s.value.feasible]
    if best is not None and best.value.feasible:
        pool.append((best.info.method, best))
    name, top = min(pool, key=lambda item: item[1].lex)
    served_bound, vehicles_bound, energy_bound = _bounds(candidates, top)
    ref = LexReference(
        top.value.served,
        top.value.vehicles,
        float(top.value.cost),
        served_bound,
        vehicles_bound,
        energy_bound,
    )
    return ref, name, records


def _bounds(
    candidates: list[tuple[str, RoutingSolution]], top: RoutingSolution
) -> tuple[int | None, int | None, float | None]:
    """Combine the exact methods' level bounds; a level's bound counts only at the top's level."""
    served_bound = vehicles_bound = None
    energy_bound = None
    for _, sol in candidates:
        levels = {lv.kind: lv for lv in levels_of(sol.info)}
        s = levels.get(LevelKind.SERVED)
        if s is not None and s.bound is not None:
            b = math.floor(s.bound + 1e-6)
            served_bound = b if served_bound is None else min(served_bound, b)
        v = levels.get(LevelKind.VEHICLES)
        v_bound = math.ceil(v.bound - 1e-6) if v is not None and v.bound is not None else None
        if v_bound is not None and sol.value.served == top.value.served:
            vehicles_bound = v_bound if vehicles_bound is None else max(vehicles_bound, v_bound)
        c = levels.get(LevelKind.COST)
        same_level = (
            sol.value.served == top.value.served
            and sol.value.vehicles == top.value.vehicles
            and v_bound == top.value.vehicles
        )
        if (
            c is not None
            and c.bound is not None
            and same_level
            and open_level_of(sol.info) in (None, LevelKind.COST)
        ):
            energy_bound = c.bound if energy_bound is None else max(energy_bound, c.bound)
    if served_bound is not None and served_bound < top.value.served:
        served_bound = top.value.served
    return served_bound, vehicles_bound, energy_bound


def _exact_record(name: str, sol: RoutingSolution) -> dict[str, Any]:
    gap_level = open_level_of(sol.info)
    return {
        "method": name,
        "termination": sol.info.termination.value,
        "served": sol.value.served,
        "uavs": sol.value.vehicles,
        "energy_kj": sol.value.cost / 1e3 if sol.routes else None,
        "runtime_s": sol.info.runtime_s,
        "gap": sol.info.gap,
        "gap_level": gap_level.value if gap_level else None,
        "feasible": sol.value.feasible,
        "details": {
            k: v
            for k, v in sol.info.details.items()
            if k in ("routes", "enumeration_complete", "levels", "arcs")
        },
    }


def gap_worker(payload: dict[str, Any]) -> dict[str, Any]:
    """Run every heuristic and the reference on one instance; one JSON-able result."""
    from milp_uav.routing import route

    config = GapConfig(**payload["config"])
    instance = build_instance(payload["instance"])
    runs = []
    best: RoutingSolution | None = None
    for method in config.methods:
        for budget in config.time_limits_s:
            sol = route(instance, method, time_limit_s=budget)
            runs.append((method, budget, sol))
            if sol.value.feasible and (best is None or sol.lex < best.lex):
                best = sol
    ref, ref_method, exact = reference_solution(instance, config, best)
    rows = []
    meta = payload["instance"]
    for method, budget, sol in runs:
        gap = lexicographic_gap(sol.value.served, sol.value.vehicles, float(sol.value.cost), ref)
        rows.append(
            {
                "instance": meta["name"],
                "chs": instance.n_nodes - 1,
                "seed": meta.get("seed"),
                "method": method,
                "budget_s": budget,
                "runtime_s": round(sol.info.runtime_s, 3),
                "termination": sol.info.termination.value,
                "served": sol.value.served,
                "uavs": sol.value.vehicles,
                "energy_kj": sol.value.cost / 1e3,
                "feasible": sol.value.feasible,
                "level": gap.level,
                "served_short": gap.served_short,
                "excess_uavs": gap.excess_vehicles,
                "energy_gap": gap.energy_gap,
                "gap_proven": gap.proven,
                "ref_served": ref.served,
                "ref_uavs": ref.vehicles,
                "ref_energy_kj": ref.energy / 1e3,
                "ref_served_bound": ref.served_bound,
                "ref_uavs_bound": ref.vehicles_bound,
                "ref_energy_bound_kj": None if ref.energy_bound is None else ref.energy_bound / 1e3,
                "ref_proven": ref.proven,
                "ref_method": ref_method,
                "params": ";".join(f"{k}={v}" for k, v in meta.get("params", {}).items()),
            }
        )
    return {"rows": rows, "exact": exact, "instance": meta["name"]}


def gap_tasks(instances: list[dict[str, Any]], config: GapConfig) -> list[Any]:
    from dataclasses import asdict

    from milp_uav.experiments.sweep import Task

    conf = asdict(config)
    key_conf = (
        f"m={'+'.join(config.methods)}@t={'+'.join(f'{t:g}' for t in config.time_limits_s)}"
        f"@x={config.exact_time_limit_s:g}"
    )
    tasks = []
    for inst in instances:
        extra = ";".join(f"{k}={v}" for k, v in inst.get("params", {}).items())
        tasks.append(Task(f"{inst['name']}@{key_conf}@{extra}", {"instance": inst, "config": conf}))
    return tasks


def _size(row: dict[str, Any]) -> int:
    return int(row.get("size") or row["chs"])


def _chs_range(items: list[dict[str, Any]]) -> str:
    low, high = min(int(r["chs"]) for r in items), max(int(r["chs"]) for r in items)
    return str(low) if low == high else f"{low}-{high}"


def summary_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per method, budget and size: how often optimal, mean excess UAVs, mean energy gap."""
    groups: dict[tuple[str, float, int], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["method"], float(r["budget_s"]), _size(r)), []).append(r)
    out = []
    for (method, budget, size), items in sorted(
        groups.items(), key=lambda kv: (kv[0][2], kv[0][0], kv[0][1])
    ):
        gaps = [r["energy_gap"] for r in items if r["energy_gap"] is not None]
        excess = [
            r["excess_uavs"] or 0 for r in items if r["level"] in ("vehicles", "energy", "optimal")
        ]
        out.append(
            {
                "size": size,
                # a field with fewer CHs than asked for gives all it has
                "chs": _chs_range(items),
                "method": method,
                "budget_s": budget,
                "instances": len(items),
                "optimal": sum(r["level"] == "optimal" for r in items),
                "proven_refs": sum(bool(r["ref_proven"]) for r in items),
                "served_short": sum(r["served_short"] or 0 for r in items),
                "mean_excess_uavs": round(float(np.mean(excess)), 3) if excess else None,
                "mean_energy_gap_pct": round(100 * float(np.mean(gaps)), 3) if gaps else None,
                "max_energy_gap_pct": round(100 * float(np.max(gaps)), 3) if gaps else None,
                "mean_runtime_s": round(float(np.mean([r["runtime_s"] for r in items])), 2),
            }
        )
    return out


def plot_gaps(rows: list[dict[str, Any]], path: Path) -> Path:
    """Gap against instance size, one line per method, spread over seeds; a row per budget."""
    from milp_uav.plots import _pyplot, save_figure

    plt = _pyplot()
    budgets = sorted({float(r["budget_s"]) for r in rows})
    methods = sorted({r["method"] for r in rows})
    colours = {m: f"C{i % 10}" for i, m in enumerate(methods)}
    sizes = sorted({_size(r) for r in rows})
    ticks = [
        f"{k}" if _chs_range(g) == str(k) else f"{k}\n({_chs_range(g)})"
        for k, g in ((k, [r for r in rows if _size(r) == k]) for k in sizes)
    ]
    fig, axes = plt.subplots(len(budgets), 2, figsize=(11, 3.6 * len(budgets)), squeeze=False)
    for (ax1, ax2), budget in zip(axes, budgets, strict=True):
        for method in methods:
            by_size = {
                k: [
                    r
                    for r in rows
                    if r["method"] == method and float(r["budget_s"]) == budget and _size(r) == k
                ]
                for k in sizes
            }
            present = [k for k in sizes if by_size[k]]
            if not present:
                continue
            excess = [
                [(x["excess_uavs"] or 0) + (x["served_short"] or 0) for x in by_size[k]]
                for k in present
            ]
            colour = colours[method]
            ax1.plot(
                present, [float(np.mean(e)) for e in excess], marker="o", color=colour, label=method
            )
            ax1.fill_between(
                present,
                [float(np.min(e)) for e in excess],
                [float(np.max(e)) for e in excess],
                color=colour,
                alpha=0.1,
            )
            gaps = [
                (k, [100 * x["energy_gap"] for x in by_size[k] if x["energy_gap"] is not None])
                for k in present
            ]
            ok = [(k, g) for k, g in gaps if g]
            if ok:
                ks = [k for k, _ in ok]
                ax2.plot(
                    ks, [float(np.mean(g)) for _, g in ok], marker="o", color=colour, label=method
                )
                ax2.fill_between(
                    ks,
                    [float(np.min(g)) for _, g in ok],
                    [float(np.max(g)) for _, g in ok],
                    color=colour,
                    alpha=0.1,
                )
        ax1.set_ylabel("UAVs above the minimum\n(+ CHs missed)")
        ax1.set_title(f"fleet level, {budget:g} s per run: mean, min-max over seeds", fontsize=10)
        ax2.set_ylabel("energy gap (E - E*)/E, %")
        ax2.set_title(
            f"energy level, {budget:g} s per run, where the fleet is minimal", fontsize=10
        )
        for ax in (ax1, ax2):
            ax.set_xticks(sizes, ticks)
            ax.set_xlabel("CHs in the instance (asked for; in brackets: what the fields had)")
            ax.grid(alpha=0.3)
        ax2.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def format_table(summary: list[dict[str, Any]]) -> str:
    cols = [
        "size",
        "chs",
        "method",
        "budget_s",
        "instances",
        "optimal",
        "proven_refs",
        "served_short",
        "mean_excess_uavs",
        "mean_energy_gap_pct",
        "max_energy_gap_pct",
        "mean_runtime_s",
    ]
    widths = {c: max(len(c), *(len(_cell(r[c])) for r in summary)) for c in cols} if summary else {}
    lines = ["  ".join(c.rjust(widths[c]) for c in cols)] if summary else ["(no results)"]
    lines += ["  ".join(_cell(r[c]).rjust(widths[c]) for c in cols) for r in summary]
    return "\n".join(lines)


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


@dataclass(frozen=True)
class GapRun:
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    failures: list[dict[str, Any]]
    csv_path: Path
    summary_path: Path
    plot_path: Path | None
    interrupted: bool
    seconds: float
    ran: int
    skipped: int


def run_gap(
    instances: list[dict[str, Any]],
    config: GapConfig,
    out: Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    plot: bool = True,
) -> GapRun:
    """Run (or resume) a gap study; results are cached per instance under ``out/cache``."""
    from milp_uav.experiments.sweep import run_sweep

    tasks = gap_tasks(instances, config)
    report = run_sweep(
        tasks,
        gap_worker,
        out / "cache",
        jobs=jobs,
        scheduler=scheduler,
        description="gap instances",
    )
    rows = [row for r in report.results if r.get("ok", True) for row in r.get("rows", [])]
    asked = {inst["name"]: inst.get("chs") for inst in instances}
    for row in rows:
        row["size"] = asked.get(row["instance"]) or row["chs"]
    failures = [r for r in report.results if not r.get("ok", True)]
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "gaps.csv"
    _write_csv(csv_path, rows, CSV_FIELDS)
    summary = summary_rows(rows)
    summary_path = out / "summary.csv"
    _write_csv(summary_path, summary, list(summary[0]) if summary else ["size", "chs"])
    plot_path = plot_gaps(rows, out / "gaps.png") if plot and rows else None
    return GapRun(
        rows,
        summary,
        failures,
        csv_path,
        summary_path,
        plot_path,
        report.interrupted,
        report.seconds,
        report.ran,
        report.skipped,
    )


def _write_csv(path: Path, rows: list[dict[str, Any]], fields: list[str]) -> None:
    import csv
    import io

    from milp_uav.io import write_text_atomic

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fields, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in fields})
    write_text_atomic(path, buffer.getvalue())
