"""``dcmpc live``: continuous walking in MuJoCo's viewer, pushed with the mouse or the keys (extra [live]);
``--headless`` runs the same loop in lockstep simulated time with scripted pushes and saves a frame."""
from __future__ import annotations

import argparse
import json
import os

from .arguments import EXIT_OK, UsageError, number

NAME = "live"
ORDER = 75
HELP = ("live mode: the robot walks on in MuJoCo's viewer and you push it (mouse: Ctrl + right drag; keys below); "
        "--headless for scripted, lockstep runs and screenshots (extra [live])")
ROBOTS = ("g1", "talos", "gazelle-like", "lipfm")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..live.viewer import keys_help

    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = keys_help() + (
        "\n\nThe overlay shows the DCM error, the strategy shares of the last second (ankle, hip, step position, "
        "step timing), the next foothold and step timing as adapted, the solve time and whether real time is kept. "
        "A controller switch takes effect at the next touchdown. --rerun FILE.rrd records the session "
        "(open: rerun FILE.rrd).")
    p.add_argument("--robot", choices=ROBOTS, default="lipfm",
                   help="the robot: g1 or talos (example-robot-data, MuJoCo + whole-body torque QP), gazelle-like "
                   "(the package's MJCF, position servos + IK; no turning) or lipfm (the pendulum with flywheel, drawn "
                   "in MuJoCo); default: %(default)s")
    p.add_argument("--controller", choices=("nmpc", "baseline", "ankle"), default="nmpc",
                   help="the controller at the start (default: %(default)s)")
    p.add_argument("--walk-velocity", nargs=3, type=number, metavar=("VX", "VY", "WZ"), default=None,
                   help="the walk command at the start [m/s, m/s, rad/s] (default: 0.15 0 0; the script's velocity "
                   "if it gives one)")
    p.add_argument("--push-force", type=number, default=60.0, metavar="N",
                   help="force of the key push [N] (default: %(default)s; numpad +/- change it)")
    p.add_argument("--push-direction", type=number, default=90.0, metavar="DEG",
                   help="direction of the key push [deg from +x] (default: %(default)s: toward +y)")
    p.add_argument("--script", metavar="PUSHES.toml", default=None,
                   help="scripted pushes (and controller switches, velocity changes) at walk times; see "
                   "dcmpc.live.script")
    p.add_argument("--rerun", metavar="FILE.rrd", default=None, help="record the session for Rerun (rerun FILE.rrd)")
    p.add_argument("--pretty", action="store_true",
                   help="viewer: keep the model's shadows and reflections (off by default: without a GPU, software "
                   "rendering of them costs more than the walk)")
    p.add_argument("--headless", action="store_true",
                   help="no window: lockstep simulated time for --duration seconds, then --screenshot")
    p.add_argument("--duration", type=number, default=None, metavar="S",
                   help="walk time to run [s] (headless: required; viewer: close after it)")
    p.add_argument("--screenshot", metavar="PNG", default=None,
                   help="headless: save the last frame (robot, markers, overlay) as PNG")
    p.add_argument("--screenshot-references", action="store_true",
                   help="headless: also save the frame without the robot and without the overlay (PNG.no-robot.png, "
                   "PNG.no-overlay.png; for tests)")
    p.add_argument("--summary", metavar="JSON", default=None, help="headless: write the summary (events, timing) here")


