"""Closed-loop behaviour through dcmpc.simulate (each walk takes ~0.05 s in C++)."""
import numpy as np
import pytest

import dcmpc
from dcmpc import Result, ScenarioError, simulate

PUSH_100N = {"push": {"force": [100.0, 0.0], "duration": 0.05, "step": 2, "time": 0.0}}


@pytest.fixture(scope="module")
def ankle_100():
    return simulate({**PUSH_100N, "controller": {"type": "ankle"}})


def test_ankle_recovers_a_100N_forward_push_at_the_second_step(ankle_100):
    s = ankle_100.summary()
    assert s["recovered"] is True and s["fell"] is False and s["fall_time_s"] is None
    assert s["controller"] == "ankle"
    assert s["push_start_time_s"] == pytest.approx(2.1, abs=1e-9)  # "the 2nd step" starts at 2.1 s
    assert s["applied_impulse_Ns"][0] == pytest.approx(100.0 * 0.051)  # 51 ticks, as the released code
    assert 0.0 < s["max_dcm_error_m"] < 0.1
    assert s["scenario"]["push"]["force"] == [100.0, 0.0]


def test_no_reaction_does_not_recover_the_same_push():
    s = simulate({**PUSH_100N, "controller": {"type": "none"}}).summary()
    assert s["recovered"] is False and s["fell"] is True and s["fall_time_s"] > 0
    assert s["controller"] == "none"


def test_signals_are_numpy_arrays_with_three_access_styles(ankle_100):
    r = ankle_100
    assert isinstance(r, Result)
    n = len(r.t)
    assert n == r.summary()["ticks"] == 7700
    assert r.signals["dcm_error_x"] is r["dcm_error_x"]
    np.testing.assert_array_equal(r.dcm_error_x, r.signals["dcm_error_x"])
    assert all(isinstance(v, np.ndarray) and v.shape == (n,) for v in r.signals.values())
    assert set(r.signals) == set(r.channels) and "support" in r
    assert set(np.unique(r.support)) == {0.0, 1.0, 2.0}
    assert r.footholds.shape == r.nominal_footholds.shape == (8 + 3, 2)
    with pytest.raises(AttributeError):
        r.no_such_signal


@pytest.mark.parametrize("controller", ["ankle", "nmpc"])
def test_translated_walk_has_the_same_dcm_error_and_a_shifted_com(controller):
    here = simulate({**PUSH_100N, "controller": {"type": controller}})
    moved = simulate({**PUSH_100N, "controller": {"type": controller}, "gait": {"origin": [1.0, 0.5]}})
    assert moved.summary()["recovered"] and len(moved.t) == len(here.t)
    for axis in "xy":
        np.testing.assert_allclose(moved[f"dcm_error_{axis}"], here[f"dcm_error_{axis}"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.com_x - here.com_x, 1.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.com_y - here.com_y, 0.5, rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.footholds - here.footholds, [[1.0, 0.5]] * 11, atol=1e-12)


def test_profile_push_from_csv(push_csv):
    r = simulate({"push": {"profile": push_csv, "step": 2}, "controller": {"type": "ankle"}})
    s = r.summary()
    assert s["recovered"] and s["push_start_time_s"] == pytest.approx(2.1, abs=1e-9)  # no step-time change
    assert s["applied_impulse_Ns"][0] == pytest.approx(10.0, rel=0.02)
    assert r.push_force_x.max() == pytest.approx(400.0, rel=1e-3)
    assert s["scenario"]["push"] == {"step": 2, "time": 0.0, "profile": push_csv}


def test_simulate_accepts_a_path_a_dict_a_scenario_and_overrides(write):
    path = write("walk.toml", "[push]\nforce = [100.0, 0.0]\n")
    a = simulate(path).summary()
    b = simulate(dcmpc.load_scenario(path)).summary()
    c = simulate(None, {"push.force": [100.0, 0.0]}).summary()
    assert a["max_dcm_error_m"] == b["max_dcm_error_m"] == c["max_dcm_error_m"]
    assert a["scenario_file"] == path and c["scenario_file"] is None


def test_invalid_scenarios_raise_before_running():
    with pytest.raises(ScenarioError, match="push.step"):
        simulate({"push": {"step": 99}})
