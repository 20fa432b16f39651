"""dcmpc live: the headless loop (lockstep simulated time, scripted pushes, an offscreen frame under a
virtual X display), its log of push and recovery, the screenshot's robot and overlay pixels (against
the same frame without the robot / without the overlay), the Rerun recording of the session, the
controller switch at a touchdown, continuous walking and stop/start, the script's errors and --help."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from dcmpc.errors import ScenarioError  # noqa: E402
from dcmpc.live.script import parse_script  # noqa: E402
from dcmpc.live.session import LiveSession  # noqa: E402

XVFB = shutil.which("xvfb-run")
ENV = {**os.environ, "RERUN_ANALYTICS": "false", "MUJOCO_GL": "glx"}
ENV.pop("DISPLAY", None)
needs_xvfb = pytest.mark.skipif(XVFB is None, reason="xvfb-run not installed (apt-get install xvfb)")


def live(tmp_path, robot, duration, pushes, *extra, velocity=(0.15, 0.0, 0.0)):
    script = tmp_path / "pushes.toml"
    script.write_text("".join(f"[[push]]\nat = {at}\nforce = [{fx}, {fy}]\nduration = {d}\n"
                              for at, fx, fy, d in pushes))
    shot, summary = str(tmp_path / f"{robot}.png"), str(tmp_path / "summary.json")
    cmd = [XVFB, "-a", "-s", "-screen 0 1280x1024x24", sys.executable, "-m", "dcmpc", "live", "--robot", robot,
           "--headless", "--duration", str(duration), "--script", str(script), "--screenshot", shot,
           "--screenshot-references", "--summary", summary, "--walk-velocity", *map(str, velocity), *extra]
    run = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=1800)
    assert run.returncode == 0, run.stdout + run.stderr
    with open(summary) as f:
        return run.stdout, json.load(f), shot


def pixels(path):
    import imageio.v3 as iio

    return iio.imread(path).astype(int)


def check_screenshot(shot):
    img = pixels(shot)
    no_robot = pixels(shot[:-4] + ".no-robot.png")
    no_overlay = pixels(shot[:-4] + ".no-overlay.png")
    h, w, _ = img.shape
    robot = np.abs(img - no_robot).sum(axis=2) > 30
    overlay = np.abs(img - no_overlay).sum(axis=2) > 30
    # the robot: a blob of changed pixels (the overlay is the same in both frames)
    assert robot.sum() > 500, robot.sum()
    # the overlay: text in the top-left quarter, nothing of it in the bottom-right quarter
    assert overlay[: h // 2, : w // 2].sum() > 2000, overlay.sum()
    assert overlay[h // 2:, w // 2:].sum() < 0.02 * overlay[: h // 2, : w // 2].sum()  # (a few edge pixels differ)


@needs_xvfb
def test_lipfm_headless_push_recovery_screenshot_and_rerun(tmp_path):
    rrd = str(tmp_path / "live.rrd")
    out, s, shot = live(tmp_path, "lipfm", 6.0, [(2.5, 0.0, 150.0, 0.1)], "--rerun", rrd, velocity=(0.3, 0.0, 0.2))
    kinds = [e["kind"] for e in s["events"]]
    assert kinds.count("push") == 1 and "recovered" in kinds and "fall" not in kinds, s["events"]
    assert kinds.index("push") < kinds.index("push_end") < kinds.index("recovered")
    assert "push 150 N toward +y" in out and "recovered:" in out
    assert s["recovered"] and not s["fell"] and abs(s["sim_time_s"] - 6.0) < 1e-6
    assert s["recoveries"][0]["peak_dcm_error_m"] > 0.03, s["recoveries"]
    check_screenshot(shot)
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    check = subprocess.run([rerun, "rrd", "verify", rrd], capture_output=True, text=True, env=ENV)
    assert check.returncode == 0, check.stderr
    listing = subprocess.run([rerun, "rrd", "print", rrd], capture_output=True, text=True, env=ENV).stdout
    for entity in ("/signals/dcm_error_x", "/signals/push_force_y", "/signals/solve_time_us", "/world/com",
                   "/world/footholds/adapted", "/events"):
        assert entity in listing, entity


@needs_xvfb
def test_g1_headless_scripted_push_recovers(tmp_path):
    """The CI test of the live mode: G1 (example-robot-data, whole-body torque QP) walks on, is pushed, recovers."""
    pytest.importorskip("pinocchio")
    pytest.importorskip("proxsuite")
    out, s, shot = live(tmp_path, "g1", G1_DURATION, [G1_PUSH])
    kinds = [e["kind"] for e in s["events"]]
    assert "fall" not in kinds, s["events"]
    assert kinds.count("push") == 1 and "recovered" in kinds, s["events"]
    assert s["recovered"] and abs(s["sim_time_s"] - G1_DURATION) < 1e-6
    # the push moved the DCM beyond the recovery band (30 mm), and the walk brought it back
    assert s["recoveries"][0]["peak_dcm_error_m"] > 0.03, s["recoveries"]
    assert "recovered:" in out and "push " in out
    check_screenshot(shot)


G1_DURATION = 4.0
G1_PUSH = (1.6, 0.0, -40.0, 0.1)


def test_controller_switch_takes_effect_at_the_next_touchdown():
    s = LiveSession("lipfm", "nmpc", (0.2, 0.0, 0.0))
    s.push((0.0, 120.0), 0.1, start=1.5)
    du = []
    while s.time < 2.0:
        assert s.tick()
        du.append(abs(s.row[s.ix["step_position_change_y"]]))
    assert max(du) > 0.005  # the NMPC adapts the step
    support = s.targets.support
    s.request_controller("ankle")
    assert s.controller_name == "nmpc" and s.pending_controller == "ankle"
    while s.targets.support == support:
        assert s.controller_name == "nmpc"
        assert s.tick()
    assert s.controller_name == "ankle" and s.pending_controller is None
    assert [e.kind for e in s.events][-1] == "switch"
    second = s.push((0.0, 60.0), 0.1, start=s.time + 0.5)
    du, pc = [], []
    while s.time < 5.0:
        assert s.tick()
        du.append(abs(s.row[s.ix["step_position_change_y"]]) + abs(s.row[s.ix["step_time_change"]]))
        pc.append(abs(s.row[s.ix["zmp_offset_y"]]))
    assert max(du) == 0.0 and max(pc) > 0.001  # the ankle strategy only
    # each push is watched on its own (the second began before the first had recovered)
    assert [r["push_start_s"] for r in s.recoveries] == [1.5, second.start], s.events


def test_continuous_walk_follows_the_command_then_stops_and_starts_again():
    s = LiveSession("lipfm", "nmpc", (0.3, 0.0, 0.0))
    while s.time < 6.0:
        assert s.tick()
    x_walked = s.plant.com()[0]
    assert 1.0 < x_walked < 2.0  # about 0.3 m/s after the start-up steps
    s.stop()
    while s.time < 10.0:
        assert s.tick()
    assert s.walker is None and not s.walking  # standing
    x_stand = s.plant.com()[0]
    while s.time < 11.0:
        assert s.tick()
    assert abs(s.plant.com()[0] - x_stand) < 0.01
    s.start()
    while s.time < 15.0:
        assert s.tick()
    assert s.plant.com()[0] > x_stand + 0.5
    kinds = [e.kind for e in s.events]
    assert kinds == ["stop", "stand", "start"]


def test_fall_and_reset():
    s = LiveSession("lipfm", "ankle", (0.2, 0.0, 0.0))
    s.push((0.0, 900.0), 0.2, start=2.0)
    while s.tick():
        assert s.time < 6.0
    assert s.fallen and s.events[-1].kind == "fall"
    s.reset()
    assert s.fallen is None and s.tick()
    assert np.allclose(s.plant.com()[:2], (0.0, 0.0), atol=0.01)


def test_script_errors_name_the_field():
    with pytest.raises(ScenarioError, match=r"push\[0\].force"):
        parse_script({"push": [{"at": 1.0, "force": [0.0]}]})
    with pytest.raises(ScenarioError, match=r"push\[1\].duration"):
        parse_script({"push": [{"at": 1.0, "force": [0, 1]}, {"at": 2, "force": [0, 1], "duration": 0}]})
    with pytest.raises(ScenarioError, match=r"controller\[0\].type"):
        parse_script({"controller": [{"at": 1.0, "type": "pid"}]})
    with pytest.raises(ScenarioError, match="pushes"):
        parse_script({"pushes": []})
    s = parse_script({"velocity": [0.1, 0, 0], "push": [{"at": 1.5, "force": [10, -20]}]})
    assert s.velocity == (0.1, 0.0, 0.0) and s.pushes[0].force == (10.0, -20.0) and s.pushes[0].duration == 0.1


def test_help_lists_the_keys_and_headless_needs_a_duration(tmp_path):
    h = subprocess.run([sys.executable, "-m", "dcmpc", "live", "--help"], capture_output=True, text=True)
    assert h.returncode == 0
    for key in ("numpad 8", "F8", "F9", "F10", "F12", "Ctrl + right drag", "--headless", "--rerun"):
        assert key in h.stdout, key
    r = subprocess.run([sys.executable, "-m", "dcmpc", "live", "--headless"], capture_output=True, text=True)
    assert r.returncode != 0 and "--duration" in r.stderr


def test_gazelle_like_walks_on_and_recovers_a_push():
    s = LiveSession("gazelle-like", "nmpc", (0.15, 0.0, 0.0))
    s.push((0.0, -100.0), 0.1, start=1.6)
    while s.time < 4.0:
        assert s.tick(), s.fallen
    assert len(s.recoveries) == 1 and s.recoveries[0]["peak_dcm_error_m"] > 0.03, s.recoveries
    assert s.plant.com()[0] > 0.3  # it walked on


def test_stop_on_a_turn_keeps_the_support_heading_and_a_start_before_standing_walks_on():
    from dcmpc import _core

    s = LiveSession("lipfm", "nmpc", (0.2, 0.0, 0.4))
    while s.time < 4.0:
        assert s.tick()
    first = s.walker.phase
    s.stop()
    stop_step = s.steps[first]
    support = "right" if stop_step.foot == _core.Foot.left else "left"
    before = [st for st in s.steps[:first] if (st.foot == _core.Foot.left) == (support == "left")]
    assert abs(stop_step.yaw - before[-1].yaw) < 1e-12 and abs(before[-1].yaw) > 0.3  # the turned heading
    s.tick()
    s.start()  # before the final double support has begun: the plan goes on from the stop step
    while s.time < 8.0:
        assert s.tick()
    assert s.walker is not None and len(s.steps) > first + 4
    assert s.events[-1].kind == "start"


def test_keys_drive_the_session():
    """The viewer's key actions (without a window: the same handler the key callback feeds)."""
    from dcmpc.live.viewer import KEYS, KeyState, handle_key

    s = LiveSession("lipfm", "nmpc", (0.1, 0.0, 0.0))
    ks = KeyState(60.0, 90.0)
    act = {name: code for code, (name, _) in KEYS.items()}
    for name in ("vx+", "vy+", "wz-"):
        handle_key(s, ks, KEYS[act[name]][0])
    assert s.velocity == pytest.approx((0.15, 0.05, -0.1))
    for _ in range(30):  # beyond the generator's range: refused with the reason, the command kept
        handle_key(s, ks, "vx+")
    assert s.velocity[0] <= 1.0 and any(e.kind == "rejected" for e in s.events)
    handle_key(s, ks, "v0")
    assert s.velocity == (0.0, 0.0, 0.0)
    handle_key(s, ks, "force+")
    handle_key(s, ks, "dir-")
    handle_key(s, ks, "push")
    assert s.pushes[-1].force == pytest.approx((70.0 * np.cos(np.pi / 4), 70.0 * np.sin(np.pi / 4)))
    handle_key(s, ks, "controller")
    assert s.pending_controller == "baseline"
    handle_key(s, ks, "walk")
    assert not s.walking
    handle_key(s, ks, "reset")
    assert s.walking and s.events[-1].kind == "reset"
