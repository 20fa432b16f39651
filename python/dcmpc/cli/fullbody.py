"""``dcmpc fullbody simulate|max-push``: the full-body (MuJoCo) walk.

The flags are those of ``dcmpc simulate`` / ``dcmpc max-push`` plus the full-body ones (--video,
--debris, --debris-seed, --debris-height). Output of simulate: DIR/summary.json, DIR/log.npz,
DIR/figure.png (unless --no-figure) and DIR/video.mp4 (with --video). The MuJoCo extra is
optional: :mod:`dcmpc.fullbody` is imported only when a full-body command runs.
"""
from __future__ import annotations

import argparse
import os

from ..outdir import check_out_dir, check_out_file
from .arguments import (EXIT_OK, SIMULATE_OVERRIDES, Parser, UsageError, check_push_flags, json_lines, number,
                        overrides, summary_line, write_json_out)
from .max_push import add_arguments as add_max_push_arguments
from .max_push import search
from .presets import print_presets
from .simulate import add_walk_arguments, check_rerun_flag, save, write_rerun_flag, wrote_line

ROBOT_CHOICES = ("g1", "talos")
NAME = "fullbody"
ORDER = 70
HELP = ("full-body walk on a MuJoCo biped (extra [fullbody]): simulate one walk (summary, log, video) "
        "or search the largest recovered push")


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="fullbody_command", metavar="{simulate,max-push,robot}", parser_class=Parser)
    s = sub.add_parser("simulate", help="one full-body walk: summary.json, log.npz, figure.png, video (--video)",
                       description="One walk of the MuJoCo biped with the chosen controller.")
    add_walk_arguments(s, os.path.join("out", "fullbody"))
    _add_fullbody_flags(s)
    s.add_argument("--video", action="store_true", help="render DIR/video.mp4 offscreen (30 fps, real time)")
    s.set_defaults(fullbody_run=_run_simulate)
    m = sub.add_parser("max-push", help="largest recovered push of the full-body walk (as dcmpc max-push); "
                       "prints JSON", description="As dcmpc max-push, on the MuJoCo biped (one walk ~5-15 s).")
    add_max_push_arguments(m)
    _add_fullbody_flags(m)
    m.set_defaults(fullbody_run=_run_max_push)
    r = sub.add_parser("robot", help="the LIPFM parameters and nominal gait derived from a humanoid model; prints JSON",
                       description="Loads the humanoid from the example-robot-data package (MuJoCo + Pinocchio) "
                       "and prints the derived LIPFM parameters (SI units) and the scenario overrides.")
    r.add_argument("--robot", choices=ROBOT_CHOICES, default="g1", help="the humanoid (default g1)")
    r.set_defaults(fullbody_run=_run_robot)
    for q in (s, m, r):
        q.add_argument("--debug", action="store_true", help="show tracebacks on errors")


def _add_fullbody_flags(p: argparse.ArgumentParser) -> None:
    if "--robot" not in p._option_string_actions:  # max-push has it already (dcmpc max-push --robot)
        p.add_argument("--robot", choices=("gazelle-like",) + ROBOT_CHOICES, default=None,
                       help="the body: gazelle-like (the paper's robot, position servos + IK) or a "
                       "humanoid from example-robot-data under the whole-body torque QP (g1, talos; their derived "
                       "LIPFM parameters and nominal gait); default: the scenario's [fullbody] robot, else "
                       "gazelle-like")
    p.add_argument("--debris", type=number, default=0, metavar="N",
                   help="N random blocks on the floor along the walk (default 0: flat floor)")
    p.add_argument("--debris-seed", type=number, default=0, metavar="S", help="seed of the block layout (default 0)")
    p.add_argument("--debris-height", type=number, default=0.01, metavar="M", help="block height [m] (default 0.01)")


def run(args: argparse.Namespace) -> int:
    if getattr(args, "fullbody_command", None) is None:
        raise UsageError("dcmpc fullbody: error: missing command (simulate, max-push or robot); see dcmpc fullbody --help")
    from ..fullbody import MISSING_HINT, available

    if not available():
        raise UsageError(f"dcmpc fullbody: error: {MISSING_HINT}")
    return args.fullbody_run(args)


