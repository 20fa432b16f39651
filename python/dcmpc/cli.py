"""Command line: ``dcmpc <command> ...`` (argparse front end only; every command calls the API).

Commands are registered in :data:`COMMANDS` as ``name -> (help, add_arguments, run)``
(``simulate``, ``presets``, ``max-push``, ``bench``, ``reproduce``, ``soak``, ``fullbody``); adding
a command is adding one entry.
A command whose flags override scenario keys declares them with
``parser.set_defaults(overrides={dest: (scenario key, flag)})`` so that errors name the flag too.
Exit codes: 0 success (also when the simulated robot falls), 2 bad input (one line on stderr
naming the field and its allowed range), 1 internal error, 130 interrupted. ``--debug`` shows
tracebacks.
"""
from __future__ import annotations

import argparse
import errno
import json
import os
import re
import sys
from typing import Callable, Dict, Optional, Sequence, Tuple

from . import __version__
from .errors import ScenarioError
from .fields import show
from .input_limits import shorten
from .outdir import check_out_dir

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: OSError numbers that describe the user's file system, not a bug (exit 2, one line)
ENVIRONMENT_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOENT,
                      errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.EFBIG, errno.EIO, errno.EEXIST}


class UsageError(Exception):
    """Bad command-line input; the message is one line."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and negative numbers (-1e-3, -inf) accepted as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # No option of ours looks like a number, so any "-<digit>", "-.5", "-inf", "-nan" is a value.
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message: str):
        raise UsageError(f"{self.prog}: error: {message}")


def _number(text: str):
    """int or float when the text is a number, else the text itself (the scenario check rejects it
    with the field's allowed range)."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


# ------------------------------------------------------------------------------------ simulate

#: flag destination -> scenario key (for overrides and for naming the flag in error messages)
#: NMPC flags shared by simulate and max-push (they need --controller nmpc or an nmpc scenario)
NMPC_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "preset": ("controller.preset", "--preset"),
    "variant": ("controller.variant", "--variant"),
    "disable": ("controller.disable", "--disable"),
    "qp_backend": ("controller.qp_backend", "--qp-backend"),
}

SIMULATE_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "controller": ("controller.type", "--controller"),
    "push_force": ("push.force", "--push-force"),
    "push_duration": ("push.duration", "--push-duration"),
    "push_step": ("push.step", "--push-step"),
    "push_time": ("push.time", "--push-time"),
    "push_profile": ("push.profile", "--push-profile"),
    **NMPC_OVERRIDES,
}


def _add_scenario_and_controller(p: argparse.ArgumentParser) -> None:
    from . import controllers

    names = list(controllers.controller_types())
    p.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                   help="scenario file (TOML); omitted: the released code's default walk and push")
    p.add_argument("--controller", metavar="{" + ",".join(names) + "}",
                   help="controller type (default: the scenario's, else 'ankle'); a different type than the "
                        "scenario's drops the scenario's controller keys")


def _add_nmpc_flags(p: argparse.ArgumentParser) -> None:
    from .nmpc import config

    p.add_argument("--preset", metavar="P", help="nmpc: Table I preset (default flat-foot; see dcmpc presets): "
                   + ", ".join(config.KEYS["preset"].choices))
    p.add_argument("--variant", metavar="V", help="nmpc: consistent (default) or reference (the released code)")
    p.add_argument("--disable", nargs="+", metavar="S",
                   help="nmpc: strategies to switch off (their bounds become 0): " + ", ".join(config.STRATEGIES))
    p.add_argument("--qp-backend", metavar="B", help="nmpc: sub-QP solver: riccati (default), active-set or proxqp")


def _overrides(args: argparse.Namespace, table: Dict[str, Tuple[str, str]]) -> dict:
    return {key: getattr(args, dest) for dest, (key, _) in table.items() if getattr(args, dest) is not None}


