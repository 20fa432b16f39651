"""``dcmpc bench``: NMPC solve time, iterations and heap allocations per solve, per horizon."""
from __future__ import annotations

import argparse
import json

from ..outdir import check_out_file
from .arguments import EXIT_OK, UsageError, alias, check_int, number, write_json_out

NAME = "bench"
ORDER = 40
HELP = "NMPC solve time (median/p90/p99/max), iterations and heap allocations per solve, per horizon"

#: flag -> (key in error messages, allowed integer range)
LIMITS = {"horizon": ("bench.horizon", 1, 64), "repeats": ("bench.repeats", 1, 1000),
          "every": ("bench.every", 1, 100000)}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--horizon", nargs="+", type=number, default=[10, 15, 20], metavar="H",
                   help="horizons to measure, each in [1, 64] stages (default: 10 15 20)")
    p.add_argument("--variant", default="consistent", choices=["consistent", "reference"],
                   help="nmpc variant (default: %(default)s)")
    p.add_argument("--qp-backend", default="riccati", choices=["riccati", "active-set", "proxqp"],
                   help="sub-QP solver (default: %(default)s)")
    alias(p, "--backend", "--qp-backend", choices=["riccati", "active-set", "proxqp"])
    p.add_argument("--preset", metavar="P", help="nmpc preset (default: flat-foot; see dcmpc presets)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="controller_keys",
                   help="a further [controller] key (TOML value), e.g. --set terminal_capture=true; repeatable")
    p.add_argument("--repeats", type=number, default=5, metavar="N",
                   help="replays / walks per horizon, in [1, 1000] (default: %(default)s)")
    p.add_argument("--every", type=number, default=20, metavar="K",
                   help="record every K-th call, in [1, 100000] (default: %(default)s)")
    p.add_argument("--no-walk", action="store_true", help="skip the closed-loop walk timing (replay only)")
    p.add_argument("--replay-set", default="reference", choices=["reference", "ceiling"],
                   help="recorded problems to replay: reference (1 nominal + 3 pushed walks) or ceiling "
                        "(4 walks pushed at 95 %% of the max-push map's largest pushes) (default: %(default)s)")
    p.add_argument("--predictive-prepare", action="store_true",
                   help="time the NMPC with controller.predictive_prepare on (prepare() solves at the predicted DCM "
                        "error; the recorded problems are the default controller's)")
    p.add_argument("--json", action="store_true", help="print JSON (a list, or one object for one horizon)")
    p.add_argument("--out", metavar="FILE.json", help="also write the results as JSON to this file")
    p.set_defaults(overrides={dest: (key, "--" + dest) for dest, (key, _, _) in LIMITS.items()})


def _controller_keys(items) -> dict:
    """``KEY=VALUE`` strings -> {KEY: value} with VALUE read as a TOML value (true, 1e5, [1, 2], "s")."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"dcmpc bench: error: --set: expected KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError as e:
            raise UsageError(f"dcmpc bench: error: --set {key.strip()}: not a TOML value: {value!r} ({e})")
    return out


def run(args: argparse.Namespace) -> int:
    from ..experiments import bench

    for dest, (key, lo, hi) in LIMITS.items():  # ScenarioError naming the key and its range (exit 2)
        values = getattr(args, dest)
        for i, value in enumerate(values if isinstance(values, list) else [values]):
            check_int(f"{key}[{i}]" if isinstance(values, list) else key, value, lo, hi)
    if args.out is not None:  # before the measurement: a bad --out fails at once
        check_out_file(args.out)
    argv = ["--horizon", *map(str, args.horizon), "--variant", args.variant, "--qp-backend", args.qp_backend,
            "--repeats", str(args.repeats), "--every", str(args.every), "--replay-set", args.replay_set] \
        + ["--no-walk"] * args.no_walk \
        + ["--json"] * args.json + (["--out", args.out] if args.out is not None else []) \
        + ["--predictive-prepare"] * args.predictive_prepare \
        + (["--preset", args.preset] if args.preset is not None else []) \
        + [a for kv in args.controller_keys for a in ("--set", kv)]
    code = bench.reexec_with_counter(argv)  # once, with the LD_PRELOAD allocation counter (Linux)
    if code is not None:
        return code
    rows = bench.bench(args.horizon, args.variant, args.qp_backend, args.repeats, args.every, walk=not args.no_walk,
                       preset=args.preset, predictive_prepare=args.predictive_prepare,
                       extra=_controller_keys(args.controller_keys), replay_set=args.replay_set)
    write_json_out(args.out, {"results": rows}, "dcmpc bench")
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows, indent=2))
    else:
        print(bench.machine_line(rows[0]["machine"]))
        for row in rows:
            print(bench.format_row(row))
    return EXIT_OK
