"""Strategy attribution: the decomposition closes on real pushes and follows the strategies used."""
import json
import math

import numpy as np
import pytest

from dcmpc import ScenarioError, simulate
from dcmpc.experiments.attribution import STRATEGIES, TERMS, attribute, unpushed

FORWARD = {"controller.type": "nmpc", "push.force": [470.0, 0.0], "push.duration": 0.05, "push.step": 2,
           "push.time": 0.0}


@pytest.fixture(scope="module")
def forward():
    return simulate(overrides=FORWARD)


@pytest.fixture(scope="module")
def forward_nominal(forward):
    return unpushed(forward)


def _check_closure(a):
    # The terms are sums over the logged commands (control ZMP, CMP, footholds, pattern) and the
    # residual error; the disturbance is the error before the push plus the push's DCM kicks
    # (push-force channel). The two sides come from different signals and agree only if the
    # decomposition is right (docs/attribution.md).
    for report in [a] + list(a["per_axis"].values()):
        assert abs(sum(report["contributions_m"].values()) - report["disturbance_m"]) < 1e-9


def test_terms_sum_to_the_disturbance_on_a_forward_push(forward, forward_nominal):
    a = attribute(forward, nominal=forward_nominal)
    _check_closure(a)
    assert set(a["contributions_m"]) == set(TERMS)
    assert a["along"] == "push direction" and a["direction"] == pytest.approx([1.0, 0.0])
    # the push term is the DCM kick impulse / (m omega), each tick's share discounted to the push start
    m = forward.scenario.robot["mass"]
    kick = forward.core_summary["applied_impulse_Ns"][0] / (m * a["omega"])
    assert math.exp(-a["omega"] * 0.05) * kick < a["push_m"] < 1.001 * kick
    # all five strategies are used by the flat-foot NMPC; the walk recovered, so little is left at the end
    for s in ("ankle", "hip", "step_position", "step_timing"):
        assert a["shares"][s] > 0.01, s
    assert abs(a["shares"]["residual"]) < 0.05
    json.dumps(a)  # JSON-ready


@pytest.mark.parametrize("force", [[0.0, 320.0], [0.0, -320.0]])
def test_side_pushes_close_too(force):
    a = attribute(simulate(overrides=dict(FORWARD, **{"push.force": force})))
    _check_closure(a)
    assert a["direction"] == pytest.approx([0.0, math.copysign(1.0, force[1])])


def test_a_short_window_leaves_a_residual_and_still_closes(forward, forward_nominal):
    a = attribute(forward, window_s=0.2, nominal=forward_nominal)
    _check_closure(a)
    assert a["window"]["end_s"] - a["window"]["start_s"] == pytest.approx(0.2, abs=1.5e-3)
    assert a["shares"]["residual"] > 0.1  # 0.2 s after a 470 N push most of the error is still there
    assert a["contributions_m"]["step_position"] == 0.0  # no touchdown inside the window


def test_axis_selection(forward, forward_nominal):
    ax = attribute(forward, axis="x", nominal=forward_nominal)
    ay = attribute(forward, axis="y", nominal=forward_nominal)
    assert ax["contributions_m"] == pytest.approx(ax["per_axis"]["x"]["contributions_m"])
    assert ay["contributions_m"] == pytest.approx(ay["per_axis"]["y"]["contributions_m"])
    with pytest.raises(ScenarioError, match="axis"):
        attribute(forward, axis="z", nominal=forward_nominal)
    with pytest.raises(ScenarioError, match="window_s"):
        attribute(forward, window_s=-1.0, nominal=forward_nominal)
    with pytest.raises(ScenarioError, match="nominal.*push"):
        attribute(forward, nominal=forward)
    other = simulate(overrides={"controller.type": "ankle"})
    with pytest.raises(ScenarioError, match=r"nominal.*\[controller\]"):
        attribute(forward, nominal=other)


def test_ankle_controller_is_all_ankle():
    r = simulate(overrides={"controller.type": "ankle", "push.force": [150.0, 0.0], "push.step": 2})
    a = attribute(r)
    _check_closure(a)
    assert a["shares"]["ankle"] > 0.8
    for s in ("hip", "step_position", "step_timing"):
        assert a["contributions_m"][s] == pytest.approx(0.0, abs=1e-12)


def test_ankle_preset_ankle_share_dominates():
    r = simulate(overrides={"controller.type": "nmpc", "controller.preset": "fig5-ankle", "gait.step_length": 0.0,
                            "push.force": [200.0, 0.0], "push.step": 2})
    a = attribute(r)
    _check_closure(a)
    others = [a["shares"][s] for s in STRATEGIES if s != "ankle"]
    assert a["shares"]["ankle"] > 0.8 and a["shares"]["ankle"] > 4 * max(others)


@pytest.mark.parametrize("strategy,key", [("step-timing", "step_timing"), ("hip", "hip"),
                                          ("step-position", "step_position")])
def test_a_disabled_strategy_has_share_zero(strategy, key):
    r = simulate(overrides=dict(FORWARD, **{"push.force": [300.0, 0.0], "controller.disable": [strategy]}))
    a = attribute(r)
    _check_closure(a)
    if key == "step_timing":
        # delta T == 0 exactly; what is left is the preview pattern's transient after a step-position shift
        # (docs/attribution.md: about 3e-6 of the disturbance here)
        assert abs(a["shares"][key]) < 1e-4
    else:
        assert a["contributions_m"][key] == 0.0 and a["shares"][key] == 0.0


def test_an_unpushed_walk_is_well_defined():
    r = simulate(overrides={"controller.type": "nmpc", "push.force": [0.0, 0.0]})
    a = attribute(r)
    _check_closure(a)
    assert a["push_m"] == 0.0 and a["along"] == "x (no push)"
    assert a["contributions_m"]["step_timing"] == 0.0  # the walk is its own nominal
    for report in [a] + list(a["per_axis"].values()):
        for value in list(report["contributions_m"].values()) + [report["disturbance_m"]]:
            assert math.isfinite(value)
    json.dumps(a)
