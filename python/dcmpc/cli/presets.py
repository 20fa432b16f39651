"""``dcmpc presets [NAME]``: the nmpc presets (Table I rows), or one preset's TOML file."""
from __future__ import annotations

import argparse
import sys

from .arguments import EXIT_OK

NAME = "presets"
ORDER = 20
HELP = "list the nmpc presets (Table I rows), or print one"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", metavar="NAME", help="print this preset's TOML file instead of the list")


def print_presets() -> int:
    from ..controllers.nmpc import config

    names = config.KEYS["preset"].choices
    width = max(map(len, names))
    for name in names:
        mark = " (default)" if name == config.DEFAULT_PRESET else ""
        print(f"{name:<{width}}  {config.load_preset(name).description}{mark}")
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    if args.name is None:
        return print_presets()
    from ..controllers.nmpc import config
    from ..fields import Choice

    name = Choice(None, choices=config.KEYS["preset"].choices).parse(args.name, "preset")
    with open(config.load_preset(name).path, encoding="utf-8") as f:
        sys.stdout.write(f.read())
    return EXIT_OK
