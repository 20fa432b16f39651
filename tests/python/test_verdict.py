"""An honest verdict (dcmpc.verdict): recovered = the whole push applied, no fall, and the walk at rest
in its final double support (a standing phase of up to 2 s); where the walk ended is reported apart.
The same definition in the summary, the CLI line, max-push, the soak and the full-body walk."""
import json

import numpy as np
import pytest

from dcmpc import simulate, verdict
from dcmpc.experiments import soak
from dcmpc.experiments.max_push import max_push

from conftest import run_cli

OUTLASTING = {"controller.type": "nmpc", "push.force": [30.0, 0.0], "push.duration": 10.0, "push.step": 8,
              "push.time": 0.6}
LATE = {"controller.type": "ankle", "push.force": [300.0, 0.0], "push.step": 8, "push.time": 0.6}


def test_the_summary_carries_every_part_of_the_verdict():
    s = simulate(None, {"controller.type": "nmpc"}).summary()
    for key in ("recovered", "outcome", "push_complete", "came_to_rest", "standing_time_s", "final_dcm_error_m",
                "planned_impulse_Ns", "end_offset_from_plan_m", "end_distance_from_plan_m"):
        assert key in s, key
    assert s["recovered"] and s["outcome"] == "recovered" and s["push_complete"] and s["came_to_rest"]
    assert s["standing_time_s"] == 0.0  # an ordinary walk ends at its nominal end, as before
    assert s["recovered"] == verdict.recovered(s)
    np.testing.assert_allclose(s["planned_impulse_Ns"], s["applied_impulse_Ns"], atol=1e-9)


def test_a_push_that_outlasts_the_walk_is_not_recovered():
    r = simulate(None, OUTLASTING)
    s = r.summary()
    assert not s["recovered"] and not s["push_complete"]
    assert s["applied_impulse_Ns"][0] < 0.25 * s["planned_impulse_Ns"][0]
    assert s["planned_impulse_Ns"][0] == pytest.approx(300.03)
    # the standing phase waits while the push acts (up to its limit): under 30 N the robot falls while pushed
    assert "of 300.0 N·s applied" in s["outcome"]
    assert s["outcome"].startswith(("FELL at", "NOT RECOVERED: the push outlasted the walk"))


def test_a_late_push_is_judged_after_standing_and_a_cut_walk_is_not_recovered():
    r = simulate(None, LATE)
    s = r.summary()
    assert s["recovered"] and 0.05 < s["standing_time_s"] < 2.0
    cut = simulate(None, {**LATE, "simulation.standing_time_max": 0.0}).summary()
    assert cut["push_complete"] and not cut["fell"] and not cut["came_to_rest"] and not cut["recovered"]
    assert cut["outcome"].startswith("NOT RECOVERED: not at rest after 0.00 s of standing")


def test_the_cli_line_says_why(tmp_path):
    proc = run_cli("simulate", "--controller", "ankle", "--push-force", "300", "0", "--push-step", "8",
                   "--push-time", "0.6", "--no-figure", "--out", tmp_path / "a")
    assert proc.returncode == 0 and "ankle: recovered;" in proc.stdout, proc.stdout
    toml = tmp_path / "cut.toml"
    toml.write_text("[simulation]\nstanding_time_max = 0.0\n")
    proc = run_cli("simulate", toml, "--controller", "ankle", "--push-force", "300", "0", "--push-step", "8",
                   "--push-time", "0.6", "--no-figure", "--out", tmp_path / "b")
    assert proc.returncode == 0 and "NOT RECOVERED: not at rest" in proc.stdout, proc.stdout
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["recovered"] is False and summary["outcome"].startswith("NOT RECOVERED")


def test_a_walk_that_stepped_elsewhere_is_recovered_and_says_how_far():
    s = simulate(None, {"controller.type": "nmpc", "push.force": [450.0, 0.0]}).summary()
    assert s["recovered"]
    assert s["end_distance_from_plan_m"] > 0.05  # it stepped forward to recover; not part of the verdict
    assert s["end_distance_from_plan_m"] == pytest.approx(float(np.hypot(*s["end_offset_from_plan_m"])))


def test_the_point_foot_walk_follows_its_plan():
    # before: COM ended at y = 1.04 m, max |DCM error| 0.21 m (before the return-PD prediction)
    r = simulate(None, {"controller.type": "nmpc", "controller.preset": "point-foot", "push.force": [0.0, 0.0]})
    s = r.summary()
    assert s["recovered"]
    assert s["end_distance_from_plan_m"] < 0.1
    assert abs(r["com_y"][-1]) < 0.1 and s["max_dcm_error_m"] < 0.05
    # in single support a point foot never moves its ZMP
    single = r["support"] != 0
    assert np.all(r["zmp_offset_x"][single] == 0.0) and np.all(r["zmp_offset_y"][single] == 0.0)


def test_max_push_judges_by_the_same_verdict():
    # the late push: with the standing phase the ankle recovers 300 N (it comes to rest); without it
    # (the walk cut at its nominal end) the same force is not recovered
    ov = {"push.step": 8, "push.time": 0.6}
    a = max_push(None, {**ov, "controller.type": "ankle"}, resolution=50, start=100, cap=300, check_monotone=False)
    b = max_push(None, {**ov, "controller.type": "ankle", "simulation.standing_time_max": 0.0}, resolution=50,
                 start=100, cap=300, check_monotone=False)
    assert a["max_force_N"] == 300 and a["capped"]
    assert b["max_force_N"] < 300


def test_soak_records_the_verdict_parts():
    p = soak.soak_points(2, seed=3)[0]
    r = soak.soak_point(p.params)
    assert {"recovered", "push_complete", "came_to_rest", "fell"} <= set(r)
    rep = soak.report([{"params": p.params, "result": r}])
    c = next(iter(rep["by_controller"].values()))
    assert c["recovered"] + c["fell"] + c["push_incomplete"] + c["not_at_rest"] >= 1
