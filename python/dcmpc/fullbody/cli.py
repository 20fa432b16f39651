"""``dcmpc fullbody simulate|max-push``: the CLI of the full-body (MuJoCo) walk.

Registered in dcmpc/cli.py as one command (``fullbody``) with its own sub-commands; the flags
are those of ``dcmpc simulate`` / ``dcmpc max-push`` plus the full-body ones (--video, --debris,
--debris-seed). Output of simulate: DIR/summary.json, DIR/log.npz, DIR/figure.png (unless
--no-figure) and DIR/video.mp4 (with --video; a GIF when imageio-ffmpeg is missing).
"""
from __future__ import annotations

import argparse
import os
import sys

HELP = ("full-body walk on a MuJoCo biped (optional extra [fullbody]): simulate one walk (summary, log, video) "
        "or search the largest recovered push")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .. import cli

    sub = p.add_subparsers(dest="fullbody_command", metavar="{simulate,max-push}", parser_class=cli._Parser)
    s = sub.add_parser("simulate", help="one full-body walk: summary.json, log.npz, figure.png, video (--video)",
                       description="One walk of the MuJoCo biped with the chosen controller.")
    cli._add_simulate(s)
    _add_fullbody_flags(s)
    s.add_argument("--video", action="store_true", help="render DIR/video.mp4 offscreen (30 fps, real time)")
    s.set_defaults(fullbody_run=_run_simulate, out=os.path.join("out", "fullbody"))
    m = sub.add_parser("max-push", help="largest recovered push of the full-body walk (as dcmpc max-push); "
                       "prints JSON", description="As dcmpc max-push, on the MuJoCo biped (one walk ~5-15 s).")
    cli._add_max_push(m)
    _add_fullbody_flags(m)
    m.set_defaults(fullbody_run=_run_max_push)
    for q in (s, m):
        q.add_argument("--debug", action="store_true", help="show tracebacks on errors")


def _add_fullbody_flags(p: argparse.ArgumentParser) -> None:
    from ..cli import _number

    p.add_argument("--debris", type=_number, default=0, metavar="N",
                   help="N random blocks on the floor along the walk (default 0: flat floor)")
    p.add_argument("--debris-seed", type=_number, default=0, metavar="S", help="seed of the block layout (default 0)")
    p.add_argument("--debris-height", type=_number, default=0.01, metavar="M", help="block height [m] (default 0.01)")


def run(args: argparse.Namespace) -> int:
    from ..cli import UsageError

    if getattr(args, "fullbody_command", None) is None:
        raise UsageError("dcmpc fullbody: error: missing command (simulate or max-push); see dcmpc fullbody --help")
    from . import MISSING_HINT, available

    if not available():
        raise UsageError(f"dcmpc fullbody: error: {MISSING_HINT}")
    return args.fullbody_run(args)


def _settings(args):
    from .simulate import FullBodySettings

    s = FullBodySettings(debris_count=args.debris, debris_seed=args.debris_seed, debris_height=args.debris_height)
    s.validate()
    return s


def _run_simulate(args: argparse.Namespace) -> int:
    from .. import cli
    from .simulate import simulate_fullbody

    if args.list_presets:
        return cli._print_presets()
    if args.push_profile is not None and (args.push_force is not None or args.push_duration is not None):
        raise cli.UsageError("dcmpc fullbody simulate: error: --push-profile cannot be combined with --push-force "
                             "or --push-duration")
    settings = _settings(args)
    recorder = {}
    callback = None
    if args.video:
        from .video import VideoRecorder

        def callback(biped, t, push):
            if "r" not in recorder:
                recorder["r"] = VideoRecorder(os.path.join(args.out, "video.mp4"), biped)
            recorder["r"](biped, t, push)

        os.makedirs(args.out, exist_ok=True)
    result = simulate_fullbody(args.scenario, cli._overrides(args, cli.SIMULATE_OVERRIDES), settings,
                               frame_callback=callback)
    try:
        paths = result.save(args.out, figure=not args.no_figure)
        if "r" in recorder:
            paths["video"] = recorder["r"].close()
    except OSError as exc:
        raise cli.UsageError(f"dcmpc fullbody simulate: error: --out: cannot write results to {args.out}: "
                             f"{exc.strerror or exc}") from exc
    s = result.core_summary
    why = f" ({s['fall_reason']})" if s.get("fall_reason") else ""
    print(f"fullbody {cli._summary_line(result)}{why}")
    print(f"wrote {os.path.join(args.out, '')} ({', '.join(os.path.basename(v) for v in paths.values())})")
    return cli.EXIT_OK


def _run_max_push(args: argparse.Namespace) -> int:
    from .. import cli
    from ..experiments.max_push import max_push
    from .simulate import simulate_fullbody

    settings = _settings(args)
    if args.jobs != 1:
        raise cli.UsageError("dcmpc fullbody max-push: error: --jobs: must be 1 (the MuJoCo walk holds the GIL)")
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    out = max_push(args.scenario, cli._overrides(args, cli.MAX_PUSH_OVERRIDES), direction=args.direction,
                   resolution=args.resolution, start=args.start, cap=args.cap,
                   check_monotone=not args.no_monotone_check, jobs=1, progress=progress,
                   simulate_fn=lambda sc: simulate_fullbody(sc, settings=settings))
    out["plant"] = "mujoco full body"
    out["debris_count"] = settings.debris_count
    print(cli._json_lines(out))
    return cli.EXIT_OK
