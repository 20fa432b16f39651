"""What the subcommands share: exit codes, the argument parser, number parsing, the flags of the
scenario/controller/push, the scenario overrides a command's flags make, and output formatting.

A command whose flags override scenario keys declares them with
``parser.set_defaults(overrides={dest: (scenario key, flag)})``, so that an error about that key
also names the flag (:func:`flag_for`).
"""
from __future__ import annotations

import argparse
import difflib
import json
import os
import re
import sys
from typing import Callable, Dict, Optional, Tuple

from ..errors import ScenarioError
from ..fields import show
from ..input_limits import shorten

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad command-line input; the message is one line."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and negative numbers (-1e-3, -inf) accepted as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # No option of ours looks like a number, so any "-<digit>", "-.5", "-inf", "-nan" is a value.
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message: str):
        # a misspelt subcommand: "invalid choice: 'simulat' (choose from ...)" -> the closest one
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)  # noqa: W605
        if m:
            choices = re.findall(r"'([^']*)'", m.group(2)) or [c.strip() for c in m.group(2).split(",")]
            close = difflib.get_close_matches(m.group(1), choices, n=1, cutoff=0.5)
            if close:
                message += f"; did you mean {close[0]!r}?"
        raise UsageError(f"{self.prog}: error: {message}")


def number(text: str):
    """int or float when the text is a number, else the text itself (the scenario check rejects it
    with the field's allowed range)."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


# ------------------------------------------------------------------------ scenario overrides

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

#: continuous walking and absolute push times (``simulate`` only)
WALK_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "walk_velocity": ("gait.walk_velocity", "--walk-velocity"),
    "duration": ("gait.walk_duration", "--duration"),
    "push_at": ("push.at", "--push-at"),
}

MAX_PUSH_OVERRIDES: Dict[str, Tuple[str, str]] = {
    "controller": ("controller.type", "--controller"),
    "push_step": ("push.step", "--push-step"),
    "push_time": ("push.time", "--push-time"),
    "push_duration": ("push.duration", "--push-duration"),
    **NMPC_OVERRIDES,
}
#: search settings (not scenario keys), for naming the flag in errors
MAX_PUSH_SETTINGS: Dict[str, Tuple[str, str]] = {
    "push_direction": ("max_push.direction", "--push-direction"),
    "resolution": ("max_push.resolution", "--resolution"),
    "start": ("max_push.start", "--start"),
    "cap": ("max_push.cap", "--cap"),
    "jobs": ("max_push.jobs", "--jobs"),
}


def overrides(args: argparse.Namespace, table: Dict[str, Tuple[str, str]]) -> dict:
    """The scenario keys the given flags set: {scenario key: value} for every flag given."""
    return {key: getattr(args, dest) for dest, (key, _) in table.items() if getattr(args, dest) is not None}


def flag_for(key: Optional[str], args: argparse.Namespace) -> Optional[str]:
    """The command-line flag that set scenario ``key``, if any (commands declare ``overrides``)."""
    for dest, (k, flag) in getattr(args, "overrides", {}).items():
        if key is not None and (key == k or key.startswith(k + "[")) and getattr(args, dest, None) is not None:
            return flag
    return None


# ------------------------------------------------------------------------ shared flags


def add_scenario_and_controller(p: argparse.ArgumentParser) -> None:
    from .. import controllers

    names = list(controllers.controller_types())
    p.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                   help="scenario file (TOML); omitted: the released code's default walk and push")
    p.add_argument("--controller", metavar="{" + ",".join(names) + "}",
                   help="controller type (default: the scenario's, else the one its --preset names, else 'nmpc'); "
                        "a different type than the scenario's drops the scenario's controller keys")


def add_nmpc_flags(p: argparse.ArgumentParser) -> None:
    from ..controllers.nmpc import config

    p.add_argument("--preset", metavar="P", help="nmpc: Table I preset (default flat-foot; see dcmpc presets): "
                   + ", ".join(config.KEYS["preset"].choices))
    p.add_argument("--variant", metavar="V", help="nmpc: consistent (default) or reference (the released code)")
    p.add_argument("--disable", nargs="+", metavar="S",
                   help="nmpc: strategies to switch off (their bounds become 0): " + ", ".join(config.STRATEGIES))
    p.add_argument("--qp-backend", metavar="B", help="nmpc: sub-QP solver: riccati (default), active-set or proxqp")


def alias(p: argparse.ArgumentParser, old: str, new: str, **kwargs) -> None:
    """An old spelling of a flag, accepted but not shown in --help (same destination)."""
    p.add_argument(old, dest=new.lstrip("-").replace("-", "_"), help=argparse.SUPPRESS, default=argparse.SUPPRESS,
                   **kwargs)


def _push_default(key: str) -> str:
    from ..schema import PUSH

    value = PUSH.fields[key].default
    return " ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"


def add_push_timing(p: argparse.ArgumentParser) -> None:
    """--push-step, --push-time, --push-duration (``simulate``, ``max-push`` and their twins)."""
    p.add_argument("--push-step", type=number, metavar="K",
                   help="step in which the push starts: 0 = the half step, 2 = 'the 2nd step', about 2.1 s into the "
                        f"default walk (default: the scenario's, else {_push_default('step')})")
    p.add_argument("--push-time", type=number, metavar="SECONDS",
                   help="push start [s] after that step began (default: the scenario's, else "
                        f"{_push_default('time')})")
    p.add_argument("--push-duration", type=number, metavar="SECONDS",
                   help=f"push duration [s] (default: the scenario's, else {_push_default('duration')})")


def add_push_flags(p: argparse.ArgumentParser) -> None:
    """The walk's push: --push-force/-duration/-step/-time/-profile (``simulate`` and its twins)."""
    p.add_argument("--push-force", nargs=2, type=number, metavar=("FX", "FY"),
                   help=f"push force [N] (default: the scenario's, else {_push_default('force')})")
    add_push_timing(p)
    p.add_argument("--push-profile", metavar="CSV",
                   help="force profile time,fx,fy (s since push start, N) instead of --push-force/--push-duration")


