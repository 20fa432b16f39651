"""``dcmpc soak``: random pushes through nmpc and baseline on a Dask sweep."""
from __future__ import annotations

import argparse
import os

from .arguments import EXIT_INTERNAL, EXIT_OK, add_sweep_engine_flags, check_int, every_nth_line, json_lines, \
    number, repair_results

NAME = "soak"
ORDER = 60
HELP = ("random pushes through nmpc and baseline on a Dask sweep: crashes, non-finite values, commands "
        "outside limits, heap allocations, worst solve time")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=number, default=10000, metavar="N", help="random pushed walks (default: %(default)s)")
    p.add_argument("--seed", type=number, default=0, metavar="S", help="random seed (default: %(default)s)")
    p.add_argument("--out", default=os.path.join("out", "soak"), metavar="DIR", help="output folder (default: %(default)s)")
    engine = add_sweep_engine_flags(p, "soak.jsonl", "runs")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={**engine, "runs": ("soak.runs", "--runs"), "seed": ("soak.seed", "--seed")})


def run(args: argparse.Namespace) -> int:
    from ..experiments import soak

    if args.repair:
        return repair_results(args, soak.RESULTS_FILE)
    check_int("soak.runs", args.runs, 1, 10**7)
    check_int("soak.seed", args.seed, 0, 2**63 - 1)
    progress = None if args.quiet else every_nth_line(max(1, args.runs // 100))
    rep = soak.run_soak(args.out, args.runs, args.seed, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, progress=progress)
    print(json_lines(rep))
    return EXIT_OK if rep["promises_hold"] else EXIT_INTERNAL
