"""``dcmpc simulate``: one walk; writes summary.json, log.npz and figure.png."""
from __future__ import annotations

import argparse
import os

from .arguments import (EXIT_OK, SIMULATE_OVERRIDES, WALK_OVERRIDES, UsageError, number, add_nmpc_flags, add_push_flags,
                        add_scenario_and_controller, check_push_flags, overrides, summary_line)
from ..input_limits import shorten
from ..outdir import check_out_dir
from .presets import print_presets

NAME = "simulate"
ORDER = 10
HELP = "simulate one walk and write summary.json, log.npz and figure.png (and a Rerun recording: --rerun)"


def add_walk_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    """Scenario, controller, push, --out, --no-figure, nmpc flags (also ``fullbody simulate``)."""
    add_scenario_and_controller(p)
    add_push_flags(p)
    p.add_argument("--out", default=default_out, metavar="DIR",
                   help="output folder for summary.json, log.npz, figure.png (default: %(default)s)")
    p.add_argument("--no-figure", action="store_true", help="do not draw figure.png (faster)")
    add_rerun_flag(p)
    add_nmpc_flags(p)
    p.add_argument("--list-presets", action="store_true", help="list the nmpc presets and exit")
    p.set_defaults(overrides=SIMULATE_OVERRIDES)


def add_rerun_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rerun", metavar="FILE.rrd", default=None,
                   help="also write a Rerun recording: every logged channel as a time series and the 3-D scene "
                   "(COM, DCM, CMP, ZMP, feet, footholds, push arrow); open it with `rerun FILE.rrd` "
                   "(extra [rerun], rerun-sdk pinned)")


def check_rerun_flag(args: argparse.Namespace, prog: str) -> None:
    """Before the walk: --rerun needs the SDK and a writable file path."""
    if getattr(args, "rerun", None) is None:
        return
    from ..errors import ScenarioError
    from ..outdir import check_out_file
    from ..recording_rerun import MISSING_HINT, available

    if not available():
        raise UsageError(f"{prog}: error: --rerun: {MISSING_HINT}")
    try:
        check_out_file(args.rerun, "--rerun")
    except ScenarioError as exc:
        raise UsageError(f"{prog}: error: {exc}") from exc


def write_rerun_flag(args: argparse.Namespace, result, paths: dict, prog: str) -> None:
    if getattr(args, "rerun", None) is None:
        return
    from ..recording_rerun import write_rerun

    try:
        paths["rerun"] = write_rerun(result, args.rerun)
    except OSError as exc:
        raise UsageError(f"{prog}: error: --rerun: cannot write {shorten(args.rerun)}: {exc.strerror or exc}") from exc


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_walk_arguments(p, os.path.join("out", "simulate"))
    p.add_argument("--walk-velocity", nargs=3, type=number, metavar=("VX", "VY", "WZ"),
                   help="walk continuously with this velocity command [m/s, m/s, rad/s] until --duration, then stop")
    p.add_argument("--duration", type=number, metavar="SECONDS",
                   help="continuous walking: walk time of the stop command [s] (default: 10 s)")
    p.add_argument("--push-at", type=number, metavar="SECONDS",
                   help="push start as an absolute walk time [s] (instead of --push-step/--push-time)")
    p.set_defaults(overrides={**SIMULATE_OVERRIDES, **WALK_OVERRIDES})


def save(result, out: str, figure: bool, prog: str) -> dict:
    """result.save(out) with a write failure as a usage error naming --out (nothing of this run is
    left in ``out``: Result.save writes its files as one set)."""
    try:
        return result.save(out, figure=figure)
    except OSError as exc:
        raise UsageError(f"{prog}: error: --out: cannot write results to {shorten(out)}: {exc.strerror or exc}") \
            from exc


def wrote_line(out: str, paths: dict) -> str:
    files = {k: v for k, v in paths.items() if k != "rerun"}
    line = f"wrote {os.path.join(out, '')} ({', '.join(os.path.basename(v) for v in files.values())})"
    if "rerun" in paths:
        line += f" and {paths['rerun']} (open: rerun {paths['rerun']})"
    return line


def run(args: argparse.Namespace) -> int:
    from ..simulation import simulate

    if args.list_presets:
        return print_presets()
    check_push_flags(args, "dcmpc simulate")
    check_out_dir(args.out)
    check_rerun_flag(args, "dcmpc simulate")
    result = simulate(args.scenario, {**overrides(args, SIMULATE_OVERRIDES), **overrides(args, WALK_OVERRIDES)})
    paths = save(result, args.out, not args.no_figure, "dcmpc simulate")
    write_rerun_flag(args, result, paths, "dcmpc simulate")
    print(summary_line(result))
    print(wrote_line(args.out, paths))
    return EXIT_OK