def check_push_flags(args: argparse.Namespace, prog: str) -> None:
    if args.push_profile is not None and (args.push_force is not None or args.push_duration is not None):
        raise UsageError(f"{prog}: error: --push-profile cannot be combined with --push-force or "
                         "--push-duration (a profile replaces the rectangular push)")


def add_max_push_search(p: argparse.ArgumentParser) -> None:
    """The push-search flags of ``max-push`` and its twins (direction, timing, grid)."""
    add_scenario_and_controller(p)
    p.add_argument("--push-direction", nargs=2, type=number, metavar=("DX", "DY"), default=[1.0, 0.0],
                   help="push direction, normalised (default: 1 0, forward; 0 1 pushes toward +y, left)")
    add_push_timing(p)
    alias(p, "--direction", "--push-direction", nargs=2, type=number, metavar=("DX", "DY"))
    alias(p, "--step", "--push-step", type=number)
    alias(p, "--time", "--push-time", type=number)
    alias(p, "--duration", "--push-duration", type=number)
    add_nmpc_flags(p)
    p.add_argument("--resolution", type=number, default=10.0, metavar="NEWTONS",
                   help="force grid step [N] (default: %(default)s N)")
    p.add_argument("--start", type=number, default=80.0, metavar="NEWTONS",
                   help="first force of the doubling bracket [N] (default: %(default)s N)")
    p.add_argument("--cap", type=number, default=5000.0, metavar="NEWTONS",
                   help="largest force tried [N] (default: %(default)s N)")
    p.add_argument("--no-monotone-check", action="store_true", help="skip the extra walk at max + 2 resolution")
    p.add_argument("--jobs", type=number, default=1, metavar="N",
                   help="walks at the same time (threads): fewer rounds, more walks (default: %(default)s)")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON result to this file")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(overrides={**MAX_PUSH_OVERRIDES, **MAX_PUSH_SETTINGS})