def _add_simulate(p: argparse.ArgumentParser) -> None:
    _add_scenario_and_controller(p)
    p.add_argument("--push-force", nargs=2, type=_number, metavar=("FX", "FY"), help="push force [N]")
    p.add_argument("--push-duration", type=_number, metavar="S", help="push duration [s]")
    p.add_argument("--push-step", type=_number, metavar="K",
                   help="step in which the push starts (0 = the half step, 2 = 'the 2nd step' at 2.1 s)")
    p.add_argument("--push-time", type=_number, metavar="S", help="push start, seconds after that step began")
    p.add_argument("--push-profile", metavar="CSV",
                   help="force profile time,fx,fy (s since push start, N) instead of --push-force/--push-duration")
    p.add_argument("--out", default=os.path.join("out", "simulate"), metavar="DIR",
                   help="output folder for summary.json, log.npz, figure.png (default: %(default)s)")
    p.add_argument("--no-figure", action="store_true", help="do not draw figure.png (faster)")
    _add_nmpc_flags(p)
    p.add_argument("--list-presets", action="store_true", help="list the nmpc presets and exit")
    p.set_defaults(overrides=SIMULATE_OVERRIDES)


def _run_simulate(args: argparse.Namespace) -> int:
    from .simulation import simulate

    if args.list_presets:
        return _print_presets()
    if args.push_profile is not None and (args.push_force is not None or args.push_duration is not None):
        raise UsageError("dcmpc simulate: error: --push-profile cannot be combined with --push-force or "
                         "--push-duration (a profile replaces the rectangular push)")
    check_out_dir(args.out)
    result = simulate(args.scenario, _overrides(args, SIMULATE_OVERRIDES))
    try:
        paths = result.save(args.out, figure=not args.no_figure)
    except OSError as exc:  # nothing of this run is left in --out (Result.save)
        raise UsageError(f"dcmpc simulate: error: --out: cannot write results to {shorten(args.out)}: "
                         f"{exc.strerror or exc}") from exc
    print(_summary_line(result))
    print(f"wrote {os.path.join(args.out, '')} ({', '.join(os.path.basename(v) for v in paths.values())})")
    return EXIT_OK


def _summary_line(result) -> str:
    s = result.summary()
    ix, iy = s["applied_impulse_Ns"]
    push = (f"push ({ix:.2f}, {iy:.2f}) N·s from {s['push_start_time_s']:.3f} s" if s["push_start_time_s"] is not None
            else "no push applied")
    nmpc = ""
    if "preset" in s:
        off = f", disabled {'/'.join(s['disabled'])}" if s["disabled"] else ""
        nmpc = (f" (preset {s['preset']}, variant {s['variant']}{off}; solve median "
                f"{s['solve_time_us']['median']:.0f} us, max {s['solve_time_us']['max']:.0f} us)")
    return (f"{s['controller']}{nmpc}: {result.outcome()}; max |DCM error| {s['max_dcm_error_m']:.4f} m; {push}; "
            f"{s['end_time_s']:.2f} s walked in {1000 * s['wall_time_s']:.0f} ms")


# ------------------------------------------------------------------------------------ presets


def _add_presets(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", metavar="NAME", help="print this preset's TOML file instead of the list")


def _run_presets(args: argparse.Namespace) -> int:
    if args.name is None:
        return _print_presets()
    from .fields import Choice
    from .nmpc import config

    name = Choice(None, choices=config.KEYS["preset"].choices).parse(args.name, "preset")
    with open(config.load_preset(name).path, encoding="utf-8") as f:
        sys.stdout.write(f.read())
    return EXIT_OK


def _print_presets() -> int:
    from .nmpc import config

    names = config.KEYS["preset"].choices
    width = max(map(len, names))
    for name in names:
        mark = " (default)" if name == config.DEFAULT_PRESET else ""
        print(f"{name:<{width}}  {config.load_preset(name).description}{mark}")
    return EXIT_OK


# ------------------------------------------------------------------------------------ max-push

MAX_PUSH_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "controller": ("controller.type", "--controller"),
    "step": ("push.step", "--step"),
    "time": ("push.time", "--time"),
    "duration": ("push.duration", "--duration"),
    **NMPC_OVERRIDES,
}
#: search settings (not scenario keys), for naming the flag in errors
MAX_PUSH_SETTINGS: Dict[str, Tuple[str, str]] = {
    "direction": ("max_push.direction", "--direction"),
    "resolution": ("max_push.resolution", "--resolution"),
    "start": ("max_push.start", "--start"),
    "cap": ("max_push.cap", "--cap"),
    "jobs": ("max_push.jobs", "--jobs"),
}


