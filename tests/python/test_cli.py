"""``dcmpc simulate`` through a subprocess: outputs, exit codes and one-line errors."""
import json
import os
import subprocess

import pytest

from conftest import console_script, run_cli


def _summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def test_ankle_without_push_recovers_and_writes_all_files(tmp_path):
    out = tmp_path / "tmp"
    proc = run_cli("simulate", "--controller", "ankle", "--push-force", "0", "0", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert "recovered" in proc.stdout and str(out) in proc.stdout
    for name in ("summary.json", "log.npz", "figure.png"):
        assert (out / name).is_file()
    s = _summary(out)
    assert s["recovered"] is True and s["controller"] == "ankle"
    assert s["scenario"]["push"]["force"] == [0.0, 0.0]


def test_no_reaction_with_a_100N_push_does_not_recover(tmp_path):
    proc = run_cli("simulate", "--controller", "none", "--push-force", "100", "0", "--out", tmp_path, "--no-figure")
    assert proc.returncode == 0, proc.stderr
    assert _summary(tmp_path)["recovered"] is False
    assert "FELL" in proc.stdout


def test_flags_override_the_scenario_file(tmp_path, write, push_csv):
    path = write("walk.toml", """
        [push]
        profile = "push.csv"
        step = 1
        [controller]
        type = "ankle"
        law = "proportional"
    """)
    proc = run_cli("simulate", path, "--push-step", "2", "--push-time", "0.1", "--out", tmp_path, "--no-figure")
    assert proc.returncode == 0, proc.stderr
    s = _summary(tmp_path)
    assert s["scenario"]["push"] == {"step": 2, "time": 0.1, "profile": push_csv}
    assert s["scenario"]["controller"]["law"] == "proportional"
    assert s["scenario_file"] == path
    assert s["push_start_time_s"] == pytest.approx(2.2, abs=1e-9)


def test_default_out_folder(tmp_path):
    proc = run_cli("simulate", "--no-figure", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "simulate" / "summary.json").is_file()


BAD_INPUTS = [
    # (args, text the single stderr line must contain)
    (["--push-duration", "nan"], "push.duration: must be in [0, 10] s, got nan"),
    (["--push-duration", "-0.05"], "push.duration: must be in [0, 10] s, got -0.05"),
    (["--push-force", "inf", "0"], "push.force: must be [fx, fy] in N"),
    (["--push-force", "abc", "0"], "push.force"),
    (["--push-step", "9"], "push.step: must be in [0, 8]"),
    (["--push-step", "1.5"], "push.step: must be an integer in [0, 8]"),
    (["--push-time", "-1e-3"], "push.time: must be in [0, 0.7) s, got -0.001"),
    (["--push-time", "-inf"], "push.time: must be in [0, 0.7) s"),
    (["--push-time", "0.7"], "push.time: must be in [0, 0.7) s, got 0.7"),
    (["--controller", "ankel"], "controller.type: must be one of \"none\", \"ankle\", \"nmpc\", \"baseline\", got 'ankel'; "
                                "did you mean"),
    (["--push-force", "1"], "--push-force: expected 2 arguments"),
    (["--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["--push-profile", "p.csv", "--push-force", "1", "0"], "--push-profile cannot be combined with --push-force"),
]


@pytest.mark.parametrize("args, expected", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_flags_exit_2_with_one_line(tmp_path, args, expected):
    proc = run_cli("simulate", *args, "--out", tmp_path / "o", "--no-figure")
    _assert_one_line_error(proc, expected)
    assert not (tmp_path / "o").exists()


def test_bad_files_exit_2_with_one_line(tmp_path, write):
    cases = [
        ([str(tmp_path / "missing.toml")], "scenario: file not found"),
        ([write("bad.toml", "[gait]\nstep_duration = = 1\n")], "invalid TOML"),
        ([write("key.toml", "[gait]\nstep_lenght = 0.1\n")], "gait.step_lenght: unknown key; did you mean 'step_length'?"),
        ([write("type.toml", "[gait]\nstep_duration = \"long\"\n")], "gait.step_duration: must be a number in [0.2, 5] s"),
        ([write("walk.toml", "[gait]\nnumber_of_steps = 4\n[push]\nstep = 5\n")], "push.step: must be in [0, 4]"),
        (["--push-profile", write("bad.csv", "time,fx,fy\n0,0,0\n0.02,1,0\n0.01,0,0\n")], "bad.csv row 4: times must be"),
        (["--push-profile", str(tmp_path / "none.csv")], "push.profile: file not found"),
        # in range one by one, but no accurate preview-control gains (was an internal error, exit 1)
        ([write("preview.toml", "[simulation]\npreview_error_weight = 1e6\npreview_jerk_weight = 1e-6\n")],
         "simulation.preview_error_weight: the preview-control Riccati equation has no accurate solution"),
    ]
    for args, expected in cases:
        proc = run_cli("simulate", *args, "--out", tmp_path / "o", "--no-figure")
        _assert_one_line_error(proc, expected)


def test_unwritable_out_is_a_usage_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = run_cli("simulate", "--out", blocker, "--no-figure")
    _assert_one_line_error(proc, "--out: cannot write results to")


def test_debug_shows_the_traceback(tmp_path):
    proc = run_cli("simulate", "--push-step", "99", "--debug", "--out", tmp_path)
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "ScenarioError" in proc.stderr


def test_missing_command_and_help():
    _assert_one_line_error(run_cli(), "missing command")
    proc = run_cli("simulate", "--help")
    assert proc.returncode == 0 and "--push-force" in proc.stdout and "{none,ankle,nmpc,baseline}" in proc.stdout


@pytest.mark.skipif(console_script() is None, reason="no dcmpc console script next to the interpreter")
def test_console_script(tmp_path):
    proc = subprocess.run([console_script(), "simulate", "--push-time", "nan", "--out", tmp_path], capture_output=True,
                          text=True, timeout=60)
    _assert_one_line_error(proc, "push.time")
    proc = subprocess.run([console_script(), "simulate", "--no-figure", "--out", tmp_path], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def _assert_one_line_error(proc, expected):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert expected in lines[0], lines[0]