def write_json_out(path: Optional[str], data: dict, prog: str) -> None:
    """--out FILE.json: the printed JSON also to a file (atomically), or a usage error naming --out."""
    if path is None:
        return
    from ..atomic import write_json

    if not str(path).strip():
        raise UsageError(f"{prog}: error: --out: must be a file path, got ''")
    try:
        write_json(path, data)
    except OSError as exc:
        raise UsageError(f"{prog}: error: --out: cannot write {path}: {exc.strerror or exc}") from exc


def check_int(key: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ScenarioError(key, f"must be an integer in [{lo}, {hi}], got {show(value)}")


def add_sweep_engine_flags(p: argparse.ArgumentParser, results_file: str, items: str) -> dict:
    """--workers, --scheduler, --resume and --repair of a sweep command whose records are
    DIR/``results_file`` (one line per finished ``items``); returns the ``overrides`` entries of
    --workers and --scheduler for ``set_defaults``."""
    p.add_argument("--workers", type=number, default=None, metavar="N",
                   help="local Dask worker processes (default: the CPU count; 0: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786)")
    p.add_argument("--resume", action="store_true", help=f"continue DIR/{results_file} (skip finished {items})")
    add_repair_flag(p, results_file)
    return {"workers": ("workers", "--workers"), "scheduler": ("scheduler", "--scheduler")}


def add_repair_flag(p: argparse.ArgumentParser, results_file: str) -> None:
    """``--repair`` of a sweep command whose records are DIR/``results_file``."""
    p.add_argument("--repair", action="store_true", help=f"keep the valid records of a damaged DIR/{results_file} "
                   f"(the rest goes to {results_file}.dropped), say what was dropped, and stop; then --resume")


def repair_results(args: argparse.Namespace, results_file: str) -> int:
    """``--repair``: keep the valid records of OUT/``results_file``, print what was dropped (it
    repairs and stops, so it does not combine with --resume)."""
    from ..outdir import check_out_dir
    from ..sweep import repair

    if args.resume:
        raise ScenarioError("--repair", "cannot be combined with --resume: --repair keeps the valid records and "
                            "stops; then run again with --resume")
    path = os.path.join(check_out_dir(args.out), results_file)
    if not os.path.isdir(args.out):
        raise ScenarioError("repair", f"no results file to repair: {shorten(path)}")
    print(repair(path).describe())
    return EXIT_OK


# ------------------------------------------------------------------------ output


def progress_printer(quiet: bool) -> Optional[Callable[[str], None]]:
    """None when quiet, else a callback printing each progress line to stderr."""
    return None if quiet else (lambda line: print(line, file=sys.stderr, flush=True))


def every_nth_line(n: int) -> Callable[[str], None]:
    """A progress callback printing every n-th line to stderr."""
    count = [0]

    def say(line: str) -> None:
        count[0] += 1
        if count[0] % n == 0:
            print(line, file=sys.stderr, flush=True)

    return say


def json_lines(d: dict) -> str:
    """A JSON object with one top-level key per line (values compact)."""
    return "{\n" + ",\n".join(f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in d.items()) + "\n}"


def summary_line(result) -> str:
    """One line about a walk: controller, outcome, max DCM error, the push, time walked."""
    s = result.summary()
    ix, iy = s["applied_impulse_Ns"]
    nx, ny = s.get("nominal_impulse_Ns", (ix, iy))
    push = (f"push from {s['push_start_time_s']:.3f} s, nominal impulse ({nx:.2f}, {ny:.2f}) N·s, applied "
            f"({ix:.2f}, {iy:.2f}) N·s" if s["push_start_time_s"] is not None else "no push applied")
    nmpc = ""
    if "preset" in s:
        off = f", disabled {'/'.join(s['disabled'])}" if s["disabled"] else ""
        nmpc = (f" (preset {s['preset']}, variant {s['variant']}{off}; solve median "
                f"{s['solve_time_us']['median']:.0f} us, max {s['solve_time_us']['max']:.0f} us)")
    return (f"{s['controller']}{nmpc}: {result.outcome()}; max |DCM error| {s['max_dcm_error_m']:.4f} m; {push}; "
            f"{s['end_time_s']:.2f} s walked in {1000 * s['wall_time_s']:.0f} ms")