def _add_max_push(p: argparse.ArgumentParser) -> None:
    _add_scenario_and_controller(p)
    p.add_argument("--direction", nargs=2, type=_number, metavar=("DX", "DY"), default=[1.0, 0.0],
                   help="push direction, normalised (default: 1 0, forward)")
    p.add_argument("--step", type=_number, metavar="K", help="step in which the push starts (default: the scenario's)")
    p.add_argument("--time", type=_number, metavar="S", help="push start [s] after that step began (default: the "
                   "scenario's)")
    p.add_argument("--duration", type=_number, metavar="S", help="push duration [s] (default: the scenario's, 0.05)")
    _add_nmpc_flags(p)
    p.add_argument("--resolution", type=_number, default=10.0, metavar="N",
                   help="force grid step [N] (default: %(default)s)")
    p.add_argument("--start", type=_number, default=80.0, metavar="N",
                   help="first force of the doubling bracket [N] (default: %(default)s)")
    p.add_argument("--cap", type=_number, default=5000.0, metavar="N",
                   help="largest force tried [N] (default: %(default)s)")
    p.add_argument("--no-monotone-check", action="store_true", help="skip the extra walk at max + 2 resolution")
    p.add_argument("--jobs", type=_number, default=1, metavar="N",
                   help="walks at the same time (threads): fewer rounds, more walks (default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={**MAX_PUSH_OVERRIDES, **MAX_PUSH_SETTINGS})


def _run_max_push(args: argparse.Namespace) -> int:
    from .experiments.max_push import max_push

    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    out = max_push(args.scenario, _overrides(args, MAX_PUSH_OVERRIDES), direction=args.direction,
                   resolution=args.resolution, start=args.start, cap=args.cap,
                   check_monotone=not args.no_monotone_check, jobs=args.jobs, progress=progress)
    print(_json_lines(out))
    return EXIT_OK


def _json_lines(d: dict) -> str:
    """A JSON object with one top-level key per line (values compact)."""
    return "{\n" + ",\n".join(f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in d.items()) + "\n}"


def _flag_for(key: Optional[str], args: argparse.Namespace) -> Optional[str]:
    """The command-line flag that set scenario ``key``, if any (commands declare ``overrides``)."""
    for dest, (k, flag) in getattr(args, "overrides", {}).items():
        if key is not None and (key == k or key.startswith(k + "[")) and getattr(args, dest, None) is not None:
            return flag
    return None


# ------------------------------------------------------------------------------------ bench


def _add_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("--horizon", nargs="+", type=int, default=[10, 15, 20], metavar="H",
                   help="horizons to measure (default: 10 15 20)")
    p.add_argument("--variant", default="consistent", choices=["consistent", "reference"], help="nmpc variant")
    p.add_argument("--backend", default="riccati", choices=["riccati", "active-set", "proxqp"], help="sub-QP solver")
    p.add_argument("--repeats", type=int, default=5, metavar="N", help="replays / walks per horizon (default 5)")
    p.add_argument("--every", type=int, default=20, metavar="K", help="record every K-th call (default 20)")
    p.add_argument("--no-walk", action="store_true", help="skip the closed-loop walk timing (replay only)")
    p.add_argument("--json", action="store_true", help="print JSON (a list, or one object for one horizon)")


def _run_bench(args: argparse.Namespace) -> int:
    from .experiments import bench

    if any(not 1 <= h <= 64 for h in args.horizon) or args.repeats < 1 or args.every < 1:
        raise UsageError("dcmpc bench: error: --horizon must be in [1, 64], --repeats and --every >= 1")
    argv = ["--horizon", *map(str, args.horizon), "--variant", args.variant, "--backend", args.backend,
            "--repeats", str(args.repeats), "--every", str(args.every)] + ["--no-walk"] * args.no_walk \
        + ["--json"] * args.json
    code = bench.reexec_with_counter(argv)  # once, with the LD_PRELOAD allocation counter (Linux)
    if code is not None:
        return code
    rows = bench.bench(args.horizon, args.variant, args.backend, args.repeats, args.every, walk=not args.no_walk)
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows, indent=2))
    else:
        print(bench.machine_line(rows[0]["machine"]))
        for row in rows:
            print(bench.format_row(row))
    return EXIT_OK


