"""``--move-chs`` and the options of the route-aware loop, shared by ``run`` and ``cluster``."""

from __future__ import annotations

import argparse
from typing import Any

from milp_uav.cli import options as opt
from milp_uav.errors import InputError

MAX_ROUNDS = 1000


def rounds(text: str) -> int:
    return opt.bounded_int(text, 0, MAX_ROUNDS)


def add_move_options(p: argparse.ArgumentParser, *, with_router: bool) -> None:
    """``--move-chs`` (none, dock, routes) and the loop's rounds and budget.

    ``with_router`` adds ``--move-router`` (for a command with no router of its own).
    """
    from milp_uav.clustering.route_relocation import DEFAULT_MOVE_CHS, MOVE_CHS
    from milp_uav.improve import DEFAULT_BUDGET_S, DEFAULT_MAX_ROUNDS

    p.add_argument(
        "--move-chs",
        choices=MOVE_CHS,
        default=DEFAULT_MOVE_CHS,
        help="move the CH sites within their members' range: towards the dock (dock), or "
        "along the routes by the route-aware loop (routes: route, move the sites to shorten "
        "the routes, join two routes into one where the moved sites let it, re-plan two "
        "small routes' sensors jointly, re-route, while the plan improves), or the loop "
        f"from the sites moved towards the dock (dock+routes); default {DEFAULT_MOVE_CHS}",
    )
    if with_router:
        from milp_uav.routing import ROUTERS

        p.add_argument(
            "--move-router",
            choices=ROUTERS,
            default="exact",
            help="router of --move-chs routes (default exact)",
        )
    p.add_argument(
        "--move-rounds",
        type=rounds,
        default=None,
        metavar="N",
        help=f"--move-chs routes, dock+routes: at most N rounds (default {DEFAULT_MAX_ROUNDS})",
    )
    p.add_argument(
        "--move-budget",
        type=opt.time_limit,
        default=None,
        metavar="S",
        help="--move-chs routes, dock+routes: wall-time budget of the whole loop, routing included "
        f"(default {DEFAULT_BUDGET_S:g} s)",
    )


def improve_options(args: argparse.Namespace) -> dict[str, Any] | None:
    """The loop's options; refused, in one line, without ``--move-chs routes``."""
    chosen = {
        name: value
        for name, value in (("max_rounds", args.move_rounds), ("budget_s", args.move_budget))
        if value is not None
    }
    from milp_uav.clustering.route_relocation import LOOP_MOVES

    if chosen and args.move_chs not in LOOP_MOVES:
        flags = ", ".join("--move-" + ("rounds" if n == "max_rounds" else "budget") for n in chosen)
        raise InputError(
            f"{flags}: applies to --move-chs routes or dock+routes only, not to {args.move_chs}"
        )
    return chosen or None


def print_history(details: dict[str, Any]) -> None:
    """The loop's rounds, one line each, from a routing record's details."""
    for r in details.get("improvement_history", ()):
        mark = "kept" if r["improved"] else "not kept"
        print(
            f"  round {r['round']}: {r['served']} CHs, {r['uavs']} UAVs, "
            f"{r['energy_j'] / 1e3:.2f} kJ at {r['elapsed_s']:.1f} s ({mark}: {r['note']})"
        )


def print_moved(details: dict[str, Any]) -> None:
    """What moved, from a clustering record's details."""
    if details.get("moved_chs") == "regrouped":
        print(
            f"  CH sites moved (regrouped): members re-planned with the routes, "
            f"{details['start_chs']} CHs by {details['start_method']} before"
        )
    elif details.get("moved_chs", "none") != "none":
        print(
            f"  CH sites moved ({details['moved_chs']}): {details['moved_chs_count']} CHs, "
            f"{details['total_move_m']:.1f} m in all, at most {details['max_move_m']:.1f} m"
        )
