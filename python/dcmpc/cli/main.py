"""The ``dcmpc`` entry point: the parser over every subcommand module, and error handling.

Exit codes: 0 success (also when the simulated robot falls), 2 bad input (one line on stderr
naming the field and its allowed range), 1 internal error, 130 interrupted. ``--debug`` shows
tracebacks.
"""
from __future__ import annotations

import argparse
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


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    args = None
    try:
        args = build_parser().parse_args(argv)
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
