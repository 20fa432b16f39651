"""``dcmpc fullbody simulate|max-push|map|robot``: the full-body (MuJoCo) walk.

The flags are those of ``dcmpc simulate`` / ``dcmpc max-push`` plus the full-body ones (--video,
--debris, --debris-seed, --debris-height). Output of simulate: DIR/summary.json, DIR/log.npz,
DIR/figure.png (unless --no-figure) and DIR/video.mp4 + DIR/push_frame.png (with --video; also for
--robot g1|talos). ``map``: the max-push map on the Dask sweep engine (dcmpc.fullbody.push_map). The MuJoCo extra is
optional: :mod:`dcmpc.fullbody` is imported only when a full-body command runs.
"""
from __future__ import annotations

import argparse
import os

from ..outdir import check_out_dir, check_out_file
from .arguments import (EXIT_INTERNAL, EXIT_OK, SIMULATE_OVERRIDES, Parser, UsageError, add_sweep_engine_flags,
                        check_push_flags, json_lines, number, overrides, repair_results, summary_line, write_json_out)
from .max_push import add_arguments as add_max_push_arguments
from .max_push import search
from .presets import print_presets
from .simulate import add_walk_arguments, check_rerun_flag, save, write_rerun_flag, wrote_line

ROBOT_CHOICES = ("g1", "talos")
NAME = "fullbody"
ORDER = 70
HELP = ("full-body walk on a MuJoCo biped (extra [fullbody]): simulate one walk (summary, log, video), "
        "search the largest recovered push, or map it (Dask sweep)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="fullbody_command", metavar="{simulate,video,max-push,map,robot}", parser_class=Parser)
    s = sub.add_parser("simulate", help="one full-body walk: summary.json, log.npz, figure.png, video (--video)",
                       description="One walk of the MuJoCo biped with the chosen controller.")
    add_walk_arguments(s, os.path.join("out", "fullbody"))
    _add_fullbody_flags(s)
    s.add_argument("--video", action="store_true", help="render DIR/video.mp4 offscreen (30 fps, real time)")
    s.set_defaults(fullbody_run=_run_simulate)
    v = sub.add_parser("video", help="a push recovery video by one command (default: G1, 4 steps, 150 N forward "
                       "at 0.2 s into the 2nd step): DIR/video.mp4, DIR/push_frame.png and simulate's files",
                       description="fullbody simulate --video with defaults for a push recovery video: --robot g1, "
                       "--steps 4, --controller nmpc, --push-force 150 0 --push-step 2 --push-time 0.2 "
                       "--push-duration 0.05 (each flag overrides its default). Renders offscreen (MUJOCO_GL=egl "
                       "without a display); the push is a red arrow at the pelvis, the torso red while it acts.")
    add_walk_arguments(v, os.path.join("out", "fullbody-video"))
    _add_fullbody_flags(v)
    v.add_argument("--steps", type=number, default=4, metavar="N", help="gait.number_of_steps (default 4)")
    v.set_defaults(fullbody_run=_run_video, robot="g1", controller="nmpc", push_force=[150.0, 0.0], push_step=2,
                   push_time=0.2, push_duration=0.05,
                   overrides={**SIMULATE_OVERRIDES, "steps": ("gait.number_of_steps", "--steps")})
    m = sub.add_parser("max-push", help="largest recovered push of the full-body walk (as dcmpc max-push); "
                       "prints JSON", description="As dcmpc max-push, on the MuJoCo biped (one walk ~5-15 s).")
    add_max_push_arguments(m)
    _add_fullbody_flags(m)
    m.set_defaults(fullbody_run=_run_max_push)
    mp = sub.add_parser("map", help="the max-push map of the full body (directions x push timings) beside the "
                        "LIPFM's with the same robot parameters, on the Dask sweep engine (resumable)",
                        description="Per (direction, push time) the largest recovered push of the full-body walk "
                        "and of the LIPFM walk with the robot's derived parameters, each a point of a Dask sweep: "
                        "DIR/map.jsonl (one line per finished point, --resume skips them), DIR/map.json, "
                        "DIR/map.md, DIR/map.png (both maps in one figure).")
    mp.add_argument("--robot", choices=ROBOT_CHOICES + ("gazelle-like",), default="g1", help="the body (default g1)")
    mp.add_argument("--out", default=os.path.join("out", "fullbody-map"), metavar="DIR",
                    help="output folder (default: %(default)s)")
    mp.add_argument("--directions", nargs="+", default=["+x", "+y", "-y"], metavar="D",
                    help="push directions: forward backward left right (= +x -x +y -y; a comma list as one "
                    "argument also works: --directions=+x,-y); default: forward left right")
    mp.add_argument("--times", nargs="+", type=number, default=[0.0, 0.2, 0.4], metavar="T",
                    help="push start times into the push step [s] (default: 0 0.2 0.4)")
    mp.add_argument("--push-step", type=number, default=2, metavar="K", help="the pushed step (default 2)")
    mp.add_argument("--steps", type=number, default=4, metavar="N",
                    help="gait.number_of_steps of the walk (default 4: short full-body walks)")
    mp.add_argument("--push-duration", type=number, default=0.05, metavar="S", help="push duration [s] (default 0.05)")
    mp.add_argument("--resolution", type=number, default=10.0, metavar="N", help="force grid [N] (default 10)")
    mp.add_argument("--start", type=number, default=80.0, metavar="N", help="first force of the search [N] (default 80)")
    mp.add_argument("--cap", type=number, default=5000.0, metavar="N", help="largest force tried [N] (default 5000)")
    mp.add_argument("--controller", default="nmpc", help="controller type (default nmpc)")
    mp.add_argument("--no-monotone-check", action="store_true", help="skip the walk at max + 2 resolution")
    engine = add_sweep_engine_flags(mp, "map.jsonl", "points")
    mp.add_argument("--no-figure", action="store_true", help="do not draw DIR/map.png")
    mp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    mp.set_defaults(fullbody_run=_run_map,
                    overrides={**engine,
                               "push_step": ("push.step", "--push-step"), "steps": ("gait.number_of_steps", "--steps"),
                               "times": ("map.times", "--times"), "directions": ("map.directions", "--directions"),
                               "resolution": ("max_push.resolution", "--resolution"),
                               "start": ("max_push.start", "--start"), "cap": ("max_push.cap", "--cap"),
                               "push_duration": ("push.duration", "--push-duration")})
    r = sub.add_parser("robot", help="the LIPFM parameters and nominal gait derived from a humanoid model; prints JSON",
                       description="Loads the humanoid from the example-robot-data package (MuJoCo + Pinocchio) "
                       "and prints the derived LIPFM parameters (SI units) and the scenario overrides.")
    r.add_argument("--robot", choices=ROBOT_CHOICES, default="g1", help="the humanoid (default g1)")
    r.set_defaults(fullbody_run=_run_robot)
    for q in (s, v, m, mp, r):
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


def _debris(settings):
    from ..fullbody.debris import Debris

    return Debris(settings.debris_count, settings.debris_seed, settings.debris_height, settings.debris_size)


def _walk_overrides(args: argparse.Namespace) -> dict:
    ov = overrides(args, SIMULATE_OVERRIDES)
    if getattr(args, "steps", None) is not None:  # fullbody video --steps
        ov["gait.number_of_steps"] = args.steps
    return ov


def _run_video(args: argparse.Namespace) -> int:
    args.video = True
    return _run_simulate(args)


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
            if "r" not in recorder:  # the first frame: the walk's settings were accepted
                os.makedirs(args.out, exist_ok=True)
                recorder["r"] = VideoRecorder(os.path.join(args.out, "video.mp4"), biped)
            recorder["r"](biped, t, push)

    args.robot = fullbody_robot(args)
    if args.robot != "gazelle-like":
        from ..fullbody.humanoid_walk import walk_humanoid

        result = walk_humanoid(args.robot, args.scenario, _walk_overrides(args),
                               debris=_debris(settings), frame_callback=callback)
    else:
        result = simulate_fullbody(args.scenario, _walk_overrides(args), settings, frame_callback=callback,
                                   robot="gazelle-like")
    paths = save(result, args.out, not args.no_figure, "dcmpc fullbody simulate")
    if "r" in recorder:
        frame = recorder["r"].save_frame(os.path.join(args.out, "push_frame.png"))
        if frame is not None:
            paths["push_frame"] = frame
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
        from ..fullbody.humanoid_walk import walk_humanoid

        robot, args.robot = args.robot, "gazelle-like"  # walk_humanoid applies the derived parameters itself
        debris = _debris(settings)
        out = search(args, jobs=1, simulate_fn=lambda sc: walk_humanoid(robot, sc, debris=debris))
        out["plant"] = "mujoco whole body (torque QP)"
        out["robot"] = robot
        out["debris_count"] = settings.debris_count
        write_json_out(args.out, out, "dcmpc fullbody max-push")
        print(json_lines(out))
        return EXIT_OK
    out = search(args, jobs=1, simulate_fn=lambda sc: simulate_fullbody(sc, settings=settings, robot="gazelle-like"))
    out["plant"] = "mujoco full body"
    out["debris_count"] = settings.debris_count
    write_json_out(args.out, out, "dcmpc fullbody max-push")
    print(json_lines(out))
    return EXIT_OK


def _run_map(args: argparse.Namespace) -> int:
    from ..fullbody.push_map import RESULTS_FILE, fullbody_map
    from ..sweep.engine import progress_printer

    if args.repair:
        return repair_results(args, RESULTS_FILE)
    out = fullbody_map(args.out, args.robot, args.directions, args.times, workers=args.workers,
                       scheduler=args.scheduler, resume=args.resume, figure=not args.no_figure,
                       progress=None if args.quiet else progress_printer(), step=args.push_step, steps=args.steps,
                       duration=args.push_duration, resolution=args.resolution, start=args.start, cap=args.cap,
                       controller=args.controller, check_monotone=not args.no_monotone_check)
    print(json_lines(out))
    return EXIT_INTERNAL if out["failed_points"] else EXIT_OK


def _run_robot(args: argparse.Namespace) -> int:
    try:
        from ..fullbody.robot_parameters import robot_parameters
        p = robot_parameters(args.robot)
    except ImportError as exc:
        raise UsageError(f"dcmpc fullbody robot: error: {exc}") from exc
    print(json_lines({"parameters": p.as_dict(), "overrides": p.overrides()}))
    return EXIT_OK