def _check(args: argparse.Namespace) -> None:
    from ..errors import ScenarioError
    from ..outdir import check_out_file

    if args.headless and args.duration is None:
        raise UsageError("dcmpc live: error: --headless needs --duration S (the walk time to run)")
    if args.duration is not None and not 0.0 < args.duration <= 3600.0:
        raise UsageError(f"dcmpc live: error: --duration: must be in (0, 3600] s, got {args.duration}")
    if not 0.0 <= args.push_force <= 2000.0:
        raise UsageError(f"dcmpc live: error: --push-force: must be in [0, 2000] N, got {args.push_force}")
    if (args.screenshot or args.summary or args.screenshot_references) and not args.headless:
        raise UsageError("dcmpc live: error: --screenshot, --screenshot-references and --summary need --headless")
    for flag, value in (("--screenshot", args.screenshot), ("--summary", args.summary), ("--rerun", args.rerun)):
        if value is not None:
            try:
                check_out_file(value, flag)
            except ScenarioError as exc:
                raise UsageError(f"dcmpc live: error: {exc}") from exc
    if args.rerun is not None:
        from ..recording_rerun import MISSING_HINT, available

        if not available():
            raise UsageError(f"dcmpc live: error: --rerun: {MISSING_HINT}")


def run(args: argparse.Namespace) -> int:
    _check(args)
    try:
        import mujoco  # noqa: F401
    except ImportError as exc:
        raise UsageError("dcmpc live: error: needs MuJoCo: pip install 'dcmpc[live]'") from exc
    if args.headless and args.screenshot and "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"  # no X display: render with EGL
    from ..errors import ScenarioError
    from ..live.script import load_script

    script = None
    if args.script is not None:
        try:
            script = load_script(args.script)
        except ScenarioError as exc:
            raise UsageError(f"dcmpc live: error: --script {args.script}: {exc}") from exc
    velocity = args.walk_velocity or (script.velocity if script and script.velocity else (0.15, 0.0, 0.0))
    if args.robot in ("g1", "talos"):
        import pinocchio  # noqa: F401
        import proxsuite  # noqa: F401
        import scipy.linalg  # noqa: F401
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):  # as walk_humanoid: one BLAS thread, reproducible
            return _run(args, script, velocity)
    return _run(args, script, velocity)


def _run(args, script, velocity) -> int:
    from ..live.session import LiveSession

    try:
        session = LiveSession(args.robot, args.controller, velocity)
    except ValueError as exc:
        raise UsageError(f"dcmpc live: error: {exc}") from exc
    session.on_event = lambda e: print(f"t={e.time:8.3f} s  {e.kind:9s} {e.text}", flush=True)
    recorder = None
    if args.rerun is not None:
        from ..live.recorder import LiveRecorder

        recorder = session.rerun = LiveRecorder(args.rerun, session)
    try:
        if args.headless:
            from ..live.headless import run_headless

            summary = run_headless(session, args.duration, script, args.screenshot, args.screenshot_references)
            s = summary
            print(f"live {s['robot']} ({s['controller']}): {s['sim_time_s']:.2f} s walked, "
                  f"{'FELL: ' + s['fall_reason'] if s['fell'] else 'no fall'}, {s['recovered_pushes']} of "
                  f"{s['pushes']} pushes recovered; ticks {s['tick_time_ms']['mean']:.3f} ms mean, "
                  f"{s['tick_time_ms']['p99']:.3f} ms p99 (period {s['control_period_ms']:.1f} ms), real-time "
                  f"factor {s['real_time_factor']:.2f}")
            if args.summary:
                with open(args.summary, "w", encoding="utf-8") as f:
                    json.dump(summary, f, indent=1)
            for k, v in summary.get("images", {}).items():
                print(f"wrote {v} ({k})")
        else:
            from ..live.viewer import run_viewer

            pacing = run_viewer(session, script, args.duration, args.push_force, args.push_direction, args.pretty)
            print(f"live: {pacing['sim_s']:.2f} s walked in {pacing['wall_s']:.2f} s (real-time factor "
                  f"{pacing['real_time_factor']:.2f}, worst 1-s factor {pacing['worst_factor']:.2f}); "
                  f"{pacing['frames']} frames, {pacing['lagging_frames']} behind real time; control ticks "
                  f"{pacing['tick_ms_per_sim_ms']:.2f} ms wall per ms walked, viewer sync "
                  f"{pacing['sync_ms_per_frame']:.1f} ms per frame")
    finally:
        if recorder is not None:
            print(f"wrote {recorder.close()} (open: rerun {args.rerun})")
    return EXIT_OK
