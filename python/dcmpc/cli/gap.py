"""``dcmpc gap``: a controller's walk over the ceiling's optimal plan at one map point (docs/gap.md)."""
from __future__ import annotations

import argparse

from ..input_limits import shorten
from .arguments import (EXIT_OK, MAX_PUSH_OVERRIDES, UsageError, add_nmpc_flags, add_push_timing,
                        add_scenario_and_controller, alias, json_lines, number, overrides, progress_printer)

NAME = "gap"
ORDER = 35
HELP = ("where a controller loses against the ceiling at one map point: its walk and the ceiling's plan at the "
        "same push (CMP, hip, footholds, step durations, DCM), what each strategy absorbed; writes DIR/gap.json, "
        "series.csv/.json, gap.png")

SETTINGS = {
    "push_direction": ("gap.direction", "--push-direction"),
    "force": ("gap.force", "--force"),
    "resolution": ("max_push.resolution", "--resolution"),
    "out": ("out", "--out"),
    "reaction_delay": ("ceiling.reaction_delay", "--reaction-delay"),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_and_controller(p)
    p.add_argument("--push-direction", nargs=2, type=number, metavar=("DX", "DY"), default=[1.0, 0.0],
                   help="push direction, normalised (default: 1 0, forward; 0 1 pushes toward +y, left)")
    add_push_timing(p)
    alias(p, "--direction", "--push-direction", nargs=2, type=number, metavar=("DX", "DY"))
    alias(p, "--step", "--push-step", type=number)
    alias(p, "--time", "--push-time", type=number)
    alias(p, "--duration", "--push-duration", type=number)
    add_nmpc_flags(p)
    p.add_argument("--force", type=number, metavar="NEWTONS",
                   help="push force [N] of the compared walk and plan (default: the controller's first failing "
                        "force, its max push + resolution)")
    p.add_argument("--resolution", type=number, default=10.0, metavar="NEWTONS",
                   help="force grid step of the controller's max-push search [N] (default: %(default)s N)")
    p.add_argument("--reaction-delay", type=number, metavar="SECONDS",
                   help="also the reaction-delay (information-limited) bound: the ceiling with every input of the "
                        "first SECONDS after the push start fixed to the unpushed walk's, in [0, 0.5] s, and the "
                        "controller's equivalent reaction delay (docs/ceiling.md §8; default: not computed)")
    p.add_argument("--out", metavar="DIR", default="out/gap", help="output directory (default: %(default)s)")
    p.add_argument("--no-figure", action="store_true", help="do not draw gap.png")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={**MAX_PUSH_OVERRIDES, **SETTINGS})


def run(args: argparse.Namespace) -> int:
    from ..experiments.gap import gap, write
    from ..outdir import check_out_dir

    check_out_dir(args.out)  # before the search and the ceiling: a bad --out fails at once
    out = gap(args.scenario, overrides(args, MAX_PUSH_OVERRIDES), direction=args.push_direction, force=args.force,
              resolution=args.resolution, progress=progress_printer(args.quiet), reaction_delay=args.reaction_delay)
    try:
        paths = write(out, args.out, figure=not args.no_figure)
    except OSError as exc:  # a full disk, a folder that vanished: nothing of this run is left in it
        raise UsageError(f"dcmpc gap: error: --out: cannot write results to {shorten(args.out)}: "
                         f"{exc.strerror or exc}") from exc
    s = out["summary"]
    absorbed = s["absorbed_m"]
    brief = {key: s[key] for key in ("direction", "step", "time_s", "force_N", "controller_max_force_N",
                                     "ceiling_max_force_N", "share_of_ceiling", "walk_outcome", "push_m")}
    for who in ("controller", "ceiling_plan", "controller_at_max", "ceiling_at_max"):
        if who in absorbed:
            brief["absorbed_m_" + who] = {k: round(v, 5) for k, v in absorbed[who].items() if k != "by_window"}
    if "causal_bound" in s:
        brief["causal_bound"] = s["causal_bound"]
    brief["files"] = paths
    print(json_lines(brief))
    return EXIT_OK