# ------------------------------------------------------------------------------------ reproduce


def _add_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="reduced grid (2 timings, fewer controllers): a few minutes")
    p.add_argument("--out", default=os.path.join("out", "reproduce"), metavar="DIR",
                   help="output folder (default: %(default)s)")
    p.add_argument("--workers", type=_number, default=None, metavar="N",
                   help="local Dask worker processes (default: the CPU count; 0: no Dask, in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://host:8786 (every worker needs dcmpc installed)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in DIR/sweep.jsonl (skip finished points)")
    p.add_argument("--repair", action="store_true", help="keep the valid records of a damaged DIR/sweep.jsonl (the "
                   "rest goes to sweep.jsonl.dropped), say what was dropped, and stop; then --resume")
    p.add_argument("--no-figures", action="store_true", help="numbers only (results.json, results.md)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={"workers": ("workers", "--workers"), "scheduler": ("scheduler", "--scheduler"),
                              "resume": ("resume", "--resume")})


def _run_reproduce(args: argparse.Namespace) -> int:
    from .experiments.reproduce import reproduce

    if args.repair:
        return _repair(args.out, "sweep.jsonl")
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    results = reproduce(args.out, quick=args.quick, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, figures=not args.no_figures, progress=progress)
    print(os.path.join(args.out, "results.md"))
    return EXIT_INTERNAL if results["failed_points"] else EXIT_OK


# ------------------------------------------------------------------------------------ soak


def _add_soak(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=_number, default=10000, metavar="N", help="random pushed walks (default: %(default)s)")
    p.add_argument("--seed", type=_number, default=0, metavar="S", help="random seed (default: %(default)s)")
    p.add_argument("--out", default=os.path.join("out", "soak"), metavar="DIR", help="output folder (default: %(default)s)")
    p.add_argument("--workers", type=_number, default=None, metavar="N",
                   help="local Dask worker processes (default: the CPU count; 0: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786)")
    p.add_argument("--resume", action="store_true", help="continue DIR/soak.jsonl (skip finished runs)")
    p.add_argument("--repair", action="store_true", help="keep the valid records of a damaged DIR/soak.jsonl, say "
                   "what was dropped, and stop; then --resume")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={"workers": ("workers", "--workers"), "scheduler": ("scheduler", "--scheduler"),
                              "runs": ("soak.runs", "--runs"), "seed": ("soak.seed", "--seed")})


