"""Command line: ``dcmpc <command> ...`` (argparse front end only; every command calls the API).

One module per subcommand (``simulate``, ``presets``, ``max-push``, ``bench``, ``reproduce``,
``soak``, ``fullbody``), each defining ``NAME``, ``ORDER`` (its place in ``--help``), ``HELP``,
``add_arguments(parser)`` and ``run(args) -> exit code``; :mod:`.arguments` holds what they
share and :mod:`.main` the entry point, which finds the subcommands by listing this package:
a new subcommand is a new module here.
"""
from .main import build_parser, main

__all__ = ["main", "build_parser"]
