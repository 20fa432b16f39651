"""robot.min_foot_distance: the NMPC's step adaptation keeps the landing foothold at least that far
(laterally) from the stance foothold, so that the legs do not cross; 0 (the default) is no limit."""
import numpy as np
import pytest

import dcmpc
from dcmpc.errors import ScenarioError


def lateral_gaps(result):
    """|y| distance of every landing foothold from the stance foothold of its single support."""
    f = result.footholds
    return np.array([abs(f[k + 1][1] - f[k][1]) for k in range(1, len(f) - 2)])


@pytest.mark.parametrize("push_y", [-400.0, 400.0])
def test_landing_foot_stays_the_minimum_distance_away(push_y):
    pushed = {"push.force": [0.0, push_y], "push.step": 2, "push.time": 0.0}
    free = lateral_gaps(dcmpc.simulate(None, pushed))
    bounded = lateral_gaps(dcmpc.simulate(None, {**pushed, "robot.min_foot_distance": 0.15}))
    assert free.min() < 0.15  # without it the NMPC steps closer (measured 0.02 m at -400 N, 0.11 m at +400 N)
    assert bounded.min() >= 0.15 - 1e-9


def test_default_is_no_limit_and_bad_values_name_the_field():
    assert dcmpc.load_scenario(None).robot["min_foot_distance"] == 0.0
    with pytest.raises(ScenarioError, match=r"robot\.min_foot_distance.*\[0, 2\] m"):
        dcmpc.simulate(None, {"robot.min_foot_distance": -0.1})


def test_problem_dict_takes_the_delta_u_interval():
    rec = dcmpc.record_problems({"controller": {"type": "nmpc"}}, every=1,
                                overrides={"push.force": [0.0, -400.0], "push.step": 2, "push.time": 0.0,
                                           "robot.min_foot_distance": 0.15})
    # a single-support problem whose bound is active: the walker narrowed delta u_y
    active = [p for p in rec.problems if p["step_adjustable"] and p["step_position_change_min"][1] > -10.0]
    assert active, "the walker never narrowed the delta u interval"
    p = dict(max(active, key=lambda q: abs(q["dcm_error"][1])))
    assert p["step_position_change_min"][1] <= 0.0 <= p["step_position_change_max"][1]
    nmpc = dcmpc.NMPC()
    free = dict(p, step_position_change_min=[-10.0, -10.0], step_position_change_max=[10.0, 10.0])
    pinned = dict(p, step_position_change_min=[0.0, 0.0], step_position_change_max=[0.0, 0.0])
    assert np.abs(nmpc.solve(free).step_position_change).max() > 1e-6
    nmpc = dcmpc.NMPC()
    assert nmpc.solve(pinned).step_position_change == pytest.approx([0.0, 0.0], abs=1e-12)
    with pytest.raises(ScenarioError, match="problem.step_position_change_min"):
        dcmpc.NMPC().solve(dict(p, step_position_change_min="wide"))
