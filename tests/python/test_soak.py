"""The soak: random pushes are reproducible, the promise checks detect violations, a short soak holds."""
import json

import numpy as np
import pytest

from dcmpc.cli import main
from dcmpc.experiments import soak
from dcmpc.sweep import run_sweep


def test_points_are_reproducible_and_cover_both_controllers_and_the_last_step():
    a, b = soak.soak_points(200, seed=3), soak.soak_points(200, seed=3)
    assert [p.params for p in a] == [p.params for p in b]
    assert [p.params for p in a] != [p.params for p in soak.soak_points(200, seed=4)]
    assert {p.params["controller"] for p in a} == {"nmpc", "baseline"}
    assert max(p.params["step"] for p in a) == 8 and min(p.params["step"] for p in a) == 0
    impulses = [np.hypot(*p.params["force"]) * p.params["duration"] for p in a]
    assert max(impulses) <= soak.IMPULSE_MAX_NS + 1.0


def _signals(n=5):
    names = ["zmp_offset_x", "zmp_offset_y", "step_position_change_x", "step_position_change_y",
             "hip_accel_cmd_roll", "hip_accel_cmd_pitch", "hip_accel_roll", "hip_accel_pitch", "torso_roll",
             "torso_pitch", "torso_rate_roll", "torso_rate_pitch", "step_time_change", "zmp_ref_x", "zmp_ref_y",
             "left_foot_x", "right_foot_x"]
    s = {k: np.zeros(n) for k in names}
    s["support"] = np.ones(n)  # single support
    s["left_foot_y"], s["right_foot_y"] = np.full(n, 0.11), np.full(n, -0.11)
    return s


LIMITS = {"zmp_offset_max": (0.09, 0.065), "step_position_change_max": (0.3, 0.2), "hip_accel_max": (10.0, 10.0),
          "step_time_change_min": -0.2, "step_time_change_max": 0.0}
TORSO = {"return_kp": 6.0, "return_kd": 4.0, "accel_max": (17.0, 17.0)}


def test_violations_are_detected_per_command():
    s = _signals()
    assert not any(soak.violations(s, LIMITS, TORSO, True, False).values())
    s["zmp_offset_y"][2] = 0.0651
    s["step_time_change"][1] = 0.001
    s["hip_accel_cmd_pitch"][0] = 10.5
    v = soak.violations(s, LIMITS, TORSO, True, False)
    assert v["zmp_offset_y"] == 1 and v["step_time_change"] == 1 and v["hip_accel_output_pitch"] == 1
    # the NMPC's output is the command minus the return PD: a tilted torso explains the excess
    s["torso_pitch"][0] = -0.1  # PD = +0.6
    assert soak.violations(s, LIMITS, TORSO, True, False)["hip_accel_output_pitch"] == 0
    assert soak.violations(s, LIMITS, TORSO, True, True)["hip_accel_output_pitch"] == 1  # baseline: the total
    # double support: the control ZMP may go anywhere between the feet (0.11 + 0.065 m to the side here)
    s = _signals()
    s["support"][:] = 0.0
    s["zmp_offset_y"][1], s["zmp_offset_y"][2] = 0.17, 0.18
    v = soak.violations(s, LIMITS, TORSO, True, False, half_foot=(0.09, 0.065))
    assert v["zmp_offset_y"] == 1  # 0.18 > 0.175


def test_short_soak_keeps_every_promise(tmp_path):
    res = run_sweep(soak.soak_points(6, seed=11), str(tmp_path / "soak.jsonl"), workers=0)
    rep = soak.report([res.records[i] for i in res.order])
    assert rep["runs"] == 6 and not res.failed
    assert soak.promises_hold(rep, 0)
    assert sum(c["recovered"] + c["fell"] for c in rep["by_controller"].values()) <= 6
    assert sum(c["ticks"] for c in rep["by_controller"].values()) > 6 * 1000


def test_soak_cli_writes_the_report_and_rejects_bad_counts(tmp_path, capsys):
    assert main(["soak", "--runs", "4", "--workers", "0", "--out", str(tmp_path), "--quiet"]) == 0
    rep = json.loads((tmp_path / "soak.json").read_text())
    assert rep["runs"] == 4 and rep["promises_hold"] is True
    capsys.readouterr()
    assert main(["soak", "--runs", "0", "--out", str(tmp_path / "x")]) == 2
    assert "soak.runs: must be an integer in [1, 10000000], got 0 (from --runs)" in capsys.readouterr().err
    assert main(["soak", "--runs", "4", "--workers", "0", "--out", str(tmp_path), "--quiet"]) == 2  # exists
    assert "--resume" in capsys.readouterr().err
