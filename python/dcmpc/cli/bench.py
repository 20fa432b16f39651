"""``dcmpc bench``: NMPC solve time, iterations and heap allocations per solve, per horizon."""
from __future__ import annotations

import argparse
import json

from .arguments import EXIT_OK, UsageError, alias, write_json_out

NAME = "bench"
ORDER = 40
HELP = "NMPC solve time (median/p90/p99/max), iterations and heap allocations per solve, per horizon"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--horizon", nargs="+", type=int, default=[10, 15, 20], metavar="H",
                   help="horizons to measure (default: 10 15 20)")
    p.add_argument("--variant", default="consistent", choices=["consistent", "reference"],
                   help="nmpc variant (default: %(default)s)")
    p.add_argument("--qp-backend", default="riccati", choices=["riccati", "active-set", "proxqp"],
                   help="sub-QP solver (default: %(default)s)")
    alias(p, "--backend", "--qp-backend", choices=["riccati", "active-set", "proxqp"])
    p.add_argument("--preset", metavar="P", help="nmpc preset (default: flat-foot; see dcmpc presets)")
    p.add_argument("--repeats", type=int, default=5, metavar="N", help="replays / walks per horizon (default: %(default)s)")
    p.add_argument("--every", type=int, default=20, metavar="K", help="record every K-th call (default: %(default)s)")
    p.add_argument("--no-walk", action="store_true", help="skip the closed-loop walk timing (replay only)")
    p.add_argument("--predictive-prepare", action="store_true",
                   help="time the NMPC with controller.predictive_prepare on (prepare() solves at the predicted DCM "
                        "error; the recorded problems are the default controller's)")
    p.add_argument("--json", action="store_true", help="print JSON (a list, or one object for one horizon)")
    p.add_argument("--out", metavar="FILE.json", help="also write the results as JSON to this file")


def run(args: argparse.Namespace) -> int:
    from ..experiments import bench

    if any(not 1 <= h <= 64 for h in args.horizon) or args.repeats < 1 or args.every < 1:
        raise UsageError("dcmpc bench: error: --horizon must be in [1, 64], --repeats and --every >= 1")
    argv = ["--horizon", *map(str, args.horizon), "--variant", args.variant, "--qp-backend", args.qp_backend,
            "--repeats", str(args.repeats), "--every", str(args.every)] + ["--no-walk"] * args.no_walk \
        + ["--json"] * args.json + (["--out", args.out] if args.out is not None else []) \
        + ["--predictive-prepare"] * args.predictive_prepare \
        + (["--preset", args.preset] if args.preset is not None else [])
    code = bench.reexec_with_counter(argv)  # once, with the LD_PRELOAD allocation counter (Linux)
    if code is not None:
        return code
    rows = bench.bench(args.horizon, args.variant, args.qp_backend, args.repeats, args.every, walk=not args.no_walk,
                       preset=args.preset, predictive_prepare=args.predictive_prepare)
    write_json_out(args.out, {"results": rows}, "dcmpc bench")
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows, indent=2))
    else:
        print(bench.machine_line(rows[0]["machine"]))
        for row in rows:
            print(bench.format_row(row))
    return EXIT_OK
