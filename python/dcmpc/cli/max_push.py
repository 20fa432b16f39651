"""``dcmpc max-push``: the largest recovered push along a direction; prints JSON."""
from __future__ import annotations

import argparse

from ..outdir import check_out_file
from .arguments import (EXIT_OK, MAX_PUSH_OVERRIDES, add_max_push_search, json_lines, overrides, progress_printer,
                        write_json_out)

NAME = "max-push"
ORDER = 30
HELP = ("largest recovered push force along a direction: doubling, then bisection on a force grid "
        "(assumes recovery is monotone in the force; checks max + 2 resolution); prints JSON")


ROBOTS = ("gazelle-like", "g1", "talos")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_max_push_search(p)
    p.add_argument("--robot", choices=ROBOTS, default=None,
                   help="robot parameters: gazelle-like (the scenario's [robot], default) or the LIPFM parameters "
                   "and nominal gait derived from a humanoid model (g1, talos; extra [fullbody]); "
                   "dcmpc fullbody max-push: the body (default: the scenario's [fullbody] robot, else gazelle-like)")


def robot_overrides(args: argparse.Namespace) -> dict:
    """The derived LIPFM parameters of --robot as scenario overrides ({} for gazelle-like)."""
    if getattr(args, "robot", None) in (None, "gazelle-like"):
        return {}
    from ..fullbody.robot_parameters import robot_parameters

    return robot_parameters(args.robot).overrides()


def search(args: argparse.Namespace, **kwargs) -> dict:
    """max_push with the flags of :func:`add_max_push_search` (kwargs: jobs, simulate_fn)."""
    from ..experiments.max_push import max_push

    kwargs.setdefault("jobs", args.jobs)
    return max_push(args.scenario, {**robot_overrides(args), **overrides(args, MAX_PUSH_OVERRIDES)}, direction=args.push_direction,
                    resolution=args.resolution, start=args.start, cap=args.cap,
                    check_monotone=not args.no_monotone_check, progress=progress_printer(args.quiet), **kwargs)


def run(args: argparse.Namespace) -> int:
    if args.out is not None:  # before the search (minutes): a bad --out fails at once
        check_out_file(args.out)
    out = search(args)
    out["robot"] = args.robot or "gazelle-like"
    write_json_out(args.out, out, "dcmpc max-push")
    print(json_lines(out))
    return EXIT_OK