def fullbody_robot(args: argparse.Namespace) -> str:
    """The body of a full-body command: --robot, else the scenario's ``[fullbody] robot``, else gazelle-like."""
    if getattr(args, "robot", None) is not None:
        return args.robot
    if args.scenario is None:
        return "gazelle-like"
    from ..scenario import load_scenario

    return load_scenario(args.scenario).fullbody_robot


def _settings(args):
    from ..fullbody.simulate import FullBodySettings

    s = FullBodySettings(debris_count=args.debris, debris_seed=args.debris_seed, debris_height=args.debris_height)
    s.validate()
    return s


def _run_simulate(args: argparse.Namespace) -> int:
    from ..fullbody.simulate import simulate_fullbody

    if args.list_presets:
        return print_presets()
    check_push_flags(args, "dcmpc fullbody simulate")
    check_out_dir(args.out)
    check_rerun_flag(args, "dcmpc fullbody simulate")
    settings = _settings(args)
    recorder = {}
    callback = None
    if args.video:
        from ..fullbody.video import VideoRecorder

        def callback(biped, t, push):
            if "r" not in recorder:
                recorder["r"] = VideoRecorder(os.path.join(args.out, "video.mp4"), biped)
            recorder["r"](biped, t, push)

        os.makedirs(args.out, exist_ok=True)
    args.robot = fullbody_robot(args)
    if args.robot != "gazelle-like":
        if args.video or settings.debris_count:
            raise UsageError(f"dcmpc fullbody simulate: error: --video and --debris are not available for --robot {args.robot}")
        from ..fullbody.humanoid_walk import walk_humanoid

        result = walk_humanoid(args.robot, args.scenario, overrides(args, SIMULATE_OVERRIDES))
    else:
        result = simulate_fullbody(args.scenario, overrides(args, SIMULATE_OVERRIDES), settings, frame_callback=callback,
                                   robot="gazelle-like")
    paths = save(result, args.out, not args.no_figure, "dcmpc fullbody simulate")
    if "r" in recorder:
        paths["video"] = recorder["r"].close()
    write_rerun_flag(args, result, paths, "dcmpc fullbody simulate")
    s = result.core_summary
    why = f" ({s['fall_reason']})" if s.get("fall_reason") else ""
    print(f"fullbody {summary_line(result)}{why}")
    print(wrote_line(args.out, paths))
    return EXIT_OK


def _run_max_push(args: argparse.Namespace) -> int:
    from ..fullbody.simulate import simulate_fullbody

    settings = _settings(args)
    if args.jobs != 1:
        raise UsageError("dcmpc fullbody max-push: error: --jobs: must be 1 (the MuJoCo walk holds the GIL)")
    if args.out is not None:  # before the search: a bad --out fails at once
        check_out_file(args.out)
    args.robot = fullbody_robot(args)
    if args.robot != "gazelle-like":
        if settings.debris_count:
            raise UsageError(f"dcmpc fullbody max-push: error: --debris is not available for --robot {args.robot}")
        from ..fullbody.humanoid_walk import walk_humanoid

        robot, args.robot = args.robot, "gazelle-like"  # walk_humanoid applies the derived parameters itself
        out = search(args, jobs=1, simulate_fn=lambda sc: walk_humanoid(robot, sc))
        out["plant"] = "mujoco whole body (torque QP)"
        out["robot"] = robot
        write_json_out(args.out, out, "dcmpc fullbody max-push")
        print(json_lines(out))
        return EXIT_OK
    out = search(args, jobs=1, simulate_fn=lambda sc: simulate_fullbody(sc, settings=settings, robot="gazelle-like"))
    out["plant"] = "mujoco full body"
    out["debris_count"] = settings.debris_count
    write_json_out(args.out, out, "dcmpc fullbody max-push")
    print(json_lines(out))
    return EXIT_OK


def _run_robot(args: argparse.Namespace) -> int:
    try:
        from ..fullbody.robot_parameters import robot_parameters
        p = robot_parameters(args.robot)
    except ImportError as exc:
        raise UsageError(f"dcmpc fullbody robot: error: {exc}") from exc
    print(json_lines({"parameters": p.as_dict(), "overrides": p.overrides()}))
    return EXIT_OK
