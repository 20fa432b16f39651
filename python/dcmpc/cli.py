"""Command line: ``dcmpc <command> ...`` (argparse front end only; every command calls the API).

Commands are registered in :data:`COMMANDS` as ``name -> (help, add_arguments, run)``; adding
``max-push``, ``bench`` or ``reproduce`` is adding one entry. A command whose flags override scenario
keys declares them with ``parser.set_defaults(overrides={dest: (scenario key, flag)})`` so that
errors name the flag too. Exit codes: 0 success (also when the simulated
robot falls), 2 bad input (one line on stderr naming the field and its allowed range), 1 internal
error, 130 interrupted. ``--debug`` shows tracebacks.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
from typing import Callable, Dict, Optional, Sequence, Tuple

from . import __version__
from .errors import ScenarioError

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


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
SIMULATE_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "controller": ("controller.type", "--controller"),
    "push_force": ("push.force", "--push-force"),
    "push_duration": ("push.duration", "--push-duration"),
    "push_step": ("push.step", "--push-step"),
    "push_time": ("push.time", "--push-time"),
    "push_profile": ("push.profile", "--push-profile"),
}


def _add_simulate(p: argparse.ArgumentParser) -> None:
    from . import controllers

    names = list(controllers.controller_types())
    p.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                   help="scenario file (TOML); omitted: the released code's default walk and push")
    p.add_argument("--controller", metavar="{" + ",".join(names) + "}",
                   help="controller type (default: the scenario's, else 'ankle'); a different type than the "
                        "scenario's drops the scenario's controller keys")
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
    p.set_defaults(overrides=SIMULATE_OVERRIDES)


def _run_simulate(args: argparse.Namespace) -> int:
    from .simulation import simulate

    if args.push_profile is not None and (args.push_force is not None or args.push_duration is not None):
        raise UsageError("dcmpc simulate: error: --push-profile cannot be combined with --push-force or "
                         "--push-duration (a profile replaces the rectangular push)")
    overrides = {key: getattr(args, dest) for dest, (key, _) in SIMULATE_OVERRIDES.items()
                 if getattr(args, dest) is not None}
    result = simulate(args.scenario, overrides)
    try:
        paths = result.save(args.out, figure=not args.no_figure)
    except OSError as exc:
        reason = exc.strerror or exc
        raise UsageError(f"dcmpc simulate: error: --out: cannot write results to {args.out}: {reason}") from exc
    print(_summary_line(result))
    print(f"wrote {os.path.join(args.out, '')} ({', '.join(os.path.basename(v) for v in paths.values())})")
    return EXIT_OK


def _summary_line(result) -> str:
    s = result.summary()
    ix, iy = s["applied_impulse_Ns"]
    push = (f"push ({ix:.2f}, {iy:.2f}) N·s from {s['push_start_time_s']:.3f} s" if s["push_start_time_s"] is not None
            else "no push applied")
    return (f"{s['controller']}: {result.outcome()}; max |DCM error| {s['max_dcm_error_m']:.4f} m; {push}; "
            f"{s['end_time_s']:.2f} s walked in {1000 * s['wall_time_s']:.0f} ms")


def _flag_for(key: Optional[str], args: argparse.Namespace) -> Optional[str]:
    """The command-line flag that set scenario ``key``, if any (commands declare ``overrides``)."""
    for dest, (k, flag) in getattr(args, "overrides", {}).items():
        if k == key and getattr(args, dest, None) is not None:
            return flag
    return None


# ------------------------------------------------------------------------------------ entry point

#: command -> (help, add_arguments(parser), run(args) -> exit code)
COMMANDS: Dict[str, Tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {
    "simulate": ("simulate one walk and write summary.json, log.npz and figure.png", _add_simulate, _run_simulate),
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
    except Exception as exc:  # a bug, not bad input
        if debug:
            raise
        _print_error(f"dcmpc: internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)")
        return EXIT_INTERNAL


def _print_error(message: str) -> None:
    print(" ".join(message.split()), file=sys.stderr)