def _check_int(key: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ScenarioError(key, f"must be an integer in [{lo}, {hi}], got {show(value)}")


def _every_nth_line(n: int) -> Callable[[str], None]:
    """A progress callback printing every n-th line to stderr."""
    count = [0]

    def say(line: str) -> None:
        count[0] += 1
        if count[0] % n == 0:
            print(line, file=sys.stderr, flush=True)

    return say


def _run_soak(args: argparse.Namespace) -> int:
    from .experiments import soak

    if args.repair:
        return _repair(args.out, soak.RESULTS_FILE)
    _check_int("soak.runs", args.runs, 1, 10**7)
    _check_int("soak.seed", args.seed, 0, 2**63 - 1)
    progress = None if args.quiet else _every_nth_line(max(1, args.runs // 100))
    rep = soak.run_soak(args.out, args.runs, args.seed, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, progress=progress)
    print(_json_lines(rep))
    return EXIT_OK if rep["promises_hold"] else EXIT_INTERNAL


def _repair(out: str, name: str) -> int:
    """``--repair``: keep the valid records of OUT/NAME, print what was dropped."""
    from .sweep import repair

    print(repair(os.path.join(check_out_dir(out), name)).describe())
    return EXIT_OK


# ------------------------------------------------------------------------------------ fullbody
# (its own module, imported only when used: the MuJoCo extra is optional)


def _add_fullbody(p: argparse.ArgumentParser) -> None:
    from .fullbody.cli import add_arguments

    add_arguments(p)


def _run_fullbody(args: argparse.Namespace) -> int:
    from .fullbody.cli import run

    return run(args)


# ------------------------------------------------------------------------------------ entry point

#: command -> (help, add_arguments(parser), run(args) -> exit code)
COMMANDS: Dict[str, Tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {
    "simulate": ("simulate one walk and write summary.json, log.npz and figure.png", _add_simulate, _run_simulate),
    "presets": ("list the nmpc presets (Table I rows), or print one", _add_presets, _run_presets),
    "max-push": ("largest recovered push force along a direction: doubling, then bisection on a force grid "
                 "(assumes recovery is monotone in the force; checks max + 2 resolution); prints JSON",
                 _add_max_push, _run_max_push),
    "bench": ("NMPC solve time (median/p90/p99/max), iterations and heap allocations per solve, per horizon",
              _add_bench, _run_bench),
    "reproduce": ("the paper's figures and numbers (Figs. 3-8, Fig. 4 map with the ceiling, attribution) on a Dask "
                  "sweep; writes results.json, results.md, the figures", _add_reproduce, _run_reproduce),
    "soak": ("random pushes through nmpc and baseline on a Dask sweep: crashes, non-finite values, commands "
             "outside limits, heap allocations, worst solve time", _add_soak, _run_soak),
    "fullbody": ("full-body walk on a MuJoCo biped (extra [fullbody]): simulate (summary, log, video) or max-push",
                 _add_fullbody, _run_fullbody),
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="dcmpc", description="Push-recovery control for bipedal robots (LIPFM simulation).")
    parser.add_argument("--version", action="version", version=f"dcmpc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_text, add_arguments, run) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_arguments(p)
        p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
        p.set_defaults(run=run)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    args = None
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            raise UsageError(f"dcmpc: error: missing command (one of: {', '.join(COMMANDS)}); see dcmpc --help")
        return args.run(args)
    except UsageError as exc:
        if debug:
            raise
        _print_error(str(exc))
        return EXIT_USAGE
    except ScenarioError as exc:
        if debug:
            raise
        flag = _flag_for(exc.key, args) if args is not None else None
        prog = f"dcmpc {args.command}" if args is not None else "dcmpc"
        _print_error(f"{prog}: error: {exc}" + (f" (from {flag})" if flag else ""))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _print_error("dcmpc: interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (dcmpc presets | head): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:
        if debug:
            raise
        if isinstance(exc, OSError) and exc.errno in ENVIRONMENT_ERRORS:
            # the file system refused (full disk, read-only, permissions): the user's environment, not a bug
            where = f"{shorten(exc.filename)}: " if exc.filename else ""
            prog = f"dcmpc {args.command}" if args is not None else "dcmpc"
            _print_error(f"{prog}: error: cannot write or read {where}{exc.strerror or exc}")
            return EXIT_USAGE
        # a bug, not bad input
        _print_error(f"dcmpc: internal error: {type(exc).__name__}: {shorten(exc)} (rerun with --debug for the "
                     "traceback)")
        return EXIT_INTERNAL


def _print_error(message: str) -> None:
    print(" ".join(message.split()), file=sys.stderr)
