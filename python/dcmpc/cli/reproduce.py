"""``dcmpc reproduce``: the paper's figures and numbers on a Dask sweep."""
from __future__ import annotations

import argparse
import os

from .arguments import EXIT_INTERNAL, EXIT_OK, add_repair_flag, number, progress_printer, repair_results

NAME = "reproduce"
ORDER = 50
HELP = ("the paper's figures and numbers (Figs. 3-8, Fig. 4 map with the ceiling, attribution) on a Dask "
        "sweep; writes results.json, results.md, the figures")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="reduced grid (4 timings, fewer ablations and attribution runs): a few minutes")
    p.add_argument("--out", default=os.path.join("out", "reproduce"), metavar="DIR",
                   help="output folder (default: %(default)s)")
    p.add_argument("--workers", type=number, default=None, metavar="N",
                   help="local Dask worker processes (default: the CPU count; 0: no Dask, in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://host:8786 (every worker needs dcmpc installed)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in DIR (an error if DIR holds another version's or settings' results); "
                        "without it, a rerun continues DIR when its manifest.json matches, else writes to DIR-2")
    add_repair_flag(p, "sweep.jsonl")
    p.add_argument("--no-figures", action="store_true", help="numbers only (results.json, results.md)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={"workers": ("workers", "--workers"), "scheduler": ("scheduler", "--scheduler"),
                              "resume": ("resume", "--resume")})


def run(args: argparse.Namespace) -> int:
    from ..experiments.reproduce import reproduce

    if args.repair:
        return repair_results(args, "sweep.jsonl")
    results = reproduce(args.out, quick=args.quick, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, figures=not args.no_figures, progress=progress_printer(args.quiet))
    print(os.path.join(results["out_dir"], "results.md"))
    return EXIT_INTERNAL if results["failed_points"] else EXIT_OK
