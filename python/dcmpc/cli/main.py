"""The ``dcmpc`` entry point: the parser over every subcommand module, and error handling.

Exit codes: 0 success (also when the simulated robot falls), 2 bad input (one line on stderr
naming the field and its allowed range), 1 internal error, 130 interrupted. ``--debug`` shows
tracebacks.
"""
from __future__ import annotations

import argparse
import difflib
import errno
import importlib
import os
import pkgutil
import sys
from types import ModuleType
from typing import List, Optional, Sequence

from .. import version
from ..errors import ScenarioError
from ..input_limits import shorten
from .arguments import EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, Parser, UsageError, flag_for

#: modules of this package that are not subcommands
_SHARED = {"arguments", "main"}
#: OSError numbers that describe the user's file system, not a bug (exit 2, one line)
ENVIRONMENT_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOENT,
                      errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.EFBIG, errno.EIO, errno.EEXIST}


def commands() -> List[ModuleType]:
    """Every subcommand module of :mod:`dcmpc.cli` (each has NAME, ORDER, HELP, add_arguments,
    run), in ORDER."""
    package = importlib.import_module(__package__)
    mods = [importlib.import_module(f"{__package__}.{m.name}") for m in pkgutil.iter_modules(package.__path__)
            if m.name not in _SHARED]
    return sorted(mods, key=lambda m: (m.ORDER, m.NAME))


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="dcmpc", description="Push-recovery control for bipedal robots (LIPFM simulation).")
    parser.add_argument("--version", action="version", version=f"dcmpc {version.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for command in commands():
        p = sub.add_parser(command.NAME, help=command.HELP, description=command.HELP)
        command.add_arguments(p)
        p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
        p.set_defaults(run=command.run)
    return parser


def _subparser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The (sub-)parser that parsed the command's arguments (also ``fullbody simulate``)."""
    p = parser
    for dest in ("command", "fullbody_command"):
        sub = next((a for a in p._actions if isinstance(a, argparse._SubParsersAction)), None)
        name = getattr(args, dest, None)
        if sub is None or name is None or name not in sub.choices:
            break
        p = sub.choices[name]
    return p


def _unrecognized(parser: argparse.ArgumentParser, args: argparse.Namespace, extras: List[str]) -> str:
    """The error for arguments no option took, with the closest flag for a misspelt one."""
    p = _subparser(parser, args)
    flags = [s for a in p._actions for s in a.option_strings if a.help is not argparse.SUPPRESS]
    hints = []
    for e in extras:
        if e.startswith("-"):
            close = difflib.get_close_matches(e.split("=", 1)[0], flags, n=1, cutoff=0.6)
            if close:
                hints.append(f"did you mean {close[0]}?")
    return (f"{p.prog}: error: unrecognized arguments: {' '.join(extras)}" + (f" ({'; '.join(hints)})" if hints else ""))


def _looks_like_number(text) -> bool:
    try:
        float(text)
        return True
    except (TypeError, ValueError):
        return False


def parse(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line: unknown flags get the closest known one suggested, and a number is
    never taken for the scenario file (``--push-forse 300 0`` names the misspelt flag)."""
    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    scenario = getattr(args, "scenario", None)
    if extras:
        if scenario is not None and _looks_like_number(scenario):  # the misspelt flag's value, put it back
            extras = [a for a in argv if a in extras or a == scenario]
        raise UsageError(_unrecognized(parser, args, extras))
    if scenario is not None and _looks_like_number(scenario):
        raise UsageError(f"{_subparser(parser, args).prog}: error: SCENARIO.toml: got the number {scenario!r}, not a "
                         "scenario file (is a flag before it misspelt or missing a value?)")
    return args


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    args = None
    try:
        args = parse(argv)
        if args.command is None:
            names = ", ".join(c.NAME for c in commands())
            raise UsageError(f"dcmpc: error: missing command (one of: {names}); see dcmpc --help")
        return args.run(args)
    except UsageError as exc:
        if debug:
            raise
        _print_error(str(exc))
        return EXIT_USAGE
    except ScenarioError as exc:
        if debug:
            raise
        flag = flag_for(exc.key, args) if args is not None else None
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
