"""The output paths of a command, checked before any work so that a bad path costs no solve."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from milp_uav.errors import InputError

Outputs = list[tuple[str, str, str]]  # (path, option, kind: file | image | dir)


def file_outputs(*names: str) -> Callable[[argparse.Namespace], Outputs]:
    """The outputs of a command whose options ``names`` (json, plot, out) each name a file."""

    def outputs(args: argparse.Namespace) -> Outputs:
        found = []
        for name in names:
            value = getattr(args, name, None)
            if value:
                kind = "image" if name == "plot" else "file"
                found.append((value, "--" + name, kind))
        return found

    return outputs


def sweep_outputs(args: argparse.Namespace) -> Outputs:
    return [(args.out, "--out", "dir"), (str(Path(args.out) / "cache"), "--out", "dir")]


def check_paths(args: argparse.Namespace) -> None:
    """Refuse every output that could not be written, and any output that is also an input."""
    from milp_uav.io import check_output_dir, check_output_file, output_target

    outputs: Outputs = args.outputs(args) if getattr(args, "outputs", None) else []
    inputs = [getattr(args, "scenario", None), getattr(args, "instance", None)]
    inputs.append(getattr(args, "sensors", None))
    inputs += getattr(args, "instances", None) or []
    inputs.append(getattr(args, "solution", None))
    read = {output_target(p).resolve() for p in inputs if p}
    for path, option, kind in outputs:
        if kind == "dir":
            check_output_dir(path, option)
            continue
        check_output_file(path, option)
        if output_target(path).resolve() in read:
            raise InputError(f"{option} {path}: is also an input file; give another name")
        if kind == "image":
            from milp_uav.plots import image_format

            image_format(path)
